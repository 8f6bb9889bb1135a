//! The session state of the REPL and the execution of one input.

use super::complete::Words;
use super::error::{Kind, ReplError};
use super::files::Trace;
use super::journal::{self, Done};
use super::script::{self, Base, Entry, Script};
use super::view;
use crate::diag::{Diagnostic, Diagnostics, RenderOptions, Severity, escape};
use crate::output::Output;
use crate::runtime::{RunOptions, Runner};
use crate::session::{Planned, Session};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// How many commands `:undo` can go back.
const UNDO_DEPTH: usize = 100;

/// What one input printed, and whether it failed, asked to leave, or was stopped by Ctrl-C.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Reply {
    pub text: String,
    pub ok: bool,
    pub quit: bool,
    /// The command was stopped by the stop flag ([`Repl::stop_flag`]) before its end.
    pub interrupted: bool,
}

impl Reply {
    fn of(out: Result<String, ReplError>) -> Reply {
        match out {
            Ok(text) => Reply { text, ok: true, ..Reply::default() },
            Err(e) => Reply { text: e.render(), ..Reply::default() },
        }
    }
}

/// How a checked script is adopted: a typed input, a `:load`, or the script a session
/// opens with (adopted even when it does not check, so that its errors can be fixed).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Adopt {
    Input,
    Load,
    Open,
}

/// Everything a command may change, as `:undo` restores it.
pub(super) struct State {
    pub(super) script: Script,
    pub(super) planned: Option<Planned>,
    pub(super) runner: Option<Runner>,
    pub(super) journal: Vec<Done>,
    /// Keys of the errors that stand (a script that does not check yet).
    pub(super) errors: Vec<String>,
    pub(super) warnings: Vec<String>,
}

impl State {
    fn fork(&self) -> State {
        State {
            script: self.script.clone(),
            planned: self.planned.clone(),
            runner: self.runner.as_ref().map(Runner::fork),
            journal: self.journal.clone(),
            errors: self.errors.clone(),
            warnings: self.warnings.clone(),
        }
    }
}

pub struct Repl {
    pub(super) session: Session,
    pub(super) state: State,
    pub(super) undo: Vec<Undo>,
    /// The session a `:load` replaced, for the undo record of that command.
    pub(super) replaced: Option<Session>,
    /// The command changed nothing (an input of comments): nothing to undo.
    pub(super) unchanged: bool,
    pub(super) next_input: usize,
    /// Numbers the synthetic sources of compiled edits.
    pub(super) next_edits: usize,
    pub(super) trace: Option<Trace>,
    pub(super) opts: RenderOptions,
    /// Library folders imports may read besides the script's own (`--allow-import`).
    pub(super) allowed: Vec<PathBuf>,
    /// The writer of every file the REPL writes (`:save`, `:trace`, the history): it never
    /// writes over a script this session loaded, nor over one of their imports.
    pub(super) output: Output,
    /// `taskseq repl --force`: `:save` and `:trace` replace a file taskseq did not write,
    /// as `:save!` and `:trace!` do (the history never).
    pub(super) force: bool,
    /// Set by Ctrl-C (on a terminal) to stop the command that runs, between two steps.
    pub(super) stop: Arc<AtomicBool>,
    /// The command being run was stopped by [`Repl::stop`].
    pub(super) interrupted: bool,
    /// The last check adopted errors of the script (not only what it lacks at the root),
    /// and whether one of them is the sandbox refusing an import.
    pub(super) broken: bool,
    pub(super) refused: bool,
    /// What the command said besides its reply (a trace stopped because its path became
    /// an input), printed after it whether it succeeded or not.
    pub(super) notes: String,
}

pub(super) type Out = Result<String, ReplError>;

/// What `:undo` restores: the state before a command, and the session it replaced.
pub(super) struct Undo {
    pub(super) label: String,
    pub(super) state: State,
    pub(super) session: Option<Session>,
}

