//! The files the REPL writes — `:save`, `:trace`, the history — all through
//! [`crate::output`]: never over a script the session loaded or one of its imports, never
//! through a symlink, never to a FIFO or anything but a regular file, atomically, and over
//! an existing file taskseq did not write only when asked (`:save!`, `:trace!`).

use super::engine::{Out, Repl};
use super::error::{Kind, ReplError};
use crate::diag::escape;
use crate::output::{ForceHint, Incomplete, Kind as Written, OutputError, TraceFile, shown};
use crate::runtime::{Outcome, Runner};
use std::os::unix::fs::MetadataExt;
use std::path::Path;

/// A trace being written: its rows stream into a temporary file, renamed over the target
/// when the trace is closed (`:trace off`, another `:trace`, `:quit`, or a change of the
/// run its rows can no longer follow in order: `:reset`, `:undo` back in time, `:load`, a
/// new plan with another header).
pub struct Trace {
    /// The path as typed.
    pub path: String,
    file: TraceFile,
    /// The header's JSON: the rows go on with another runner only under the same header.
    header: String,
}

/// Why a trace was cut before the run's end: the last line of the file says so.
fn interrupted(message: impl Into<String>) -> Incomplete {
    Incomplete { reason: "interrupted", message: message.into() }
}

/// The header of a trace of `runner`'s plan, as its first line shows it.
fn header_of(runner: &Runner, script: &str) -> String {
    serde_json::to_string(&crate::report::trace::header(runner.plan(), script)).unwrap_or_default()
}

/// A refusal or an I/O failure of the output module, as a REPL error: the output error's
/// own help when it has one (a FIFO, a folder, a file taskseq did not write …); a help
/// about the folder only when the system refused the write.
fn io(e: OutputError) -> ReplError {
    let help = match (&e, e.help_text()) {
        (_, Some(h)) => Some(h.to_string()),
        (OutputError::Io { .. }, None) => Some("the folder must exist and be writable".to_string()),
        (OutputError::Refused { .. } | OutputError::Kept { .. }, None) => None,
    };
    let err = ReplError::new(Kind::Io, e.to_string());
    match help {
        Some(h) => err.help(h),
        None => err,
    }
}

impl Repl {
    /// Protects every file the session read now (a typed import adds one).
    fn protect_inputs(&mut self) {
        self.output.protect(&self.session.input_paths());
    }

    /// `:save PATH` (`force`: `:save!`, or the session's `--force`): the state as a
    /// self-contained script. Refused at the path of the trace being written, which its
    /// close would replace.
    pub(super) fn save(&mut self, path: &str, force: bool) -> Out {
        self.not_the_trace(path, "`:save`")?;
        let force = force || self.force;
        let runner = self.need_runner()?;
        let (text, notes) = super::save::script(&self.session, &self.state.script, &self.state.journal, runner, path)?;
        self.protect_inputs();
        self.output
            .write(Path::new(path), Written::SavedScript, force, ForceHint::Bang("save"), text.as_bytes())
            .map_err(io)?;
        let mut out = format!("saved to {}\n", shown(Path::new(path)));
        for n in notes {
            out += &format!("note: {n}\n");
        }
        Ok(out)
    }

    /// `:trace PATH` (`force`: `:trace!`) or `:trace off`.
    pub(super) fn set_trace(&mut self, path: &str, force: bool) -> Out {
        if path == "off" && !force {
            return self.end_trace("`:trace off`").unwrap_or_else(|| Ok("no trace was being written\n".into()));
        }
        self.not_the_trace(path, "another `:trace`")?;
        let force = force || self.force;
        let runner = self.need_runner()?;
        let plan = runner.plan().clone();
        self.protect_inputs();
        let file = TraceFile::create(&self.output, Path::new(path), force, ForceHint::Bang("trace")).map_err(io)?;
        let script = self.state.script.base.as_ref().map_or(super::script::ROOT, |b| b.path.as_str());
        let header = crate::report::trace::header(&plan, script);
        let sink = file.sink(&header).map_err(|e| {
            ReplError::new(Kind::Io, format!("cannot write the trace `{}`: {e}", shown(Path::new(path))))
                .help("the folder must exist and be writable")
        })?;
        let header = serde_json::to_string(&header).unwrap_or_default();
        let mut out = self.close_trace("another `:trace`").unwrap_or_default();
        if let Some(r) = self.state.runner.as_mut() {
            r.set_sink(Some(sink));
        }
        self.trace = Some(Trace { path: path.to_string(), file, header });
        out += &format!(
            "tracing every following iteration to {} (written when the trace is closed)\n",
            shown(Path::new(path))
        );
        Ok(out)
    }

