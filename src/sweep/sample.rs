//! The points of a sweep: a grid, seeded low-discrepancy (Halton, randomly shifted) or
//! seeded uniform points of the unit cube, mapped to each axis' values. Every sample is
//! drawn from its index alone, so a sweep of any size holds one sample at a time.

use super::manifest::{AxisDraw, AxisValues, Manifest};
use crate::compile::sweep::{Sampling, SweepPlan, SweepValues};
use crate::vocab::Word;

/// The samples of a sweep, each computed from its index.
#[derive(Clone, Debug)]
pub struct Sampler {
    axes: Vec<SweepValues>,
    base: Vec<f64>,
    kind: Kind,
    total: usize,
}

#[derive(Clone, Debug)]
enum Kind {
    /// The shift of every coordinate.
    Halton(Vec<f64>),
    Uniform(u64),
    /// The points of every axis, as (count, how a point's `u` is taken); the last axis
    /// varies fastest.
    Grid(Vec<GridAxis>),
}

#[derive(Clone, Copy, Debug)]
enum GridAxis {
    List(usize),
    /// `k` of `per` at the middle of its cell (a normal's quantiles).
    Cells(usize),
    /// `k` of `per` from one end to the other.
    Ends(usize),
}

impl GridAxis {
    fn count(self) -> usize {
        match self {
            GridAxis::List(n) | GridAxis::Cells(n) | GridAxis::Ends(n) => n,
        }
    }
}

/// Why a sweep's samples cannot be drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleError {
    /// More samples than `limit`.
    TooMany { samples: u128, limit: usize },
    /// The values of axis `axis` leave the finite numbers.
    NotFinite { axis: usize, why: String },
}

impl Sampler {
    /// `n` samples (a grid takes about `n`: every combination of its axes' points), each
    /// one value per axis in SI units. `base[a]` is the script's value of axis `a` (what
    /// `within` and `normal` centre on). Refused when a value could be infinite or not a
    /// number, or when there would be more than `limit` samples.
    pub fn new(plan: &SweepPlan, n: usize, base: &[f64], limit: usize) -> Result<Sampler, SampleError> {
        let names: Vec<&str> = plan.axes.iter().map(|a| a.name.as_str()).collect();
        let values: Vec<SweepValues> = plan.axes.iter().map(|a| a.values.clone()).collect();
        Sampler::build(&names, values, plan.sampling, plan.seed, n, base, limit)
    }

    /// The sampler of a sweep as its manifest records it (`draw`, `sampling`, `seed`,
    /// `samples`): the samples the sweep drew, redrawn; or why they cannot be.
    pub fn of_manifest(m: &Manifest) -> Result<Sampler, String> {
        use crate::diag::escape;
        if m.draw.len() != m.axes.len() {
            return Err(format!("`draw` holds {} axes, `axes` {}", m.draw.len(), m.axes.len()));
        }
        let Some(sampling) = Sampling::from_word(&m.sampling) else {
            return Err(format!("unknown sampling `{}`", escape(&m.sampling)));
        };
        let names: Vec<&str> = m.axes.iter().map(|(n, _)| n.as_str()).collect();
        let values = m.draw.iter().map(|d| d.values.to_plan()).collect();
        let base: Vec<f64> = m.draw.iter().map(|d| d.base).collect();
        let s = Sampler::build(&names, values, sampling, m.seed, m.samples, &base, super::MAX_SAMPLES).map_err(
            |e| match e {
                SampleError::TooMany { samples, limit } => format!("{samples} samples, over the limit of {limit}"),
                SampleError::NotFinite { why, .. } => escape(&why).into_owned(),
            },
        )?;
        if s.len() != m.samples {
            return Err(format!("its {} draws {} samples, not {}", m.sampling, s.len(), m.samples));
        }
        Ok(s)
    }

    /// What redraws this sampler's samples, one entry per axis (a manifest's `draw`).
    pub fn draw(&self) -> Vec<AxisDraw> {
        self.axes.iter().zip(&self.base).map(|(v, &base)| AxisDraw { values: AxisValues::of(v), base }).collect()
    }

    fn build(
        names: &[&str],
        values: Vec<SweepValues>,
        sampling: Sampling,
        seed: u64,
        n: usize,
        base: &[f64],
        limit: usize,
    ) -> Result<Sampler, SampleError> {
        for (a, v) in values.iter().enumerate() {
            if matches!(v, SweepValues::List(xs) if xs.is_empty()) {
                return Err(SampleError::NotFinite { axis: a, why: format!("`{}` lists no values", names[a]) });
            }
            finite(names[a], v, base.get(a).copied().unwrap_or(0.0))
                .map_err(|why| SampleError::NotFinite { axis: a, why })?;
        }
        let d = values.len();
        let (kind, total) = match sampling {
            Sampling::Halton => (Kind::Halton((0..d).map(|a| SplitMix::at(seed, a as u64 + 1)).collect()), n as u128),
            Sampling::Uniform => (Kind::Uniform(seed), n as u128),
            Sampling::Grid => {
                let axes = grid(&values, n);
                let total = axes.iter().fold(1u128, |t, a| t.saturating_mul(a.count() as u128));
                (Kind::Grid(axes), total)
            }
        };
        if total > limit as u128 {
            return Err(SampleError::TooMany { samples: total, limit });
        }
        let base = (0..d).map(|a| base.get(a).copied().unwrap_or(0.0)).collect();
        Ok(Sampler { axes: values, base, kind, total: total as usize })
    }

