use nalgebra::{DVector, Isometry3, Point3};
use taskseq::sim::{
    camera::Intrinsics,
    gantry::{Gantry, isometry_xyz},
    world::Vision,
};
fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let g = Gantry::new(
        0.009091,
        -0.06924,
        [0.0117, 0.0033, 0.2272],
        [164.35f64.to_radians(), 89.64f64.to_radians(), -73.05f64.to_radians()],
    );
    let cam = Intrinsics { px: 1109.57, py: 1112.15, u0: 320.0, v0: 240.0, width: 640.0, height: 480.0 };
    let c = [-0.0667, 0.2242, 0.5117];
    let pts = [[-0.06, -0.04], [0.05, -0.035], [0.06, 0.04], [-0.045, 0.03]];
    let target: Vec<Point3<f64>> = pts.iter().map(|p| Point3::new(c[0] + p[0], c[1] + p[1], c[2])).collect();
    let v = Vision::new(g, cam, target, [0.0, 0.0, -0.5, 0.0, 0.0, 0.0]).unwrap();
    let goal = Isometry3::translation(c[0], c[1], c[2])
        * isometry_xyz([args[0], args[1], args[2]], [args[3].to_radians(), args[4].to_radians(), args[5].to_radians()]);
    let mut q = DVector::from_column_slice(&[0.0, 0.0, 0.0, args[6].to_radians(), 0.0, 0.0]);
    for _ in 0..300 {
        let s = v.sense(&q).unwrap();
        let (e, j) = v.pose_error(&s, &goal);
        q -= taskseq::math::pinv(&j, Default::default()) * e * 0.5;
    }
    let s = v.sense(&q).unwrap();
    println!(
        "q = {:.4} m, {:.4} m, {:.4} m, {:.2} deg, {:.2} deg, {:.2} deg",
        q[0],
        q[1],
        q[2],
        q[3].to_degrees(),
        q[4].to_degrees(),
        q[5].to_degrees()
    );
    for p in &s.points {
        println!("  {:?}", cam.pixel(p));
    }
}
