//! A run carried onto a new plan (a REPL's declaration or setting): the robot where it is,
//! the iteration, the events, the stack by subtask name, the layers' memories; from the
//! next step on the run follows the new plan. What cannot be carried over is said, and
//! nothing is changed then (the REPL replays the run on the new plan instead).

use super::{Runner, Stats, with_overrides};
use crate::compile::{ActionPlan, Plan};
use crate::runtime::{hqp, qp};
use std::sync::Arc;

/// What a rebase did: lines to tell (a subtask that is no longer declared left the stack),
/// and whether the new plan changes what the run does from now on (a setting, a new
/// constraint or object, a new parameter): the run so far then ran under the old plan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rebased {
    pub notes: Vec<String>,
    pub changed: bool,
}

/// The index in `new` of each name of `old` (`None`: not declared any more).
fn by_name<'a>(old: impl Iterator<Item = &'a str>, new: &[&str]) -> Vec<Option<usize>> {
    let index: std::collections::HashMap<&str, usize> = new.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    old.map(|n| index.get(n).copied()).collect()
}

/// The value of each new declaration: the live one when the new plan declares what the old
/// one did (a user's `:set` stands), the new plan's when it changed it.
fn carried<T: Copy + PartialEq>(old: &[T], new: &[T], live: &[T], map: &[Option<usize>]) -> Vec<T> {
    let mut out = new.to_vec();
    for (i, j) in map.iter().enumerate() {
        if let (Some(j), Some(o), Some(l)) = (j, old.get(i), live.get(i)) {
            if *o == out[*j] {
                out[*j] = *l;
            }
        }
    }
    out
}

/// The old plan's names mapped to the new one's: tasks, constraints, objects.
struct Maps {
    tasks: Vec<Option<usize>>,
    constraints: Vec<Option<usize>>,
    objects: Vec<Option<usize>>,
}

impl Maps {
    fn new(old: &Plan, new: &Plan) -> Maps {
        let tasks: Vec<&str> = new.tasks.iter().map(|t| t.name.as_str()).collect();
        let constraints: Vec<&str> = new.constraints.iter().map(|c| c.name.as_str()).collect();
        let objects: Vec<&str> = new.objects.iter().map(|o| o.name.as_str()).collect();
        Maps {
            tasks: by_name(old.tasks.iter().map(|t| t.name.as_str()), &tasks),
            constraints: by_name(old.constraints.iter().map(|c| c.name.as_str()), &constraints),
            objects: by_name(old.objects.iter().map(|o| o.name.as_str()), &objects),
        }
    }

    fn task(&self, i: usize) -> Option<usize> {
        self.tasks.get(i).copied().flatten()
    }

    /// An action of the old plan in the new plan's indices.
    fn action(&self, a: &ActionPlan) -> Option<ActionPlan> {
        let c = |i: usize| self.constraints.get(i).copied().flatten();
        Some(match a {
            ActionPlan::Push(i) => ActionPlan::Push(self.task(*i)?),
            ActionPlan::Remove(i) => ActionPlan::Remove(self.task(*i)?),
            ActionPlan::Swap(a, b) => ActionPlan::Swap(self.task(*a)?, self.task(*b)?),
            ActionPlan::SetTask { task, field, value } => {
                ActionPlan::SetTask { task: self.task(*task)?, field: *field, value: *value }
            }
            ActionPlan::SetConstraint { constraint, field, value } => {
                ActionPlan::SetConstraint { constraint: c(*constraint)?, field: *field, value: *value }
            }
            ActionPlan::Move { object, to, over } => {
                ActionPlan::Move { object: self.objects.get(*object).copied().flatten()?, to: *to, over: *over }
            }
        })
    }
}

