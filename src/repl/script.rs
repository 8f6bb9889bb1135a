//! The declaration side of a session: the loaded script and the declarations typed at the
//! prompt, checked together through the same [`Session`] as `taskseq check`.
//!
//! Each typed input is its own source (`<input N>`), so its diagnostics point into the
//! typed text; a synthetic root `<repl>` imports the script, then every accepted input in
//! order (a later settings block overrides an earlier one, as a script's overrides
//! `std.gantry`).

use super::error::{Kind, ReplError};
use crate::diag::{self, Diagnostic, Diagnostics, RenderOptions, Severity};
use crate::session::{Planned, Session};
use crate::syntax::ast::{Item, SectionBody};

/// The largest script the REPL reads (a guard against `import "/dev/zero"`).
pub const MAX_FILE: u64 = 8 << 20;

/// Reads regular files of at most [`MAX_FILE`] bytes: a device, a folder or a huge file is
/// an error, not a hang.
pub struct GuardedLoader;

impl crate::check::Loader for GuardedLoader {
    fn read_root(&self, path: &std::path::Path, limits: &crate::check::loader::Limits) -> std::io::Result<String> {
        readable(path)?;
        crate::check::FsLoader.read_root(path, limits)
    }

    fn read_import(
        &self,
        path: &std::path::Path,
        sandbox: &crate::check::loader::Sandbox,
        budget: u64,
    ) -> Result<String, crate::check::loader::Refusal> {
        crate::check::FsLoader.read_import(path, sandbox, budget)
    }
}

/// Whether `path` is a regular file the REPL may read.
pub fn readable(path: &std::path::Path) -> std::io::Result<()> {
    let m = std::fs::metadata(path)?;
    if !m.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    if m.len() > MAX_FILE {
        return Err(std::io::Error::other(format!("larger than {} MiB", MAX_FILE >> 20)));
    }
    Ok(())
}

/// The name of the synthetic root file.
pub const ROOT: &str = "<repl>";

/// One accepted input.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Its source name, `<input N>`.
    pub name: String,
    pub text: String,
}

#[derive(Clone, Debug, Default)]
pub struct Script {
    /// The script given on the command line or to `:load`, as typed.
    pub base: Option<String>,
    pub entries: Vec<Entry>,
}

/// The result of checking a script: the plan when it compiles, and every diagnostic.
pub struct Checked {
    pub planned: Option<Planned>,
    pub diags: Diagnostics,
}

impl Script {
    /// The text of the synthetic root: one import per part.
    pub fn root_text(&self) -> Result<String, ReplError> {
        let mut out = String::new();
        for p in self.base.iter().chain(self.entries.iter().map(|e| &e.name)) {
            if p.contains(['"', '\n']) {
                return Err(ReplError::new(Kind::Io, format!("cannot load `{p}`: its name has a quote or a newline"))
                    .help("rename the file, or copy it to a plain name"));
            }
            out.push_str(&format!("import \"{p}\"\n"));
        }
        Ok(out)
    }

    /// Checks and compiles the whole script in `session`.
    pub fn check(&self, session: &mut Session) -> Result<Checked, ReplError> {
        let root = self.root_text()?;
        session.load_text(ROOT, &root);
        Ok(match session.plan(None, &[]) {
            Ok(p) => Checked { diags: p.warnings.clone(), planned: Some(p) },
            Err(diags) => Checked { planned: None, diags },
        })
    }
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

pub fn render(session: &Session, diags: &Diagnostics, opts: RenderOptions) -> String {
    diag::render_all(&session.map, diags, opts)
}

/// What an input declares, in words (`task eP`, `transition`), for the acknowledgement.
pub fn declared(items: &[Item]) -> Vec<String> {
    items
        .iter()
        .map(|i| match i {
            Item::Import(_) => "an import".to_string(),
            Item::Let(l) => format!("constant {}", l.name.name),
            Item::Decl(d) => format!("{} {}", d.kind.word(), d.name.name),
            Item::Stack(_) => "the stack".into(),
            Item::Protect(_) => "a protect".into(),
            Item::Section(s) => match s.body {
                SectionBody::Off(_) => format!("{} off", s.keyword.name),
                _ => format!("{} settings", s.keyword.name),
            },
            Item::Scenario(_) => "a scenario".into(),
            Item::Expect(_) => "an expect".into(),
            Item::Variant(v) => format!("variant {}", v.name.name),
            Item::Sweep(_) => "a sweep".into(),
        })
        .collect()
}
