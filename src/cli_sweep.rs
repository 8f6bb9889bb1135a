//! `taskseq sweep` and `taskseq sweep merge` on the command line: output and exit codes.

use crate::cli::Out;
use crate::diag::RenderOptions;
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

pub fn run(
    mut s: Session,
    path: &str,
    opts: &SweepOptions,
    dir: Option<&str>,
    json: bool,
    render: RenderOptions,
    out: &mut Out,
) -> ExitCode {
    if let Err(e) = s.load_path(path) {
        out.stderr(&format!("error: cannot read `{path}`: {e}\n"));
        return ExitCode::from(2);
    }
    match sweep::run(&mut s, path, opts) {
        Ok(r) => report(&r, dir, json, out),
        Err(SweepError::Diagnostics(d)) => crate::cli::refused(&s, &d, render, out),
        Err(SweepError::Usage(m)) => {
            out.stderr(&format!("error: {m}\n"));
            ExitCode::from(2)
        }
    }
}

pub fn merge(dirs: &[String], dir: Option<&str>, json: bool, out: &mut Out) -> ExitCode {
    let parts: Result<Vec<SweepRun>, String> = dirs.iter().map(|d| output::read_dir(std::path::Path::new(d))).collect();
    match parts.and_then(|p| output::merge(&p)) {
        Ok(r) => report(&r, dir, json, out),
        Err(e) => {
            out.stderr(&format!("error: {e}\n"));
            ExitCode::from(2)
        }
    }
}

/// Prints the table (or JSON) and writes the folder.
/// Prints the table (or JSON) through `out` (a closed pipe is quiet, any other failure
/// exit 2) and writes the folder.
fn report(r: &SweepRun, dir: Option<&str>, json: bool, out: &mut Out) -> ExitCode {
    if let Some(dir) = dir {
        if let Err(e) = output::write_dir(r, std::path::Path::new(dir)) {
            out.stderr(&format!("error: cannot write the sweep into `{dir}`: {e}\n"));
            return ExitCode::from(2);
        }
    }
    let s = summary::summarize(r);
    let text = if json { output::summary_json(&s) + "\n" } else { summary::text(&s, r.manifest.shard) };
    out.stdout(&text);
    ExitCode::SUCCESS
}
