//! Layer 4 — the look-ahead controller (34), (35), (49): detect a local minimum or a
//! dead-lock, decide to add a special task at the top of the stack, decide to stop when
//! the removed subtask makes progress again.

use super::pushback::segment_cost;
use super::snapshot::View;
use super::stack::{Decision, LookaheadTask};
use crate::compile::{AfterLookahead, Detector, LookaheadPlan, StopRule, Strategy};
use nalgebra::{DMatrix, DVector};

/// What layer 4 remembers between iterations.
#[derive(Clone, Debug, Default)]
pub struct Memory {
    /// Consecutive iterations in a local minimum.
    pub stalled_for: usize,
    /// Iteration of the last stop, so that a dead-lock is counted since then.
    pub last_stop: Option<usize>,
    /// xorshift state of the `random` strategy.
    pub rng: u64,
    /// The watched subtask's error norm at each iteration of the running look-ahead.
    pub history: Vec<f64>,
    /// The `path` strategy's waypoints still ahead.
    pub waypoints: Vec<DVector<f64>>,
}

impl Memory {
    /// The look-ahead was stopped at iteration `it` (by (35), or by layer 2).
    pub fn stopped(&mut self, it: usize) {
        self.last_stop = Some(it);
        self.stalled_for = 0;
        self.history.clear();
        self.waypoints.clear();
    }
}

/// One iteration of layer 4: what to do with the look-ahead.
pub fn decide(v: &View, m: &mut Memory) -> Vec<Decision> {
    let Some(la) = v.plan.lookahead.as_ref() else {
        return vec![];
    };
    match v.state.stack.lookahead() {
        Some(task) => running(v, la, task, m),
        None => start(v, la, m).into_iter().collect(),
    }
}

/// A look-ahead runs: the next waypoint, and the stop rule (35).
fn running(v: &View, la: &LookaheadPlan, task: &LookaheadTask, m: &mut Memory) -> Vec<Decision> {
    let mut decisions = vec![];
    m.history.push(v.task(task.watched).e.norm());
    let elapsed = v.state.it - task.started;
    // path: next waypoint once this one is reached
    if !m.waypoints.is_empty() && (&task.select * v.q() - &task.target).norm() < 1e-2 {
        decisions.push(Decision::Retarget { target: m.waypoints.remove(0) });
    }
    let h = &m.history;
    let n = h.len();
    // (35): the removed subtask's error has decreased over the whole window — and,
    // **Choice**, layer 3 would now put it back: the look-ahead has left the local
    // minimum's domain only when completing the subtask no longer crosses its constraint.
    let w = la.window;
    let decreasing = n > w && (n - 1 - w..n - 1).all(|i| h[i + 1] < h[i]);
    let safe = || {
        v.state
            .stack
            .out()
            .iter()
            .find(|o| o.task == task.watched)
            .is_none_or(|o| segment_cost(v, o.task, o.by) < v.state.thresholds[o.by])
    };
    let timed_out = task.until.is_some_and(|u| v.state.it >= u);
    let progressed =
        elapsed >= la.min_duration && decreasing && task.until.is_none() && (la.stop != StopRule::Safe || safe());
    if progressed || timed_out {
        let why = if timed_out {
            "the random displacement is over".to_string()
        } else {
            format!(
                "{} error decreasing over {} iterations ({:.4} → {:.4})",
                v.task_name(task.watched),
                w,
                h[n - 1 - w],
                h[n - 1]
            )
        };
        m.stopped(v.state.it);
        decisions.push(Decision::StopLookahead { why });
        // `then: pushback` (the paper): the subtask the look-ahead served goes back with
        // the stop; `wait` leaves it to layer 3's test (33).
        if progressed && la.then == AfterLookahead::Pushback {
            decisions.extend(back_after(v, task.watched));
        }
    }
    decisions
}

