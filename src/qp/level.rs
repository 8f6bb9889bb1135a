//! One level of the HQP, `min ½‖M z − r‖²  s.t.  G z ≤ h`, by a primal active-set method
//! (Nocedal & Wright, Algorithm 16.3; the cascade of Kanoun et al. that Escande, Mansard
//! & Wieber make fast): from a feasible `z`, a working set `W` of rows held as equalities.
//! Each iteration heads for the least-squares point on `G_W y = h_W` (the smallest step,
//! the law's thresholded pseudo-inverse) as far as the other rows allow; a row that stops
//! it joins `W`; at the least-squares point, the row with the most negative multiplier
//! leaves `W`, and with none the point is optimal (KKT: `Mᵀ(M z − r) + G_Wᵀ λ = 0`,
//! `λ ≥ 0`). The optimum is the least-squares solution of an equality-constrained problem,
//! so it is exact to rounding, not to an interior-point tolerance; every iterate is
//! feasible, and none is worse than the one before.

use crate::math::{Tolerance, pinv_and_null, pinv_scaled};
use nalgebra::{DMatrix, DVector};

/// A row holds when `g·z ≤ h + FEAS_TOL (1 + |h|)`; at the start, such a row with its slack
/// below that is active.
const FEAS_TOL: f64 = 1e-10;
/// A step shorter than this (relative to `1 + ‖z‖`) is no step: it is taken whole, with no
/// row to stop it (else a correction of rounding onto two rows active together, one an ulp
/// past its bound, adds and drops that row forever).
const STEP_TOL: f64 = 1e-11;
/// A row stops a step `p` when `g·p > BLOCK_TOL ‖g‖ ‖p‖`.
const BLOCK_TOL: f64 = 1e-12;
/// A multiplier counts as negative below `−DUAL_TOL (‖Mᵀ(M z − r)‖ + 10⁻⁴ ‖Mᵀ r‖)` (rows
/// of unit norm; the second term the rounding of a gradient that vanishes).
const DUAL_TOL: f64 = 1e-10;
/// Singular values (or pivots) of the unit-norm working rows below this (relative) mean
/// dependent rows.
const RANK_TOL: f64 = 1e-9;
/// A row of `G` this small beside its norm in `qd` space is rounding: the levels above
/// hold what it limits, and it is left out (else its noise would point it anywhere).
pub const DEAD_TOL: f64 = 1e-10;
/// A start row joins `W` when it is this independent of those already in (the norm of its
/// unit row after projection off them).
const INDEPENDENT: f64 = 1e-8;

/// The level's data in the coordinates `z` of the freedom the levels above leave.
pub struct LevelQp<'a> {
    pub m: &'a DMatrix<f64>, //                                              (m_i, n)
    pub r: &'a DVector<f64>, //                                              (m_i)
    pub g: &'a DMatrix<f64>, //                                              (p, n)
    pub h: &'a DVector<f64>, //                                              (p)
    /// The law's threshold on `M`'s singular values, and its reference (`‖J_i‖`).
    pub tol: Tolerance,
    pub scale: Option<f64>,
    /// Each row's norm before the reduction to `z` (`‖a_s‖` of `G = A N`, `N` orthonormal):
    /// a row whose `‖g_s‖` is below [`DEAD_TOL`] of it no longer moves with `z`.  (p)
    pub row_norms: &'a [f64],
}

/// How the method stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// At a KKT point: the level's exact optimum.
    Optimal,
    /// At the iteration cap, on a feasible point short of the optimum.
    Capped,
}

#[derive(Clone, Debug)]
pub struct Solution {
    pub z: DVector<f64>, //                                                  (n)
    /// The rows held as equalities at the end.
    pub work: Vec<usize>,
    pub iterations: u32,
    pub ended: Ended,
}

