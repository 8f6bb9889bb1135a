//! Layer 3 — put a removed subtask back when the way to complete it is safe (32), (33):
//! reads the view, returns the push-backs.

use super::law::pinv;
use super::snapshot::View;
use super::stack::{Decision, Out};
use crate::compile::{PushbackCheck, PushbackOrder};

/// Every removed subtask whose segment `[q, q − J⁺e]` keeps its constraint under threshold
/// (32), (33) goes back at the top of the stack, the most recently removed first.
/// **Choice**: "last out, first in" holds per constraint — a subtask removed for the joint
/// limits does not wait for one removed for an occlusion. The subtask the look-ahead
/// watches stays out until the look-ahead stops.
///
/// `predicted(order, c)` is constraint `c`'s cost predicted by (24) with the stack `order`:
/// a subtask goes back only if layer 2 would not remove it again at once — the stack with
/// it back keeps the prediction under the band too (`check: prediction`, the default;
/// `check: segment` is (33) alone). `order: global` is last out, first in over every
/// removal, as the paper has it.
pub fn decide(v: &View, predicted: &dyn Fn(&[usize], usize) -> f64) -> Vec<Decision> {
    let Some(plan) = v.plan.pushback.as_ref() else {
        return vec![];
    };
    let stack = &v.state.stack;
    let watched = stack.lookahead().map(|l| l.watched);
    let global = plan.order == PushbackOrder::Global;
    let mut remaining: Vec<Out> = stack.out().to_vec();
    let mut decisions = vec![];
    let mut k = remaining.len();
    while k > 0 {
        k -= 1;
        let out = remaining[k].clone();
        // Last out, first in — per constraint: a subtask waits for those the same
        // constraint removed after it and that are still out.
        // (`order: global`, the paper: it waits for every later removal still out.)
        let waits = remaining[k + 1..].iter().any(|o| global || o.by == out.by);
        if waits || v.state.it < out.since + plan.delay || Some(out.task) == watched {
            continue;
        }
        // (33) with a hysteresis band under the removal threshold.
        let threshold = (1.0 - plan.hysteresis) * v.state.thresholds[out.by];
        let worst = segment_cost_under(v, out.task, out.by, threshold);
        if worst >= threshold {
            continue;
        }
        let mut order = stack.order().to_vec();
        order.extend(decisions.iter().filter_map(|d| match d {
            Decision::PushBack { task, .. } => Some(*task),
            _ => None,
        }));
        order.push(out.task);
        if plan.check == PushbackCheck::Prediction && predicted(&order, out.by) >= threshold {
            continue;
        }
        remaining.remove(k);
        let why = format!(
            "safe: {} stays under {threshold:.4} along [q, q − J⁺e] (max V {worst:.4})",
            v.plan.constraints[out.by].name
        );
        decisions.push(Decision::PushBack { task: out.task, worst, threshold, why });
    }
    decisions
}

/// The largest cost of constraint `by` along the segment `[q, q − J⁺e]` of task `task`
/// (32), sampled; by the linearisation in Φ (default) or the full model. Stops early once
/// the threshold is reached.
pub fn segment_cost(v: &View, task: usize, by: usize) -> f64 {
    segment_cost_under(v, task, by, v.state.thresholds[by])
}

/// [`segment_cost`], stopping once `threshold` is reached.
fn segment_cost_under(v: &View, task: usize, by: usize, threshold: f64) -> f64 {
    let Some(plan) = v.plan.pushback.as_ref() else { return f64::INFINITY };
    let (e, j) = (&v.task(task).e, &v.task(task).j);
    let dq = -(pinv(j, v.plan.solver) * e); //                                        (k)
    let c = &v.plan.constraints[by];
    let eval = &v.snap.constraints[by];
    let mut worst: f64 = 0.0;
    for s in 0..=plan.samples {
        let step = &dq * (s as f64 / plan.samples as f64); //                         (k)
        let cost = if plan.predict == crate::compile::Predictor::Full {
            v.model.cost(c, &(v.q() + &step), v.scene).unwrap_or(f64::INFINITY)
        } else {
            // V(Φ(q) + ∂Φ/∂q · s Δq): the constraint predicted in its own space (32).
            v.model.cost_of_phi(c, &(&eval.phi + &eval.dphi * &step))
        };
        worst = worst.max(cost);
        if worst >= threshold {
            break;
        }
    }
    worst
}
