//! The `:commands` of the REPL: dispatch, stack edits, stepping, settings, trace, save, undo.

use super::command::{self, Parsed};
use super::engine::{Out, Repl};
use super::error::{Kind, ReplError};
use super::journal::{self, Done, Edit, Field};
use super::view;
use crate::diag::{did_you_mean, escape};
use crate::runtime::{Event, StepStatus};
use crate::vocab::{EventKind, Section, Word};
use std::sync::atomic::Ordering;

impl Repl {
    pub(super) fn command(&mut self, line: &str) -> Out {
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
                self.transaction(&label, |r| r.steps(n, |_| false))
            }
            "run" => {
                let n = p.count()?;
                self.transaction(&label, |r| r.steps(n.unwrap_or(usize::MAX), |_| false))
            }
            "until" => self.until(&p, &label),
            "reset" => {
                p.exactly(0)?;
                self.transaction(&label, |r| r.reset())
            }
            "trace" => {
                p.exactly(1)?;
                self.set_trace(p.rest, p.bang)
            }
            "save" => {
                p.exactly(1)?;
                self.save(p.rest, p.bang)
            }
            "load" => {
                p.exactly(1)?;
                let path = p.rest.to_string();
                self.transaction(&label, |r| r.load(&path, super::engine::Adopt::Load))
            }
            "undo" => {
                p.exactly(0)?;
                self.undo()
            }
            _ => Err(p.usage()),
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
        let runner = self.need_runner()?;
        if let Some(o) = runner.outcome() {
            return Err(run_over(o.name()));
        }
        edit.names(runner)?;
        // The runner applies the edit as the scenario action `:save` writes for it,
        // compiled through the session with the script as it stands.
        let compiled = match edit.compiled_action() {
            Some(a) => {
                let n = self.next_edits;
                self.next_edits += 1;
                Some(self.state.script.compile_actions(&mut self.session, &[a], n)?)
            }
            None => None,
        };
        let runner = self.need_runner_mut()?;
        let it = runner.state().it;
        let mut out = edit.apply(runner, compiled.as_ref().map(|c| (c, 0)))?;
        out.push('\n');
        if let Edit::SetTask(_, Field::Gain, g) = &edit {
            let dt = runner.plan().run.dt;
            if g * dt >= 1.0 {
                out += &format!("warning: gain · dt = {:.3} ≥ 1: the discrete law overshoots (W0006)\n", g * dt);
            }
        }
        self.state.journal.push(Done::Edit { it, edit });
        Ok(out)
    }

    /// Steps up to `n` periods, until `stop` says so or the run ends.
    fn steps(&mut self, n: usize, stop: impl Fn(&[Event]) -> bool) -> Out {
        let e = self.not_runnable();
        let map = &self.session.map;
        let runner = self.state.runner.as_mut().ok_or(e)?;
        if let Some(o) = runner.outcome() {
            return Err(run_over(o.name()));
        }
        let (mut events, mut calls, mut last) = (vec![], 0, StepStatus::Running);
        let mut interrupted = false;
        while calls < n {
            // Ctrl-C: the run stays as it was at the last completed iteration.
            if self.stop.swap(false, Ordering::SeqCst) {
                interrupted = true;
                break;
            }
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
        if interrupted {
            out += "interrupted (Ctrl-C): the run stands as it was at the last completed iteration; `:step` or `:run` goes on\n";
            self.interrupted = true;
        }
        if calls == 0 {
            self.unchanged = true;
            return Ok(out);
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
        // `done`: no event, the end of the run.
        let wanted = EventKind::from_word(&kind);
        if wanted.is_none() && kind != super::complete::UNTIL_END {
            let words = super::complete::until();
            let help = match did_you_mean(&kind, words.iter().copied()) {
                Some(c) => format!("did you mean `{c}`?"),
                None => format!("events: {}", words.join(", ")),
            };
            return Err(ReplError::new(Kind::UnknownName, format!("unknown event kind `{kind}`")).help(help));
        }
        let task = p.args.get(1).map(|t| t.to_string());
        if let (Some(t), Some(r)) = (&task, &self.state.runner) {
            journal::task(r, t)?;
        }
        let matches = move |ev: &[Event]| {
            ev.iter().any(|e| Some(e.kind) == wanted && task.as_ref().is_none_or(|t| e.task.as_ref() == Some(t)))
        };
        self.transaction(label, |r| r.steps(usize::MAX, matches))
    }

    fn set(&mut self, p: &Parsed, label: &str) -> Out {
        let Some((name, value)) = p.rest.split_once(char::is_whitespace) else {
            return Err(p.usage());
        };
        let value = value.trim();
        let sections = Section::WORDS;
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
                "gain" => Field::Gain,
                "tol" => Field::Tol,
                _ => return Err(unknown_field(target, field, &["gain", "tol"])),
            };
            Edit::SetTask(target.into(), f, positive(value)?)
        } else if plan.constraints.iter().any(|c| c.name == target) {
            let f = match field {
                "weight" => Field::Weight,
                "threshold" => Field::Threshold,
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

    fn undo(&mut self) -> Out {
        let Some(u) = self.undo.pop() else {
            return Err(ReplError::new(Kind::Undo, "nothing to undo")
                .help("`:undo` goes back over the commands that changed the session"));
        };
        if let Some(s) = u.session {
            self.session = s;
        }
        let label = escape(&u.label).into_owned();
        let closed = self.restore(u.state, Some(&format!("the REPL went back (`:undo` of `{label}`)")));
        let at = match &self.state.runner {
            Some(r) => view::status(&self.session.map, r),
            None => "nothing runs".into(),
        };
        let note = if self.trace.is_some() { " (the trace file keeps the rows already written)" } else { "" };
        Ok(format!("undid `{label}`{note}: {at}\n{closed}"))
    }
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
