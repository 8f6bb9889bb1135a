//! `taskseq sweep`: the convergence domain, measured. The base script and the chosen
//! variants run on the same samples of what the script's `sweep { … }` varies, in
//! process and in parallel; each sample's result depends on nothing but the sample, so
//! the results are the same byte for byte whatever the number of threads or shards.

pub mod map;
pub mod output;
pub mod sample;
mod start;
pub mod summary;

use crate::compile::Plan;
use crate::compile::sweep::{SweepPlan, SweepTargetPlan};
use crate::diag::Diagnostics;
use crate::runtime::{Outcome, RunOptions};
use crate::session::{Planned, Session};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
}

/// Everything that identifies a sweep: what merged shards must agree on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub script: String,
    /// Axis names and the SI unit of their values.
    pub axes: Vec<(String, String)>,
    /// `base` for the script itself, then the variants.
    pub variants: Vec<String>,
    pub samples: usize,
    pub sampling: String,
    pub seed: u64,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<(usize, usize)>,
    /// `--resolution` and `--qp-check` when given (every run of the sweep had them).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resolution: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub qp_check: Option<String>,
}

/// One sample of one variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// A finished sweep (or shard of one).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    pub manifest: Manifest,
    pub rows: Vec<Row>,
}

/// Why a sweep could not start.
#[derive(Debug)]
pub enum SweepError {
    /// The script (or a variant) does not check, or declares no sweep.
    Diagnostics(Diagnostics),
    Usage(String),
}

/// Plans the base script and every variant, draws the samples, runs them all.
pub fn run(session: &mut Session, script: &str, opts: &SweepOptions) -> Result<SweepRun, SweepError> {
    let Drawn { base, spec, values } = draw(session, script, opts)?;
    // `--variant base` names the script itself, which always runs: `--variant base` alone
    // runs nothing beside it.
    let variants = if opts.variants.is_empty() {
        spec.variants.clone()
    } else {
        opts.variants.iter().filter(|v| *v != "base").cloned().collect()
    };
    let mut planned = vec![("base".to_string(), base.clone())];
    for v in &variants {
        let p = session.plan_with(Some(v), &opts.sets, &opts.vary).map_err(SweepError::Diagnostics)?;
        planned.push((v.clone(), p));
    }
    let total = values.len();
    let mine: Vec<usize> = match opts.shard {
        Some((i, k)) => (0..total).filter(|s| s % k == i - 1).collect(),
        None => (0..total).collect(),
    };
    let jobs: Vec<(usize, usize)> = (0..planned.len()).flat_map(|v| mine.iter().map(move |&s| (v, s))).collect();
    let bar = progress(opts.progress, jobs.len());
    let has_let = varies_a_let(&spec);
    let root = session.root_name();
    let allowed = session.allowed_imports().to_vec();
    let rows: Vec<Row> = jobs
        .par_iter()
        .map_init(
            || has_let.then(|| Session::reload(&root, &allowed)),
            |own, &(v, s)| {
                let (name, planned) = &planned[v];
                let row = one(own.as_mut(), name, planned, &spec, opts, s, &values[s]);
                bar.inc(1);
                row
            },
        )
        .collect();
    bar.finish_and_clear();
    let manifest = Manifest {
        script: script.to_string(),
        axes: spec.axes.iter().map(|a| (a.name.clone(), unit(a.dim).to_string())).collect(),
        variants: planned.iter().map(|(n, _)| n.clone()).collect(),
        samples: total,
        sampling: format!("{:?}", spec.sampling).to_lowercase(),
        seed: spec.seed,
        shard: opts.shard,
        resolution: opts.resolution.map(|r| r.name().to_string()),
        qp_check: opts.qp_check.map(|m| m.name().to_string()),
    };
    Ok(SweepRun { manifest, rows })
}

/// The base script's plan, its sweep (with the seed in force) and the values of every sample.
struct Drawn {
    base: Planned,
    spec: SweepPlan,
    values: Vec<Vec<f64>>,
}

fn draw(session: &mut Session, script: &str, opts: &SweepOptions) -> Result<Drawn, SweepError> {
    let base = session.plan_with(None, &opts.sets, &opts.vary).map_err(SweepError::Diagnostics)?;
    let Some(spec) = base.plan.sweep.clone() else {
        return Err(SweepError::Usage(format!(
            "`{script}` declares no sweep: add `sweep {{ … }}` to the script or give --vary 'NAME: VALUES'"
        )));
    };
    let n = opts.samples.unwrap_or(spec.samples);
    if n == 0 {
        return Err(SweepError::Usage("--samples must be at least 1".into()));
    }
    let spec = SweepPlan { seed: opts.seed.unwrap_or(spec.seed), ..spec };
    let values = sample::samples(&spec, n, &base_values(&base.plan, &spec));
    Ok(Drawn { base, spec, values })
}

/// One sample of a sweep, ready to run on its own (`taskseq sweep --replay K`): the plan
/// of `variant` (`base` for the script) with the sample's start and objects, and the
/// sample's values, one per axis, in SI units.
pub fn replay(
    session: &mut Session,
    script: &str,
    opts: &SweepOptions,
    variant: &str,
    index: usize,
) -> Result<(Planned, Vec<(String, f64)>), SweepError> {
    let Drawn { base, spec, values } = draw(session, script, opts)?;
    if index >= values.len() {
        return Err(SweepError::Usage(format!(
            "--replay {index}: the sweep has samples 0 to {}",
            values.len().saturating_sub(1)
        )));
    }
    let planned = if variant == "base" {
        base
    } else {
        session.plan_with(Some(variant), &opts.sets, &opts.vary).map_err(SweepError::Diagnostics)?
    };
    let values = &values[index];
    let mut own = varies_a_let(&spec).then(|| Session::reload(&session.root_name(), session.allowed_imports()));
    let named = spec.axes.iter().zip(values).map(|(a, v)| (a.name.clone(), *v)).collect();
    let plan = apply(own.as_mut(), variant, &planned, &spec, &opts.sets, &opts.vary, values)
        .map_err(|why| SweepError::Usage(format!("sample {index} is not run: {why}")))?;
    Ok((Planned { plan, ..planned }, named))
}

