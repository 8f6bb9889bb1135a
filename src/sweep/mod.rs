//! `taskseq sweep`: the convergence domain, measured. The base script and the chosen
//! variants run on the same samples of what the script's `sweep { … }` varies, in
//! process and in parallel; each sample's result depends on nothing but the sample, so
//! the results are the same byte for byte whatever the number of threads or shards.
//!
//! A sweep streams: each sample is drawn from its index, runs go in chunks, and each
//! chunk's rows go to a [`Sink`] in order (the output folder, the summary's counts), so
//! memory does not grow with the number of samples. A stop flag (SIGINT, SIGTERM) ends
//! the sweep after the runs in flight; a rerun with the rows already written runs only
//! the missing ones.

mod exec;
pub mod manifest;
pub mod map;
pub mod merge;
pub mod output;
mod plan;
pub mod rows;
pub mod sample;
mod sha256;
mod start;
pub mod summary;
#[cfg(test)]
mod tests;

pub use manifest::{Incomplete, Manifest};
pub use plan::{Prepared, prepare, replay};

use crate::diag::Diagnostics;
use crate::session::Session;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The most samples a sweep may draw (`--samples`, a grid's combinations): checked before
/// anything is drawn, by the limit the checker holds a script's `samples:` to.
pub use crate::check::MAX_SAMPLES;

/// What the command line asks of a sweep.
#[derive(Clone, Debug, Default)]
pub struct SweepOptions {
    /// Override the script's number of samples.
    pub samples: Option<usize>,
    /// Variants to run beside the base script (the script's `variants:` when empty).
    pub variants: Vec<String>,
    pub seed: Option<u64>,
    /// `(i, n)`: run the i-th (1-based) of n disjoint parts of the samples.
    pub shard: Option<(usize, usize)>,
    /// `--vary 'NAME: VALUES'` fields over the script's sweep.
    pub vary: Vec<String>,
    /// `--set NAME=VALUE` overrides of `let`s.
    pub sets: Vec<(String, String)>,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
    /// `--qp-check`, `--resolution`: every run of the sweep with them.
    pub qp_check: Option<crate::compile::QpMode>,
    pub resolution: Option<crate::compile::Resolution>,
    /// Set by SIGINT/SIGTERM: no new run starts, the runs in flight finish.
    pub stop: Option<Arc<AtomicBool>>,
}

/// One sample of one variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    pub variant: String,
    pub sample: usize,
    /// The sample's values, one per axis, in SI units.
    pub values: Vec<f64>,
    /// `converged`, `budget_exhausted`, `failed`, or `invalid` (a start the robot cannot take).
    pub outcome: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reason: Option<String>,
    /// Constraints whose hard condition was violated.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub violated: Vec<String>,
    pub iterations: usize,
    /// Converged with nothing violated.
    pub ok: bool,
    /// With `--qp-check`: iterations whose command broke a hard limit the QP could meet.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub qp_corrected: Option<usize>,
    /// How many rungs of the ladder the run climbed (`fallback` events): 0, 1 or 2.
    #[serde(skip_serializing_if = "is_zero", default)]
    pub climbs: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A finished sweep (or shard of one), held in memory: small sweeps and tests.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    pub manifest: Manifest,
    pub rows: Vec<Row>,
}

/// Where the rows of a sweep go, in order, as they finish.
pub trait Sink {
    fn row(&mut self, row: Row) -> Result<(), String>;
}

impl Sink for Vec<Row> {
    fn row(&mut self, row: Row) -> Result<(), String> {
        self.push(row);
        Ok(())
    }
}

/// How far a sweep got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ended {
    /// Rows given to the sink (those of an earlier, interrupted sweep included).
    pub runs: usize,
    /// Runs of the whole sweep (or shard).
    pub of: usize,
}

impl Ended {
    pub fn complete(&self) -> bool {
        self.runs == self.of
    }
}

/// Why a sweep could not start, or stopped.
#[derive(Debug)]
pub enum SweepError {
    /// The script (or a variant) does not check, or declares no sweep.
    Diagnostics(Diagnostics),
    Usage(String),
    /// The rows of an earlier sweep could not be read, or a row could not be written.
    Rows(String),
}

/// Plans the base script and every variant, draws the samples, runs them all, in memory.
pub fn run(session: &mut Session, script: &str, opts: &SweepOptions) -> Result<SweepRun, SweepError> {
    let prepared = prepare(session, script, opts)?;
    let mut rows = vec![];
    let ended = prepared.run(None, opts, &mut rows)?;
    let mut manifest = prepared.manifest.clone();
    if !ended.complete() {
        manifest.incomplete = Some(Incomplete { runs: ended.runs, of: ended.of, reason: "interrupted".into() });
    }
    Ok(SweepRun { manifest, rows })
}