/// Why the run so far cannot be carried onto `new` as it stands: what it is made of (the
/// robot, the camera and target, the start, the period, the seed, the resolution, the
/// initial stack) changed, so the robot would not be where it is.
fn foundations(old: &Plan, new: &Plan, maps: &Maps) -> Result<(), String> {
    let robot = |p: &Plan| format!("{:?}", (&p.robot.model, &p.robot.q_min, &p.robot.q_max, &p.robot.prismatic));
    let world = |p: &Plan| format!("{:?}", p.world.as_ref().map(|w| (w.intrinsics, w.image, &w.target, w.desired)));
    // A subtask no longer declared is not in the new initial stack either.
    let stack: Vec<usize> = old.stack.iter().filter_map(|&i| maps.task(i)).collect();
    let checks = [
        (robot(old) == robot(new), "the robot changed"),
        (world(old) == world(new), "the camera, the target or the desired view changed"),
        (old.start == new.start, "the start changed"),
        (old.run.dt == new.run.dt, "the period `dt` changed"),
        (old.run.seed == new.run.seed, "the seed changed"),
        (old.resolution == new.resolution, "the resolution method changed"),
        (stack == new.stack, "the initial stack changed"),
    ];
    match checks.iter().find(|(same, _)| !same) {
        Some((_, why)) => Err(why.to_string()),
        None => Ok(()),
    }
}

/// The scenario actions already applied must be the new plan's first ones, and its next one
/// must still be ahead (`last`: the time of the last step, `None` before the first).
fn scenario(old: &Plan, new: &Plan, maps: &Maps, done: usize, last: Option<f64>) -> Result<(), String> {
    for (i, a) in old.scenario.iter().take(done).enumerate() {
        let same =
            new.scenario.get(i).is_some_and(|b| b.time == a.time && maps.action(&a.action).as_ref() == Some(&b.action));
        if !same {
            return Err("the scenario changed before now".into());
        }
    }
    match (new.scenario.get(done), last) {
        (Some(a), Some(t)) if a.time <= t + 1e-9 => {
            Err(format!("the scenario has an action at {} s, before now", a.time))
        }
        _ => Ok(()),
    }
}

/// Does the new plan change what the run would have done so far (beyond new tasks out of
/// the stack, constants, `expect`s and scenario actions still ahead)?
fn changes_dynamics(old: &Plan, new: &Plan, maps: &Maps) -> bool {
    let settings = |p: &Plan| {
        format!(
            "{:?}",
            (
                (p.transition, p.kappa, &p.remove, &p.pushback, &p.lookahead, p.solver, p.qp_check, p.run, p.fallback),
                // New scenario actions are all ahead (`scenario` checks it): not counted.
                (&p.robot.v_max, &p.constraints, &p.objects),
            )
        )
    };
    let tasks = maps.tasks.iter().enumerate().any(|(i, j)| match j {
        Some(j) => {
            let (a, b) = (&old.tasks[i], &new.tasks[*j]);
            a.gain != b.gain || a.tol != b.tol || old.protected.get(i) != new.protected.get(*j)
        }
        None => true,
    });
    tasks || settings(old) != settings(new)
}

impl Runner {
    /// Carries the run onto `plan` (a REPL's declaration or setting): the robot state, the
    /// iteration, the trace and events so far, the stack by subtask name (order, removed and
    /// taken-out subtasks, protections, the look-ahead task), the look-ahead's memory, the
    /// parameters a user set (unless the new plan changes them) and the scene's moves are
    /// kept; new tasks are declared out of the stack (the initial stack cannot change), new
    /// constraints and objects count from the next step (so do a new task's statistics:
    /// its largest error is the largest since it was declared). `Err` says why the run
    /// cannot be carried over, and the runner is left as it was.
    pub fn rebase(&mut self, plan: Arc<Plan>) -> Result<Rebased, String> {
        let plan = with_overrides(plan, &self.overrides);
        let old = self.plan.clone();
        let maps = Maps::new(&old, &plan);
        foundations(&old, &plan, &maps)?;
        let it = self.state.it;
        let last = (it > 0).then(|| (it - 1) as f64 * self.state.dt);
        scenario(&old, &plan, &maps, self.next_action, last)?;
        let budget = self.overrides.max_steps.unwrap_or(plan.run.max_steps);
        if budget < it {
            return Err(format!("the budget of {budget} iterations ends before it {it}"));
        }
        if self.state.stack.lookahead().is_some() && plan.lookahead.is_none() {
            return Err("a look-ahead runs and the new plan has no `lookahead`".into());
        }
        let names = (
            plan.tasks.iter().map(|t| t.name.clone()).collect(),
            plan.constraints.iter().map(|c| c.name.clone()).collect(),
        );
        let protected = carried(&old.protected, &plan.protected, self.state.stack.protections(), &maps.tasks);
        let (stack, notes) = self.state.stack.rebase(names, protected, &maps.tasks, &maps.constraints)?;
        // Nothing fails from here: the runner changes only once the whole state maps.
        let changed = changes_dynamics(&old, &plan, &maps);
        self.carry_state(&old, &plan, &maps, stack);
        self.carry_slots(&old, &plan);
        // A new plan gives the script's method back: the ladder watches afresh.
        self.watch = super::fallback::Watch::default();
        self.max_steps = budget;
        self.pending_change |= !notes.is_empty();
        self.plan = plan;
        Ok(Rebased { notes, changed })
    }

