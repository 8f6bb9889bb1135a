//! The trace header is finite JSON: `rho` is absent (not `null`) without a joint-limit
//! constraint, `camera` on a generic robot, the only `null`s are the limits of a joint that
//! has none (the README's documented exception, which the joints figure reads), and
//! `taskseq plot` draws both.

use taskseq::plot;
use taskseq::runtime::RunOptions;
use taskseq::session::Session;

fn header_and_trace(path: &std::path::Path) -> (serde_json::Value, plot::Trace) {
    let script = path.to_string_lossy();
    let mut s = Session::new();
    s.load_path(&script).unwrap();
    let run =
        s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap_or_else(|d| panic!("{:?}", d.0));
    let header = taskseq::report::trace::header(&run.plan, &script);
    let text = taskseq::report::trace::jsonl(&header, &run.result).expect("finite numbers");
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    (first, plot::parse(&text).expect("plot reads it"))
}

/// Where a `null` is in a JSON value, as `a.b[2]` paths.
fn nulls(v: &serde_json::Value, at: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(at.to_string()),
        serde_json::Value::Array(xs) => xs.iter().enumerate().for_each(|(i, x)| nulls(x, &format!("{at}[{i}]"), out)),
        serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| nulls(x, &format!("{at}.{k}"), out)),
        _ => {}
    }
}

#[test]
fn without_a_joint_limit_constraint_the_header_has_no_rho_and_no_null() {
    let (header, trace) = header_and_trace(std::path::Path::new("scripts/servo.task"));
    assert!(header.get("rho").is_none(), "rho is omitted, not null: {header}");
    let mut found = vec![];
    nulls(&header, "", &mut found);
    assert!(found.is_empty(), "nulls in the header: {found:?}");
    assert_eq!(trace.header.rho, None);
    assert_eq!(plot::figures(&trace).unwrap().len(), 7);
}

#[test]
fn the_only_nulls_are_the_limits_of_a_joint_without_limits() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("free.task");
    let text = "robot generic { dof: 2 }\ntask a = joint(j: 1, target: 0.5)\nstack [a]\nrun { max_steps: 300 }\n";
    std::fs::write(&path, text).unwrap();
    let (header, trace) = header_and_trace(&path);
    assert!(header.get("rho").is_none() && header.get("camera").is_none(), "{header}");
    let mut found = vec![];
    nulls(&header, "", &mut found);
    let want = [".joints.q_max[0]", ".joints.q_max[1]", ".joints.q_min[0]", ".joints.q_min[1]"];
    assert_eq!(found, want, "nulls only for the missing limits");
    let joints = plot::figures(&trace).unwrap().into_iter().find(|f| f.name == "joints").unwrap();
    assert!(
        joints.svg.contains("q1 (no limits: its travel)"),
        "the joints figure scales an unlimited joint by its travel"
    );
}
