//! The pinhole camera: projection, visibility, the point interaction matrix.

use nalgebra::{Matrix2x6, Point3, Vector2};

#[derive(Clone, Copy, Debug)]
pub struct Intrinsics {
    pub px: f64,
    pub py: f64,
    pub u0: f64,
    pub v0: f64,
    pub width: f64,
    pub height: f64,
}

impl Intrinsics {
    /// Pixel coordinates of a normalised image point: `u = u0 + px x, v = v0 + py y`.
    pub fn pixel(&self, p: &Vector2<f64>) -> (f64, f64) {
        (self.u0 + self.px * p.x, self.v0 + self.py * p.y)
    }

    pub fn in_image(&self, p: &Vector2<f64>) -> bool {
        let (u, v) = self.pixel(p);
        (0.0..=self.width).contains(&u) && (0.0..=self.height).contains(&v)
    }
}

/// Perspective projection `x = X/Z, y = Y/Z` of a point in the camera frame (Z > 0).
pub fn project(c_p: &Point3<f64>) -> Vector2<f64> {
    Vector2::new(c_p.x / c_p.z, c_p.y / c_p.z)
}

/// Interaction matrix of an image point at depth `z`: `ẋ = L v` for the camera twist
/// `v = (vx, vy, vz, ωx, ωy, ωz)` in the camera frame.                               (2, 6)
pub fn point_interaction(p: &Vector2<f64>, z: f64) -> Matrix2x6<f64> {
    let (x, y) = (p.x, p.y);
    let iz = 1.0 / z;
    Matrix2x6::new(
        -iz,
        0.0,
        x * iz,
        x * y,
        -(1.0 + x * x),
        y, //
        0.0,
        -iz,
        y * iz,
        1.0 + y * y,
        -x * y,
        -x,
    )
}
