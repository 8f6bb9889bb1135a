//! The arm that carries the camera: the hand-written gantry, or a chain read from a URDF with
//! the camera on one of its links. Both give the camera pose `fMc(q)` and the camera
//! Jacobian `cJ(q)` (joint velocity → camera twist in the camera frame).

use super::gantry::{Gantry, skew, twist_transform};
use crate::robot::Chain;
use nalgebra::{DMatrix, Isometry3, Matrix6};
use std::sync::Arc;

#[derive(Clone)]
pub enum Arm {
    Gantry(Gantry),
    /// The camera at `l_m_c` in the frame of chain link `link`.
    Chain {
        chain: Arc<Chain>,
        link: usize,
        l_m_c: Isometry3<f64>,
    },
}

impl Arm {
    /// The camera frame in the base frame.
    pub fn f_m_c(&self, q: &[f64]) -> Isometry3<f64> {
        match self {
            Arm::Gantry(g) => g.f_m_c(q),
            Arm::Chain { chain, link, l_m_c } => chain.frame(q, *link) * l_m_c,
        }
    }

    /// `cJ`: the camera's twist (v, ω) in the camera frame per joint velocity.     (6, k)
    pub fn camera_jacobian(&self, q: &[f64], f_m_c: &Isometry3<f64>) -> DMatrix<f64> {
        match self {
            Arm::Gantry(g) => {
                let c_v_e: Matrix6<f64> = twist_transform(&g.e_m_c.inverse()); //  (6, 6)
                let jc6 = c_v_e * g.e_j_e(q); //                                    (6, 6)
                DMatrix::from_fn(6, q.len(), |r, c| if c < 6 { jc6[(r, c)] } else { 0.0 })
            }
            Arm::Chain { chain, link, .. } => {
                // The link's twist in the base frame, moved to the camera origin and
                // expressed in the camera frame: v_c = cRf (v_l + ω × (p_c − p_l)), ω_c = cRf ω.
                let j_l = chain.link_jacobian(q, *link); //                           (6, n)
                let p_l = chain.frame(q, *link).translation.vector;
                let c_r_f = f_m_c.rotation.to_rotation_matrix().into_inner().transpose(); // (3, 3)
                let r = f_m_c.translation.vector - p_l;
                let mut m = Matrix6::zeros(); //                                      (6, 6)
                m.fixed_view_mut::<3, 3>(0, 0).copy_from(&c_r_f);
                m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c_r_f * skew(&r)));
                m.fixed_view_mut::<3, 3>(3, 3).copy_from(&c_r_f);
                let jc = m * j_l;
                DMatrix::from_column_slice(6, jc.ncols(), jc.as_slice())
            }
        }
    }
}
