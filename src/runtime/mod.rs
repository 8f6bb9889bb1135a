//! The stack-of-tasks runtime: layer 1 (law, transition, avoidance), layer 2 (remove),
//! layer 3 (push back), layer 4 (look ahead), driven over a [`crate::compile::Plan`].
//!
//! Each iteration the runner builds a read-only [`snapshot::View`]; layers 2–4 read it and
//! return [`stack::Decision`]s, which the runner applies through the one [`stack::Stack`].
//! Imports between the files go one way (a file imports only those above it here):
//!
//! ```text
//! fault, finite, law, constraints   (leaves)      events, trace → finite
//! stack → events                  model → constraints, fault
//! state → stack, law              snapshot → model, state, fault
//! layer1 → snapshot, law, fault
//! remove, pushback → snapshot, stack, law          lookahead → pushback
//! actions → state, stack          qp → snapshot          hqp → qp, layer1, outcome
//! outcome → events, fault, trace
//! runner → all of the above       expect → outcome
//! ```

pub mod actions;
pub mod constraints;
pub mod events;
pub mod expect;
pub mod fallback;
pub mod fault;
pub mod finite;
pub mod hqp;
pub mod law;
pub mod layer1;
pub mod lookahead;
pub mod model;
pub mod outcome;
pub mod pushback;
pub mod qp;
pub mod remove;
pub mod runner;
pub mod snapshot;
pub mod stack;
pub mod state;
pub mod trace;

pub use events::{Event, EventKind};
pub use fault::{Failure, Fault};
pub use outcome::{Outcome, RunOptions, RunResult, Step, StepStatus};
pub use runner::{Command, MeasureError, Measured, Runner, run, run_with, with_overrides};
pub use stack::{Origin, Stack, StackError};
pub use trace::{TraceRow, TraceSink};
