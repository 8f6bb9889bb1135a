//! The points of a sweep: a grid, seeded low-discrepancy (Halton, randomly shifted) or
//! seeded uniform points of the unit cube, mapped to each axis' values.

use crate::compile::sweep::{Sampling, SweepPlan, SweepValues};

/// The values of every sample, one `Vec` per sample (one value per axis, SI units).
/// `base[a]` is the script's value of axis `a` (what `within` and `normal` centre on).
pub fn samples(plan: &SweepPlan, n: usize, base: &[f64]) -> Vec<Vec<f64>> {
    let d = plan.axes.len();
    let cube: Vec<Vec<f64>> = match plan.sampling {
        Sampling::Grid => return grid(plan, n, base),
        Sampling::Halton => {
            let mut rng = SplitMix(plan.seed);
            let shift: Vec<f64> = (0..d).map(|_| rng.unit()).collect();
            (0..n)
                .map(|i| {
                    (0..d)
                        .map(|a| (radical_inverse(i as u64 + 1, PRIMES[a % PRIMES.len()]) + shift[a]).fract())
                        .collect()
                })
                .collect()
        }
        Sampling::Uniform => {
            let mut rng = SplitMix(plan.seed);
            (0..n).map(|_| (0..d).map(|_| rng.unit()).collect()).collect()
        }
    };
    cube.iter().map(|u| u.iter().enumerate().map(|(a, &x)| value(&plan.axes[a].values, base[a], x)).collect()).collect()
}

/// The value of an axis at `u ∈ [0, 1)`.
fn value(v: &SweepValues, base: f64, u: f64) -> f64 {
    match v {
        SweepValues::Range(lo, hi) => lo + u * (hi - lo),
        SweepValues::Within(d) => base + (2.0 * u - 1.0) * d,
        SweepValues::List(xs) => xs[((u * xs.len() as f64) as usize).min(xs.len() - 1)],
        SweepValues::Normal { mean, sigma } => {
            mean.unwrap_or(base) + sigma * normal_quantile(u.clamp(1e-12, 1.0 - 1e-12))
        }
    }
}

/// Every combination of the axes' points: a list's values, or about `n^(1/d)` evenly
/// spaced points of a continuous axis (its ends included; a normal's at its quantiles).
fn grid(plan: &SweepPlan, n: usize, base: &[f64]) -> Vec<Vec<f64>> {
    let listed: usize = plan
        .axes
        .iter()
        .filter_map(|a| if let SweepValues::List(xs) = &a.values { Some(xs.len()) } else { None })
        .product();
    let continuous = plan.axes.iter().filter(|a| !matches!(a.values, SweepValues::List(_))).count();
    let per = if continuous == 0 {
        1
    } else {
        ((n as f64 / listed.max(1) as f64).powf(1.0 / continuous as f64).round() as usize).max(2)
    };
    let points: Vec<Vec<f64>> = plan
        .axes
        .iter()
        .enumerate()
        .map(|(a, axis)| match &axis.values {
            SweepValues::List(xs) => xs.clone(),
            SweepValues::Normal { .. } => {
                (0..per).map(|k| value(&axis.values, base[a], (k as f64 + 0.5) / per as f64)).collect()
            }
            v => (0..per).map(|k| value(v, base[a], k as f64 / (per - 1) as f64)).collect(),
        })
        .collect();
    let mut out = vec![vec![]];
    for axis in &points {
        out = out.iter().flat_map(|prefix| axis.iter().map(move |&x| [prefix.as_slice(), &[x]].concat())).collect();
    }
    out
}

const PRIMES: [u64; 16] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53];

/// The van der Corput radical inverse of `i` in `base`: the Halton sequence's coordinate.
fn radical_inverse(mut i: u64, base: u64) -> f64 {
    let (mut x, mut f) = (0.0, 1.0 / base as f64);
    while i > 0 {
        x += (i % base) as f64 * f;
        i /= base;
        f /= base as f64;
    }
    x
}

/// SplitMix64: a small seeded generator; the same seed gives the same points everywhere.
struct SplitMix(u64);

impl SplitMix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The standard normal quantile Φ⁻¹(p), Acklam's rational approximation (relative error
/// below 1.2e-9), for `p ∈ (0, 1)`.
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_quantile_inverts_the_known_points() {
        assert!(normal_quantile(0.5).abs() < 1e-9);
        assert!((normal_quantile(0.975) - 1.959963985).abs() < 1e-6);
        assert!((normal_quantile(0.001) + 3.090232306).abs() < 1e-6);
    }

    #[test]
    fn halton_points_fill_the_square_evenly() {
        // 64 points in bases 2 and 3: every cell of a 4×4 grid holds 3 to 5 (4 expected),
        // where independent uniform points would leave some nearly empty.
        let mut cells = [[0; 4]; 4];
        for i in 1..=64u64 {
            let (x, y) = (radical_inverse(i, 2), radical_inverse(i, 3));
            cells[(x * 4.0) as usize][(y * 4.0) as usize] += 1;
        }
        assert!(cells.iter().flatten().all(|&c| (3..=5).contains(&c)), "{cells:?}");
    }
}
