//! The gantry world seen by its camera: image, features, task Jacobians `J = L cVe eJe`,
//! the occlusion and obstacle costs, and the ground truth of what is hidden or touched.

use super::arm::Arm;
use super::camera::{Intrinsics, point_interaction, project};
use super::gantry::isometry_xyz;
use super::geometry::{closest_point, outline_points, segment_blocked};
use super::image2d::{Closest, closest_between, convex_hull};
use super::moments::{self, Degenerate, Moments};
use super::scene::{Scene, SceneObject};
use crate::math::CostEval;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Point3, Vector2, Vector3};

/// What went wrong in the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimFault {
    BehindCamera,
    OutOfImage,
    Hidden,
    Contact,
    Degenerate,
    Singular,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SimError {
    pub kind: SimFault,
    pub message: String,
    /// The scene object at fault (hiding a dot, touched), by index.
    pub object: Option<usize>,
}

fn err(kind: SimFault, message: impl Into<String>) -> SimError {
    SimError { kind, message: message.into(), object: None }
}

/// A visual feature of the four moment subtasks (and the point and pose tasks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feature {
    Centroid,
    Area,
    Orientation,
    Moments3,
    Point(usize),
    Pose,
}

/// The image and Jacobians at one configuration.
#[derive(Clone, Debug)]
pub struct Sensed {
    pub f_m_c: Isometry3<f64>,
    /// Dots in the camera frame and their normalised image coordinates.
    pub cam_points: Vec<Point3<f64>>,
    pub points: Vec<Vector2<f64>>,
    /// Stacked point interaction matrices.                                       (2N, 6)
    pub l_points: DMatrix<f64>,
    /// `cVe · eJe`: joint velocity → camera twist in the camera frame.           (6, k)
    pub jc: DMatrix<f64>,
    pub moments: Moments,
    /// The orientation α tracked at the previous image, if any: α is taken continuous
    /// from it (see [`moments::orientation`]).
    pub alpha_near: Option<f64>,
}

/// The desired view, computed once from the desired camera pose.
#[derive(Clone, Debug)]
pub struct Desired {
    pub f_m_c: Isometry3<f64>,
    /// Whether the target is skewed enough for a 2π-periodic orientation (see
    /// [`moments::orientation`]); a centrally symmetric one only has α modulo π.
    pub oriented: bool,
    pub points: Vec<Vector2<f64>>,
    pub a: f64,
    pub z: f64,
    pub centroid: DVector<f64>,
    pub orientation: f64,
    pub moments3: DVector<f64>,
}

#[derive(Clone)]
pub struct Vision {
    pub arm: Arm,
    pub camera: Intrinsics,
    pub target: Vec<Point3<f64>>,
    pub desired: Desired,
}

impl Vision {
    /// `desired` is the camera pose in the target frame (the target frame has the base's
    /// axes and its origin at the centre of the dots): translation, then x-y-z angles.
    pub fn new(arm: Arm, camera: Intrinsics, target: Vec<Point3<f64>>, desired: [f64; 6]) -> Result<Vision, SimError> {
        if target.len() < 3 {
            return Err(err(
                SimFault::Degenerate,
                format!("the target has {} dots; the moment features need at least 3", target.len()),
            ));
        }
        let centre = target.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / target.len() as f64;
        let f_m_t = Isometry3::translation(centre.x, centre.y, centre.z);
        let f_m_c = f_m_t * isometry_xyz([desired[0], desired[1], desired[2]], [desired[3], desired[4], desired[5]]);
        let c_m_f = f_m_c.inverse();
        let cam: Vec<Point3<f64>> = target.iter().map(|p| c_m_f * p).collect();
        if let Some(k) = cam.iter().position(|p| p.z <= 1e-6) {
            return Err(err(SimFault::BehindCamera, format!("dot {} is behind the camera in the desired view", k + 1)));
        }
        let points: Vec<Vector2<f64>> = cam.iter().map(project).collect();
        let m = Moments::new(&points);
        let z = cam.iter().map(|p| p.z).sum::<f64>() / cam.len() as f64;
        let bad = |d: Degenerate| err(SimFault::Degenerate, format!("the desired view is degenerate: {d}"));
        let alpha2 = moments::orientation(&m, false, None).map_err(bad)?.s[0];
        let oriented = moments::axis_skewness(&m, alpha2).abs() > 1e-3 * m.area().powf(1.5);
        Ok(Vision {
            desired: Desired {
                f_m_c,
                centroid: moments::centroid(&m).s,
                orientation: moments::orientation(&m, oriented, None).map_err(bad)?.s[0],
                oriented,
                moments3: moments::moments3(&m).map_err(bad)?.s,
                a: m.area(),
                z,
                points,
            },
            arm,
            camera,
            target,
        })
    }

