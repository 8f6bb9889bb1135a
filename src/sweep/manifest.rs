//! What identifies a sweep (`sweep.json`): the script, its axes and variants, the sampling,
//! the shard, and the fingerprint of the setup — every source text, the overrides and the
//! version — that merged shards and a resumed sweep must agree on.

use super::sha256;
use crate::compile::sweep::SweepValues;
use crate::diag::escape;
use crate::session::Session;
use crate::source::SourceId;
use serde::{Deserialize, Serialize};

/// Everything that identifies a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub script: String,
    /// Axis names and the SI unit of their values.
    pub axes: Vec<(String, String)>,
    /// `base` for the script itself, then the variants.
    pub variants: Vec<String>,
    pub samples: usize,
    pub sampling: String,
    pub seed: u64,
    /// What each axis draws its values from, one per axis: with `sampling`, `seed` and
    /// `samples`, every sample's values are redrawn from its index (a row's are checked).
    pub draw: Vec<AxisDraw>,
    /// The iteration budget (`max_steps`) of each variant, one per variant.
    pub budgets: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<(usize, usize)>,
    /// `--resolution` and `--qp-check` when given (every run of the sweep had them).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resolution: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub qp_check: Option<String>,
    pub setup: Setup,
    /// Present when not every run of the sweep (or shard) finished.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub incomplete: Option<Incomplete>,
}

/// How one axis of a sweep draws its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisDraw {
    pub values: AxisValues,
    /// The script's value of the axis (what `within` and `normal` centre on), SI units.
    pub base: f64,
}

/// An axis' values as the script's `sweep { … }` gives them, in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum AxisValues {
    /// `lo .. hi`.
    Range([f64; 2]),
    /// `[a, b, c]`.
    List(Vec<f64>),
    /// `within(d)`.
    Within(f64),
    /// `normal(σ)`, around `mean` or the script's value.
    Normal { mean: Option<f64>, sigma: f64 },
}

impl AxisValues {
    pub fn of(v: &SweepValues) -> AxisValues {
        match v {
            SweepValues::Range(lo, hi) => AxisValues::Range([*lo, *hi]),
            SweepValues::List(xs) => AxisValues::List(xs.clone()),
            SweepValues::Within(d) => AxisValues::Within(*d),
            SweepValues::Normal { mean, sigma } => AxisValues::Normal { mean: *mean, sigma: *sigma },
        }
    }

    pub fn to_plan(&self) -> SweepValues {
        match self {
            AxisValues::Range([lo, hi]) => SweepValues::Range(*lo, *hi),
            AxisValues::List(xs) => SweepValues::List(xs.clone()),
            AxisValues::Within(d) => SweepValues::Within(*d),
            AxisValues::Normal { mean, sigma } => SweepValues::Normal { mean: *mean, sigma: *sigma },
        }
    }
}

/// What the runs read besides the sampling: every source text, the overrides, the version.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// The version of taskseq that ran the sweep.
    pub taskseq: String,
    /// The script, then every import, in the order they were loaded.
    pub sources: Vec<SourceHash>,
    /// `--set NAME=VALUE`, in order.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub sets: Vec<String>,
    /// `--vary 'NAME: VALUES'`, in order.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub vary: Vec<String>,
    /// SHA-256 of the whole manifest without its shard, its `incomplete` marker and this
    /// field: equal fingerprints, equal setups.
    pub fingerprint: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceHash {
    pub name: String,
    pub sha256: String,
}

/// How much of a sweep (or shard) finished.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Incomplete {
    /// Runs finished.
    pub runs: usize,
    /// Runs of the whole sweep (or shard): samples × variants.
    pub of: usize,
    pub reason: String,
}

impl Setup {
    /// The setup of `session`'s loaded script with these overrides (the fingerprint is
    /// filled in by [`Manifest::seal`]).
    pub fn of(session: &Session, sets: &[(String, String)], vary: &[String]) -> Setup {
        let sources = (0..session.map.len() as u32)
            .filter_map(|i| session.map.get(SourceId(i)))
            .filter(|f| !f.name.starts_with("--"))
            .map(|f| SourceHash { name: f.name.clone(), sha256: sha256::hex(f.text.as_bytes()) })
            .collect();
        Setup {
            taskseq: env!("CARGO_PKG_VERSION").to_string(),
            sources,
            sets: sets.iter().map(|(k, v)| format!("{k}={v}")).collect(),
            vary: vary.to_vec(),
            fingerprint: String::new(),
        }
    }
}

impl Manifest {
    /// Computes the fingerprint of the setup.
    pub fn seal(mut self) -> Manifest {
        self.setup.fingerprint = self.fingerprint();
        self
    }

    /// What the fingerprint of this manifest should be.
    pub fn fingerprint(&self) -> String {
        let mut m = self.clone();
        (m.shard, m.incomplete, m.setup.fingerprint) = (None, None, String::new());
        sha256::hex(serde_json::to_string(&m).unwrap_or_default().as_bytes())
    }

    /// Runs of this sweep or shard: its samples × the variants.
    pub fn runs(&self) -> usize {
        self.layout().runs()
    }

    pub fn layout(&self) -> Layout {
        Layout { variants: self.variants.len(), samples: self.samples, shard: self.shard }
    }

