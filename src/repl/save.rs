//! `:save PATH`: the state as a self-contained script that `taskseq run PATH` replays from
//! any folder — the loaded script's text with the session folded in: the settings typed at
//! the prompt merged into the script's own blocks, the other declarations after it, new
//! protections, and the user's edits as a scenario at the time each was made.
//!
//! The script's text is copied, not imported, so the saved file needs nothing beside it
//! but what the script itself imports: `std.…`, and files that `run` may read from the
//! saved file's folder (their paths are rewritten relative to it; a file it could not
//! read is a refusal that says where to save instead).

use super::error::{Kind, ReplError};
use super::journal::{Done, Edit};
use super::script::Script;
use crate::output::SAVED_MARK;
use crate::runtime::Runner;
use crate::session::Session;
use crate::session::items::{Item, Section, What};
use crate::source::Span;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// One settings section, merged over every input that wrote it.
#[derive(Debug)]
struct Merged {
    keyword: String,
    model: Option<String>,
    off: bool,
    fields: Vec<(String, String)>,
}

/// A time `it × dt` as written in a script: rounded to the nanosecond, shortest form
/// (`2.8`, not `2.8000000000000003`). The runner fires an action within 1e-9 s of its time.
pub fn seconds(it: usize, dt: f64) -> String {
    let t = ((it as f64 * dt) * 1e9).round() / 1e9;
    format!("{t}")
}

/// The saved text and the notes on what a script cannot say.
pub fn script(
    session: &Session,
    script: &Script,
    journal: &[Done],
    runner: &Runner,
    path: &str,
) -> Result<(String, Vec<String>), ReplError> {
    let plan = runner.plan();
    let s = runner.state();
    let mut notes = vec![];
    let from = script.base.as_ref().map(|b| format!(" from `{}`", b.path.escape_debug())).unwrap_or_default();
    let mut out = format!(
        "{SAVED_MARK}{from} at it {} (t {:.2} s); `taskseq run` on this file replays the session.\n",
        s.it,
        s.t()
    );
    let place = Place::new(path, &script.dir());
    // Every file the script reads besides itself must be readable from the saved file's
    // folder (the imports of its imports too).
    let own = script.base.as_ref().and_then(|b| std::fs::canonicalize(&b.path).ok());
    for p in session.input_paths() {
        if Some(&p) != own.as_ref() {
            place.reachable(&p)?;
        }
    }
    let mut sections = merged_sections(session, script);
    if let Some(base) = &script.base {
        let text = session.map.find(&base.path).and_then(|id| session.map.get(id)).map(|f| f.text.as_str());
        let text = text.unwrap_or("");
        out.push_str(&fold(session, text, &base.items, &mut sections, &place)?);
        if !out.ends_with('\n') {
            out.push('\n');
        }
    }
    let mut typed = vec![];
    for e in &script.entries {
        for item in &e.items {
            match &item.what {
                What::Section(_) => {}
                What::Import(Some((p, span))) => {
                    let text = session.map.snippet(item.span);
                    typed.push(rewrite(text, item.span, &[(*span, quoted(&place.import(p)?))]));
                }
                _ => typed.push(session.map.snippet(item.span).to_string()),
            }
        }
    }
    if !typed.is_empty() || !sections.is_empty() {
        out.push_str("\n// declared at the prompt\n");
    }
    for d in typed {
        let _ = writeln!(out, "{d}");
    }
    for m in &sections {
        let _ = writeln!(out, "{}", block(m, &[]));
    }
    // Protections: a script's `protect` holds from the start.
    let mut last_change: Vec<Option<(usize, bool)>> = vec![None; plan.tasks.len()];
    for d in journal {
        if let Done::Edit { it, edit: Edit::Protect(t, on) } = d {
            if let Some(i) = plan.tasks.iter().position(|x| &x.name == t) {
                last_change[i] = Some((*it, *on));
            }
        }
    }
    for (i, change) in last_change.iter().enumerate() {
        let Some((it, on)) = *change else { continue };
        let name = &plan.tasks[i].name;
        if on == plan.protected[i] {
            continue;
        }
        if !on {
            notes.push(format!("`:protect {name} off` is not saved: a script cannot lift the script's protect"));
        } else if !plan.stack.contains(&i) {
            notes.push(format!("`:protect {name}` is not saved: a script protects only tasks of its initial stack"));
        } else {
            let _ = writeln!(out, "protect {name}");
            if it > 0 {
                notes.push(format!("`:protect {name}` (made at it {it}) is saved as a protect from the start"));
            }
        }
    }
    // A declaration applied to the live run mid-run holds from the start of a script.
    for d in journal {
        if let Done::Applied { it, what } = d {
            notes.push(format!(
                "the {} applied to the live run at it {it} hold from the start here: `taskseq run` may differ from the session before it {it}",
                crate::diag::escape(what)
            ));
        }
    }
    let actions: Vec<String> = journal
        .iter()
        .filter_map(|d| match d {
            Done::Edit { it, edit } => edit.action().map(|a| format!("  at {} s: {a}", seconds(*it, plan.run.dt))),
            Done::Steps(_) | Done::Applied { .. } => None,
        })
        .collect();
    if !actions.is_empty() {
        out.push_str("\n// the edits of the session, at the iteration each was made\nscenario {\n");
        for a in actions {
            let _ = writeln!(out, "{a}");
        }
        out.push_str("}\n");
    }
    for n in &notes {
        let _ = writeln!(out, "// note: {n}");
    }
    Ok((out, notes))
}