    /// The state, the statistics and the scene over the new plan's declarations.
    fn carry_state(&mut self, old: &Plan, new: &Plan, maps: &Maps, stack: crate::runtime::Stack) {
        let s = &mut self.state;
        let field = |p: &Plan, f: fn(&crate::compile::TaskPlan) -> f64| p.tasks.iter().map(f).collect::<Vec<_>>();
        let cfield =
            |p: &Plan, f: fn(&crate::compile::ConstraintPlan) -> f64| p.constraints.iter().map(f).collect::<Vec<_>>();
        s.gains = carried(&field(old, |t| t.gain), &field(new, |t| t.gain), &s.gains, &maps.tasks);
        s.tols = carried(&field(old, |t| t.tol), &field(new, |t| t.tol), &s.tols, &maps.tasks);
        s.weights = carried(&cfield(old, |c| c.weight), &cfield(new, |c| c.weight), &s.weights, &maps.constraints);
        s.thresholds =
            carried(&cfield(old, |c| c.threshold), &cfield(new, |c| c.threshold), &s.thresholds, &maps.constraints);
        s.stack = stack;
        s.transition.mu = new.transition;
        let remap = |v: &[f64], map: &[Option<usize>], n: usize| {
            let mut out = vec![0.0; n];
            map.iter().zip(v).for_each(|(j, x)| j.iter().for_each(|&j| out[j] = *x));
            out
        };
        let (n, m) = (new.tasks.len(), new.constraints.len());
        let mut violated = vec![false; m];
        maps.constraints.iter().zip(&self.stats.violated).for_each(|(j, x)| j.iter().for_each(|&j| violated[j] = *x));
        self.stats = Stats {
            start_q: self.stats.start_q.clone(),
            final_error: remap(&self.stats.final_error, &maps.tasks, n),
            max_error: remap(&self.stats.max_error, &maps.tasks, n),
            max_cost: remap(&self.stats.max_cost, &maps.constraints, m),
            violated,
        };
        let mut scene = crate::runtime::model::scene(&new.objects);
        for (i, j) in maps.objects.iter().enumerate() {
            if let (Some(j), Some(o)) = (j, self.scene.objects.get(i)) {
                scene.objects[*j] = o.clone();
            }
        }
        scene.camera_velocity = self.scene.camera_velocity;
        self.scene = scene;
    }

    /// The QP check and the hierarchy under the new plan's settings, their counts kept.
    fn carry_slots(&mut self, old: &Plan, new: &Plan) {
        let k = new.robot.dof();
        if old.qp_check != new.qp_check {
            self.qp = match (&self.qp, new.qp_check.mode) {
                (_, crate::compile::QpMode::Off) => None,
                (Some(s), _) => Some(s.with_plan(new.qp_check)),
                (None, _) => Some(qp::Slot::new(new.qp_check, k)),
            };
            self.hqp = self.hqp.as_ref().map(|s: &hqp::Slot| s.with_plan(new.qp_check));
        }
    }
}
