use nalgebra::{DVector, Point3};
use taskseq::sim::{
    camera::Intrinsics,
    gantry::Gantry,
    world::{Feature, Vision},
};
fn main() {
    let g = || {
        Gantry::new(
            0.009091,
            -0.06924,
            [0.0117, 0.0033, 0.2272],
            [164.35f64.to_radians(), 89.64f64.to_radians(), -73.05f64.to_radians()],
        )
    };
    let cam = Intrinsics { px: 1109.57, py: 1112.15, u0: 320.0, v0: 240.0, width: 640.0, height: 480.0 };
    let c = [-0.0667, 0.2242, 0.5117];
    for (name, pts) in [
        ("rect", vec![[-0.06, -0.04], [0.06, -0.04], [0.06, 0.04], [-0.06, 0.04]]),
        ("collinear", vec![[-0.06, 0.0], [-0.01, 0.0], [0.02, 0.0], [0.06, 0.0]]),
        ("three-collinear", vec![[-0.06, 0.0], [0.0, 0.0], [0.06, 0.0]]),
        ("two-coincident", vec![[-0.06, 0.0], [-0.06, 0.0], [0.06, 0.03], [0.06, 0.03]]),
        ("irregular", vec![[-0.06, -0.04], [0.05, -0.035], [0.06, 0.04], [-0.045, 0.03]]),
    ] {
        let target = pts.iter().map(|p| Point3::new(c[0] + p[0], c[1] + p[1], c[2])).collect();
        match Vision::new(g(), cam, target, [0.0, 0.0, -0.5, 0.0, 0.0, 0.0]) {
            Err(e) => println!("{name}: {:?}", e),
            Ok(v) => {
                let s = v.sense(&DVector::from_column_slice(&[0.01, 0.0, 0.0, 0.03, 0.0, 0.0])).unwrap();
                for f in [Feature::Centroid, Feature::Area, Feature::Orientation, Feature::Moments3] {
                    println!("{name} {f:?}: {:?}", v.feature(f, &s).map(|(e, _)| e.norm()));
                }
            }
        }
    }
}