/// The watched subtask back after a stop by (35), with its segment's cost for the record.
fn back_after(v: &View, watched: usize) -> Option<Decision> {
    let out = v.state.stack.out().iter().find(|o| o.task == watched)?;
    let worst = segment_cost(v, out.task, out.by);
    let threshold = v.state.thresholds[out.by];
    let why = format!(
        "the look-ahead stopped by (35): {} goes back (max V {worst:.4} along [q, q − J⁺e])",
        v.task_name(watched)
    );
    Some(Decision::PushBack { task: watched, worst, threshold, why })
}

/// No look-ahead runs: start one at a local minimum or a dead-lock.
fn start(v: &View, la: &LookaheadPlan, m: &mut Memory) -> Option<Decision> {
    let stack = &v.state.stack;
    // The subtask that blocks: the first one still out (later removals follow from it).
    let Some(blocked) = stack.out().last().cloned() else {
        m.stalled_for = 0;
        return None;
    };
    let tols = &v.state.tols;
    let local_min = la.when.contains(&Detector::LocalMinimum)
        && stack.order().iter().all(|&i| v.task(i).e.norm() < la.epsilon.max(tols[i]));
    m.stalled_for = if local_min { m.stalled_for + 1 } else { 0 };
    let dead = la.when.contains(&Detector::Deadlock) && deadlock(v, m, blocked.task, blocked.by, la.cycles);
    let why = if m.stalled_for >= la.settle {
        format!(
            "local minimum: every subtask in the stack converged for {} iterations while {} is out",
            la.settle,
            v.task_name(blocked.task)
        )
    } else if dead {
        format!(
            "dead-lock: {} removed {} times by {} without progress",
            v.task_name(blocked.task),
            la.cycles,
            v.plan.constraints[blocked.by].name
        )
    } else {
        return None;
    };
    let (task, what) = special_task(v, m, &la.strategy, blocked.task);
    m.history = vec![v.task(blocked.task).e.norm()];
    Some(Decision::StartLookahead { task, why: format!("{why}; {what}") })
}

/// The special task of the script's strategy, and what it does in words.
fn special_task(v: &View, m: &mut Memory, strategy: &Strategy, watched: usize) -> (LookaheadTask, String) {
    let k = v.q().len();
    let q = v.q();
    let gain_default = v.state.gains[watched];
    let mut task = LookaheadTask {
        name: String::new(),
        select: DMatrix::identity(k, k),
        target: q.clone(),
        gain: gain_default,
        open_loop: None,
        started: v.state.it,
        until: None,
        watched,
    };
    m.waypoints.clear();
    let what = match strategy {
        Strategy::OppositeJointLimit { gain } => {
            let (q_min, q_max) = (&v.model.q_min, &v.model.q_max);
            // The joint that blocks (49): the one whose limit the prediction crossed when the
            // watched subtask was last removed, servoed to its other limit — the side is the
            // crossed limit's, not where the joint is now (a look-ahead that restarts past the
            // middle of the range keeps going the same way). Else the joint closest to a limit.
            let crossed = v.state.stack.removals().iter().rev().find(|r| r.task == watched).and_then(|r| r.joint);
            let (j, near_upper) = crossed.unwrap_or_else(|| {
                let j = (0..k)
                    .filter(|&i| (q_max[i] - q_min[i]).is_finite())
                    .min_by(|&a, &b| closeness(v, a).total_cmp(&closeness(v, b)))
                    .unwrap_or(0);
                (j, q_max[j] - q[j] < q[j] - q_min[j])
            });
            let goal = if near_upper { q_min[j] } else { q_max[j] };
            task.select = DMatrix::from_fn(1, k, |_, c| if c == j { 1.0 } else { 0.0 });
            task.target = DVector::from_element(1, goal);
            task.gain = gain.unwrap_or(gain_default);
            task.name = format!("e_art(q{})", j + 1);
            format!("servo joint {} to its {} limit {goal:.4} (49)", j + 1, if near_upper { "lower" } else { "upper" })
        }
        Strategy::IntermediateJoints { q, gain } => {
            task.target = DVector::from_column_slice(q);
            task.gain = gain.unwrap_or(gain_default);
            task.name = "e_goal".into();
            "servo to the intermediate joint configuration".into()
        }
        Strategy::IntermediateCamera { pose, gain } => {
            // A camera goal becomes a joint goal by following the pose error's Jacobian: the
            // runner keeps the 6-D pose servo as a posture towards the integrated goal.
            task.gain = gain.unwrap_or(gain_default);
            task.name = "e_pose".into();
            task.target = intermediate_camera_goal(v, pose);
            format!("servo the camera to the intermediate pose ({:.3}, {:.3}, {:.3})", pose[0], pose[1], pose[2])
        }
        Strategy::Path { waypoints, gain } => {
            let mut w: Vec<DVector<f64>> = waypoints.iter().map(|p| DVector::from_column_slice(p)).collect();
            task.target = if w.is_empty() { q.clone() } else { w.remove(0) };
            m.waypoints = w;
            task.gain = gain.unwrap_or(gain_default);
            task.name = "e_path".into();
            format!("follow a path of {} waypoints", waypoints.len())
        }
        Strategy::Random { seed, amplitude, duration } => {
            if m.rng == 0 {
                m.rng = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            }
            let dir = DVector::from_fn(k, |_, _| xorshift(&mut m.rng) * 2.0 - 1.0);
            task.open_loop = Some(dir.normalize() * *amplitude);
            task.until = Some(v.state.it.saturating_add((duration / v.plan.run.dt).round() as usize));
            task.name = "e_random".into();
            format!("random displacement for {duration} s")
        }
    };
    (task, what)
}

