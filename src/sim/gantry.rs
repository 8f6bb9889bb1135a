//! The six-DOF gantry: 3 prismatic + 3 revolute joints, 5–6 coupling, wrist offset.
//! Forward kinematics `fMe(q)` and the end-effector Jacobian `eJe(q)`.

use nalgebra::{Isometry3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The numbers of the model (defaults in `stdlib/gantry.task`).
#[derive(Clone, Debug)]
pub struct Gantry {
    pub coupling: f64,
    pub wrist_offset: f64,
    /// The camera mounting `eMc`.
    pub e_m_c: Isometry3<f64>,
}

/// `Rx(a) Ry(b) Rz(c)` as an isometry with translation `t`.
pub fn isometry_xyz(t: [f64; 3], r: [f64; 3]) -> Isometry3<f64> {
    let rot = Rotation3::from_axis_angle(&Vector3::x_axis(), r[0])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
        * Rotation3::from_axis_angle(&Vector3::z_axis(), r[2]);
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_rotation_matrix(&rot))
}

impl Gantry {
    pub fn new(coupling: f64, wrist_offset: f64, emc_t: [f64; 3], emc_r: [f64; 3]) -> Gantry {
        Gantry { coupling, wrist_offset, e_m_c: isometry_xyz(emc_t, emc_r) }
    }

    /// `fRe = Rz(q4 + π/2) · Ry(π/2 − q5) · Rz(q6 − c56 q5 + π)`.
    pub fn f_r_e(&self, q: &[f64]) -> Rotation3<f64> {
        use std::f64::consts::FRAC_PI_2;
        let c5 = q[5] - self.coupling * q[4];
        Rotation3::from_axis_angle(&Vector3::z_axis(), q[3] + FRAC_PI_2)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), FRAC_PI_2 - q[4])
            * Rotation3::from_axis_angle(&Vector3::z_axis(), c5 + std::f64::consts::PI)
    }

    /// `fte = (q1 + L cos q4, q2 + L sin q4, q3)`.
    pub fn f_t_e(&self, q: &[f64]) -> Vector3<f64> {
        let l = self.wrist_offset;
        Vector3::new(q[0] + l * q[3].cos(), q[1] + l * q[3].sin(), q[2])
    }

    /// Forward kinematics of the end-effector frame in the base frame.
    pub fn f_m_e(&self, q: &[f64]) -> Isometry3<f64> {
        let r = self.f_r_e(q);
        Isometry3::from_parts(self.f_t_e(q).into(), UnitQuaternion::from_rotation_matrix(&r))
    }

    /// The camera frame in the base frame, `fMc = fMe · eMc`.
    pub fn f_m_c(&self, q: &[f64]) -> Isometry3<f64> {
        self.f_m_e(q) * self.e_m_c
    }

    /// The Jacobian in the base frame: the twist (v, ω) of the e-frame origin.      (6, 6)
    pub fn f_j_e(&self, q: &[f64]) -> Matrix6<f64> {
        use std::f64::consts::FRAC_PI_2;
        let l = self.wrist_offset;
        let (s1, c1) = q[3].sin_cos();
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), q[3] + FRAC_PI_2);
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), FRAC_PI_2 - q[4]);
        let w_b = rz * Vector3::y(); //                 axis of the middle rotation, times −q5d
        let w_c = rz * ry * Vector3::z(); //            axis of the last rotation, times (q6d − c56 q5d)
        let mut j = Matrix6::zeros();
        // linear velocity of fte
        j[(0, 0)] = 1.0;
        j[(1, 1)] = 1.0;
        j[(2, 2)] = 1.0;
        j[(0, 3)] = -l * s1;
        j[(1, 3)] = l * c1;
        // angular velocity: ω = q4d z − q5d w_b + (q6d − c56 q5d) w_c
        j.fixed_view_mut::<3, 1>(3, 3).copy_from(&Vector3::z());
        j.fixed_view_mut::<3, 1>(3, 4).copy_from(&(-w_b - w_c * self.coupling));
        j.fixed_view_mut::<3, 1>(3, 5).copy_from(&w_c);
        j
    }

    /// `eJe`: the same twist expressed in the end-effector frame.                (6, 6)
    pub fn e_j_e(&self, q: &[f64]) -> Matrix6<f64> {
        let rt = self.f_r_e(q).matrix().transpose();
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        m * self.f_j_e(q)
    }
}

pub use crate::math::skew;

/// Twist transform `aVb = [aRb, [atb]× aRb; 0, aRb]` of `aMb`.                    (6, 6)
pub fn twist_transform(a_m_b: &Isometry3<f64>) -> Matrix6<f64> {
    let r = a_m_b.rotation.to_rotation_matrix().into_inner();
    let t = a_m_b.translation.vector;
    let mut v = Matrix6::zeros();
    v.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    v.fixed_view_mut::<3, 3>(0, 3).copy_from(&(skew(&t) * r));
    v.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    v
}
