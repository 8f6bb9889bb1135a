//! One trace row per iteration, and the sink that receives each row as it is produced, so
//! that memory does not grow with the length of a run.

use super::events::Event;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct TaskRow {
    pub name: String,
    #[serde(serialize_with = "super::finite::list")]
    pub e: Vec<f64>,
    #[serde(serialize_with = "super::finite::num")]
    pub norm: f64,
    pub in_stack: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConstraintRow {
    pub name: String,
    #[serde(serialize_with = "super::finite::num")]
    pub v: f64,
}

/// One line of the trace: the state at the start of an iteration and what was applied.
#[derive(Clone, Debug, Serialize)]
pub struct TraceRow {
    pub it: usize,
    #[serde(serialize_with = "super::finite::num")]
    pub t: f64,
    #[serde(serialize_with = "super::finite::list")]
    pub q: Vec<f64>,
    #[serde(serialize_with = "super::finite::list")]
    pub qd: Vec<f64>,
    pub stack: Vec<String>,
    pub tasks: Vec<TaskRow>,
    pub constraints: Vec<ConstraintRow>,
    pub events: Vec<Event>,
    /// The QP check of this iteration's command, when the check is on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qp: Option<QpTrace>,
    /// What the hierarchy of QPs did, under the `hqp` resolutions.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hqp: Option<HqpTrace>,
    /// Camera pose in the target frame `[x, y, z, rx, ry, rz]` (gantry only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<[f64; 6]>,
    /// The dots in the image, `[[u, v], …]` px (gantry only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image: Option<Vec<[f64; 2]>>,
    /// Per scene object, its outline in the image, `[[u, v], …]` px (gantry only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub occluder: Option<Vec<Vec<[f64; 2]>>>,
    /// The look-ahead task, while one is active.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<LookaheadRow>,
}

/// The look-ahead task of a trace row: its name and error norm.
#[derive(Clone, Debug, Serialize)]
pub struct LookaheadRow {
    pub name: String,
    pub norm: f64,
}

/// How the run ended, for the last line of a trace.
#[derive(Clone, Debug, Serialize)]
pub struct TraceEnd {
    pub outcome: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    pub iterations: usize,
    pub t: f64,
}

/// What the check found this iteration (the trace row's optional `qp` field).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QpTrace {
    /// `satisfied`, `corrected`, `infeasible` or `unsolved`.
    pub verdict: &'static str,
    pub feasible: bool,
    /// `‖qd_qp − qd_sot‖`.
    pub distance: f64,
    /// The limits `qd_qp` is on, by name.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub active: Vec<String>,
    /// The limits the stack's command breaks.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub broken: Vec<String>,
    /// When infeasible: the limits that cannot hold together.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub conflict: Vec<String>,
}

/// What the hierarchy of QPs did this iteration (the trace row's optional `hqp` field).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HqpTrace {
    /// Per level, the stack's then the last one: `closed` (the least-squares step met every
    /// limit), `active_set`, `qp` (Clarabel, polished), `no_freedom` or `unsolved`.
    pub steps: Vec<&'static str>,
    /// Whether every limit could hold (else the hierarchy loosened those in `relaxed`).
    pub feasible: bool,
    /// The levels not solved, with the solver's status.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unsolved: Vec<UnsolvedLevel>,
    /// The limits `qd` is on, by name.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub active: Vec<String>,
    /// The limits loosened because they could not all hold.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub relaxed: Vec<String>,
}

/// A level the hierarchy did not solve: 0 the limits, 1… the stack's in order, then the last.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnsolvedLevel {
    pub level: usize,
    /// The level's task (none for the limits and the last level).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// `max_iterations`, `failed`, `infeasible`.
    pub status: &'static str,
}

/// Where the rows of a run go: a file writer (`report::trace`), memory, anything.
pub trait TraceSink {
    /// Receives one row; an error stops the trace (the run goes on and reports it).
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()>;
    /// The run ended so (called once, before [`TraceSink::finish`]).
    fn end(&mut self, _end: &TraceEnd) -> std::io::Result<()> {
        Ok(())
    }
    /// The run is over: flush.
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Keeps every row in memory (tests, figures of short runs).
impl TraceSink for Vec<TraceRow> {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        self.push(row.clone());
        Ok(())
    }
}
