//! The stack of subtasks, and the only code that changes it: the scenario, layers 2–4 and
//! the REPL all edit it here, so that the out-list, the transition's start and the events
//! stay consistent.
//!
//! Invariants (checked by [`Stack::invariants`]): every declared subtask is in the stack,
//! or out with a reason, or was never pushed; the out-list holds exactly the subtasks that
//! layer 2 removed and that are still out, oldest first; a subtask is in the stack once.

use super::events::{Criteria, Event, EventKind};
use nalgebra::{DMatrix, DVector};

/// When an edit happens (the event's iteration and time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub it: usize,
    pub t: f64,
}

/// Who asked for an edit that no controller made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    Scenario,
    User,
}

impl Origin {
    fn prefix(self) -> &'static str {
        match self {
            Origin::Scenario => "scenario",
            Origin::User => "user",
        }
    }
}

/// Where a declared subtask is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    NeverPushed,
    InStack,
    /// Removed by layer 2 because of a constraint: layer 3 may put it back.
    RemovedBy {
        constraint: usize,
        since: usize,
    },
    /// Taken out by the script or a user: no controller puts it back.
    TakenOut {
        origin: Origin,
        since: usize,
    },
}

/// A subtask out of the stack, linked to the constraint that removed it.
#[derive(Clone, Debug, PartialEq)]
pub struct Out {
    pub task: usize,
    pub by: usize,
    pub since: usize,
}

/// Every removal by layer 2, for layer 4 (dead-lock detection, the joint of (49)).
#[derive(Clone, Debug, PartialEq)]
pub struct RemovalRecord {
    pub task: usize,
    pub by: usize,
    pub it: usize,
    /// The subtask's error norm when it was removed.
    pub error: f64,
    /// The joint whose limit the prediction crossed, for a joint-limit removal, and
    /// whether that limit is its upper one.
    pub joint: Option<(usize, bool)>,
}

/// The special task layer 4 puts at the top of the stack: `e = S q − target`.
#[derive(Clone, Debug, PartialEq)]
pub struct LookaheadTask {
    pub name: String,
    /// Selection of the servoed joints.                                      (m, k)
    pub select: DMatrix<f64>,
    pub target: DVector<f64>, //                                              (m)
    pub gain: f64,
    /// Open-loop velocity instead of a servo (the `random` strategy).          (k)
    pub open_loop: Option<DVector<f64>>,
    pub started: usize,
    /// The iteration at which an open-loop displacement ends.
    pub until: Option<usize>,
    /// The removed subtask whose progress stops the look-ahead.
    pub watched: usize,
}

/// What a layer decided this iteration; [`Stack::apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Decision {
    /// Layer 2: remove `task` because constraint `by` is predicted violated.
    Remove {
        task: usize,
        by: usize,
        predicted: f64,
        threshold: f64,
        why: String,
        criteria: Vec<Criteria>,
        error: f64,
        joint: Option<(usize, bool)>,
    },
    /// Layer 2: a violation is predicted but every subtask in the stack is protected.
    NothingToRemove { by: usize, predicted: f64, threshold: f64, why: String },
    /// Layer 3: the way to complete `task` is safe for the constraint that removed it.
    PushBack { task: usize, worst: f64, threshold: f64, why: String },
    /// Layer 4: start a look-ahead with this task.
    StartLookahead { task: LookaheadTask, why: String },
    /// Layer 4: the look-ahead task heads for its next waypoint.
    Retarget { target: DVector<f64> },
    /// Layer 4: the look-ahead is over.
    StopLookahead { why: String },
}

/// An edit the stack cannot make; the message names the task.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StackError {
    #[error("{0} is already in the stack")]
    AlreadyIn(String),
    #[error("{0} is not in the stack")]
    NotIn(String),
    #[error("{0} is protected: layer 2 never removes it")]
    Protected(String),
    #[error("{0} was not removed by a constraint")]
    NotRemovedByConstraint(String),
    #[error("{0} already has the highest priority")]
    AtTop(String),
    #[error("a swap of {0} with itself changes nothing")]
    SwapItself(String),
    #[error("{0} already has the lowest priority")]
    AtBottom(String),
    #[error("a look-ahead ({0}) is already running")]
    LookaheadRunning(String),
    #[error("no look-ahead is running")]
    NoLookahead,
    #[error("there is no task number {0}")]
    NoSuchTask(usize),
}