    /// This manifest as one part of a whole: no shard, no `incomplete` marker.
    pub fn whole(&self) -> Manifest {
        Manifest { shard: None, incomplete: None, ..self.clone() }
    }
}

/// How `this` differs from `other` in what two parts of one sweep share, in words; `None`
/// when they are parts of one sweep. `here` and `there` name them.
pub fn differs(this: &Manifest, other: &Manifest, here: &str, there: &str) -> Option<String> {
    let (a, b) = (&this.setup, &other.setup);
    let what = |field: &str, x: String, y: String| {
        Some(format!("{}: {} in {here}, {} in {there}", escape(field), escape(&x), escape(&y)))
    };
    let list = |v: &[String], flag: &str| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.iter().map(|s| format!("{flag} '{s}'")).collect::<Vec<_>>().join(" ")
        }
    };
    let opt = |v: &Option<String>| v.clone().unwrap_or_else(|| "not given".into());
    if a.taskseq != b.taskseq {
        return what("the taskseq version", a.taskseq.clone(), b.taskseq.clone());
    }
    // A path is compared by its file name: `servo.task`, `./servo.task` and `/abs/servo.task`
    // (or a shard run from another folder) are one script when their texts are one.
    let file = |p: &str| std::path::Path::new(p).file_name().map(|n| n.to_os_string());
    if file(&this.script) != file(&other.script) {
        return what("the script", format!("`{}`", this.script), format!("`{}`", other.script));
    }
    for (i, (x, y)) in a.sources.iter().zip(&b.sources).enumerate() {
        let role = if i == 0 { "the script's text" } else { "an import's text" };
        if file(&x.name) != file(&y.name) {
            return what(&format!("the source {}", i + 1), format!("`{}`", x.name), format!("`{}`", y.name));
        }
        if x.sha256 != y.sha256 {
            return what(&format!("{role} (`{}`)", x.name), short(&x.sha256), short(&y.sha256));
        }
    }
    if a.sources.len() != b.sources.len() {
        return what("the imports", count(a.sources.len() - 1), count(b.sources.len() - 1));
    }
    if a.sets != b.sets {
        return what("the overrides", list(&a.sets, "--set"), list(&b.sets, "--set"));
    }
    if a.vary != b.vary {
        return what("the swept fields", list(&a.vary, "--vary"), list(&b.vary, "--vary"));
    }
    let names = |m: &Manifest| m.axes.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>().join(", ");
    if this.axes != other.axes {
        return what("the axes", names(this), names(other));
    }
    if this.variants != other.variants {
        return what("the variants", this.variants.join(", "), other.variants.join(", "));
    }
    if this.samples != other.samples {
        return what("the samples", this.samples.to_string(), other.samples.to_string());
    }
    if this.sampling != other.sampling {
        return what("the sampling", this.sampling.clone(), other.sampling.clone());
    }
    if this.seed != other.seed {
        return what("the seed", this.seed.to_string(), other.seed.to_string());
    }
    if this.draw != other.draw {
        let shown = |m: &Manifest| serde_json::to_string(&m.draw).unwrap_or_default();
        return what("the axes' values", shown(this), shown(other));
    }
    if this.budgets != other.budgets {
        let shown = |m: &Manifest| m.budgets.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", ");
        return what("the iteration budgets", shown(this), shown(other));
    }
    if this.resolution != other.resolution {
        return what("--resolution", opt(&this.resolution), opt(&other.resolution));
    }
    if this.qp_check != other.qp_check {
        return what("--qp-check", opt(&this.qp_check), opt(&other.qp_check));
    }
    for (m, name) in [(this, here), (other, there)] {
        if m.setup.fingerprint != m.fingerprint() {
            return Some(format!(
                "the fingerprint of {} does not match its sweep.json (the file was edited)",
                escape(name)
            ));
        }
    }
    None
}

fn short(hash: &str) -> String {
    format!("sha256 {}…", hash.get(..12).unwrap_or(hash))
}

fn count(n: usize) -> String {
    format!("{n} import{}", if n == 1 { "" } else { "s" })
}

/// Where each run of a sweep (or shard) stands in the order of its rows: variant by
/// variant, each over the shard's samples in order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    pub variants: usize,
    pub samples: usize,
    pub shard: Option<(usize, usize)>,
}

impl Layout {
    /// `(i - 1, n)` of the shard, `(0, 1)` for a whole sweep.
    fn split(&self) -> (usize, usize) {
        self.shard.map_or((0, 1), |(i, n)| (i - 1, n))
    }

    /// Samples of the shard.
    pub fn per_variant(&self) -> usize {
        let (r, n) = self.split();
        if self.samples > r { (self.samples - r).div_ceil(n) } else { 0 }
    }

    pub fn runs(&self) -> usize {
        self.variants.saturating_mul(self.per_variant())
    }

    /// The variant (by position) and the sample of run `j`.
    pub fn job(&self, j: usize) -> (usize, usize) {
        let (r, n) = self.split();
        let m = self.per_variant().max(1);
        (j / m, r + (j % m) * n)
    }

    /// The run of sample `sample` of variant `v`, when the shard has it.
    pub fn index(&self, v: usize, sample: usize) -> Option<usize> {
        let (r, n) = self.split();
        (v < self.variants && sample < self.samples && sample % n == r)
            .then(|| v * self.per_variant() + (sample - r) / n)
    }
}
