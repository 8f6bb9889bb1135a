//! The QP check and the HQP resolution in a run: settings, events once per episode, the
//! trace field, enforce keeping a limit the stack's command crosses, the HQP as the law.

mod common;

use common::taskseq;
use taskseq::compile::{QpMode, Resolution};
use taskseq::diag::Code;
use taskseq::runtime::{EventKind, Failure, Outcome, RunOptions};
use taskseq::session::{Run, Session};

fn run_with(script: &str, opts: RunOptions) -> Run {
    let mut s = Session::new();
    s.load_text("qp.task", script);
    s.run(None, &[], &RunOptions { trace: true, ..opts }).unwrap_or_else(|d| panic!("{:?}", d.0))
}

fn run(script: &str) -> Run {
    run_with(script, RunOptions::default())
}

/// Joint 1 is sent past its upper limit 1; joint 2 to a reachable value.
const PAST_THE_LIMIT: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
    task t1 = joint(j: 1, target: 1.5) gain 2 tol 1e-4
    task t2 = joint(j: 2, target: 0.5) gain 2 tol 1e-4
    stack [t1, t2]
    remove off
    pushback off
    lookahead off
    run { dt: 40 ms, max_steps: 100 }
    QP";

#[test]
fn monitor_names_the_limit_once_and_the_run_still_crosses_it() {
    let r = run(&PAST_THE_LIMIT.replace("QP", "qp_check { mode: monitor }"));
    assert!(matches!(r.result.outcome, Outcome::Failed { reason: Failure::JointLimit, .. }), "{:?}", r.result.outcome);
    let qp: Vec<_> = r.result.events.iter().filter(|e| e.kind == EventKind::QpCorrect).collect();
    assert_eq!(qp.len(), 1, "one event for the episode: {qp:?}");
    assert!(qp[0].why.contains("`q1 ≤ q_max`"), "{}", qp[0].why);
    let stats = r.result.qp.as_ref().expect("the check's counts");
    assert_eq!(stats.corrected, 1, "{stats:?}");
    // Monitor applies the stack's command: the trace's qd is the law's, the QP's differs.
    let last = r.result.trace.last().unwrap();
    let row = last.qp.as_ref().expect("a qp field when the check is on");
    assert_eq!(row.verdict, "corrected");
    assert!(row.feasible && row.distance > 0.0);
    assert!(row.active.iter().any(|a| a == "q1 ≤ q_max"), "{:?}", row.active);
}

#[test]
fn enforce_keeps_the_limit_and_the_other_task_converges() {
    let r = run(&PAST_THE_LIMIT.replace("QP", "qp_check { mode: enforce }"));
    assert_eq!(r.result.outcome, Outcome::BudgetExhausted, "t1 cannot converge, nothing is crossed");
    assert!(r.result.final_q[0] <= 1.0 && r.result.final_q[0] > 0.999, "{:?}", r.result.final_q);
    assert!((r.result.final_q[1] - 0.5).abs() < 1e-3, "{:?}", r.result.final_q);
    let n = r.result.events.iter().filter(|e| e.kind == EventKind::QpCorrect).count();
    assert_eq!(n, 1, "the episode lasts from the first correction to the end");
    assert!(r.result.qp.as_ref().unwrap().corrected > 10);
}

#[test]
fn the_command_line_overrides_the_script() {
    let script = PAST_THE_LIMIT.replace("QP", "");
    let off = run(&script);
    assert!(off.result.qp.is_none() && off.result.trace.iter().all(|r| r.qp.is_none()));
    let on = run_with(&script, RunOptions { qp_check: Some(QpMode::Enforce), ..Default::default() });
    assert_eq!(on.result.outcome, Outcome::BudgetExhausted);
    // Until the limit is near, monitor and off apply the same command, bit for bit.
    let mon = run_with(&script, RunOptions { qp_check: Some(QpMode::Monitor), ..Default::default() });
    assert_eq!(mon.result.iterations, off.result.iterations);
    for (a, b) in mon.result.trace.iter().zip(&off.result.trace) {
        assert_eq!(a.qd, b.qd, "it {}", a.it);
    }
}

/// A redundant robot far from its limits: three tasks on four joints.
const FREE: &str = "robot generic { dof: 4, q_min: [-9, -9, -9, -9], q_max: [9, 9, 9, 9], start: [0.1, 0.2, 0.3, 0.4] }
    task sum = linear(A: [[1, 1, 1, 1]], b: [1.0]) gain 1 tol 1e-6
    task diff = linear(A: [[1, -1, 0, 0]], b: [0.2]) gain 1 tol 1e-6
    task last = joint(j: 4, target: 0.1) gain 1 tol 1e-6
    constraint limits = joint_limits(rho: 0.1) threshold 1
    stack [sum, diff, last]
    remove off
    pushback off
    lookahead off
    run { dt: 40 ms, max_steps: 400 }
    RES";

