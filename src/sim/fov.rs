//! The field-of-view cost (beyond the paper): the joint-limit cost (43) in image space, on
//! the pixel coordinates of every target dot.

use super::camera::Intrinsics;
use super::world::{Sensed, Vision};
use crate::math::CostEval;
use nalgebra::{DMatrix, DVector};

impl Vision {
    /// Field of view: `V = ½ Σ δ² / range` over every dot's `u` and `v`, δ the distance past
    /// the band `[margin, width − margin]` (`[margin, height − margin]` for `v`) and range
    /// the image width (height), so that V is dimensionless like (43).
    /// Φ = the dots' pixel coordinates `(u1, v1, …, uN, vN)`; `∂Φ/∂q = P · L_x · cVe eJe`,
    /// P = diag(px, py, …) the pixel scaling.                                   Φ: (2N), ∂Φ/∂q: (2N, k)
    pub fn field_of_view(&self, margin: f64, s: &Sensed) -> CostEval {
        let n = s.points.len();
        let phi = DVector::from_iterator(
            2 * n,
            s.points.iter().flat_map(|p| {
                let (u, v) = self.camera.pixel(p);
                [u, v]
            }),
        );
        let scale =
            DMatrix::from_diagonal(&DVector::from_fn(
                2 * n,
                |r, _| {
                    if r % 2 == 0 { self.camera.px } else { self.camera.py }
                },
            )); //                                                                      (2N, 2N)
        let dphi = scale * &s.l_points * &s.jc; //                                    (2N, k)
        let mut grad = DVector::zeros(2 * n);
        let v = fov_cost(&phi, &self.camera, margin, Some(&mut grad));
        CostEval { v, phi, dphi, grad }
    }
}

/// `V` of the field of view from Φ = `(u1, v1, …)` in pixels; writes `∇_Φ V` into `grad`
/// when given. A margin past the image's half collapses the band to the image centre.
pub fn fov_cost(phi: &DVector<f64>, camera: &Intrinsics, margin: f64, mut grad: Option<&mut DVector<f64>>) -> f64 {
    let mut v = 0.0;
    for (i, &x) in phi.iter().enumerate() {
        let range = if i % 2 == 0 { camera.width } else { camera.height };
        if !(range.is_finite() && range > 0.0) {
            continue;
        }
        let m = margin.min(range / 2.0);
        let (lo, hi) = (m, range - m);
        let delta = if x > hi {
            x - hi
        } else if x < lo {
            x - lo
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

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Intrinsics {
        Intrinsics { px: 1000.0, py: 1000.0, u0: 320.0, v0: 240.0, width: 640.0, height: 480.0 }
    }

    #[test]
    fn the_cost_is_zero_inside_the_band_and_grows_past_it() {
        let c = camera();
        let inside = DVector::from_column_slice(&[320.0, 240.0, 41.0, 439.0]);
        assert_eq!(fov_cost(&inside, &c, 40.0, None), 0.0);
        // u 20 px past the left band edge, v 30 px past the bottom one
        let mut g = DVector::zeros(4);
        let out = DVector::from_column_slice(&[20.0, 240.0, 320.0, 470.0]);
        let v = fov_cost(&out, &c, 40.0, Some(&mut g));
        assert!((v - (0.5 * 400.0 / 640.0 + 0.5 * 900.0 / 480.0)).abs() < 1e-12);
        assert_eq!(g.as_slice(), &[-20.0 / 640.0, 0.0, 0.0, 30.0 / 480.0]);
    }
}