impl Repl {
    /// A session with nothing loaded.
    pub fn new(opts: RenderOptions) -> Repl {
        Repl {
            session: Session::new(),
            state: State {
                script: Script::default(),
                planned: None,
                runner: None,
                journal: vec![],
                errors: vec![],
                warnings: vec![],
            },
            undo: vec![],
            replaced: None,
            unchanged: false,
            next_input: 1,
            next_edits: 1,
            trace: None,
            opts,
            allowed: vec![],
            output: Output::default(),
            force: false,
            stop: Arc::new(AtomicBool::new(false)),
            interrupted: false,
            broken: false,
            refused: false,
            notes: String::new(),
        }
    }

    /// `taskseq repl --force`: every `:save` and `:trace` of the session is a `:save!` /
    /// `:trace!` (the history is never replaced unless it is one taskseq wrote).
    pub fn force(&mut self, on: bool) {
        self.force = on;
    }

    /// A session over a script. Its diagnostics are printed; a script that does not check
    /// still opens (nothing runs until it does).
    pub fn open(path: &str, opts: RenderOptions) -> (Repl, Reply) {
        let mut r = Repl::new(opts);
        let reply = r.open_file(path);
        (r, reply)
    }

    /// Loads the script a session opens with (`taskseq repl FILE`): its diagnostics are
    /// printed, and a script that does not check still opens (nothing runs until it does);
    /// the reply fails when it does not check.
    pub fn open_file(&mut self, path: &str) -> Reply {
        let mut reply = Reply::of(self.load(path, Adopt::Open));
        reply.ok &= !self.broken;
        reply
    }

    /// Lets imports read `dir` and below, besides the script's folder (`--allow-import`),
    /// for this session and every later `:load`.
    pub fn allow_import(&mut self, dir: impl Into<PathBuf>) {
        let dir = dir.into();
        self.session.allow_import(dir.clone());
        self.allowed.push(dir);
    }

    /// The flag that stops the command being run at the start of its next step (Ctrl-C on
    /// a terminal sets it); the run stays as it was at the last completed iteration. A
    /// command consumes it; set before a command, it stops that command at once.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// A new session with the allowed import folders, for a `:load`.
    fn fresh_session(&self) -> Session {
        let mut s = Session::new();
        for d in &self.allowed {
            s.allow_import(d.clone());
        }
        s
    }

    /// The words completion offers now.
    pub fn words(&self) -> Words {
        match &self.state.planned {
            Some(p) => Words {
                tasks: p.value.tasks.iter().map(|t| t.name.clone()).collect(),
                constraints: p.value.constraints.iter().map(|c| c.name.clone()).collect(),
                objects: p.value.objects.iter().map(|o| o.name.clone()).collect(),
            },
            None => Words::default(),
        }
    }

    pub fn runner(&self) -> Option<&Runner> {
        self.state.runner.as_ref()
    }

    /// Runs one input: a `:command` or a declaration (possibly several lines).
    pub fn exec(&mut self, input: &str) -> Reply {
        let text = input.trim();
        if text.is_empty() {
            return Reply { ok: true, ..Reply::default() };
        }
        self.interrupted = false;
        let mut reply = if let Some(cmd) = text.strip_prefix(':') {
            if matches!(cmd.trim(), "quit" | "q") {
                // A trace that could not be put in place is an error of the session's last input.
                let (text, ok) = match self.end_trace("`:quit`") {
                    Some(Err(e)) => (e.render(), false),
                    Some(Ok(text)) => (text, true),
                    None => (String::new(), true),
                };
                return Reply { text, ok, quit: true, interrupted: false };
            }
            Reply::of(self.command(cmd))
        } else {
            Reply::of(self.transaction(text, |r| r.declare(input)))
        };
        // A typed import or a `:load` may have made the trace's path an input.
        self.guard_inputs();
        reply.text += &std::mem::take(&mut self.notes);
        reply.interrupted = std::mem::take(&mut self.interrupted);
        reply
    }