    /// Refuses `what` at `path` when the trace being written goes there: the trace's close
    /// would replace it (another spelling of the path is caught by its folder and name).
    fn not_the_trace(&self, path: &str, what: &str) -> Result<(), ReplError> {
        let Some(trace) = &self.trace else { return Ok(()) };
        if !same_target(Path::new(path), Path::new(&trace.path)) {
            return Ok(());
        }
        let shown_path = shown(Path::new(path));
        Err(ReplError::new(
            Kind::Io,
            format!("cannot write `{shown_path}`: the trace being written goes there, and its close would replace it"),
        )
        .help(format!("`:trace off` first (the trace is then in `{shown_path}`), or choose another path for {what}")))
    }

    /// Ends the trace being written, if one is: its end (the outcome, when the run is over;
    /// otherwise a last `incomplete` line saying it was cut by `cut`), flushed and renamed
    /// into place. What it printed, or `None` when there was no trace.
    pub(super) fn close_trace(&mut self, cut: &str) -> Option<String> {
        self.end_trace(cut).map(|r| r.unwrap_or_else(|e| e.render()))
    }

    /// [`Repl::close_trace`], its failure as an error (`:trace off` replies with it): a
    /// trace that could not be put in place (lost, or kept beside a file that appeared at
    /// its path, [`OutputError::Kept`]).
    pub(super) fn end_trace(&mut self, cut: &str) -> Option<Out> {
        let trace = self.trace.take()?;
        let incomplete = match self.state.runner.as_mut() {
            Some(r) => finish_sink(r, cut),
            None => Some(interrupted(format!("the run stopped before its end: {cut}"))),
        };
        let shown_path = shown(Path::new(&trace.path));
        Some(match (trace.file.close(incomplete.as_ref()), &incomplete) {
            (Ok(()), None) => Ok(format!("trace to {shown_path} closed\n")),
            (Ok(()), Some(why)) => {
                Ok(format!("trace to {shown_path} closed, incomplete ({}): {}\n", why.reason, escape(&why.message)))
            }
            (Err(e @ OutputError::Kept { .. }), _) => Err(io(e)),
            (Err(e), _) => Err(ReplError::new(Kind::Io, format!("the trace to {shown_path} is lost: {e}"))
                .help(e.help_text().unwrap_or("the folder must exist and be writable").to_string())),
        })
    }

    /// The trace goes on with `next` (a reset, an undo, a new plan) instead of the runner in
    /// force when its rows stay in order under its header: the same header and an
    /// iteration that does not go back. Otherwise it ends here, incomplete because of
    /// `why`; what was said about it.
    pub(super) fn hand_over_trace(&mut self, next: &mut Runner, script: &str, why: &str) -> String {
        let Some(trace) = &self.trace else { return String::new() };
        let it = self.state.runner.as_ref().map_or(0, |r| r.state().it);
        let next_it = next.state().it;
        if next_it >= it && header_of(next, script) == trace.header {
            if let Some(s) = self.state.runner.as_mut().and_then(Runner::take_sink) {
                next.set_sink(Some(s));
            }
            return String::new();
        }
        let why = if next_it < it {
            format!("{why} (its iteration went back from {it} to {next_it})")
        } else {
            format!("{why} (its header changed)")
        };
        let mut out = self.close_trace(&why).unwrap_or_default();
        out += "  (`:trace PATH` starts a new trace of the run from here)\n";
        out
    }

    /// The trace goes on with the runner in force, carried onto a new plan, while its rows
    /// stay under its header; otherwise it ends here, incomplete because of `why`.
    pub(super) fn trace_follows(&mut self, script: &str, why: &str) -> String {
        let (Some(trace), Some(runner)) = (&self.trace, &self.state.runner) else { return String::new() };
        if header_of(runner, script) == trace.header {
            return String::new();
        }
        let mut out = self.close_trace(&format!("{why} (its header changed)")).unwrap_or_default();
        out += "  (`:trace PATH` starts a new trace of the run from here)\n";
        out
    }

