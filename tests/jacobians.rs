//! Every Jacobian against central finite differences at seeded configurations: the robot,
//! the point interaction matrix, every task, every constraint's gradient and Φ-Jacobian.

use nalgebra::{DMatrix, DVector, Point3, Vector2, Vector3};
use taskseq::sim::camera::{Intrinsics, point_interaction, project};
use taskseq::sim::gantry::Gantry;
use taskseq::sim::geometry::Shape;
use taskseq::sim::scene::Scene;
use taskseq::sim::world::{Feature, Vision, obstacle_cost, obstacle_frame};

mod common;

use common::rng::Rng;

const CONFIGS: usize = 25;

fn gantry() -> Gantry {
    Gantry::new(
        0.009091,
        -0.06924,
        [0.0117, 0.0033, 0.2272],
        [164.35f64.to_radians(), 89.64f64.to_radians(), -73.05f64.to_radians()],
    )
}

fn vision() -> Vision {
    let cam = Intrinsics { px: 1109.57, py: 1112.15, u0: 320.0, v0: 240.0, width: 640.0, height: 480.0 };
    let c = [-0.0667, 0.2242, 0.5117];
    let pts = [[-0.06, -0.04], [0.05, -0.035], [0.06, 0.04], [-0.045, 0.03]];
    let target = pts.iter().map(|p| Point3::new(c[0] + p[0], c[1] + p[1], c[2])).collect();
    Vision::new(taskseq::sim::arm::Arm::Gantry(gantry()), cam, target, [0.0, 0.0, -0.5, 0.0, 0.0, 0.0]).unwrap()
}

/// A configuration near the desired view: ±5 cm, ±8°.
fn config(rng: &mut Rng) -> DVector<f64> {
    DVector::from_fn(6, |i, _| if i < 3 { 0.05 } else { 0.14 } * rng.uniform())
}

/// Central differences of `f` at `q`, one column per joint.
fn fd(q: &DVector<f64>, h: f64, f: impl Fn(&DVector<f64>) -> DVector<f64>) -> DMatrix<f64> {
    let m = f(q).len();
    let mut out = DMatrix::zeros(m, q.len());
    for j in 0..q.len() {
        let (mut a, mut b) = (q.clone(), q.clone());
        a[j] += h;
        b[j] -= h;
        out.set_column(j, &((f(&a) - f(&b)) / (2.0 * h)));
    }
    out
}

fn assert_close(name: &str, got: &DMatrix<f64>, want: &DMatrix<f64>, tol: f64) {
    let err = (got - want).abs().max();
    let scale = want.abs().max().max(1.0);
    assert!(
        err <= tol * scale,
        "{name}: analytic and finite differences differ by {err:e} (scale {scale:e}, tol {tol:e})\n{got}\n{want}"
    );
}

#[test]
fn robot_jacobian_matches_finite_differences() {
    let g = gantry();
    let mut rng = Rng::new(11);
    for _ in 0..CONFIGS {
        let q = DVector::from_fn(6, |i, _| if i < 3 { 0.4 } else { 2.0 } * rng.uniform());
        let j = g.f_j_e(q.as_slice());
        let j = DMatrix::from_fn(6, 6, |r, c| j[(r, c)]);
        let m0 = g.f_m_e(q.as_slice());
        let num = fd(&q, 1e-6, |x| {
            let m = g.f_m_e(x.as_slice());
            // translation, and the rotation vector of R(x) R(q)ᵀ (small, first order)
            let dr = (m.rotation * m0.rotation.inverse()).scaled_axis();
            DVector::from_iterator(6, m.translation.vector.iter().copied().chain(dr.iter().copied()))
        });
        assert_close("fJe", &j, &num, 1e-7);
    }
}