    /// The files this session read (every script loaded, their imports), resolved.
    pub fn input_paths(&self) -> Vec<PathBuf> {
        self.session.input_paths()
    }

    /// Runs `f`; on success its previous state can be undone, on failure it is restored.
    pub(super) fn transaction(&mut self, label: &str, f: impl FnOnce(&mut Repl) -> Out) -> Out {
        let before = self.state.fork();
        self.unchanged = false;
        match f(self) {
            Ok(out) if std::mem::take(&mut self.unchanged) => Ok(out),
            Ok(out) => {
                if self.undo.len() >= UNDO_DEPTH {
                    self.undo.remove(0);
                }
                let label = match label.lines().count() {
                    0 | 1 => label.to_string(),
                    _ => format!("{} …", label.lines().next().unwrap_or("")),
                };
                self.undo.push(Undo { label, state: before, session: self.replaced.take() });
                Ok(out)
            }
            Err(e) => {
                self.restore(before, None);
                Err(e)
            }
        }
    }

    /// Puts a saved state back, handing the trace sink over to its runner: as it is after a
    /// failed command (`why` is `None`: the state is the one the command started from), or,
    /// for `:undo` (`why` says it), only when the trace's rows stay in order under its
    /// header — otherwise the trace ends, incomplete. What was said about the trace.
    pub(super) fn restore(&mut self, mut saved: State, why: Option<&str>) -> String {
        let mut out = String::new();
        match (why, saved.runner.as_mut()) {
            (Some(why), Some(r)) => {
                let script = saved.script.base.as_ref().map_or(script::ROOT, |b| b.path.as_str()).to_string();
                out = self.hand_over_trace(r, &script, why);
            }
            (Some(why), None) => out = self.close_trace(why).unwrap_or_default(),
            (None, r) => {
                let sink = self.state.runner.as_mut().and_then(Runner::take_sink);
                if let (Some(r), Some(s)) = (r, sink) {
                    r.set_sink(Some(s));
                }
            }
        }
        self.state = saved;
        out
    }

    pub(super) fn need_runner(&self) -> Result<&Runner, ReplError> {
        self.state.runner.as_ref().ok_or_else(|| self.not_runnable())
    }

    pub(super) fn need_runner_mut(&mut self) -> Result<&mut Runner, ReplError> {
        let e = self.not_runnable();
        self.state.runner.as_mut().ok_or(e)
    }

    pub(super) fn not_runnable(&self) -> ReplError {
        if self.state.script.base.is_none() && self.state.script.entries.is_empty() {
            ReplError::new(Kind::NotRunnable, "nothing to run: no script is loaded")
                .help("`:load PATH`, or declare a robot, tasks and a `stack` at the prompt")
        } else {
            ReplError::new(Kind::NotRunnable, "nothing to run: the script does not check yet")
                .help("fix the errors shown above (or `:undo`), or declare what is missing at the prompt")
        }
    }

