//! Shared numerics below both the runtime and the simulator: the thresholded pseudo-inverse.

use nalgebra::{DMatrix, DVector};

/// Singular-value thresholds of the pseudo-inverse: values below
/// `max(rel · σ_max, abs)` count as zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub rel: f64,
    pub abs: f64,
    /// Damping relative to the scale: σ⁺ = σ / (σ² + (damping · scale)²) instead of 1/σ.
    /// 0 (the default) is the plain thresholded pseudo-inverse.
    pub damping: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance { rel: 1e-6, abs: 1e-10, damping: 0.0 }
    }
}

/// One-sided Jacobi (Hestenes) SVD of `B` (p × r, r small): rotations `V` such that the
/// columns of `W = B V` are orthogonal; `σ_j = |w_j|`. Accurate on rank-deficient input,
/// where nalgebra 0.35's `svd(true, true)` is not (dimforge/nalgebra#1172).
fn jacobi(b: DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let r = b.ncols();
    let mut w = b;
    let mut v = DMatrix::identity(r, r);
    for _sweep in 0..60 {
        let mut off: f64 = 0.0;
        for i in 0..r {
            for j in i + 1..r {
                let (alpha, beta) = (w.column(i).norm_squared(), w.column(j).norm_squared());
                let gamma = w.column(i).dot(&w.column(j));
                if alpha == 0.0 || beta == 0.0 || gamma.abs() <= 1e-15 * (alpha * beta).sqrt() {
                    continue;
                }
                off = off.max(gamma.abs() / (alpha * beta).sqrt());
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for m in [&mut w, &mut v] {
                    for k in 0..m.nrows() {
                        let (x, y) = (m[(k, i)], m[(k, j)]);
                        m[(k, i)] = c * x - s * y;
                        m[(k, j)] = s * x + c * y;
                    }
                }
            }
        }
        if off <= 1e-15 {
            break;
        }
    }
    (w, v)
}

/// Moore–Penrose pseudo-inverse by SVD, `A⁺ = V Σ⁺ Uᵀ`.                      (c, r)
pub fn pinv(m: &DMatrix<f64>, tol: Tolerance) -> DMatrix<f64> {
    pinv_scaled(m, tol, None)
}

/// [`pinv`] with the relative threshold taken against `scale` instead of the matrix's own
/// largest singular value: `σ ≤ max(rel · scale, abs)` counts as zero. The law passes the
/// size of the unprojected task Jacobian, so that a task whose projection has almost
/// vanished (it nearly repeats the higher tasks) is dropped, not inverted.
pub fn pinv_scaled(m: &DMatrix<f64>, tol: Tolerance, scale: Option<f64>) -> DMatrix<f64> {
    let (r, c) = m.shape();
    if r == 0 || c == 0 {
        return DMatrix::zeros(c, r);
    }
    // A single row (or column) a: a⁺ = aᵀ / |a|², no decomposition needed.
    if r == 1 || c == 1 {
        let n2 = m.norm_squared();
        let cut = scale.map_or(tol.abs, |s| (tol.rel * s).max(tol.abs));
        let d = tol.damping * scale.unwrap_or(n2.sqrt());
        return if n2.sqrt() > cut { m.transpose() / (n2 + d * d) } else { DMatrix::zeros(c, r) };
    }
    // Orthogonalise the shorter side: B = Aᵀ when A is wide, B = A when tall.
    let wide = r <= c;
    let (w, v) = jacobi(if wide { m.transpose() } else { m.clone() });
    let sigma: Vec<f64> = (0..w.ncols()).map(|j| w.column(j).norm()).collect();
    let reference = scale.unwrap_or_else(|| sigma.iter().copied().fold(0.0, f64::max));
    let cut = (tol.rel * reference).max(tol.abs);
    let d2 = (tol.damping * reference).powi(2);
    let mut out = DMatrix::zeros(c, r);
    for (j, &s) in sigma.iter().enumerate() {
        if s > cut {
            // wide: A⁺ = Σ w_j v_jᵀ / σ_j²; tall: A⁺ = Σ v_j w_jᵀ / σ_j²
            let (a, b) = if wide { (w.column(j), v.column(j)) } else { (v.column(j), w.column(j)) };
            out.ger(1.0 / (s * s + d2), &a, &b, 1.0); //                rank-1 update
        }
    }
    out
}

