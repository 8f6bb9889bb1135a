//! The active-set guess before the interior-point solve: project `qd_sot` onto the rows it
//! breaks, and accept the projection when it meets the KKT conditions of the QP check.
//!
//! `min ½‖x − x₀‖²  s.t.  A x ≤ b` is convex, so a point that is feasible, with multipliers
//! `λ ≥ 0` on a working set `W` and `x = x₀ − A_Wᵀ λ`, `A_W x = b_W`, is *the* solution.
//! The guess starts from the broken rows, then a few primal active-set steps (add a row the
//! projection breaks, drop a row with `λ < 0`); when it does not settle, or `A_W A_Wᵀ` is
//! singular, the caller solves with Clarabel.

use super::OneSided;
use nalgebra::{DMatrix, DVector};

/// How many working-set changes the guess tries before giving up.
const MAX_STEPS: usize = 8;
/// A row holds when `a·x ≤ b + FEAS_TOL (1 + |b|)`; a multiplier counts as negative below
/// `−DUAL_TOL`.
const FEAS_TOL: f64 = 1e-10;
const DUAL_TOL: f64 = 1e-12;
/// The smallest pivot of the Cholesky factor of `A_W A_Wᵀ`, relative to the largest.
const COND_TOL: f64 = 1e-6;

/// The projection of `x0` on the rows, when a small working set explains it (else None).
pub fn guess(rows: &OneSided, x0: &DVector<f64>) -> Option<DVector<f64>> {
    let over = |x: &DVector<f64>, s: usize| rows.a.row(s).transpose().dot(x) - rows.b[s];
    let tol = |s: usize| FEAS_TOL * (1.0 + rows.b[s].abs());
    let mut work: Vec<usize> = (0..rows.len()).filter(|&s| over(x0, s) > tol(s)).collect();
    for _ in 0..MAX_STEPS {
        let (x, lambda) = project(rows, x0, &work)?;
        if let Some(i) = (0..work.len()).min_by(|&i, &j| lambda[i].total_cmp(&lambda[j])) {
            if lambda[i] < -DUAL_TOL {
                work.remove(i);
                continue;
            }
        }
        let worst = (0..rows.len())
            .filter(|s| !work.contains(s))
            .map(|s| (s, over(&x, s) - tol(s)))
            .filter(|(_, e)| *e > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            None => return Some(x),
            Some((s, _)) => work.push(s),
        }
    }
    None
}

/// `x = x₀ − A_Wᵀ λ` with `A_W x = b_W`: `(A_W A_Wᵀ) λ = A_W x₀ − b_W`.
fn project(rows: &OneSided, x0: &DVector<f64>, work: &[usize]) -> Option<(DVector<f64>, DVector<f64>)> {
    let n = x0.len();
    if work.len() > n {
        return None;
    }
    let aw = DMatrix::from_fn(work.len(), n, |r, c| rows.a[(work[r], c)]); //      (w, n)
    let rhs = DVector::from_fn(work.len(), |r, _| rows.a.row(work[r]).transpose().dot(x0) - rows.b[work[r]]);
    let gram = &aw * aw.transpose(); //                                            (w, w)
    let chol = gram.cholesky()?;
    // A nearly dependent working set gives huge multipliers: leave it to the solver.
    let d = chol.l_dirty().diagonal();
    if d.min() < COND_TOL * d.max() {
        return None;
    }
    let lambda = chol.solve(&rhs); //                                               (w)
    if lambda.iter().any(|l| !l.is_finite()) {
        return None;
    }
    Some((x0 - aw.transpose() * &lambda, lambda))
}
