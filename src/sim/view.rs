//! What the figures show of one configuration: the camera pose in the target frame, the
//! dots and the scene objects' outlines in the image, in pixels.

use super::camera::project;
use super::geometry::outline_points;
use super::image2d::convex_hull;
use super::scene::Scene;
use super::world::{Sensed, Vision};
use nalgebra::{Point3, Rotation3, Vector2, Vector3};

/// The camera and the image at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Camera pose in the target frame: translation (m), then x-y-z angles (rad), the
    /// convention of `camera_pose(x, y, z, rx, ry, rz)`.
    pub camera: [f64; 6],
    /// The dots in pixels, `[u, v]`.
    pub image: Vec<[f64; 2]>,
    /// Per scene object, its outline in the image (the convex hull of the projections of
    /// its outline points in front of the camera), in pixels; empty when out of sight.
    pub objects: Vec<Vec<[f64; 2]>>,
}

/// The angles `(a, b, c)` of `R = Rx(a) Ry(b) Rz(c)` (the inverse of `isometry_xyz`).
pub fn xyz_angles(r: &Rotation3<f64>) -> [f64; 3] {
    let m = r.matrix();
    // R = Rx Ry Rz: R02 = sin b, R12 = −sin a cos b, R22 = cos a cos b,
    // R01 = −cos b sin c, R00 = cos b cos c.
    let b = m[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-m[(1, 2)]).atan2(m[(2, 2)]);
    let c = (-m[(0, 1)]).atan2(m[(0, 0)]);
    [a, b, c]
}

impl Vision {
    /// The target frame's origin: the centre of the dots (base axes).
    pub fn target_centre(&self) -> Vector3<f64> {
        self.target.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / self.target.len().max(1) as f64
    }

    /// Pixel coordinates of normalised image points.
    pub fn pixels(&self, pts: &[Vector2<f64>]) -> Vec<[f64; 2]> {
        pts.iter()
            .map(|p| {
                let (u, v) = self.camera.pixel(p);
                [u, v]
            })
            .collect()
    }

    /// The view at a sensed configuration, with the scene's objects where they are now.
    pub fn view(&self, s: &Sensed, scene: &Scene) -> View {
        let t = s.f_m_c.translation.vector - self.target_centre();
        let [rx, ry, rz] = xyz_angles(&s.f_m_c.rotation.to_rotation_matrix());
        let c_m_f = s.f_m_c.inverse();
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let pts: Vec<Vector2<f64>> = outline_points(&o.shape, &o.center)
                    .iter()
                    .map(|p| c_m_f * p)
                    .filter(|p: &Point3<f64>| p.z > 1e-3)
                    .map(|p| project(&p))
                    .collect();
                let hull: Vec<Vector2<f64>> = convex_hull(&pts).iter().map(|&i| pts[i]).collect();
                self.pixels(&hull)
            })
            .collect();
        View { camera: [t.x, t.y, t.z, rx, ry, rz], image: self.pixels(&s.points), objects }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::gantry::isometry_xyz;

    #[test]
    fn xyz_angles_invert_the_pose_convention() {
        for r in [[0.1, -0.4, 2.5], [-1.2, 0.3, -0.7], [0.0, 0.0, 3.0]] {
            let m = isometry_xyz([0.0; 3], r).rotation.to_rotation_matrix();
            let got = xyz_angles(&m);
            for k in 0..3 {
                assert!((got[k] - r[k]).abs() < 1e-9, "{r:?} → {got:?}");
            }
        }
    }
}