    /// Projects the dots and builds the Jacobians at `q`.
    pub fn sense(&self, q: &DVector<f64>) -> Result<Sensed, SimError> {
        let qs = q.as_slice();
        let f_m_c = self.arm.f_m_c(qs);
        let c_m_f = f_m_c.inverse();
        let cam_points: Vec<Point3<f64>> = self.target.iter().map(|p| c_m_f * p).collect();
        if let Some(k) = cam_points.iter().position(|p| p.z <= 1e-6) {
            return Err(err(SimFault::BehindCamera, format!("dot {} is behind the camera", k + 1)));
        }
        let points: Vec<Vector2<f64>> = cam_points.iter().map(project).collect();
        let jc = self.arm.camera_jacobian(qs, &f_m_c); //                            (6, k)
        Ok(image(f_m_c, cam_points, points, jc))
    }

    /// The image of dots measured by a camera of the caller's (normalised coordinates,
    /// in the target's order) at `q`: the features and the costs follow the measured dots,
    /// the depths of the interaction matrices and the camera pose the model's at `q`
    /// (the paper's L with the current depth, here estimated from the model).
    pub fn sense_measured(&self, q: &DVector<f64>, dots: &[Vector2<f64>]) -> Result<Sensed, SimError> {
        let modelled = self.sense(q)?;
        if dots.len() != self.target.len() {
            let m = format!("{} measured dots for a target of {}", dots.len(), self.target.len());
            return Err(err(SimFault::Degenerate, m));
        }
        Ok(image(modelled.f_m_c, modelled.cam_points, dots.to_vec(), modelled.jc))
    }

    /// The orientation α of this image (continuous from `s.alpha_near`), to track it from
    /// one image to the next; `None` when it is undefined.
    pub fn alpha(&self, s: &Sensed) -> Option<f64> {
        moments::orientation_angle(&s.moments, self.desired.oriented, s.alpha_near).ok()
    }

    /// `e = s − s*` and `J = L · cVe · eJe` of a feature.                        e: (m), J: (m, k)
    pub fn feature(&self, f: Feature, s: &Sensed) -> Result<(DVector<f64>, DMatrix<f64>), SimError> {
        let deg =
            |d: Degenerate, what: &str| err(SimFault::Degenerate, format!("{what} is undefined in this image: {d}"));
        let (e, l) = match f {
            Feature::Centroid => {
                let v = moments::centroid(&s.moments);
                (v.s - &self.desired.centroid, v.ds * &s.l_points)
            }
            Feature::Area => {
                let v = moments::area(&s.moments, self.desired.a, self.desired.z).map_err(|d| deg(d, "the area"))?;
                (v.s.add_scalar(-self.desired.z), v.ds * &s.l_points)
            }
            Feature::Orientation => {
                let v = moments::orientation(&s.moments, self.desired.oriented, s.alpha_near)
                    .map_err(|d| deg(d, "the orientation α"))?;
                // 2π-periodic for a skewed target: wrap into (−π, π]; else modulo π.
                let diff = v.s[0] - self.desired.orientation;
                let e = if self.desired.oriented { wrap_pi(diff) } else { wrap_half_pi(diff) };
                (DVector::from_element(1, e), v.ds * &s.l_points)
            }
            Feature::Moments3 => {
                let v = moments::moments3(&s.moments).map_err(|d| deg(d, "the third-order features"))?;
                (v.s - &self.desired.moments3, v.ds * &s.l_points)
            }
            Feature::Point(k) => {
                let p =
                    s.points.get(k).ok_or_else(|| err(SimFault::Degenerate, format!("there is no dot {}", k + 1)))?;
                let d = self.desired.points[k];
                (DVector::from_column_slice(&[p.x - d.x, p.y - d.y]), s.l_points.rows(2 * k, 2).into_owned())
            }
            Feature::Pose => return Ok(self.pose_error(s, &self.desired.f_m_c)),
        };
        // Singular: a direction lost (σ_min ≪ σ_max) or no sensitivity at all (L ≈ 0).
        let sv = crate::math::singular_values(&l);
        let smax = sv.iter().copied().fold(0.0, f64::max);
        let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if l.nrows() > 0 && (smax < 1e-12 || smin < 1e-9 * smax) {
            return Err(err(SimFault::Singular, "interaction matrix singular"));
        }
        Ok((e, l * &s.jc))
    }

