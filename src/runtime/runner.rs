//! One run: the iteration of control-law.md ("The order of one iteration"), step by step.

use super::constraints::ConstraintEval;
use super::events::{Event, EventKind};
use super::law::{Level, Transition, resolve, saturate};
use super::model::{Model, TaskEval};
use super::{Failure, Fault, lookahead, remove};
use crate::compile::{ActionPlan, ConstraintField, Plan, TaskField};
use crate::sim::scene::Scene;
use crate::sim::world::Sensed;
use nalgebra::DVector;
use serde::Serialize;

#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Keep one [`TraceRow`] per iteration.
    pub trace: bool,
    /// Override the script's iteration budget.
    pub max_steps: Option<usize>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    Converged,
    BudgetExhausted,
    Failed {
        reason: Failure,
        message: String,
        #[serde(skip)]
        span: Option<crate::source::Span>,
    },
}

impl Outcome {
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::BudgetExhausted => "budget_exhausted",
            Outcome::Failed { .. } => "failed",
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct TaskRow {
    pub name: String,
    pub e: Vec<f64>,
    pub norm: f64,
    pub in_stack: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConstraintRow {
    pub name: String,
    pub v: f64,
}

/// One line of the trace: the state at the start of an iteration and what was applied.
#[derive(Clone, Debug, Serialize)]
pub struct TraceRow {
    pub it: usize,
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub stack: Vec<String>,
    pub tasks: Vec<TaskRow>,
    pub constraints: Vec<ConstraintRow>,
    pub events: Vec<Event>,
}

#[derive(Clone, Debug)]
pub struct RunResult {
    pub outcome: Outcome,
    pub iterations: usize,
    pub t: f64,
    pub start_q: Vec<f64>,
    pub final_q: Vec<f64>,
    pub final_stack: Vec<usize>,
    pub events: Vec<Event>,
    pub final_error: Vec<f64>,
    pub max_error: Vec<f64>,
    pub max_cost: Vec<f64>,
    /// Per constraint: was its hard condition ever violated (a limit crossed, a dot hidden, contact)?
    pub violated: Vec<bool>,
    pub trace: Vec<TraceRow>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StepStatus {
    Running,
    Done(Outcome),
}

/// A subtask out of the stack, linked to the constraint that removed it.
#[derive(Clone, Debug)]
pub struct Out {
    pub task: usize,
    pub by: usize,
    pub since: usize,
}

/// The special task layer 4 puts at the top of the stack.
#[derive(Clone, Debug)]
pub struct Special {
    pub name: String,
    /// e = S q − target (a joint or posture servo).                    S: (m, k)
    pub select: nalgebra::DMatrix<f64>,
    pub target: DVector<f64>,
    pub gain: f64,
    /// Open-loop velocity instead of a servo (the `random` strategy).
    pub open_loop: Option<DVector<f64>>,
    pub waypoints: Vec<DVector<f64>>,
    pub started: usize,
    pub until: Option<usize>,
    /// The removed subtask whose progress stops the look-ahead, and its error history.
    pub watched: usize,
    pub history: Vec<f64>,
}

/// Runs a plan to the end. A world that cannot be built is a failed run at iteration 0.
pub fn run(plan: &Plan, opts: &RunOptions) -> RunResult {
    match Runner::new(plan, opts) {
        Ok(r) => r.run(),
        Err(f) => RunResult {
            outcome: Outcome::Failed { reason: f.reason, message: f.message, span: f.span },
            iterations: 0,
            t: 0.0,
            start_q: plan.start.clone(),
            final_q: plan.start.clone(),
            final_stack: plan.stack.clone(),
            events: vec![],
            final_error: vec![0.0; plan.tasks.len()],
            max_error: vec![0.0; plan.tasks.len()],
            max_cost: vec![0.0; plan.constraints.len()],
            violated: vec![false; plan.constraints.len()],
            trace: vec![],
        },
    }
}

pub struct Runner<'p> {
    pub plan: &'p Plan,
    pub model: Model,
    pub scene: Scene,
    pub q: DVector<f64>,
    pub it: usize,
    pub max_steps: usize,
    pub stack: Vec<usize>,
    pub out: Vec<Out>,
    pub special: Option<Special>,
    pub gains: Vec<f64>,
    pub tols: Vec<f64>,
    pub weights: Vec<f64>,
    pub thresholds: Vec<f64>,
    pub transition: Transition,
    pub last_qd: DVector<f64>,
    next_action: usize,
    pub events: Vec<Event>,
    converged_for: usize,
    pub blocked: bool,
    pub lookahead_state: lookahead::State,
    start_q: Vec<f64>,
    final_error: Vec<f64>,
    max_error: Vec<f64>,
    max_cost: Vec<f64>,
    violated: Vec<bool>,
    trace: Option<Vec<TraceRow>>,
    done: Option<Outcome>,
    /// The image at the current `q`, computed by the last step's checks.
    cache: Option<Sensed>,
}

impl<'p> Runner<'p> {
    /// Prepares a run. Fails when the world cannot be built (a degenerate desired view).
    pub fn new(plan: &'p Plan, opts: &RunOptions) -> Result<Runner<'p>, Fault> {
        let k = plan.robot.dof();
        let model = Model::new(plan)?;
        let q = DVector::from_iterator(k, (0..k).map(|i| plan.start.get(i).copied().unwrap_or(0.0)));
        Ok(Runner {
            plan,
            model,
            scene: super::model::scene(&plan.objects),
            q,
            it: 0,
            max_steps: opts.max_steps.unwrap_or(plan.run.max_steps),
            stack: plan.stack.clone(),
            out: vec![],
            special: None,
            gains: plan.tasks.iter().map(|t| t.gain).collect(),
            tols: plan.tasks.iter().map(|t| t.tol).collect(),
            weights: plan.constraints.iter().map(|c| c.weight).collect(),
            thresholds: plan.constraints.iter().map(|c| c.threshold).collect(),
            transition: Transition::new(plan.transition, k),
            last_qd: DVector::zeros(k),
            next_action: 0,
            events: vec![],
            converged_for: 0,
            blocked: false,
            lookahead_state: lookahead::State::default(),
            start_q: plan.start.clone(),
            final_error: vec![0.0; plan.tasks.len()],
            max_error: vec![0.0; plan.tasks.len()],
            max_cost: vec![0.0; plan.constraints.len()],
            violated: vec![false; plan.constraints.len()],
            trace: opts.trace.then(Vec::new),
            done: None,
            cache: None,
        })
    }

    pub fn t(&self) -> f64 {
        self.it as f64 * self.plan.run.dt
    }

    pub fn task_name(&self, i: usize) -> String {
        self.plan.tasks[i].name.clone()
    }

    /// Runs to the end and returns the result.
    pub fn run(mut self) -> RunResult {
        while self.step() == StepStatus::Running {}
        self.finish()
    }

    pub fn finish(self) -> RunResult {
        RunResult {
            outcome: self.done.clone().unwrap_or(Outcome::BudgetExhausted),
            iterations: self.it,
            t: self.t(),
            start_q: self.start_q,
            final_q: self.q.iter().copied().collect(),
            final_stack: self.stack,
            events: self.events,
            final_error: self.final_error,
            max_error: self.max_error,
            max_cost: self.max_cost,
            violated: self.violated,
            trace: self.trace.unwrap_or_default(),
        }
    }

    fn fail(&mut self, f: Fault) -> StepStatus {
        let o = Outcome::Failed {
            reason: f.reason,
            message: format!("{} (it {}, t {:.2} s)", f.message, self.it, self.t()),
            span: f.span,
        };
        self.done = Some(o.clone());
        StepStatus::Done(o)
    }

    /// One control period.
    pub fn step(&mut self) -> StepStatus {
        if let Some(o) = &self.done {
            return StepStatus::Done(o.clone());
        }
        if self.it >= self.max_steps {
            self.done = Some(Outcome::BudgetExhausted);
            return StepStatus::Done(Outcome::BudgetExhausted);
        }
        let t = self.t();
        let mut ev = vec![];
        let mut changed = self.scenario(t, &mut ev);
        self.scene.advance(t);

        // 1. sensors → features, errors, Jacobians for every subtask (in or out)
        let cached = self.cache.take();
        let (sensed, evals, cevals) = match self.sense_with(&self.q.clone(), cached) {
            Ok(x) => x,
            Err(f) => return self.fail(f),
        };
        for (i, e) in evals.iter().enumerate() {
            let n = e.e.norm();
            self.final_error[i] = n;
            self.max_error[i] = self.max_error[i].max(n);
        }
        for (i, c) in cevals.iter().enumerate() {
            self.max_cost[i] = self.max_cost[i].max(c.v);
        }
        let converged = self.next_action >= self.plan.scenario.len()
            && self.out.is_empty()
            && self.special.is_none()
            && self.stack.iter().all(|&i| evals[i].e.norm() < self.tols[i]);
        self.converged_for = if converged { self.converged_for + 1 } else { 0 };
        if self.converged_for >= self.plan.run.settle.max(1) {
            self.record(&evals, &cevals, &DVector::zeros(self.q.len()), ev);
            self.done = Some(Outcome::Converged);
            return StepStatus::Done(Outcome::Converged);
        }

        // 2. layer 4 (start or stop a look-ahead), then layer 3 (push back what is safe)
        if self.plan.lookahead.is_some() {
            changed |= lookahead::step(self, &evals, &cevals, &mut ev);
        }
        if self.plan.pushback.is_some() {
            changed |= remove::push_back(self, &evals, &cevals, sensed.as_ref(), &mut ev);
        }
        // 3. layer 1 → qd
        let mut qd = self.law(&evals, &cevals, t, changed);
        // 4. layer 2: predict, remove one subtask if a constraint would be violated.
        // **Choice**: the prediction uses the stack's own law, without the transition's
        // transient: a removal changes where the law heads at once, while the transient
        // (continuity) would make every removal look useless for 1/μ seconds.
        if self.plan.remove.is_some() {
            let mut target = &qd - self.transition.term(t);
            saturate(&mut target, &self.plan.robot.v_max);
            match remove::remove(self, &target, &evals, &cevals, &mut ev) {
                Ok(true) => qd = self.law(&evals, &cevals, t, true),
                Ok(false) => {}
                Err(f) => return self.fail(f),
            }
        }
        saturate(&mut qd, &self.plan.robot.v_max);
        if qd.iter().any(|x| !x.is_finite()) {
            return self.fail(Fault::new(Failure::Numeric, "the control law produced a non-finite velocity"));
        }
        self.last_qd = qd.clone();
        // 6. apply qd for dt, log
        let q_next = &self.q + &qd * self.plan.run.dt;
        self.record(&evals, &cevals, &qd, ev);
        self.it += 1;
        if let Some((j, lim, upper)) = self.model.crossed_limit(&q_next) {
            let mut q = q_next.clone();
            q[j] = lim;
            self.q = q;
            for (i, c) in self.plan.constraints.iter().enumerate() {
                if matches!(c.kind, crate::compile::ConstraintKind::JointLimits { .. }) {
                    self.violated[i] = true;
                }
            }
            let unit = if self.plan.robot.prismatic[j] { "m" } else { "rad" };
            return self.fail(
                Fault::new(
                    Failure::JointLimit,
                    format!(
                        "joint {} crossed its {} limit {lim:.4} {unit}",
                        j + 1,
                        if upper { "upper" } else { "lower" }
                    ),
                )
                .at(self.plan.robot.span),
            );
        }
        self.q = q_next;
        if let Some(v) = &self.model.vision {
            // One projection at the new configuration serves the ground-truth checks, the
            // obstacle frame and the next iteration's sensing.
            let checked = v.sense(&self.q).and_then(|s| v.hard_check(&s, &self.scene).map(|()| s));
            match checked {
                Err(e) => {
                    let at = match (e.object, &self.plan.world) {
                        (Some(i), _) => Some(self.plan.objects[i].span),
                        (None, Some(w)) => Some(w.span),
                        _ => None,
                    };
                    let mut f = Fault::from(e);
                    f.span = f.span.or(at);
                    for (i, c) in self.plan.constraints.iter().enumerate() {
                        if super::model::violates(&c.kind, &f) {
                            self.violated[i] = true;
                        }
                    }
                    return self.fail(f);
                }
                Ok(s) => {
                    // The camera's translational velocity orients the obstacle frame (47).
                    let lin = s.jc.rows(0, 3) * &qd;
                    self.scene.camera_velocity = s.f_m_c.rotation * nalgebra::Vector3::new(lin[0], lin[1], lin[2]);
                    self.cache = Some(s);
                }
            }
        }
        StepStatus::Running
    }

    #[allow(clippy::type_complexity)]
    pub fn sense(&self, q: &DVector<f64>) -> Result<(Option<Sensed>, Vec<TaskEval>, Vec<ConstraintEval>), Fault> {
        self.sense_with(q, None)
    }

    /// [`Runner::sense`], reusing an image already computed at `q`.
    #[allow(clippy::type_complexity)]
    fn sense_with(
        &self,
        q: &DVector<f64>,
        cached: Option<Sensed>,
    ) -> Result<(Option<Sensed>, Vec<TaskEval>, Vec<ConstraintEval>), Fault> {
        let scene_span = self.plan.world.as_ref().map(|w| w.span);
        let sensed = match cached {
            Some(s) => Some(s),
            None => self.model.sense(q).map_err(|f| match scene_span {
                Some(s) => f.at(s),
                None => f,
            })?,
        };
        let mut evals = Vec::with_capacity(self.plan.tasks.len());
        for t in &self.plan.tasks {
            let e = self.model.task(t, q, sensed.as_ref()).map_err(|f| f.at(t.span))?;
            if e.e.iter().chain(e.j.iter()).any(|x| !x.is_finite()) {
                return Err(Fault::new(
                    Failure::Numeric,
                    format!("task `{}` has a non-finite error or Jacobian", t.name),
                )
                .at(t.span));
            }
            evals.push(e);
        }
        let mut cevals = Vec::with_capacity(self.plan.constraints.len());
        for c in &self.plan.constraints {
            let e = self.model.constraint(c, q, sensed.as_ref(), &self.scene).map_err(|f| f.at(c.span))?;
            cevals.push(e);
        }
        Ok((sensed, evals, cevals))
    }

    /// Layer 1: (6)/(7) over the stack (and the look-ahead task), avoidance (23), transition (17).
    pub fn law(&mut self, evals: &[TaskEval], cevals: &[ConstraintEval], t: f64, changed: bool) -> DVector<f64> {
        let k = self.q.len();
        let special_eval = self.special.as_ref().map(|s| {
            let e = &s.select * &self.q - &s.target;
            (s.select.clone(), e * -s.gain, s.open_loop.clone())
        });
        let mut levels: Vec<Level> =
            self.stack.iter().map(|&i| Level { j: &evals[i].j, ed: &evals[i].e * -self.gains[i] }).collect();
        let open_loop = special_eval.as_ref().and_then(|(_, _, o)| o.clone());
        if let Some((sel, ed, None)) = &special_eval {
            levels.push(Level { j: sel, ed: ed.clone() });
        }
        let res = resolve(&levels, k, self.plan.solver);
        let mut qd_n = res.qd;
        if let Some(v) = open_loop {
            qd_n += &res.p * v;
        }
        if let Some(kappa) = self.plan.kappa {
            let mut f = DVector::zeros(k);
            for (i, c) in cevals.iter().enumerate() {
                f += c.force(super::law::tolerance(self.plan.solver)) * self.weights[i];
            }
            qd_n += &res.p * f * kappa; //                                      (23)
        }
        if changed {
            self.transition.change(t, &self.last_qd, &qd_n);
        }
        qd_n + self.transition.term(t)
    }

    /// Applies the scenario actions due at `t`. Returns whether the stack changed.
    fn scenario(&mut self, t: f64, ev: &mut Vec<Event>) -> bool {
        let mut changed = false;
        while let Some(a) = self.plan.scenario.get(self.next_action) {
            if a.time > t + 1e-9 {
                break;
            }
            self.next_action += 1;
            let name = |i: usize| self.plan.tasks[i].name.clone();
            let e = match &a.action {
                ActionPlan::Push(i) => {
                    if self.stack.contains(i) {
                        Event::new(
                            self.it,
                            t,
                            EventKind::Push,
                            Some(name(*i)),
                            format!("scenario: {} is already in the stack", name(*i)),
                        )
                    } else {
                        self.out.retain(|o| o.task != *i);
                        self.stack.push(*i);
                        self.blocked = false;
                        changed = true;
                        Event::new(
                            self.it,
                            t,
                            EventKind::Push,
                            Some(name(*i)),
                            "scenario: pushed at the top of the stack",
                        )
                    }
                }
                ActionPlan::Pop(i) => {
                    let was = self.stack.len();
                    self.stack.retain(|x| x != i);
                    changed |= self.stack.len() != was;
                    Event::new(self.it, t, EventKind::Pop, Some(name(*i)), "scenario: removed from the stack")
                }
                ActionPlan::Swap(a, b) => {
                    let (pa, pb) = (self.stack.iter().position(|x| x == a), self.stack.iter().position(|x| x == b));
                    if let (Some(pa), Some(pb)) = (pa, pb) {
                        self.stack.swap(pa, pb);
                        changed = true;
                    }
                    Event::new(
                        self.it,
                        t,
                        EventKind::Swap,
                        Some(name(*a)),
                        format!("scenario: swapped with {}", name(*b)),
                    )
                }
                ActionPlan::SetTask { task, field, value } => {
                    let what = match field {
                        TaskField::Gain => {
                            self.gains[*task] = *value;
                            "gain"
                        }
                        TaskField::Tol => {
                            self.tols[*task] = *value;
                            "tol"
                        }
                    };
                    // Not a stack change, but a new gain makes the law jump: smooth it too.
                    changed = true;
                    Event::new(self.it, t, EventKind::Set, Some(name(*task)), format!("scenario: {what} = {value}"))
                }
                ActionPlan::SetConstraint { constraint, field, value } => {
                    let what = match field {
                        ConstraintField::Weight => {
                            self.weights[*constraint] = *value;
                            "weight"
                        }
                        ConstraintField::Threshold => {
                            self.thresholds[*constraint] = *value;
                            "threshold"
                        }
                    };
                    let mut e = Event::new(self.it, t, EventKind::Set, None, format!("scenario: {what} = {value}"));
                    e.by = Some(self.plan.constraints[*constraint].name.clone());
                    e
                }
                ActionPlan::Move { object, to, over } => {
                    self.scene.start_move(*object, *to, t, *over);
                    let o = &self.plan.objects[*object];
                    let mut e = Event::new(
                        self.it,
                        t,
                        EventKind::Move,
                        None,
                        format!("scenario: {} to [{:.3}, {:.3}, {:.3}] over {} s", o.name, to[0], to[1], to[2], over),
                    );
                    e.by = Some(o.name.clone());
                    e
                }
            };
            ev.push(e);
        }
        changed
    }

    fn record(&mut self, evals: &[TaskEval], cevals: &[ConstraintEval], qd: &DVector<f64>, ev: Vec<Event>) {
        if let Some(trace) = &mut self.trace {
            let mut stack: Vec<String> = self.stack.iter().map(|&i| self.plan.tasks[i].name.clone()).collect();
            if let Some(s) = &self.special {
                stack.push(s.name.clone());
            }
            trace.push(TraceRow {
                it: self.it,
                t: self.it as f64 * self.plan.run.dt,
                q: self.q.iter().copied().collect(),
                qd: qd.iter().copied().collect(),
                stack,
                tasks: self
                    .plan
                    .tasks
                    .iter()
                    .zip(evals)
                    .enumerate()
                    .map(|(i, (t, e))| TaskRow {
                        name: t.name.clone(),
                        e: e.e.iter().copied().collect(),
                        norm: e.e.norm(),
                        in_stack: self.stack.contains(&i),
                    })
                    .collect(),
                constraints: self
                    .plan
                    .constraints
                    .iter()
                    .zip(cevals)
                    .map(|(c, e)| ConstraintRow { name: c.name.clone(), v: e.v })
                    .collect(),
                events: ev.clone(),
            });
        }
        self.events.extend(ev);
    }
}
