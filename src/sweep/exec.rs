//! Running a prepared sweep: chunks of runs in parallel, each chunk's rows handed to the
//! sink in order (the rows of an earlier, interrupted sweep put back in their places), no
//! new run once the stop flag is set.

use super::plan::Prepared;
use super::rows::Rows;
use super::{Ended, Row, Sink, SweepError, SweepOptions};
use crate::runtime::{Outcome, RunOptions};
use crate::session::Session;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Runs started together: enough to keep every core busy, few enough to hold.
const CHUNK: usize = 4096;

impl Prepared {
    /// Runs every run of the sweep (or shard) that `previous` (the rows of an earlier run of
    /// the same sweep) does not hold, and hands every row, old and new, to `sink` in order.
    /// Once `opts.stop` is set no run starts; the rows of the runs in flight are kept.
    pub fn run(
        &self,
        mut previous: Option<&mut Rows>,
        opts: &SweepOptions,
        sink: &mut dyn Sink,
    ) -> Result<Ended, SweepError> {
        let layout = self.manifest.layout();
        let total = layout.runs();
        let stopped = || opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
        let mut next_old = || previous.as_mut().map_or(Ok(None), |p| p.next_row()).map_err(SweepError::Rows);
        let bar = progress(opts.progress, total);
        let has_let = self.varies_a_let();
        let mut old = next_old()?;
        let mut runs = 0;
        let mut start = 0;
        while start < total && !stopped() {
            let end = (start + CHUNK).min(total);
            let mut kept: Vec<(usize, Row)> = vec![];
            while let Some((j, row)) = old.take_if(|(j, _)| *j < end) {
                kept.push((j, row));
                old = next_old()?;
            }
            let done: Vec<usize> = kept.iter().map(|(j, _)| *j).collect();
            let todo: Vec<usize> = (start..end).filter(|j| done.binary_search(j).is_err()).collect();
            bar.inc(kept.len() as u64);
            let fresh: Vec<(usize, Option<Row>)> = todo
                .par_iter()
                .map_init(
                    || has_let.then(|| self.worker()),
                    |own, &j| {
                        if stopped() {
                            return (j, None);
                        }
                        let (v, s) = layout.job(j);
                        let row = self.one(own.as_mut(), v, s);
                        bar.inc(1);
                        (j, Some(row))
                    },
                )
                .collect();
            let fresh = fresh.into_iter().filter_map(|(j, r)| r.map(|r| (j, r)));
            for (_, row) in merge_sorted(kept, fresh.collect()) {
                sink.row(row).map_err(SweepError::Rows)?;
                runs += 1;
            }
            start = end;
        }
        // Stopped: the earlier rows past this point are kept as they were.
        while let Some((_, row)) = old {
            sink.row(row).map_err(SweepError::Rows)?;
            runs += 1;
            old = next_old()?;
        }
        bar.finish_and_clear();
        Ok(Ended { runs, of: total })
    }

    /// Runs sample `s` of variant `v`.
    fn one(&self, own: Option<&mut Session>, v: usize, s: usize) -> Row {
        let values = self.sampler.at(s);
        let mut row = Row {
            variant: self.planned[v].0.clone(),
            sample: s,
            values,
            outcome: "invalid".into(),
            reason: None,
            violated: vec![],
            iterations: 0,
            ok: false,
            qp_corrected: None,
            climbs: 0,
        };
        let plan = match self.apply(own, v, &row.values) {
            Ok(p) => p,
            Err(why) => {
                row.reason = Some(why);
                return row;
            }
        };
        let run = RunOptions { start: Some(plan.start.clone()), ..Default::default() };
        let result = crate::runtime::run_with(plan.clone(), &run, None);
        row.iterations = result.iterations;
        row.qp_corrected = result.qp.as_ref().map(|q| q.corrected);
        row.climbs = result.events.iter().filter(|e| e.kind == crate::vocab::EventKind::Fallback).count();
        row.outcome = result.outcome.name().to_string();
        if let Outcome::Failed { reason, .. } = &result.outcome {
            row.reason = Some(reason.name().to_string());
        }
        row.violated =
            plan.constraints.iter().zip(&result.violated).filter(|(_, v)| **v).map(|(c, _)| c.name.clone()).collect();
        row.ok = result.outcome == Outcome::Converged && row.violated.is_empty();
        row
    }
}

/// Two lists sorted by position, as one.
fn merge_sorted(a: Vec<(usize, Row)>, b: Vec<(usize, Row)>) -> Vec<(usize, Row)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut a, mut b) = (a.into_iter().peekable(), b.into_iter().peekable());
    loop {
        let take_a = match (a.peek(), b.peek()) {
            (Some((x, _)), Some((y, _))) => x < y,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        out.extend(if take_a { a.next() } else { b.next() });
    }
    out
}

fn progress(show: bool, n: usize) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !show || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {eta} left") {
        bar.set_style(style);
    }
    bar
}
