//! Image moments of a set of points and the four subtasks' features (Tahri & Chaumette),
//! with their exact derivatives with respect to every point coordinate.

use nalgebra::{DMatrix, DVector, Vector2};
use std::ops::{Add, Div, Mul, Sub};

/// The centred moments the features use, in this order.
pub const MU: [(u32, u32); 7] = [(2, 0), (0, 2), (1, 1), (3, 0), (0, 3), (2, 1), (1, 2)];

/// Moments of N points and their derivatives `∂μ/∂(x_1, y_1, …, x_N, y_N)`.
#[derive(Clone, Debug)]
pub struct Moments {
    pub n: usize,
    pub xg: f64,
    pub yg: f64,
    /// μ_ij in the order of [`MU`].
    pub mu: [f64; 7],
    /// ∂μ/∂p.                                                                 (7, 2N)
    pub dmu: DMatrix<f64>,
}

impl Moments {
    pub fn new(points: &[Vector2<f64>]) -> Moments {
        let n = points.len();
        let nf = n.max(1) as f64;
        let xg = points.iter().map(|p| p.x).sum::<f64>() / nf;
        let yg = points.iter().map(|p| p.y).sum::<f64>() / nf;
        // Centred moments up to order 3: table[i][j] = Σ (x − xg)^i (y − yg)^j.
        let mut table = [[0.0; 4]; 4];
        for p in points {
            let (dx, dy) = (p.x - xg, p.y - yg);
            for (i, row) in table.iter_mut().enumerate() {
                for (j, t) in row.iter_mut().enumerate().take(4 - i) {
                    *t += dx.powi(i as i32) * dy.powi(j as i32);
                }
            }
        }
        let central = |i: u32, j: u32| table[i as usize][j as usize];
        let mut mu = [0.0; 7];
        for (m, (i, j)) in mu.iter_mut().zip(MU) {
            *m = central(i, j);
        }
        // ∂μ_ij/∂x_k = i[(x_k−xg)^{i−1}(y_k−yg)^j − μ_{i−1,j}/N], likewise for y.
        let mut dmu = DMatrix::zeros(7, 2 * n);
        for (r, (i, j)) in MU.iter().enumerate() {
            let (i, j) = (*i as i32, *j as i32);
            for (k, p) in points.iter().enumerate() {
                let (dx, dy) = (p.x - xg, p.y - yg);
                if i > 0 {
                    dmu[(r, 2 * k)] = i as f64 * (dx.powi(i - 1) * dy.powi(j) - central((i - 1) as u32, j as u32) / nf);
                }
                if j > 0 {
                    dmu[(r, 2 * k + 1)] =
                        j as f64 * (dx.powi(i) * dy.powi(j - 1) - central(i as u32, (j - 1) as u32) / nf);
                }
            }
        }
        Moments { n, xg, yg, mu, dmu }
    }

    /// The discrete "area" `a = μ20 + μ02`.
    pub fn area(&self) -> f64 {
        self.mu[0] + self.mu[1]
    }
}

/// Why a feature cannot be computed at this image.
#[derive(Clone, Debug, PartialEq)]
pub enum Degenerate {
    /// The points coincide: no area.
    NoArea,
    /// μ20 = μ02 and μ11 = 0: the orientation is undefined.
    NoOrientation,
    /// K = 0 in the third-order features.
    NoThirdOrder,
}

impl std::fmt::Display for Degenerate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Degenerate::NoArea => "the dots coincide: no area",
            Degenerate::NoOrientation => "the orientation is undefined (μ20 = μ02 and μ11 = 0)",
            Degenerate::NoThirdOrder => "the third-order moments vanish",
        })
    }
}

/// A dual number over the seven moments: a value and its gradient.
#[derive(Clone, Copy, Debug)]
struct D {
    v: f64,
    d: [f64; 7],
}

impl D {
    fn var(v: f64, i: usize) -> D {
        let mut d = [0.0; 7];
        d[i] = 1.0;
        D { v, d }
    }
    fn map(self, v: f64, dv: f64) -> D {
        D { v, d: self.d.map(|x| x * dv) }
    }
    fn sqrt(self) -> D {
        let s = self.v.sqrt();
        self.map(s, 0.5 / s)
    }
    fn pow(self, e: f64) -> D {
        self.map(self.v.powf(e), e * self.v.powf(e - 1.0))
    }
    fn scale(self, k: f64) -> D {
        self.map(self.v * k, k)
    }
}

