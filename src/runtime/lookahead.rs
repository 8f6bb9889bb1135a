//! Layer 4 — the look-ahead controller (34), (35), (49): detect a local minimum or a
//! dead-lock, add a special task at the top of the stack, stop when the removed subtask
//! makes progress again.

use super::constraints::ConstraintEval;
use super::events::{Event, EventKind};
use super::model::TaskEval;
use super::runner::{Runner, Special};
use crate::compile::Strategy;
use nalgebra::{DMatrix, DVector};

/// What layer 4 remembers between iterations.
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Consecutive iterations in a local minimum.
    pub stalled_for: usize,
    /// Iteration of the last stop, so that a new look-ahead does not start at once.
    pub last_stop: Option<usize>,
    /// xorshift state of the `random` strategy.
    pub rng: u64,
    /// Every removal: (task, constraint, iteration, the task's error then).
    pub removals: Vec<(usize, usize, usize, f64)>,
}

/// One iteration of layer 4. Returns whether the stack changed.
pub fn step(r: &mut Runner, evals: &[TaskEval], cevals: &[ConstraintEval], ev: &mut Vec<Event>) -> bool {
    let Some(la) = r.plan.lookahead.clone() else {
        return false;
    };
    if let Some(mut s) = r.special.take() {
        let err = evals[s.watched].e.norm();
        s.history.push(err);
        let elapsed = r.it - s.started;
        // path: next waypoint once this one is reached
        if !s.waypoints.is_empty() && (&s.select * &r.q - &s.target).norm() < 1e-2 {
            s.target = s.waypoints.remove(0);
        }
        let n = s.history.len();
        // (35): the removed subtask's error has decreased over the whole window — and,
        // **Choice**, layer 3 would now put it back: the look-ahead has left the local
        // minimum's domain only when completing the subtask no longer crosses its constraint.
        let decreasing = n > la.window && (n - 1 - la.window..n - 1).all(|i| s.history[i + 1] < s.history[i]);
        let safe = || {
            r.out
                .iter()
                .find(|o| o.task == s.watched)
                .is_none_or(|o| super::remove::segment_cost(r, o.task, o.by, evals, cevals) < r.thresholds[o.by])
        };
        let timed_out = s.until.is_some_and(|u| r.it >= u);
        if (elapsed >= la.min_duration && decreasing && s.until.is_none() && (!la.stop_when_safe || safe()))
            || timed_out
        {
            let why = if timed_out {
                "the random displacement is over".to_string()
            } else {
                format!(
                    "{} error decreasing over {} iterations ({:.4} → {:.4})",
                    r.task_name(s.watched),
                    la.window,
                    s.history[n - 1 - la.window],
                    s.history[n - 1]
                )
            };
            ev.push(Event::new(r.it, r.t(), EventKind::LookaheadStop, Some(s.name.clone()), why));
            r.lookahead_state.last_stop = Some(r.it);
            r.lookahead_state.stalled_for = 0;
            return true;
        }
        r.special = Some(s);
        return false;
    }
    let Some(blocked) = r.out.last().cloned() else {
        r.lookahead_state.stalled_for = 0;
        return false;
    };
    let local_min = la.local_minimum && r.stack.iter().all(|&i| evals[i].e.norm() < la.epsilon.max(r.tols[i]));
    r.lookahead_state.stalled_for = if local_min { r.lookahead_state.stalled_for + 1 } else { 0 };
    let dead = la.deadlock && deadlock(r, blocked.task, blocked.by, la.cycles);
    let why = if r.lookahead_state.stalled_for >= la.settle {
        format!(
            "local minimum: every subtask in the stack converged for {} iterations while {} is out",
            la.settle,
            r.task_name(blocked.task)
        )
    } else if dead {
        format!(
            "dead-lock: {} removed {} times by {} without progress",
            r.task_name(blocked.task),
            la.cycles,
            r.plan.constraints[blocked.by].name
        )
    } else {
        return false;
    };
    let k = r.q.len();
    let gain_default = r.gains[blocked.task];
    let mut special = Special {
        name: String::new(),
        select: DMatrix::identity(k, k),
        target: r.q.clone(),
        gain: gain_default,
        open_loop: None,
        waypoints: vec![],
        started: r.it,
        until: None,
        watched: blocked.task,
        history: vec![evals[blocked.task].e.norm()],
    };
    let what = match &la.strategy {
        Strategy::OppositeJointLimit { gain } => {
            // The joint that blocks: the one closest to a limit, relative to its range.
            let j = (0..k)
                .filter(|&i| (r.model.q_max[i] - r.model.q_min[i]).is_finite())
                .min_by(|&a, &b| closeness(r, a).total_cmp(&closeness(r, b)))
                .unwrap_or(0);
            let near_upper = r.model.q_max[j] - r.q[j] < r.q[j] - r.model.q_min[j];
            let goal = if near_upper { r.model.q_min[j] } else { r.model.q_max[j] };
            special.select = DMatrix::from_fn(1, k, |_, c| if c == j { 1.0 } else { 0.0 });
            special.target = DVector::from_element(1, goal);
            special.gain = gain.unwrap_or(gain_default);
            special.name = format!("e_art(q{})", j + 1);
            format!("servo joint {} to its {} limit {goal:.4} (49)", j + 1, if near_upper { "lower" } else { "upper" })
        }
        Strategy::IntermediateJoints { q, gain } => {
            special.target = DVector::from_column_slice(q);
            special.gain = gain.unwrap_or(gain_default);
            special.name = "e_goal".into();
            "servo to the intermediate joint configuration".into()
        }
        Strategy::IntermediateCamera { pose, gain } => {
            // A camera goal becomes a joint goal by following the pose error's Jacobian: the
            // runner keeps the 6-D pose servo as a posture towards the integrated goal.
            special.gain = gain.unwrap_or(gain_default);
            special.name = "e_pose".into();
            special.target = intermediate_camera_goal(r, pose);
            format!("servo the camera to the intermediate pose ({:.3}, {:.3}, {:.3})", pose[0], pose[1], pose[2])
        }
        Strategy::Path { waypoints, gain } => {
            let mut w: Vec<DVector<f64>> = waypoints.iter().map(|p| DVector::from_column_slice(p)).collect();
            special.target = if w.is_empty() { r.q.clone() } else { w.remove(0) };
            special.waypoints = w;
            special.gain = gain.unwrap_or(gain_default);
            special.name = "e_path".into();
            format!("follow a path of {} waypoints", waypoints.len())
        }
        Strategy::Random { seed, amplitude, duration } => {
            if r.lookahead_state.rng == 0 {
                r.lookahead_state.rng = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            }
            let dir = DVector::from_fn(k, |_, _| xorshift(&mut r.lookahead_state.rng) * 2.0 - 1.0);
            let v = dir.normalize() * *amplitude;
            special.open_loop = Some(v);
            special.until = Some(r.it + (duration / r.plan.run.dt).round() as usize);
            special.name = "e_random".into();
            format!("random displacement for {duration} s")
        }
    };
    ev.push(Event::new(r.it, r.t(), EventKind::LookaheadStart, Some(special.name.clone()), format!("{why}; {what}")));
    r.special = Some(special);
    true
}

