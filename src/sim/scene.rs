//! The scene's objects (occluders, obstacles) and their scripted motion.

use super::geometry::Shape;
use nalgebra::Point3;

#[derive(Clone, Debug)]
pub struct SceneObject {
    pub name: String,
    pub shape: Shape,
    pub center: Point3<f64>,
    motion: Option<Motion>,
}

#[derive(Clone, Debug)]
struct Motion {
    from: Point3<f64>,
    to: Point3<f64>,
    t0: f64,
    t1: f64,
}

/// Every object and where it is now; the camera's translational velocity (base frame),
/// which orients the obstacle frame (47).
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub objects: Vec<SceneObject>,
    pub camera_velocity: nalgebra::Vector3<f64>,
}

impl Scene {
    pub fn new(objects: Vec<(String, Shape, [f64; 3])>) -> Scene {
        Scene {
            objects: objects
                .into_iter()
                .map(|(name, shape, c)| SceneObject {
                    name,
                    shape,
                    center: Point3::new(c[0], c[1], c[2]),
                    motion: None,
                })
                .collect(),
            camera_velocity: nalgebra::Vector3::zeros(),
        }
    }

    /// Starts a straight-line move of object `i` to `to`, taking `over` seconds from `t`.
    pub fn start_move(&mut self, i: usize, to: [f64; 3], t: f64, over: f64) {
        if let Some(o) = self.objects.get_mut(i) {
            o.motion = Some(Motion { from: o.center, to: Point3::new(to[0], to[1], to[2]), t0: t, t1: t + over });
        }
    }

    /// Moves every object to where it is at time `t`.
    /// Whether an object is on a scripted move (the scene at a later time differs).
    pub fn moving(&self) -> bool {
        self.objects.iter().any(|o| o.motion.is_some())
    }

    pub fn advance(&mut self, t: f64) {
        for o in &mut self.objects {
            if let Some(m) = &o.motion {
                let s = if m.t1 <= m.t0 { 1.0 } else { ((t - m.t0) / (m.t1 - m.t0)).clamp(0.0, 1.0) };
                o.center = m.from + (m.to - m.from) * s;
                if s >= 1.0 {
                    o.motion = None;
                }
            }
        }
    }
}
