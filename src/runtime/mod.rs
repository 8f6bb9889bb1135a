//! The stack-of-tasks runtime: layer 1 (law, transition, avoidance), layer 2 (remove),
//! layer 3 (push back), layer 4 (look ahead), driven over a [`crate::compile::Plan`].

pub mod constraints;
pub mod events;
pub mod expect;
pub mod law;
mod lookahead;
pub mod model;
mod remove;
pub mod runner;

pub use events::{Event, EventKind};
pub use runner::{Outcome, RunOptions, RunResult, Runner, StepStatus, TraceRow, run};

/// Why a run failed (the words `expect failed(REASON)` uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    JointLimit,
    Occlusion,
    Collision,
    BehindCamera,
    Degenerate,
    Singular,
    Numeric,
}

impl Failure {
    pub fn name(self) -> &'static str {
        match self {
            Failure::JointLimit => "joint_limit",
            Failure::Occlusion => "occlusion",
            Failure::Collision => "collision",
            Failure::BehindCamera => "behind_camera",
            Failure::Degenerate => "degenerate",
            Failure::Singular => "singular",
            Failure::Numeric => "numeric",
        }
    }
}

/// A fault found while sensing or stepping: the reason and a message naming the culprit.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    pub reason: Failure,
    pub message: String,
    /// The declaration at fault (task, constraint, object), when known.
    pub span: Option<crate::source::Span>,
}

impl Fault {
    pub fn new(reason: Failure, message: impl Into<String>) -> Fault {
        Fault { reason, message: message.into(), span: None }
    }

    pub fn at(mut self, span: crate::source::Span) -> Fault {
        self.span.get_or_insert(span);
        self
    }
}
