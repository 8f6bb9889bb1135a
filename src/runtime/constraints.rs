//! Constraint costs, their own-space gradients and the avoidance force (18)–(23), (43).

use nalgebra::{DMatrix, DVector};

pub use crate::math::CostEval as ConstraintEval;

/// The joint-limit cost (43): `V = ½ Σ δ_i² / Δq_i`, δ_i the distance past the
/// activation thresholds `q_min + ρΔq` and `q_max − ρΔq`. Φ = q.
pub fn joint_limits(q: &DVector<f64>, q_min: &[f64], q_max: &[f64], rho: f64) -> ConstraintEval {
    let k = q.len();
    let mut grad = DVector::zeros(k);
    let v = joint_limit_cost(q, q_min, q_max, rho, Some(&mut grad));
    ConstraintEval { v, phi: q.clone(), dphi: DMatrix::identity(k, k), grad }
}

/// `V` of (43) at `q`; writes `∂V/∂q` into `grad` when given.
pub fn joint_limit_cost(
    q: &DVector<f64>,
    q_min: &[f64],
    q_max: &[f64],
    rho: f64,
    mut grad: Option<&mut DVector<f64>>,
) -> f64 {
    let mut v = 0.0;
    for i in 0..q.len() {
        let range = q_max[i] - q_min[i];
        if !(range.is_finite() && range > 0.0) {
            continue;
        }
        let (lo, hi) = (q_min[i] + rho * range, q_max[i] - rho * range);
        let delta = if q[i] > hi {
            q[i] - hi
        } else if q[i] < lo {
            q[i] - lo
        } else {
            0.0
        };
        v += 0.5 * delta * delta / range;
        if let Some(g) = grad.as_deref_mut() {
            g[i] = delta / range;
        }
    }
    v
}
