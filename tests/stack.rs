//! The one stack authority: every edit and its invariants, the two bugs it fixed, and a
//! long run whose trace streams through a sink instead of memory.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use taskseq::runtime::stack::{Clock, Decision, LookaheadTask, Origin, Stack, StackError, Status};
use taskseq::runtime::{EventKind, RunOptions, TraceRow, TraceSink};
use taskseq::session::{Run, Session};

const C: Clock = Clock { it: 7, t: 0.28 };

/// Tasks a, b, c, d (d never pushed); constraints limits, occ; b protected.
fn stack() -> Stack {
    let names = ["a", "b", "c", "d"].map(String::from).to_vec();
    Stack::new(names, vec!["limits".into(), "occ".into()], vec![false, true, false, false], &[0, 1, 2])
}

fn remove(task: usize, by: usize) -> Decision {
    Decision::Remove {
        task,
        by,
        predicted: 0.3,
        threshold: 0.2,
        why: "predicted".into(),
        criteria: vec![],
        error: 1.0,
        joint: None,
    }
}

fn push_back(task: usize) -> Decision {
    Decision::PushBack { task, worst: 0.1, threshold: 0.2, why: "safe".into() }
}

fn ok(s: &Stack) {
    s.invariants().unwrap_or_else(|e| panic!("invariant broken: {e}"));
}

#[test]
fn push_remove_swap_up_down_keep_the_order_and_report_the_edit() {
    let mut s = stack();
    assert_eq!(s.status(3), Status::NeverPushed);
    let e = s.push(3, Origin::User, C).unwrap();
    assert_eq!((e.kind, e.task.as_deref(), e.it), (EventKind::Push, Some("d"), 7));
    assert_eq!(s.order(), &[0, 1, 2, 3], "pushed at the top (lowest priority)");
    assert_eq!(s.push(3, Origin::User, C), Err(StackError::AlreadyIn("d".into())));
    s.swap(0, 2, Origin::Scenario, C).unwrap();
    assert_eq!(s.order(), &[2, 1, 0, 3]);
    s.up(0, Origin::User, C).unwrap();
    assert_eq!(s.order(), &[2, 0, 1, 3]);
    s.down(2, Origin::User, C).unwrap();
    assert_eq!(s.order(), &[0, 2, 1, 3]);
    assert_eq!(s.up(0, Origin::User, C), Err(StackError::AtTop("a".into())));
    assert_eq!(s.down(3, Origin::User, C), Err(StackError::AtBottom("d".into())));
    let e = s.remove(1, Origin::User, C).unwrap();
    assert_eq!((e.kind, e.why.as_str(), e.by.as_deref()), (EventKind::Remove, "user: removed from the stack", None));
    assert_eq!(s.order(), &[0, 2, 3]);
    assert!(matches!(s.status(1), Status::TakenOut { origin: Origin::User, since: 7 }));
    assert_eq!(s.remove(1, Origin::User, C), Err(StackError::NotIn("b".into())));
    assert_eq!(s.swap(0, 1, Origin::User, C), Err(StackError::NotIn("b".into())));
    assert_eq!(s.push(9, Origin::User, C), Err(StackError::NoSuchTask(9)));
    ok(&s);
}

#[test]
fn layer_two_removals_fill_the_out_list_and_push_back_empties_it() {
    let mut s = stack();
    let e = s.apply(remove(0, 1), C).unwrap().unwrap();
    assert_eq!((e.kind, e.by.as_deref(), e.predicted), (EventKind::Remove, Some("occ"), Some(0.3)));
    s.apply(remove(2, 0), Clock { it: 9, t: 0.36 }).unwrap();
    assert_eq!(s.order(), &[1]);
    let outs: Vec<(usize, usize, usize)> = s.out().iter().map(|o| (o.task, o.by, o.since)).collect();
    assert_eq!(outs, vec![(0, 1, 7), (2, 0, 9)], "oldest first, with the constraint and the iteration");
    assert_eq!(s.removals().len(), 2);
    ok(&s);
    // A protected subtask is never removed; one not in the stack cannot be.
    assert_eq!(s.apply(remove(1, 0), C), Err(StackError::Protected("b".into())));
    assert_eq!(s.apply(remove(3, 0), C), Err(StackError::NotIn("d".into())));
    // Push-back only of what layer 2 removed; at the top.
    assert_eq!(s.apply(push_back(3), C), Err(StackError::NotRemovedByConstraint("d".into())));
    let e = s.apply(push_back(0), C).unwrap().unwrap();
    assert_eq!((e.kind, e.by.as_deref()), (EventKind::Pushback, Some("occ")));
    assert_eq!(s.order(), &[1, 0]);
    assert_eq!(s.out().len(), 1);
    ok(&s);
}

