//! A sweep made ready to run: the plan in force of the base script and of every variant
//! (through [`Session::plan_for`]), the sampler, the manifest with its fingerprint; and
//! the plan of one sample (its `let`s re-checked, objects moved, its start set).

use super::manifest::{Manifest, Setup};
use super::sample::{SampleError, Sampler};
use super::{MAX_SAMPLES, SweepError, SweepOptions, start};
use crate::compile::Plan;
use crate::compile::sweep::{SweepPlan, SweepTargetPlan};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::session::{Planned, Request, Session};
use crate::vocab::{Dim, Word};
use std::sync::Arc;

/// A sweep ready to run.
pub struct Prepared {
    /// The sweep's manifest (sealed, no `incomplete` marker).
    pub manifest: Manifest,
    /// `base`, then each variant, with its plan in force.
    pub(super) planned: Vec<(String, Planned)>,
    pub(super) spec: SweepPlan,
    pub(super) sampler: Sampler,
    /// What every sample asks beside its own values.
    pub(super) request: Request,
    /// The loaded script (a worker re-checks a sample's `let`s in a session of its own).
    root: String,
    root_text: String,
    allowed: Vec<std::path::PathBuf>,
}

/// Plans the base script and every variant and draws nothing yet: the sizes are checked
/// (at most [`MAX_SAMPLES`] samples, every value finite) before anything is allocated.
pub fn prepare(session: &mut Session, script: &str, opts: &SweepOptions) -> Result<Prepared, SweepError> {
    if let Some(n) = opts.samples.filter(|&n| n > MAX_SAMPLES) {
        return Err(SweepError::Usage(format!(
            "--samples {n} is over the limit of {MAX_SAMPLES} samples: draw fewer, or sweeps of other seeds"
        )));
    }
    let request = Request {
        vary: opts.vary.clone(),
        qp_check: opts.qp_check,
        resolution: opts.resolution,
        ..Request::new(None, &opts.sets)
    };
    let base = session.plan_for(&request).map_err(SweepError::Diagnostics)?;
    let Some(spec) = base.value.sweep.clone() else {
        return Err(SweepError::Usage(format!(
            "`{script}` declares no sweep: add `sweep {{ … }}` to the script or give --vary 'NAME: VALUES'"
        )));
    };
    let n = opts.samples.unwrap_or(spec.samples);
    if n == 0 {
        return Err(SweepError::Usage("--samples must be at least 1".into()));
    }
    let spec = SweepPlan { seed: opts.seed.unwrap_or(spec.seed), ..spec };
    let sampler = Sampler::new(&spec, n, &base_values(&base.value, &spec), MAX_SAMPLES).map_err(|e| match e {
        SampleError::TooMany { samples, limit } => SweepError::Usage(format!(
            "the {} of this sweep has {samples} samples, over the limit of {limit}: give fewer --samples or shorter lists",
            spec.sampling.word()
        )),
        SampleError::NotFinite { axis, why } => {
            let at = spec.axes.get(axis).map(|a| a.span).unwrap_or_default();
            SweepError::Diagnostics(Diagnostics(vec![
                Diagnostic::new(Code::OutOfRange, at, why)
                    .label("a sample here would be infinite or not a number")
                    .help("sweep a range whose ends and width are finite numbers"),
            ]))
        }
    })?;
    // `--variant base` names the script itself, which always runs: `--variant base` alone
    // runs nothing beside it.
    let variants = if opts.variants.is_empty() {
        spec.variants.clone()
    } else {
        opts.variants.iter().filter(|v| *v != "base").cloned().collect()
    };
    let mut planned = vec![("base".to_string(), base)];
    for v in &variants {
        let req = Request { variant: Some(v.clone()), ..request.clone() };
        planned.push((v.clone(), session.plan_for(&req).map_err(SweepError::Diagnostics)?));
    }
    let manifest = Manifest {
        script: script.to_string(),
        axes: spec.axes.iter().map(|a| (a.name.clone(), unit(a.dim))).collect(),
        variants: planned.iter().map(|(n, _)| n.clone()).collect(),
        samples: sampler.len(),
        sampling: spec.sampling.word().to_string(),
        seed: spec.seed,
        draw: sampler.draw(),
        budgets: planned.iter().map(|(_, p)| p.value.run.max_steps).collect(),
        shard: opts.shard,
        resolution: opts.resolution.map(|r| r.name().to_string()),
        qp_check: opts.qp_check.map(|m| m.name().to_string()),
        setup: Setup::of(session, &opts.sets, &opts.vary),
        incomplete: None,
    }
    .seal();
    let root = session.root_name();
    let root_text = session.root().and_then(|r| session.map.get(r)).map(|f| f.text.clone()).unwrap_or_default();
    let allowed = session.allowed_imports().to_vec();
    Ok(Prepared { manifest, planned, spec, sampler, request, root, root_text, allowed })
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
    let p = prepare(session, script, opts)?;
    if index >= p.sampler.len() {
        return Err(SweepError::Usage(format!(
            "--replay {index}: the sweep has samples 0 to {}",
            p.sampler.len().saturating_sub(1)
        )));
    }
    let Some(v) = p.planned.iter().position(|(n, _)| n == variant) else {
        return Err(SweepError::Usage(format!("--replay: the sweep runs no variant `{variant}`")));
    };
    let values = p.sampler.at(index);
    let mut own = p.varies_a_let().then(|| p.worker());
    let named = p.spec.axes.iter().zip(&values).map(|(a, v)| (a.name.clone(), *v)).collect();
    let plan = p
        .apply(own.as_mut(), v, &values)
        .map_err(|why| SweepError::Usage(format!("sample {index} is not run: {why}")))?;
    Ok((Planned::new(plan, p.planned[v].1.warnings.clone()), named))
}