    /// How many samples there are.
    pub fn len(&self) -> usize {
        self.total
    }

    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The values of sample `i` (below [`Sampler::len`]), one per axis.
    pub fn at(&self, i: usize) -> Vec<f64> {
        let d = self.axes.len();
        let u: Vec<f64> = match &self.kind {
            Kind::Halton(shift) => {
                (0..d).map(|a| (radical_inverse(i as u64 + 1, PRIMES[a % PRIMES.len()]) + shift[a]).fract()).collect()
            }
            Kind::Uniform(seed) => (0..d)
                .map(|a| SplitMix::at(*seed, (i as u64).wrapping_mul(d as u64).wrapping_add(a as u64 + 1)))
                .collect(),
            Kind::Grid(axes) => return self.grid_at(axes, i),
        };
        u.iter().enumerate().map(|(a, &x)| value(&self.axes[a], self.base[a], x)).collect()
    }

    /// Point `i` of the grid: its digits in the mixed radix of the axes' counts.
    fn grid_at(&self, axes: &[GridAxis], mut i: usize) -> Vec<f64> {
        let mut out = vec![0.0; axes.len()];
        for (a, g) in axes.iter().enumerate().rev() {
            let n = g.count().max(1);
            let k = i % n;
            i /= n;
            out[a] = match (g, &self.axes[a]) {
                (GridAxis::List(_), SweepValues::List(xs)) => xs[k],
                (GridAxis::Cells(per), v) => value(v, self.base[a], (k as f64 + 0.5) / *per as f64),
                (_, v) => value(v, self.base[a], k as f64 / (n - 1).max(1) as f64),
            };
        }
        out
    }
}

/// The values of every sample, one `Vec` per sample (small sweeps and tests).
pub fn samples(plan: &SweepPlan, n: usize, base: &[f64]) -> Vec<Vec<f64>> {
    match Sampler::new(plan, n, base, usize::MAX) {
        Ok(s) => (0..s.len()).map(|i| s.at(i)).collect(),
        Err(_) => vec![],
    }
}

