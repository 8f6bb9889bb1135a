//! The session state of the REPL and the execution of one input.

use super::command::{self, Parsed};
use super::complete::Words;
use super::error::{Kind, ReplError};
use super::journal::{self, Done, Edit};
use super::script::{self, Entry, Script};
use super::view;
use crate::compile::{ConstraintField, TaskField};
use crate::diag::{RenderOptions, did_you_mean};
use crate::runtime::{Event, RunOptions, Runner, StepStatus, TraceSink};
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
struct State {
    script: Script,
    planned: Option<Planned>,
    runner: Option<Runner>,
    journal: Vec<Done>,
    /// Keys of the errors that stand (a script that does not check yet).
    errors: Vec<String>,
    warnings: Vec<String>,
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
    session: Session,
    state: State,
    undo: Vec<Undo>,
    /// The session a `:load` replaced, for the undo record of that command.
    replaced: Option<Session>,
    /// The command changed nothing (an input of comments): nothing to undo.
    unchanged: bool,
    next_input: usize,
    trace: Option<String>,
    opts: RenderOptions,
}

type Out = Result<String, ReplError>;

/// What `:undo` restores: the state before a command, and the session it replaced.
struct Undo {
    label: String,
    state: State,
    session: Option<Session>,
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
    fn transaction(&mut self, label: &str, f: impl FnOnce(&mut Repl) -> Out) -> Out {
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
    fn restore(&mut self, mut saved: State) {
        let sink = self.state.runner.as_mut().and_then(Runner::take_sink);
        if let (Some(r), Some(s)) = (saved.runner.as_mut(), sink) {
            r.set_sink(Some(s));
        }
        self.state = saved;
    }

    fn command(&mut self, line: &str) -> Out {
        let p = command::parse(line)?;
        let label = format!(":{}", line.trim());
        match p.name {
            "help" => {
                p.at_most(1)?;
                command::help(p.args.first().copied())
            }
            "stack" => {
                p.exactly(0)?;
                Ok(view::stack(self.need_runner()?))
            }
            "events" => {
                p.exactly(0)?;
                let r = self.need_runner()?;
                let lines: Vec<String> = r.events().iter().map(crate::report::event_line).collect();
                Ok(if lines.is_empty() { "no events yet\n".into() } else { lines.join("\n") + "\n" })
            }
            "show" => {
                p.exactly(1)?;
                view::show(&self.session.map, self.need_runner()?, p.args[0])
            }
            "push" | "remove" | "up" | "down" => {
                p.exactly(1)?;
                let t = p.args[0].to_string();
                let edit = match p.name {
                    "push" => Edit::Push(t),
                    "remove" => Edit::Remove(t),
                    "up" => Edit::Up(t.clone(), self.neighbour(&t, -1)),
                    _ => Edit::Down(t.clone(), self.neighbour(&t, 1)),
                };
                self.transaction(&label, |r| r.edit(edit))
            }
            "swap" => {
                p.exactly(2)?;
                let edit = Edit::Swap(p.args[0].into(), p.args[1].into());
                self.transaction(&label, |r| r.edit(edit))
            }
            "protect" => {
                let on = match (p.args.len(), p.args.get(1)) {
                    (1, _) => true,
                    (2, Some(&"off")) => false,
                    (2, Some(&"on")) => true,
                    _ => return Err(p.usage()),
                };
                let edit = Edit::Protect(p.args[0].into(), on);
                self.transaction(&label, |r| r.edit(edit))
            }
            "set" => self.set(&p, &label),
            "step" => {
                let n = p.count()?.unwrap_or(1);
                self.transaction(&label, |r| r.steps(n, |_| false, false))
            }
            "run" => {
                let n = p.count()?;
                self.transaction(&label, |r| r.steps(n.unwrap_or(usize::MAX), |_| false, n.is_none()))
            }
            "until" => self.until(&p, &label),
            "reset" => {
                p.exactly(0)?;
                self.transaction(&label, |r| r.reset())
            }
            "trace" => {
                p.exactly(1)?;
                self.set_trace(p.args[0])
            }
            "save" => {
                p.exactly(1)?;
                self.save(p.rest)
            }
            "load" => {
                p.exactly(1)?;
                let path = p.rest.to_string();
                self.transaction(&label, |r| r.load(&path, false))
            }
            "undo" => {
                p.exactly(0)?;
                self.undo()
            }
            _ => Err(p.usage()),
        }
    }

    fn need_runner(&self) -> Result<&Runner, ReplError> {
        self.state.runner.as_ref().ok_or_else(|| self.not_runnable())
    }

    fn need_runner_mut(&mut self) -> Result<&mut Runner, ReplError> {
        let e = self.not_runnable();
        self.state.runner.as_mut().ok_or(e)
    }

    fn not_runnable(&self) -> ReplError {
        if self.state.script.base.is_none() && self.state.script.entries.is_empty() {
            ReplError::new(Kind::NotRunnable, "nothing to run: no script is loaded")
                .help("`:load PATH`, or declare a robot, tasks and a `stack` at the prompt")
        } else {
            ReplError::new(Kind::NotRunnable, "nothing to run: the script does not check yet")
                .help("fix the errors shown above (or `:undo`), or declare what is missing at the prompt")
        }
    }

    /// The task above (`-1`) or below (`1`) `name` in the stack, for `:save`.
    fn neighbour(&self, name: &str, dir: isize) -> String {
        let Some(r) = &self.state.runner else { return String::new() };
        let plan = r.plan();
        let order = r.stack().order();
        let pos = order.iter().position(|&i| plan.tasks[i].name == name);
        pos.and_then(|p| p.checked_add_signed(dir))
            .and_then(|p| order.get(p))
            .map_or(String::new(), |&i| plan.tasks[i].name.clone())
    }

    fn edit(&mut self, edit: Edit) -> Out {
        let runner = self.need_runner_mut()?;
        if let Some(o) = runner.outcome() {
            return Err(run_over(o.name()));
        }
        let it = runner.state().it;
        let mut out = edit.apply(runner)?;
        out.push('\n');
        if let Edit::SetTask(_, TaskField::Gain, g) = &edit {
            let dt = runner.plan().run.dt;
            if g * dt >= 1.0 {
                out += &format!("warning: gain · dt = {:.3} ≥ 1: the discrete law overshoots (W0006)\n", g * dt);
            }
        }
        self.state.journal.push(Done::Edit { it, edit });
        Ok(out)
    }

    /// Steps up to `n` periods, until `stop` says so or the run ends.
    fn steps(&mut self, n: usize, stop: impl Fn(&[Event]) -> bool, report: bool) -> Out {
        let e = self.not_runnable();
        let map = &self.session.map;
        let runner = self.state.runner.as_mut().ok_or(e)?;
        if let Some(o) = runner.outcome() {
            return Err(run_over(o.name()));
        }
        let (mut events, mut calls, mut last) = (vec![], 0, StepStatus::Running);
        while calls < n {
            let s = runner.step();
            calls += 1;
            let hit = stop(&s.events);
            events.extend(s.events);
            last = s.status;
            if last != StepStatus::Running || hit {
                break;
            }
        }
        let mut out = view::steps(&events, map, runner, &last);
        if report && last == StepStatus::Running {
            out.push_str("(the run goes on)\n");
        }
        // The journal counts calls to `step`, so that a replay ends where this did.
        match self.state.journal.last_mut() {
            Some(Done::Steps(k)) => *k += calls,
            _ => self.state.journal.push(Done::Steps(calls)),
        }
        Ok(out)
    }

    fn until(&mut self, p: &Parsed, label: &str) -> Out {
        if p.args.is_empty() || p.args.len() > 2 {
            return Err(p.usage());
        }
        let kind = p.args[0].to_string();
        if !super::complete::UNTIL.contains(&kind.as_str()) {
            let help = match did_you_mean(&kind, super::complete::UNTIL.iter().copied()) {
                Some(c) => format!("did you mean `{c}`?"),
                None => format!("events: {}", super::complete::UNTIL.join(", ")),
            };
            return Err(ReplError::new(Kind::UnknownName, format!("unknown event kind `{kind}`")).help(help));
        }
        let task = p.args.get(1).map(|t| t.to_string());
        if let (Some(t), Some(r)) = (&task, &self.state.runner) {
            journal::task(r.plan(), t)?;
        }
        let matches = move |ev: &[Event]| {
            ev.iter().any(|e| e.kind.name() == kind && task.as_ref().is_none_or(|t| e.task.as_ref() == Some(t)))
        };
        self.transaction(label, |r| r.steps(usize::MAX, matches, false))
    }

    fn set(&mut self, p: &Parsed, label: &str) -> Out {
        let Some((name, value)) = p.rest.split_once(char::is_whitespace) else {
            return Err(p.usage());
        };
        let value = value.trim();
        let sections = crate::check::builtins::SECTIONS;
        if !name.contains('.') {
            if sections.contains(&name) && value == "off" {
                return self.transaction(label, |r| r.declare(&format!("{name} off")));
            }
            return Err(ReplError::new(Kind::Usage, format!("`:set {name}` names no field"))
                .help("write `:set TASK.gain 0.8`, `:set CONSTRAINT.threshold 0.01`, `:set SECTION.FIELD VALUE` or `:set SECTION off`"));
        }
        let (target, field) = name.split_once('.').unwrap_or((name, ""));
        if sections.contains(&target) {
            let text = format!("{target} {{ {field}: {value} }}");
            return self.transaction(label, |r| r.declare(&text));
        }
        let plan = self.need_runner()?.plan().clone();
        let edit = if plan.tasks.iter().any(|t| t.name == target) {
            let f = match field {
                "gain" => TaskField::Gain,
                "tol" => TaskField::Tol,
                _ => return Err(unknown_field(target, field, &["gain", "tol"])),
            };
            Edit::SetTask(target.into(), f, positive(value)?)
        } else if plan.constraints.iter().any(|c| c.name == target) {
            let f = match field {
                "weight" => ConstraintField::Weight,
                "threshold" => ConstraintField::Threshold,
                _ => return Err(unknown_field(target, field, &["weight", "threshold"])),
            };
            Edit::SetConstraint(target.into(), f, positive(value)?)
        } else {
            let all = plan
                .tasks
                .iter()
                .map(|t| t.name.as_str())
                .chain(plan.constraints.iter().map(|c| c.name.as_str()))
                .chain(sections.iter().copied());
            let help = match did_you_mean(target, all) {
                Some(c) => format!("did you mean `{c}.{field}`?"),
                None => "`:set` takes TASK.gain|tol, CONSTRAINT.weight|threshold or SECTION.FIELD".into(),
            };
            return Err(
                ReplError::new(Kind::UnknownName, format!("no task, constraint or section `{target}`")).help(help)
            );
        };
        self.transaction(label, |r| r.edit(edit))
    }

    /// A declaration typed at the prompt: checked with the whole script, added when it
    /// brings no new error, and the run so far replayed on the new plan.
    fn declare(&mut self, text: &str) -> Out {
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
    fn replan(&mut self, candidate: Script, force: bool) -> Out {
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

    fn at_root(&self, d: &crate::diag::Diagnostic) -> bool {
        self.session.map.get(d.span.file).is_some_and(|f| f.name == script::ROOT)
    }

    fn reset(&mut self) -> Out {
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
    fn load(&mut self, path: &str, force: bool) -> Out {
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

    fn set_trace(&mut self, path: &str) -> Out {
        if path == "off" {
            let had = self.trace.take();
            self.close_trace();
            return Ok(match had {
                Some(p) => format!("trace to {p} closed\n"),
                None => "no trace was being written\n".into(),
            });
        }
        self.need_runner()?;
        let f = std::fs::File::create(path).map_err(|e| {
            ReplError::new(Kind::Io, format!("cannot write the trace `{path}`: {e}"))
                .help("the folder must exist; a path ending in .csv writes CSV, any other JSON Lines")
        })?;
        let w = std::io::BufWriter::new(f);
        let sink: Box<dyn TraceSink + Send> = if path.ends_with(".csv") {
            Box::new(crate::report::trace::CsvSink::new(w))
        } else {
            Box::new(crate::report::trace::JsonlSink::new(w))
        };
        self.close_trace();
        if let Some(r) = self.state.runner.as_mut() {
            r.set_sink(Some(sink));
        }
        self.trace = Some(path.to_string());
        Ok(format!("tracing every following iteration to {path}\n"))
    }

    fn close_trace(&mut self) {
        if let Some(mut s) = self.state.runner.as_mut().and_then(Runner::take_sink) {
            let _ = s.finish();
        }
    }

    fn save(&mut self, path: &str) -> Out {
        let runner = self.need_runner()?;
        let (text, notes) = super::save::script(&self.session, &self.state.script, &self.state.journal, runner, path)?;
        std::fs::write(path, &text).map_err(|e| {
            ReplError::new(Kind::Io, format!("cannot write `{path}`: {e}"))
                .help("the folder must exist and be writable")
        })?;
        let mut out = format!("saved to {path}\n");
        for n in notes {
            out += &format!("note: {n}\n");
        }
        Ok(out)
    }

    fn undo(&mut self) -> Out {
        let Some(u) = self.undo.pop() else {
            return Err(ReplError::new(Kind::Undo, "nothing to undo")
                .help("`:undo` goes back over the commands that changed the session"));
        };
        if let Some(s) = u.session {
            self.session = s;
        }
        self.restore(u.state);
        let at = match &self.state.runner {
            Some(r) => view::status(&self.session.map, r),
            None => "nothing runs".into(),
        };
        let note = if self.trace.is_some() { " (the trace file keeps the rows already written)" } else { "" };
        Ok(format!("undid `{}`{note}: {at}\n", u.label))
    }
}

fn cannot_start(f: crate::runtime::Fault) -> ReplError {
    ReplError::new(Kind::NotRunnable, format!("the run cannot start: {}", f.message))
        .help("change the start or the desired view of the script")
}

fn run_over(outcome: &str) -> ReplError {
    ReplError::new(Kind::RunOver, format!("the run is over ({outcome})"))
        .help("`:reset` starts it again, `:undo` goes back")
}

fn unknown_field(target: &str, field: &str, fields: &[&str]) -> ReplError {
    let help = match did_you_mean(field, fields.iter().copied()) {
        Some(c) => format!("did you mean `{target}.{c}`?"),
        None => format!("`{target}` has {}", fields.iter().map(|f| format!("`.{f}`")).collect::<Vec<_>>().join(", ")),
    };
    ReplError::new(Kind::UnknownName, format!("`{target}` has no field `{field}`")).help(help)
}

/// A finite number > 0.
fn positive(value: &str) -> Result<f64, ReplError> {
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(ReplError::new(Kind::Value, format!("{v} is not a finite value > 0"))
            .help("gains, tolerances, weights and thresholds are > 0")),
        Err(_) => Err(ReplError::new(Kind::Value, format!("`{value}` is not a number"))
            .help("write a plain number, e.g. `:set eZ.gain 0.8`")),
    }
}
