//! What the user did to the run, by name: replayed on a new plan (a declaration, a
//! setting) and written by `:save` as a scenario. An edit the runner makes from a
//! scenario action (`push`, `remove`, `swap`, `set`) is compiled as that action, through
//! the session, with the script as it stands ([`Compiled`]): the same check and the same
//! action as the scenario `:save` writes.

use super::error::{Kind, ReplError};
use crate::diag::did_you_mean;
use crate::runtime::{Event, Runner};
use crate::session::Planned;
use std::sync::atomic::{AtomicBool, Ordering};

/// A parameter `:set` changes now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// A task's gain or tolerance.
    Gain,
    Tol,
    /// A constraint's weight or threshold.
    Weight,
    Threshold,
}

impl Field {
    pub fn name(self) -> &'static str {
        match self {
            Field::Gain => "gain",
            Field::Tol => "tol",
            Field::Weight => "weight",
            Field::Threshold => "threshold",
        }
    }
}

/// Scenario actions compiled through the session: the `k`-th is the action of the `k`-th
/// edit that has one.
#[derive(Default)]
pub struct Compiled {
    planned: Option<Planned>,
    at: Vec<usize>,
}

impl Compiled {
    pub fn new(planned: Planned, at: Vec<usize>) -> Compiled {
        Compiled { planned: Some(planned), at }
    }

    /// Applies the `k`-th action to `runner`, as a user's edit.
    fn act(&self, runner: &mut Runner, k: usize) -> Result<Event, ReplError> {
        let action = self.planned.as_ref().zip(self.at.get(k)).and_then(|(p, &i)| p.value.scenario.get(i));
        match action {
            Some(a) => runner.act(&a.action).map_err(stack_error),
            None => Err(ReplError::new(Kind::Replay, "internal: the edit has no compiled action")
                .help("`:reset`, then make the edit again")),
        }
    }
}

/// A user's edit of the running stack or its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    Push(String),
    Remove(String),
    Swap(String, String),
    /// `:up` / `:down`, with the task it swapped with (for `:save`).
    Up(String, String),
    Down(String, String),
    Protect(String, bool),
    SetTask(String, Field, f64),
    SetConstraint(String, Field, f64),
}

/// One thing done to the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Done {
    /// This many control periods were run.
    Steps(usize),
    /// An edit at iteration `it`.
    Edit { it: usize, edit: Edit },
    /// A declaration or a setting (`what`: what it declares) applied to the live run at `it`
    /// that changes what the run does: the run before `it` ran under the plan before it.
    Applied { it: usize, what: String },
}

/// A task of the runner's plan by name; an unknown one is an error with did-you-mean.
pub fn task(runner: &Runner, name: &str) -> Result<usize, ReplError> {
    let plan = runner.plan();
    if let Some(i) = plan.tasks.iter().position(|t| t.name == name) {
        return Ok(i);
    }
    let help = if plan.constraints.iter().any(|c| c.name == name) {
        format!("`{name}` is a constraint; this command takes a task")
    } else {
        match did_you_mean(name, plan.tasks.iter().map(|t| t.name.as_str())) {
            Some(c) => format!("did you mean `{c}`?"),
            None => format!("the tasks are {}", list(plan.tasks.iter().map(|t| t.name.as_str()))),
        }
    };
    Err(ReplError::new(Kind::UnknownName, format!("unknown task `{name}`")).help(help))
}

/// A constraint of the runner's plan by name.
pub fn constraint(runner: &Runner, name: &str) -> Option<usize> {
    runner.plan().constraints.iter().position(|c| c.name == name)
}

pub fn list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("`{n}`")).collect();
    if v.is_empty() { "none".into() } else { v.join(", ") }
}

impl Edit {
    /// The command that makes this edit, as typed.
    pub fn command(&self) -> String {
        match self {
            Edit::Push(t) => format!(":push {t}"),
            Edit::Remove(t) => format!(":remove {t}"),
            Edit::Swap(a, b) => format!(":swap {a} {b}"),
            Edit::Up(t, _) => format!(":up {t}"),
            Edit::Down(t, _) => format!(":down {t}"),
            Edit::Protect(t, on) => format!(":protect {t}{}", if *on { "" } else { " off" }),
            Edit::SetTask(t, f, v) | Edit::SetConstraint(t, f, v) => format!(":set {t}.{} {v}", f.name()),
        }
    }

    /// The scenario action of this edit (`None` for `:protect`, which has none).
    pub fn action(&self) -> Option<String> {
        Some(match self {
            Edit::Push(t) => format!("push {t}"),
            Edit::Remove(t) => format!("remove {t}"),
            Edit::Swap(a, b) | Edit::Up(a, b) | Edit::Down(a, b) => format!("swap {a} {b}"),
            Edit::Protect(..) => return None,
            Edit::SetTask(t, f, v) | Edit::SetConstraint(t, f, v) => format!("set {t}.{} = {v}", f.name()),
        })
    }

    /// The scenario action the runner applies for this edit: `None` for `:up`, `:down` and
    /// `:protect`, which the runner makes by itself.
    pub fn compiled_action(&self) -> Option<String> {
        match self {
            Edit::Up(..) | Edit::Down(..) | Edit::Protect(..) => None,
            e => e.action(),
        }
    }

