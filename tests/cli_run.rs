//! `taskseq run` as a user drives it: exit codes, JSON, traces, overrides, determinism.

mod common;

use common::taskseq;

fn tmp(name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("taskseq-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name).to_string_lossy().to_string()
}

#[test]
fn exit_codes_follow_the_expects() {
    assert_eq!(taskseq(&["run", "scripts/generic_limits.task"]).0, 0);
    // Too short a budget: `expect converged` fails.
    let (code, out, _) = taskseq(&["run", "scripts/generic_limits.task", "--steps", "10"]);
    assert_eq!(code, 1);
    assert!(out.contains("outcome: budget exhausted after 10 iterations"), "{out}");
    assert!(out.contains("FAIL expect converged"), "{out}");
    assert_eq!(taskseq(&["run", "no/such.task"]).0, 2);
    assert_eq!(taskseq(&["run", "scripts/generic_limits.task", "--variant", "nope"]).0, 2);
    assert_eq!(taskseq(&["run", "scripts/generic_limits.task", "--set", "nothing"]).0, 2);
    assert_eq!(taskseq(&["run", "tests/golden/check/five_mistakes.task"]).0, 1);
}

#[test]
fn before_counts_only_the_events_ahead_of_the_first_of_a_kind() {
    // Experiment C's own run: eR out at it 4, eα at 5, the look-ahead at 54, eα back at 138.
    let script = std::fs::read_to_string("scripts/experiment_c.task").unwrap();
    let base = &script[..script.find("// The convergence domain").unwrap()];
    let path = tmp("before.task");
    let expects = [
        ("expect event remove(eR, before: lookahead_start) == 1", true),
        ("expect event pushback(eAlpha, before: lookahead_start) == 0", true),
        ("expect event pushback(eAlpha, before: fallback) == 1", true), // no climb: all count
        ("expect event lookahead_start(before: pushback) == 1", true),
        ("expect no event remove(eR, before: lookahead_start)", false),
        ("expect event pushback(eAlpha, before: lookahead_start)", false),
    ];
    let lines: Vec<&str> = expects.iter().map(|(e, _)| *e).collect();
    std::fs::write(&path, format!("{base}\n{}\n", lines.join("\n"))).unwrap();
    let (_, out, err) = taskseq(&["run", &path, "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}{err}"));
    for (text, pass) in expects {
        let got = v["expects"].as_array().unwrap().iter().find(|x| x["text"] == text.trim_start_matches("expect "));
        let got = got.unwrap_or_else(|| panic!("{text} not reported: {out}"));
        assert_eq!(got["pass"], pass, "{text}: {got}");
    }
}

#[test]
fn set_overrides_a_constant() {
    let (code, out, _) = taskseq(&["run", "scripts/generic_stack_change.task", "--format", "json"]);
    assert_eq!(code, 0);
    let base: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (_, out, _) = taskseq(&["run", "scripts/generic_stack_change.task", "--format", "json", "--set", "lambda=3"]);
    let fast: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(fast["iterations"].as_u64() < base["iterations"].as_u64(), "a larger gain converges sooner");
    let (code, _, err) = taskseq(&["run", "scripts/generic_stack_change.task", "--set", "lamda=3"]);
    assert_eq!(code, 2);
    assert!(err.contains("did you mean `lambda`?"), "{err}");
}

#[test]
fn json_summary_has_outcome_stack_and_expects() {
    let (code, out, _) = taskseq(&["run", "scripts/experiment_c.task", "--variant", "classical", "--format", "json"]);
    assert_eq!(code, 0, "the classical variant's own expect (failure) holds");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["outcome"], "failed");
    assert_eq!(v["reason"], "joint_limit");
    assert!(v["iterations"].as_u64().unwrap() > 0);
    assert_eq!(v["stack"], serde_json::json!(["eG", "eAlpha", "eR", "eZ"]));
    assert_eq!(v["expects"][0]["pass"], true);
}

