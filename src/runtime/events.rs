//! What happened during a run and why: stack changes, removals, push-backs, look-aheads.

use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The scenario or a user pushed a task at the top of the stack.
    Push,
    Swap,
    Set,
    Move,
    /// A subtask left the stack: layer 2 removed it (`by` names the constraint), or the
    /// scenario's `remove` or a user's `:remove` took it out (no `by`; `why` says who) —
    /// one kind, named as the action that does it.
    Remove,
    /// Layer 3 put a subtask back.
    Pushback,
    LookaheadStart,
    LookaheadStop,
    /// The QP check: the stack's command breaks a hard limit the QP can meet (once per episode).
    QpCorrect,
    /// The QP check: no velocity meets every hard limit (once per episode).
    QpInfeasible,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Push => "push",
            EventKind::Swap => "swap",
            EventKind::Set => "set",
            EventKind::Move => "move",
            EventKind::Remove => "remove",
            EventKind::Pushback => "pushback",
            EventKind::LookaheadStart => "lookahead_start",
            EventKind::LookaheadStop => "lookahead_stop",
            EventKind::QpCorrect => "qp_correct",
            EventKind::QpInfeasible => "qp_infeasible",
        }
    }

    pub fn changes_stack(self) -> bool {
        !matches!(self, EventKind::Set | EventKind::Move | EventKind::QpCorrect | EventKind::QpInfeasible)
    }
}

/// The removal criteria of one candidate (figures 11 and 19 of the paper).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Criteria {
    pub task: String,
    #[serde(serialize_with = "super::finite::num")]
    pub c1: f64,
    #[serde(serialize_with = "super::finite::num")]
    pub c2: f64,
    /// Sum of ranks when the criterion is `both` (lower is removed first); none for a
    /// protected subtask, which is no candidate.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "super::finite::opt")]
    pub rank: Option<f64>,
    pub protected: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    pub it: usize,
    #[serde(serialize_with = "super::finite::num")]
    pub t: f64,
    pub kind: EventKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// The constraint behind the event, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by: Option<String>,
    /// One line saying why, for the timeline.
    pub why: String,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "super::finite::opt")]
    pub predicted: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "super::finite::opt")]
    pub threshold: Option<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub criteria: Vec<Criteria>,
}

impl Event {
    pub fn new(it: usize, t: f64, kind: EventKind, task: Option<String>, why: impl Into<String>) -> Event {
        Event { it, t, kind, task, by: None, why: why.into(), predicted: None, threshold: None, criteria: vec![] }
    }
}
