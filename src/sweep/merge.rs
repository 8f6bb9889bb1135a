//! `taskseq sweep merge`: the folders of a sweep's shards combined, row by row, into what
//! the unsharded sweep would have written. Parts of different setups are refused (which
//! part differs, in what), so are rows that contradict themselves; a missing shard or
//! sample is named.

use super::manifest::{Incomplete, Manifest, differs};
use super::rows::{self, Rows};
use super::{Ended, Sink};
use std::path::PathBuf;

/// The most missing samples a message lists.
const LISTED: usize = 6;

/// One shard's folder, open.
pub struct Part {
    name: String,
    manifest: Manifest,
    rows: Rows,
}

/// The parts of one sweep, checked to be the shards of one split of one setup.
pub struct Parts {
    /// The merged sweep's manifest (no shard; `incomplete` set by [`Parts::merge`]).
    pub manifest: Manifest,
    parts: Vec<Part>,
}

/// What a merge gave.
pub struct Merged {
    pub ended: Ended,
    /// The merged sweep's manifest, marked incomplete when a part was.
    pub manifest: Manifest,
    /// Each incomplete part: its folder and how much of it finished.
    pub incomplete: Vec<(String, Incomplete)>,
    /// The first missing runs (variant, sample), in order.
    pub missing: Vec<(String, usize)>,
}

/// Opens every folder and checks that they are the shards of one sweep.
pub fn open(dirs: &[String]) -> Result<Parts, String> {
    let mut parts = vec![];
    for d in dirs {
        let dir = PathBuf::from(d);
        let name = format!("`{}`", crate::output::shown(&dir));
        let manifest = rows::manifest(&dir)?;
        let rows = Rows::open(&dir, &manifest)?;
        parts.push(Part { name, manifest, rows });
    }
    let Some(first) = parts.first() else { return Err("nothing to merge".into()) };
    for p in &parts[1..] {
        if let Some(what) = differs(&p.manifest.whole(), &first.manifest.whole(), &p.name, &first.name) {
            return Err(format!("{} is not a part of the sweep in {}: they differ in {what}", p.name, first.name));
        }
    }
    if let Some(what) = differs(&first.manifest, &first.manifest, &first.name, &first.name) {
        return Err(what);
    }
    shards(&parts)?;
    Ok(Parts { manifest: first.manifest.whole(), parts })
}

/// The parts are every shard of one split, each once (or one whole sweep).
fn shards(parts: &[Part]) -> Result<(), String> {
    let whole: Vec<&Part> = parts.iter().filter(|p| p.manifest.shard.is_none()).collect();
    if let Some(w) = whole.first() {
        if parts.len() > 1 {
            let other = parts.iter().find(|p| !std::ptr::eq(*p, *w)).map_or("", |p| &p.name);
            return Err(format!("{} holds the whole sweep: it is not a shard to merge with {other}", w.name));
        }
        return Ok(());
    }
    let n = parts[0].manifest.shard.map_or(1, |(_, n)| n);
    for p in parts {
        let (i, k) = p.manifest.shard.unwrap_or((1, 1));
        if k != n {
            return Err(format!(
                "{} is shard {i}/{k} and {} a shard of {n}: merge the shards of one split",
                p.name, parts[0].name
            ));
        }
        if let Some(q) =
            parts.iter().take_while(|q| !std::ptr::eq(*q, p)).find(|q| q.manifest.shard == p.manifest.shard)
        {
            return Err(format!("shard {i}/{n} is given twice: {} and {}", q.name, p.name));
        }
    }
    let samples = parts[0].manifest.samples;
    let missing: Vec<usize> = (1..=n).filter(|i| !parts.iter().any(|p| p.manifest.shard == Some((*i, n)))).collect();
    if let Some(&i) = missing.first() {
        let of: Vec<String> = (i - 1..samples).step_by(n).take(LISTED).map(|s| s.to_string()).collect();
        let more = if samples.saturating_sub(i - 1).div_ceil(n) > LISTED { ", …" } else { "" };
        let names: Vec<String> = missing.iter().map(|i| format!("{i}/{n}")).collect();
        return Err(format!(
            "a shard is missing: {} (shard {i}/{n} holds samples {}{more} of {samples}); give the folder of every shard",
            names.join(", "),
            of.join(", ")
        ));
    }
    Ok(())
}

impl Parts {
    /// Hands every row of every part to `sink`, in the order of the unsharded sweep.
    pub fn merge(mut self, sink: &mut dyn Sink) -> Result<Merged, String> {
        let m = self.manifest.clone();
        let key = |variant: &str, sample: usize| {
            m.variants.iter().position(|v| v == variant).unwrap_or(usize::MAX).saturating_mul(m.samples) + sample
        };
        let mut heads: Vec<Option<(usize, super::Row)>> = vec![];
        for p in &mut self.parts {
            heads.push(p.rows.next_row()?.map(|(_, r)| (key(&r.variant, r.sample), r)));
        }
        let mut counts = vec![0usize; self.parts.len()];
        let mut runs = 0;
        let (mut expected, mut missing) = (0, vec![]);
        let mut gap = |upto: usize, missing: &mut Vec<(String, usize)>| {
            for k in (expected..upto).take(LISTED.saturating_sub(missing.len())) {
                let variant = m.variants.get(k / m.samples.max(1)).map(|v| crate::diag::escape(v).into_owned());
                missing.push((variant.unwrap_or_default(), k % m.samples.max(1)));
            }
            expected = upto + 1;
        };
        while let Some(i) =
            (0..heads.len()).filter(|&i| heads[i].is_some()).min_by_key(|&i| heads[i].as_ref().map(|h| h.0))
        {
            let Some((k, row)) = heads[i].take() else { break };
            gap(k, &mut missing);
            let p = &mut self.parts[i];
            heads[i] = p.rows.next_row()?.map(|(_, r)| (key(&r.variant, r.sample), r));
            counts[i] += 1;
            runs += 1;
            sink.row(row)?;
        }
        gap(m.runs(), &mut missing);
        let mut incomplete = vec![];
        for (p, &n) in self.parts.iter().zip(&counts) {
            let of = p.manifest.runs();
            match &p.manifest.incomplete {
                None if n < of => {
                    return Err(format!(
                        "{} holds {n} of its {of} runs but is not marked incomplete (`samples.jsonl` was cut): run its shard again",
                        p.name
                    ));
                }
                Some(i) if i.runs != n => {
                    return Err(format!("{} is marked with {} finished runs but holds {n}", p.name, i.runs));
                }
                Some(i) => incomplete.push((p.name.clone(), i.clone())),
                None => {}
            }
        }
        let of = m.runs();
        let mut manifest = m;
        if runs < of {
            let names: Vec<String> = incomplete.iter().map(|(n, i)| format!("{n} {} of {}", i.runs, i.of)).collect();
            manifest.incomplete =
                Some(Incomplete { runs, of, reason: format!("merged from incomplete parts: {}", names.join(", ")) });
        }
        Ok(Merged { ended: Ended { runs, of }, manifest, incomplete, missing })
    }
}