    /// The 6-D pose error `(c*t_c, θu(c*R_c))` to a goal camera pose, and its Jacobian.
    pub fn pose_error(&self, s: &Sensed, goal: &Isometry3<f64>) -> (DVector<f64>, DMatrix<f64>) {
        let d = goal.inverse() * s.f_m_c; //                                          c*Mc
        let r = d.rotation.to_rotation_matrix();
        let tu = r.scaled_axis();
        let theta = tu.norm();
        let mut l = Matrix6::zeros();
        l.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
        let lw = if theta < 1e-9 {
            Matrix3::identity()
        } else {
            let u = super::gantry::skew(&(tu / theta));
            let sinc = |x: f64| if x.abs() < 1e-9 { 1.0 } else { x.sin() / x };
            Matrix3::identity() + u * (theta / 2.0) + u * u * (1.0 - sinc(theta) / sinc(theta / 2.0).powi(2))
        };
        l.fixed_view_mut::<3, 3>(3, 3).copy_from(&lw);
        let e = DVector::from_iterator(6, d.translation.vector.iter().chain(tu.iter()).copied());
        let l = DMatrix::from_fn(6, 6, |i, j| l[(i, j)]);
        (e, l * &s.jc)
    }

    /// Occlusion (44)–(46): `V = exp(−β d²)`, d the image distance between the target and
    /// the occluder's image; Φ = closest occluder point − closest target point.
    pub fn occlusion(&self, obj: &SceneObject, beta: f64, s: &Sensed) -> CostEval {
        let k = s.jc.ncols();
        let c_m_f = s.f_m_c.inverse();
        let occ3: Vec<Point3<f64>> =
            outline_points(&obj.shape, &obj.center).iter().map(|p| c_m_f * p).filter(|p| p.z > 1e-3).collect();
        if occ3.is_empty() {
            return CostEval::zero(2, k);
        }
        let occ2: Vec<Vector2<f64>> = occ3.iter().map(project).collect();
        let occ_hull = convex_hull(&occ2);
        let tgt_hull = convex_hull(&s.points);
        let Some(Closest { a, b }) = closest_between(&occ2, &occ_hull, &s.points, &tgt_hull) else {
            // Overlapping images: the target is (at least partly) behind the occluder.
            return CostEval { v: 1.0, ..CostEval::zero(2, k) };
        };
        // A closest point on a hull edge moves (at fixed edge parameter) as the same convex
        // combination of its end points' motions: L(p) = Σ w_i L(x_i, Z_i).
        let on_hull = |pts2: &[Vector2<f64>], pts3: &[Point3<f64>], w: &[(usize, f64)]| {
            let p = w.iter().fold(Vector2::zeros(), |acc, (i, t)| acc + pts2[*i] * *t);
            let l = w
                .iter()
                .fold(nalgebra::Matrix2x6::zeros(), |acc, (i, t)| acc + point_interaction(&pts2[*i], pts3[*i].z) * *t);
            (p, l)
        };
        let (pa, la) = on_hull(&occ2, &occ3, &a);
        let (pb, lb) = on_hull(&s.points, &s.cam_points, &b);
        let phi = pa - pb;
        let v = (-beta * phi.norm_squared()).exp();
        let dl = la - lb; //                                                         (2, 6)
        let dl = DMatrix::from_fn(2, 6, |i, j| dl[(i, j)]);
        CostEval {
            v,
            phi: DVector::from_column_slice(phi.as_slice()),
            dphi: dl * &s.jc,
            grad: DVector::from_column_slice((phi * (-2.0 * beta * v)).as_slice()),
        }
    }

