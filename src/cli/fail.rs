//! How a command fails: one error line, or a script's diagnostics; and the exit code.

use super::Out;
use crate::diag::{self, RenderOptions};
use crate::session::Session;
use std::process::ExitCode;

/// One error line (and its help lines); text a user controls in it is escaped, so no
/// message sends the terminal an escape sequence.
pub(super) fn fail(out: &mut Out, line: String) -> ExitCode {
    out.stderr(&format!("error: {}\n", diag::escape_lines(&line)));
    ExitCode::from(2)
}

/// Prints the diagnostics of a script that cannot run: exit 2 when the command line was at
/// fault (an unknown variant, a bad `--set`), 1 when the script was.
pub(super) fn refused(s: &Session, diags: &diag::Diagnostics, opts: RenderOptions, out: &mut Out) -> ExitCode {
    out.stderr(&diag::render_all(&s.map, diags, opts));
    let usage = diags.0.iter().any(|d| matches!(d.code, diag::Code::UnknownVariant | diag::Code::BadOverride));
    ExitCode::from(if usage { 2 } else { 1 })
}

pub(super) fn read_error(out: &mut Out, path: &str, e: &std::io::Error) -> ExitCode {
    fail(out, format!("cannot read `{path}`: {e}"))
}
