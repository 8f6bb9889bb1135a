//! How a run is asked for and how it ends: options, outcome, the result of a whole run and
//! of one step.

use super::events::Event;
use super::fault::{Failure, Fault};
use super::trace::TraceRow;
use serde::Serialize;

#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Keep one [`TraceRow`] per iteration in [`RunResult::trace`] (tests, short runs; a
    /// file trace goes through a [`TraceSink`](super::trace::TraceSink) instead).
    pub trace: bool,
    /// Override the script's iteration budget.
    pub max_steps: Option<usize>,
    /// Start from these joint positions instead of the script's (a sweep, a REPL reset).
    pub start: Option<Vec<f64>>,
    /// Override the script's QP check (`--qp-check`).
    pub qp_check: Option<crate::compile::QpMode>,
    /// Override the script's resolution (`--resolution`).
    pub resolution: Option<crate::compile::Resolution>,
    /// Set from outside (a signal handler) to end the run before its next iteration, as
    /// [`Outcome::Interrupted`].
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// Counts over a run (the summary's `qp` field).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct QpStats {
    pub checked: usize,
    /// Iterations where the stack's command broke a limit the QP could meet.
    pub corrected: usize,
    /// Iterations where nothing met every limit.
    pub infeasible: usize,
    pub unsolved: usize,
    pub max_distance: f64,
}

/// Counts of the hierarchy of QPs over a run (the summary's `hqp` field).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct HqpStats {
    /// Iterations resolved by the hierarchy.
    pub resolved: usize,
    /// Iterations where a level was not solved, and how many level solves that was.
    pub unsolved: usize,
    pub unsolved_levels: usize,
    /// Iterations where the limits could not all hold.
    pub loosened: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    Converged,
    BudgetExhausted,
    /// The stop flag of [`RunOptions::stop`] was set (SIGINT, SIGTERM).
    Interrupted,
    Failed {
        reason: Failure,
        message: String,
        #[serde(skip)]
        span: Option<crate::source::Span>,
    },
}

impl Outcome {
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::BudgetExhausted => "budget_exhausted",
            Outcome::Interrupted => "interrupted",
            Outcome::Failed { .. } => "failed",
        }
    }

    /// The last line of a trace: this outcome after `iterations`, at `t`.
    pub fn trace_end(&self, iterations: usize, t: f64) -> super::trace::TraceEnd {
        let (reason, message) = match self {
            Outcome::Failed { reason, message, .. } => (Some(reason.name()), Some(message.clone())),
            _ => (None, None),
        };
        super::trace::TraceEnd { outcome: self.name(), reason, message, iterations, t }
    }

    /// The failed outcome of a fault at iteration `it`, time `t`: the message names the
    /// culprit and the iteration.
    pub fn failed(f: Fault, it: usize, t: f64) -> Outcome {
        Outcome::Failed { reason: f.reason, message: format!("{} (it {it}, t {t:.2} s)", f.message), span: f.span }
    }
}

#[derive(Clone, Debug)]
pub struct RunResult {
    pub outcome: Outcome,
    pub iterations: usize,
    pub t: f64,
    pub start_q: Vec<f64>,
    pub final_q: Vec<f64>,
    pub final_stack: Vec<usize>,
    pub events: Vec<Event>,
    pub final_error: Vec<f64>,
    pub max_error: Vec<f64>,
    pub max_cost: Vec<f64>,
    /// Per constraint: was its hard condition ever violated (a limit crossed, a dot hidden, contact)?
    pub violated: Vec<bool>,
    /// The rows, when [`RunOptions::trace`] asked to keep them.
    pub trace: Vec<TraceRow>,
    /// Why the trace sink stopped receiving rows, if it did.
    pub trace_error: Option<String>,
    /// What the QP check counted, when it was on.
    pub qp: Option<QpStats>,
    /// What the hierarchy of QPs counted, under the `hqp` resolutions.
    pub hqp: Option<HqpStats>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StepStatus {
    Running,
    Done(Outcome),
}

/// What one step did.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub status: StepStatus,
    /// The events of this iteration (scenario actions, removals, push-backs, look-aheads).
    pub events: Vec<Event>,
}

impl Step {
    pub fn running(&self) -> bool {
        self.status == StepStatus::Running
    }
}
