//! Reading a sweep's folder back: its `sweep.json` and its rows one at a time, each row
//! checked against the sweep it claims to belong to and against itself.

use super::Row;
use super::manifest::{Layout, Manifest};
use super::sample::Sampler;
use crate::diag::escape;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// The largest `sweep.json` read (a manifest is a few kilobytes).
const MAX_MANIFEST: u64 = 1 << 20;
/// The longest line of `samples.jsonl` read (a row is a few hundred bytes).
const MAX_LINE: u64 = 1 << 20;

/// Reads `DIR/sweep.json`.
pub fn manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join("sweep.json");
    let shown = crate::output::shown(&path);
    let text = read_small(&path).map_err(|e| format!("cannot read `{shown}`: {e}"))?;
    serde_json::from_str(&text).map_err(|e| {
        let e = e.to_string();
        let old = if e.contains("missing field `setup`") {
            " (written by a taskseq before sweeps recorded their setup: run the sweep again)"
        } else if e.contains("missing field `draw`") || e.contains("missing field `budgets`") {
            " (written by a taskseq before sweeps recorded their axes' values and budgets: run the sweep again)"
        } else {
            ""
        };
        format!("`{shown}`: {}{old}", escape(&e))
    })
}

/// A regular file of at most [`MAX_MANIFEST`] bytes, as text.
fn read_small(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    // Not through a symlink: a folder's own files are read, never one planted to point out.
    let meta = std::fs::symlink_metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("it is not a regular file (a symlink, a FIFO or a folder)"));
    }
    if meta.len() > MAX_MANIFEST {
        return Err(std::io::Error::other(format!("it is over {MAX_MANIFEST} bytes")));
    }
    let mut text = String::new();
    std::fs::File::open(path)?.take(MAX_MANIFEST).read_to_string(&mut text)?;
    Ok(text)
}

/// The rows of one folder in order, each with its run's position in the folder's layout.
pub struct Rows {
    path: PathBuf,
    shown: String,
    lines: Option<std::io::BufReader<std::fs::File>>,
    line: usize,
    manifest: Manifest,
    layout: Layout,
    /// The sweep's samples, redrawn: a row's values are checked against its sample's.
    sampler: Sampler,
    /// The position of the last row read.
    last: Option<usize>,
}

impl Rows {
    /// Opens `DIR/samples.jsonl` of a folder whose manifest is `manifest`.
    pub fn open(dir: &Path, manifest: &Manifest) -> Result<Rows, String> {
        let path = dir.join("samples.jsonl");
        let shown = crate::output::shown(&path);
        let file = std::fs::symlink_metadata(&path)
            .and_then(|m| {
                if m.is_file() {
                    Ok(())
                } else {
                    Err(std::io::Error::other("it is not a regular file (a symlink, a FIFO or a folder)"))
                }
            })
            .and_then(|()| std::fs::File::open(&path))
            .map_err(|e| format!("cannot read `{shown}`: {e}"))?;
        let sampler = Sampler::of_manifest(manifest).map_err(|why| {
            let m = crate::output::shown(&dir.join("sweep.json"));
            format!("`{m}`: the sweep's samples cannot be redrawn: {why}")
        })?;
        Ok(Rows {
            path,
            shown,
            lines: Some(std::io::BufReader::new(file)),
            line: 0,
            manifest: manifest.clone(),
            layout: manifest.layout(),
            sampler,
            last: None,
        })
    }

