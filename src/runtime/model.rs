//! The robot and world the runtime drives: task errors and Jacobians, constraint costs,
//! hard limits. Joint-space kinds are computed here; vision comes from `sim`.

use super::constraints::{ConstraintEval, joint_limit_cost, joint_limits};
use super::fault::{Failure, Fault};
use crate::compile::{
    ConstraintKind, ConstraintPlan, FrameGoal, ObjectPlan, Plan, RobotModel, ShapePlan, TaskKind, TaskPlan,
};
use crate::sim::arm::Arm;
use crate::sim::camera::Intrinsics;
use crate::sim::fov::fov_cost;
use crate::sim::gantry::Gantry;
use crate::sim::geometry::{Shape, Solid, solid_closest, solid_touches};
use crate::sim::scene::Scene;
use crate::sim::scene::SceneObject;
use crate::sim::world::{Feature, Sensed, SimError, SimFault, Vision, obstacle_cost, occlusion_cost};
use nalgebra::{DMatrix, DVector, Isometry3, Point3};

/// A task evaluated at one configuration.
#[derive(Clone, Debug)]
pub struct TaskEval {
    pub e: DVector<f64>, //                                                  (m)
    pub j: DMatrix<f64>, //                                                  (m, k)
}

#[derive(Clone)]
pub struct Model {
    pub q_min: Vec<f64>,
    pub q_max: Vec<f64>,
    pub vision: Option<Vision>,
    /// A URDF robot's chain (its frame tasks).
    pub chain: Option<std::sync::Arc<crate::robot::Chain>>,
    /// The chain's collision shapes: (chain link, shape in the link's frame).
    pub solids: Vec<(usize, Solid, Isometry3<f64>)>,
}

impl From<SimError> for Fault {
    fn from(e: SimError) -> Fault {
        let reason = match e.kind {
            SimFault::BehindCamera => Failure::BehindCamera,
            SimFault::OutOfImage | SimFault::Hidden => Failure::Occlusion,
            SimFault::Contact => Failure::Collision,
            SimFault::Degenerate => Failure::Degenerate,
            SimFault::Singular => Failure::Singular,
        };
        Fault { left_image: e.kind == SimFault::OutOfImage, ..Fault::new(reason, e.message) }
    }
}

/// Does a failure count as a violation of this constraint (for `expect never violated`)?
/// A dot leaving the image violates an occlusion and a field of view; a hidden one only
/// the occlusion.
pub fn violates(kind: &ConstraintKind, f: &Fault) -> bool {
    matches!(
        (kind, f.reason),
        (ConstraintKind::JointLimits { .. }, Failure::JointLimit)
            | (ConstraintKind::Occlusion { .. }, Failure::Occlusion)
            | (ConstraintKind::Obstacle { .. }, Failure::Collision)
    ) || matches!(kind, ConstraintKind::FieldOfView { .. }) && f.left_image
}

pub fn scene(objects: &[ObjectPlan]) -> Scene {
    Scene::new(
        objects
            .iter()
            .map(|o| {
                let shape = match &o.shape {
                    ShapePlan::Ball { radius } => Shape::Ball { radius: *radius },
                    ShapePlan::Cuboid { half } => Shape::Cuboid { half: *half },
                    ShapePlan::Capsule { a, b, radius } => Shape::Capsule { a: *a, b: *b, radius: *radius },
                };
                (o.name.clone(), shape, o.center)
            })
            .collect(),
    )
}

/// The collision shapes of a chain's links that the simulation checks (meshes are not
/// loaded: the checker warns of them).
fn solids(c: &crate::robot::Chain) -> Vec<(usize, Solid, Isometry3<f64>)> {
    use crate::robot::Geometry;
    let mut out = vec![];
    for (l, link) in c.links.iter().enumerate() {
        for col in &link.collisions {
            let solid = match &col.geometry {
                Geometry::Box { size } => Solid::Cuboid { half: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0] },
                Geometry::Cylinder { radius, length } => Solid::Cylinder { radius: *radius, half_length: length / 2.0 },
                Geometry::Capsule { radius, length } => Solid::Capsule { radius: *radius, half_length: length / 2.0 },
                Geometry::Sphere { radius } => Solid::Ball { radius: *radius },
                Geometry::Mesh { .. } => continue,
            };
            out.push((l, solid, col.origin));
        }
    }
    out
}