#[test]
fn nothing_to_remove_is_reported_once_per_stack() {
    let mut s = stack();
    let blocked = || Decision::NothingToRemove { by: 0, predicted: 0.3, threshold: 0.2, why: "all protected".into() };
    assert!(s.apply(blocked(), C).unwrap().is_some());
    assert!(s.apply(blocked(), C).unwrap().is_none(), "the same stack: no second event");
    s.swap(0, 2, Origin::Scenario, C).unwrap();
    assert!(s.apply(blocked(), C).unwrap().is_some(), "a swap is a new stack");
    s.remove(2, Origin::Scenario, C).unwrap();
    assert!(s.apply(blocked(), C).unwrap().is_some(), "a scenario remove is a new stack");
}

#[test]
fn a_script_removal_of_a_subtask_layer_two_removed_keeps_it_out_for_good() {
    let mut s = stack();
    s.apply(remove(0, 0), C).unwrap();
    let e = s.remove(0, Origin::Scenario, C).unwrap();
    assert!(e.why.contains("will not be put back"), "{}", e.why);
    assert!(s.out().is_empty(), "no longer layer 3's to put back");
    assert_eq!(s.apply(push_back(0), C), Err(StackError::NotRemovedByConstraint("a".into())));
    ok(&s);
    // A push by the script or a user still brings it back.
    s.push(0, Origin::Scenario, C).unwrap();
    assert!(s.contains(0));
    ok(&s);
}

#[test]
fn the_lookahead_task_sits_apart_and_marks_a_change() {
    let mut s = stack();
    assert!(!s.take_changed());
    let task = LookaheadTask {
        name: "e_art(q4)".into(),
        select: nalgebra::DMatrix::identity(1, 1),
        target: nalgebra::DVector::zeros(1),
        gain: 0.5,
        open_loop: None,
        started: 7,
        until: None,
        watched: 0,
    };
    s.apply(Decision::StartLookahead { task: task.clone(), why: "stuck".into() }, C).unwrap();
    assert!(s.take_changed(), "the law starts a transition");
    assert_eq!(s.names(), vec!["a", "b", "c", "e_art(q4)"], "the look-ahead task last");
    assert_eq!(s.order(), &[0, 1, 2], "not a subtask");
    let again = s.apply(Decision::StartLookahead { task, why: "stuck".into() }, C);
    assert_eq!(again, Err(StackError::LookaheadRunning("e_art(q4)".into())));
    let e = s.apply(Decision::StopLookahead { why: "progress".into() }, C).unwrap().unwrap();
    assert_eq!((e.kind, e.task.as_deref()), (EventKind::LookaheadStop, Some("e_art(q4)")));
    assert_eq!(s.apply(Decision::StopLookahead { why: "x".into() }, C), Err(StackError::NoLookahead));
}

fn run(script: &str) -> Run {
    let mut s = Session::new();
    s.load_text("stack.task", script);
    s.run(None, &[], &RunOptions::default()).unwrap_or_else(|d| panic!("{:?}", d.0))
}

/// `reach` aims inside joint 1's band: layer 2 removes it; `hold` is protected.
const BAND: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
    task hold = joint(j: 2, target: 0) gain 1 tol 1e-3
    task reach = joint(j: 1, target: 0.9) gain 1 tol 1e-3
    constraint limits = joint_limits(rho: 0.1) threshold 0.001
    stack [hold, reach]
    protect hold
    avoidance { kappa: 5 }
    remove { horizon: 200 ms }
    lookahead off
    run { dt: 40 ms, max_steps: 600 }
";

#[test]
fn layer_three_never_undoes_a_scenario_remove() {
    // Regression: the scenario's remove of a subtask layer 2 had removed left it in the
    // out-list, and layer 3 put it back once the threshold rose.
    let r = run(&format!(
        "{BAND} scenario {{ at 4 s: remove reach
                            at 8 s: set limits.threshold = 0.01 }}
         expect converged"
    ));
    let ev = &r.result.events;
    let removed = ev.iter().find(|e| e.kind == EventKind::Remove && e.by.is_some()).expect("layer 2 removes reach");
    let pop = ev
        .iter()
        .find(|e| e.kind == EventKind::Remove && e.why.starts_with("scenario: "))
        .expect("the scenario removes it, as the event its action is named");
    assert!(removed.it < pop.it);
    assert!(!ev.iter().any(|e| e.kind == EventKind::Pushback), "{ev:#?}");
    assert_eq!(r.result.final_stack, vec![0], "only hold is left");
    assert!(r.passed(), "{:?}", r.expects);
}

