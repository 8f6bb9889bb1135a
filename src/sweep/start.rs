//! A start camera pose moved along its own axes, turned into start joints by servoing the
//! pose from the script's start (the robot's own inverse kinematics, numerically).

use crate::compile::Plan;
use crate::runtime::law::pinv;
use crate::runtime::model::Model;
use nalgebra::DVector;

/// The joints that put the camera at the script's start pose moved by `offset`
/// (x, y, z in metres along the camera's axes; rx, ry, rz in radians about them).
pub fn camera_start(plan: &Plan, offset: [f64; 6]) -> Result<Vec<f64>, String> {
    let model = Model::new(plan).map_err(|f| f.message)?;
    let Some(v) = &model.vision else {
        return Err("a camera offset needs the gantry world".into());
    };
    let q = DVector::from_column_slice(&plan.start);
    let s = v.sense(&q).map_err(|e| e.message)?;
    let [x, y, z, rx, ry, rz] = offset;
    let goal = s.f_m_c * crate::sim::gantry::isometry_xyz([x, y, z], [rx, ry, rz]);
    match reach(v, plan, q, &goal)? {
        Some((q, _)) => Ok(q.iter().copied().collect()),
        None => Err("the moved camera pose cannot be reached".into()),
    }
}

/// Servoes the camera pose from `q` to `goal` by Newton steps on the pose error: the joints
/// there and their image, `None` when it is not reached in 200 steps, or why an image on
/// the way could not be sensed.
fn reach(
    v: &crate::sim::world::Vision,
    plan: &Plan,
    mut q: DVector<f64>,
    goal: &nalgebra::Isometry3<f64>,
) -> Result<Option<(DVector<f64>, crate::sim::world::Sensed)>, String> {
    for _ in 0..200 {
        let s = v.sense(&q).map_err(|e| e.message)?;
        let (e, j) = v.pose_error(&s, goal);
        if e.norm() < 1e-10 {
            return Ok(Some((q, s)));
        }
        q -= pinv(&j, plan.solver) * e; //                                 (k)
    }
    Ok(None)
}

/// The goal of a sample is reachable with nothing violated only if, at the desired camera
/// pose, every dot is in the image and seen and the camera touches nothing — with the
/// objects where the sample puts them. A scene whose objects move (a `scenario` `move`)
/// is not checked: where they are at the end depends on the run. The desired pose is
/// reached by the robot's inverse kinematics from the start; when it cannot be (a limit in
/// the way), nothing is said.
pub fn goal_in_view(plan: &Plan) -> Result<(), String> {
    use crate::compile::ActionPlan;
    if plan.scenario.iter().any(|a| matches!(a.action, ActionPlan::Move { .. })) {
        return Ok(());
    }
    let model = Model::new(plan).map_err(|f| f.message)?;
    let Some(v) = &model.vision else { return Ok(()) };
    let Ok(Some((_, s))) = reach(v, plan, DVector::from_column_slice(&plan.start), &v.desired.f_m_c) else {
        return Ok(());
    };
    let scene = crate::runtime::model::scene(&plan.objects);
    v.hard_check(&s, &scene).map_err(|e| format!("at the desired view: {}", e.message))
}

/// A start is in the domain of a visual servo only if every dot is in the image, seen,
/// and the camera touches nothing.
pub fn in_view(plan: &Plan) -> Result<(), String> {
    let model = Model::new(plan).map_err(|f| f.message)?;
    let scene = crate::runtime::model::scene(&plan.objects);
    // An arm's links clear of every object too.
    let q = DVector::from_column_slice(&plan.start);
    model.links_clear(&q, &scene).map_err(|(_, f)| format!("at the start: {}", f.message))?;
    let Some(v) = &model.vision else { return Ok(()) };
    let s = v.sense(&DVector::from_column_slice(&plan.start)).map_err(|e| format!("at the start: {}", e.message))?;
    v.hard_check(&s, &scene).map_err(|e| format!("at the start: {}", e.message))
}
