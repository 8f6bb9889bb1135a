//! The runner without the simulation: the caller measures the robot (joint positions, and
//! for image subtasks the dots) and applies the command. The built-in simulation is one
//! provider of that state ([`Runner::step`]); a user's simulator, a robot's driver or a
//! ROS 2 node is another ([`Runner::step_measured`]). The layers decide as usual.

use super::Runner;
use crate::runtime::outcome::{Step, StepStatus};
use nalgebra::{DVector, Vector2};

/// The state of the robot as the caller measured it at the start of a period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measured {
    /// Joint positions (rad, or m for a prismatic joint), one per joint.
    pub q: Vec<f64>,
    /// The dots in normalised image coordinates (x = X/Z, y = Y/Z in the camera frame), in
    /// the target's order; `None`: the model's projection at `q`.
    pub dots: Option<Vec<[f64; 2]>>,
}

/// A measurement the runner cannot use: the caller's mistake, not the run's.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeasureError {
    #[error("{got} joint positions measured for a robot of {dof} joints")]
    Joints { got: usize, dof: usize },
    #[error("joint {joint} is measured as {value}: a measurement must be finite")]
    NonFinite { joint: usize, value: f64 },
    #[error("dots measured for a robot without a camera")]
    NoCamera,
    #[error("{got} dots measured for a target of {dots}")]
    Dots { got: usize, dots: usize },
    #[error("dot {dot} is measured at ({x}, {y}): a measurement must be finite")]
    NonFiniteDot { dot: usize, x: f64, y: f64 },
}

/// What one measured period gives back: the step (its events, whether the run goes on)
/// and the joint velocity to apply until the next measurement (zero once the run ended).
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    pub step: Step,
    pub qd: Vec<f64>,
}

impl Runner {
    /// One control period from the caller's measurement: the ground truth (limits, the
    /// image's bounds, hidden dots, contact) is checked at the measured state, the layers
    /// decide, and the command is returned instead of integrated. A run that has ended
    /// returns its outcome again and a zero command.
    pub fn step_measured(&mut self, m: &Measured) -> Result<Command, MeasureError> {
        let dots = self.measured_dots(m)?;
        let k = self.plan.robot.dof();
        if self.done.is_none() {
            let q = DVector::from_column_slice(&m.q);
            if self.state.it == 0 {
                self.stats.start_q = m.q.clone();
            }
            self.cache = None;
            let last = self.state.last_qd.clone();
            if let Err(f) = self.advance(q, &last, dots.as_deref()) {
                // The robot is where it was measured, not at the limit the check clamps to.
                self.state.q = DVector::from_column_slice(&m.q);
                let ev = std::mem::take(&mut self.pending);
                let step = self.fail(f, ev);
                return Ok(Command { step, qd: vec![0.0; k] });
            }
        }
        let step = self.period(false);
        let qd = match step.status {
            StepStatus::Running => self.state.last_qd.iter().copied().collect(),
            StepStatus::Done(_) => vec![0.0; k],
        };
        Ok(Command { step, qd })
    }

    /// The measured dots, checked against the robot and the target.
    fn measured_dots(&self, m: &Measured) -> Result<Option<Vec<Vector2<f64>>>, MeasureError> {
        let dof = self.plan.robot.dof();
        if m.q.len() != dof {
            return Err(MeasureError::Joints { got: m.q.len(), dof });
        }
        if let Some((j, &value)) = m.q.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(MeasureError::NonFinite { joint: j + 1, value });
        }
        let Some(dots) = &m.dots else { return Ok(None) };
        let vision = self.model.vision.as_ref().ok_or(MeasureError::NoCamera)?;
        if dots.len() != vision.target.len() {
            return Err(MeasureError::Dots { got: dots.len(), dots: vision.target.len() });
        }
        if let Some((i, d)) = dots.iter().enumerate().find(|(_, d)| !d.iter().all(|x| x.is_finite())) {
            return Err(MeasureError::NonFiniteDot { dot: i + 1, x: d[0], y: d[1] });
        }
        Ok(Some(dots.iter().map(|d| Vector2::new(d[0], d[1])).collect()))
    }
}