#[test]
fn traces_load_as_json_lines_and_as_csv() {
    let jl = tmp("servo.jsonl");
    let (code, out, _) = taskseq(&["run", "scripts/experiment_c.task", "--trace", &jl, "--format", "json"]);
    assert_eq!(code, 0);
    let iterations = serde_json::from_str::<serde_json::Value>(&out).unwrap()["iterations"].as_u64().unwrap() as usize;
    let text = std::fs::read_to_string(&jl).unwrap();
    let mut lines: Vec<serde_json::Value> =
        text.lines().map(|l| serde_json::from_str(l).expect("one JSON object per line")).collect();
    // A header line first, the outcome last.
    let header = lines.remove(0);
    assert_eq!(header["schema"], 2);
    assert_eq!(header["script"], "scripts/experiment_c.task");
    assert_eq!(header["stack"], serde_json::json!(["eG", "eAlpha", "eR", "eZ"]));
    assert_eq!(header["joints"]["q_min"].as_array().unwrap().len(), 6);
    assert_eq!(header["rho"].as_f64(), Some(0.05));
    let end = lines.pop().unwrap();
    assert_eq!(end["end"]["outcome"], "converged");
    assert_eq!(end["end"]["iterations"].as_u64(), Some(iterations as u64));
    let rows = lines;
    // One row per iteration, and the final (converged) state.
    assert_eq!(rows.len(), iterations + 1);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["it"].as_u64(), Some(i as u64));
        for key in ["t", "q", "qd", "stack", "tasks", "constraints", "events"] {
            assert!(!r[key].is_null(), "row {i} has no `{key}`");
        }
        assert_eq!(r["q"].as_array().unwrap().len(), 6);
        assert_eq!(r["camera"].as_array().unwrap().len(), 6, "row {i}: the camera pose");
        assert_eq!(r["image"].as_array().unwrap().len(), 4, "row {i}: the four dots in the image");
        assert!(r["tasks"].as_array().unwrap().iter().all(|t| t["norm"].as_f64().is_some_and(f64::is_finite)));
    }
    assert!(rows.iter().any(|r| r["events"].as_array().unwrap().iter().any(|e| e["kind"] == "lookahead_start")));
    let looking = rows.iter().filter(|r| r["lookahead"]["norm"].as_f64().is_some()).count();
    assert!(looking > 10, "the look-ahead task's error while it runs ({looking} rows)");
    let removal =
        rows.iter().flat_map(|r| r["events"].as_array().unwrap().clone()).find(|e| e["kind"] == "remove").unwrap();
    assert!(removal["criteria"].as_array().unwrap().len() >= 2, "a removal carries the criteria of every candidate");

    let csv = tmp("servo.csv");
    assert_eq!(taskseq(&["run", "scripts/experiment_c.task", "--trace", &csv]).0, 0);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + rows.len(), "one header and one row per iteration");
    let width = lines[0].split(',').count();
    assert!(lines[0].starts_with("it,t,q1,q2,q3,q4,q5,q6,qd1"));
    assert!(
        lines[1..].iter().all(|l| !l.contains('"') && l.split(',').count() == width),
        "every row has the header's columns"
    );
}

#[test]
fn the_same_script_gives_the_same_trace_byte_for_byte() {
    let (a, b) = (tmp("a.jsonl"), tmp("b.jsonl"));
    taskseq(&["run", "scripts/experiment_a.task", "--trace", &a]);
    taskseq(&["run", "scripts/experiment_a.task", "--trace", &b]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// Issue 20: a run that converges at iteration N converged under `--steps N` (it said
/// "budget exhausted"), and still runs out under N − 1.
#[test]
fn a_budget_of_exactly_the_convergence_iteration_converges() {
    let json = |steps: &str| {
        let (_, out, _) = taskseq(&["run", "scripts/generic_limits.task", "--format", "json", "--steps", steps]);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        (v["outcome"].as_str().unwrap().to_string(), v["iterations"].as_u64().unwrap())
    };
    let (outcome, n) = json("2000");
    assert_eq!(outcome, "converged");
    assert_eq!(json(&n.to_string()), ("converged".to_string(), n));
    assert_eq!(json(&(n - 1).to_string()), ("budget_exhausted".to_string(), n - 1));
}

/// Issue 20: tasks with an empty stack are not "converged" (the task was 0.3 from its goal).
#[test]
fn an_empty_stack_does_not_converge_its_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("nostack.task");
    let text = "robot generic { dof: 1\n q_min: [-1]\n q_max: [1]\n start: [0] }\n\
                task a = linear(A: [[1]], b: [0.3]) gain 1 tol 1e-6\nstack []\nrun { dt: 10 ms, max_steps: 50 }\n";
    std::fs::write(&script, text).unwrap();
    let (_, out, err) = taskseq(&["run", &script.to_string_lossy()]);
    assert!(!out.contains("outcome: converged"), "{out}{err}");
    assert!(out.contains("budget exhausted"), "{out}{err}");
}

/// Issue 20: `plot --steps 0` is refused as `run --steps 0` is.
#[test]
fn plot_refuses_a_budget_of_zero() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("p").to_string_lossy().to_string();
    let (code, _, err) = taskseq(&["plot", "scripts/generic_limits.task", "--steps", "0", "--out", &out_dir]);
    assert_eq!(code, 2, "{err}");
    assert!(!dir.path().join("p").exists());
}