#[test]
fn point_interaction_matrix_matches_a_small_camera_motion() {
    let mut rng = Rng::new(12);
    for _ in 0..CONFIGS {
        let p = Point3::new(0.2 * rng.uniform(), 0.2 * rng.uniform(), 0.5 + 0.3 * rng.uniform());
        let l = point_interaction(&project(&p), p.z);
        let l = DMatrix::from_fn(2, 6, |r, c| l[(r, c)]);
        // the camera moves by the twist v·h: a fixed point moves as Ẋ = −v − ω × X
        let num = fd(&DVector::zeros(6), 1e-6, |v| {
            let (lin, ang) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
            let rot = nalgebra::Rotation3::new(ang);
            let moved = rot.inverse() * (p - lin);
            let x: Vector2<f64> = project(&moved);
            DVector::from_column_slice(x.as_slice())
        });
        assert_close("L_x", &l, &num, 1e-6);
    }
}

#[test]
fn every_task_jacobian_matches_finite_differences() {
    let v = vision();
    let mut rng = Rng::new(13);
    for f in
        [Feature::Centroid, Feature::Area, Feature::Orientation, Feature::Moments3, Feature::Point(2), Feature::Pose]
    {
        for _ in 0..CONFIGS {
            let q = config(&mut rng);
            let s = v.sense(&q).unwrap();
            let (_, j) = v.feature(f, &s).unwrap();
            let num = fd(&q, 1e-6, |x| v.feature(f, &v.sense(x).unwrap()).unwrap().0);
            assert_close(&format!("{f:?}"), &j, &num, 1e-6);
        }
    }
}

/// `distance(object:, target:)`, the built-in ARCHITECTURE.md adds as its example.
#[test]
fn distance_jacobian_matches_finite_differences() {
    let v = vision();
    let mut rng = Rng::new(18);
    for _ in 0..CONFIGS {
        let q = config(&mut rng);
        let o = Point3::new(0.2 * rng.uniform(), 0.2 * rng.uniform(), 0.3 + 0.1 * rng.uniform());
        let (e, j) = v.distance(&o, 0.1, &v.sense(&q).unwrap()).unwrap();
        let c = Point3::from(v.sense(&q).unwrap().f_m_c.translation.vector);
        assert!((e[0] - ((c - o).norm() - 0.1)).abs() < 1e-12);
        let num = fd(&q, 1e-6, |x| v.distance(&o, 0.1, &v.sense(x).unwrap()).unwrap().0);
        assert_close("distance", &j, &num, 1e-7);
    }
}

#[test]
fn joint_limit_gradient_matches_finite_differences() {
    let (lo, hi) = ([-1.0, -0.5, -2.0], [1.0, 0.7, 0.0]);
    let mut rng = Rng::new(14);
    for _ in 0..CONFIGS {
        let q = DVector::from_fn(3, |i, _| lo[i] + (hi[i] - lo[i]) * (0.5 + 0.55 * rng.uniform()));
        let c = taskseq::runtime::constraints::joint_limits(&q, &lo, &hi, 0.15);
        let num = fd(&q, 1e-7, |x| {
            DVector::from_element(1, taskseq::runtime::constraints::joint_limit_cost(x, &lo, &hi, 0.15, None))
        });
        assert_close("joint limits ∇V", &DMatrix::from_row_slice(1, 3, c.gradient_q().as_slice()), &num, 1e-6);
    }
}

#[test]
fn occlusion_gradient_matches_finite_differences() {
    let v = vision();
    let mut rng = Rng::new(15);
    let mut checked = 0;
    while checked < CONFIGS {
        let q = config(&mut rng);
        let s = v.sense(&q).unwrap();
        // a small ball between the camera and the target, beside the line of sight
        let cam = s.f_m_c * Point3::new(0.12 + 0.04 * rng.uniform(), 0.02 * rng.uniform(), 0.25);
        let scene = Scene::new(vec![("ball".into(), Shape::Ball { radius: 0.02 }, [cam.x, cam.y, cam.z])]);
        let c = v.occlusion(&scene.objects[0], 50.0, &s);
        if c.v <= 1e-6 || c.v >= 1.0 {
            continue;
        }
        let num =
            fd(&q, 1e-7, |x| DVector::from_element(1, v.occlusion(&scene.objects[0], 50.0, &v.sense(x).unwrap()).v));
        assert_close("occlusion ∇V", &DMatrix::from_row_slice(1, 6, c.gradient_q().as_slice()), &num, 1e-5);
        checked += 1;
    }
}

