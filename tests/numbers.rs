//! No output holds NaN, Infinity or `null` where a number belongs: protected tasks have no
//! rank, overflowing user numbers end the run as a coded `numeric` failure, unbounded
//! predictions are told in words. Sizes from a script (joints, samples, copies of values,
//! nesting) are refused at their limit before anything of that size is made.

mod common;

use common::taskseq;
use serde_json::Value;

/// Every `null` in a JSON value, by path; the summary's `reason`, `code` and `message` are
/// null for a run that did not fail (they are not numbers).
fn nulls(v: &Value, path: &str, out: &mut Vec<String>) {
    match v {
        Value::Null if !["/reason", "/code", "/message"].contains(&path) => out.push(path.to_string()),
        Value::Array(xs) => xs.iter().enumerate().for_each(|(i, x)| nulls(x, &format!("{path}/{i}"), out)),
        Value::Object(m) => m.iter().for_each(|(k, x)| nulls(x, &format!("{path}/{k}"), out)),
        _ => {}
    }
}

/// `text` is one JSON value (the summary) or JSON Lines (a trace).
fn assert_no_nulls(text: &str, what: &str) {
    let values: Vec<Value> = match serde_json::from_str(text) {
        Ok(v) => vec![v],
        Err(_) => text.lines().map(|l| serde_json::from_str(l).expect("one JSON object a line")).collect(),
    };
    for v in values {
        let mut found = vec![];
        nulls(&v, "", &mut found);
        assert!(found.is_empty(), "{what}: null at {found:?}");
    }
}

fn script(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().to_string()
}

#[test]
fn experiment_a_has_no_null_rank_and_protected_tasks_say_so() {
    let (_, out, _) = taskseq(&["run", "scripts/experiment_a.task", "--format", "json"]);
    assert_no_nulls(&out, "experiment A");
    let v: Value = serde_json::from_str(&out).unwrap();
    let criteria: Vec<&Value> =
        v["events"].as_array().unwrap().iter().flat_map(|e| e["criteria"].as_array().into_iter().flatten()).collect();
    let protected: Vec<&&Value> = criteria.iter().filter(|c| c["protected"] == true).collect();
    assert!(!protected.is_empty(), "experiment A protects a task");
    assert!(protected.iter().all(|c| c.get("rank").is_none()), "a protected task has a rank");
    assert!(criteria.iter().filter(|c| c["protected"] == false).all(|c| c["rank"].is_number()));
}

#[test]
fn an_overflowing_linear_task_is_a_numeric_failure_naming_task_iteration_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = script(
        &dir,
        "big.task",
        "robot generic { dof: 2 q_min: [-2, -2] q_max: [2, 2] start: [0.2, 0] }\n\
         task big = linear(A: [[1e300, 1e300]], b: [1e300]) gain 1\nstack [big]\n",
    );
    let (code, out, _) = taskseq(&["run", &p]);
    assert_eq!(code, 1);
    assert!(out.contains("outcome: failed[R0301] (numeric): task `big`"), "{out}");
    assert!(out.contains("(it 0, t 0.00 s)") && out.contains("big.task:2:1"), "{out}");
    assert!(!out.contains("inf") && !out.contains("NaN"), "{out}");
    let (_, json, _) = taskseq(&["run", &p, "--format", "json"]);
    assert_no_nulls(&json, "the overflow's summary");
    let v: Value = serde_json::from_str(&json).unwrap();
    assert_eq!((v["code"].as_str(), v["line"].as_u64()), (Some("R0301"), Some(2)));
}

/// `check` refuses a start outside the limits (E0203); a start set at run time (a sweep's
/// sample) still fails at once, without null numbers.
#[test]
fn a_start_outside_the_limits_fails_at_once_without_null_numbers() {
    let script_text = "import std.gantry\nimport std.moments\nconstraint limits = joint_limits(rho: 0.1) threshold 0.002\n\
                       stack [eG, eAlpha, eR, eZ]\n";
    let dir = tempfile::tempdir().unwrap();
    let p = script(&dir, "out.task", &format!("{script_text}scene {{ start: joints(0, 0, 0, 0, 0, 7) }}\n"));
    let (code, _, err) = taskseq(&["run", &p, "--color", "never"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0203]: joint 6 starts at 7, above q_max 1.5901"), "{err}");

    let mut s = taskseq::session::Session::new();
    s.load_text("out.task", script_text);
    let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
    let mut start = planned.value.start.clone();
    start[5] = 7.0;
    let header = taskseq::report::trace::header(&planned.value, "out.task");
    let opts = taskseq::runtime::RunOptions { trace: true, start: Some(start), ..Default::default() };
    let run = taskseq::session::Session::run_plan(planned, &opts, None);
    let json = taskseq::report::json(&s.map, &run.plan, &run.result, &run.expects).unwrap();
    assert_no_nulls(&json, "summary");
    assert_no_nulls(&taskseq::report::trace::jsonl(&header, &run.result).unwrap(), "trace");
    let v: Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["reason"], "joint_limit");
    assert!(v["message"].as_str().unwrap().contains("the start puts joint 6 at 7.0000"), "{v}");
    assert_eq!(v["iterations"], 0);
}