/// An orthonormal basis of the null space of `m` (r, c): the right singular directions whose
/// singular value is at most `max(rel · scale, abs)`, `scale` defaulting to `σ_max(m)` as
/// in [`pinv_scaled`], so that a direction [`pinv_scaled`] drops is a null direction here.  (c, c − rank)
pub fn null_space(m: &DMatrix<f64>, tol: Tolerance, scale: Option<f64>) -> DMatrix<f64> {
    let (r, c) = m.shape();
    if r == 0 || c == 0 {
        return DMatrix::identity(c, c);
    }
    let cut =
        |sigma: &[f64]| (tol.rel * scale.unwrap_or_else(|| sigma.iter().copied().fold(0.0, f64::max))).max(tol.abs);
    if r >= c {
        // Tall: A V = W, σ_j = |w_j|, and v_j is a null direction when σ_j ≈ 0.
        let (w, v) = jacobi(m.clone());
        let sigma: Vec<f64> = (0..c).map(|j| w.column(j).norm()).collect();
        let cut = cut(&sigma);
        let null: Vec<usize> = (0..c).filter(|&j| sigma[j] <= cut).collect();
        return DMatrix::from_fn(c, null.len(), |i, j| v[(i, null[j])]);
    }
    // Wide: Aᵀ V = W (the short side, as `pinv` does); w_j / σ_j span the row space, and
    // the null space is its orthogonal complement.
    let (w, _) = jacobi(m.transpose());
    let sigma: Vec<f64> = (0..r).map(|j| w.column(j).norm()).collect();
    let cut = cut(&sigma);
    let basis: Vec<DVector<f64>> = (0..r).filter(|&j| sigma[j] > cut).map(|j| w.column(j) / sigma[j]).collect();
    complement(basis, c)
}

/// [`pinv`] and [`null_space`] of `m` (r, c) from one decomposition, the relative threshold
/// against `m`'s own largest singular value.                          ((c, r), (c, c − rank))
pub fn pinv_and_null(m: &DMatrix<f64>, tol: Tolerance) -> (DMatrix<f64>, DMatrix<f64>) {
    let (r, c) = m.shape();
    if r == 0 || c == 0 {
        return (DMatrix::zeros(c, r), DMatrix::identity(c, c));
    }
    let wide = r <= c;
    let (w, v) = jacobi(if wide { m.transpose() } else { m.clone() });
    let sigma: Vec<f64> = (0..w.ncols()).map(|j| w.column(j).norm()).collect();
    let cut = (tol.rel * sigma.iter().copied().fold(0.0, f64::max)).max(tol.abs);
    let mut pinv = DMatrix::zeros(c, r);
    for (j, &s) in sigma.iter().enumerate().filter(|(_, s)| **s > cut) {
        let (a, b) = if wide { (w.column(j), v.column(j)) } else { (v.column(j), w.column(j)) };
        pinv.ger(1.0 / (s * s), &a, &b, 1.0); //                                  rank-1 update
    }
    let null = if wide {
        complement((0..r).filter(|&j| sigma[j] > cut).map(|j| w.column(j) / sigma[j]).collect(), c)
    } else {
        let null: Vec<usize> = (0..c).filter(|&j| sigma[j] <= cut).collect();
        DMatrix::from_fn(c, null.len(), |i, j| v[(i, null[j])])
    };
    (pinv, null)
}

/// An orthonormal basis of the orthogonal complement of the orthonormal `basis` in ℝᶜ: the
/// last columns of the full `Q` of the Householder QR of `[b_1 … b_rank]`.  (c, c − |basis|)
fn complement(basis: Vec<DVector<f64>>, c: usize) -> DMatrix<f64> {
    if basis.is_empty() {
        return DMatrix::identity(c, c);
    }
    let rank = basis.len();
    if rank >= c {
        return DMatrix::zeros(c, 0);
    }
    orthogonal_complement(DMatrix::from_columns(&basis))
}

/// The last `c − rank` columns of the full `Q` of `b = Q R` (b: (c, rank), full column
/// rank): an orthonormal basis of the complement of `b`'s columns.      (c, c − rank)
pub fn orthogonal_complement(b: DMatrix<f64>) -> DMatrix<f64> {
    let (c, rank) = b.shape();
    let qr = b.qr();
    let mut qt = DMatrix::identity(c, c); //                                     (c, c)
    qr.q_tr_mul(&mut qt); //                                                     Qᵀ
    qt.rows(rank, c - rank).transpose()
}

