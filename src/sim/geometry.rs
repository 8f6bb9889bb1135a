//! 3-D shapes of scene objects and the queries on them. The only file that talks to parry
//! (its glam types are converted here).

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{PointQuery, Ray, RayCast};
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder};

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Ball {
        radius: f64,
    },
    Cuboid {
        half: [f64; 3],
    },
    /// Segment ends relative to the object's centre, and the radius.
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
}

fn v(p: &Point3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

fn p(v: Vector) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

fn pose(center: &Point3<f64>) -> Pose {
    Pose::from_translation(v(center))
}

fn arr(a: [f64; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

/// A robot link's collision shape, in its own frame: cylinders and capsules along z (as
/// URDF writes them), sizes as halves.
#[derive(Clone, Debug, PartialEq)]
pub enum Solid {
    Ball { radius: f64 },
    Cuboid { half: [f64; 3] },
    Cylinder { radius: f64, half_length: f64 },
    Capsule { radius: f64, half_length: f64 },
}

fn iso(m: &Isometry3<f64>) -> Pose {
    let t = m.translation.vector;
    let q = m.rotation.quaternion();
    Pose::from_parts(Vector::new(t.x, t.y, t.z), Rotation::from_xyzw(q.i, q.j, q.k, q.w))
}

type Parry = Box<dyn parry3d_f64::shape::Shape>;

/// A scene object as parry's shape and pose.
fn object(shape: &Shape, center: &Point3<f64>) -> (Parry, Pose) {
    let s: Parry = match shape {
        Shape::Ball { radius } => Box::new(Ball::new(*radius)),
        Shape::Cuboid { half } => Box::new(Cuboid::new(arr(*half))),
        Shape::Capsule { a, b, radius } => Box::new(Capsule::new(arr(*a), arr(*b), *radius)),
    };
    (s, pose(center))
}

/// A link's solid at `at` as parry's shape and pose.
fn solid(solid: &Solid, at: &Isometry3<f64>) -> (Parry, Pose) {
    // parry's cylinder stands along y: turned by Rx(90°), its y is the link's z.
    let upright = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    match solid {
        Solid::Ball { radius } => (Box::new(Ball::new(*radius)), iso(at)),
        Solid::Cuboid { half } => (Box::new(Cuboid::new(arr(*half))), iso(at)),
        Solid::Cylinder { radius, half_length } => {
            (Box::new(Cylinder::new(*half_length, *radius)), iso(&(at * upright)))
        }
        Solid::Capsule { radius, half_length } => (Box::new(Capsule::new_z(*half_length, *radius)), iso(at)),
    }
}

/// Does the solid at `at` touch or overlap the scene object's shape?
pub fn solid_touches(s: &Solid, at: &Isometry3<f64>, shape: &Shape, center: &Point3<f64>) -> bool {
    let ((a, pa), (b, pb)) = (solid(s, at), object(shape, center));
    parry3d_f64::query::intersection_test(&pa, a.as_ref(), &pb, b.as_ref()).is_ok_and(|r| r.intersecting)
}

/// The closest points of the solid at `at` and the object (on the solid, on the object),
/// when they are apart by less than `max`; `None` when they touch or are farther.
pub fn solid_closest(
    s: &Solid,
    at: &Isometry3<f64>,
    shape: &Shape,
    center: &Point3<f64>,
    max: f64,
) -> Option<(Point3<f64>, Point3<f64>)> {
    use parry3d_f64::query::{ClosestPoints, closest_points};
    let ((a, pa), (b, pb)) = (solid(s, at), object(shape, center));
    match closest_points(&pa, a.as_ref(), &pb, b.as_ref(), max) {
        Ok(ClosestPoints::WithinMargin(x, y)) => Some((p(x), p(y))),
        _ => None,
    }
}

/// Does the segment `from → to` pass through the shape (ignoring its last 1e-6)?
pub fn segment_blocked(shape: &Shape, center: &Point3<f64>, from: &Point3<f64>, to: &Point3<f64>) -> bool {
    let d = to - from;
    let len = d.norm();
    if len <= 1e-12 {
        return false;
    }
    let ray = Ray::new(v(from), v(&Point3::from(d / len)));
    let m = pose(center);
    let max = len - 1e-6;
    match shape {
        Shape::Ball { radius } => Ball::new(*radius).cast_ray(&m, &ray, max, true).is_some(),
        Shape::Cuboid { half } => Cuboid::new(arr(*half)).cast_ray(&m, &ray, max, true).is_some(),
        Shape::Capsule { a, b, radius } => {
            Capsule::new(arr(*a), arr(*b), *radius).cast_ray(&m, &ray, max, true).is_some()
        }
    }
}

/// The point of the shape nearest to `q`, and whether `q` is inside.
pub fn closest_point(shape: &Shape, center: &Point3<f64>, q: &Point3<f64>) -> (Point3<f64>, bool) {
    let m = pose(center);
    let proj = match shape {
        Shape::Ball { radius } => Ball::new(*radius).project_point(&m, v(q), false),
        Shape::Cuboid { half } => Cuboid::new(arr(*half)).project_point(&m, v(q), false),
        Shape::Capsule { a, b, radius } => Capsule::new(arr(*a), arr(*b), *radius).project_point(&m, v(q), false),
    };
    (p(proj.point), proj.is_inside)
}

/// Points on the shape's surface whose projections bound its image (for occlusion).
pub fn outline_points(shape: &Shape, center: &Point3<f64>) -> Vec<Point3<f64>> {
    let sphere = |c: Point3<f64>, r: f64, out: &mut Vec<Point3<f64>>| {
        // 26 directions: the faces, edges and corners of a cube, normalised.
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        let d = Vector3::new(x as f64, y as f64, z as f64).normalize();
                        out.push(c + d * r);
                    }
                }
            }
        }
    };
    let mut out = vec![];
    match shape {
        Shape::Ball { radius } => sphere(*center, *radius, &mut out),
        Shape::Cuboid { half } => {
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        out.push(center + Vector3::new(sx * half[0], sy * half[1], sz * half[2]));
                    }
                }
            }
        }
        Shape::Capsule { a, b, radius } => {
            for end in [a, b] {
                sphere(center + Vector3::new(end[0], end[1], end[2]), *radius, &mut out);
            }
        }
    }
    out
}
