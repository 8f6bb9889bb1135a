//! Frame tasks on a chain's link, each an error and its Jacobian in the base frame:
//! the link's origin to a point, its orientation to a rotation, both, and its z axis
//! pointed at a point.

use super::Chain;
use crate::math::skew;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// `e = p(q) − p*`, `J = Jv`.                                                        (3), (3, n)
pub fn position(c: &Chain, link: usize, q: &[f64], target: [f64; 3]) -> (DVector<f64>, DMatrix<f64>) {
    let p = c.frame(q, link).translation.vector;
    let j = c.link_jacobian(q, link);
    (DVector::from_iterator(3, (p - Vector3::from(target)).iter().copied()), j.rows(0, 3).into_owned())
}

/// `e = θu` of `R(q) R*ᵀ` (the rotation from the target to the link, in the base frame),
/// `ė = Jl⁻¹(e) ω`, so `J = Jl⁻¹(e) Jω` with the inverse left Jacobian of SO(3).    (3), (3, n)
pub fn orientation(c: &Chain, link: usize, q: &[f64], target: &Rotation3<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let r = c.frame(q, link).rotation.to_rotation_matrix();
    let e = (r * target.inverse()).scaled_axis();
    let j = c.link_jacobian(q, link);
    let jw = j.rows(3, 3);
    let m = left_jacobian_inverse(&e); //                                               (3, 3)
    let mut out = DMatrix::zeros(3, j.ncols());
    for k in 0..j.ncols() {
        let w = Vector3::new(jw[(0, k)], jw[(1, k)], jw[(2, k)]);
        out.column_mut(k).copy_from(&(m * w));
    }
    (DVector::from_iterator(3, e.iter().copied()), out)
}

/// `Jl⁻¹(φ) = I − ½[φ]× + (1/θ² − (1 + cos θ)/(2 θ sin θ)) [φ]×²`; near θ = 0 the last
/// coefficient's series `1/12 + θ²/720`.
fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t = phi.norm();
    let s = skew(phi);
    let k = if t < 1e-4 { 1.0 / 12.0 + t * t / 720.0 } else { 1.0 / (t * t) - (1.0 + t.cos()) / (2.0 * t * t.sin()) };
    Matrix3::identity() - 0.5 * s + k * s * s
}

/// Position then orientation: 6 rows.                                                 (6), (6, n)
pub fn pose(
    c: &Chain,
    link: usize,
    q: &[f64],
    target: [f64; 3],
    rotation: &Rotation3<f64>,
) -> (DVector<f64>, DMatrix<f64>) {
    let (ep, jp) = position(c, link, q, target);
    let (eo, jo) = orientation(c, link, q, rotation);
    let e = DVector::from_iterator(6, ep.iter().chain(eo.iter()).copied());
    let mut j = DMatrix::zeros(6, jp.ncols());
    j.rows_mut(0, 3).copy_from(&jp);
    j.rows_mut(3, 3).copy_from(&jo);
    (e, j)
}

/// The link's z axis towards a point: `e = z − u`, `u = (p* − o)/‖p* − o‖`;
/// `ż = ω × z`, `u̇ = −(I − u uᵀ) v / d`, so `J = −[z]× Jω + (I − u uᵀ) Jv / d`.
/// Three rows of rank 2 (turning about the line of sight changes nothing).  None when the
/// point is at the link's origin.                                                    (3), (3, n)
pub fn look_at(c: &Chain, link: usize, q: &[f64], point: [f64; 3]) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let f = c.frame(q, link);
    let z = f.rotation * Vector3::z();
    let to = Vector3::from(point) - f.translation.vector;
    let d = to.norm();
    if d < 1e-9 {
        return None;
    }
    let u = to / d;
    let j = c.link_jacobian(q, link);
    let (jv, jw) = (j.rows(0, 3), j.rows(3, 3));
    let a = -skew(&z); //                                                               (3, 3)
    let b = (Matrix3::identity() - u * u.transpose()) / d; //                            (3, 3)
    let mut out = DMatrix::zeros(3, j.ncols());
    for k in 0..j.ncols() {
        let w = Vector3::new(jw[(0, k)], jw[(1, k)], jw[(2, k)]);
        let v = Vector3::new(jv[(0, k)], jv[(1, k)], jv[(2, k)]);
        out.column_mut(k).copy_from(&(a * w + b * v));
    }
    Some((DVector::from_iterator(3, (z - u).iter().copied()), out))
}