impl Prepared {
    /// A sweep over a `let` re-checks each sample, in a session of its own.
    pub(super) fn varies_a_let(&self) -> bool {
        self.spec.axes.iter().any(|a| matches!(a.target, SweepTargetPlan::Let(_)))
    }

    /// A session of the same script text, for a worker.
    pub(super) fn worker(&self) -> Session {
        let mut s = Session::new();
        for d in &self.allowed {
            s.allow_import(d.clone());
        }
        s.load_text(&self.root, &self.root_text);
        s
    }

    /// The plan of one sample of variant `v`: the `let`s re-checked, objects moved, the
    /// start set; or why the sample is not run.
    pub(super) fn apply(&self, own: Option<&mut Session>, v: usize, values: &[f64]) -> Result<Arc<Plan>, String> {
        let (variant, planned) = &self.planned[v];
        let mut plan: Plan = match own {
            Some(session) => {
                let mut req = self.request.clone();
                req.variant = (variant != "base").then(|| variant.clone());
                for (a, v) in self.spec.axes.iter().zip(values) {
                    if let SweepTargetPlan::Let(name) = &a.target {
                        req.sets.retain(|(n, _)| n != name);
                        req.sets.push((name.clone(), quantity(*v, a.dim)));
                    }
                }
                match session.plan_for(&req) {
                    Ok(p) => (*p.value).clone(),
                    Err(d) => return Err(format!("the sample does not check: {}", first_message(&d))),
                }
            }
            None => (*planned.value).clone(),
        };
        let mut camera = [0.0; 6];
        let mut moved_camera = false;
        for (a, &v) in self.spec.axes.iter().zip(values) {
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
}

/// The SI unit of a dimension, as the manifest records it (`m`, `rad`, `s^-1`; `` for none).
fn unit(d: Dim) -> String {
    if d.is_none() { String::new() } else { d.to_string() }
}

/// A value of dimension `d` in SI units, as an expression of the language: `0.3 m`,
/// `0.5 / 1 s` (a rate), `0.1 * 1 m / 1 s` (a speed). Multiplying and dividing by 1 keeps
/// the value exact.
fn quantity(v: f64, d: Dim) -> String {
    let mut text = format!("{v:?}");
    for (e, u) in [(d.length, "m"), (d.angle, "rad"), (d.time, "s"), (d.pixel, "px")] {
        let op = if e > 0 { "*" } else { "/" };
        for _ in 0..e.unsigned_abs() {
            text.push_str(&format!(" {op} 1 {u}"));
        }
    }
    text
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

fn first_message(d: &Diagnostics) -> String {
    d.0.iter().find(|x| x.is_error()).map_or_else(|| "an error".into(), |x| x.message.clone())
}