impl Add for D {
    type Output = D;
    fn add(self, o: D) -> D {
        let mut d = self.d;
        d.iter_mut().zip(o.d).for_each(|(a, b)| *a += b);
        D { v: self.v + o.v, d }
    }
}

impl Sub for D {
    type Output = D;
    fn sub(self, o: D) -> D {
        self + o.scale(-1.0)
    }
}

impl Mul for D {
    type Output = D;
    fn mul(self, o: D) -> D {
        let mut d = [0.0; 7];
        for (i, x) in d.iter_mut().enumerate() {
            *x = self.d[i] * o.v + self.v * o.d[i];
        }
        D { v: self.v * o.v, d }
    }
}

impl Div for D {
    type Output = D;
    fn div(self, o: D) -> D {
        let mut d = [0.0; 7];
        for (i, x) in d.iter_mut().enumerate() {
            *x = (self.d[i] * o.v - self.v * o.d[i]) / (o.v * o.v);
        }
        D { v: self.v / o.v, d }
    }
}

/// A feature's value and `∂s/∂p` (p = all point coordinates).               s: (m), ds: (m, 2N)
pub struct FeatureValue {
    pub s: DVector<f64>,
    pub ds: DMatrix<f64>,
}

fn from_mu(m: &Moments, vals: &[D]) -> FeatureValue {
    let s = DVector::from_iterator(vals.len(), vals.iter().map(|d| d.v));
    let grad = DMatrix::from_fn(vals.len(), 7, |r, c| vals[r].d[c]); //        (m, 7)
    FeatureValue { s, ds: grad * &m.dmu }
}

/// Centre of gravity (xg, yg).
pub fn centroid(m: &Moments) -> FeatureValue {
    let mut ds = DMatrix::zeros(2, 2 * m.n);
    for k in 0..m.n {
        ds[(0, 2 * k)] = 1.0 / m.n as f64;
        ds[(1, 2 * k + 1)] = 1.0 / m.n as f64;
    }
    FeatureValue { s: DVector::from_column_slice(&[m.xg, m.yg]), ds }
}

fn mu_vars(m: &Moments) -> [D; 7] {
    std::array::from_fn(|i| D::var(m.mu[i], i))
}

/// Normalised area `an = Z* sqrt(a*/a)`.
pub fn area(m: &Moments, a_star: f64, z_star: f64) -> Result<FeatureValue, Degenerate> {
    let [m20, m02, ..] = mu_vars(m);
    let a = m20 + m02;
    if a.v <= 1e-14 {
        return Err(Degenerate::NoArea);
    }
    let an = a.pow(-0.5).scale(z_star * a_star.sqrt());
    Ok(from_mu(m, &[an]))
}

/// Orientation `α = ½ atan2(2 μ11, μ20 − μ02)`, defined modulo π.
///
/// With `oriented`, α is made 2π-periodic: the principal axis is given the direction along
/// which the dots are skewed positively (`m3 = Σ ((x − xg) cos α + (y − yg) sin α)³ > 0`),
/// adding π otherwise. `m3` is invariant to rotations in the image plane, so the added π
/// does not switch while the camera turns about its optical axis — but a change of
/// perspective can flip its sign when the dots are nearly symmetric. So, with `near` (the
/// orientation tracked at the previous image), the direction is the one of α and α + π
/// nearer to `near`: α then stays continuous along a run, and the skewness only decides
/// the first image.
pub fn orientation(m: &Moments, oriented: bool, near: Option<f64>) -> Result<FeatureValue, Degenerate> {
    Ok(from_mu(m, &[orientation_dual(m, oriented, near)?]))
}

/// α alone, the value [`orientation`] gives, without its derivative `∂α/∂p`: to track α
/// from one image to the next.
pub fn orientation_angle(m: &Moments, oriented: bool, near: Option<f64>) -> Result<f64, Degenerate> {
    Ok(orientation_dual(m, oriented, near)?.v)
}