#[test]
fn obstacle_frame_jacobian_and_cost_gradient_match_finite_differences() {
    let v = vision();
    let mut rng = Rng::new(16);
    for _ in 0..CONFIGS {
        let q = config(&mut rng);
        let s = v.sense(&q).unwrap();
        let c = Point3::from(s.f_m_c.translation.vector);
        let centre = c + Vector3::new(0.1 * rng.uniform(), 0.1 * rng.uniform(), 0.1 + 0.02 * rng.uniform());
        let scene = Scene::new(vec![("ball".into(), Shape::Ball { radius: 0.05 }, [centre.x, centre.y, centre.z])]);
        let vel = Vector3::new(rng.uniform(), rng.uniform(), rng.uniform());
        let eval = v.obstacle(&scene.objects[0], 0.3, 1e-3, 0.5, &s, &vel).unwrap();
        // Φ in the frame F0 frozen at q: its Jacobian is ∂Φ/∂q
        let (p0, _) = taskseq::sim::geometry::closest_point(&scene.objects[0].shape, &scene.objects[0].center, &c);
        let n0 = (c - p0).normalize();
        let (t0, z0) = obstacle_frame(&n0, &vel);
        let num = fd(&q, 1e-7, |x| {
            let cx = Point3::from(v.sense(x).unwrap().f_m_c.translation.vector);
            let d = cx - p0;
            DVector::from_column_slice(&[d.dot(&n0), d.dot(&t0), d.dot(&z0)])
        });
        assert_close("obstacle ∂Φ/∂q", &eval.dphi, &num, 1e-6);
        // ∇_Φ V against finite differences of V(Φ)
        let cost = |phi: &DVector<f64>| DVector::from_element(1, obstacle_cost(phi, 0.3, 1e-3, 0.5));
        let g = fd(&eval.phi, 1e-8, cost);
        assert_close("obstacle ∇_Φ V", &DMatrix::from_row_slice(1, 3, eval.grad.as_slice()), &g, 1e-5);
    }
}

#[test]
fn field_of_view_jacobian_and_gradient_match_finite_differences() {
    let v = vision();
    let mut rng = Rng::new(17);
    let margin = 230.0; // a narrow band (u ∈ [230, 410], v ∈ [230, 250]): most dots are past it
    let mut active = 0;
    for _ in 0..CONFIGS {
        let q = config(&mut rng);
        let s = v.sense(&q).unwrap();
        let c = v.field_of_view(margin, &s);
        // ∂Φ/∂q: the dots' pixel coordinates
        let num = fd(&q, 1e-6, |x| v.field_of_view(margin, &v.sense(x).unwrap()).phi);
        assert_close("field of view ∂Φ/∂q", &c.dphi, &num, 1e-6);
        // ∇_q V = (∂Φ/∂q)ᵀ ∇_Φ V against finite differences of V(q)
        let num = fd(&q, 1e-7, |x| DVector::from_element(1, v.field_of_view(margin, &v.sense(x).unwrap()).v));
        assert_close("field of view ∇V", &DMatrix::from_row_slice(1, 6, c.gradient_q().as_slice()), &num, 1e-5);
        // V(Φ) as layer 3's linear prediction sees it
        let cam = v.camera;
        assert_eq!(taskseq::sim::fov::fov_cost(&c.phi, &cam, margin, None), c.v);
        active += usize::from(c.v > 0.0);
    }
    assert!(active >= CONFIGS / 2, "only {active} of {CONFIGS} configurations had a dot past the band");
}
