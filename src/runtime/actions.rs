//! The edits no controller makes — the scenario's timed actions and a user's commands —
//! applied to the run state, stack edits through [`Stack`](super::stack::Stack).

use super::events::{Event, EventKind};
use super::stack::{Origin, StackError};
use super::state::State;
use crate::compile::{ActionPlan, ConstraintField, Plan, TaskField};
use crate::sim::scene::Scene;

/// What an action did: its event, and whether the law must start a transition.
pub struct Applied {
    pub event: Event,
    pub changed: bool,
}

/// Applies one action. A stack edit that cannot be made is an error naming the task.
pub fn apply(
    plan: &Plan,
    state: &mut State,
    scene: &mut Scene,
    action: &ActionPlan,
    origin: Origin,
) -> Result<Applied, StackError> {
    let c = state.clock();
    let prefix = match origin {
        Origin::Scenario => "scenario",
        Origin::User => "user",
    };
    let stack_edit = |event| Ok(Applied { event, changed: true });
    match action {
        ActionPlan::Push(i) => stack_edit(state.stack.push(*i, origin, c)?),
        ActionPlan::Remove(i) => stack_edit(state.stack.remove(*i, origin, c)?),
        ActionPlan::Swap(a, b) => stack_edit(state.stack.swap(*a, *b, origin, c)?),
        ActionPlan::SetTask { task, field, value } => {
            let (slot, what) = match field {
                TaskField::Gain => (&mut state.gains, "gain"),
                TaskField::Tol => (&mut state.tols, "tol"),
            };
            let old = slot.get_mut(*task).ok_or(StackError::NoSuchTask(*task))?;
            let same = *old == *value;
            *old = *value;
            let name = plan.tasks[*task].name.clone();
            let note = if same { " (unchanged)" } else { "" };
            let event = Event::new(c.it, c.t, EventKind::Set, Some(name), format!("{prefix}: {what} = {value}{note}"));
            // Not a stack change, but a new gain makes the law jump: smooth it too. The same
            // gain, or a tolerance (it only decides convergence), leaves the law as it was.
            Ok(Applied { event, changed: *field == TaskField::Gain && !same })
        }
        ActionPlan::SetConstraint { constraint, field, value } => {
            let (slot, what) = match field {
                ConstraintField::Weight => (&mut state.weights, "weight"),
                ConstraintField::Threshold => (&mut state.thresholds, "threshold"),
            };
            if let Some(old) = slot.get_mut(*constraint) {
                *old = *value;
            }
            let mut event = Event::new(c.it, c.t, EventKind::Set, None, format!("{prefix}: {what} = {value}"));
            event.by = plan.constraints.get(*constraint).map(|k| k.name.clone());
            Ok(Applied { event, changed: false })
        }
        ActionPlan::Move { object, to, over } => {
            scene.start_move(*object, *to, c.t, *over);
            let o = &plan.objects[*object];
            let mut event = Event::new(
                c.it,
                c.t,
                EventKind::Move,
                None,
                format!("{prefix}: {} to [{:.3}, {:.3}, {:.3}] over {} s", o.name, to[0], to[1], to[2], over),
            );
            event.by = Some(o.name.clone());
            Ok(Applied { event, changed: false })
        }
    }
}