    /// Obstacle (47), (48) with the rotational part, in the frame F0 = (P0, n0, t0, z0).
    /// The camera's distance to a point (an object's centre) less `target`, and its
    /// Jacobian: `e = ‖c − o‖ − d*`, `J = uᵀ ᶠRc J_v` with `u` the unit vector from `o` to
    /// the camera and `J_v` the camera's linear velocity rows (camera frame).    (1), (1, k)
    pub fn distance(&self, o: &Point3<f64>, target: f64, s: &Sensed) -> Result<(DVector<f64>, DMatrix<f64>), SimError> {
        let c = Point3::from(s.f_m_c.translation.vector);
        let gap = c - o;
        let n = gap.norm();
        if n < 1e-9 {
            return Err(err(SimFault::Degenerate, "the distance is undefined at the object's centre"));
        }
        let u = gap / n; //                                                           (3)
        let f_r_c = s.f_m_c.rotation.to_rotation_matrix().into_inner(); //            (3, 3)
        let lin = s.jc.rows(0, 3).into_owned(); //                                    (3, k)
        let j = (u.transpose() * f_r_c) * lin; //                                      (1, k)
        Ok((DVector::from_element(1, n - target), DMatrix::from_row_slice(1, j.ncols(), j.as_slice())))
    }

    pub fn obstacle(
        &self,
        obj: &SceneObject,
        n_bar: f64,
        k1: f64,
        k2: f64,
        s: &Sensed,
        camera_velocity: &Vector3<f64>,
    ) -> Result<CostEval, SimError> {
        let c = Point3::from(s.f_m_c.translation.vector);
        let (p0, inside) = closest_point(&obj.shape, &obj.center, &c);
        let gap = c - p0;
        let n = gap.norm();
        if inside || n < 1e-4 {
            return Err(err(SimFault::Contact, format!("the camera touches `{}`", obj.name)));
        }
        let n0 = gap / n;
        let (t0, z0) = obstacle_frame(&n0, camera_velocity);
        let r0t = Matrix3::from_rows(&[n0.transpose(), t0.transpose(), z0.transpose()]); //  (3, 3)
        let f_r_c = s.f_m_c.rotation.to_rotation_matrix().into_inner();
        let lin = s.jc.rows(0, 3).into_owned(); //                                    (3, k)
        let r = r0t * f_r_c; //                                                       (3, 3)
        let dphi = DMatrix::from_fn(3, 3, |i, j| r[(i, j)]) * lin; //                (3, k)
        Ok(obstacle_eval(n, dphi, n_bar, k1, k2))
    }

    /// Ground truth after a step: every dot visible and unhidden, no contact.
    pub fn hard_check(&self, s: &Sensed, scene: &Scene) -> Result<(), SimError> {
        for (k, p) in s.points.iter().enumerate() {
            if !self.camera.in_image(p) {
                let (u, v) = self.camera.pixel(p);
                return Err(err(SimFault::OutOfImage, format!("dot {} left the image at ({u:.0}, {v:.0}) px", k + 1)));
            }
        }
        let c = Point3::from(s.f_m_c.translation.vector);
        for (i, o) in scene.objects.iter().enumerate() {
            let (_, inside) = closest_point(&o.shape, &o.center, &c);
            let fault = |kind, message: String| SimError { kind, message, object: Some(i) };
            if inside {
                return Err(fault(SimFault::Contact, format!("the camera touches `{}`", o.name)));
            }
            for (k, dot) in self.target.iter().enumerate() {
                if segment_blocked(&o.shape, &o.center, &c, dot) {
                    return Err(fault(SimFault::Hidden, format!("dot {} is hidden by `{}`", k + 1, o.name)));
                }
            }
        }
        Ok(())
    }
}

