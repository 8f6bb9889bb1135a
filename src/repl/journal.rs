//! What the user did to the run, by name: replayed on a new plan (a declaration, a
//! setting) and written by `:save` as a scenario.

use super::error::{Kind, ReplError};
use crate::compile::{ActionPlan, ConstraintField, Plan, TaskField};
use crate::diag::did_you_mean;
use crate::runtime::{Event, Runner};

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
    SetTask(String, TaskField, f64),
    SetConstraint(String, ConstraintField, f64),
}

/// One thing done to the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Done {
    /// This many control periods were run.
    Steps(usize),
    /// An edit at iteration `it`.
    Edit { it: usize, edit: Edit },
}

/// A task of the plan by name; an unknown one is an error with did-you-mean.
pub fn task(plan: &Plan, name: &str) -> Result<usize, ReplError> {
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

/// A constraint of the plan by name.
pub fn constraint(plan: &Plan, name: &str) -> Option<usize> {
    plan.constraints.iter().position(|c| c.name == name)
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
            Edit::SetTask(t, f, v) => format!(":set {t}.{} {v}", task_field(*f)),
            Edit::SetConstraint(c, f, v) => format!(":set {c}.{} {v}", constraint_field(*f)),
        }
    }

    /// The scenario action of this edit (`None` for `:protect`, which has none).
    pub fn action(&self) -> Option<String> {
        Some(match self {
            Edit::Push(t) => format!("push {t}"),
            Edit::Remove(t) => format!("remove {t}"),
            Edit::Swap(a, b) | Edit::Up(a, b) | Edit::Down(a, b) => format!("swap {a} {b}"),
            Edit::Protect(..) => return None,
            Edit::SetTask(t, f, v) => format!("set {t}.{} = {v}", task_field(*f)),
            Edit::SetConstraint(c, f, v) => format!("set {c}.{} = {v}", constraint_field(*f)),
        })
    }

    /// Applies the edit to `runner` through its stack; the event (or, for `:protect`, a
    /// line saying what changed).
    pub fn apply(&self, runner: &mut Runner) -> Result<String, ReplError> {
        let plan = runner.plan().clone();
        let stack_err = stack_error;
        let event = |e: Event| crate::report::event_line(&e);
        let act = |runner: &mut Runner, a: ActionPlan| runner.act(&a).map(event).map_err(stack_err);
        match self {
            Edit::Push(t) => act(runner, ActionPlan::Push(task(&plan, t)?)),
            Edit::Remove(t) => act(runner, ActionPlan::Pop(task(&plan, t)?)),
            Edit::Swap(a, b) => {
                let (a, b) = (task(&plan, a)?, task(&plan, b)?);
                if a == b {
                    return Err(ReplError::new(Kind::Stack, "a task cannot swap with itself")
                        .help("name two different tasks of the stack"));
                }
                act(runner, ActionPlan::Swap(a, b))
            }
            Edit::Up(t, _) => runner.up(task(&plan, t)?).map(event).map_err(stack_err),
            Edit::Down(t, _) => runner.down(task(&plan, t)?).map(event).map_err(stack_err),
            Edit::Protect(t, on) => {
                runner.protect(task(&plan, t)?, *on).map_err(stack_err)?;
                Ok(if *on {
                    format!("{t} protected: layer 2 never removes it")
                } else {
                    format!("{t} no longer protected: layer 2 may remove it")
                })
            }
            Edit::SetTask(t, field, value) => {
                act(runner, ActionPlan::SetTask { task: task(&plan, t)?, field: *field, value: *value })
            }
            Edit::SetConstraint(c, field, value) => {
                let i = constraint(&plan, c).ok_or_else(|| {
                    ReplError::new(Kind::UnknownName, format!("unknown constraint `{c}`"))
                        .help("`:show NAME` tells what a name is")
                })?;
                act(runner, ActionPlan::SetConstraint { constraint: i, field: *field, value: *value })
            }
        }
    }
}

pub fn task_field(f: TaskField) -> &'static str {
    match f {
        TaskField::Gain => "gain",
        TaskField::Tol => "tol",
    }
}

pub fn constraint_field(f: ConstraintField) -> &'static str {
    match f {
        ConstraintField::Weight => "weight",
        ConstraintField::Threshold => "threshold",
    }
}

/// Replays a journal on a fresh runner. A step that fails stops nothing (the run ends as
/// it ends); an edit that no longer fits is an error naming it and its iteration.
pub fn replay(runner: &mut Runner, journal: &[Done]) -> Result<(), ReplError> {
    for d in journal {
        match d {
            Done::Steps(n) => {
                for _ in 0..*n {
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
                edit.apply(runner).map_err(|e| {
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