/// Singular values of `m` (unordered). One or two rows (or columns) in closed form, as
/// accurate as the Jacobi sweep: for two rows a, b, σ₁σ₂ = |a ∧ b| from the 2×2 minors
/// (no cancellation) and σ₁² + σ₂² = |a|² + |b|², so σ_min = |a ∧ b| / σ_max keeps its
/// digits even when it is 1e-12 of σ_max. The four moment features' singularity check
/// calls this at every iteration.
pub fn singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows().min(m.ncols());
    if n == 1 {
        return vec![m.norm()];
    }
    if n == 2 {
        let (a, b) = if m.nrows() == 2 {
            (m.row(0).transpose(), m.row(1).transpose())
        } else {
            (m.column(0).into(), m.column(1).into())
        };
        let len = a.len();
        let mut wedge = 0.0;
        for i in 0..len {
            for j in i + 1..len {
                let d = a[i] * b[j] - a[j] * b[i];
                wedge += d * d;
            }
        }
        let (p, s) = (wedge.sqrt(), a.norm_squared() + b.norm_squared());
        let big = ((s + (s * s - 4.0 * p * p).max(0.0).sqrt()) / 2.0).sqrt();
        return vec![big, if big > 0.0 { p / big } else { 0.0 }];
    }
    let (w, _) = jacobi(if m.nrows() <= m.ncols() { m.transpose() } else { m.clone() });
    (0..w.ncols()).map(|j| w.column(j).norm()).collect()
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
        CostEval { v: 0.0, phi: DVector::zeros(p), dphi: DMatrix::zeros(p, k), grad: DVector::zeros(p) }
    }

    /// The avoidance force in joint space, `f_c = −(∂Φ/∂q)⁺ ∇_Φ V` (20).     (k)
    pub fn force(&self, tol: Tolerance) -> DVector<f64> {
        if self.grad.iter().all(|g| *g == 0.0) {
            return DVector::zeros(self.dphi.ncols());
        }
        // Joint-space constraints have Φ = q: no pseudo-inverse to compute.
        if self.dphi.is_square() && self.dphi.is_identity(0.0) {
            return -&self.grad;
        }
        -(pinv(&self.dphi, tol) * &self.grad)
    }

    /// `∇_q V = (∂Φ/∂q)ᵀ ∇_Φ V`, for finite-difference tests.                (k)
    pub fn gradient_q(&self) -> DVector<f64> {
        self.dphi.transpose() * &self.grad
    }
}

/// The skew matrix `[t]×`: `[t]× v = t × v`.                                        (3, 3)
pub fn skew(t: &nalgebra::Vector3<f64>) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed forms for one and two rows agree with the Jacobi sweep, nearly dependent
    /// rows (σ_min ≈ 1e-11 σ_max) included.
    #[test]
    fn one_and_two_row_singular_values_agree_with_jacobi() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..300 {
            let rows = 1 + case % 2;
            let mut m = DMatrix::from_fn(rows, 6, |_, _| next());
            if case % 5 == 1 && rows == 2 {
                let r0 = m.row(0).into_owned();
                let noise = DMatrix::from_fn(1, 6, |_, _| 1e-11 * next());
                m.set_row(1, &(r0 * 3.0 + noise));
            }
            let mut fast = singular_values(&m);
            let (w, _) = jacobi(m.transpose());
            let mut slow: Vec<f64> = (0..w.ncols()).map(|j| w.column(j).norm()).collect();
            fast.sort_by(f64::total_cmp);
            slow.sort_by(f64::total_cmp);
            let top = slow.last().copied().unwrap_or(0.0);
            for (f, s) in fast.iter().zip(&slow) {
                assert!((f - s).abs() <= 1e-13 * top + 1e-9 * s, "case {case}: {fast:?} vs {slow:?}");
            }
            let mut t = singular_values(&m.transpose());
            t.sort_by(f64::total_cmp);
            assert!(t.iter().zip(&fast).all(|(a, b)| (a - b).abs() <= 1e-15 * top), "transpose, case {case}");
        }
    }
}
