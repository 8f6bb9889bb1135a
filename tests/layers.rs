//! Layers 2–4 alone, on small scenes of a generic robot where the right answer is known.

use taskseq::runtime::{EventKind, Failure, Outcome, RunOptions};
use taskseq::session::{Run, Session};

fn run(script: &str) -> Run {
    let mut s = Session::new();
    s.load_text("layers.task", script);
    s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap_or_else(|d| panic!("{:?}", d.0))
}

/// A shipped script's text with `from` replaced by `to` (the replacement must happen: the
/// script changed otherwise).
fn script_with(name: &str, from: &str, to: &str) -> String {
    script_with_all(name, &[(from, to)])
}

/// The same with several replacements, each of which must happen.
fn script_with_all(name: &str, edits: &[(&str, &str)]) -> String {
    let path = format!("{}/scripts/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{name} no longer contains `{from}`");
        text = text.replace(from, to);
    }
    text
}

/// Figure 2 of the paper, by hand: three subtasks, one per joint; only joint 2 nears its
/// limit. Its task is the one whose velocity fights the avoidance force (C1' > 0, the
/// others 0) and whose null space kills that force (C2 = 0, the others |f|).
const FIG2: &str = "robot generic { dof: 3, q_min: [-1, -1, -1], q_max: [1, 1, 1], start: [0, 0, 0] }
    task t1 = joint(j: 1, target: 0.5) gain 1 tol 1e-4
    task t2 = joint(j: 2, target: 0.95) gain 1 tol 1e-4
    task t3 = joint(j: 3, target: -0.5) gain 1 tol 1e-4
    constraint limits = joint_limits(rho: 0.1) threshold 0.001
    stack [t1, t2, t3]
    remove { horizon: 200 ms, criterion: CRITERION }
    pushback off
    lookahead off
    run { dt: 40 ms, max_steps: 300 }";

#[test]
fn a_removal_picks_the_subtask_the_criteria_point_at() {
    for criterion in ["c1", "c2", "both"] {
        let r = run(&FIG2.replace("CRITERION", criterion));
        let removal = r.result.events.iter().find(|e| e.kind == EventKind::Remove).expect("a removal");
        assert_eq!(removal.task.as_deref(), Some("t2"), "criterion {criterion}");
        assert_eq!(removal.by.as_deref(), Some("limits"));
        assert!(removal.predicted.unwrap() > removal.threshold.unwrap(), "the prediction exceeds the threshold");
        let c = |name: &str| removal.criteria.iter().find(|c| c.task == name).expect("criteria of every candidate");
        let f = c("t1").c2; // |f|: t1's null space keeps the whole force
        assert!(f > 0.0);
        assert!(c("t2").c1 > 0.0 && (c("t2").c1 - f).abs() < 1e-9, "C1'(t2) = |f| for a unit Jacobian");
        assert!(c("t1").c1.abs() < 1e-12 && c("t3").c1.abs() < 1e-12);
        assert!(c("t2").c2 < 1e-12);
        assert!((c("t3").c2 - f).abs() < 1e-12);
        // Only one removal per iteration, and no second one: the freed DOF is enough.
        assert_eq!(r.result.events.iter().filter(|e| e.kind == EventKind::Remove).count(), 1);
    }
}

/// Two joints; `reach` aims inside joint 1's ρ band, `hold` (protected) keeps joint 2 still.
const BAND: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
    task hold = joint(j: 2, target: 0) gain 1 tol 1e-3
    task reach = joint(j: 1, target: 0.9) gain 1 tol 1e-3
    constraint limits = joint_limits(rho: 0.1) threshold 0.001
    stack [hold, reach]
    protect hold
    avoidance { kappa: 5 }
    remove { horizon: 200 ms }
";