/// Every value of an axis is a finite number: its ends are, and so is their distance.
fn finite(name: &str, values: &SweepValues, base: f64) -> Result<(), String> {
    let ends: Vec<f64> = match values {
        SweepValues::Range(lo, hi) => vec![*lo, *hi, hi - lo],
        SweepValues::List(xs) => xs.clone(),
        SweepValues::Within(d) => vec![base, *d, base - d, base + d, 2.0 * d],
        // Φ⁻¹ stays within ±7.1 over the clamped quantiles.
        SweepValues::Normal { mean, sigma } => {
            let m = mean.unwrap_or(base);
            vec![m, *sigma, m - 8.0 * sigma, m + 8.0 * sigma]
        }
    };
    match ends.iter().find(|x| !x.is_finite()) {
        None => Ok(()),
        Some(_) => Err(format!("the values of `{name}` would not all be finite numbers")),
    }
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

/// The points of each axis of a grid of about `n` samples: a list's values, or about
/// `n^(1/d)` evenly spaced points of a continuous axis (its ends included; a normal's at
/// its quantiles).
fn grid(axes: &[SweepValues], n: usize) -> Vec<GridAxis> {
    let listed: usize = axes
        .iter()
        .filter_map(|a| if let SweepValues::List(xs) = a { Some(xs.len()) } else { None })
        .fold(1usize, usize::saturating_mul);
    let continuous = axes.iter().filter(|a| !matches!(a, SweepValues::List(_))).count();
    let per = if continuous == 0 {
        1
    } else {
        ((n as f64 / listed.max(1) as f64).powf(1.0 / continuous as f64).round() as usize).max(2)
    };
    axes.iter()
        .map(|axis| match axis {
            SweepValues::List(xs) => GridAxis::List(xs.len()),
            SweepValues::Normal { .. } => GridAxis::Cells(per),
            _ => GridAxis::Ends(per),
        })
        .collect()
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
struct SplitMix;

impl SplitMix {
    /// The `k`-th draw (from 1) of the generator seeded with `seed`, in `[0, 1)`: its state
    /// after `k` steps is `seed + k·γ`, so any draw is reached without the ones before.
    fn at(seed: u64, k: u64) -> f64 {
        let mut z = seed.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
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
    use crate::check::value::Dim;
    use crate::compile::sweep::SweepAxisPlan;
    use crate::source::Span;

    fn axis(name: &str, values: SweepValues) -> SweepAxisPlan {
        use crate::compile::sweep::SweepTargetPlan;
        SweepAxisPlan {
            name: name.into(),
            target: SweepTargetPlan::Joint(0),
            values,
            dim: Dim::default(),
            base: None,
            span: Span::default(),
        }
    }

    fn plan(sampling: Sampling, axes: Vec<SweepAxisPlan>) -> SweepPlan {
        SweepPlan { axes, samples: 0, sampling, seed: 7, variants: vec![], span: Span::default() }
    }

    /// The draw of every sample at once, as a sweep drew them before it streamed.
    fn sequential(p: &SweepPlan, n: usize, base: &[f64]) -> Vec<Vec<f64>> {
        let mut state = p.seed;
        let mut unit = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let d = p.axes.len();
        let cube: Vec<Vec<f64>> = match p.sampling {
            Sampling::Halton => {
                let shift: Vec<f64> = (0..d).map(|_| unit()).collect();
                (0..n)
                    .map(|i| (0..d).map(|a| (radical_inverse(i as u64 + 1, PRIMES[a]) + shift[a]).fract()).collect())
                    .collect()
            }
            Sampling::Uniform => (0..n).map(|_| (0..d).map(|_| unit()).collect()).collect(),
            Sampling::Grid => unreachable!(),
        };
        cube.iter()
            .map(|u| u.iter().enumerate().map(|(a, &x)| value(&p.axes[a].values, base[a], x)).collect())
            .collect()
    }

    fn axes() -> Vec<SweepAxisPlan> {
        vec![
            axis("a", SweepValues::Range(-1.0, 2.0)),
            axis("b", SweepValues::Within(0.3)),
            axis("c", SweepValues::List(vec![1.0, 2.0, 5.0])),
            axis("d", SweepValues::Normal { mean: None, sigma: 0.5 }),
        ]
    }

    #[test]
    fn a_sample_drawn_by_its_index_is_the_sample_of_the_sequence() {
        let base = [0.0, 0.7, 0.0, -1.0];
        for sampling in [Sampling::Halton, Sampling::Uniform] {
            let p = plan(sampling, axes());
            let s = Sampler::new(&p, 300, &base, 1000).unwrap();
            let all: Vec<Vec<f64>> = (0..s.len()).map(|i| s.at(i)).collect();
            assert_eq!(all, sequential(&p, 300, &base), "{sampling:?}");
        }
    }

    #[test]
    fn a_grid_point_drawn_by_its_index_is_the_point_of_the_product() {
        let p = plan(Sampling::Grid, axes());
        let base = [0.0, 0.7, 0.0, -1.0];
        let s = Sampler::new(&p, 100, &base, 1000).unwrap();
        // 100 / 3 listed over 3 continuous axes: 3 points each, 81 in all.
        assert_eq!(s.len(), 81);
        let (a, b) = ([-1.0, 0.5, 2.0], [0.4, 0.7, 1.0]);
        let d: Vec<f64> = (0..3).map(|k| -1.0 + 0.5 * normal_quantile((k as f64 + 0.5) / 3.0)).collect();
        let mut want = vec![];
        for x in a {
            for y in b {
                for z in [1.0, 2.0, 5.0] {
                    for &w in &d {
                        want.push(vec![x, y, z, w]);
                    }
                }
            }
        }
        let got: Vec<Vec<f64>> = (0..s.len()).map(|i| s.at(i)).collect();
        for (g, w) in got.iter().zip(&want) {
            assert!(g.iter().zip(w).all(|(g, w)| (g - w).abs() < 1e-12), "{g:?} {w:?}");
        }
    }

    #[test]
    fn too_many_samples_and_values_past_the_numbers_are_refused_before_drawing() {
        let p = plan(Sampling::Halton, axes());
        let base = [0.0; 4];
        assert_eq!(
            Sampler::new(&p, 4_294_967_297, &base, 10_000_000).unwrap_err(),
            SampleError::TooMany { samples: 4_294_967_297, limit: 10_000_000 }
        );
        // A grid's combinations count, not the samples asked for.
        let p = plan(Sampling::Grid, axes());
        assert!(matches!(Sampler::new(&p, 10_000, &base, 5_000), Err(SampleError::TooMany { .. })));
        let p = plan(Sampling::Halton, vec![axis("q1", SweepValues::Range(-1e308, 1e308))]);
        let e = Sampler::new(&p, 3, &[0.0], 10).unwrap_err();
        assert!(matches!(&e, SampleError::NotFinite { axis: 0, why } if why.contains("`q1`")), "{e:?}");
        let p = plan(Sampling::Halton, vec![axis("x", SweepValues::Within(f64::MAX))]);
        assert!(matches!(Sampler::new(&p, 3, &[1e308], 10), Err(SampleError::NotFinite { .. })));
    }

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