/// A sweep over a `let` re-checks each sample, in a session of its own.
fn varies_a_let(spec: &SweepPlan) -> bool {
    spec.axes.iter().any(|a| matches!(a.target, SweepTargetPlan::Let(_)))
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

/// The SI unit word of a dimension.
fn unit(d: crate::check::value::Dim) -> &'static str {
    use crate::check::value::Dim;
    match d {
        Dim::LENGTH => "m",
        Dim::ANGLE => "rad",
        Dim::TIME => "s",
        Dim::PIXEL => "px",
        _ => "",
    }
}

/// The script's value of every axis (what `within` and `normal` centre on).
fn base_values(plan: &Plan, spec: &SweepPlan) -> Vec<f64> {
    spec.axes
        .iter()
        .map(|a| match &a.target {
            SweepTargetPlan::Joint(j) => plan.start.get(*j).copied().unwrap_or(0.0),
            SweepTargetPlan::Camera(_) => 0.0,
            SweepTargetPlan::Object(i, c) => plan.objects.get(*i).map_or(0.0, |o| o.center[*c]),
            SweepTargetPlan::Let(_) => a.base.unwrap_or(0.0),
        })
        .collect()
}

/// Runs one sample of one variant.
#[allow(clippy::too_many_arguments)]
fn one(
    own: Option<&mut Session>,
    variant: &str,
    planned: &Planned,
    spec: &SweepPlan,
    opts: &SweepOptions,
    index: usize,
    values: &[f64],
) -> Row {
    let mut row = Row {
        variant: variant.to_string(),
        sample: index,
        values: values.to_vec(),
        outcome: "invalid".into(),
        reason: None,
        violated: vec![],
        iterations: 0,
        ok: false,
        qp_corrected: None,
    };
    let plan = match apply(own, variant, planned, spec, &opts.sets, &opts.vary, values) {
        Ok(p) => p,
        Err(why) => {
            row.reason = Some(why);
            return row;
        }
    };
    let start = plan.start.clone();
    let run =
        RunOptions { start: Some(start), qp_check: opts.qp_check, resolution: opts.resolution, ..Default::default() };
    let result = crate::runtime::run_with(plan.clone(), &run, None);
    row.iterations = result.iterations;
    row.qp_corrected = result.qp.as_ref().map(|q| q.corrected);
    row.outcome = result.outcome.name().to_string();
    if let Outcome::Failed { reason, .. } = &result.outcome {
        row.reason = Some(reason.name().to_string());
    }
    row.violated =
        plan.constraints.iter().zip(&result.violated).filter(|(_, v)| **v).map(|(c, _)| c.name.clone()).collect();
    row.ok = result.outcome == Outcome::Converged && row.violated.is_empty();
    row
}

/// The plan of one sample: the `let`s re-checked, objects moved, the start set.
fn apply(
    own: Option<&mut Session>,
    variant: &str,
    planned: &Planned,
    spec: &SweepPlan,
    sets: &[(String, String)],
    vary: &[String],
    values: &[f64],
) -> Result<Arc<Plan>, String> {
    let mut plan: Plan = match own {
        Some(session) => {
            let mut sets = sets.to_vec();
            for (a, v) in spec.axes.iter().zip(values) {
                if let SweepTargetPlan::Let(name) = &a.target {
                    sets.retain(|(n, _)| n != name);
                    sets.push((name.clone(), format!("{v:?} {}", unit(a.dim))));
                }
            }
            let variant = (variant != "base").then_some(variant);
            match session.plan_with(variant, &sets, vary) {
                Ok(p) => (*p.plan).clone(),
                Err(d) => return Err(format!("the sample does not check: {}", first_message(&d))),
            }
        }
        None => (*planned.plan).clone(),
    };
    let mut camera = [0.0; 6];
    let mut moved_camera = false;
    for (a, &v) in spec.axes.iter().zip(values) {
        match a.target {
            SweepTargetPlan::Joint(j) => plan.start[j] = v,
            SweepTargetPlan::Object(i, c) => plan.objects[i].center[c] = v,
            SweepTargetPlan::Camera(c) => {
                camera[c] = v;
                moved_camera = true;
            }
            SweepTargetPlan::Let(_) => {}
        }
    }
    if moved_camera {
        plan.start = start::camera_start(&plan, camera)?;
    }
    let (lo, hi) = (&plan.robot.q_min, &plan.robot.q_max);
    if let Some(j) = (0..plan.start.len()).find(|&j| plan.start[j] < lo[j] || plan.start[j] > hi[j]) {
        return Err(format!("joint {} starts outside its limits", j + 1));
    }
    start::in_view(&plan)?;
    start::goal_in_view(&plan)?;
    Ok(Arc::new(plan))
}

fn first_message(d: &Diagnostics) -> String {
    d.0.iter().find(|x| x.is_error()).map_or_else(|| "an error".into(), |x| x.message.clone())
}
