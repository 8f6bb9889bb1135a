//! `taskseq sweep` and `taskseq sweep merge` on the command line: output and exit codes.

use crate::cli::Out;
use crate::diag::RenderOptions;
use crate::output::{ForceHint, Output};
use crate::session::Session;
use crate::sweep::{self, SweepError, SweepOptions, SweepRun, output, summary};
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

/// Where a sweep's results go: the folder (`--out`), JSON or text, and `--force`.
#[derive(Clone, Copy)]
pub struct Dest<'a> {
    pub dir: Option<&'a str>,
    pub json: bool,
    pub force: bool,
}

pub fn run(
    mut s: Session,
    path: &str,
    opts: &SweepOptions,
    dest: Dest,
    render: RenderOptions,
    out: &mut Out,
) -> ExitCode {
    if let Err(e) = s.load_path(path) {
        out.stderr(&format!("error: cannot read `{path}`: {e}\n"));
        return ExitCode::from(2);
    }
    match sweep::run(&mut s, path, opts) {
        Ok(r) => report(&r, dest, &Output::new(&s.input_paths()), out),
        Err(SweepError::Diagnostics(d)) => crate::cli::refused(&s, &d, render, out),
        Err(SweepError::Usage(m)) => {
            out.stderr(&format!("error: {m}\n"));
            ExitCode::from(2)
        }
    }
}

pub fn merge(dirs: &[String], dir: Option<&str>, json: bool, force: bool, out: &mut Out) -> ExitCode {
    let parts: Result<Vec<SweepRun>, String> = dirs.iter().map(|d| output::read_dir(std::path::Path::new(d))).collect();
    match parts.and_then(|p| output::merge(&p)) {
        Ok(r) => report(&r, Dest { dir, json, force }, &Output::default(), out),
        Err(e) => {
            out.stderr(&format!("error: {e}\n"));
            ExitCode::from(2)
        }
    }
}

/// Writes the folder through the one writer, then prints the table (or JSON) through `out`
/// (a closed pipe is quiet, any other failure exit 2).
fn report(r: &SweepRun, dest: Dest, writer: &Output, out: &mut Out) -> ExitCode {
    if let Some(dir) = dest.dir {
        let written = writer
            .folder(std::path::Path::new(dir), dest.force, ForceHint::Flag)
            .and_then(|mut f| output::write_dir(r, &mut f));
        if let Err(e) = written {
            out.stderr(&format!("error: the sweep: {}\n", e.render()));
            return ExitCode::from(2);
        }
    }
    let s = summary::summarize(r);
    let text = if dest.json { output::summary_json(&s) + "\n" } else { summary::text(&s, r.manifest.shard) };
    out.stdout(&text);
    ExitCode::SUCCESS
}
