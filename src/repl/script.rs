//! The declaration side of a session: the loaded script and the declarations typed at the
//! prompt, checked together through the same [`Session`] as `taskseq run`.
//!
//! The script is read by `Session::load_path`, as `run` reads it. A synthetic root
//! (`<repl>`) beside it, in the script's folder, imports the script and then every accepted
//! input in order (a later settings block overrides an earlier one, as a script's
//! overrides `std.gantry`), so imports are rooted at the script's folder, with the same
//! sandbox and the same `--allow-import` folders as `run`. Each typed input is its own
//! source (`<input N>`, in that folder too), so its diagnostics point into the typed text.

use super::error::{Kind, ReplError};
use super::journal::Compiled;
use crate::diag::{self, Code, Diagnostic, Diagnostics, RenderOptions, Severity};
use crate::session::items::Item;
use crate::session::{Planned, Session};
use std::path::{Component, Path, PathBuf};

/// The largest script the REPL reads (a guard against `:load /dev/zero`): the limit
/// `taskseq run` reads a root script or an import up to (1 MiB).
pub fn max_file() -> u64 {
    crate::check::Limits::default().file_bytes
}

/// A size in bytes as the refusals say it: whole MiB when it is, otherwise KiB.
pub fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 20 && bytes.is_multiple_of(1 << 20) {
        format!("{} MiB", bytes >> 20)
    } else {
        format!("{} KiB", bytes.div_ceil(1 << 10))
    }
}

/// Whether `path` is a regular file the REPL may read: a FIFO, a device or a folder is
/// refused before anything opens it (opening a FIFO would wait for a writer).
pub fn readable(path: &Path) -> std::io::Result<()> {
    let m = std::fs::metadata(path)?;
    if !m.is_file() {
        let what = if m.is_dir() { "a folder" } else { "not a regular file (a FIFO, a device or a socket)" };
        return Err(std::io::Error::other(format!("refused: it is {what}")));
    }
    if m.len() > max_file() {
        return Err(std::io::Error::other(format!("refused: it is larger than {}", size_text(max_file()))));
    }
    Ok(())
}

/// `a/./b` → `a/b`, `a/x/../b` → `a/b` (a leading `..` stays): the name the checker gives
/// a file it reaches by an import, so that the script read by `load_path` and the script
/// the root imports are one source.
pub fn normalise(p: &str) -> String {
    let mut out = PathBuf::new();
    for c in Path::new(p).components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.components().next_back(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out.to_string_lossy().to_string()
}

/// The loaded script: its path (normalised, the name of its source) and its items.
#[derive(Clone, Debug)]
pub struct Base {
    pub path: String,
    pub items: Vec<Item>,
}

/// One accepted input.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Its source name: `<input N>` in the script's folder.
    pub name: String,
    pub text: String,
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, Default)]
pub struct Script {
    pub base: Option<Base>,
    /// Shared: every command copies the script for `:undo`, and a session may hold
    /// thousands of inputs.
    pub entries: Vec<std::sync::Arc<Entry>>,
}

/// The result of checking a script: the plan when it compiles, and every diagnostic.
pub struct Checked {
    pub planned: Option<Planned>,
    pub diags: Diagnostics,
}

impl Script {
    /// The script's folder as the checker names it (`""`: the working folder).
    pub fn dir(&self) -> String {
        let parent = self.base.as_ref().and_then(|b| Path::new(&b.path).parent().map(Path::to_path_buf));
        parent.map(|p| p.to_string_lossy().to_string()).unwrap_or_default()
    }

    /// The source name of a synthetic file (`<repl>`, `<input 3>`) in the script's folder.
    pub fn name_of(&self, file: &str) -> String {
        let dir = self.dir();
        if dir.is_empty() { file.to_string() } else { Path::new(&dir).join(file).to_string_lossy().to_string() }
    }

    pub fn root_name(&self) -> String {
        self.name_of(ROOT)
    }

    /// What the synthetic root imports: the script, then every input, relative to the
    /// script's folder.
    pub fn root_imports(&self) -> Result<Vec<String>, ReplError> {
        let mut parts = vec![];
        if let Some(b) = &self.base {
            parts.push(Path::new(&b.path).file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default());
        }
        parts.extend(self.entries.iter().map(|e| leaf(&e.name)));
        for p in &parts {
            if p.contains(['"', '\n', '\r', '\\']) {
                return Err(ReplError::new(
                    Kind::Io,
                    format!("cannot load `{}`: its name has a quote, a backslash or a newline", p.escape_debug()),
                )
                .help("rename the file, or copy it to a plain name"));
            }
        }
        Ok(parts)
    }

