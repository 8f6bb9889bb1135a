//! Layer 1 as a hierarchy of QPs (`resolution { method: hqp }`): the hard limits of the
//! period (the rows of [`qp::rows`]) above the stack's levels, the avoidance force (23) as
//! the last level (toward `κ f` in the freedom the stack leaves; no open-loop look-ahead
//! term, which needs the law's projector). Each iteration what the hierarchy did is a trace
//! field; a level it did not solve is a `qp_unsolved` event, limits that cannot all hold a
//! `qp_infeasible`, once per episode.

use super::events::{Event, EventKind};
use super::fault::{Failure, Fault};
use super::law::tolerance;
use super::layer1;
use super::outcome::HqpStats;
use super::qp;
use super::snapshot::View;
use super::trace::{HqpTrace, UnsolvedLevel};
use crate::compile::QpCheckPlan;
use crate::qp::hqp::{Limits, Step};
use crate::qp::{Hqp, HqpSolver, Level, Problem};
use nalgebra::DVector;

/// The resolution kept by the runner: its solvers and rows from one period to the next.
pub struct Slot {
    plan: QpCheckPlan,
    solver: HqpSolver,
    rows: Problem,
    /// This iteration's last resolution (the law runs again after a removal).
    last: Option<Resolved>,
    /// The unsolved levels (name, status) and the loosening of the last iteration: an
    /// episode lasts while they repeat.
    unsolved: Vec<(String, &'static str)>,
    loosened: bool,
    pub stats: HqpStats,
}

struct Resolved {
    /// The task of each level, in stack order (the look-ahead task last).
    names: Vec<String>,
    hqp: Hqp,
}

impl Slot {
    pub fn new(plan: QpCheckPlan, k: usize) -> Slot {
        Slot {
            plan,
            solver: HqpSolver::new(qp::settings(&plan)),
            rows: Problem::new(k),
            last: None,
            unsolved: vec![],
            loosened: false,
            stats: HqpStats::default(),
        }
    }

    /// A copy for a forked run (a REPL's `:undo`): the counts and the episode kept, the
    /// solvers built afresh.
    pub fn fork(&self) -> Slot {
        Slot {
            unsolved: self.unsolved.clone(),
            loosened: self.loosened,
            stats: self.stats.clone(),
            ..Slot::new(self.plan, self.rows.dof())
        }
    }

    /// The resolution under new settings (a REPL's new plan): the counts and the episode
    /// kept, as [`Slot::fork`].
    pub fn with_plan(&self, plan: QpCheckPlan) -> Slot {
        Slot {
            unsolved: self.unsolved.clone(),
            loosened: self.loosened,
            stats: self.stats.clone(),
            ..Slot::new(plan, self.rows.dof())
        }
    }

    /// `qd_n` of the stack `order`: the hierarchy's optimum under the period's limits.  (k)
    pub fn law(&mut self, view: &View, order: &[usize]) -> Result<DVector<f64>, Fault> {
        qp::rows(view, self.plan.margin, &mut self.rows);
        let levels: Vec<Level> = layer1::levels(view, order).into_iter().map(|l| Level { j: l.j, ed: l.ed }).collect();
        let rest = view.plan.kappa.map(|kappa| layer1::force(view) * kappa); //            (23)
        let tol = tolerance(view.plan.solver);
        let hqp = self
            .solver
            .resolve_toward(&self.rows, &levels, tol, rest.as_ref())
            .map_err(|e| Fault::new(Failure::Numeric, format!("the hierarchy of QPs: {}", e.message)))?;
        let mut names: Vec<String> = order.iter().map(|&i| view.plan.tasks[i].name.clone()).collect();
        names.extend(view.state.stack.lookahead().filter(|l| l.open_loop.is_none()).map(|l| l.name.clone()));
        let qd = hqp.qd.clone();
        self.last = Some(Resolved { names, hqp });
        Ok(qd)
    }

    /// This iteration's trace field and events, from its last resolution; counted.
    pub fn report(&mut self, view: &View) -> (Option<HqpTrace>, Vec<Event>) {
        let Some(Resolved { names, hqp }) = self.last.take() else {
            return (None, vec![]);
        };
        let rest_name = if view.plan.kappa.is_some() { "avoidance" } else { "smallest qd" };
        let mut unsolved = vec![];
        if let Limits::Unsolved(status) = hqp.limits {
            unsolved.push(UnsolvedLevel { level: 0, task: None, status: status.word() });
        }
        let steps: Vec<Step> = hqp.levels.iter().map(|l| l.step).chain([hqp.rest]).collect();
        for (i, step) in steps.iter().enumerate() {
            if let Step::Unsolved(status) = step {
                unsolved.push(UnsolvedLevel { level: i + 1, task: names.get(i).cloned(), status: status.word() });
            }
        }
        let clock = view.state.clock();
        let n = steps.len();
        let mut events = vec![];
        let now: Vec<(String, &'static str)> =
            unsolved.iter().map(|u| (u.task.clone().unwrap_or_else(|| u.level.to_string()), u.status)).collect();
        for (u, key) in unsolved.iter().zip(&now) {
            if self.unsolved.contains(key) {
                continue;
            }
            let why = match (u.level, &u.task) {
                (0, _) => format!(
                    "the hard limits (level 0) not solved ({}): the levels start from qd = 0 and may break them",
                    u.status
                ),
                (l, Some(t)) => format!(
                    "level {l} of {n} (`{t}`) not solved ({}): it keeps the feasible velocity its solver reached, which may fall short of its optimum",
                    u.status
                ),
                (l, None) => format!(
                    "level {l} of {n} (the last, {rest_name}) not solved ({}): qd is not the one nearest its target",
                    u.status
                ),
            };
            events.push(Event::new(clock.it, clock.t, EventKind::QpUnsolved, u.task.clone(), why));
        }
        let loosened = hqp.limits == Limits::Loosened;
        let words = |b: &[crate::qp::Bound]| b.iter().map(|b| b.to_string()).collect::<Vec<_>>();
        if loosened && !self.loosened {
            let names: Vec<String> = hqp.relaxed.iter().map(|b| format!("`{b}`")).collect();
            let why = format!(
                "no velocity meets every limit: {} conflict; the hierarchy loosens them by the least slack",
                names.join(", ")
            );
            events.push(Event::new(clock.it, clock.t, EventKind::QpInfeasible, None, why));
        }
        self.unsolved = now;
        self.loosened = loosened;
        let s = &mut self.stats;
        s.resolved += 1;
        s.unsolved += usize::from(!unsolved.is_empty());
        s.unsolved_levels += unsolved.len();
        s.loosened += usize::from(loosened);
        let trace = HqpTrace {
            steps: steps.iter().map(|s| step_word(*s)).collect(),
            feasible: !loosened,
            unsolved,
            active: words(&hqp.active),
            relaxed: words(&hqp.relaxed),
        };
        (Some(trace), events)
    }
}

fn step_word(s: Step) -> &'static str {
    match s {
        Step::Closed => "closed",
        Step::ActiveSet => "active_set",
        Step::Qp => "qp",
        Step::NoFreedom => "no_freedom",
        Step::Unsolved(_) => "unsolved",
    }
}
