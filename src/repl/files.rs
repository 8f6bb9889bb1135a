//! The files the REPL writes — `:save`, `:trace`, the history — all through
//! [`crate::output`]: never over a script the session loaded or one of its imports, never
//! through a symlink, never to a FIFO or anything but a regular file, atomically, and over
//! an existing file taskseq did not write only when asked (`:save!`, `:trace!`).

use super::engine::{Out, Repl};
use super::error::{Kind, ReplError};
use crate::output::{ForceHint, Incomplete, Kind as Written, OutputError, TraceFile, shown};
use crate::runtime::{Outcome, Runner};
use std::path::Path;

/// A trace being written: its rows stream into a temporary file, renamed over the target
/// when the trace is closed (`:trace off`, another `:trace`, `:quit`).
pub struct Trace {
    /// The path as typed.
    pub path: String,
    file: TraceFile,
}

/// A refusal or an I/O failure of the output module, as a REPL error.
fn io(e: OutputError) -> ReplError {
    let help = e.help_text().map(str::to_string).unwrap_or_else(|| "the folder must exist and be writable".into());
    ReplError::new(Kind::Io, e.to_string()).help(help)
}

impl Repl {
    /// Protects every file the session read now (a typed import adds one).
    fn protect_inputs(&mut self) {
        self.output.protect(&self.session.input_paths());
    }

    /// `:save PATH` (`force`: `:save!`): the state as a self-contained script.
    pub(super) fn save(&mut self, path: &str, force: bool) -> Out {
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
            return Ok(match self.close_trace() {
                Some(text) => text,
                None => "no trace was being written\n".into(),
            });
        }
        let plan = self.need_runner()?.plan().clone();
        self.protect_inputs();
        let file = TraceFile::create(&self.output, Path::new(path), force, ForceHint::Bang("trace")).map_err(io)?;
        let script = self.state.script.base.as_ref().map_or(super::script::ROOT, |b| b.path.as_str());
        let header = crate::report::trace::header(&plan, script);
        let sink = file.sink(&header).map_err(|e| {
            ReplError::new(Kind::Io, format!("cannot write the trace `{}`: {e}", shown(Path::new(path))))
                .help("the folder must exist and be writable")
        })?;
        let mut out = self.close_trace().unwrap_or_default();
        if let Some(r) = self.state.runner.as_mut() {
            r.set_sink(Some(sink));
        }
        self.trace = Some(Trace { path: path.to_string(), file });
        out += &format!(
            "tracing every following iteration to {} (written when the trace is closed)\n",
            shown(Path::new(path))
        );
        Ok(out)
    }

    /// Ends the trace being written, if one is: its end (the outcome, when the run is over),
    /// flushed and renamed into place. What it printed, or `None` when there was no trace.
    pub(super) fn close_trace(&mut self) -> Option<String> {
        let trace = self.trace.take()?;
        let mut incomplete = None;
        if let Some(r) = self.state.runner.as_mut() {
            incomplete = finish_sink(r);
        }
        let shown_path = shown(Path::new(&trace.path));
        Some(match trace.file.close(incomplete.as_ref()) {
            Ok(()) => format!("trace to {shown_path} closed\n"),
            Err(e) => format!("warning: the trace to {shown_path} is lost: {}\n", e.render()),
        })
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

/// Ends the runner's trace sink: the run's end when it is over, then a flush. Why the
/// trace is incomplete, if it is (a write error, a failed run).
fn finish_sink(r: &mut Runner) -> Option<Incomplete> {
    let mut sink = r.take_sink()?;
    let (it, t) = (r.state().it, r.state().t());
    let mut result = Ok(());
    if let Some(o) = r.outcome() {
        result = sink.end(&o.trace_end(it, t));
    }
    let result = result.and_then(|()| sink.finish());
    drop(sink);
    let earlier = r.fork().finish().trace_error;
    if let Some(e) = earlier.or_else(|| result.err().map(|e| e.to_string())) {
        return Some(Incomplete { reason: "write_error", message: e });
    }
    match r.outcome() {
        Some(Outcome::Failed { reason, message, .. }) => Some(Incomplete {
            reason: "failed",
            message: format!("failed[{}] ({}): {message}", reason.code(), reason.name()),
        }),
        _ => None,
    }
}

impl Drop for Repl {
    /// A session dropped without `:quit` still puts its trace in place.
    fn drop(&mut self) {
        self.close_trace();
    }
}
