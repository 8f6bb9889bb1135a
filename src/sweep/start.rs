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
    let mut q = DVector::from_column_slice(&plan.start);
    let s = v.sense(&q).map_err(|e| e.message)?;
    let [x, y, z, rx, ry, rz] = offset;
    let goal = s.f_m_c * crate::sim::gantry::isometry_xyz([x, y, z], [rx, ry, rz]);
    for _ in 0..200 {
        let s = v.sense(&q).map_err(|e| e.message)?;
        let (e, j) = v.pose_error(&s, &goal);
        if e.norm() < 1e-10 {
            return Ok(q.iter().copied().collect());
        }
        q -= pinv(&j, plan.solver) * e; //                                 (k)
    }
    Err("the moved camera pose cannot be reached".into())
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
    let goal = v.desired.f_m_c;
    let mut q = DVector::from_column_slice(&plan.start);
    for _ in 0..200 {
        let Ok(s) = v.sense(&q) else { return Ok(()) };
        let (e, j) = v.pose_error(&s, &goal);
        if e.norm() < 1e-10 {
            let scene = crate::runtime::model::scene(&plan.objects);
            return v.hard_check(&s, &scene).map_err(|e| format!("at the desired view: {}", e.message));
        }
        q -= pinv(&j, plan.solver) * e; //                                 (k)
    }
    Ok(())
}

/// A start is in the domain of a visual servo only if every dot is in the image, seen,
/// and the camera touches nothing.
pub fn in_view(plan: &Plan) -> Result<(), String> {
    let model = Model::new(plan).map_err(|f| f.message)?;
    let Some(v) = &model.vision else { return Ok(()) };
    let scene = crate::runtime::model::scene(&plan.objects);
    let s = v.sense(&DVector::from_column_slice(&plan.start)).map_err(|e| format!("at the start: {}", e.message))?;
    v.hard_check(&s, &scene).map_err(|e| format!("at the start: {}", e.message))
}