/// The stack: the order of the subtasks, where every other one is, and the look-ahead task.
#[derive(Clone, Debug)]
pub struct Stack {
    tasks: Vec<String>,
    constraints: Vec<String>,
    protected: Vec<bool>,
    /// Highest priority first.
    order: Vec<usize>,
    status: Vec<Status>,
    out: Vec<Out>,
    removals: Vec<RemovalRecord>,
    lookahead: Option<LookaheadTask>,
    /// Layer 2 found nothing to remove since the last edit: one event per stack.
    blocked: bool,
    /// An edit since [`Stack::take_changed`]: the transition starts again.
    changed: bool,
}

impl Stack {
    /// A stack of `initial` (highest priority first) over the declared tasks.
    pub fn new(tasks: Vec<String>, constraints: Vec<String>, protected: Vec<bool>, initial: &[usize]) -> Stack {
        let mut status = vec![Status::NeverPushed; tasks.len()];
        for &i in initial {
            status[i] = Status::InStack;
        }
        Stack {
            tasks,
            constraints,
            protected,
            order: initial.to_vec(),
            status,
            out: vec![],
            removals: vec![],
            lookahead: None,
            blocked: false,
            changed: false,
        }
    }

    /// The last net's restart: every subtask layer 2 removed back in the stack, in the
    /// order of `initial` (the script's stack), then the tasks the script's scenario or a
    /// user pushed since, in their order; no look-ahead, no removal records. A task the
    /// scenario or a user took out stays out.
    pub fn restarted(&self, initial: &[usize]) -> Stack {
        let live = |t: &usize| self.order.contains(t) || self.out.iter().any(|o| o.task == *t);
        let mut order: Vec<usize> = initial.iter().copied().filter(live).collect();
        let pushed = self.order.iter().chain(self.out.iter().map(|o| &o.task));
        for &t in pushed {
            if !order.contains(&t) {
                order.push(t);
            }
        }
        let mut s = Stack::new(self.tasks.clone(), self.constraints.clone(), self.protected.clone(), &order);
        for (t, status) in self.status.iter().enumerate() {
            if matches!(status, Status::TakenOut { .. }) {
                s.status[t] = *status;
            }
        }
        s.changed = true;
        s
    }

    /// The subtasks in the stack, highest priority first (the look-ahead task apart).
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// The subtasks layer 2 removed and that are still out, oldest first.
    pub fn out(&self) -> &[Out] {
        &self.out
    }

    pub fn status(&self, task: usize) -> Status {
        self.status.get(task).copied().unwrap_or(Status::NeverPushed)
    }

    pub fn contains(&self, task: usize) -> bool {
        self.status(task) == Status::InStack
    }

    pub fn is_protected(&self, task: usize) -> bool {
        self.protected.get(task).copied().unwrap_or(false)
    }

    pub fn lookahead(&self) -> Option<&LookaheadTask> {
        self.lookahead.as_ref()
    }

    pub fn removals(&self) -> &[RemovalRecord] {
        &self.removals
    }

    pub fn task_name(&self, task: usize) -> &str {
        self.tasks.get(task).map_or("?", String::as_str)
    }

    pub fn constraint_name(&self, c: usize) -> &str {
        self.constraints.get(c).map_or("?", String::as_str)
    }

