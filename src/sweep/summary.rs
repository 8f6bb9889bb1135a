//! Per variant: the share of samples that converged with nothing violated and its 95 %
//! Wilson interval, failures by reason, budget exhausted, mean iterations to converge.

use super::manifest::Incomplete;
use super::{Manifest, Row, SweepRun};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VariantSummary {
    pub variant: String,
    /// Samples run (a start the robot cannot take is not run and not counted).
    pub runs: usize,
    pub ok: usize,
    pub share: f64,
    /// The 95 % Wilson score interval of the share.
    pub ci95: [f64; 2],
    pub budget_exhausted: usize,
    /// Runs on which the ladder took over (`fallback`), whatever their outcome.
    pub climbed: usize,
    /// Converged, but a constraint's hard condition was violated on the way.
    pub converged_violated: usize,
    pub failed: BTreeMap<String, usize>,
    pub invalid: usize,
    /// Why the first sample not run (by index) was not: `sample 3: joint 4 starts outside its limits`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub not_run: Option<String>,
    /// Mean iterations to converge, over the samples that converged with nothing violated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_iterations: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub script: String,
    pub samples: usize,
    pub sampling: String,
    pub seed: u64,
    pub axes: Vec<String>,
    pub variants: Vec<VariantSummary>,
    /// `--resolution` and `--qp-check`, when the sweep was run with them.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub run_with: Option<String>,
    /// Present when not every run finished.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub incomplete: Option<Incomplete>,
}