impl Model {
    /// Obstacle (47), (48) between a link's collision shapes and an object: Φ = (n, 0, 0) in
    /// the frame F0 = (n0, t0, z0) at the object's closest point, `∂Φ/∂q = F0ᵀ Jp` with the
    /// velocity of the link's closest point `Jp = Jv − [p − o]× Jω`.                   (3, k)
    fn link_obstacle(
        &self,
        l: usize,
        obj: &SceneObject,
        [n_bar, k1, k2]: [f64; 3],
        q: &DVector<f64>,
    ) -> Result<ConstraintEval, Fault> {
        let Some(c) = &self.chain else {
            return Err(Fault::new(Failure::Numeric, "a link obstacle needs a robot read from its URDF"));
        };
        let qs = q.as_slice();
        let frame = c.frame(qs, l);
        let mut best: Option<(Point3<f64>, Point3<f64>)> = None;
        for (_, solid, origin) in self.solids.iter().filter(|(k, ..)| *k == l) {
            let at = frame * origin;
            if solid_touches(solid, &at, &obj.shape, &obj.center) {
                return Err(Fault::new(
                    Failure::Collision,
                    format!("link `{}` touches `{}`", c.links[l].name, obj.name),
                ));
            }
            if let Some((a, b)) = solid_closest(solid, &at, &obj.shape, &obj.center, 1e3) {
                if best.is_none_or(|(x, y)| (a - b).norm() < (x - y).norm()) {
                    best = Some((a, b));
                }
            }
        }
        let Some((p, p0)) = best else {
            return Err(Fault::new(Failure::Numeric, format!("link `{}` has no collision shape", c.links[l].name)));
        };
        let gap = p - p0;
        let n = gap.norm();
        if n < 1e-9 {
            return Err(Fault::new(Failure::Collision, format!("link `{}` touches `{}`", c.links[l].name, obj.name)));
        }
        let n0 = gap / n;
        let (t0, z0) = crate::sim::world::obstacle_frame(&n0, &nalgebra::Vector3::zeros());
        let j = c.link_jacobian(qs, l); //                                                  (6, k)
        let r = p.coords - frame.translation.vector;
        let jp = j.rows(0, 3) - crate::math::skew(&r) * j.rows(3, 3); //                     (3, k)
        let f0 = nalgebra::Matrix3::from_rows(&[n0.transpose(), t0.transpose(), z0.transpose()]);
        let dphi = DMatrix::from_fn(3, 3, |i, k| f0[(i, k)]) * jp; //                        (3, k)
        Ok(crate::sim::world::obstacle_eval(n, dphi, n_bar, k1, k2))
    }

    /// Ground truth after a step: no link of the chain touches a scene object.
    pub fn links_clear(&self, q: &DVector<f64>, scene: &Scene) -> Result<(), (usize, Fault)> {
        let Some(c) = &self.chain else { return Ok(()) };
        if self.solids.is_empty() || scene.objects.is_empty() {
            return Ok(());
        }
        let frames = c.frames(q.as_slice());
        for (l, solid, origin) in &self.solids {
            let at = frames[*l] * origin;
            for (i, o) in scene.objects.iter().enumerate() {
                if solid_touches(solid, &at, &o.shape, &o.center) {
                    let msg = format!("link `{}` touches `{}`", c.links[*l].name, o.name);
                    return Err((i, Fault::new(Failure::Collision, msg)));
                }
            }
        }
        Ok(())
    }

