//! A sweep's folder: `sweep.json` (what was swept), `samples.jsonl` and `samples.csv` (one
//! row per sample and variant), `summary.json` and `map.svg`. The rows are streamed into
//! their files as they come (through the one writer of files: temporary files renamed into
//! place at the end), the summary counted and the map's rows kept on the way.

use super::manifest::Manifest;
use super::map::Kept;
use super::summary::{Summary, Tally};
use super::{Row, Sink, SweepRun};
use crate::output::{Folder, OutputError, Pending};
use std::path::Path;

use std::io::Write;

/// The rows' files of a folder being written: each a temporary file, written through a
/// buffer on a clone of its handle.
struct Files {
    jsonl: Pending,
    csv_file: Pending,
    jsonl_out: std::io::BufWriter<std::fs::File>,
    csv: csv::Writer<std::fs::File>,
    kept: Kept,
}

/// The files of a sweep's folder.
pub const FILES: [&str; 5] = ["sweep.json", "samples.jsonl", "samples.csv", "summary.json", "map.svg"];

/// Where a sweep's rows go: the summary's counts, and the folder's files when there is one.
pub struct Report {
    tally: Tally,
    files: Option<Files>,
    /// The first write error: the rows after it are not written.
    failed: Option<OutputError>,
}

impl Report {
    /// Counts the rows of the sweep of `manifest`, and writes them into `folder` if given.
    pub fn new(manifest: &Manifest, folder: Option<&Folder>) -> Result<Report, OutputError> {
        let files = match folder {
            None => None,
            Some(folder) => {
                // The folder was opened (and, without --force, found empty or taskseq's) by
                // `Output::folder`; its row files are replaced as its other files are.
                let file = |name: &str| folder.stream(name);
                let (jsonl, csv_file) = (file("samples.jsonl")?, file("samples.csv")?);
                let clone = |p: &Pending| p.file().try_clone().map_err(|e| OutputError::io(p.path(), e));
                let mut csv = csv_writer(clone(&csv_file)?);
                csv.write_record(header(manifest)).map_err(|e| OutputError::io(csv_file.path(), e.into()))?;
                let jsonl_out = std::io::BufWriter::new(clone(&jsonl)?);
                Some(Files { jsonl, csv_file, jsonl_out, csv, kept: Kept::default() })
            }
        };
        Ok(Report { tally: Tally::new(manifest), files, failed: None })
    }

    /// Writes what is left: the rows' files, `summary.json`, `map.svg`, and `sweep.json`
    /// last (its `incomplete` marker says how much of the sweep the folder holds).
    pub fn finish(self, manifest: &Manifest, folder: Option<&mut Folder>) -> Result<Summary, OutputError> {
        if let Some(e) = self.failed {
            return Err(e);
        }
        let summary = self.tally.summary(manifest);
        if let (Some(mut f), Some(dir)) = (self.files, folder) {
            f.jsonl_out.flush().map_err(|e| OutputError::io(f.jsonl.path(), e))?;
            f.csv.flush().map_err(|e| OutputError::io(f.csv_file.path(), e))?;
            dir.commit(f.jsonl)?;
            dir.commit(f.csv_file)?;
            let err = |e: serde_json::Error| OutputError::io(Path::new("sweep.json"), std::io::Error::other(e));
            let (summary_text, manifest_text) = (json(&summary).map_err(err)?, json(manifest).map_err(err)?);
            dir.file("summary.json", (summary_text + "\n").as_bytes())?;
            dir.file("map.svg", super::map::svg(manifest, f.kept.rows(), &summary).as_bytes())?;
            dir.file("sweep.json", (manifest_text + "\n").as_bytes())?;
        }
        Ok(summary)
    }
}

impl Sink for Report {
    fn row(&mut self, r: Row) -> Result<(), String> {
        if let Some(e) = &self.failed {
            return Err(e.render());
        }
        self.tally.add(&r);
        if let Some(f) = &mut self.files {
            if let Err(e) = f.add(r) {
                let text = e.render();
                self.failed = Some(e);
                return Err(text);
            }
        }
        Ok(())
    }
}

impl Files {
    fn add(&mut self, r: Row) -> Result<(), OutputError> {
        let io = |e: std::io::Error| OutputError::io(self.jsonl.path(), e);
        serde_json::to_writer(&mut self.jsonl_out, &r).map_err(|e| io(e.into()))?;
        self.jsonl_out.write_all(b"\n").map_err(io)?;
        self.csv.write_record(record(&r)).map_err(|e| OutputError::io(self.csv_file.path(), e.into()))?;
        self.kept.add(&r);
        Ok(())
    }
}

/// CSV quoted where a field needs it, lines ending in `\n`.
fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(w)
}

fn json<T: serde::Serialize>(v: &T) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(v)
}

/// `variant,sample,AXIS…,outcome,reason,violated,iterations,ok,climbs`, values in SI units.
fn header(m: &Manifest) -> Vec<String> {
    let mut h = vec!["variant".to_string(), "sample".to_string()];
    h.extend(m.axes.iter().map(|(name, unit)| if unit.is_empty() { name.clone() } else { format!("{name} [{unit}]") }));
    h.extend(["outcome", "reason", "violated", "iterations", "ok", "climbs"].map(String::from));
    h
}

/// One row of `samples.csv` (every value finite: the sampler refuses any other).
fn record(r: &Row) -> Vec<String> {
    let mut f = vec![r.variant.clone(), r.sample.to_string()];
    f.extend(r.values.iter().map(|v| format!("{v:?}")));
    f.push(r.outcome.clone());
    f.push(r.reason.clone().unwrap_or_default());
    f.push(r.violated.join("|"));
    f.push(r.iterations.to_string());
    f.push(r.ok.to_string());
    f.push(r.climbs.to_string());
    f
}

/// Writes every file of a sweep held in memory into the output folder.
pub fn write_dir(run: &SweepRun, dir: &mut Folder) -> Result<Summary, OutputError> {
    let mut report = Report::new(&run.manifest, Some(dir))?;
    for r in &run.rows {
        report.row(r.clone()).map_err(|e| OutputError::io(dir.path(), std::io::Error::other(e)))?;
    }
    report.finish(&run.manifest, Some(dir))
}

/// `samples.csv` of a sweep held in memory.
pub fn csv(run: &SweepRun) -> String {
    let mut w = csv_writer(vec![]);
    let _ = w.write_record(header(&run.manifest));
    for r in &run.rows {
        let _ = w.write_record(record(r));
    }
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default()).into_owned()
}

/// The summary as `--format json` prints it.
pub fn summary_json(s: &Summary) -> String {
    serde_json::to_string_pretty(s).unwrap_or_else(|_| "{}".into())
}
