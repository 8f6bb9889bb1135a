//! Shared numerics below both the runtime and the simulator: the thresholded pseudo-inverse.

use nalgebra::{DMatrix, DVector};

/// Singular-value thresholds of the pseudo-inverse: values below
/// `max(rel · σ_max, abs)` count as zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub rel: f64,
    pub abs: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance { rel: 1e-6, abs: 1e-10 }
    }
}

/// Moore–Penrose pseudo-inverse by SVD, `A⁺ = V Σ⁺ Uᵀ`.                      (c, r)
pub fn pinv(m: &DMatrix<f64>, tol: Tolerance) -> DMatrix<f64> {
    let (r, c) = m.shape();
    if r == 0 || c == 0 {
        return DMatrix::zeros(c, r);
    }
    let svd = m.clone().svd(true, true);
    let (Some(u), Some(vt)) = (&svd.u, &svd.v_t) else {
        return DMatrix::zeros(c, r);
    };
    let cut = (tol.rel * svd.singular_values.max()).max(tol.abs);
    let mut out = DMatrix::zeros(c, r);
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s > cut {
            out += (vt.row(i).transpose() / s) * u.column(i).transpose();
        }
    }
    out
}

/// The smallest over the largest singular value (0 for a zero matrix).
pub fn inverse_condition(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    let s = m.clone().singular_values();
    let max = s.max();
    if max <= 0.0 { 0.0 } else { s.min() / max }
}

/// A constraint at one configuration: `V(Φ(q))`, `Φ`, `∂Φ/∂q` and `∇_Φ V`.
#[derive(Clone, Debug)]
pub struct CostEval {
    pub v: f64,
    /// Φ(q), the constraint's own coordinates.                              (p)
    pub phi: DVector<f64>,
    /// ∂Φ/∂q.                                                               (p, k)
    pub dphi: DMatrix<f64>,
    /// ∇_Φ V.                                                               (p)
    pub grad: DVector<f64>,
}

impl CostEval {
    /// A constraint that is inactive here: zero cost, zero gradient.
    pub fn zero(p: usize, k: usize) -> CostEval {
        CostEval {
            v: 0.0,
            phi: DVector::zeros(p),
            dphi: DMatrix::zeros(p, k),
            grad: DVector::zeros(p),
        }
    }

    /// The avoidance force in joint space, `f_c = −(∂Φ/∂q)⁺ ∇_Φ V` (20).     (k)
    pub fn force(&self, tol: Tolerance) -> DVector<f64> {
        if self.grad.iter().all(|g| *g == 0.0) {
            return DVector::zeros(self.dphi.ncols());
        }
        -(pinv(&self.dphi, tol) * &self.grad)
    }

    /// `∇_q V = (∂Φ/∂q)ᵀ ∇_Φ V`, for finite-difference tests.                (k)
    pub fn gradient_q(&self) -> DVector<f64> {
        self.dphi.transpose() * &self.grad
    }
}