#[test]
fn a_horizon_without_a_unit_warns_and_predicts_no_null() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("scripts/experiment_a.task").unwrap().replace("horizon: 250 ms", "horizon: 250");
    let p = script(&dir, "a.task", &text);
    let (_, _, err) = taskseq(&["check", "--color", "never", &p]);
    assert!(err.contains("warning[W0007]: remove.horizon `250` has no unit: it is 250 s"), "{err}");
    let t = dir.path().join("t.jsonl").to_string_lossy().to_string();
    let (_, json, _) = taskseq(&["run", &p, "--format", "json", "--trace", &t]);
    assert_no_nulls(&json, "summary");
    let trace = std::fs::read_to_string(&t).unwrap();
    assert_no_nulls(&trace, "trace");
    assert!(trace.contains("unbounded"), "an unbounded prediction is told in words");
    let (_, text, _) = taskseq(&["run", &p]);
    assert!(!text.contains("inf ") && !text.contains("NaN"), "{text}");
}

/// The diagnostics of `check` on `text`, written as a file in a temporary folder.
fn check_text(text: &str) -> Vec<taskseq::diag::Diagnostic> {
    let dir = tempfile::tempdir().unwrap();
    let p = script(&dir, "x.task", text);
    let mut s = taskseq::session::Session::new();
    s.load_path(&p).unwrap();
    s.check_all().0
}

/// The one error of `text`: its code, message and the text under its span.
fn one_error(text: &str) -> (taskseq::diag::Code, String, String, Option<String>) {
    let diags: Vec<_> = check_text(text).into_iter().filter(|d| d.is_error()).collect();
    assert_eq!(diags.len(), 1, "{diags:#?}");
    let d = &diags[0];
    let at = text.get(d.span.start as usize..d.span.end as usize).unwrap_or("").to_string();
    (d.code, d.message.clone(), at, d.help.clone())
}

/// On the old code `dof: 1e9` allocated 80 GB (abort) and `dof: 1e18` panicked with
/// "capacity overflow": a default joint vector was made `dof` long before the range check.
#[test]
fn a_huge_dof_is_one_error_naming_the_limit_before_anything_is_allocated() {
    use taskseq::check::MAX_DOF;
    for (dof, shown) in [("1e9", "1000000000"), ("1e18", "1000000000000000000"), ("4294967297", "4294967297")] {
        let text = format!("robot generic {{ dof: {dof} }}\ntask j = joint(j: 1, target: 0.5)\nstack [j]\n");
        let (code, msg, at, help) = one_error(&text);
        assert_eq!(code, taskseq::diag::Code::OutOfRange);
        assert_eq!(msg, format!("`dof` is {shown}, over the limit of {MAX_DOF}"));
        assert_eq!(at, dof, "the span is on the value");
        assert!(help.unwrap().contains("at most 1000 joints"));
    }
    // At the limit it checks clean.
    let ok = "robot generic { dof: 1000 }\ntask j = joint(j: 1000, target: 0.5)\nstack [j]\n";
    assert!(check_text(ok).iter().all(|d| !d.is_error()));
}

/// On the old code `samples: 4294967297` checked clean (a sweep then allocated for each).
#[test]
fn sweep_samples_and_grids_are_bounded_by_max_samples() {
    use taskseq::check::MAX_SAMPLES;
    let base = "robot generic { dof: 2 }\ntask j = joint(j: 1, target: 0.5)\nstack [j]\n";
    let (code, msg, at, _) = one_error(&format!("{base}sweep {{ q1: 0 .. 1\n samples: 4294967297 }}\n"));
    assert_eq!((code, at.as_str()), (taskseq::diag::Code::OutOfRange, "4294967297"));
    assert_eq!(msg, format!("`samples` is 4294967297, over the limit of {MAX_SAMPLES}"));
    let fine = format!("{base}sweep {{ q1: 0 .. 1\n samples: {MAX_SAMPLES} }}\n");
    assert!(check_text(&fine).iter().all(|d| !d.is_error()));
    // A grid of 1000 × 1000 × 1000 listed points is over the limit whatever `samples` says.
    let list = format!("[{}]", (0..1000).map(|i| format!("{i}")).collect::<Vec<_>>().join(", "));
    let lets = "let a = 1\nlet b = 2\nlet c = 3\nrobot generic { dof: 2 start: [a + b + c, 0] }\n";
    let task = "task j = joint(j: 1, target: 0.5)\nstack [j]\n";
    let grid = format!("{lets}{task}sweep {{ a: {list}\n b: {list}\n c: {list}\n sampling: grid }}\n");
    let (code, msg, _, _) = one_error(&grid);
    assert_eq!(code, taskseq::diag::Code::OutOfRange);
    assert!(msg.contains("at least 1000000000 samples, over the limit of 10000000"), "{msg}");
}