/// Solves the level from the feasible `z` (its rows with a slack below `active` start in
/// the working set), in at most `max_iter` least-squares solves.
pub fn solve(qp: &LevelQp, z: DVector<f64>, active: f64, max_iter: u32) -> Solution {
    let norms = live_norms(qp);
    let g0 = qp.m.tr_mul(qp.r).norm(); //                              ‖∇f‖ at z = 0
    let mut z = z;
    let mut gz = qp.g * &z; //                                               (p)
    let mut work = start(qp, &gz, &norms, active);
    let mut iterations = 0;
    while iterations < max_iter {
        iterations += 1;
        let eq = Eqp::on(qp, &work, &norms);
        let y = eq.point(qp, &z);
        let p = &y - &z; //                                                  (n)
        let gp = qp.g * &p; //                                               (p)
        if let Some((s, alpha)) = blocking(qp, &z, &p, (&gz, &gp), &work, &norms) {
            z.axpy(alpha, &p, 1.0);
            gz.axpy(alpha, &gp, 1.0);
            work.push(s);
            continue;
        }
        z = y;
        gz += gp;
        if work.is_empty() {
            return Solution { z, work, iterations, ended: Ended::Optimal };
        }
        match most_negative(qp, &eq, &z, g0) {
            Some(i) => {
                work.remove(i);
            }
            None => return Solution { z, work, iterations, ended: Ended::Optimal },
        }
    }
    Solution { z, work, iterations, ended: Ended::Capped }
}

/// The least-squares point on the rows `guess` (a working set that solved this level in the
/// period before), when it is the optimum: it meets every row and no multiplier is
/// negative — KKT, so no less exact than [`solve`]. None (one least-squares solve spent)
/// when it is not.
pub fn guess(qp: &LevelQp, guess: &[usize]) -> Option<Solution> {
    let norms = live_norms(qp);
    if guess.iter().any(|&s| s >= norms.len() || norms[s] == 0.0) {
        return None;
    }
    let z = DVector::zeros(qp.g.ncols());
    let eq = Eqp::on(qp, guess, &norms);
    let y = eq.point(qp, &z);
    let gy = qp.g * &y; //                                                   (p)
    let holds = (0..norms.len()).all(|s| gy[s] <= qp.h[s] + FEAS_TOL * (1.0 + qp.h[s].abs()));
    let g0 = qp.m.tr_mul(qp.r).norm();
    (holds && (guess.is_empty() || most_negative(qp, &eq, &y, g0).is_none())).then(|| Solution {
        z: y,
        work: guess.to_vec(),
        iterations: 1,
        ended: Ended::Optimal,
    })
}

/// `‖g_s‖` per row, 0 for a row the levels above already hold (below [`DEAD_TOL`]).
fn live_norms(qp: &LevelQp) -> Vec<f64> {
    (0..qp.g.nrows())
        .map(|s| qp.g.row(s).norm())
        .zip(qp.row_norms)
        .map(|(n, a)| if n > DEAD_TOL * a { n } else { 0.0 })
        .collect()
}

/// At the least-squares point `z` of the working set: `∇f + Ĝ_Wᵀ λ̂ = 0` on unit rows,
/// `λ̂ = −(Ĝ_W⁺)ᵀ ∇f`; the place in `W` of the most negative multiplier, if one is.
fn most_negative(qp: &LevelQp, eq: &Eqp, z: &DVector<f64>, g0: f64) -> Option<usize> {
    let grad = qp.m.tr_mul(&(qp.m * z - qp.r)); //                          (n)
    let lambda = -eq.pinv.tr_mul(&grad); //                                  (w)
    let worst = (0..lambda.len()).min_by(|&a, &b| lambda[a].total_cmp(&lambda[b]))?;
    (lambda[worst] < -DUAL_TOL * (grad.norm() + 1e-4 * g0)).then_some(worst)
}

/// The rows active at `z` (slack below `active (1 + |h|)`, or past the bound; `gz = G z`),
/// tightest first, each independent of those before: the working set the method starts from.
fn start(qp: &LevelQp, gz: &DVector<f64>, norms: &[f64], active: f64) -> Vec<usize> {
    let slack = |s: usize| qp.h[s] - gz[s];
    let mut candidates: Vec<usize> = (0..qp.g.nrows())
        .filter(|&s| norms[s] > 0.0 && slack(s) <= active.max(FEAS_TOL) * (1.0 + qp.h[s].abs()))
        .collect();
    candidates.sort_by(|&a, &b| (slack(a) / norms[a]).total_cmp(&(slack(b) / norms[b])));
    let mut basis: Vec<DVector<f64>> = vec![];
    let mut work = vec![];
    for s in candidates {
        if basis.len() == qp.g.ncols() {
            break;
        }
        let mut u = qp.g.row(s).transpose() / norms[s]; //                   (n)
        for _ in 0..2 {
            for b in &basis {
                let d = b.dot(&u);
                u.axpy(-d, b, 1.0);
            }
        }
        let n = u.norm();
        if n > INDEPENDENT {
            basis.push(u / n);
            work.push(s);
        }
    }
    work
}

