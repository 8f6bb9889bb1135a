//! Layer 1 as functions of the read-only [`View`]: the levels of (6) over a stack order,
//! the avoidance force (21)–(23), the law's target velocity, the cost (24) predicts for a
//! stack, and which part of the law gave a non-finite command. The runner adds the
//! transition (17), the state it keeps; layers 2 and 3 predict with the same target.

use super::fault::{Failure, Fault};
use super::law::{Level, Resolution, resolve, resolve_with, saturate, tolerance};
use super::snapshot::View;
use crate::compile::{Saturation, SolverPlan};
use nalgebra::DVector;

/// The levels of (6) for `order`, then the look-ahead task (unless it runs open loop).
pub fn levels<'a>(v: &View<'a>, order: &[usize]) -> Vec<Level<'a>> {
    let (s, snap) = (v.state, v.snap);
    let mut levels: Vec<Level> =
        order.iter().map(|&i| Level { j: &snap.tasks[i].j, ed: &snap.tasks[i].e * -s.gains[i] }).collect();
    if let Some(l) = s.stack.lookahead().filter(|l| l.open_loop.is_none()) {
        let e = &l.select * &s.q - &l.target;
        levels.push(Level { j: &l.select, ed: e * -l.gain });
    }
    levels
}

/// The avoidance force `f = Σ γ_c f_c` (21), (22).                                    (k)
pub fn force(v: &View) -> DVector<f64> {
    let mut f = DVector::zeros(v.state.q.len());
    for (i, c) in v.snap.constraints.iter().enumerate() {
        f += c.force(tolerance(v.plan.solver)) * v.state.weights[i];
    }
    f
}

/// The law's target velocity for `order`, without the transition's transient: (6)/(7),
/// the open-loop look-ahead in the null space, and the avoidance term (23).          (k)
pub fn target(v: &View, order: &[usize]) -> DVector<f64> {
    let res = fit_speed_limits(v, &levels(v, order));
    let mut qd = res.qd;
    if let Some(open) = v.state.stack.lookahead().and_then(|l| l.open_loop.as_ref()) {
        qd += &res.p * open;
    }
    if let Some(kappa) = v.plan.kappa {
        qd += &res.p * force(v) * kappa; //                                             (23)
    }
    qd
}

/// (6)/(7) for `levels`, within the joints' speed limits. **Choice** (`solver { saturation:
/// damp }`, the default): a command over a limit is not scaled down but damped — the levels
/// are resolved as damped least squares with the least damping (relative to each level's
/// size, as `solver { damping }`; bisection to 1e-3) that brings it within the limits.
/// Scaling keeps the command's direction, and near a singular configuration of the features
/// that is the singular direction: the step overshoots and the command flips every period
/// (experiment A, gains ×2: q2 saturated, a period-2 oscillation). A look-ahead's command
/// (a joint servo, large by design) is scaled, as is every command under `saturation:
/// scale` (the law as printed); the runner's saturation does that afterwards.
fn fit_speed_limits(v: &View, levels: &[Level]) -> Resolution {
    let k = v.state.q.len();
    let solver = v.plan.solver;
    let res = resolve(levels, k, solver);
    let over =
        |qd: &DVector<f64>| qd.iter().zip(&v.plan.robot.v_max).any(|(x, m)| m.is_finite() && *m > 0.0 && x.abs() > *m);
    let damps = solver.saturation == Saturation::Damp && v.state.stack.lookahead().is_none();
    if !damps || !over(&res.qd) {
        return res;
    }
    let at = |d: f64| resolve(levels, k, SolverPlan { damping: d, ..solver });
    let most = at(1.0);
    if over(&most.qd) {
        return most; // still over: the runner scales what is left
    }
    let (mut lo, mut hi, mut fit) = (solver.damping, 1.0, most);
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        let r = at(mid);
        if over(&r.qd) {
            lo = mid;
        } else {
            (hi, fit) = (mid, r);
        }
    }
    fit
}

/// Constraint `c`'s cost predicted by (24) if the stack were `order`: the law's target
/// velocity, saturated, over layer 2's horizon. Zero without layer 2.
pub fn predicted(v: &View, order: &[usize], c: usize) -> f64 {
    let Some(remove) = &v.plan.remove else { return 0.0 };
    let mut qd = target(v, order);
    saturate(&mut qd, &v.plan.robot.v_max);
    let q_hat = &v.state.q + qd * remove.horizon; //                                    (24)
    v.predicted_cost(c, &q_hat)
}

/// The part of the law that gave a non-finite command: a level's pseudo-inverse, the
/// avoidance force of a constraint, or the transition.
pub fn numeric_culprit(v: &View) -> Fault {
    let order = v.state.stack.order();
    let mut first_bad = None;
    resolve_with(&levels(v, order), v.state.q.len(), v.plan.solver, |i, qd| {
        if first_bad.is_none() && qd.iter().any(|x| !x.is_finite()) {
            first_bad = Some(i);
        }
    });
    if let Some(i) = first_bad {
        return match order.get(i) {
            Some(&task) => {
                let t = &v.plan.tasks[task];
                let m = format!("the pseudo-inverse of level {} (task `{}`) gave a non-finite velocity", i + 1, t.name);
                Fault::new(Failure::Numeric, m).at(t.span)
            }
            None => Fault::new(Failure::Numeric, "the look-ahead task gave a non-finite velocity"),
        };
    }
    for (i, c) in v.snap.constraints.iter().enumerate() {
        if c.force(tolerance(v.plan.solver)).iter().any(|x| !x.is_finite()) {
            let decl = &v.plan.constraints[i];
            let m = format!("the avoidance force of constraint `{}` is not finite", decl.name);
            return Fault::new(Failure::Numeric, m).at(decl.span);
        }
    }
    Fault::new(Failure::Numeric, "the transition (17) gave a non-finite velocity")
}