/// On the old code ten `let`s, each a list of ten copies of the one before, took all the
/// memory (10^10 values); a chain of 45,000 `let`s overflowed the stack.
#[test]
fn copies_and_chains_of_constants_are_bounded() {
    let mut text = String::from("robot generic { dof: 2 }\nlet a = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n");
    for (prev, name) in ["a", "b", "c", "d", "e", "f", "g", "h", "i"].windows(2).map(|w| (w[0], w[1])) {
        text.push_str(&format!("let {name} = [{}]\n", [prev; 10].join(", ")));
    }
    text.push_str("task j = joint(j: 1, target: 0.5)\nstack [j]\nexpect final_joint(1) < i\n");
    let (code, msg, _, help) = one_error(&text);
    assert_eq!(code, taskseq::diag::Code::OutOfRange);
    assert!(msg.contains("more than 1048576 numbers, names and lists"), "{msg}");
    assert!(help.unwrap().contains("each use of a `let` copies its value"));

    let mut chain = String::from("robot generic { dof: 2 }\ntask j = joint(j: 1, target: c0)\nstack [j]\n");
    for i in 0..45_000 {
        chain.push_str(&format!("let c{i} = c{}\n", i + 1));
    }
    chain.push_str("let c45000 = 0.5\n");
    let errors: Vec<_> = check_text(&chain).into_iter().filter(|d| d.is_error()).collect();
    assert!(!errors.is_empty() && errors.iter().all(|d| d.code == taskseq::diag::Code::OutOfRange), "{errors:#?}");
    assert!(errors[0].message.contains("constants nested more than 500 deep"), "{}", errors[0].message);
}

/// On the old code 63 parentheses around chains of 255 `+ 1` (a tree 16,000 deep) overflowed
/// the stack of `check` and `fmt`.
#[test]
fn an_expression_tree_too_deep_for_the_passes_is_refused() {
    let mut e = String::from("1");
    for _ in 0..63 {
        e = format!("({e}{})", " + 1".repeat(255));
    }
    let (code, msg, _, _) = one_error(&format!("robot generic {{ dof: 2 }}\nlet x = {e}\n"));
    assert_eq!(code, taskseq::diag::Code::TooDeep);
    assert!(msg.contains("expression nested more than 320 deep"), "{msg}");
    // A long chain of the kind people write still parses.
    let chain = format!("robot generic {{ dof: 2 }}\nlet x = 1{}\nrun {{ max_steps: x }}\n", " + 1".repeat(250));
    assert!(check_text(&chain).iter().all(|d| !d.is_error()));
}

/// A random displacement is counted in iterations (`duration / dt`): 1e300 s would have
/// wrapped the iteration it ends at.
#[test]
fn a_random_displacement_longer_than_any_run_is_refused() {
    let text = "import std.gantry\nimport std.moments\nstack [eG, eAlpha, eR, eZ]\n\
                lookahead { strategy: random(amplitude: 0.1, duration: 1e300 s) }\n";
    let (code, msg, at, _) = one_error(text);
    assert_eq!((code, at.as_str()), (taskseq::diag::Code::OutOfRange, "1e300 s"));
    assert!(msg.contains("iterations, over the limit of 10000000"), "{msg}");
    // Numbers a message shows are short: an exponent, not 300 digits.
    assert!(msg.contains("(1e300 s / 0.04 s) is 2.5e301 iterations"), "{msg}");
    let seed = "import std.gantry\nimport std.moments\nstack [eG, eAlpha, eR, eZ]\nrun { seed: 1e300 }\n";
    let (code, msg, _, _) = one_error(seed);
    assert_eq!(code, taskseq::diag::Code::OutOfRange);
    assert!(msg.contains("`seed` is"), "{msg}");
}
