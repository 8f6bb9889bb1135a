//! Layer 2 — remove a subtask when a constraint is predicted violated (24)–(28) — and
//! layer 3 — put it back when the way to complete it is safe (32), (33).

use super::Fault;
use super::constraints::ConstraintEval;
use super::events::{Criteria, Event, EventKind};
use super::law::{pinv, tolerance};
use super::model::TaskEval;
use super::runner::{Out, Runner};
use crate::compile::Criterion;
use crate::sim::world::Sensed;
use nalgebra::{DMatrix, DVector};

/// Layer 2. Predicts `q̂ = q + Δt_p qd` (24); if a constraint would exceed its threshold,
/// removes one subtask chosen by the criteria. Returns whether the stack changed.
pub fn remove(
    r: &mut Runner,
    qd: &DVector<f64>,
    evals: &[TaskEval],
    cevals: &[ConstraintEval],
    ev: &mut Vec<Event>,
) -> Result<bool, Fault> {
    let Some(plan) = r.plan.remove.clone() else {
        return Ok(false);
    };
    let q_hat = &r.q + qd * plan.horizon;
    let mut worst: Option<(usize, f64, f64)> = None;
    let predicted = r.model.costs(&r.plan.constraints, &q_hat, &r.scene);
    for (i, v) in predicted.into_iter().enumerate() {
        // A prediction the model cannot make (the point would pass behind the camera) is
        // taken as a violation: the current motion must not continue.
        let v = v.unwrap_or(f64::INFINITY);
        let ratio = v / r.thresholds[i];
        if v > r.thresholds[i] && worst.is_none_or(|(_, _, w)| ratio > w) {
            worst = Some((i, v, ratio));
        }
    }
    // `blocked` is cleared only when the stack changes: one "nothing to remove" event per
    // stack, not one each time the prediction flickers over the threshold.
    let Some((c, v, _)) = worst else {
        return Ok(false);
    };
    let cname = r.plan.constraints[c].name.clone();
    let candidates: Vec<usize> = r.stack.iter().copied().filter(|&i| !r.plan.protected[i]).collect();
    if candidates.is_empty() {
        if !r.blocked {
            let mut e = Event::new(
                r.it,
                r.t(),
                EventKind::Remove,
                None,
                format!(
                    "{cname} predicted violated (V {v:.4} > {:.4}) but every subtask in the stack is protected",
                    r.thresholds[c]
                ),
            );
            e.by = Some(cname);
            e.predicted = Some(v);
            e.threshold = Some(r.thresholds[c]);
            ev.push(e);
        }
        r.blocked = true;
        return Ok(false);
    }
    r.blocked = false;
    let f = cevals[c].force(tolerance(r.plan.solver)) * r.weights[c]; //              (k)
    let criteria = criteria(r, &f, evals, plan.criterion);
    let chosen = criteria
        .iter()
        .filter(|(_, x)| !x.protected)
        .min_by(|(_, a), (_, b)| a.rank.total_cmp(&b.rank).then(b.c1.total_cmp(&a.c1)))
        .map(|(i, _)| *i)
        .unwrap_or(candidates[0]);
    r.stack.retain(|&i| i != chosen);
    r.out.push(Out { task: chosen, by: c, since: r.it });
    r.lookahead_state.removals.push((chosen, c, r.it, evals[chosen].e.norm()));
    let name = r.task_name(chosen);
    let mut e = Event::new(
        r.it,
        r.t(),
        EventKind::Remove,
        Some(name),
        format!("{cname} predicted V {v:.4} > {:.4} in {:.0} ms", r.thresholds[c], plan.horizon * 1000.0),
    );
    e.by = Some(cname);
    e.predicted = Some(v);
    e.threshold = Some(r.thresholds[c]);
    e.criteria = criteria.into_iter().map(|(_, x)| x).collect();
    ev.push(e);
    Ok(true)
}

