//! `taskseq repl`: the terminal, or piped input.

use super::fail::fail;
use super::{Color, Out};
use crate::diag::RenderOptions;
use std::process::ExitCode;

/// `taskseq repl [FILE]`: rustyline on a terminal; piped input line by line, plain output.
/// Piped, the exit code is 1 when an input failed. Imports read the script's folder and
/// the `--allow-import` folders, as for `run`. `--force` makes every `:save` / `:trace` a
/// `:save!` / `:trace!`.
pub(super) fn repl(
    file: Option<&str>,
    echo: bool,
    color: Color,
    allow: &[std::path::PathBuf],
    force: bool,
    out: &mut Out,
) -> ExitCode {
    use std::io::IsTerminal;
    let tty = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let color = match color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => tty && std::env::var_os("NO_COLOR").is_none(),
    };
    let opts = RenderOptions { color, width: 100 };
    let mut r = crate::repl::Repl::new(opts);
    r.force(force);
    for d in allow {
        r.allow_import(d.clone());
    }
    let opened = match file {
        Some(path) => r.open_file(path),
        None => crate::repl::Reply { ok: true, ..Default::default() },
    };
    if tty {
        return match crate::repl::terminal::interactive(&mut r, &opened.text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(out, format!("the terminal failed: {e}")),
        };
    }
    let mut text = Vec::new();
    let piped = crate::repl::terminal::piped(&mut r, std::io::stdin().lock(), &mut text, echo);
    out.stdout(&opened.text);
    out.stdout(&String::from_utf8_lossy(&text));
    match piped {
        Ok(ok) => ExitCode::from(u8::from(!(ok && opened.ok))),
        Err(e) => fail(out, format!("cannot read the input: {e}")),
    }
}