/// The script's text with its imports rewritten for the saved file's folder and the
/// settings typed at the prompt folded into its blocks (those folded are taken out of
/// `sections`).
fn fold(
    session: &Session,
    text: &str,
    items: &[Item],
    sections: &mut Vec<Merged>,
    place: &Place,
) -> Result<String, ReplError> {
    let mut edits: Vec<(Span, String)> = vec![];
    for item in items {
        match &item.what {
            What::Import(Some((p, span))) => edits.push((*span, quoted(&place.import(p)?))),
            What::Section(sec) => {
                if let Some(pos) = sections.iter().position(|m| m.keyword == sec.keyword) {
                    let m = sections.remove(pos);
                    let own: Vec<(String, String)> =
                        sec.fields.iter().map(|(k, v)| (k.clone(), session.map.snippet(*v).to_string())).collect();
                    edits.push((item.span, block(&with_model(m, sec), if sec.off { &[] } else { &own })));
                }
            }
            _ => {}
        }
    }
    Ok(rewrite_file(text, edits))
}

/// The merged block keeps the script's model when the prompt named none.
fn with_model(mut m: Merged, sec: &Section) -> Merged {
    if m.model.is_none() {
        m.model = sec.model.clone();
    }
    m
}

/// `KEYWORD [MODEL] { … }` or `KEYWORD off`: `own` fields first (the script's), each
/// replaced by the merged value of the same key, then the merged fields that are new.
fn block(m: &Merged, own: &[(String, String)]) -> String {
    let model = m.model.as_ref().map(|n| format!(" {n}")).unwrap_or_default();
    if m.off {
        return format!("{}{model} off", m.keyword);
    }
    let mut fields: Vec<(String, String)> = own.to_vec();
    for (k, v) in &m.fields {
        match fields.iter_mut().find(|(key, _)| key == k) {
            Some(slot) => slot.1 = v.clone(),
            None => fields.push((k.clone(), v.clone())),
        }
    }
    let mut out = format!("{}{model} {{\n", m.keyword);
    for (k, v) in fields {
        let _ = writeln!(out, "  {k}: {v}");
    }
    out.push('}');
    out
}

