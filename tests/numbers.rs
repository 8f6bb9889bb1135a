//! No output holds NaN, Infinity or `null` where a number belongs: protected tasks have no
//! rank, overflowing user numbers end the run as a coded `numeric` failure, unbounded
//! predictions are told in words.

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
    let mut start = planned.plan.start.clone();
    start[5] = 7.0;
    let header = taskseq::report::trace::header(&planned.plan, "out.task");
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
    let text = std::fs::read_to_string("scripts/experiment_a.task").unwrap().replace("horizon: 400 ms", "horizon: 400");
    let p = script(&dir, "a.task", &text);
    let (_, _, err) = taskseq(&["check", "--color", "never", &p]);
    assert!(err.contains("warning[W0007]: remove.horizon `400` has no unit: it is 400 s"), "{err}");
    let t = dir.path().join("t.jsonl").to_string_lossy().to_string();
    let (_, json, _) = taskseq(&["run", &p, "--format", "json", "--trace", &t]);
    assert_no_nulls(&json, "summary");
    let trace = std::fs::read_to_string(&t).unwrap();
    assert_no_nulls(&trace, "trace");
    assert!(trace.contains("unbounded"), "an unbounded prediction is told in words");
    let (_, text, _) = taskseq(&["run", &p]);
    assert!(!text.contains("inf ") && !text.contains("NaN"), "{text}");
}
