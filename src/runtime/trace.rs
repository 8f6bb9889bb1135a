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
}

/// Where the rows of a run go: a file writer (`report::trace`), memory, anything.
pub trait TraceSink {
    /// Receives one row; an error stops the trace (the run goes on and reports it).
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()>;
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
