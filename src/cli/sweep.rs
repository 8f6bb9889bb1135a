//! `taskseq sweep`, `--replay` and `taskseq sweep merge` on the command line: output, interruption,
//! `--resume`, and exit codes.

use super::fail::{read_error, refused};
use super::run::overrides;
use super::{Ctx, Format, Out, SweepArgs, signals};
use crate::diag::RenderOptions;
use crate::output::{Folder, ForceHint, Output, shown};
use crate::session::Session;
use crate::sweep::manifest::differs;
use crate::sweep::output::{Report, summary_json};
use crate::sweep::rows::{self, Rows};
use crate::sweep::{self, Manifest, SweepError, SweepOptions, merge, summary};
use std::path::Path;
use std::process::ExitCode;

/// `I/N` with 1 ≤ I ≤ N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard takes I/N with 1 ≤ I ≤ N, got `{s}`");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Where a sweep's results go: the folder (`--out`), JSON or text, `--force`, and the
/// folder of an interrupted sweep to complete (`--resume`).
#[derive(Clone, Copy)]
pub struct Dest<'a> {
    pub dir: Option<&'a str>,
    pub json: bool,
    pub force: bool,
    pub resume: Option<&'a str>,
}

/// How a sweep command ended.
pub enum Ended {
    Code(ExitCode),
    /// Stopped by a signal before every run finished (the caller exits 130 or 143).
    Interrupted,
}

fn fail(out: &mut Out, m: &str) -> Ended {
    out.stderr(&format!("error: {}\n", crate::diag::escape_lines(m)));
    Ended::Code(ExitCode::from(2))
}

pub fn run(mut s: Session, path: &str, opts: &SweepOptions, dest: Dest, render: RenderOptions, out: &mut Out) -> Ended {
    if let Err(e) = s.load_path(path) {
        return fail(out, &format!("cannot read `{path}`: {e}"));
    }
    let prepared = match sweep::prepare(&mut s, path, opts) {
        Ok(p) => p,
        Err(SweepError::Diagnostics(d)) => return Ended::Code(refused(&s, &d, render, out)),
        Err(SweepError::Usage(m) | SweepError::Rows(m)) => return fail(out, &m),
    };
    let mut previous = match dest.resume.map(|d| previous(Path::new(d), &prepared.manifest)).transpose() {
        Ok(p) => p,
        Err(m) => return fail(out, &m),
    };
    let writer = Output::new(&s.input_paths());
    let dir = dest.dir.or(dest.resume);
    let open = |d: &str| writer.folder(Path::new(d), &crate::sweep::output::FILES, dest.force, ForceHint::Flag);
    let folder = match dir.map(open).transpose() {
        Ok(f) => f,
        Err(e) => return fail(out, &format!("the sweep: {}", e.render())),
    };
    let mut report = match Report::new(&prepared.manifest, folder.as_ref()) {
        Ok(r) => r,
        Err(e) => return fail(out, &format!("the sweep: {}", e.render())),
    };
    let ended = match prepared.run(previous.as_mut(), opts, &mut report) {
        Ok(e) => e,
        Err(SweepError::Rows(m) | SweepError::Usage(m)) => return fail(out, &m),
        Err(SweepError::Diagnostics(d)) => return Ended::Code(refused(&s, &d, render, out)),
    };
    let mut manifest = prepared.manifest.clone();
    if !ended.complete() {
        let reason = "interrupted".to_string();
        manifest.incomplete = Some(sweep::Incomplete { runs: ended.runs, of: ended.of, reason });
    }
    if let Err(code) = finish(report, &manifest, folder, dest.json, out) {
        return Ended::Code(code);
    }
    if ended.complete() {
        return Ended::Code(ExitCode::SUCCESS);
    }
    let kept = match dir {
        Some(d) => format!(
            "they are in `{}`, marked incomplete; to finish the sweep, run the same command with `--resume {}`",
            shown(Path::new(d)),
            shown(Path::new(d))
        ),
        None => "nothing was kept: give --out DIR to keep the finished runs and --resume DIR later".to_string(),
    };
    out.stderr(&format!("interrupted: {} of {} runs finished; {kept}\n", ended.runs, ended.of));
    Ended::Interrupted
}

/// The rows of the sweep in `dir`, when it is an earlier run of the same sweep.
fn previous(dir: &Path, want: &Manifest) -> Result<Rows, String> {
    let name = format!("`{}`", shown(dir));
    let had = rows::manifest(dir)?;
    if had.shard != want.shard {
        let part = |s: Option<(usize, usize)>| s.map_or("the whole sweep".into(), |(i, n)| format!("shard {i}/{n}"));
        return Err(format!(
            "--resume {name}: the folder holds {}, this command asks for {}",
            part(had.shard),
            part(want.shard)
        ));
    }
    if let Some(what) = differs(want, &had, "this command", &name) {
        return Err(format!("--resume {name}: the folder holds a sweep of another setup: {what}"));
    }
    Rows::open(dir, &had)
}

