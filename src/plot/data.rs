//! A trace as the figures read it: the header line, one row per iteration, the outcome line
//! (the JSON Lines schema of the README), parsed into the plot module's own types.

use super::thin::Thinning;
use crate::vocab::EventKind;
use serde::{Deserialize, Serialize};

/// The schema this module reads (the first line's `schema`).
pub const SCHEMA: u32 = 2;

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Header {
    pub schema: u32,
    pub script: String,
    #[serde(default)]
    pub variant: Option<String>,
    pub robot: String,
    pub dt: f64,
    pub joints: Joints,
    /// Absent without a joint-limit constraint.
    #[serde(default)]
    pub rho: Option<f64>,
    pub tasks: Vec<TaskHead>,
    pub constraints: Vec<ConstraintHead>,
    #[serde(default)]
    pub objects: Vec<String>,
    pub stack: Vec<String>,
    /// Absent on a generic robot.
    #[serde(default)]
    pub camera: Option<CameraHead>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Joints {
    pub q_min: Vec<Option<f64>>,
    pub q_max: Vec<Option<f64>>,
    pub prismatic: Vec<bool>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct TaskHead {
    pub name: String,
    pub rows: usize,
    pub tol: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct ConstraintHead {
    pub name: String,
    pub kind: String,
    pub threshold: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct CameraHead {
    pub width: f64,
    pub height: f64,
    pub desired: [f64; 6],
    pub desired_image: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Row {
    pub it: usize,
    pub t: f64,
    pub q: Vec<f64>,
    pub stack: Vec<String>,
    pub tasks: Vec<TaskRow>,
    pub constraints: Vec<ConstraintRow>,
    #[serde(default)]
    pub events: Vec<Event>,
    pub camera: Option<[f64; 6]>,
    pub image: Option<Vec<[f64; 2]>>,
    pub occluder: Option<Vec<Vec<[f64; 2]>>>,
    pub lookahead: Option<Lookahead>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct TaskRow {
    pub name: String,
    pub norm: f64,
    pub in_stack: bool,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct ConstraintRow {
    pub name: String,
    pub v: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Lookahead {
    pub name: String,
    pub norm: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Event {
    pub it: usize,
    pub t: f64,
    pub kind: EventKind,
    pub task: Option<String>,
    pub by: Option<String>,
    pub why: String,
    #[serde(default)]
    pub criteria: Vec<Criteria>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Criteria {
    pub task: String,
    pub c1: f64,
    pub c2: f64,
    pub protected: bool,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct End {
    pub outcome: String,
    pub reason: Option<String>,
    pub message: Option<String>,
    pub iterations: usize,
    pub t: f64,
}

#[derive(Deserialize)]
pub(crate) struct EndLine {
    pub end: End,
}

/// A whole trace; the rows of a long one thinned to what a figure can show
/// ([`thin`](super::thin)).
#[derive(Clone, Debug)]
pub struct Trace {
    pub header: Header,
    pub rows: Vec<Row>,
    pub end: End,
    /// How many rows the trace had, and the stretch a thinned one was cut into.
    pub thinning: Thinning,
}

/// Why a trace cannot be read; `line` counts from 1.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TraceError {
    #[error("the trace is empty")]
    Empty,
    #[error(
        "line 1 is not a trace header: this trace was written before schema {SCHEMA} (no header line); \
         write it again with `taskseq run FILE --trace PATH.jsonl`"
    )]
    NoHeader,
    #[error("line 1: trace schema {0}, this taskseq reads schema {SCHEMA}")]
    Schema(u32),
    #[error("line {line}: {message}")]
    Line { line: usize, message: String },
    #[error("the trace has no final `end` line (a run cut short?)")]
    NoEnd,
    #[error(
        "the trace is larger than {} (the most `taskseq plot` reads); write a shorter run: \
         `taskseq run FILE --steps N --trace T.jsonl`, or plot the script with `--steps N`",
        bytes(*limit)
    )]
    TooLarge { limit: u64 },
    #[error("line {line} is longer than {} (no trace row is): not a trace written by `taskseq run`", bytes(*limit))]
    LineTooLong { line: usize, limit: u64 },
    #[error("line {line}: {what}; plot a shorter run (`--steps N`)")]
    TooMuch { line: usize, what: String },
    #[error("cannot read the trace: {0}")]
    Io(String),
}

/// A size in bytes as a person reads it: `2 GiB`, `1 MiB`, `4096 bytes`.
fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 && n.is_multiple_of(1 << 30) => format!("{} GiB", n >> 30),
        n if n >= 1 << 20 && n.is_multiple_of(1 << 20) => format!("{} MiB", n >> 20),
        n => format!("{n} bytes"),
    }
}

impl Trace {
    /// The events of every row, in order.
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.rows.iter().flat_map(|r| r.events.iter())
    }

    /// The time at the end of the run (s), never zero.
    pub fn t_end(&self) -> f64 {
        let last = self.rows.last().map_or(0.0, |r| r.t);
        last.max(self.end.t).max(self.header.dt)
    }

    /// The outcome in a few words: `converged at it 627 (t 25.08 s)`.
    pub fn outcome_text(&self) -> String {
        let e = &self.end;
        match (e.outcome.as_str(), &e.reason) {
            ("failed", Some(r)) => format!("failed ({r}) at it {} (t {:.2} s)", e.iterations, e.t),
            (o, _) => format!("{} at it {} (t {:.2} s)", o.replace('_', " "), e.iterations, e.t),
        }
    }
}

/// The largest magnitude a figure's axis can hold; no run writes more.
const LIMIT: f64 = 1e12;

fn ok(xs: impl IntoIterator<Item = f64>) -> bool {
    xs.into_iter().all(|x| x.abs() <= LIMIT)
}

/// Every number of the header a figure scales by is within ±[`LIMIT`], the period and the
/// image size positive; else an error at line 1.
pub(crate) fn header_in_range(h: &Header) -> Result<(), TraceError> {
    let limits = h.joints.q_min.iter().chain(&h.joints.q_max).flatten().copied();
    let header = limits.chain(h.constraints.iter().map(|c| c.threshold)).chain([h.dt]);
    let camera = h
        .camera
        .iter()
        .flat_map(|c| c.desired_image.iter().flatten().chain(&c.desired).chain([&c.width, &c.height]).copied());
    let positive = h.dt > 0.0 && h.camera.as_ref().is_none_or(|c| c.width >= 1.0 && c.height >= 1.0);
    if !positive {
        return Err(TraceError::Line { line: 1, message: "dt and the image size must be > 0".into() });
    }
    if !ok(header.chain(camera)) {
        return Err(TraceError::Line { line: 1, message: format!("a number beyond ±{LIMIT:e}") });
    }
    Ok(())
}

/// Every number of a row a figure scales by is within ±[`LIMIT`]; else an error at `line`.
pub(crate) fn row_in_range(r: &Row, line: usize) -> Result<(), TraceError> {
    let points = r.image.iter().flatten().chain(r.occluder.iter().flatten().flatten()).flatten().copied();
    let all = [r.t]
        .into_iter()
        .chain(r.q.iter().copied())
        .chain(r.tasks.iter().map(|t| t.norm))
        .chain(r.constraints.iter().map(|c| c.v))
        .chain(r.lookahead.iter().map(|l| l.norm))
        .chain(r.camera.iter().flatten().copied())
        .chain(points)
        .chain(r.events.iter().flat_map(|e| e.criteria.iter().flat_map(|c| [c.c1, c.c2])));
    if !ok(all) {
        return Err(TraceError::Line { line, message: format!("a number beyond ±{LIMIT:e}") });
    }
    Ok(())
}
