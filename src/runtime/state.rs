//! The state of a run between two iterations: joint positions, the iteration, the stack,
//! the parameters the scenario or a user may change, and the transition of layer 1.

use super::law::Transition;
use super::stack::{Clock, Stack};
use crate::compile::Plan;
use nalgebra::DVector;

#[derive(Clone, Debug)]
pub struct State {
    pub q: DVector<f64>, //                                                   (k)
    pub it: usize,
    pub dt: f64,
    pub stack: Stack,
    /// Per task: gain λ and tolerance (the scenario's `set` changes them).
    pub gains: Vec<f64>,
    pub tols: Vec<f64>,
    /// Per constraint: weight γ and threshold V_max.
    pub weights: Vec<f64>,
    pub thresholds: Vec<f64>,
    pub transition: Transition,
    /// The velocity applied during the last period (the transition starts from it).   (k)
    pub last_qd: DVector<f64>,
    /// The image orientation α at the last iteration: α is tracked from it, so that it
    /// never jumps by π (see `sim::moments::orientation`).
    pub alpha: Option<f64>,
}

impl State {
    /// The state at iteration 0, from `start` (the plan's start when `None`).
    pub fn new(plan: &Plan, start: &[f64]) -> State {
        let k = plan.robot.dof();
        let stack = Stack::new(
            plan.tasks.iter().map(|t| t.name.clone()).collect(),
            plan.constraints.iter().map(|c| c.name.clone()).collect(),
            plan.protected.clone(),
            &plan.stack,
        );
        State {
            q: DVector::from_iterator(k, (0..k).map(|i| start.get(i).copied().unwrap_or(0.0))),
            it: 0,
            dt: plan.run.dt,
            stack,
            gains: plan.tasks.iter().map(|t| t.gain).collect(),
            tols: plan.tasks.iter().map(|t| t.tol).collect(),
            weights: plan.constraints.iter().map(|c| c.weight).collect(),
            thresholds: plan.constraints.iter().map(|c| c.threshold).collect(),
            transition: Transition::new(plan.transition, k),
            last_qd: DVector::zeros(k),
            alpha: None,
        }
    }

    /// Time at the start of the current iteration.
    pub fn t(&self) -> f64 {
        self.it as f64 * self.dt
    }

    pub fn clock(&self) -> Clock {
        Clock { it: self.it, t: self.t() }
    }
}