    /// Applies the edit to `runner` through its stack (`action`: its compiled action, for
    /// an edit that has one); the event (or, for `:protect`, a line saying what changed).
    pub fn apply(&self, runner: &mut Runner, action: Option<(&Compiled, usize)>) -> Result<String, ReplError> {
        let event = |e: Event| crate::report::event_line(&e);
        match self {
            Edit::Up(t, _) => {
                let i = task(runner, t)?;
                runner.up(i).map(event).map_err(stack_error)
            }
            Edit::Down(t, _) => {
                let i = task(runner, t)?;
                runner.down(i).map(event).map_err(stack_error)
            }
            Edit::Protect(t, on) => {
                let i = task(runner, t)?;
                runner.protect(i, *on).map_err(stack_error)?;
                Ok(if *on {
                    format!("{t} protected: layer 2 never removes it")
                } else {
                    format!("{t} no longer protected: layer 2 may remove it")
                })
            }
            _ => {
                self.names(runner)?;
                let (compiled, k) = action.ok_or_else(|| {
                    ReplError::new(Kind::Replay, "internal: the edit was not compiled")
                        .help("`:reset`, then make the edit again")
                })?;
                compiled.act(runner, k).map(event)
            }
        }
    }

    /// Checks the names an edit takes, for an error with did-you-mean before anything is
    /// compiled.
    pub fn names(&self, runner: &Runner) -> Result<(), ReplError> {
        match self {
            Edit::Push(t) | Edit::Remove(t) | Edit::Up(t, _) | Edit::Down(t, _) | Edit::Protect(t, _) => {
                task(runner, t).map(|_| ())
            }
            Edit::SetTask(t, ..) => task(runner, t).map(|_| ()),
            Edit::Swap(a, b) => {
                let (a, b) = (task(runner, a)?, task(runner, b)?);
                if a == b {
                    return Err(ReplError::new(Kind::Stack, "a task cannot swap with itself")
                        .help("name two different tasks of the stack"));
                }
                Ok(())
            }
            Edit::SetConstraint(c, ..) => match constraint(runner, c) {
                Some(_) => Ok(()),
                None => Err(ReplError::new(Kind::UnknownName, format!("unknown constraint `{c}`"))
                    .help("`:show NAME` tells what a name is")),
            },
        }
    }
}

/// The actions of a journal's edits, in order, for [`Compiled`].
pub fn actions(journal: &[Done]) -> Vec<String> {
    journal
        .iter()
        .filter_map(|d| match d {
            Done::Edit { edit, .. } => edit.compiled_action(),
            Done::Steps(_) | Done::Applied { .. } => None,
        })
        .collect()
}

/// Replays a journal on a fresh runner (`compiled`: the [`actions`] of the journal), the plan
/// in force from the start (a [`Done::Applied`] says nothing to a replay). A step
/// that fails stops nothing (the run ends as it ends); an edit that no longer fits is an
/// error naming it and its iteration; `stop` set (Ctrl-C) abandons the replay.
pub fn replay(runner: &mut Runner, journal: &[Done], compiled: &Compiled, stop: &AtomicBool) -> Result<(), ReplError> {
    let mut k = 0;
    for d in journal {
        match d {
            Done::Applied { .. } => {}
            Done::Steps(n) => {
                for _ in 0..*n {
                    if stop.swap(false, Ordering::SeqCst) {
                        return Err(interrupted());
                    }
                    if !runner.step().running() {
                        break;
                    }
                }
            }
            Done::Edit { it, edit } => {
                if runner.state().it != *it {
                    return Err(ReplError::new(
                        Kind::Replay,
                        format!(
                            "with this change the run ends at it {} before `{}` (it {it})",
                            runner.state().it,
                            edit.command()
                        ),
                    )
                    .help("`:reset` first, then make the change"));
                }
                let action = edit.compiled_action().map(|_| {
                    k += 1;
                    (compiled, k - 1)
                });
                edit.apply(runner, action).map_err(|e| {
                    ReplError::new(
                        Kind::Replay,
                        format!("with this change `{}` at it {it} no longer fits: {}", edit.command(), e.message),
                    )
                    .help("`:reset` first, then make the change")
                })?;
            }
        }
    }
    Ok(())
}

/// Ctrl-C while the run so far was replayed on a new plan.
pub fn interrupted() -> ReplError {
    ReplError::new(Kind::Replay, "interrupted (Ctrl-C) while the run so far was replayed: nothing changed")
        .help("make the change again, or `:reset` first so that there is less to replay")
}

/// A stack edit the stack refused, with what to do instead.
fn stack_error(e: crate::runtime::StackError) -> ReplError {
    use crate::runtime::StackError as S;
    let help = match &e {
        S::AlreadyIn(_) => "`:stack` shows its level; `:up`, `:down` and `:swap` move it",
        S::NotIn(_) => "`:push` puts it in the stack; `:stack` shows what is in and out",
        S::AtTop(_) => "`:down` lowers it",
        S::AtBottom(_) => "`:up` raises it",
        S::Protected(_) => "`:protect NAME off` lifts the protection",
        _ => "`:stack` shows the stack",
    };
    ReplError::new(Kind::Stack, e.to_string()).help(help)
}