#[test]
fn push_back_waits_while_the_segment_crosses_the_constraint_and_reinserts_when_it_clears() {
    let r = run(&format!(
        "{BAND}
         lookahead off
         scenario {{ at 8 s: set limits.threshold = 0.01 }}
         run {{ dt: 40 ms, max_steps: 600 }}
         expect converged"
    ));
    let ev = &r.result.events;
    let removed = ev.iter().find(|e| e.kind == EventKind::Remove).expect("reach is removed").it;
    let cleared = ev.iter().find(|e| e.kind == EventKind::Set).expect("the threshold is raised").it;
    let back = ev.iter().find(|e| e.kind == EventKind::Pushback).expect("reach goes back").it;
    assert!(removed < cleared && cleared <= back, "removed {removed}, cleared {cleared}, back {back}");
    assert!(back - cleared <= 2, "push-back right after the segment clears (it {back}, cleared at {cleared})");
    assert!(r.passed(), "reach converges once back: {:?}", r.expects);
    // While out, its segment [q, q − J⁺e] ends at 0.9, in the band: the cost there is above 0.001.
    assert_eq!(ev.iter().filter(|e| e.kind == EventKind::Pushback).count(), 1);
}

/// (`then: wait`: the subtask stays out after the stop, so a new local minimum starts the
/// look-ahead again.)
#[test]
fn look_ahead_starts_at_a_local_minimum_stops_on_the_window_rule_and_starts_again() {
    let r = run(&format!(
        "{BAND}
         lookahead {{
           when: [local_minimum]
           strategy: path(waypoints: [[0.2, 0], [0.6, 0]])
           stop: decreasing
           then: wait
           window: 5
           settle: 10
           min_duration: 10
         }}
         fallback off  // layer 4 alone: no ladder after 30 % of the budget
         run {{ dt: 40 ms, max_steps: 300 }}"
    ));
    let kinds: Vec<EventKind> = r
        .result
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Remove | EventKind::LookaheadStart | EventKind::LookaheadStop))
        .map(|e| e.kind)
        .collect();
    assert_eq!(
        &kinds[..4],
        &[EventKind::Remove, EventKind::LookaheadStart, EventKind::LookaheadStop, EventKind::LookaheadStart],
        "{kinds:?}"
    );
    let start = r.result.events.iter().find(|e| e.kind == EventKind::LookaheadStart).unwrap();
    assert!(start.why.starts_with("local minimum"), "{}", start.why);
    let stop = r.result.events.iter().find(|e| e.kind == EventKind::LookaheadStop).unwrap();
    assert!(stop.why.contains("decreasing over 5 iterations"), "{}", stop.why);
    // The window rule: over the 5 iterations before the stop, reach's error fell each time.
    let errs: Vec<f64> = r.result.trace[stop.it - 5..=stop.it].iter().map(|row| row.tasks[1].norm).collect();
    assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
    // While the look-ahead runs, the special task is at the top of the stack.
    let during = &r.result.trace[start.it + 1];
    assert_eq!(during.stack.last().map(String::as_str), Some("e_path"));
}

#[test]
fn a_remove_push_back_cycle_without_progress_is_a_dead_lock() {
    // The threshold is toggled: reach goes out, back, out … and never gets closer.
    let mut toggles = String::new();
    for k in 0..12 {
        let v = if k % 2 == 0 { "0.01" } else { "0.001" };
        toggles.push_str(&format!("at {} s: set limits.threshold = {v}\n", 3 + k));
    }
    let script = format!(
        "{BAND}
         pushback {{ delay: 5 }}
         lookahead {{ when: [deadlock], strategy: random(seed: 7, amplitude: 0.3, duration: 1 s), cycles: 3 }}
         scenario {{ {toggles} }}
         fallback off  // layer 4 alone: no ladder after 30 % of the budget
         run {{ dt: 40 ms, max_steps: 500 }}"
    );
    let r = run(&script);
    let ev = &r.result.events;
    let start = ev.iter().find(|e| e.kind == EventKind::LookaheadStart).expect("a dead-lock is detected");
    assert!(start.why.starts_with("dead-lock: reach removed 3 times by limits"), "{}", start.why);
    let removals = ev.iter().filter(|e| e.kind == EventKind::Remove && e.task.is_some() && e.it <= start.it).count();
    assert!(removals >= 3);
    let stop = ev.iter().find(|e| e.kind == EventKind::LookaheadStop).expect("the random displacement ends");
    assert_eq!(stop.it - start.it, 25, "1 s at 40 ms");
    // Seeded: the same displacement every run.
    let again = run(&script);
    assert_eq!(r.result.final_q, again.result.final_q);
}