    /// A declaration typed at the prompt: checked with the whole script, added when it
    /// brings no new error, and the run so far replayed on the new plan.
    pub(super) fn declare(&mut self, text: &str) -> Out {
        let name = self.state.script.name_of(&format!("<input {}>", self.next_input));
        self.next_input += 1;
        // The session parses the input (and reads what it imports) as a file of the
        // script's folder; the root imports it by that name.
        self.session.load_text(&name, text);
        // What it imports is an input now: a trace being written to it stops first.
        self.guard_inputs();
        let Some(items) = self.session.root_items() else {
            let diags = self.session.program(None, &[]).map_or_else(|d| d, |c| c.warnings);
            let detail = script::render(&self.session, &self.state.script, &diags, self.opts);
            return Err(ReplError::new(Kind::Declaration, "not added: the input does not parse")
                .help("a line without `:` is a declaration of the language; `:help` lists the commands")
                .detail(detail));
        };
        if items.is_empty() {
            self.unchanged = true;
            return Ok(String::new());
        }
        let declared = crate::session::items::declared(&items).join(", ");
        // Constants that stand alone leave the plan and every diagnostic as they are: the
        // script is not checked again (see `check::alone`), and the live run goes on.
        if self.state.planned.is_some() && self.state.errors.is_empty() && self.session.lets_alone() {
            self.state.script.entries.push(Arc::new(Entry { name, text: text.to_string(), items }));
            (self.broken, self.refused) = (false, false);
            let mut out = format!("declared {declared}\n");
            if let (false, Some(r)) = (self.state.journal.is_empty(), &self.state.runner) {
                out += &unchanged_run(r.state().it, &view::status(&self.session.map, r));
            }
            return Ok(out);
        }
        let mut candidate = self.state.script.clone();
        candidate.entries.push(Arc::new(Entry { name, text: text.to_string(), items }));
        let mut out = self.replan(candidate, Adopt::Input)?;
        out.insert_str(0, &format!("declared {declared}\n"));
        Ok(out)
    }

    /// Checks `candidate`; adopts it when it brings no new error (an [`Adopt::Open`]
    /// adopts it with its errors), rebuilds the runner and replays the journal.
    pub(super) fn replan(&mut self, candidate: Script, adopt: Adopt) -> Out {
        let checked = candidate.check(&mut self.session)?;
        let (errors, warnings) = script::fresh(&self.session, &checked.diags, &self.state.errors);
        // What the whole script lacks (a robot, a stack) is said at the synthetic root: it
        // keeps the script from running, but no input is refused for it.
        let errors = Diagnostics(errors.0.into_iter().filter(|d| !self.at_root(d)).collect());
        let (_, new_warnings) = script::fresh(&self.session, &warnings, &self.state.warnings);
        let render = |d: &Diagnostics| script::render(&self.session, &candidate, d, self.opts);
        let mut out = String::new();
        self.broken = !errors.0.is_empty();
        self.refused = errors.0.iter().any(script::refused_import);
        if !errors.0.is_empty() && adopt != Adopt::Open {
            return Err(self.refusal(&candidate, &errors, adopt).detail(render(&errors)));
        }
        if !errors.0.is_empty() {
            out += &render(&errors);
        }
        if checked.planned.is_none() {
            let lacks: Vec<String> =
                checked.diags.0.iter().filter(|d| d.is_error() && self.at_root(d)).map(|d| d.message.clone()).collect();
            if !lacks.is_empty() {
                out += &format!("note: {}\n", lacks.join("; "));
            }
        }
        if !new_warnings.0.is_empty() {
            out += &render(&new_warnings);
        }
        let keys = |sev: Severity| -> Vec<String> {
            checked.diags.0.iter().filter(|d| d.severity() == sev).map(|d| script::key(&self.session, d)).collect()
        };
        let (error_keys, warning_keys) = (keys(Severity::Error), keys(Severity::Warning));
        let Some(planned) = checked.planned else {
            if let Some(closed) = self.close_trace("the script no longer runs") {
                out += &closed;
            }
            self.adopt(candidate, None, None, error_keys, warning_keys);
            self.state.journal.clear();
            return Ok(out);
        };
        // A declaration or a setting applies to the live run; only what cannot be carried
        // over (see `Runner::rebase`) replays the run so far on the new plan.
        let mut fallback = None;
        if adopt == Adopt::Input && !self.state.journal.is_empty() {
            match self.apply_live(&candidate, &planned) {
                Ok(live) => {
                    out += &live;
                    let runner = self.state.runner.take();
                    self.adopt(candidate, Some(planned), runner, error_keys, warning_keys);
                    return Ok(out);
                }
                Err(why) => fallback = Some(why),
            }
        }
        let mut runner = Session::runner(&planned, &RunOptions::default()).map_err(cannot_start)?;
        let n = self.next_edits;
        self.next_edits += 1;
        let compiled = candidate.compile_actions(&mut self.session, &journal::actions(&self.state.journal), n)?;
        journal::replay(&mut runner, &self.state.journal, &compiled, &self.stop)?;
        // The replay ran the whole journal on the new plan: no part of it ran under another.
        self.state.journal.retain(|d| !matches!(d, Done::Applied { .. }));
        // A trace is of one script: a `:load` ends it. On a new plan it goes on while its
        // rows stay in order under its header; otherwise it ends here.
        if adopt == Adopt::Input {
            let script = candidate.base.as_ref().map_or(script::ROOT, |b| b.path.as_str()).to_string();
            out += &self.hand_over_trace(&mut runner, &script, "the REPL re-planned the run");
        } else if let Some(closed) = self.close_trace("the REPL loaded another script (`:load`)") {
            out += &closed;
        }
        if !self.state.journal.is_empty() {
            let why = fallback.map(|w| format!(" ({w}: the live run cannot follow it)")).unwrap_or_default();
            out += &format!(
                "replayed the run so far on the new plan{why}: {}\n",
                view::status(&self.session.map, &runner)
            );
        }
        self.adopt(candidate, Some(planned), Some(runner), error_keys, warning_keys);
        Ok(out)
    }

