//! `taskseq check` and `taskseq fmt`.

use super::fail::{fail, read_error};
use super::{Ctx, Format, Out};
use crate::diag;
use crate::output::Output;
use std::process::ExitCode;

/// Checks every file: each readable one is reported in full, each unreadable one in one
/// error line; `--format json` prints one array of every diagnostic found.
pub(super) fn check(ctx: &Ctx, files: &[String], format: Format, out: &mut Out) -> ExitCode {
    let mut any_error = false;
    let mut unreadable = false;
    let mut json = vec![];
    for path in files {
        let mut s = ctx.session();
        if let Err(e) = s.load_path(path) {
            let _ = read_error(out, path, &e);
            unreadable = true;
            continue;
        }
        let diags = s.check_all();
        any_error |= diags.has_errors();
        match format {
            Format::Text => out.stderr(&diag::render_all(&s.map, &diags, ctx.opts)),
            Format::Json => json.extend(diags.0.iter().map(|d| diag::to_json(&s.map, d))),
        }
    }
    if format == Format::Json {
        match serde_json::to_string_pretty(&json) {
            Ok(text) => out.stdout(&(text + "\n")),
            Err(e) => return fail(out, format!("cannot write the diagnostics as JSON: {e}")),
        }
    }
    ExitCode::from(if unreadable { 2 } else { u8::from(any_error) })
}

pub(super) fn fmt(ctx: &Ctx, path: &str, write: bool, out: &mut Out) -> ExitCode {
    // Refused before reading: a FIFO would block, a device would never end.
    if path.is_empty() {
        return fail(out, "the path is empty: name the script to format".into());
    }
    if write && !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return fail(out, format!("cannot rewrite `{path}`: it is not a regular file"));
    }
    let mut s = ctx.session();
    if let Err(e) = s.load_path(path) {
        return read_error(out, path, &e);
    }
    match s.format() {
        Err(d) => {
            out.stderr(&diag::render(&s.map, &d, ctx.opts));
            ExitCode::from(1)
        }
        Ok(text) if write => match Output::default().rewrite(std::path::Path::new(path), text.as_bytes()) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => fail(out, e.render()),
        },
        Ok(text) => {
            out.stdout(&text);
            ExitCode::SUCCESS
        }
    }
}