/// α and `∂α/∂μ` (see [`orientation`]).
fn orientation_dual(m: &Moments, oriented: bool, near: Option<f64>) -> Result<D, Degenerate> {
    let [m20, m02, m11, ..] = mu_vars(m);
    let (c1, s1) = (m20 - m02, m11.scale(2.0));
    let i1 = c1.v * c1.v + s1.v * s1.v;
    if i1 <= 1e-12 * (m20.v + m02.v).powi(2) || i1 <= 1e-30 {
        return Err(Degenerate::NoOrientation);
    }
    // dα = ½ (c1 ds1 − s1 dc1) / (c1² + s1²)
    let mut d = [0.0; 7];
    for (i, x) in d.iter_mut().enumerate() {
        *x = 0.5 * (c1.v * s1.d[i] - s1.v * c1.d[i]) / i1;
    }
    let mut alpha = 0.5 * s1.v.atan2(c1.v);
    let pi = std::f64::consts::PI;
    match near {
        Some(r) if oriented => {
            // the representative of α modulo π nearest to r, modulo 2π
            let off = (alpha - r + pi).rem_euclid(2.0 * pi) - pi; // α − r in [−π, π)
            if off.abs() > pi / 2.0 {
                alpha += pi;
            }
        }
        _ if oriented && axis_skewness(m, alpha) < 0.0 => alpha += pi,
        _ => {}
    }
    Ok(D { v: alpha, d })
}

/// The third-order moment along the direction `alpha`.
pub fn axis_skewness(m: &Moments, alpha: f64) -> f64 {
    let (s, c) = alpha.sin_cos();
    let [_, _, _, m30, m03, m21, m12] = m.mu;
    c * c * c * m30 + 3.0 * c * c * s * m21 + 3.0 * c * s * s * m12 + s * s * s * m03
}

/// Third-order invariants `(Sx, Sy)`.
pub fn moments3(m: &Moments) -> Result<FeatureValue, Degenerate> {
    let [m20, m02, m11, m30, m03, m21, m12] = mu_vars(m);
    let c1 = m20 - m02;
    let s1 = m11.scale(2.0);
    let c2 = m03 - m21.scale(3.0);
    let s2 = m30 - m12.scale(3.0);
    let c3 = c1 * c1 - s1 * s1;
    let s3 = (s1 * c1).scale(2.0);
    let i1 = c1 * c1 + s1 * s1;
    let i3 = m20 + m02;
    if i3.v <= 1e-14 {
        return Err(Degenerate::NoArea);
    }
    let k = i1 * i3.pow(1.5) / i3.sqrt();
    if k.v.abs() <= 1e-30 || i1.v <= 1e-12 * i3.v * i3.v {
        return Err(Degenerate::NoThirdOrder);
    }
    let sx = (c2 * c3 + s2 * s3) / k;
    let sy = (s2 * c3 - c2 * s3) / k;
    Ok(from_mu(m, &[sx, sy]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Dots skewed towards −x along their principal axis (x): the skewness rule turns α by π.
    fn skewed() -> Moments {
        let p = [(-0.12, 0.0), (0.02, 0.03), (0.05, -0.03), (0.05, 0.0)];
        Moments::new(&p.map(|(x, y)| Vector2::new(x, y)))
    }

    #[test]
    fn the_skewness_decides_the_first_image_and_the_previous_orientation_every_later_one() {
        let m = skewed();
        let raw = orientation(&m, false, None).unwrap().s[0];
        assert!(axis_skewness(&m, raw) < 0.0, "the dots are skewed against the raw axis");
        let first = orientation(&m, true, None).unwrap().s[0];
        assert!((first - (raw + PI)).abs() < 1e-12, "no history: the skewness picks α + π");
        // tracked: the representative of α mod π nearest the previous orientation, whatever
        // the skewness says (it flips sign under perspective when the dots are near-symmetric)
        for (near, want) in [(raw + 0.3, raw), (raw - 1.2, raw), (raw + PI - 0.4, raw + PI), (raw + PI + 1.4, raw + PI)]
        {
            let got = orientation(&m, true, Some(near)).unwrap().s[0];
            let off = (got - want + PI).rem_euclid(2.0 * PI) - PI;
            assert!(off.abs() < 1e-12, "near {near}: got {got}, want {want} (mod 2π)");
        }
        // modulo π only (a target without skew), the history changes nothing
        assert_eq!(orientation(&m, false, Some(raw + PI)).unwrap().s[0], raw);
    }
}