    /// The next row and its position, `None` at the end.
    pub fn next_row(&mut self) -> Result<Option<(usize, Row)>, String> {
        let Some(lines) = self.lines.as_mut() else { return Ok(None) };
        let mut text = String::new();
        let n = std::io::Read::take(lines, MAX_LINE)
            .read_line(&mut text)
            .map_err(|e| format!("cannot read `{}`: {e}", self.shown))?;
        self.line += 1;
        if n == 0 {
            self.lines = None;
            return Ok(None);
        }
        let at = |why: String| format!("`{}` line {}: {why}", self.shown, self.line);
        if !text.ends_with('\n') {
            return Err(at(format!("the line is cut off (or over {MAX_LINE} bytes)")));
        }
        let row: Row = serde_json::from_str(&text).map_err(|e| at(escape(&e.to_string()).into_owned()))?;
        check(&row, &self.manifest).map_err(at)?;
        let v = self.manifest.variants.iter().position(|x| *x == row.variant).unwrap_or(usize::MAX);
        let Some(j) = self.layout.index(v, row.sample) else {
            let part = self.manifest.shard.map(|(i, n)| format!(" of shard {i}/{n}")).unwrap_or_default();
            return Err(at(format!("sample {} of `{}` is not a sample{part}", row.sample, escape(&row.variant))));
        };
        if self.last.is_some_and(|l| j <= l) {
            return Err(at(format!(
                "sample {} of `{}` is out of order or given twice",
                row.sample,
                escape(&row.variant)
            )));
        }
        drawn(&row, &self.manifest, &self.sampler).map_err(at)?;
        self.last = Some(j);
        Ok(Some((j, row)))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A row whose values are not those of its sample as the sweep draws it (to the bits:
/// both are written as the shortest text that reads back as the same number).
pub fn drawn(r: &Row, m: &Manifest, sampler: &Sampler) -> Result<(), String> {
    if r.sample >= sampler.len() {
        return Ok(());
    }
    let want = sampler.at(r.sample);
    let Some(a) = (0..want.len()).find(|&a| r.values.get(a).map(|v| v.to_bits()) != Some(want[a].to_bits())) else {
        return Ok(());
    };
    let name = m.axes.get(a).map_or(String::new(), |(n, _)| format!(" (`{}`)", escape(n)));
    let got = r.values.get(a).map_or("missing".into(), |v| format!("{v:?}"));
    Err(format!(
        "sample {} of `{}`: value {}{name} is {got}, but the sweep's sample {} has {:?} ({} sampling, seed {}): the row contradicts its sweep",
        r.sample,
        escape(&r.variant),
        a + 1,
        r.sample,
        want[a],
        escape(&m.sampling),
        m.seed
    ))
}

/// A row that contradicts itself or its sweep.
pub fn check(r: &Row, m: &Manifest) -> Result<(), String> {
    let bad = |why: String| Err(format!("sample {} of `{}`: {why}", r.sample, escape(&r.variant)));
    let Some(v) = m.variants.iter().position(|v| *v == r.variant) else {
        return bad(format!("the sweep has no variant `{}`", escape(&r.variant)));
    };
    match m.budgets.get(v) {
        None => return bad(format!("the sweep records no iteration budget for `{}`", escape(&r.variant))),
        Some(&b) if r.iterations > b => {
            return bad(format!("{} iterations, over the budget of {b} of `{}`", r.iterations, escape(&r.variant)));
        }
        Some(_) => {}
    }
    if r.sample >= m.samples {
        return bad(format!("the sweep has samples 0 to {}", m.samples.saturating_sub(1)));
    }
    if r.values.len() != m.axes.len() {
        return bad(format!("{} values for {} axes", r.values.len(), m.axes.len()));
    }
    if r.values.iter().any(|v| !v.is_finite()) {
        return bad("a value is not a finite number".into());
    }
    if r.climbs > 2 || (r.outcome == "invalid" && r.climbs > 0) {
        let n = r.climbs;
        return bad(format!(
            "{n} climb{} of the ladder (it has two rungs, and a sample not run climbs none)",
            if n == 1 { "" } else { "s" }
        ));
    }
    let clean = r.violated.is_empty();
    match r.outcome.as_str() {
        "converged" | "budget_exhausted" if r.reason.is_some() => bad(format!("`{}` with a reason", r.outcome)),
        "failed" if r.reason.is_none() => bad("`failed` without a reason".into()),
        "invalid" if r.reason.is_none() || r.iterations != 0 || !clean => {
            bad("`invalid` (not run) with no reason, or with iterations or violations".into())
        }
        "converged" | "budget_exhausted" | "failed" | "invalid" => {
            let ok = r.outcome == "converged" && clean;
            if r.ok != ok {
                return bad(format!(
                    "`ok: {}` contradicts its outcome `{}`{}",
                    r.ok,
                    escape(&r.outcome),
                    if clean { "" } else { " with violations" }
                ));
            }
            Ok(())
        }
        other => bad(format!("unknown outcome `{}`", escape(other))),
    }
}