    /// Carries the live run onto `planned` ([`Runner::rebase`]): what it said, or why it
    /// cannot (the run is then replayed).
    fn apply_live(&mut self, candidate: &Script, planned: &Planned) -> Result<String, String> {
        let runner = self.state.runner.as_mut().ok_or("nothing runs")?;
        let rebased = runner.rebase(planned.value.clone())?;
        let it = runner.state().it;
        let mut out: String = rebased.notes.iter().map(|n| format!("note: {n}\n")).collect();
        let script = candidate.base.as_ref().map_or(script::ROOT, |b| b.path.as_str()).to_string();
        out += &self.trace_follows(&script, "the REPL re-planned the run");
        let status = self.state.runner.as_ref().map(|r| view::status(&self.session.map, r)).unwrap_or_default();
        if rebased.changed && it > 0 {
            let what = candidate.entries.last().map(|e| crate::session::items::declared(&e.items).join(", "));
            let what = what.unwrap_or_default();
            self.state.journal.push(Done::Applied { it, what });
            out += &format!(
                "applied to the live run at it {it}: the run so far stands as it ran, the new plan holds from the next step: {status}\n"
            );
        } else {
            out += &unchanged_run(it, &status);
        }
        Ok(out)
    }

    fn adopt(
        &mut self,
        script: Script,
        planned: Option<Planned>,
        runner: Option<Runner>,
        errors: Vec<String>,
        warnings: Vec<String>,
    ) {
        self.state.script = script;
        self.state.planned = planned;
        self.state.runner = runner;
        self.state.errors = errors;
        self.state.warnings = warnings;
    }

    /// Why a candidate is not adopted: an input that brings errors, or a script that does
    /// not check (or whose imports the sandbox refused).
    fn refusal(&self, candidate: &Script, errors: &Diagnostics, adopt: Adopt) -> ReplError {
        let n = errors.errors();
        let what = if n == 1 { "an error".to_string() } else { format!("{n} errors") };
        if adopt == Adopt::Input {
            return ReplError::new(Kind::Declaration, format!("not added: it brings {what}"));
        }
        let path = candidate.base.as_ref().map_or("the script", |b| b.path.as_str());
        if errors.0.iter().any(script::refused_import) {
            ReplError::new(Kind::Declaration, format!("refused: `{path}` imports what the sandbox does not let it read"))
                .help("imports read the script's own folder tree, as for `taskseq run`; add a library folder with --allow-import DIR")
        } else {
            ReplError::new(Kind::Declaration, format!("not loaded: `{path}` does not check ({what})"))
                .help("fix the script (`taskseq check` shows the same errors), then `:load` it again")
        }
    }

