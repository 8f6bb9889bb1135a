//! The session state of the REPL and the execution of one input.

use super::complete::Words;
use super::error::{Kind, ReplError};
use super::journal::{self, Done};
use super::script::{self, Entry, Script};
use super::view;
use crate::diag::RenderOptions;
use crate::runtime::{RunOptions, Runner};
use crate::session::{Planned, Session};

/// How many commands `:undo` can go back.
const UNDO_DEPTH: usize = 100;

/// What one input printed, and whether it failed or asked to leave.
#[derive(Clone, Debug, PartialEq)]
pub struct Reply {
    pub text: String,
    pub ok: bool,
    pub quit: bool,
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
    pub(super) trace: Option<String>,
    pub(super) opts: RenderOptions,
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
            session: Session::with_loader(Box::new(script::GuardedLoader)),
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
            trace: None,
            opts,
        }
    }

    /// A session over a script. Its diagnostics are printed; a script that does not check
    /// still opens (nothing runs until it does).
    pub fn open(path: &str, opts: RenderOptions) -> (Repl, Reply) {
        let mut r = Repl::new(opts);
        let reply = match r.load(path, true) {
            Ok(text) => Reply { text, ok: true, quit: false },
            Err(e) => Reply { text: e.render(), ok: false, quit: false },
        };
        (r, reply)
    }

    /// The words completion offers now.
    pub fn words(&self) -> Words {
        match &self.state.planned {
            Some(p) => Words {
                tasks: p.plan.tasks.iter().map(|t| t.name.clone()).collect(),
                constraints: p.plan.constraints.iter().map(|c| c.name.clone()).collect(),
                objects: p.plan.objects.iter().map(|o| o.name.clone()).collect(),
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
            return Reply { text: String::new(), ok: true, quit: false };
        }
        if let Some(cmd) = text.strip_prefix(':') {
            if matches!(cmd.trim(), "quit" | "q") {
                self.close_trace();
                return Reply { text: String::new(), ok: true, quit: true };
            }
            match self.command(cmd) {
                Ok(out) => Reply { text: out, ok: true, quit: false },
                Err(e) => Reply { text: e.render(), ok: false, quit: false },
            }
        } else {
            match self.transaction(text, |r| r.declare(input)) {
                Ok(out) => Reply { text: out, ok: true, quit: false },
                Err(e) => Reply { text: e.render(), ok: false, quit: false },
            }
        }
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
                self.restore(before);
                Err(e)
            }
        }
    }

    /// Puts a saved state back, handing the trace sink over to its runner.
    pub(super) fn restore(&mut self, mut saved: State) {
        let sink = self.state.runner.as_mut().and_then(Runner::take_sink);
        if let (Some(r), Some(s)) = (saved.runner.as_mut(), sink) {
            r.set_sink(Some(s));
        }
        self.state = saved;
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
        let name = format!("<input {}>", self.next_input);
        self.next_input += 1;
        let id = self.session.map.add(name.clone(), text);
        let items = match crate::syntax::parse_file(id, text) {
            Ok(f) => f.items,
            Err(d) => {
                let detail = script::render(&self.session, &crate::diag::Diagnostics(vec![d]), self.opts);
                return Err(ReplError::new(Kind::Declaration, "not added: the input does not parse")
                    .help("a line without `:` is a declaration of the language; `:help` lists the commands")
                    .detail(detail));
            }
        };
        if items.is_empty() {
            self.unchanged = true;
            return Ok(String::new());
        }
        let mut candidate = self.state.script.clone();
        candidate.entries.push(Entry { name, text: text.to_string() });
        let mut out = self.replan(candidate, false)?;
        out.insert_str(0, &format!("declared {}\n", script::declared(&items).join(", ")));
        Ok(out)
    }

    /// Checks `candidate`; adopts it when it brings no new error (`force`: adopts it with
    /// its errors, for the script a session opens with), rebuilds the runner and replays
    /// the journal.
    pub(super) fn replan(&mut self, candidate: Script, force: bool) -> Out {
        let checked = candidate.check(&mut self.session)?;
        let (errors, warnings) = script::fresh(&self.session, &checked.diags, &self.state.errors);
        // What the whole script lacks (a robot, a stack) is said at the synthetic root: it
        // keeps the script from running, but no input is refused for it.
        let (missing, errors): (Vec<_>, Vec<_>) = errors.0.into_iter().partition(|d| self.at_root(d));
        let errors = crate::diag::Diagnostics(errors);
        let (_, new_warnings) = script::fresh(&self.session, &warnings, &self.state.warnings);
        let mut out = String::new();
        if !errors.0.is_empty() && !force {
            let detail = script::render(&self.session, &errors, self.opts);
            let n = errors.errors();
            let what = if n == 1 { "an error".to_string() } else { format!("{n} errors") };
            return Err(ReplError::new(Kind::Declaration, format!("not added: it brings {what}")).detail(detail));
        }
        if !errors.0.is_empty() {
            out += &script::render(&self.session, &errors, self.opts);
        }
        if checked.planned.is_none() {
            let lacks: Vec<String> =
                checked.diags.0.iter().filter(|d| d.is_error() && self.at_root(d)).map(|d| d.message.clone()).collect();
            if !lacks.is_empty() {
                out += &format!("note: {}\n", lacks.join("; "));
            }
        }
        let _ = missing;
        if !new_warnings.0.is_empty() {
            out += &script::render(&self.session, &new_warnings, self.opts);
        }
        let keys = |sev: crate::diag::Severity| -> Vec<String> {
            checked.diags.0.iter().filter(|d| d.severity() == sev).map(|d| script::key(&self.session, d)).collect()
        };
        self.state.errors = keys(crate::diag::Severity::Error);
        self.state.warnings = keys(crate::diag::Severity::Warning);
        self.state.script = candidate;
        let old = self.state.runner.take();
        self.state.planned = checked.planned;
        let Some(planned) = &self.state.planned else {
            self.state.journal.clear();
            return Ok(out);
        };
        let mut runner = Session::runner(planned, &RunOptions::default()).map_err(cannot_start)?;
        journal::replay(&mut runner, &self.state.journal)?;
        if let Some(s) = old.and_then(|mut o| o.take_sink()) {
            runner.set_sink(Some(s));
        }
        if !self.state.journal.is_empty() {
            out += &format!("replayed the run so far on the new plan: {}\n", view::status(&self.session.map, &runner));
        }
        self.state.runner = Some(runner);
        Ok(out)
    }

    pub(super) fn at_root(&self, d: &crate::diag::Diagnostic) -> bool {
        self.session.map.get(d.span.file).is_some_and(|f| f.name == script::ROOT)
    }

    pub(super) fn reset(&mut self) -> Out {
        let planned = self.state.planned.clone().ok_or_else(|| self.not_runnable())?;
        let mut runner = Session::runner(&planned, &RunOptions::default()).map_err(cannot_start)?;
        if let Some(s) = self.state.runner.as_mut().and_then(Runner::take_sink) {
            runner.set_sink(Some(s));
        }
        self.state.journal.clear();
        let out = format!("reset: {}\n", view::status(&self.session.map, &runner));
        self.state.runner = Some(runner);
        Ok(out)
    }

    /// Loads a script as the session's base (`force`: even when it does not check). The
    /// session starts over: no typed declarations, no journal.
    pub(super) fn load(&mut self, path: &str, force: bool) -> Out {
        if let Err(e) = script::readable(std::path::Path::new(path)) {
            return Err(ReplError::new(Kind::Io, format!("cannot read `{path}`: {e}"))
                .help("paths are relative to the folder the REPL was started in"));
        }
        // A fresh session, so that a file loaded again is read again; `:undo` gets the old one back.
        let old = std::mem::replace(&mut self.session, Session::with_loader(Box::new(script::GuardedLoader)));
        self.state.journal.clear();
        self.state.errors.clear();
        self.state.warnings.clear();
        let candidate = Script { base: Some(path.to_string()), entries: vec![] };
        match self.replan(candidate, force) {
            Ok(out) => {
                self.replaced = Some(old);
                let head = match &self.state.runner {
                    Some(r) => format!("loaded {path}: {}\n", view::status(&self.session.map, r)),
                    None => format!("loaded {path}; it does not check yet, so nothing runs\n"),
                };
                Ok(head + &out)
            }
            Err(e) => {
                self.session = old;
                Err(e)
            }
        }
    }
}

pub(super) fn cannot_start(f: crate::runtime::Fault) -> ReplError {
    ReplError::new(Kind::NotRunnable, format!("the run cannot start: {}", f.message))
        .help("change the start or the desired view of the script")
}