/// C1' (25), (26) and C2 (27) of every subtask in the stack, ranked for `criterion`.
fn criteria(r: &Runner, f: &DVector<f64>, evals: &[TaskEval], criterion: Criterion) -> Vec<(usize, Criteria)> {
    let k = r.q.len();
    let tol = r.plan.solver;
    let mut out: Vec<(usize, Criteria)> = r
        .stack
        .iter()
        .map(|&i| {
            let (e, j) = (&evals[i].e, &evals[i].j);
            let jp = pinv(j, tol); //                                                     (k, m)
            let n = e.norm();
            let c1 = if n > 1e-12 { (&jp * e).dot(f) / n } else { 0.0 }; //               (26)
            let c2 = ((DMatrix::identity(k, k) - &jp * j) * f).norm(); //                (27)
            (i, Criteria { task: r.task_name(i), c1, c2, rank: 0.0, protected: r.plan.protected[i] })
        })
        .collect();
    let cand: Vec<usize> = (0..out.len()).filter(|&x| !out[x].1.protected).collect();
    let rank_of = |key: &dyn Fn(&Criteria) -> f64, out: &Vec<(usize, Criteria)>| -> Vec<f64> {
        let mut order = cand.clone();
        order.sort_by(|&a, &b| key(&out[a].1).total_cmp(&key(&out[b].1)));
        let mut ranks = vec![f64::INFINITY; out.len()];
        for (rank, &x) in order.iter().enumerate() {
            ranks[x] = rank as f64;
        }
        ranks
    };
    let r1 = rank_of(&|c: &Criteria| -c.c1, &out); // largest C1' first
    let r2 = rank_of(&|c: &Criteria| c.c2, &out); //   smallest C2 first
    for (x, (_, c)) in out.iter_mut().enumerate() {
        c.rank = match criterion {
            Criterion::C1 => r1[x],
            Criterion::C2 => r2[x],
            Criterion::Both => r1[x] + r2[x],
        };
    }
    out
}

/// Layer 3. Each iteration, every removed subtask whose segment `[q, q − J⁺e]` keeps its
/// constraint under threshold (32), (33) goes back at the top of the stack, the most
/// recently removed first. **Choice**: "last out, first in" holds per constraint — a
/// subtask removed for the joint limits does not wait for one removed for an occlusion.
pub fn push_back(
    r: &mut Runner,
    evals: &[TaskEval],
    cevals: &[ConstraintEval],
    _sensed: Option<&Sensed>,
    ev: &mut Vec<Event>,
) -> bool {
    let Some(plan) = r.plan.pushback.clone() else {
        return false;
    };
    let watched = r.special.as_ref().map(|s| s.watched);
    let mut changed = false;
    // Most recent first: of the safe ones, the last removed goes back first.
    let mut k = r.out.len();
    while k > 0 {
        k -= 1;
        let out = r.out[k].clone();
        // Last out, first in — per constraint: a subtask waits for those the same
        // constraint removed after it; removals by another constraint do not block it.
        let blocked = r.out[k + 1..].iter().any(|o| o.by == out.by);
        if blocked || r.it < out.since + plan.delay.max(1) || Some(out.task) == watched {
            continue;
        }
        let worst = segment_cost(r, out.task, out.by, evals, cevals);
        if worst >= r.thresholds[out.by] {
            continue;
        }
        let c = &r.plan.constraints[out.by];
        r.out.remove(k);
        r.stack.push(out.task);
        r.blocked = false;
        changed = true;
        let mut e = Event::new(
            r.it,
            r.t(),
            EventKind::Pushback,
            Some(r.task_name(out.task)),
            format!("safe: {} stays under {:.4} along [q, q − J⁺e] (max V {worst:.4})", c.name, r.thresholds[out.by]),
        );
        e.by = Some(c.name.clone());
        e.predicted = Some(worst);
        e.threshold = Some(r.thresholds[out.by]);
        ev.push(e);
    }
    changed
}

/// The largest cost of constraint `by` along the segment `[q, q − J⁺e]` of task `task`
/// (32), sampled; by the linearisation in Φ (default) or the full model. Stops early once
/// the threshold is reached.
pub(super) fn segment_cost(r: &Runner, task: usize, by: usize, evals: &[TaskEval], cevals: &[ConstraintEval]) -> f64 {
    let Some(plan) = r.plan.pushback.as_ref() else { return f64::INFINITY };
    let (e, j) = (&evals[task].e, &evals[task].j);
    let dq = -(pinv(j, r.plan.solver) * e); //                                        (k)
    let c = &r.plan.constraints[by];
    let mut worst: f64 = 0.0;
    for s in 0..=plan.samples {
        let step = &dq * (s as f64 / plan.samples as f64);
        let v = if plan.full_model {
            r.model.cost(c, &(&r.q + &step), &r.scene).unwrap_or(f64::INFINITY)
        } else {
            cevals[by].predict_linear_with(&step, |phi| r.model.cost_of_phi(c, phi))
        };
        worst = worst.max(v);
        if worst >= r.thresholds[by] {
            break;
        }
    }
    worst
}

/// Extension on the shared cost type: the linear prediction with a closure.
trait PredictLinear {
    fn predict_linear_with(&self, dq: &DVector<f64>, cost: impl Fn(&DVector<f64>) -> f64) -> f64;
}

impl PredictLinear for ConstraintEval {
    /// `V(Φ(q) + ∂Φ/∂q · dq)`: the constraint predicted in its own space (32).
    fn predict_linear_with(&self, dq: &DVector<f64>, cost: impl Fn(&DVector<f64>) -> f64) -> f64 {
        cost(&(&self.phi + &self.dphi * dq))
    }
}
