//! The robot, the camera and scene of the gantry world, and the scene objects.

use super::plan::*;
use crate::check::lower::{Lower, Missing};
use crate::check::program::{Declared, Program};
use crate::check::value::{Fields, Val, ValKind};
use crate::robot::{Chain, JointMotion};
use crate::vocab::{RobotKind, Section};

pub fn robot(p: &Program, m: &Missing) -> RobotPlan {
    let f = m.of("robot", &p.robot.fields, p.robot.span, p);
    match p.robot.model {
        RobotKind::Gantry => {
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
        RobotKind::Urdf => {
            let Some(chain) = p.robot.chain.clone() else {
                f.missing("the URDF chain");
                return RobotPlan {
                    model: RobotModel::Generic,
                    q_min: vec![],
                    q_max: vec![],
                    v_max: vec![],
                    prismatic: vec![],
                    span: p.robot.span,
                };
            };
            let camera = mount(p, &chain, m);
            RobotPlan {
                q_min: chain.joints.iter().map(|j| j.lower).collect(),
                q_max: chain.joints.iter().map(|j| j.upper).collect(),
                v_max: chain.joints.iter().map(|j| j.velocity).collect(),
                prismatic: chain.joints.iter().map(|j| j.motion == JointMotion::Prismatic).collect(),
                model: RobotModel::Urdf { chain, camera },
                span: p.robot.span,
            }
        }
        RobotKind::Generic => {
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

/// The camera of a URDF robot that looks at a scene: on the link `camera.on` (default: the
/// tip), at `camera.pose` in that link's frame (default: the link's frame).
fn mount(p: &Program, chain: &Chain, m: &Missing) -> Option<Mount> {
    if !p.section(Section::Scene).fields.contains_key("target") {
        return None;
    }
    let camera = p.section(Section::Camera);
    let c = m.of("camera", &camera.fields, camera.span, p);
    let link = match camera.fields.get("on") {
        Some(Val { kind: ValKind::Str(name), .. }) => chain.link(name).unwrap_or_else(|| {
            c.missing("a link of the chain (the checker names them)");
            0
        }),
        _ => chain.links.len() - 1,
    };
    let pose = match c.opt_bound("pose").map(|b| (b.builtin.lower, c.nested(b))) {
        Some((Lower::Camera(pose), r)) => pose(&r),
        _ => [0.0; 6],
    };
    Some(Mount { link, pose })
}

/// The start configuration: the scene's on the gantry (and on a URDF robot, zeros when the
/// scene gives none), the robot's on a generic robot.
pub fn start(p: &Program, m: &Missing) -> Vec<f64> {
    match p.robot.model {
        RobotKind::Urdf => {
            let scene = p.section(Section::Scene);
            scene.fields.nums("start").unwrap_or_else(|| vec![0.0; p.dof()])
        }
        RobotKind::Gantry => {
            let scene = p.section(Section::Scene);
            m.of("scene", &scene.fields, scene.span, p).nums("start")
        }
        RobotKind::Generic => m.of("robot", &p.robot.fields, p.robot.span, p).nums("start"),
    }
}

pub fn world(p: &Program, m: &Missing) -> Option<WorldPlan> {
    let urdf_scene = p.robot.model == RobotKind::Urdf && p.section(Section::Scene).fields.contains_key("target");
    if p.robot.model != RobotKind::Gantry && !urdf_scene {
        return None;
    }
    let camera = p.section(Section::Camera);
    let c = m.of("camera", &camera.fields, camera.span, p);
    let scene = p.section(Section::Scene);
    let s = m.of("scene", &scene.fields, scene.span, p);
    // The target and the desired view lower themselves, by their rows.
    let target = match s.bound("target").map(|b| (b.builtin.lower, s.nested(b))) {
        Some((Lower::Target(dots), r)) => dots(&r),
        _ => vec![],
    };
    let desired = match s.bound("desired").map(|b| (b.builtin.lower, s.nested(b))) {
        Some((Lower::Camera(pose), r)) => pose(&r),
        _ => [0.0; 6],
    };
    Some(WorldPlan {
        intrinsics: [c.num("px"), c.num("py"), c.num("u0"), c.num("v0")],
        image: [c.num("width"), c.num("height")],
        target,
        desired,
        span: scene.span,
    })
}

pub fn object(p: &Program, o: &Declared, m: &Missing) -> ObjectPlan {
    let r = m.of(&o.name, &o.args, o.span, p);
    let shape = match o.kind.lower {
        Lower::Shape(lower) => lower(&r),
        _ => {
            r.missing("an object shape");
            Shape { shape: ShapePlan::Ball { radius: 0.0 }, center: [0.0; 3] }
        }
    };
    ObjectPlan { name: o.name.clone(), shape: shape.shape, center: shape.center, span: o.span }
}