pub fn merge(dirs: &[String], dir: Option<&str>, json: bool, force: bool, out: &mut Out) -> ExitCode {
    let fail = |out: &mut Out, m: &str| {
        out.stderr(&format!("error: {}\n", crate::diag::escape_lines(m)));
        ExitCode::from(2)
    };
    let parts = match merge::open(dirs) {
        Ok(p) => p,
        Err(e) => return fail(out, &e),
    };
    // The shards' folders are inputs: the merge may not be written over one of them.
    let writer = Output::new(&dirs.iter().map(std::path::PathBuf::from).collect::<Vec<_>>());
    let folder = match dir
        .map(|d| writer.folder(Path::new(d), &crate::sweep::output::FILES, force, ForceHint::Flag))
        .transpose()
    {
        Ok(f) => f,
        Err(e) => return fail(out, &e.render()),
    };
    let mut report = match Report::new(&parts.manifest, folder.as_ref()) {
        Ok(r) => r,
        Err(e) => return fail(out, &e.render()),
    };
    let merged = match parts.merge(&mut report) {
        Ok(m) => m,
        Err(e) => return fail(out, &e),
    };
    if let Err(code) = finish(report, &merged.manifest, folder, json, out) {
        return code;
    }
    if !merged.ended.complete() {
        let parts: Vec<String> = merged
            .incomplete
            .iter()
            .map(|(n, i)| format!("{} ({} of {} runs)", crate::diag::escape(n), i.runs, i.of))
            .collect();
        let missing: Vec<String> = merged.missing.iter().map(|(v, s)| format!("{s} of {v}")).collect();
        let more = if merged.ended.of - merged.ended.runs > missing.len() { ", …" } else { "" };
        let resume = match dir {
            Some(d) => {
                format!("`taskseq sweep FILE --resume {}` with the sweep's options completes it", shown(Path::new(d)))
            }
            None => "resume each incomplete part with `--resume DIR` and merge again".into(),
        };
        out.stderr(&format!(
            "warning: the merged sweep is incomplete: {} of {} runs (samples {}{more} missing); incomplete parts: {}; {resume}\n",
            merged.ended.runs,
            merged.ended.of,
            missing.join(", "),
            parts.join(", ")
        ));
    }
    ExitCode::SUCCESS
}

/// Writes the folder's last files, then prints the table (or JSON) through `out` (a closed
/// pipe is quiet, any other failure exit 2).
fn finish(
    report: Report,
    manifest: &Manifest,
    mut folder: Option<Folder>,
    json: bool,
    out: &mut Out,
) -> Result<(), ExitCode> {
    let written =
        report.finish(manifest, folder.as_mut()).and_then(|s| folder.map(Folder::finish).transpose().map(|_| s));
    let s = match written {
        Ok(s) => s,
        Err(e) => {
            out.stderr(&format!("error: the sweep: {}\n", crate::diag::escape_lines(&e.render())));
            return Err(ExitCode::from(2));
        }
    };
    let text = if json { summary_json(&s) + "\n" } else { summary::text(&s, manifest.shard) };
    out.stdout(&text);
    Ok(())
}

pub(super) fn sweep(ctx: &Ctx, a: SweepArgs, out: &mut Out) -> ExitCode {
    let Some(file) = a.file else {
        return super::fail::fail(out, "taskseq sweep needs a script (or `taskseq sweep merge DIR...`)".into());
    };
    let sets = match overrides(&a.sets) {
        Ok(s) => s,
        Err(e) => return super::fail::fail(out, e),
    };
    let shard = match a.shard.as_deref().map(parse_shard).transpose() {
        Ok(s) => s,
        Err(e) => return super::fail::fail(out, e),
    };
    let sweep_opts = crate::sweep::SweepOptions {
        samples: a.samples,
        variants: a.variants,
        seed: a.seed,
        shard,
        vary: a.vary,
        sets,
        progress: true,
        qp_check: a.qp.qp_check,
        resolution: a.qp.resolution,
        stop: None,
    };
    if let Some(k) = a.replay {
        return replay(ctx, &file, &sweep_opts, k, a.format, out);
    }
    // SIGINT/SIGTERM: the runs in flight finish, the finished ones are written (exit 130/143).
    let signals = signals::Signals::install();
    let sweep_opts = crate::sweep::SweepOptions { stop: Some(signals.stop.clone()), ..sweep_opts };
    let dest =
        Dest { dir: a.out.as_deref(), json: a.format == Format::Json, force: ctx.force, resume: a.resume.as_deref() };
    match run(ctx.session(), &file, &sweep_opts, dest, ctx.opts, out) {
        Ended::Code(c) => c,
        Ended::Interrupted => ExitCode::from(signals.exit_code().unwrap_or(130)),
    }
}

/// `taskseq sweep FILE --replay K`: one sample's start, then its run's report.
fn replay(
    ctx: &Ctx,
    file: &str,
    opts: &crate::sweep::SweepOptions,
    k: usize,
    format: Format,
    out: &mut Out,
) -> ExitCode {
    let mut s = ctx.session();
    if let Err(e) = s.load_path(file) {
        return read_error(out, file, &e);
    }
    let variant = opts.variants.first().map_or("base", String::as_str);
    let (planned, values) = match crate::sweep::replay(&mut s, file, opts, variant, k) {
        Ok(r) => r,
        Err(crate::sweep::SweepError::Diagnostics(d)) => return refused(&s, &d, ctx.opts, out),
        Err(crate::sweep::SweepError::Usage(m) | crate::sweep::SweepError::Rows(m)) => {
            return super::fail::fail(out, m);
        }
    };
    // The plan in force: `--qp-check`, `--resolution` and the sample's start are applied.
    let run_opts = crate::runtime::RunOptions::default();
    let start = crate::report::start_line(&planned.value);
    let run = Session::run_plan(planned, &run_opts, None);
    let code = ExitCode::from(u8::from(!run.passed()));
    match format {
        Format::Text => {
            let axes: Vec<String> = values.iter().map(|(n, v)| format!("{n} = {v}")).collect();
            out.stdout(&format!("sample {k} of {variant}: {}\nstart: {start}\n", axes.join(", ")));
            out.stdout(&crate::report::text(&s.map, &run.plan, &run.result, &run.expects));
        }
        Format::Json => match crate::report::json(&s.map, &run.plan, &run.result, &run.expects) {
            Ok(j) => out.stdout(&(j + "\n")),
            Err(e) => return super::fail::fail(out, format!("cannot write the report as JSON: {e}")),
        },
    }
    code
}