#[test]
fn with_no_active_limit_the_hqp_resolution_is_the_law() {
    let paper = run(&FREE.replace("RES", ""));
    let hqp = run(&FREE.replace("RES", "resolution { method: hqp }"));
    assert_eq!(hqp.plan.resolution, Resolution::Hqp);
    assert_eq!(paper.result.outcome, Outcome::Converged);
    assert_eq!(hqp.result.iterations, paper.result.iterations);
    for (a, b) in hqp.result.trace.iter().zip(&paper.result.trace) {
        for (x, y) in a.qd.iter().zip(&b.qd) {
            assert!((x - y).abs() < 1e-6, "it {}: {:?} vs {:?}", a.it, a.qd, b.qd);
        }
    }
}

#[test]
fn the_hqp_resolution_keeps_the_limit_the_law_crosses() {
    let script = PAST_THE_LIMIT.replace("QP", "");
    let hqp = run_with(&script, RunOptions { resolution: Some(Resolution::Hqp), ..Default::default() });
    assert_eq!(hqp.result.outcome, Outcome::BudgetExhausted, "{:?}", hqp.result.outcome);
    assert!(hqp.result.final_q[0] <= 1.0);
    assert!((hqp.result.final_q[1] - 0.5).abs() < 1e-3, "t2 still converges: {:?}", hqp.result.final_q);
}

#[test]
fn settings_compile_and_the_old_qp_block_points_at_qp_check() {
    let with = |block: &str| {
        let mut s = Session::new();
        s.load_text("qp.task", &FREE.replace("RES", block));
        s.plan(None, &[])
    };
    let p = with("qp_check { mode: enforce, margin: 2 cm, max_iter: 80, tol_feas: 1e-8 }").unwrap().value;
    assert_eq!(p.qp_check.mode, QpMode::Enforce);
    assert!((p.qp_check.margin - 0.02).abs() < 1e-12);
    assert_eq!((p.qp_check.max_iter, p.qp_check.tol_feas, p.qp_check.tol_gap), (80, 1e-8, 1e-9));
    assert_eq!(with("").unwrap().value.qp_check.mode, QpMode::Off);
    assert_eq!(with("qp_check { margin: 5 mm }").unwrap().value.qp_check.mode, QpMode::Monitor);
    assert_eq!(with("resolution { method: hqp_layers }").unwrap().value.resolution, Resolution::HqpLayers);
    let Err(bad) = with("qp_check { mode: sometimes }") else { panic!("an unknown mode checks") };
    assert!(bad.0.iter().any(|d| d.code == Code::WrongType || d.code == Code::UnknownKind), "{:?}", bad.0);
    let Err(old) = with("qp { tol: 1e-6 }") else { panic!("the qp block checks") };
    let d = old.0.iter().find(|d| d.code == Code::UnknownKind).expect("an error for `qp`");
    assert!(d.help.as_deref().unwrap_or("").contains("qp_check"), "{d:?}");
}

