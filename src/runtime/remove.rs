//! Layer 2 — remove a subtask when a constraint is predicted violated (24)–(28): reads
//! the view, returns a decision.

use super::events::Criteria;
use super::law::{pinv, tolerance};
use super::snapshot::View;
use super::stack::Decision;
use crate::compile::{ConstraintKind, Criterion};
use crate::sim::scene::Scene;
use nalgebra::{DMatrix, DVector};

/// Predicts `q̂ = q + Δt_p qd` (24); if a constraint would exceed its threshold, decides
/// which subtask to remove by the criteria (or that nothing can be removed).
pub fn decide(v: &View, qd: &DVector<f64>) -> Option<Decision> {
    let plan = v.plan.remove.as_ref()?;
    let thresholds = &v.state.thresholds;
    let q_hat = v.q() + qd * plan.horizon;
    // (constraint, predicted V, V / threshold, the scene it is predicted in). While an object
    // moves, (24) also puts it where the scenario's move takes it by the end of the horizon
    // (`remove { scene: ahead }`, a rule of ours): the robot is moved over the horizon, and
    // an object the scenario moves is as known (A with the plate nearer the camera: 97 of
    // 200 runs lose a dot with the scene now, 19 with it; README, "Scene families").
    let mut worst: Option<(usize, f64, f64, &Scene)> = None;
    for scene in v.predicted_scenes() {
        let predicted = v.model.costs(&v.plan.constraints, &q_hat, scene);
        for (i, p) in predicted.into_iter().enumerate() {
            // A prediction the model cannot make (the point would pass behind the camera) is
            // taken as a violation: the current motion must not continue.
            let p = p.unwrap_or(f64::INFINITY);
            let ratio = p / thresholds[i];
            if p > thresholds[i] && worst.is_none_or(|(_, _, w, _)| ratio > w) {
                worst = Some((i, p, ratio, scene));
            }
        }
    }
    let (c, predicted, _, scene) = worst?;
    let threshold = thresholds[c];
    let cname = &v.plan.constraints[c].name;
    let shown = if predicted.is_finite() { format!("{predicted:.4}") } else { "unbounded".to_string() };
    let stack = &v.state.stack;
    // **Choice**: while a look-ahead runs, a violation predicted of another constraint than
    // the one it goes round stops it first: the special task is what drives the robot where
    // no subtask would, and removing subtasks would only free DOF for it.
    let stop_first = plan.during_lookahead == crate::compile::DuringLookahead::StopLookahead;
    if let Some(l) = stack.lookahead().filter(|_| stop_first) {
        let goes_round = stack.out().iter().find(|o| o.task == l.watched).map(|o| o.by);
        if goes_round != Some(c) {
            let why = format!(
                "{cname} predicted V {shown} > {threshold:.4} in {:.0} ms with {} in the stack: the look-ahead stops first",
                plan.horizon * 1000.0,
                l.name
            );
            return Some(Decision::StopLookahead { why });
        }
    }
    let candidates: Vec<usize> = stack.order().iter().copied().filter(|&i| !stack.is_protected(i)).collect();
    let Some(&first) = candidates.first() else {
        let why = format!(
            "{cname} predicted violated (V {shown} > {threshold:.4}) but every subtask in the stack is protected"
        );
        return Some(Decision::NothingToRemove { by: c, predicted, threshold, why });
    };
    // The violated constraint's force where the violation is predicted, q̂ (revised: at
    // the current q a joint-limit force is still zero, and every candidate would score 0).
    let at_hat = v.model.constraint_at(&v.plan.constraints[c], &q_hat, scene);
    let eval = at_hat.as_ref().unwrap_or(&v.snap.constraints[c]);
    let f = eval.force(tolerance(v.plan.solver)) * v.state.weights[c]; //                 (k)
    let joint = matches!(v.plan.constraints[c].kind, ConstraintKind::JointLimits { .. })
        .then(|| eval.grad.iamax())
        .filter(|&j| eval.grad[j] != 0.0)
        .map(|j| (j, eval.grad[j] > 0.0)); // the cost grows towards the limit it nears
    let criteria = criteria(v, &f, plan.criterion, plan.c1 == crate::compile::C1Form::Cosine);
    let task = criteria
        .iter()
        .filter(|(_, x)| !x.protected)
        .min_by(|(_, a), (_, b)| rank(a).total_cmp(&rank(b)).then(b.c1.total_cmp(&a.c1)))
        .map_or(first, |(i, _)| *i);
    // Said when the violation is predicted with the objects where their moves take them.
    let ahead = if std::ptr::eq(scene, v.scene) { "" } else { ", objects moved on" };
    let why = format!("{cname} predicted V {shown} > {threshold:.4} in {:.0} ms{ahead}", plan.horizon * 1000.0);
    Some(Decision::Remove {
        task,
        by: c,
        predicted,
        threshold,
        why,
        criteria: criteria.into_iter().map(|(_, x)| x).collect(),
        error: v.task(task).e.norm(),
        joint,
    })
}

/// C1' (25), (26) and C2 (27) of every subtask in the stack, ranked for `criterion`.
fn criteria(v: &View, f: &DVector<f64>, criterion: Criterion, cosine: bool) -> Vec<(usize, Criteria)> {
    let k = v.q().len();
    let stack = &v.state.stack;
    let mut out: Vec<(usize, Criteria)> = stack
        .order()
        .iter()
        .map(|&i| {
            let (e, j) = (&v.task(i).e, &v.task(i).j);
            let jp = pinv(j, v.plan.solver); //                                          (k, m)
            // (26) as printed, ⟨J⁺e, f⟩/‖e‖; or, with `c1: cosine`, the paper's "only based on
            // the velocity direction": J⁺e/‖e‖ still scales with ‖J⁺‖, so a subtask with
            // small singular values wins whatever its direction.
            let dq = &jp * e; //                                                         (k)
            let n = if cosine { dq.norm() * f.norm() } else { e.norm() };
            let c1 = if n > 1e-12 { dq.dot(f) / n } else { 0.0 }; //                    (26)
            let c2 = ((DMatrix::identity(k, k) - &jp * j) * f).norm(); //                (27)
            let protected = stack.is_protected(i);
            (i, Criteria { task: v.task_name(i).to_string(), c1, c2, rank: None, protected })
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
        let r = match criterion {
            Criterion::C1 => r1[x],
            Criterion::C2 => r2[x],
            Criterion::Both => r1[x] + r2[x],
        };
        // A protected subtask is no candidate: it has no rank.
        c.rank = (!c.protected).then_some(r);
    }
    out
}

/// The rank of a candidate (protected subtasks, with none, come last).
fn rank(c: &Criteria) -> f64 {
    c.rank.unwrap_or(f64::INFINITY)
}
