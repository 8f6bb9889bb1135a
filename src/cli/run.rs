//! `taskseq run`: the report, the trace, the exit code.

use super::fail::{fail, read_error, refused};
use super::{Ctx, Format, Out, QpArgs, signals};
use crate::diag;
use crate::output::{ForceHint, Incomplete, Output, TraceFile};
use crate::runtime::Outcome;
use crate::session::Session;
use std::process::ExitCode;

pub(super) struct RunArgs<'a> {
    pub(super) path: &'a str,
    pub(super) variant: Option<&'a str>,
    pub(super) format: Format,
    pub(super) trace: Option<&'a str>,
    pub(super) steps: Option<usize>,
    pub(super) qp: QpArgs,
}

pub(super) fn overrides(sets: &[String]) -> Result<Vec<(String, String)>, String> {
    sets.iter()
        .map(|s| match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
            _ => Err(format!("--set takes NAME=VALUE, got `{s}`")),
        })
        .collect()
}

pub(super) fn run(ctx: &Ctx, a: &RunArgs, sets: &[String], out: &mut Out) -> ExitCode {
    let overrides = match overrides(sets) {
        Ok(o) => o,
        Err(e) => return fail(out, e),
    };
    let mut s = ctx.session();
    if let Err(e) = s.load_path(a.path) {
        return read_error(out, a.path, &e);
    }
    let req = crate::session::Request {
        steps: a.steps,
        qp_check: a.qp.qp_check,
        resolution: a.qp.resolution,
        ..crate::session::Request::new(a.variant, &overrides)
    };
    // The plan in force: the run, its report and the trace header read the same settings.
    let planned = match s.plan_for(&req) {
        Ok(p) => p,
        Err(diags) => return refused(&s, &diags, ctx.opts, out),
    };
    if !planned.warnings.0.is_empty() {
        out.stderr(&diag::render_all(&s.map, &planned.warnings, ctx.opts));
    }
    let writer = Output::new(&s.input_paths());
    let trace = match a.trace.map(|p| TraceFile::create(&writer, std::path::Path::new(p), ctx.force, ForceHint::Flag)) {
        Some(Ok(t)) => Some(t),
        None => None,
        Some(Err(e)) => return fail(out, format!("the trace: {}", e.render())),
    };
    let header = crate::report::trace::header(&planned.value, a.path);
    let sink = match trace.as_ref().map(|t| t.sink(&header)).transpose() {
        Ok(sink) => sink,
        Err(e) => return fail(out, format!("cannot write the trace `{}`: {e}", a.trace.unwrap_or_default())),
    };
    let signals = signals::Signals::install();
    let run_opts = crate::runtime::RunOptions { stop: Some(signals.stop.clone()), ..Default::default() };
    let run = Session::run_plan(planned, &run_opts, sink);
    let mut code = ExitCode::from(u8::from(!run.passed()));
    let report = match a.format {
        Format::Text => Ok(crate::report::text(&s.map, &run.plan, &run.result, &run.expects)),
        Format::Json => crate::report::json(&s.map, &run.plan, &run.result, &run.expects).map(|j| j + "\n"),
    };
    if let Some(t) = trace {
        let why = incomplete(&run.result, &signals);
        let closed = t.close(why.as_ref());
        let p = crate::output::shown(std::path::Path::new(a.trace.unwrap_or_default()));
        if let Some(e) = &run.result.trace_error {
            code = fail(out, format!("cannot write the trace `{p}`: {e} (the rows before are kept)"));
        } else if let Err(e) = closed {
            code = fail(out, format!("the trace: {}", e.render()));
        }
    }
    match report {
        Ok(text) => out.stdout(&text),
        Err(e) => code = fail(out, format!("cannot write the report as JSON: {e}")),
    }
    match signals.exit_code() {
        Some(c) if run.result.outcome == Outcome::Interrupted => ExitCode::from(c),
        _ => code,
    }
}

/// Why a trace ends early, for its last line: a signal, a failed run, a write error.
fn incomplete(r: &crate::runtime::RunResult, signals: &signals::Signals) -> Option<Incomplete> {
    if let Some(e) = &r.trace_error {
        return Some(Incomplete { reason: "write_error", message: e.clone() });
    }
    match &r.outcome {
        Outcome::Interrupted => Some(Incomplete {
            reason: "interrupted",
            message: format!("{} after {} iterations", signals.name(), r.iterations),
        }),
        Outcome::Failed { reason, message, .. } => Some(Incomplete {
            reason: "failed",
            message: format!("failed[{}] ({}): {message}", reason.code(), reason.name()),
        }),
        _ => None,
    }
}