#[test]
fn the_flags_of_run_and_the_summary() {
    let (code, out, err) =
        taskseq(&["run", "scripts/generic_limits.task", "--qp-check", "monitor", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["qp"]["checked"], v["iterations"]);
    let (code, out, _) = taskseq(&["run", "scripts/generic_limits.task", "--resolution", "hqp"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("resolution: hqp"), "{out}");
    assert_eq!(taskseq(&["run", "scripts/generic_limits.task", "--qp-check", "sometimes"]).0, 2);
}

/// The case: three tasks on three joints, `v_max` binding the second level. At
/// `q = 0` the lexicographic optimum is [0.4, 0.1, 0.6]: the sum 1.1, `qd3` as near 1 as
/// 0.6 allows, then `qd1 − qd2 = 0.3`.
const BINDING: &str = "robot generic { dof: 3, q_min: [-9, -9, -9], q_max: [9, 9, 9], v_max: 0.6, start: [0, 0, 0] }
    task sum = linear(A: [[1, 1, 1]], b: [1.1]) gain 1 tol 1e-6
    task third = linear(A: [[0, 0, 1]], b: [1.0]) gain 1 tol 1e-6
    task diff = linear(A: [[1, -1, 0]], b: [0.3]) gain 1 tol 1e-6
    stack [sum, third, diff]
    run { dt: 10 ms, max_steps: 5 }
    resolution { method: hqp }
    QP";

#[test]
fn the_hqp_with_a_binding_limit_gives_the_exact_optimum_even_at_tight_tolerances() {
    for block in ["", "qp_check { tol_feas: 1e-12, tol_gap: 1e-12 }"] {
        let r = run(&BINDING.replace("QP", block));
        let first = &r.result.trace[0];
        for (got, want) in first.qd.iter().zip([0.4, 0.1, 0.6]) {
            assert!((got - want).abs() < 1e-12, "{block}: qd = {:?}", first.qd);
        }
        let h = first.hqp.as_ref().expect("an hqp field under the hqp resolution");
        assert_eq!(h.steps, ["closed", "active_set", "closed", "no_freedom"], "{block}");
        assert!(h.feasible && h.unsolved.is_empty() && h.active == ["qd3 ≤ v_max"], "{block}: {h:?}");
        assert!(!r.result.events.iter().any(|e| e.kind == EventKind::QpUnsolved), "{block}");
        assert_eq!(r.result.hqp.as_ref().map(|s| (s.resolved, s.unsolved)), Some((5, 0)));
    }
}

#[test]
fn a_level_the_hqp_does_not_solve_is_an_event_a_trace_field_and_in_the_outcome() {
    let script = BINDING
        .replace("QP", "qp_check { max_iter: 1 }\n expect event qp_unsolved\n expect events(kind: qp_unsolved) == 1");
    let r = run(&script);
    let unsolved: Vec<_> = r.result.events.iter().filter(|e| e.kind == EventKind::QpUnsolved).collect();
    assert_eq!(unsolved.len(), 1, "one event for the episode: {unsolved:?}");
    assert_eq!(unsolved[0].task.as_deref(), Some("third"));
    assert!(
        unsolved[0].why.contains("level 2 of 4") && unsolved[0].why.contains("max_iterations"),
        "{}",
        unsolved[0].why
    );
    for row in &r.result.trace {
        let h = row.hqp.as_ref().expect("an hqp field");
        assert_eq!(h.unsolved.len(), 1, "it {}: {h:?}", row.it);
        assert_eq!(
            (h.unsolved[0].level, h.unsolved[0].task.as_deref(), h.unsolved[0].status),
            (2, Some("third"), "max_iterations")
        );
        assert!(row.qd.iter().any(|x| *x != 0.0), "not a silent zero: {:?}", row.qd);
    }
    let stats = r.result.hqp.as_ref().expect("the hierarchy's counts");
    assert_eq!((stats.resolved, stats.unsolved, stats.unsolved_levels), (5, 5, 5));
    assert!(r.expects.iter().all(|e| e.pass), "{:?}", r.expects);
    let text = taskseq::report::text(&taskseq::source::SourceMap::new(), &r.plan, &r.result, &r.expects);
    assert!(text.contains("the HQP left a level unsolved in 5 of 5 iterations"), "{text}");
}

/// obstacle.task with a clearance margin of 50 cm, the ball about 20 cm away: keeping the
/// margin after one period of 40 ms needs more than any speed the joints have.
fn conflicting_rows(opts: RunOptions) -> Run {
    let text = std::fs::read_to_string("scripts/obstacle.task")
        .expect("obstacle.task")
        .replace("run { max_steps: 800 }", "run { max_steps: 3 }\nqp_check { mode: monitor, margin: 50 cm }");
    let mut s = Session::new();
    s.load_text("scripts/conflict.task", &text);
    s.run(None, &[], &RunOptions { trace: true, ..opts }).unwrap_or_else(|d| panic!("{:?}", d.0))
}

#[test]
fn rows_in_conflict_are_qp_infeasible_in_the_check_and_in_the_hqp() {
    let r = conflicting_rows(RunOptions::default());
    let infeasible: Vec<_> = r.result.events.iter().filter(|e| e.kind == EventKind::QpInfeasible).collect();
    assert_eq!(infeasible.len(), 1, "one event for the episode: {:?}", r.result.events);
    assert!(infeasible[0].why.contains("clearance to `ball1` ≥ margin"), "{}", infeasible[0].why);
    let row = r.result.trace[0].qp.as_ref().expect("a qp field");
    assert_eq!(row.verdict, "infeasible");
    assert!(!row.feasible && row.conflict.iter().any(|c| c == "clearance to `ball1` ≥ margin"), "{row:?}");
    assert!(r.result.qp.as_ref().unwrap().infeasible > 0);

    let h = conflicting_rows(RunOptions { resolution: Some(Resolution::Hqp), ..Default::default() });
    let infeasible: Vec<_> = h.result.events.iter().filter(|e| e.kind == EventKind::QpInfeasible).collect();
    assert!(!infeasible.is_empty(), "{:?}", h.result.events);
    assert!(infeasible.iter().any(|e| e.why.contains("the hierarchy loosens them")), "{infeasible:?}");
    let row = h.result.trace[0].hqp.as_ref().expect("an hqp field");
    assert!(!row.feasible && row.relaxed.iter().any(|c| c == "clearance to `ball1` ≥ margin"), "{row:?}");
    assert_eq!(h.result.hqp.as_ref().map(|s| s.loosened), Some(h.result.trace.len()));
}

#[test]
fn a_joint_held_on_its_limit_by_the_exact_hqp_does_not_round_past_it() {
    // The exact optimum holds joint 6 on its row; what the transition's tail adds after it
    // put q6 an ulp past 1.5901 rad at it 601 before the rows kept a nanoradian inside.
    // (B as it was when the defect showed: layer 2's horizon 550 ms)
    let text = std::fs::read_to_string("scripts/experiment_b.task").expect("experiment_b.task");
    assert!(text.contains("remove { horizon: 500 ms }"), "experiment B's remove block changed");
    let mut s = Session::new();
    s.load_text("experiment_b.task", &text.replace("remove { horizon: 500 ms }", "remove { horizon: 550 ms }"));
    let opts = RunOptions { resolution: Some(Resolution::HqpLayers), ..Default::default() };
    let r = s.run(None, &[], &opts).unwrap_or_else(|d| panic!("{:?}", d.0));
    assert_eq!(r.result.outcome, Outcome::Converged, "{:?}", r.result.outcome);
}