/// The equality-constrained least squares of a working set: `Ĝ_W⁺` and an orthonormal
/// basis `Z` of the null space of `G_W` (unit rows, `ĥ_W` the bounds scaled alike).
struct Eqp {
    gw: DMatrix<f64>,   //                                                   (w, n)
    hw: DVector<f64>,   //                                                   (w)
    pinv: DMatrix<f64>, //                                                   (n, w)
    /// None: the whole space (an empty working set).
    null: Option<DMatrix<f64>>, //                                           (n, t)
}

impl Eqp {
    fn on(qp: &LevelQp, work: &[usize], norms: &[f64]) -> Eqp {
        let n = qp.g.ncols();
        let gw = DMatrix::from_fn(work.len(), n, |i, c| qp.g[(work[i], c)] / norms[work[i]]);
        let hw = DVector::from_fn(work.len(), |i, _| qp.h[work[i]] / norms[work[i]]);
        if work.is_empty() {
            return Eqp { gw, hw, pinv: DMatrix::zeros(n, 0), null: None };
        }
        let (pinv, null) =
            by_qr(&gw).unwrap_or_else(|| pinv_and_null(&gw, Tolerance { rel: RANK_TOL, abs: 0.0, damping: 0.0 }));
        Eqp { gw, hw, pinv, null: Some(null) }
    }

    /// The least-squares point on `G_W y = h_W` closest to `z`: first onto the rows
    /// (`z_W = z + Ĝ_W⁺ (ĥ_W − Ĝ_W z)`), then `y = z_W + Z (M Z)⁺ (r − M z_W)`.      (n)
    fn point(&self, qp: &LevelQp, z: &DVector<f64>) -> DVector<f64> {
        let mut zw = z.clone();
        if !self.hw.is_empty() {
            let over = &self.hw - &self.gw * z; //                           (w)
            zw.gemv(1.0, &self.pinv, &over, 1.0);
        }
        let mut res = qp.r.clone(); //                                       (m_i)
        res.gemv(-1.0, qp.m, &zw, 1.0);
        match &self.null {
            None => zw += pinv_scaled(qp.m, qp.tol, qp.scale) * res, //       Z = I
            Some(null) if null.ncols() > 0 => {
                let mz = qp.m * null; //                                     (m_i, t)
                let u = pinv_scaled(&mz, qp.tol, qp.scale) * res; //         (t)
                zw.gemv(1.0, null, &u, 1.0);
            }
            Some(_) => {}
        }
        zw
    }
}

/// `Ĝ_Wᵀ = Q R` (Householder): `Ĝ_W⁺ = Q₁ R⁻ᵀ` and the null space `Q₂`; None when the rows
/// are (nearly) dependent, for the SVD to sort out.                      ((n, w), (n, n − w))
fn by_qr(gw: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let (w, n) = gw.shape();
    if w > n {
        return None;
    }
    let qr = gw.transpose().qr();
    let r = qr.r(); //                                                       (w, w)
    let d = r.diagonal().abs();
    if d.min() <= RANK_TOL * d.max() {
        return None;
    }
    let mut qt = DMatrix::identity(n, n); //                                 (n, n)
    qr.q_tr_mul(&mut qt); //                                                 Qᵀ
    // Ĝ_W⁺ᵀ = R⁻¹ Q₁ᵀ.
    let pinv_t = r.solve_upper_triangular(&qt.rows(0, w).into_owned())?; //  (w, n)
    Some((pinv_t.transpose(), qt.rows(w, n - w).transpose()))
}

/// The first row outside `W` that the step `z → z + p` would cross, and how far along the
/// step it is (`α < 1`); None when the whole step is feasible (`gz = G z`, `gp = G p`).
fn blocking(
    qp: &LevelQp,
    z: &DVector<f64>,
    p: &DVector<f64>,
    (gz, gp): (&DVector<f64>, &DVector<f64>),
    work: &[usize],
    norms: &[f64],
) -> Option<(usize, f64)> {
    let pn = p.norm();
    if pn <= STEP_TOL * (1.0 + z.norm()) {
        return None;
    }
    let mut best: Option<(usize, f64)> = None;
    for s in (0..qp.g.nrows()).filter(|s| !work.contains(s)) {
        if norms[s] == 0.0 || gp[s] <= BLOCK_TOL * norms[s] * pn {
            continue;
        }
        let alpha = (qp.h[s] - gz[s]).max(0.0) / gp[s];
        if alpha < 1.0 && best.is_none_or(|(_, a)| alpha < a) {
            best = Some((s, alpha));
        }
    }
    best
}