/// The Wilson score interval of `k` successes in `n` trials at z = 1.96.
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (z, n_f, p) = (1.96_f64, n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n_f;
    let centre = (p + z * z / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z * z / (4.0 * n_f * n_f)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The counts of one variant so far.
#[derive(Clone, Debug, Default)]
struct Counts {
    rows: usize,
    runs: usize,
    ok: usize,
    budget_exhausted: usize,
    climbed: usize,
    converged_violated: usize,
    failed: BTreeMap<String, usize>,
    /// Iterations of the samples that converged with nothing violated, summed in row order.
    ok_iterations: f64,
    /// The sample not run with the lowest index, and why (the same whatever the row order).
    not_run: Option<(usize, String)>,
}

/// The summary of a sweep built row by row: what [`summarize`] gives, in memory flat in
/// the number of rows.
#[derive(Clone, Debug)]
pub struct Tally {
    variants: Vec<String>,
    counts: Vec<Counts>,
}

impl Tally {
    pub fn new(m: &Manifest) -> Tally {
        Tally { variants: m.variants.clone(), counts: vec![Counts::default(); m.variants.len()] }
    }

    pub fn add(&mut self, r: &Row) {
        let Some(v) = self.variants.iter().position(|v| *v == r.variant) else { return };
        let c = &mut self.counts[v];
        c.rows += 1;
        if r.outcome == "invalid" {
            if c.not_run.as_ref().is_none_or(|(s, _)| r.sample < *s) {
                c.not_run = Some((r.sample, r.reason.clone().unwrap_or_default()));
            }
            return;
        }
        c.runs += 1;
        c.climbed += usize::from(r.climbs > 0);
        if r.ok {
            c.ok += 1;
            c.ok_iterations += r.iterations as f64;
        }
        match r.outcome.as_str() {
            "failed" => *c.failed.entry(r.reason.clone().unwrap_or_default()).or_insert(0) += 1,
            "budget_exhausted" => c.budget_exhausted += 1,
            "converged" if !r.ok => c.converged_violated += 1,
            _ => {}
        }
    }

    /// Rows added so far.
    pub fn rows(&self) -> usize {
        self.counts.iter().map(|c| c.rows).sum()
    }

    pub fn summary(&self, m: &Manifest) -> Summary {
        Summary {
            script: m.script.clone(),
            run_with: run_with(m),
            samples: m.samples,
            sampling: m.sampling.clone(),
            seed: m.seed,
            axes: m.axes.iter().map(|(n, _)| n.clone()).collect(),
            variants: self.variants.iter().zip(&self.counts).map(|(v, c)| variant(v, c)).collect(),
            incomplete: m.incomplete.clone(),
        }
    }
}

fn variant(name: &str, c: &Counts) -> VariantSummary {
    let n = c.runs;
    VariantSummary {
        variant: name.to_string(),
        runs: n,
        ok: c.ok,
        share: if n == 0 { 0.0 } else { c.ok as f64 / n as f64 },
        ci95: wilson(c.ok, n),
        budget_exhausted: c.budget_exhausted,
        climbed: c.climbed,
        converged_violated: c.converged_violated,
        failed: c.failed.clone(),
        invalid: c.rows - n,
        not_run: c.not_run.as_ref().map(|(s, why)| format!("sample {s}: {why}")),
        mean_iterations: (c.ok > 0).then(|| c.ok_iterations / c.ok as f64),
    }
}

impl super::Sink for Tally {
    fn row(&mut self, r: Row) -> Result<(), String> {
        self.add(&r);
        Ok(())
    }
}

pub fn summarize(run: &SweepRun) -> Summary {
    let mut t = Tally::new(&run.manifest);
    run.rows.iter().for_each(|r| t.add(r));
    t.summary(&run.manifest)
}

fn run_with(m: &Manifest) -> Option<String> {
    let parts: Vec<String> = [("resolution", &m.resolution), ("qp check", &m.qp_check)]
        .iter()
        .filter_map(|(k, v)| v.as_ref().map(|v| format!("{k} {v}")))
        .collect();
    (!parts.is_empty()).then(|| parts.join(", "))
}

/// The table `taskseq sweep` prints.
pub fn text(s: &Summary, shard: Option<(usize, usize)>) -> String {
    let mut out = String::new();
    let part = shard.map(|(i, n)| format!(", shard {i}/{n}")).unwrap_or_default();
    let _ = writeln!(
        out,
        "sweep of {}: {} samples ({}, seed {}{part}) over {}",
        crate::diag::escape(&s.script),
        s.samples,
        s.sampling,
        s.seed,
        s.axes.join(", ")
    );
    if let Some(w) = &s.run_with {
        let _ = writeln!(out, "every run with: {w}");
    }
    if let Some(i) = &s.incomplete {
        let _ = writeln!(out, "INCOMPLETE: {} of {} runs finished ({})", i.runs, i.of, i.reason);
    }
    let head =
        ["variant", "runs", "ok", "share", "95% CI", "budget", "violated", "failed (reason)", "climbed", "mean it"];
    let mut rows: Vec<(Vec<String>, usize, Option<&str>)> = vec![];
    for v in &s.variants {
        let failed: Vec<String> = v.failed.iter().map(|(r, n)| format!("{r} {n}")).collect();
        let failed = if failed.is_empty() { "-".to_string() } else { failed.join(", ") };
        let mean = v.mean_iterations.map_or("-".into(), |m| format!("{m:.0}"));
        let ci = format!("[{:.1}, {:.1}]", 100.0 * v.ci95[0], 100.0 * v.ci95[1]);
        let cells = vec![
            crate::diag::escape(&v.variant).into_owned(),
            v.runs.to_string(),
            v.ok.to_string(),
            format!("{:.1}%", 100.0 * v.share),
            ci,
            v.budget_exhausted.to_string(),
            v.converged_violated.to_string(),
            failed,
            v.climbed.to_string(),
            mean,
        ];
        rows.push((cells, v.invalid, v.not_run.as_deref()));
    }
    let head: Vec<String> = head.iter().map(|h| h.to_string()).collect();
    let widths = column_widths(&head, rows.iter().map(|(c, ..)| c));
    let _ = writeln!(out, "{}", table_row(&head, &widths));
    for (cells, invalid, not_run) in &rows {
        let _ = writeln!(out, "{}", table_row(cells, &widths));
        if *invalid > 0 {
            let why = not_run.map(crate::diag::escape).unwrap_or_default();
            let _ = writeln!(out, "{:w$} ({invalid} samples not run; the first, {why})", "", w = widths[0]);
        }
    }
    out
}

/// How each column of the table is aligned, and the spaces before it.
const COLUMNS: [(Align, &str); 10] = [
    (Align::Left, ""),
    (Align::Right, " "),
    (Align::Right, " "),
    (Align::Right, " "),
    (Align::Left, "  "),
    (Align::Right, " "),
    (Align::Right, " "),
    (Align::Left, "  "),
    (Align::Right, "  "),
    (Align::Right, "  "),
];

#[derive(Clone, Copy)]
enum Align {
    Left,
    Right,
}

/// Each column as wide as its widest cell, the header's included (in characters).
fn column_widths<'a>(head: &[String], rows: impl Iterator<Item = &'a Vec<String>>) -> Vec<usize> {
    let mut w: Vec<usize> = head.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (w, cell) in w.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    w
}

/// One line of the table: each cell padded to its column's width, the last one unpadded
/// when left-aligned (no trailing spaces).
fn table_row(cells: &[String], widths: &[usize]) -> String {
    let mut line = String::new();
    for (i, ((cell, &w), (align, gap))) in cells.iter().zip(widths).zip(COLUMNS).enumerate() {
        line.push_str(gap);
        let pad = " ".repeat(w - cell.chars().count());
        match align {
            Align::Right => {
                line.push_str(&pad);
                line.push_str(cell);
            }
            Align::Left => {
                line.push_str(cell);
                if i + 1 < cells.len() {
                    line.push_str(&pad);
                }
            }
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::{column_widths, table_row, wilson};

    #[test]
    fn wilson_matches_the_textbook_values() {
        // 8 of 10: [0.490, 0.943]; 0 of 10: [0, 0.278].
        let [lo, hi] = wilson(8, 10);
        assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3, "{lo} {hi}");
        let [lo, hi] = wilson(0, 10);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-3, "{hi}");
    }

    /// A long cell widens its column: "occlusion 5" no longer runs into "mean it".
    #[test]
    fn every_column_is_as_wide_as_its_widest_cell() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let head = s(&["variant", "runs", "ok", "share", "95% CI", "budget", "violated", "failed (reason)", "mean it"]);
        let row = s(&[
            "base",
            "7",
            "1",
            "14.3%",
            "[2.6, 51.3]",
            "0",
            "0",
            "behind_camera 2, joint_limit 3, occlusion 5",
            "912",
        ]);
        let w = column_widths(&head, [&row].into_iter());
        let (h, r) = (table_row(&head, &w), table_row(&row, &w));
        let col = |line: &str, cell: &str| line.find(cell).unwrap();
        assert_eq!(col(&h, "mean it") + "mean it".len(), col(&r, "912") + 3, "mean it right-aligned:\n{h}\n{r}");
        assert!(col(&r, "912") > col(&r, "occlusion 5") + "occlusion 5".len(), "{r}");
        assert_eq!(col(&h, "failed (reason)"), col(&r, "behind_camera"), "{h}\n{r}");
    }
}