/// The image of `points` seen from `f_m_c`, the dots at the depths of `cam_points`.
fn image(f_m_c: Isometry3<f64>, cam_points: Vec<Point3<f64>>, points: Vec<Vector2<f64>>, jc: DMatrix<f64>) -> Sensed {
    let mut l_points = DMatrix::zeros(2 * points.len(), 6); //                       (2N, 6)
    for (k, (p, c)) in points.iter().zip(&cam_points).enumerate() {
        l_points.fixed_view_mut::<2, 6>(2 * k, 0).copy_from(&point_interaction(p, c.z));
    }
    let moments = Moments::new(&points);
    Sensed { f_m_c, cam_points, points, l_points, jc, moments, alpha_near: None }
}

/// Wraps an angle difference into (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut x = a.rem_euclid(2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    }
    x
}

/// Wraps an angle difference into (−π/2, π/2] (the orientation α has period π).
pub fn wrap_half_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut x = a.rem_euclid(PI);
    if x > PI / 2.0 {
        x -= PI;
    }
    x
}

/// `t0`, `z0` of the obstacle frame. **Choice**: `t0` is opposite to the tangential part of
/// the camera velocity, so that the rotational force `−∂V/∂t t0` keeps the camera going
/// round the way it was going; any fixed tangent when the velocity is along `n0`.
pub fn obstacle_frame(n0: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let vt = v - n0 * n0.dot(v);
    let t0 = if vt.norm() > 1e-9 {
        -vt.normalize()
    } else {
        let helper = if n0.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
        n0.cross(&helper).normalize()
    };
    (t0, n0.cross(&t0))
}

/// (47), (48) at the distance `n` with `∂Φ/∂q` in the frame F0: Φ = (n, 0, 0),
/// `V = ½ k1 (1/n − 1/n̄)²` inside n̄, and its gradient with the rotational part k2.
pub fn obstacle_eval(n: f64, dphi: DMatrix<f64>, n_bar: f64, k1: f64, k2: f64) -> CostEval {
    let phi = DVector::from_column_slice(&[n, 0.0, 0.0]);
    let (v, grad) = if n < n_bar {
        let inv = 1.0 / n - 1.0 / n_bar;
        (0.5 * k1 * inv * inv, DVector::from_column_slice(&[-k1 * inv / (n * n), 0.5 * k2 * (n - n_bar).powi(2), 0.0]))
    } else {
        (0.0, DVector::zeros(3))
    };
    CostEval { v, phi, dphi, grad }
}

/// `V` from Φ: `exp(−β |Φ|²)` for occlusion.
pub fn occlusion_cost(phi: &DVector<f64>, beta: f64) -> f64 {
    (-beta * phi.norm_squared()).exp()
}

/// `V` from Φ = (n, t, z) for the obstacle (47).
pub fn obstacle_cost(phi: &DVector<f64>, n_bar: f64, k1: f64, k2: f64) -> f64 {
    let (n, t) = (phi[0], phi[1]);
    if n <= 0.0 {
        return f64::INFINITY;
    }
    if n >= n_bar {
        return 0.0;
    }
    let inv = 1.0 / n - 1.0 / n_bar;
    0.5 * k1 * inv * inv + 0.5 * k2 * t * (n - n_bar).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn angle_errors_wrap_into_their_half_open_ranges() {
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_pi(PI) - PI).abs() < 1e-12, "π stays π: the range is (−π, π]");
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_half_pi(0.75 * PI) + 0.25 * PI).abs() < 1e-12);
        assert!((wrap_half_pi(-0.5 * PI) - 0.5 * PI).abs() < 1e-12);
    }

    #[test]
    fn the_obstacle_tangent_is_orthonormal_and_opposes_the_tangential_velocity() {
        let n0 = Vector3::new(0.0, 0.0, 1.0);
        let (t0, z0) = obstacle_frame(&n0, &Vector3::new(1.0, 0.0, -2.0));
        assert!((t0 - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(n0.dot(&t0).abs() < 1e-12 && z0.dot(&t0).abs() < 1e-12 && (z0.norm() - 1.0).abs() < 1e-12);
        // velocity along the normal: any fixed tangent
        let (t1, _) = obstacle_frame(&n0, &Vector3::new(0.0, 0.0, 3.0));
        assert!(n0.dot(&t1).abs() < 1e-12 && (t1.norm() - 1.0).abs() < 1e-12);
    }
}
