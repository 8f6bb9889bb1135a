//! Layer 1: the prioritised law (6)/(7), the SVD pseudo-inverse, the transition (17).

use crate::compile::SolverPlan;
use nalgebra::{DMatrix, DVector};

/// The pseudo-inverse with the script's thresholds.
pub fn pinv(m: &DMatrix<f64>, tol: SolverPlan) -> DMatrix<f64> {
    crate::math::pinv(m, tolerance(tol))
}

pub fn tolerance(tol: SolverPlan) -> crate::math::Tolerance {
    crate::math::Tolerance { rel: tol.rel_tol, abs: tol.abs_tol, damping: tol.damping }
}

/// One level of the stack: its Jacobian and desired error velocity `ed* = −λ e` (9).
pub struct Level<'a> {
    pub j: &'a DMatrix<f64>,
    pub ed: DVector<f64>,
}

/// The result of the recursive resolution.
pub struct Resolution {
    /// `qd_n`, the joint velocity of the whole stack.
    pub qd: DVector<f64>,
    /// `P_n`, the projector on the null space of every task in the stack.  (k, k)
    pub p: DMatrix<f64>,
}

/// Recursive priority resolution (6), (7):
/// `qd_i = qd_{i−1} + (J_i P_{i−1})⁺ (ed_i − J_i qd_{i−1})`, `P_i = P_{i−1} − Jt_i⁺ Jt_i`.
pub fn resolve(levels: &[Level], k: usize, tol: SolverPlan) -> Resolution {
    resolve_with(levels, k, tol, |_, _| {})
}

/// [`resolve`], calling `each(i, qd_i)` after every level (the tests check (6) level by level).
pub fn resolve_with(
    levels: &[Level],
    k: usize,
    tol: SolverPlan,
    mut each: impl FnMut(usize, &DVector<f64>),
) -> Resolution {
    let mut qd = DVector::zeros(k); //                                  (k)
    let mut p = DMatrix::identity(k, k); //                             (k, k)
    for (i, level) in levels.iter().enumerate() {
        // P_0 = I: the first level needs no projection.
        let projected;
        let jt = if i == 0 {
            level.j
        } else {
            projected = level.j * &p;
            &projected
        }; //                                                            (m_i, k)
        // Thresholds relative to the task's own size (its Frobenius norm ≥ σ_max(J_i)).
        let jt_pinv = crate::math::pinv_scaled(jt, tolerance(tol), Some(level.j.norm())); //  (k, m_i)
        let mut residual = level.ed.clone(); //                          (m_i)
        residual.gemv(-1.0, level.j, &qd, 1.0);
        // P Jt⁺ = Jt⁺ in exact arithmetic; applying P keeps the step out of the higher
        // tasks' space numerically too, even when Jt is badly conditioned.
        let step = &jt_pinv * residual; //                               (k)
        if i == 0 {
            qd += step; //                                               (6)
        } else {
            qd.gemv(1.0, &p, &step, 1.0); //                             (6)
        }
        p.gemm(-1.0, &jt_pinv, jt, 1.0); //                             (7)
        each(i, &qd);
    }
    Resolution { qd, p }
}

/// The smooth transition of (17), joint-space form: after a stack change at `τ`,
/// `qd(t) = qd_n(t) + exp(−μ (t − τ)) (qd(τ⁻) − qd_n(τ))`.
#[derive(Clone, Debug)]
pub struct Transition {
    pub mu: Option<f64>,
    tau: f64,
    delta: DVector<f64>,
}

impl Transition {
    pub fn new(mu: Option<f64>, k: usize) -> Transition {
        Transition { mu, tau: 0.0, delta: DVector::zeros(k) }
    }

    /// Records a stack change at `t`: `before` was applied just before, `now` is what the
    /// new stack's law gives at `t`.
    pub fn change(&mut self, t: f64, before: &DVector<f64>, now: &DVector<f64>) {
        if self.mu.is_some() {
            self.tau = t;
            self.delta = before - now;
        }
    }

    /// The transient to add to the law's output at time `t` (zero when off).
    pub fn term(&self, t: f64) -> DVector<f64> {
        match self.mu {
            Some(mu) => &self.delta * (-mu * (t - self.tau)).exp(),
            None => DVector::zeros(self.delta.len()),
        }
    }
}

/// Uniform saturation: scale `qd` so that no joint exceeds its limit, keeping its direction.
pub fn saturate(qd: &mut DVector<f64>, v_max: &[f64]) -> bool {
    let ratio = qd
        .iter()
        .zip(v_max)
        .map(|(v, m)| if m.is_finite() && *m > 0.0 { v.abs() / m } else { 0.0 })
        .fold(0.0, f64::max);
    if ratio > 1.0 {
        *qd /= ratio;
        true
    } else {
        false
    }
}
