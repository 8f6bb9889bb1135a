//! The robot, the camera and scene of the gantry world, and the scene objects.

use super::plan::*;
use super::read::Missing;
use crate::check::program::{Declared, Program};
use crate::check::value::Bound;

pub fn robot(p: &Program, m: &Missing) -> RobotPlan {
    let f = m.of("robot", &p.robot.fields, p.robot.span);
    match p.robot.model.as_str() {
        "gantry" => {
            let (v, w) = (f.num("v_max"), f.num("w_max"));
            RobotPlan {
                model: RobotModel::Gantry {
                    coupling: f.num("coupling"),
                    wrist_offset: f.num("wrist_offset"),
                    emc_t: f.xyz("emc_t"),
                    emc_r: f.xyz("emc_r"),
                },
                q_min: f.nums("q_min"),
                q_max: f.nums("q_max"),
                v_max: vec![v, v, v, w, w, w],
                prismatic: vec![true, true, true, false, false, false],
                span: p.robot.span,
            }
        }
        _ => {
            let dof = f.count("dof");
            // A generic robot without limits has unlimited joints.
            RobotPlan {
                model: RobotModel::Generic,
                q_min: f.opt_nums("q_min").unwrap_or_else(|| vec![f64::NEG_INFINITY; dof]),
                q_max: f.opt_nums("q_max").unwrap_or_else(|| vec![f64::INFINITY; dof]),
                v_max: vec![f.num("v_max"); dof],
                prismatic: vec![false; dof],
                span: p.robot.span,
            }
        }
    }
}

/// The start configuration: the scene's on the gantry, the robot's on a generic robot.
pub fn start(p: &Program, m: &Missing) -> Vec<f64> {
    if p.robot.model == "gantry" {
        let scene = p.section("scene");
        m.of("scene", &scene.fields, scene.span).nums("start")
    } else {
        m.of("robot", &p.robot.fields, p.robot.span).nums("start")
    }
}

pub fn world(p: &Program, m: &Missing) -> Option<WorldPlan> {
    if p.robot.model != "gantry" {
        return None;
    }
    let camera = p.section("camera");
    let c = m.of("camera", &camera.fields, camera.span);
    let scene = p.section("scene");
    let s = m.of("scene", &scene.fields, scene.span);
    let target = s.bound("target").map(|b| target(b, m)).unwrap_or_default();
    let desired = s.bound("desired").map(|b| pose(b, m)).unwrap_or_default();
    Some(WorldPlan {
        intrinsics: [c.num("px"), c.num("py"), c.num("u0"), c.num("v0")],
        image: [c.num("width"), c.num("height")],
        target,
        desired,
        span: scene.span,
    })
}

/// The target's dots in the base frame.
fn target(b: &Bound, m: &Missing) -> Vec<[f64; 3]> {
    let a = m.of(b.name, &b.args, Default::default());
    let center = a.xyz("center");
    let offsets: Vec<[f64; 2]> = if b.name == "rectangle" {
        let (w, h) = (a.num("width") / 2.0, a.num("height") / 2.0);
        vec![[-w, -h], [w, -h], [w, h], [-w, h]]
    } else {
        a.rows("points").iter().map(|r| [r.first().copied().unwrap_or(0.0), r.get(1).copied().unwrap_or(0.0)]).collect()
    };
    offsets.iter().map(|o| [center[0] + o[0], center[1] + o[1], center[2]]).collect()
}

/// `camera_pose(x, y, z, rx, ry, rz)`: translation and x-y-z angles in the target frame.
pub fn pose(b: &Bound, m: &Missing) -> [f64; 6] {
    let a = m.of(b.name, &b.args, Default::default());
    ["x", "y", "z", "rx", "ry", "rz"].map(|k| a.num(k))
}

pub fn object(o: &Declared, m: &Missing) -> ObjectPlan {
    let a = m.of(&o.name, &o.args, o.span);
    let (shape, center) = match o.kind.name {
        "ball" => (ShapePlan::Ball { radius: a.num("radius") }, a.xyz("center")),
        "cuboid" => (ShapePlan::Cuboid { half: a.xyz("half") }, a.xyz("center")),
        _ => {
            let (pa, pb) = (a.xyz("a"), a.xyz("b"));
            let c = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0, (pa[2] + pb[2]) / 2.0];
            let rel = |q: [f64; 3]| [q[0] - c[0], q[1] - c[1], q[2] - c[2]];
            (ShapePlan::Capsule { a: rel(pa), b: rel(pb), radius: a.num("radius") }, c)
        }
    };
    ObjectPlan { name: o.name.clone(), shape, center, span: o.span }
}