/// Normalised distance of joint `i` to its nearest limit (0 at the limit, ½ in the middle).
fn closeness(v: &View, i: usize) -> f64 {
    let (lo, hi, q) = (v.model.q_min[i], v.model.q_max[i], v.q()[i]);
    (q - lo).min(hi - q) / (hi - lo)
}

/// Dead-lock: the same subtask removed by the same constraint `cycles` times within the
/// last `100 · cycles` iterations (and since the last look-ahead), its error no smaller at
/// the last removal than at the first: the remove/push-back cycle makes no progress.
fn deadlock(v: &View, m: &Memory, task: usize, by: usize, cycles: usize) -> bool {
    let since = v.state.it.saturating_sub(100 * cycles);
    let since = m.last_stop.map_or(since, |s| since.max(s));
    let errs: Vec<f64> = v
        .state
        .stack
        .removals()
        .iter()
        .filter(|r| r.task == task && r.by == by && r.it >= since)
        .map(|r| r.error)
        .collect();
    errs.len() >= cycles && errs[errs.len() - 1] >= errs[0] * (1.0 - 1e-3)
}

/// A joint configuration reaching a camera pose, by integrating the pose servo from `q`.
fn intermediate_camera_goal(v: &View, pose: &[f64; 6]) -> DVector<f64> {
    let Some(vision) = &v.model.vision else {
        return v.q().clone();
    };
    let goal = {
        let c = vision.target.iter().fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords) / vision.target.len() as f64;
        nalgebra::Isometry3::translation(c.x, c.y, c.z)
            * crate::sim::gantry::isometry_xyz([pose[0], pose[1], pose[2]], [pose[3], pose[4], pose[5]])
    };
    let mut q = v.q().clone();
    for _ in 0..200 {
        let Ok(s) = vision.sense(&q) else { break };
        let (e, j) = vision.pose_error(&s, &goal);
        if e.norm() < 1e-6 {
            break;
        }
        q -= super::law::pinv(&j, v.plan.solver) * e * 0.5;
    }
    q
}

fn xorshift(s: &mut u64) -> f64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 11) as f64 / (1u64 << 53) as f64
}
