//! Per variant: the share of samples that converged with nothing violated and its 95 %
//! Wilson interval, failures by reason, budget exhausted, mean iterations to converge.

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
    /// Converged, but a constraint's hard condition was violated on the way.
    pub converged_violated: usize,
    pub failed: BTreeMap<String, usize>,
    pub invalid: usize,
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

fn variant(name: &str, rows: &[&Row]) -> VariantSummary {
    let runs: Vec<&&Row> = rows.iter().filter(|r| r.outcome != "invalid").collect();
    let ok: Vec<&&&Row> = runs.iter().filter(|r| r.ok).collect();
    let mut failed = BTreeMap::new();
    for r in runs.iter().filter(|r| r.outcome == "failed") {
        *failed.entry(r.reason.clone().unwrap_or_default()).or_insert(0) += 1;
    }
    let n = runs.len();
    VariantSummary {
        variant: name.to_string(),
        runs: n,
        ok: ok.len(),
        share: if n == 0 { 0.0 } else { ok.len() as f64 / n as f64 },
        ci95: wilson(ok.len(), n),
        budget_exhausted: runs.iter().filter(|r| r.outcome == "budget_exhausted").count(),
        converged_violated: runs.iter().filter(|r| r.outcome == "converged" && !r.ok).count(),
        failed,
        invalid: rows.len() - n,
        mean_iterations: (!ok.is_empty())
            .then(|| ok.iter().map(|r| r.iterations as f64).sum::<f64>() / ok.len() as f64),
    }
}

pub fn summarize(run: &SweepRun) -> Summary {
    let m = &run.manifest;
    Summary {
        script: m.script.clone(),
        run_with: run_with(m),
        samples: m.samples,
        sampling: m.sampling.clone(),
        seed: m.seed,
        axes: m.axes.iter().map(|(n, _)| n.clone()).collect(),
        variants: m
            .variants
            .iter()
            .map(|v| variant(v, &run.rows.iter().filter(|r| &r.variant == v).collect::<Vec<_>>()))
            .collect(),
    }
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
        s.script,
        s.samples,
        s.sampling,
        s.seed,
        s.axes.join(", ")
    );
    if let Some(w) = &s.run_with {
        let _ = writeln!(out, "every run with: {w}");
    }
    let _ = writeln!(
        out,
        "{:<18} {:>5} {:>5} {:>7}  {:<15} {:>6} {:>9}  {:<28} mean it",
        "variant", "runs", "ok", "share", "95% CI", "budget", "violated", "failed (reason)"
    );
    for v in &s.variants {
        let failed: Vec<String> = v.failed.iter().map(|(r, n)| format!("{r} {n}")).collect();
        let failed = if failed.is_empty() { "-".to_string() } else { failed.join(", ") };
        let mean = v.mean_iterations.map_or("-".into(), |m| format!("{m:.0}"));
        let ci = format!("[{:.1}, {:.1}]", 100.0 * v.ci95[0], 100.0 * v.ci95[1]);
        let _ = writeln!(
            out,
            "{:<18} {:>5} {:>5} {:>6.1}%  {:<15} {:>6} {:>9}  {:<28} {}",
            v.variant,
            v.runs,
            v.ok,
            100.0 * v.share,
            ci,
            v.budget_exhausted,
            v.converged_violated,
            failed,
            mean
        );
        if v.invalid > 0 {
            let _ = writeln!(
                out,
                "{:<18} ({} samples not run: a start outside the limits or the view, or a goal out of view)",
                "", v.invalid
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::wilson;

    #[test]
    fn wilson_matches_the_textbook_values() {
        // 8 of 10: [0.490, 0.943]; 0 of 10: [0, 0.278].
        let [lo, hi] = wilson(8, 10);
        assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3, "{lo} {hi}");
        let [lo, hi] = wilson(0, 10);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-3, "{hi}");
    }
}