    /// Checks and compiles the whole script in `session`.
    pub fn check(&self, session: &mut Session) -> Result<Checked, ReplError> {
        let root = self.root_imports()?;
        session.load_imports(&self.root_name(), &root);
        Ok(match session.plan(None, &[]) {
            Ok(p) => Checked { diags: p.warnings.clone(), planned: Some(p) },
            Err(diags) => Checked { planned: None, diags },
        })
    }

    /// Compiles scenario actions (`push eZ`, `set eZ.gain = 0.5`) with the script as it
    /// stands, through the same check as a script's scenario: what `Runner::act` applies
    /// for a user's edit. `n` makes the name of the synthetic source unique.
    pub fn compile_actions(&self, session: &mut Session, actions: &[String], n: usize) -> Result<Compiled, ReplError> {
        if actions.is_empty() {
            return Ok(Compiled::default());
        }
        let file = format!("<edits {n}>");
        let mut text = String::from("scenario {\n");
        for a in actions {
            text.push_str(&format!("  at 0 s: {a}\n"));
        }
        text.push_str("}\n");
        let id = session.map.add(self.name_of(&file), text);
        let mut root = self.root_imports()?;
        root.push(file.clone());
        session.load_imports(&self.name_of("<repl edits>"), &root);
        let refused = |d: &Diagnostic| {
            ReplError::new(Kind::Value, format!("the edit is refused: {}", d.message))
                .help("`:help set` says what `:set` takes; `:stack` shows the tasks")
        };
        match session.plan(None, &[]) {
            Ok(p) => {
                let at: Vec<usize> =
                    p.value.scenario.iter().enumerate().filter(|(_, a)| a.span.file == id).map(|(i, _)| i).collect();
                if at.len() != actions.len() {
                    return Err(ReplError::new(Kind::Replay, "internal: an edit did not compile to one action")
                        .help("`:reset`, then make the edit again"));
                }
                Ok(Compiled::new(p, at))
            }
            Err(diags) => Err(match diags.0.iter().find(|d| d.is_error() && d.span.file == id) {
                Some(d) => refused(d),
                None => ReplError::new(Kind::Replay, "the script does not check with this edit")
                    .help("`:reset`, or `:undo` the last change"),
            }),
        }
    }
}

/// The last part of a source name (`<input 3>`).
fn leaf(name: &str) -> String {
    Path::new(name).file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| name.to_string())
}

/// Is this diagnostic the sandbox refusing an import (a path outside the allowed folders,
/// a symlink out, not a regular file, too large, too many)?
pub fn refused_import(d: &Diagnostic) -> bool {
    matches!(
        d.code,
        Code::ImportAbsolute
            | Code::ImportEscapes
            | Code::ImportOutside
            | Code::ImportNotFile
            | Code::ImportTooLarge
            | Code::ImportLimit
    )
}

/// A key that identifies a diagnostic across two checks (sources keep their names).
pub fn key(session: &Session, d: &Diagnostic) -> String {
    format!("{} {} {}", d.code.as_str(), d.message, session.map.locate(d.span))
}

/// The diagnostics of `now` that `before` did not have, errors and warnings apart.
pub fn fresh(session: &Session, now: &Diagnostics, before: &[String]) -> (Diagnostics, Diagnostics) {
    let (mut errors, mut warnings) = (Diagnostics::default(), Diagnostics::default());
    for d in &now.0 {
        if before.contains(&key(session, d)) {
            continue;
        }
        match d.severity() {
            Severity::Error => errors.push(d.clone()),
            Severity::Warning => warnings.push(d.clone()),
        }
    }
    (errors, warnings)
}

/// The diagnostics as `check` renders them, the synthetic files named as typed
/// (`<input 3>:1:17`, not `scripts/<input 3>:1:17`).
pub fn render(session: &Session, script: &Script, diags: &Diagnostics, opts: RenderOptions) -> String {
    let text = diag::render_all(&session.map, diags, opts);
    let dir = script.dir();
    if dir.is_empty() {
        return text;
    }
    let prefix = Path::new(&dir).join("<").to_string_lossy().to_string();
    text.replace(&prefix, "<")
}

/// The name of the synthetic root file.
pub const ROOT: &str = "<repl>";
