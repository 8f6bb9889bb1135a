//! `:save PATH`: the current state as a script that `taskseq run` replays — the loaded
//! script (imported), the declarations typed at the prompt (settings merged into one block
//! per section), new protections, and the user's edits as a scenario at the iteration each
//! was made.

use super::error::{Kind, ReplError};
use super::journal::{Done, Edit};
use super::script::Script;
use crate::runtime::Runner;
use crate::session::Session;
use crate::syntax::ast::{Item, SectionBody};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// One settings section, merged over every input that wrote it.
struct Merged {
    keyword: String,
    model: Option<String>,
    off: bool,
    fields: Vec<(String, String)>,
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
    let mut out = format!(
        "// Saved by `taskseq repl` at it {} (t {:.2} s); `taskseq run` on this file replays the session.\n",
        s.it,
        s.t()
    );
    if let Some(base) = &script.base {
        let _ = writeln!(out, "import \"{}\"", import_path(base, path)?);
    }
    let (decls, sections) = declarations(session, script);
    if !decls.is_empty() || !sections.is_empty() {
        out.push_str("\n// declared at the prompt\n");
    }
    for d in decls {
        let _ = writeln!(out, "{d}");
    }
    for m in sections {
        let model = m.model.map(|n| format!(" {n}")).unwrap_or_default();
        if m.off {
            let _ = writeln!(out, "{}{model} off", m.keyword);
        } else {
            let fields: Vec<String> = m.fields.iter().map(|(k, v)| format!("{k}: {v}")).collect();
            let _ = writeln!(out, "{}{model} {{ {} }}", m.keyword, fields.join(", "));
        }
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
    let actions: Vec<String> = journal
        .iter()
        .filter_map(|d| match d {
            Done::Edit { it, edit } => edit.action().map(|a| format!("  at {} s: {a}", *it as f64 * plan.run.dt)),
            Done::Steps(_) => None,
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

/// The declarations typed at the prompt, in order, and the settings sections merged.
fn declarations(session: &Session, script: &Script) -> (Vec<String>, Vec<Merged>) {
    let (mut decls, mut sections): (Vec<String>, Vec<Merged>) = (vec![], vec![]);
    for e in &script.entries {
        let Some(id) = session.map.find(&e.name) else { continue };
        let Ok(file) = crate::syntax::parse_file(id, &e.text) else { continue };
        for item in &file.items {
            let Item::Section(s) = item else {
                decls.push(session.map.snippet(item.span()).to_string());
                continue;
            };
            let pos = sections.iter().position(|m| m.keyword == s.keyword.name);
            let m = match pos {
                Some(p) => &mut sections[p],
                None => {
                    sections.push(Merged { keyword: s.keyword.name.clone(), model: None, off: false, fields: vec![] });
                    sections.last_mut().expect("just pushed")
                }
            };
            if let Some(model) = &s.model {
                m.model = Some(model.name.clone());
            }
            match &s.body {
                SectionBody::Off(_) => {
                    m.off = true;
                    m.fields.clear();
                }
                SectionBody::Fields(fields) => {
                    m.off = false;
                    for f in fields {
                        let value = session.map.snippet(f.value.span).to_string();
                        match m.fields.iter_mut().find(|(k, _)| *k == f.key.name) {
                            Some(slot) => slot.1 = value,
                            None => m.fields.push((f.key.name.clone(), value)),
                        }
                    }
                }
            }
        }
    }
    (decls, sections)
}

/// The base script's path as the saved file imports it: relative to the saved file's
/// folder when both resolve, absolute otherwise.
fn import_path(base: &str, saved: &str) -> Result<String, ReplError> {
    let io = |e: std::io::Error, what: &str| {
        ReplError::new(Kind::Io, format!("cannot save: {what}: {e}")).help("save into a folder that exists")
    };
    let base = std::fs::canonicalize(base).map_err(|e| io(e, &format!("cannot find `{base}`")))?;
    let dir = Path::new(saved).parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let dir = std::fs::canonicalize(dir).map_err(|e| io(e, &format!("no folder `{}`", dir.display())))?;
    let rel = relative(&dir, &base);
    let text = rel.to_string_lossy().to_string();
    if text.contains(['"', '\n']) {
        return Err(ReplError::new(Kind::Io, format!("cannot save: the path `{text}` has a quote or a newline"))
            .help("save elsewhere, or move the script to a plain path"));
    }
    Ok(text)
}

/// `to` relative to the folder `from` (both absolute).
fn relative(from: &Path, to: &Path) -> PathBuf {
    let (a, b): (Vec<Component>, Vec<Component>) = (from.components().collect(), to.components().collect());
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..a.len() {
        out.push("..");
    }
    for c in &b[common..] {
        out.push(c);
    }
    out
}