#[test]
fn a_scenario_swap_reports_nothing_to_remove_again() {
    // Regression: a swap did not clear the flag that keeps "nothing to remove" to one event
    // per stack.
    let r = run("robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
        task a = joint(j: 1, target: 0.95) gain 1 tol 1e-3
        task b = joint(j: 2, target: 0.95) gain 1 tol 1e-3
        constraint limits = joint_limits(rho: 0.1) threshold 0.001
        stack [a, b]
        protect a, b
        remove { horizon: 200 ms }
        lookahead off
        scenario { at 3 s: swap a b }
        run { dt: 40 ms, max_steps: 400 }");
    let blocked: Vec<usize> =
        r.result.events.iter().filter(|e| e.kind == EventKind::Remove && e.task.is_none()).map(|e| e.it).collect();
    assert_eq!(blocked.len(), 2, "one before the swap, one after: {blocked:?}");
    assert!(blocked[0] < 75 && blocked[1] == 75, "{blocked:?}");
}

/// Counts rows and keeps none.
struct Count(Arc<AtomicUsize>);

impl TraceSink for Count {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        let n = self.0.fetch_add(1, Ordering::Relaxed);
        assert_eq!(row.it, n, "rows arrive in order, one per iteration");
        Ok(())
    }
}

#[test]
fn step_returns_its_events_and_the_trace_streams_through_the_sink() {
    let mut s = Session::new();
    // No ladder: the long run below stays on the script's law to its budget's end.
    s.load_text("long.task", &format!("{BAND} scenario {{ at 80 ms: set hold.gain = 2 }} fallback off"));
    let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
    let opts = RunOptions { max_steps: Some(200), start: Some(vec![0.1, 0.0]), ..Default::default() };
    let mut runner = Session::runner(&planned, &opts).expect("world");
    assert_eq!(runner.state().q.as_slice(), &[0.1, 0.0], "the start override");
    let mut seen = vec![];
    loop {
        let step = runner.step();
        seen.extend(step.events.iter().map(|e| (e.it, e.kind)));
        if !step.running() {
            break;
        }
    }
    assert_eq!(seen.first(), Some(&(2, EventKind::Set)), "the scenario's set at it 2, from step()");
    let all: Vec<(usize, EventKind)> = runner.events().iter().map(|e| (e.it, e.kind)).collect();
    assert_eq!(seen, all, "the steps' events are the run's events");
    // A long run: every row goes to the sink, none stays in memory.
    let opts = RunOptions { max_steps: Some(20_000), ..Default::default() };
    let rows = Arc::new(AtomicUsize::new(0));
    let mut runner = Session::runner(&planned, &opts).expect("world");
    runner.set_sink(Some(Box::new(Count(rows.clone()))));
    let result = runner.run();
    assert!(result.trace.is_empty());
    assert_eq!(result.iterations, 20_000);
    assert_eq!(rows.load(Ordering::Relaxed), 20_000);
}

/// The ladder's restart (README, "When the layers stall"): what layer 2 removed comes back
/// in the script's order, a task the scenario pushed stays (at the end), one a user took out
/// stays out, and nothing is left out for layer 3.
#[test]
fn the_ladders_restart_puts_back_what_layer_two_removed_and_only_that() {
    let mut s = stack(); // [a, b, c], d never pushed
    s.apply(remove(0, 1), C).unwrap(); // layer 2 removes a
    s.push(3, Origin::Scenario, C).unwrap(); // the scenario pushes d
    s.remove(2, Origin::User, C).unwrap(); // a user takes c out
    assert_eq!(s.order(), &[1, 3]);
    let r = s.restarted(&[0, 1, 2]);
    assert_eq!(r.order(), &[0, 1, 3], "a back in the script's place, d kept, c still out");
    assert!(r.out().is_empty() && r.removals().is_empty());
    assert!(matches!(r.status(2), Status::TakenOut { .. }));
    assert!(r.is_protected(1), "protections carry over");
    r.invariants().unwrap();
}