    /// Is the diagnostic said at the synthetic root (the whole script lacks something)?
    pub(super) fn at_root(&self, d: &Diagnostic) -> bool {
        let root = self.session.root_name();
        self.session.map.get(d.span.file).is_some_and(|f| f.name == root)
    }

    pub(super) fn reset(&mut self) -> Out {
        let planned = self.state.planned.clone().ok_or_else(|| self.not_runnable())?;
        let mut runner = Session::runner(&planned, &RunOptions::default()).map_err(cannot_start)?;
        let script = self.state.script.base.as_ref().map_or(script::ROOT, |b| b.path.as_str()).to_string();
        let closed = self.hand_over_trace(&mut runner, &script, "the REPL reset the run (`:reset`)");
        self.state.journal.clear();
        let out = format!("reset: {}\n", view::status(&self.session.map, &runner)) + &closed;
        self.state.runner = Some(runner);
        Ok(out)
    }

    /// Loads a script as the session's base, as `taskseq run` reads it: `Session::load_path`
    /// with the sandbox rooted at the script's folder and the `--allow-import` folders. The
    /// session starts over: no typed declarations, no journal.
    pub(super) fn load(&mut self, path: &str, adopt: Adopt) -> Out {
        let cannot = |e: std::io::Error| {
            ReplError::new(Kind::Io, format!("cannot read `{}`: {e}", escape(path)))
                .help("paths are relative to the folder the REPL was started in")
        };
        script::readable(std::path::Path::new(path)).map_err(|e| match e.kind() {
            std::io::ErrorKind::Other => {
                ReplError::new(Kind::Io, format!("cannot read `{}`: {e}", escape(path))).help(format!(
                    "the REPL loads a regular file of at most {}, as `taskseq run` reads a script",
                    script::size_text(script::max_file())
                ))
            }
            _ => cannot(e),
        })?;
        let name = script::normalise(path);
        let mut session = self.fresh_session();
        session.load_path(&name).map_err(cannot)?;
        let items = session.root_items().unwrap_or_default();
        // A fresh session, so that a file loaded again is read again; `:undo` gets the old one back.
        let old = std::mem::replace(&mut self.session, session);
        // The script and its imports are inputs now: a trace being written to one of them
        // stops before anything could write it.
        self.guard_inputs();
        let saved = (std::mem::take(&mut self.state.journal), std::mem::take(&mut self.state.errors));
        let warnings = std::mem::take(&mut self.state.warnings);
        let candidate = Script { base: Some(Base { path: name, items }), entries: vec![] };
        match self.replan(candidate, adopt) {
            Ok(out) => {
                // Whatever this session loaded stays protected from its outputs (and a
                // trace being written to one of them stops).
                self.replaced = Some(old);
                let head = match &self.state.runner {
                    Some(r) => format!("loaded {}: {}\n", escape(path), view::status(&self.session.map, r)),
                    None if self.refused => {
                        format!("loaded {}, but an import was refused (above), so nothing runs\n", escape(path))
                    }
                    None => format!("loaded {}; it does not check yet, so nothing runs\n", escape(path)),
                };
                Ok(head + &out)
            }
            Err(e) => {
                self.session = old;
                (self.state.journal, self.state.errors) = saved;
                self.state.warnings = warnings;
                Err(e)
            }
        }
    }
}

/// What a declaration the run so far does not depend on says.
fn unchanged_run(it: usize, status: &str) -> String {
    format!("applied to the live run at it {it} (nothing the run did so far depends on it): {status}\n")
}

pub(super) fn cannot_start(f: crate::runtime::Fault) -> ReplError {
    ReplError::new(Kind::NotRunnable, format!("the run cannot start: {}", f.message))
        .help("change the start or the desired view of the script")
}