/// Experiment C, where the wrist turns the long way round through several look-aheads:
/// every restart servoes the wrist towards the limit away from the one its removal crossed
/// (the upper one), even once the wrist is past the middle of its range — the side of (49)
/// comes from the crossed limit, not from where the joint is now — and the orientation α
/// the runner tracks never jumps by π on the way (it turns by ≈ 300° in all).
///
/// (With `lookahead { then: wait }`: eα waits for layer 3 after each stop by (35), so the
/// look-ahead restarts; by default it goes back at the stop, and there is one look-ahead.)
#[test]
fn experiment_c_restarts_the_look_ahead_towards_the_same_limit_and_alpha_stays_continuous() {
    let text = script_with("experiment_c.task", "  window: 5", "  then: wait\n  window: 5");
    let mut s = Session::new();
    s.load_text("experiment_c_wait.task", &text);
    let r = s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap_or_else(|d| panic!("{:?}", d.0));
    let starts: Vec<_> = r.result.events.iter().filter(|e| e.kind == EventKind::LookaheadStart).collect();
    assert!(starts.len() >= 2, "(35) stops early and the look-ahead restarts: {} starts", starts.len());
    for e in &starts {
        assert!(e.why.contains("servo joint 4 to its lower limit"), "it {}: {}", e.it, e.why);
    }
    let past_middle = starts.iter().any(|e| r.result.trace[e.it].q[3] < std::f64::consts::PI);
    assert!(past_middle, "some restart happens with the wrist past the middle of [0°, 360°]");
    let alpha = r.plan.tasks.iter().position(|t| t.name == "eAlpha").expect("eAlpha");
    // (the error itself wraps at ±π on the way: compare modulo 2π)
    let step = |a: f64, b: f64| {
        ((b - a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
    };
    let jumps = r.result.trace.windows(2).map(|w| step(w[0].tasks[alpha].e[0], w[1].tasks[alpha].e[0]));
    let largest = jumps.fold(0.0, f64::max);
    assert!(largest < 0.5, "eα's error moves at most {largest} rad in one period: no jump of π");
    assert_eq!(r.result.outcome, taskseq::runtime::Outcome::Converged);
}

/// Experiment B: while eG is out for the occlusion, a look-ahead e_art(q5) tilts the camera
/// and the field of view is predicted violated. Layer 2 stops the look-ahead rather than
/// remove subtasks (which would only free DOF for the tilt); while a look-ahead runs, no
/// subtask is removed by another constraint than the one the look-ahead goes round; the
/// run converges.
#[test]
fn experiment_b_stops_a_look_ahead_that_drives_into_another_constraint() {
    // (the scene where it shows: layer 2's horizon 550 ms, the script's before issue 22's sweeps)
    let r = run(&script_with("experiment_b.task", "remove { horizon: 500 ms }", "remove { horizon: 550 ms }"));
    let ev = &r.result.events;
    let stops: Vec<_> =
        ev.iter().filter(|e| e.kind == EventKind::LookaheadStop && e.why.contains("stops first")).collect();
    assert!(!stops.is_empty(), "layer 2 stops a look-ahead");
    assert!(
        stops.iter().any(|e| e.why.starts_with("fov predicted")),
        "{:?}",
        stops.iter().map(|e| &e.why).collect::<Vec<_>>()
    );
    // Between each start and its stop, removals are by the watched subtask's remover only.
    let mut remover: Option<String> = None;
    let mut last_by: std::collections::HashMap<String, String> = Default::default();
    for e in ev {
        match e.kind {
            EventKind::Remove => {
                if let (Some(t), Some(by)) = (&e.task, &e.by) {
                    if let Some(r) = &remover {
                        assert_eq!(by, r, "it {}: {t} removed by {by} during a look-ahead round {r}", e.it);
                    }
                    last_by.insert(t.clone(), by.clone());
                }
            }
            EventKind::LookaheadStart => {
                let watched = last_by.iter().find(|(t, _)| {
                    e.why.contains(&format!("while {t} is out")) || e.why.contains(&format!("{t} removed"))
                });
                remover = watched.map(|(_, by)| by.clone());
                assert!(remover.is_some(), "it {}: the watched subtask was removed before: {}", e.it, e.why);
            }
            EventKind::LookaheadStop => remover = None,
            _ => {}
        }
    }
    assert!(r.passed(), "{:?}", r.expects);
}

/// Experiment C with the paper's look-ahead (`lookahead { then: pushback }`, the default):
/// eα goes back in the same iteration as (35) stops the look-ahead, so the wrist needs one
/// look-ahead, not ten, and still turns ≈ 300° the long way.
#[test]
fn experiment_c_puts_the_watched_subtask_back_as_the_look_ahead_stops() {
    let mut s = Session::new();
    s.load_path(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/experiment_c.task")).expect("the script");
    let r = s.run(None, &[], &RunOptions::default()).unwrap_or_else(|d| panic!("{:?}", d.0));
    let ev = &r.result.events;
    let count = |k: EventKind| ev.iter().filter(|e| e.kind == k).count();
    assert_eq!(count(EventKind::LookaheadStart), 1, "one look-ahead");
    let stop = ev.iter().position(|e| e.kind == EventKind::LookaheadStop).expect("the look-ahead stops");
    let back = &ev[stop + 1];
    assert_eq!((back.kind, back.task.as_deref(), back.it), (EventKind::Pushback, Some("eAlpha"), ev[stop].it));
    assert!(back.why.contains("stopped by (35)"), "{}", back.why);
    assert!(r.passed(), "{:?}", r.expects);
    // `then: wait` leaves eα out at the stop: layer 3 decides, and later.
    let mut s = Session::new();
    s.load_text(
        "experiment_c_wait.task",
        &script_with("experiment_c.task", "  window: 5", "  then: wait\n  window: 5"),
    );
    let wait = s.run(None, &[], &RunOptions::default()).unwrap_or_else(|d| panic!("{:?}", d.0));
    let ev = &wait.result.events;
    let stop = ev.iter().position(|e| e.kind == EventKind::LookaheadStop).expect("the look-ahead stops");
    assert!(!(ev[stop + 1].kind == EventKind::Pushback && ev[stop + 1].it == ev[stop].it));
}

/// Experiment A, where the occlusion and the joint limits both remove subtasks: with
/// `order: per_constraint` (the default) a subtask goes back while one removed later by the
/// other constraint is still out; with `order: global` (the paper's last out, first in)
/// every push-back is of the subtask removed last of those still out.
#[test]
fn last_out_first_in_is_per_constraint_unless_global() {
    // (whether each push-back was of the last one out overall, and of its constraint)
    let pushbacks = |order: &str| {
        let to = format!("pushback {{ samples: 20, order: {order} }}");
        // (a run where both constraints remove in turn: horizon 400 ms, the plate where it is)
        let r = run(&script_with_all(
            "experiment_a.task",
            &[
                ("pushback { samples: 20 }", &to),
                (
                    "remove { horizon: 250 ms, criterion: both }",
                    "remove { horizon: 400 ms, criterion: both, scene: now }",
                ),
            ],
        ));
        let mut out: Vec<(String, String)> = vec![];
        let mut seen = vec![];
        for e in &r.result.events {
            let (Some(task), Some(by)) = (&e.task, &e.by) else { continue };
            match e.kind {
                EventKind::Remove => out.push((task.clone(), by.clone())),
                EventKind::Pushback => {
                    let k = out.iter().position(|(t, _)| t == task).expect("a push-back of a removed subtask");
                    let last_overall = k + 1 == out.len();
                    let last_of_its_constraint = out[k + 1..].iter().all(|(_, b)| b != by);
                    seen.push((last_overall, last_of_its_constraint));
                    out.remove(k);
                }
                _ => {}
            }
        }
        seen
    };
    let per = pushbacks("per_constraint");
    assert!(per.iter().all(|&(_, mine)| mine), "per constraint: last out, first in within each constraint");
    assert!(per.iter().any(|&(all, _)| !all), "a subtask goes back before a later removal by the other constraint");
    let global = pushbacks("global");
    assert!(!global.is_empty() && global.iter().all(|&(all, _)| all), "global: last out, first in over all");
}

/// Experiment B with `remove { during_lookahead: remove_subtask }` (the paper): layer 2
/// never stops a look-ahead; it removes subtasks while one runs.
#[test]
fn layer_two_removes_subtasks_during_a_look_ahead_when_told_to() {
    let to = "remove { horizon: 500 ms, during_lookahead: remove_subtask }";
    let r = run(&script_with("experiment_b.task", "remove { horizon: 500 ms }", to));
    let ev = &r.result.events;
    assert!(
        !ev.iter().any(|e| e.kind == EventKind::LookaheadStop && e.why.contains("stops first")),
        "no stop by layer 2"
    );
    let mut running = false;
    let mut removed_while_running = 0;
    for e in ev {
        match e.kind {
            EventKind::LookaheadStart => running = true,
            EventKind::LookaheadStop => running = false,
            EventKind::Remove if running && e.by.is_some() => removed_while_running += 1,
            _ => {}
        }
    }
    assert!(removed_while_running > 0, "a subtask is removed while a look-ahead runs");
}

/// Experiment A with the plate nearer the camera (its image larger and faster): layer 2
/// predicts with the plate where its move takes it by the horizon (`remove { scene: ahead }`,
/// the default), removes in time and converges with no dot hidden; with the plate where it
/// is now (the paper's (24)) the warning comes too late and a dot is hidden.
#[test]
fn layer_two_predicts_with_the_objects_where_their_moves_take_them() {
    let near = |remove: &str| {
        run(&script_with_all(
            "experiment_a.task",
            &[
                ("let plate_z = 0.3 m", "let plate_z = 0.2 m"),
                ("let stop_x = -0.04 m", "let stop_x = -0.06 m"),
                ("remove { horizon: 250 ms, criterion: both }", remove),
            ],
        ))
    };
    let ahead = near("remove { horizon: 250 ms, criterion: both }");
    assert_eq!(ahead.result.outcome, Outcome::Converged, "{:?}", ahead.result.outcome);
    let first = ahead.result.events.iter().find(|e| e.kind == EventKind::Remove).expect("a removal");
    assert!(first.why.contains("objects moved on"), "the plate's move decides: {}", first.why);
    let now = near("remove { horizon: 250 ms, criterion: both, scene: now }");
    assert!(
        matches!(&now.result.outcome, Outcome::Failed { reason: Failure::Occlusion, .. }),
        "{:?}",
        now.result.outcome
    );
}

/// B's pillar where `scripts/families/b_ball_x_plus4.task` draws its sample 27.
const PILLAR_PLUS_X: [(&str, &str); 3] = [
    ("let pillar_x = -0.117 m", "let pillar_x = -0.0656 m"),
    ("let pillar_y = 0.204 m", "let pillar_y = 0.1877 m"),
    ("let pillar_z = 0.13 m", "let pillar_z = 0.1332 m"),
];

/// The last net: with the ball 4 cm further in +x, B's layers cycle (removals and
/// push-backs, look-aheads) without any subtask getting nearer its goal. After 30 % of the
/// budget (24 s of 80) the hierarchy of QPs under layers 2–4 takes over with every subtask
/// back in the stack and converges, nothing violated; with `fallback off` the same run ends
/// out of budget.
#[test]
fn the_ladder_takes_over_a_stalled_run_and_it_converges() {
    let text = script_with_all("experiment_b.task", &PILLAR_PLUS_X);
    let on = run(&text);
    assert_eq!(on.result.outcome, Outcome::Converged, "{:?}", on.result.outcome);
    let climbs: Vec<_> = on.result.events.iter().filter(|e| e.kind == EventKind::Fallback).collect();
    assert_eq!(climbs.len(), 1, "one rung: {climbs:?}");
    assert!(climbs[0].why.contains("under layers 2–4"), "{}", climbs[0].why);
    let since = climbs[0].why.split("since ").nth(1).and_then(|s| s.split(' ').next()).unwrap();
    let since: f64 = since.parse().unwrap();
    assert!((climbs[0].t - since - 24.0).abs() < 0.05, "after 30 % of 80 s: {}", climbs[0].why);
    assert!(on.result.violated.iter().all(|v| !v), "nothing violated");
    // every subtask back at the climb: the stack restarts as the script wrote it
    let row = on.result.trace.iter().find(|r| r.it == climbs[0].it + 1).unwrap();
    assert_eq!(row.stack, ["eG", "eAlpha", "eR", "eZ"]);

    let off = run(&format!("{text}\nfallback off\n"));
    assert_eq!(off.result.outcome, Outcome::BudgetExhausted, "{:?}", off.result.outcome);
    assert!(off.result.events.iter().all(|e| e.kind != EventKind::Fallback));
    assert!(off.result.violated.iter().all(|v| !v));
}

/// C without its look-ahead stays in the local minimum of the wrist's limit whatever
/// resolves the stack: the ladder climbs both rungs in order (the HQP under layers 2–4
/// after 30 % of the budget, the HQP alone 20 % later), then stops climbing, and the run
/// ends out of budget with the wrist's limit respected. The paper's printed choices
/// (`variant paper`) have no ladder.
#[test]
fn the_ladder_climbs_each_rung_once_and_stays_safe() {
    let path = format!("{}/scripts/experiment_c.task", env!("CARGO_MANIFEST_DIR"));
    let mut s = Session::new();
    s.load_text("c.task", &std::fs::read_to_string(&path).unwrap());
    let opts = RunOptions::default();
    let r = s.run(Some("no_lookahead"), &[], &opts).unwrap_or_else(|d| panic!("{:?}", d.0));
    assert_eq!(r.result.outcome, Outcome::BudgetExhausted);
    let climbs: Vec<_> = r.result.events.iter().filter(|e| e.kind == EventKind::Fallback).collect();
    assert_eq!(climbs.len(), 2, "{climbs:?}");
    assert!(climbs[0].why.contains("under layers 2–4") && climbs[1].why.contains("alone"));
    let budget = 4000.0 * 0.04;
    assert!((climbs[1].t - climbs[0].t - 0.2 * budget).abs() < 0.05, "{} → {}", climbs[0].t, climbs[1].t);
    assert!(r.result.violated.iter().all(|v| !v));
    let paper = s.run(Some("paper"), &[], &opts).unwrap_or_else(|d| panic!("{:?}", d.0));
    assert!(paper.result.events.iter().all(|e| e.kind != EventKind::Fallback));
    // The windows are shares of the script's budget, not of `--steps`: a shorter run is the
    // start of the full one, its first climb included (at 48 s, it 1211 of 1500).
    let short = RunOptions { max_steps: Some(1500), ..Default::default() };
    let part = s.run(Some("no_lookahead"), &[], &short).unwrap_or_else(|d| panic!("{:?}", d.0));
    let head: Vec<_> = r.result.events.iter().filter(|e| e.it < 1500).collect();
    assert_eq!(part.result.events.iter().collect::<Vec<_>>(), head);
    assert_eq!(part.result.events.iter().filter(|e| e.kind == EventKind::Fallback).count(), 1);
}
