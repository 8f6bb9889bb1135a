//! What one iteration sees, read-only: every task's error and Jacobian (in or out of the
//! stack), every constraint's cost, the image; and the view the layers decide from.

use super::constraints::ConstraintEval;
use super::fault::{Failure, Fault};
use super::model::{Model, TaskEval};
use super::state::State;
use crate::compile::Plan;
use crate::sim::scene::Scene;
use crate::sim::world::Sensed;
use nalgebra::DVector;

/// The world at the current configuration.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The image and its Jacobians (None on a robot without a camera).
    pub sensed: Option<Sensed>,
    pub tasks: Vec<TaskEval>,
    pub constraints: Vec<ConstraintEval>,
}

impl Snapshot {
    /// Senses every task and constraint at `q`, reusing an image already computed there;
    /// the orientation α is tracked from `alpha`, the one of the previous iteration.
    pub fn sense(
        plan: &Plan,
        model: &Model,
        scene: &Scene,
        q: &DVector<f64>,
        cached: Option<Sensed>,
        alpha: Option<f64>,
    ) -> Result<Snapshot, Fault> {
        let mut sensed = match cached {
            Some(s) => Some(s),
            None => model.sense(q).map_err(|f| match &plan.world {
                Some(w) => f.at(w.span),
                None => f,
            })?,
        };
        if let Some(s) = sensed.as_mut() {
            s.alpha_near = alpha;
        }
        let mut tasks = Vec::with_capacity(plan.tasks.len());
        for t in &plan.tasks {
            let e = model.task(t, q, sensed.as_ref(), scene).map_err(|f| f.at(t.span))?;
            // The norm too: a finite error can still overflow when squared.
            if e.e.iter().chain(e.j.iter()).any(|x| !x.is_finite()) || !e.e.norm().is_finite() {
                return Err(Fault::new(
                    Failure::Numeric,
                    format!("task `{}` has an error or Jacobian too large to be finite", t.name),
                )
                .at(t.span));
            }
            tasks.push(e);
        }
        let mut constraints = Vec::with_capacity(plan.constraints.len());
        for c in &plan.constraints {
            let v = model.constraint(c, q, sensed.as_ref(), scene).map_err(|f| f.at(c.span))?;
            // A cost that overflows (a limit near 1e308) would decide layer 2 on infinity.
            let parts = v.phi.iter().chain(v.dphi.iter()).chain(v.grad.iter());
            if !v.v.is_finite() || parts.clone().any(|x| !x.is_finite()) {
                return Err(Fault::new(
                    Failure::Numeric,
                    format!("constraint `{}` has a cost or gradient too large to be finite", c.name),
                )
                .at(c.span));
            }
            constraints.push(v);
        }
        Ok(Snapshot { sensed, tasks, constraints })
    }
}

/// Everything a layer reads to decide; no layer changes anything through it.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub plan: &'a Plan,
    pub model: &'a Model,
    pub scene: &'a Scene,
    /// The scene at the end of layer 2's horizon while an object moves (`remove { scene:
    /// ahead }`): the scenario's moves in progress are known, and (24) takes the worse of
    /// the two scenes.
    pub horizon_scene: Option<&'a Scene>,
    pub state: &'a State,
    pub snap: &'a Snapshot,
}

impl View<'_> {
    pub fn q(&self) -> &DVector<f64> {
        &self.state.q
    }

    pub fn task(&self, i: usize) -> &TaskEval {
        &self.snap.tasks[i]
    }

    /// The scenes a prediction looks at: now, and at the end of the horizon while an
    /// object moves.
    pub fn predicted_scenes(&self) -> impl Iterator<Item = &Scene> {
        std::iter::once(self.scene).chain(self.horizon_scene)
    }

    /// Constraint `c`'s cost at `q`, the worse over [`View::predicted_scenes`].
    pub fn predicted_cost(&self, c: usize, q: &DVector<f64>) -> f64 {
        let c = &self.plan.constraints[c];
        self.predicted_scenes().map(|s| self.model.cost(c, q, s).unwrap_or(f64::INFINITY)).fold(0.0, f64::max)
    }

    pub fn task_name(&self, i: usize) -> &str {
        &self.plan.tasks[i].name
    }
}
