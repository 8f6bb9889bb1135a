//! A sweep's folder: `sweep.json` (what was swept), `samples.jsonl` and `samples.csv` (one
//! row per sample and variant), `summary.json` and `map.svg`; and the merge of shards'
//! folders into the folder the unsharded sweep would have written.

use super::summary::{Summary, summarize};
use super::{Manifest, Row, SweepRun};
use std::path::Path;

/// Writes every file of a sweep into the output folder.
pub fn write_dir(run: &SweepRun, dir: &mut crate::output::Folder) -> Result<(), crate::output::OutputError> {
    let summary = summarize(run);
    let err = |e: std::io::Error| crate::output::OutputError::io(dir.path(), e);
    let manifest = json(&run.manifest).map_err(err)? + "\n";
    let summary_text = json(&summary).map_err(err)? + "\n";
    let mut jsonl = String::new();
    for r in &run.rows {
        jsonl.push_str(&serde_json::to_string(r).map_err(|e| err(std::io::Error::other(e)))?);
        jsonl.push('\n');
    }
    dir.file("sweep.json", manifest.as_bytes())?;
    dir.file("summary.json", summary_text.as_bytes())?;
    dir.file("samples.jsonl", jsonl.as_bytes())?;
    dir.file("samples.csv", csv(run).as_bytes())?;
    dir.file("map.svg", super::map::svg(run, &summary).as_bytes())
}

fn json<T: serde::Serialize>(v: &T) -> std::io::Result<String> {
    serde_json::to_string_pretty(v).map_err(std::io::Error::other)
}

/// `variant,sample,AXIS…,outcome,reason,violated,iterations,ok`, values in SI units.
pub fn csv(run: &SweepRun) -> String {
    let mut out = String::from("variant,sample");
    for (name, unit) in &run.manifest.axes {
        out.push(',');
        out.push_str(&if unit.is_empty() { name.clone() } else { format!("{name} [{unit}]") });
    }
    out.push_str(",outcome,reason,violated,iterations,ok\n");
    for r in &run.rows {
        let values: Vec<String> = r.values.iter().map(|v| format!("{v:?}")).collect();
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r.variant,
            r.sample,
            values.join(","),
            r.outcome,
            r.reason.as_deref().unwrap_or(""),
            r.violated.join("|"),
            r.iterations,
            r.ok
        ));
    }
    out
}

/// Reads a folder written by [`write_dir`].
pub fn read_dir(dir: &Path) -> Result<SweepRun, String> {
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name)).map_err(|e| format!("cannot read `{}`: {e}", dir.join(name).display()))
    };
    let manifest: Manifest =
        serde_json::from_str(&read("sweep.json")?).map_err(|e| format!("`{}/sweep.json`: {e}", dir.display()))?;
    let mut rows = vec![];
    for (i, line) in read("samples.jsonl")?.lines().enumerate() {
        let row: Row =
            serde_json::from_str(line).map_err(|e| format!("`{}/samples.jsonl` line {}: {e}", dir.display(), i + 1))?;
        rows.push(row);
    }
    Ok(SweepRun { manifest, rows })
}

/// Combines shards of one sweep: what the unsharded sweep would give.
pub fn merge(parts: &[SweepRun]) -> Result<SweepRun, String> {
    let Some(first) = parts.first() else {
        return Err("nothing to merge".into());
    };
    let same = |m: &Manifest| Manifest { shard: None, ..m.clone() };
    let want = same(&first.manifest);
    for p in parts {
        if same(&p.manifest) != want {
            return Err(format!(
                "the parts are not shards of one sweep (a part of `{}` with {} samples, seed {}, variants {:?})",
                p.manifest.script, p.manifest.samples, p.manifest.seed, p.manifest.variants
            ));
        }
    }
    let mut rows: Vec<Row> = parts.iter().flat_map(|p| p.rows.iter().cloned()).collect();
    let order = |v: &str| want.variants.iter().position(|x| x == v).unwrap_or(usize::MAX);
    rows.sort_by_key(|r| (order(&r.variant), r.sample));
    if let Some(w) = rows.windows(2).find(|w| w[0].variant == w[1].variant && w[0].sample == w[1].sample) {
        return Err(format!("sample {} of `{}` is in two parts", w[0].sample, w[0].variant));
    }
    let expected = want.samples * want.variants.len();
    if rows.len() != expected {
        return Err(format!("the parts hold {} of the sweep's {expected} runs: a shard is missing", rows.len()));
    }
    Ok(SweepRun { manifest: want, rows })
}

/// The summary as `--format json` prints it.
pub fn summary_json(s: &Summary) -> String {
    serde_json::to_string_pretty(s).unwrap_or_else(|_| "{}".into())
}