/// The settings typed at the prompt, one per section: a later block overrides the fields
/// of an earlier one, `off` switches the section off (and a later block on again), as the
/// checker merges files.
fn merged_sections(session: &Session, script: &Script) -> Vec<Merged> {
    let mut sections: Vec<Merged> = vec![];
    for item in script.entries.iter().flat_map(|e| e.items.iter()) {
        let What::Section(s) = &item.what else { continue };
        let pos = match sections.iter().position(|m| m.keyword == s.keyword) {
            Some(p) => p,
            None => {
                sections.push(Merged { keyword: s.keyword.clone(), model: None, off: false, fields: vec![] });
                sections.len() - 1
            }
        };
        let m = &mut sections[pos];
        if let Some(model) = &s.model {
            m.model = Some(model.clone());
        }
        m.off = s.off;
        for (k, v) in &s.fields {
            let value = session.map.snippet(*v).to_string();
            match m.fields.iter_mut().find(|(key, _)| key == k) {
                Some(slot) => slot.1 = value,
                None => m.fields.push((k.clone(), value)),
            }
        }
    }
    sections
}

/// A file's text with some of its spans replaced.
fn rewrite_file(text: &str, mut edits: Vec<(Span, String)>) -> String {
    edits.sort_by_key(|(s, _)| s.start);
    let mut out = String::new();
    let mut at = 0usize;
    for (span, with) in edits {
        let (start, end) = (span.start as usize, span.end as usize);
        if start < at || end > text.len() || !text.is_char_boundary(start) || !text.is_char_boundary(end) {
            continue;
        }
        out.push_str(&text[at..start]);
        out.push_str(&with);
        at = end;
    }
    out.push_str(&text[at..]);
    out
}

/// An item's text (`whole` is its span) with spans inside it replaced.
fn rewrite(text: &str, whole: Span, edits: &[(Span, String)]) -> String {
    let shifted = edits
        .iter()
        .filter(|(s, _)| s.start >= whole.start && s.end <= whole.end)
        .map(|(s, w)| (Span::new(s.file, (s.start - whole.start) as usize, (s.end - whole.start) as usize), w.clone()))
        .collect();
    rewrite_file(text, shifted)
}

fn quoted(p: &str) -> String {
    format!("\"{p}\"")
}

/// Where the saved file goes, for the paths of its imports.
struct Place {
    /// The saved file's folder, as typed.
    dir: PathBuf,
    /// The folder the loaded script's relative imports start from.
    script_dir: PathBuf,
}

impl Place {
    fn new(path: &str, script_dir: &str) -> Place {
        let dir = Path::new(path).parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let script_dir = if script_dir.is_empty() { PathBuf::from(".") } else { PathBuf::from(script_dir) };
        Place { dir: dir.to_path_buf(), script_dir }
    }

    fn refuse(&self, why: String) -> ReplError {
        ReplError::new(Kind::Io, format!("cannot save a self-contained script in `{}`: {why}", self.dir.display()))
            .help("save in the script's folder (or a folder above it), where `taskseq run` may read what it imports")
    }

    /// `file` (resolved) relative to the saved file's folder, when it is inside it.
    fn reachable(&self, file: &Path) -> Result<PathBuf, ReplError> {
        let dir = std::fs::canonicalize(&self.dir).map_err(|e| self.refuse(format!("no such folder ({e})")))?;
        match file.strip_prefix(&dir) {
            Ok(rel) => Ok(rel.to_path_buf()),
            Err(_) => Err(self.refuse(format!(
                "the script reads `{}`, which a script there may not import (imports read the script's own folder tree)",
                crate::output::shown(file)
            ))),
        }
    }

    /// The path by which the saved file imports what the script imports as `p`: relative to
    /// the saved file's folder and inside it, as `taskseq run` requires.
    fn import(&self, p: &str) -> Result<String, ReplError> {
        let target = std::fs::canonicalize(self.script_dir.join(p))
            .map_err(|e| self.refuse(format!("the script imports `{p}`, which cannot be read ({e})")))?;
        let rel = self.reachable(&target)?;
        let text: Vec<String> = rel
            .components()
            .map(|c| match c {
                Component::Normal(n) => n.to_string_lossy().to_string(),
                c => c.as_os_str().to_string_lossy().to_string(),
            })
            .collect();
        let text = text.join("/");
        if text.contains(['"', '\n', '\r', '\\']) {
            return Err(
                self.refuse(format!("the path `{}` has a quote, a backslash or a newline", text.escape_debug()))
            );
        }
        Ok(text)
    }
}