    /// The names in the stack, highest priority first, the look-ahead task last.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.order.iter().map(|&i| self.tasks[i].clone()).collect();
        v.extend(self.lookahead.as_ref().map(|l| l.name.clone()));
        v
    }

    /// Whether the stack changed since the last call (and resets the flag).
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    fn edited(&mut self) {
        self.changed = true;
        self.blocked = false;
    }

    fn known(&self, task: usize) -> Result<String, StackError> {
        self.tasks.get(task).cloned().ok_or(StackError::NoSuchTask(task))
    }

    fn position(&self, task: usize) -> Result<usize, StackError> {
        let name = self.known(task)?;
        self.order.iter().position(|&i| i == task).ok_or(StackError::NotIn(name))
    }

    fn event(&self, c: Clock, kind: EventKind, task: Option<usize>, why: impl Into<String>) -> Event {
        Event::new(c.it, c.t, kind, task.map(|i| self.tasks[i].clone()), why)
    }

    /// Pushes a subtask at the top of the stack (lowest priority). A subtask layer 2 had
    /// removed leaves the out-list.
    pub fn push(&mut self, task: usize, origin: Origin, c: Clock) -> Result<Event, StackError> {
        let name = self.known(task)?;
        if self.contains(task) {
            return Err(StackError::AlreadyIn(name));
        }
        self.out.retain(|o| o.task != task);
        self.order.push(task);
        self.status[task] = Status::InStack;
        self.edited();
        Ok(self.event(c, EventKind::Push, Some(task), format!("{}: pushed at the top of the stack", origin.prefix())))
    }

    /// Takes a subtask out for good: no controller puts it back. A subtask layer 2 had
    /// removed stays out, but leaves the out-list, so layer 3 no longer puts it back.
    pub fn remove(&mut self, task: usize, origin: Origin, c: Clock) -> Result<Event, StackError> {
        let name = self.known(task)?;
        let why = match self.status(task) {
            Status::InStack => {
                self.order.retain(|&i| i != task);
                format!("{}: removed from the stack", origin.prefix())
            }
            Status::RemovedBy { constraint, .. } => {
                self.out.retain(|o| o.task != task);
                format!(
                    "{}: kept out of the stack (it was out for {}); it will not be put back",
                    origin.prefix(),
                    self.constraints[constraint]
                )
            }
            Status::NeverPushed | Status::TakenOut { .. } => return Err(StackError::NotIn(name)),
        };
        self.status[task] = Status::TakenOut { origin, since: c.it };
        self.edited();
        Ok(self.event(c, EventKind::Remove, Some(task), why))
    }

    /// Swaps the priorities of two subtasks in the stack.
    pub fn swap(&mut self, a: usize, b: usize, origin: Origin, c: Clock) -> Result<Event, StackError> {
        let (pa, pb) = (self.position(a)?, self.position(b)?);
        if pa == pb {
            return Err(StackError::SwapItself(self.tasks[a].clone()));
        }
        self.order.swap(pa, pb);
        self.edited();
        Ok(self.event(c, EventKind::Swap, Some(a), format!("{}: swapped with {}", origin.prefix(), self.tasks[b])))
    }

    /// Raises a subtask one level (swaps it with the one above).
    pub fn up(&mut self, task: usize, origin: Origin, c: Clock) -> Result<Event, StackError> {
        let p = self.position(task)?;
        if p == 0 {
            return Err(StackError::AtTop(self.tasks[task].clone()));
        }
        self.swap(task, self.order[p - 1], origin, c)
    }

    /// Lowers a subtask one level (swaps it with the one below).
    pub fn down(&mut self, task: usize, origin: Origin, c: Clock) -> Result<Event, StackError> {
        let p = self.position(task)?;
        if p + 1 >= self.order.len() {
            return Err(StackError::AtBottom(self.tasks[task].clone()));
        }
        self.swap(task, self.order[p + 1], origin, c)
    }

    /// Protects a subtask from layer 2 (or lifts the protection).
    pub fn protect(&mut self, task: usize, on: bool) -> Result<(), StackError> {
        self.known(task)?;
        self.protected[task] = on;
        Ok(())
    }

    /// Carries out a layer's decision. `Ok(None)`: nothing to report (a repeated "nothing
    /// to remove", a new waypoint).
    pub fn apply(&mut self, d: Decision, c: Clock) -> Result<Option<Event>, StackError> {
        match d {
            Decision::Remove { task, by, predicted, threshold, why, criteria, error, joint } => {
                let p = self.position(task)?;
                if self.is_protected(task) {
                    return Err(StackError::Protected(self.tasks[task].clone()));
                }
                self.order.remove(p);
                self.status[task] = Status::RemovedBy { constraint: by, since: c.it };
                self.out.push(Out { task, by, since: c.it });
                self.removals.push(RemovalRecord { task, by, it: c.it, error, joint });
                self.edited();
                let mut e = self.event(c, EventKind::Remove, Some(task), why);
                e.by = Some(self.constraints[by].clone());
                // An unbounded prediction (a point behind the camera) is told in `why`, not as a number.
                (e.predicted, e.threshold, e.criteria) =
                    (Some(predicted).filter(|p| p.is_finite()), Some(threshold), criteria);
                Ok(Some(e))
            }
            Decision::NothingToRemove { by, predicted, threshold, why } => {
                if std::mem::replace(&mut self.blocked, true) {
                    return Ok(None);
                }
                let mut e = self.event(c, EventKind::Remove, None, why);
                e.by = Some(self.constraints[by].clone());
                (e.predicted, e.threshold) = (Some(predicted).filter(|p| p.is_finite()), Some(threshold));
                Ok(Some(e))
            }
            Decision::PushBack { task, worst, threshold, why } => {
                let name = self.known(task)?;
                let k = self.out.iter().position(|o| o.task == task).ok_or(StackError::NotRemovedByConstraint(name))?;
                let by = self.out.remove(k).by;
                self.order.push(task);
                self.status[task] = Status::InStack;
                self.edited();
                let mut e = self.event(c, EventKind::Pushback, Some(task), why);
                e.by = Some(self.constraints[by].clone());
                (e.predicted, e.threshold) = (Some(worst), Some(threshold));
                Ok(Some(e))
            }
            Decision::StartLookahead { task, why } => {
                if let Some(l) = &self.lookahead {
                    return Err(StackError::LookaheadRunning(l.name.clone()));
                }
                let e = Event::new(c.it, c.t, EventKind::LookaheadStart, Some(task.name.clone()), why);
                self.lookahead = Some(task);
                self.changed = true;
                Ok(Some(e))
            }
            Decision::Retarget { target } => {
                let l = self.lookahead.as_mut().ok_or(StackError::NoLookahead)?;
                l.target = target;
                Ok(None)
            }
            Decision::StopLookahead { why } => {
                let l = self.lookahead.take().ok_or(StackError::NoLookahead)?;
                self.changed = true;
                Ok(Some(Event::new(c.it, c.t, EventKind::LookaheadStop, Some(l.name), why)))
            }
        }
    }

    /// This stack over another plan's declarations (a REPL's new plan), by name: `task[i]`
    /// is the new index of subtask `i` (`None`: no longer declared), `constraint[c]` that of
    /// constraint `c`; `protected` is the new plan's protection, the live one carried over.
    /// Order, statuses, the out-list, the removal records and the look-ahead task are kept;
    /// a subtask no longer declared leaves (said in the returned lines). `Err` says why the
    /// stack cannot be carried over (the look-ahead watches a subtask that went, a removal's
    /// constraint went).
    pub fn rebase(
        &self,
        names: (Vec<String>, Vec<String>),
        protected: Vec<bool>,
        task: &[Option<usize>],
        constraint: &[Option<usize>],
    ) -> Result<(Stack, Vec<String>), String> {
        let (tasks, constraints) = names;
        let mut status = vec![Status::NeverPushed; tasks.len()];
        let mut left = vec![];
        for (i, s) in self.status.iter().enumerate() {
            let name = &self.tasks[i];
            match (task.get(i).copied().flatten(), *s) {
                (None, Status::InStack) => left.push(format!("{name} is no longer declared: it left the stack")),
                (None, Status::RemovedBy { .. }) => {
                    left.push(format!("{name} is no longer declared: it left the out-list"));
                }
                (None, _) => {}
                (Some(j), Status::RemovedBy { constraint: c, since }) => match constraint.get(c).copied().flatten() {
                    Some(k) => status[j] = Status::RemovedBy { constraint: k, since },
                    None => {
                        return Err(format!(
                            "{name} is out because of {}, which is no longer declared",
                            self.constraints[c]
                        ));
                    }
                },
                (Some(j), s) => status[j] = s,
            }
        }
        let lookahead = match &self.lookahead {
            Some(l) => match task.get(l.watched).copied().flatten() {
                Some(w) => Some(LookaheadTask { watched: w, ..l.clone() }),
                None => {
                    return Err(format!(
                        "the look-ahead watches {}, which is no longer declared",
                        self.tasks[l.watched]
                    ));
                }
            },
            None => None,
        };
        let map = |i: usize| task.get(i).copied().flatten();
        let map_c = |c: usize| constraint.get(c).copied().flatten();
        let out = self.out.iter().filter_map(|o| Some(Out { task: map(o.task)?, by: map_c(o.by)?, since: o.since }));
        let removals = self
            .removals
            .iter()
            .filter_map(|r| Some(RemovalRecord { task: map(r.task)?, by: map_c(r.by)?, ..r.clone() }))
            .collect();
        let stack = Stack {
            tasks,
            constraints,
            protected,
            order: self.order.iter().filter_map(|&i| map(i)).collect(),
            status,
            out: out.collect(),
            removals,
            lookahead,
            blocked: self.blocked,
            // A subtask that left changes the law: the transition starts again.
            changed: self.changed || !left.is_empty(),
        };
        Ok((stack, left))
    }

    /// The protection of every subtask, by index.
    pub fn protections(&self) -> &[bool] {
        &self.protected
    }

    /// The invariants of the module doc; `Err` names the first one broken.
    pub fn invariants(&self) -> Result<(), String> {
        for (i, name) in self.tasks.iter().enumerate() {
            let n = self.order.iter().filter(|&&x| x == i).count();
            let outs = self.out.iter().filter(|o| o.task == i).count();
            let ok = match self.status[i] {
                Status::InStack => n == 1 && outs == 0,
                Status::RemovedBy { constraint, .. } => {
                    n == 0 && outs == 1 && self.out.iter().any(|o| o.task == i && o.by == constraint)
                }
                Status::NeverPushed | Status::TakenOut { .. } => n == 0 && outs == 0,
            };
            if !ok {
                return Err(format!("{name}: status {:?}, {n} times in the stack, {outs} times out", self.status[i]));
            }
        }
        if self.out.windows(2).any(|w| w[0].since > w[1].since) {
            return Err("the out-list is not oldest first".into());
        }
        Ok(())
    }
}