/// A budget over the limit is refused before the run, as the script's `max_steps` is.
#[test]
fn a_budget_over_the_limit_is_refused() {
    let over = (taskseq::check::MAX_STEPS + 1).to_string();
    let (code, out, err) = taskseq(&["run", "scripts/generic_limits.task", "--steps", &over]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("over the limit"), "{err}");
}

/// Issue 20 (found by the fuzz): a joint limit near 1e308 made the joint-limit cost
/// infinite; the run went on deciding on infinity and its trace failed on `inf`. It now
/// ends at once as a numeric failure pointing at the constraint.
#[test]
fn an_infinite_constraint_cost_is_a_numeric_failure() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("huge.task");
    let text = std::fs::read_to_string("scripts/generic_limits.task")
        .unwrap()
        .replace("q_min: [-1, -1, -1]", "q_min: [-0.50011e308, -1, -1]");
    std::fs::write(&script, text).unwrap();
    let (code, out, err) = taskseq(&["run", &script.to_string_lossy(), "--format", "json"]);
    assert_eq!(code, 1, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["outcome"], "failed", "{out}");
    assert_eq!(v["code"], "R0301", "{out}");
    assert!(v["message"].as_str().unwrap().contains("limits"), "{out}");
}

/// Found by a hostile probe: `dt: 1e300 s` checked clean and the run printed 300-digit
/// times (`dt: 1.7e308 s` made `t` infinite); a period over a minute is refused, and the
/// message shows the number as written.
#[test]
fn a_period_past_a_minute_is_refused_with_the_number_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("dt.task");
    let text = "robot generic { dof: 1\n q_min: [-1]\n q_max: [1]\n start: [0] }\n\
                task a = linear(A: [[1]], b: [0.3]) gain 1 tol 1e-6\nstack [a]\nrun { dt: 1e300 s, max_steps: 50 }\n";
    std::fs::write(&script, text).unwrap();
    let (code, _, err) = taskseq(&["check", &script.to_string_lossy()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("value 1e300 out of range: must lie in (0, 60]"), "{err}");
    let (code, _, err) = taskseq(&["fmt", "--write", ""]);
    assert_eq!(code, 2);
    assert!(err.contains("the path is empty"), "{err}");
}

/// Found by a hostile probe: a file name with terminal escape codes was echoed raw by
/// `check` and `sweep` of a missing file, by `plot`'s refusals, by a bad `--shard` and by
/// the sweep table's header; `plot` of a missing trace said "not a regular file".
#[test]
fn no_command_echoes_a_terminal_escape_code() {
    let dir = tempfile::tempdir().unwrap();
    let hostile = dir.path().join("esc\u{1b}[31mRED.task");
    std::fs::copy("scripts/experiment_a.task", &hostile).unwrap();
    let h = hostile.to_string_lossy().to_string();
    let missing = dir.path().join("nof\u{1b}[31mX").to_string_lossy().to_string();
    let cases: Vec<Vec<String>> = vec![
        vec!["check".into(), format!("{missing}.task")],
        vec!["sweep".into(), format!("{missing}.task")],
        vec!["plot".into(), format!("{missing}.csv")],
        vec!["plot".into(), format!("{missing}.jsonl")],
        vec!["sweep".into(), h.clone(), "--shard".into(), "\u{1b}[31m".into()],
        vec!["sweep".into(), h, "--samples".into(), "2".into(), "--variant".into(), "base".into()],
    ];
    for args in cases {
        let (_, out, err) = taskseq(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(!out.contains('\u{1b}') && !err.contains('\u{1b}'), "{args:?}: {out}{err}");
        assert!(out.contains("\\x1b") || err.contains("\\x1b"), "{args:?}: {out}{err}");
    }
    let (code, _, err) = taskseq(&["plot", &format!("{missing}.jsonl")]);
    assert_eq!(code, 2);
    assert!(err.contains("No such file"), "{err}");
}