    /// Protects every input of the session (a typed import or a `:load` adds some) and,
    /// when the trace being written is now one of them, stops it without writing it: its
    /// temporary file is removed and its target left as it is (said in the notes).
    pub(super) fn guard_inputs(&mut self) {
        let inputs = self.session.input_paths();
        self.output.protect(&inputs);
        let Some(trace) = &self.trace else { return };
        let Ok(target) = std::fs::metadata(&trace.path) else { return };
        let same = |p: &std::path::PathBuf| {
            std::fs::metadata(p).is_ok_and(|m| m.dev() == target.dev() && m.ino() == target.ino())
        };
        if !inputs.iter().any(same) {
            return;
        }
        let trace = self.trace.take();
        drop(self.state.runner.as_mut().and_then(Runner::take_sink));
        let path = trace.as_ref().map(|t| shown(Path::new(&t.path))).unwrap_or_default();
        // Dropped without `close`: its temporary file goes, the target is not touched.
        drop(trace);
        self.notes += &format!(
            "warning: the trace to {path} was stopped and not written: its path is now an input of this session\n"
        );
    }

    /// Keeps the history (`entries`, oldest first) in `path`, in rustyline's format, through
    /// the output module: refused when `path` is an input, a symlink, not a regular file, or
    /// a file that is not a history taskseq wrote.
    pub fn keep_history(&mut self, path: &Path, entries: &[String]) -> Result<(), String> {
        let mut bytes = b"#V2\n".to_vec();
        for e in entries {
            bytes.extend(e.replace('\\', "\\\\").replace('\n', "\\n").as_bytes());
            bytes.push(b'\n');
        }
        self.protect_inputs();
        self.output.write(path, Written::History, false, ForceHint::Flag, &bytes).map_err(|e| match e {
            OutputError::Refused { path, why, .. } => {
                format!("cannot keep the history in `{path}`: {why} (set TASKSEQ_HISTORY to another file)")
            }
            e => e.to_string(),
        })
    }
}

/// Do `a` and `b` name the same file: the same name in the same folder (by the folder's
/// identity, so `./t.jsonl` and `t.jsonl` match), or, when a folder cannot be read, the
/// same text.
fn same_target(a: &Path, b: &Path) -> bool {
    let parts = |p: &Path| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let id = std::fs::metadata(dir).ok().map(|m| (m.dev(), m.ino()));
        (id, p.file_name().map(std::ffi::OsStr::to_os_string))
    };
    match (parts(a), parts(b)) {
        ((Some(da), Some(na)), (Some(db), Some(nb))) => da == db && na == nb,
        _ => a == b,
    }
}

/// Ends the runner's trace sink: the run's end when it is over, then a flush. Why the
/// trace is incomplete, if it is (a write error, a failed run, or a run cut by `cut`
/// before its end).
fn finish_sink(r: &mut Runner, cut: &str) -> Option<Incomplete> {
    let (it, t) = (r.state().it, r.state().t());
    let mut result = Ok(());
    if let Some(mut sink) = r.take_sink() {
        if let Some(o) = r.outcome() {
            result = sink.end(&o.trace_end(it, t));
        }
        result = result.and_then(|()| sink.finish());
    }
    let earlier = r.fork().finish().trace_error;
    if let Some(e) = earlier.or_else(|| result.err().map(|e| e.to_string())) {
        return Some(Incomplete { reason: "write_error", message: e });
    }
    match r.outcome() {
        Some(Outcome::Failed { reason, message, .. }) => Some(Incomplete {
            reason: "failed",
            message: format!("failed[{}] ({}): {message}", reason.code(), reason.name()),
        }),
        Some(_) => None,
        None => Some(interrupted(format!("the run stopped at it {it} before its end: {cut}"))),
    }
}

impl Drop for Repl {
    /// A session dropped without `:quit` still puts its trace in place.
    fn drop(&mut self) {
        self.close_trace("the REPL session ended");
    }
}