/// Normalised distance of joint `i` to its nearest limit (0 at the limit, ½ in the middle).
fn closeness(r: &Runner, i: usize) -> f64 {
    let range = r.model.q_max[i] - r.model.q_min[i];
    ((r.q[i] - r.model.q_min[i]).min(r.model.q_max[i] - r.q[i])) / range
}

/// Dead-lock: the same subtask removed by the same constraint `cycles` times within the
/// last `100 · cycles` iterations (and since the last look-ahead), its error no smaller at
/// the last removal than at the first: the remove/push-back cycle makes no progress.
fn deadlock(r: &Runner, task: usize, by: usize, cycles: usize) -> bool {
    let since = r.it.saturating_sub(100 * cycles);
    let since = r.lookahead_state.last_stop.map_or(since, |s| since.max(s));
    let errs: Vec<f64> = r
        .lookahead_state
        .removals
        .iter()
        .filter(|(t, b, it, _)| *t == task && *b == by && *it >= since)
        .map(|(.., e)| *e)
        .collect();
    errs.len() >= cycles && errs[errs.len() - 1] >= errs[0] * (1.0 - 1e-3)
}

/// A joint configuration reaching a camera pose, by integrating the pose servo from `q`.
fn intermediate_camera_goal(r: &Runner, pose: &[f64; 6]) -> DVector<f64> {
    let Some(v) = &r.model.vision else {
        return r.q.clone();
    };
    let goal = {
        let c = v.target.iter().fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords) / v.target.len() as f64;
        nalgebra::Isometry3::translation(c.x, c.y, c.z)
            * crate::sim::gantry::isometry_xyz([pose[0], pose[1], pose[2]], [pose[3], pose[4], pose[5]])
    };
    let mut q = r.q.clone();
    for _ in 0..200 {
        let Ok(s) = v.sense(&q) else { break };
        let (e, j) = v.pose_error(&s, &goal);
        if e.norm() < 1e-6 {
            break;
        }
        q -= super::law::pinv(&j, r.plan.solver) * e * 0.5;
    }
    q
}

fn xorshift(s: &mut u64) -> f64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 11) as f64 / (1u64 << 53) as f64
}