    pub fn new(plan: &Plan) -> Result<Model, Fault> {
        let vision = match (&plan.robot.model, &plan.world) {
            (RobotModel::Gantry { coupling, wrist_offset, emc_t, emc_r }, Some(w)) => {
                let [px, py, u0, v0] = w.intrinsics;
                let camera = Intrinsics { px, py, u0, v0, width: w.image[0], height: w.image[1] };
                let target = w.target.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
                let arm = Arm::Gantry(Gantry::new(*coupling, *wrist_offset, *emc_t, *emc_r));
                Some(Vision::new(arm, camera, target, w.desired).map_err(|e| Fault::from(e).at(w.span))?)
            }
            (RobotModel::Urdf { chain, camera: Some(mount) }, Some(w)) => {
                let [px, py, u0, v0] = w.intrinsics;
                let camera = Intrinsics { px, py, u0, v0, width: w.image[0], height: w.image[1] };
                let target = w.target.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
                let p = mount.pose;
                let l_m_c = crate::sim::gantry::isometry_xyz([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
                let arm = Arm::Chain { chain: chain.clone(), link: mount.link, l_m_c };
                Some(Vision::new(arm, camera, target, w.desired).map_err(|e| Fault::from(e).at(w.span))?)
            }
            _ => None,
        };
        let chain = match &plan.robot.model {
            RobotModel::Urdf { chain, .. } => Some(chain.clone()),
            _ => None,
        };
        let solids = chain.as_deref().map(solids).unwrap_or_default();
        Ok(Model { q_min: plan.robot.q_min.clone(), q_max: plan.robot.q_max.clone(), vision, chain, solids })
    }

    pub fn dof(&self) -> usize {
        self.q_min.len()
    }

    /// The image and Jacobians at `q` (None on a robot without a camera).
    pub fn sense(&self, q: &DVector<f64>) -> Result<Option<Sensed>, Fault> {
        match &self.vision {
            Some(v) => Ok(Some(v.sense(q)?)),
            None => Ok(None),
        }
    }

    /// Error and Jacobian of one task.
    pub fn task(
        &self,
        t: &TaskPlan,
        q: &DVector<f64>,
        sensed: Option<&Sensed>,
        scene: &Scene,
    ) -> Result<TaskEval, Fault> {
        let k = q.len();
        let feature = match &t.kind {
            TaskKind::Linear { a, b } => {
                let a = DMatrix::from_fn(a.len(), k, |r, c| a[r].get(c).copied().unwrap_or(0.0));
                let e = &a * q - DVector::from_column_slice(b);
                return Ok(TaskEval { e, j: a });
            }
            TaskKind::Joint { j, target } => {
                return Ok(TaskEval {
                    e: DVector::from_element(1, q[*j] - target),
                    j: DMatrix::from_fn(1, k, |_, c| if c == *j { 1.0 } else { 0.0 }),
                });
            }
            TaskKind::Posture { q: star } => {
                return Ok(TaskEval { e: q - DVector::from_column_slice(star), j: DMatrix::identity(k, k) });
            }
            TaskKind::Frame { link, goal } => return self.frame(t, *link, goal, q),
            TaskKind::Centroid => Feature::Centroid,
            TaskKind::Area => Feature::Area,
            TaskKind::Orientation => Feature::Orientation,
            TaskKind::Moments3 => Feature::Moments3,
            TaskKind::Point(i) => Feature::Point(*i),
            TaskKind::Pose => Feature::Pose,
            TaskKind::Distance { object, target } => {
                let (Some(s), Some(v), Some(o)) = (sensed, &self.vision, scene.objects.get(*object)) else {
                    return Err(Fault::new(
                        Failure::Numeric,
                        format!("task `{}` needs a camera and its object", t.name),
                    ));
                };
                let (e, j) = v.distance(&o.center, *target, s).map_err(Fault::from)?;
                return Ok(TaskEval { e, j });
            }
        };
        match (sensed, &self.vision) {
            (Some(s), Some(v)) => {
                let (e, j) = v
                    .feature(feature, s)
                    .map_err(|e| Fault::from(SimError { message: format!("{}: {}", t.name, e.message), ..e }))?;
                Ok(TaskEval { e, j })
            }
            _ => Err(Fault::new(Failure::Numeric, format!("task `{}` needs a camera", t.name))),
        }
    }

    /// A frame task on a link of the chain.
    fn frame(&self, t: &TaskPlan, link: usize, goal: &FrameGoal, q: &DVector<f64>) -> Result<TaskEval, Fault> {
        use crate::robot::tasks;
        let Some(c) = &self.chain else {
            return Err(Fault::new(Failure::Numeric, format!("task `{}` needs a robot read from its URDF", t.name)));
        };
        let qs = q.as_slice();
        let angles = |a: &[f64; 3]| crate::sim::gantry::isometry_xyz([0.0; 3], *a).rotation.to_rotation_matrix();
        let (e, j) = match goal {
            FrameGoal::Position(p) => tasks::position(c, link, qs, *p),
            FrameGoal::Orientation(a) => tasks::orientation(c, link, qs, &angles(a)),
            FrameGoal::Pose(p, a) => tasks::pose(c, link, qs, *p, &angles(a)),
            FrameGoal::LookAt(p) => tasks::look_at(c, link, qs, *p).ok_or_else(|| {
                Fault::new(Failure::Degenerate, format!("task `{}`: the point is at the link's origin", t.name))
            })?,
        };
        Ok(TaskEval { e, j })
    }

    /// A constraint at `q`.
    pub fn constraint(
        &self,
        c: &ConstraintPlan,
        q: &DVector<f64>,
        sensed: Option<&Sensed>,
        scene: &Scene,
    ) -> Result<ConstraintEval, Fault> {
        match (&c.kind, sensed, &self.vision) {
            (ConstraintKind::JointLimits { rho }, ..) => Ok(joint_limits(q, &self.q_min, &self.q_max, *rho)),
            (ConstraintKind::Occlusion { object, beta }, Some(s), Some(v)) => {
                Ok(v.occlusion(&scene.objects[*object], *beta, s))
            }
            (ConstraintKind::Obstacle { object, n_bar, k1, k2, link: Some(l) }, ..) => {
                self.link_obstacle(*l, &scene.objects[*object], [*n_bar, *k1, *k2], q)
            }
            (ConstraintKind::Obstacle { object, n_bar, k1, k2, link: None }, Some(s), Some(v)) => {
                Ok(v.obstacle(&scene.objects[*object], *n_bar, *k1, *k2, s, &scene.camera_velocity)?)
            }
            (ConstraintKind::FieldOfView { margin }, Some(s), Some(v)) => Ok(v.field_of_view(*margin, s)),
            _ => Err(Fault::new(Failure::Numeric, format!("constraint `{}` needs a camera", c.name))),
        }
    }

    /// A constraint at any `q`, sensing the image there when it needs one (the removal
    /// criteria at the predicted configuration).
    pub fn constraint_at(&self, c: &ConstraintPlan, q: &DVector<f64>, scene: &Scene) -> Result<ConstraintEval, Fault> {
        let sensed = match c.kind {
            ConstraintKind::JointLimits { .. } => None,
            _ => self.sense(q)?,
        };
        self.constraint(c, q, sensed.as_ref(), scene)
    }

    /// `V` by the full model at `q` (layer 2's prediction, push-back's `full` option).
    pub fn cost(&self, c: &ConstraintPlan, q: &DVector<f64>, scene: &Scene) -> Result<f64, Fault> {
        match &c.kind {
            ConstraintKind::JointLimits { rho } => Ok(joint_limit_cost(q, &self.q_min, &self.q_max, *rho, None)),
            _ => self.costs(std::slice::from_ref(c), q, scene).pop().unwrap_or(Ok(f64::INFINITY)),
        }
    }

    /// `V` of every constraint at `q`, projecting the image once for all the visual ones.
    pub fn costs(&self, cs: &[ConstraintPlan], q: &DVector<f64>, scene: &Scene) -> Vec<Result<f64, Fault>> {
        let needs_image = cs.iter().any(|c| !matches!(c.kind, ConstraintKind::JointLimits { .. }));
        let sensed = if needs_image { Some(self.sense(q)) } else { None };
        cs.iter()
            .map(|c| match (&c.kind, &sensed) {
                (ConstraintKind::JointLimits { rho }, _) => {
                    Ok(joint_limit_cost(q, &self.q_min, &self.q_max, *rho, None))
                }
                (_, Some(Ok(s))) => Ok(self.constraint(c, q, s.as_ref(), scene)?.v),
                (_, Some(Err(f))) => Err(f.clone()),
                (_, None) => Err(Fault::new(Failure::Numeric, "no image")),
            })
            .collect()
    }

    /// `V` from the constraint's own coordinates Φ (for the linear prediction of (32)).
    pub fn cost_of_phi(&self, c: &ConstraintPlan, phi: &DVector<f64>) -> f64 {
        match &c.kind {
            ConstraintKind::JointLimits { rho } => joint_limit_cost(phi, &self.q_min, &self.q_max, *rho, None),
            ConstraintKind::Occlusion { beta, .. } => occlusion_cost(phi, *beta),
            ConstraintKind::Obstacle { n_bar, k1, k2, .. } => obstacle_cost(phi, *n_bar, *k1, *k2),
            ConstraintKind::FieldOfView { margin } => {
                self.vision.as_ref().map_or(f64::INFINITY, |v| fov_cost(phi, &v.camera, *margin, None))
            }
        }
    }

    /// The joint that would cross a limit, if any: (joint, limit value, upper?).
    pub fn crossed_limit(&self, q: &DVector<f64>) -> Option<(usize, f64, bool)> {
        (0..q.len()).find_map(|i| {
            if q[i] > self.q_max[i] {
                Some((i, self.q_max[i], true))
            } else if q[i] < self.q_min[i] {
                Some((i, self.q_min[i], false))
            } else {
                None
            }
        })
    }
}
