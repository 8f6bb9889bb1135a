//! One run: the iteration of control-law.md ("The order of one iteration"), step by step.
//! Each layer reads a [`View`] and returns decisions; the runner applies them through the
//! [`Stack`] and emits the events.

use super::actions;
use super::events::Event;
use super::fallback;
use super::fault::{Failure, Fault};
use super::hqp;
use super::law::saturate;
use super::layer1;
use super::lookahead;
use super::model::{Model, scene, violates};
use super::outcome::{Outcome, RunOptions, RunResult, Step, StepStatus};
use super::pushback;
use super::qp;
use super::remove;
use super::snapshot::{Snapshot, View};
use super::stack::{Decision, Origin, Stack, StackError};
use super::state::State;
use super::trace::{ConstraintRow, HqpTrace, LookaheadRow, QpTrace, TaskRow, TraceRow, TraceSink};
use crate::compile::{ActionPlan, ConstraintKind, Plan, QpMode, Resolution};
use crate::sim::scene::Scene;
use crate::sim::world::Sensed;
use nalgebra::{DVector, Vector2};
use std::sync::Arc;

mod measured;
mod rebase;
pub use measured::{Command, MeasureError, Measured};
pub use rebase::Rebased;

/// Runs a plan to the end. A world that cannot be built is a failed run at iteration 0.
pub fn run(plan: &Plan, opts: &RunOptions) -> RunResult {
    run_with(Arc::new(plan.clone()), opts, None)
}

/// [`run`] with a shared plan and a sink that receives each trace row as it is produced.
pub fn run_with(plan: Arc<Plan>, opts: &RunOptions, sink: Option<Box<dyn TraceSink + Send>>) -> RunResult {
    match Runner::new(plan.clone(), opts) {
        Ok(mut r) => {
            r.sink = sink;
            r.run()
        }
        Err(f) => {
            let (n, m) = (plan.tasks.len(), plan.constraints.len());
            let start = opts.start.clone().unwrap_or_else(|| plan.start.clone());
            RunResult {
                outcome: Outcome::failed(f, 0, 0.0),
                iterations: 0,
                t: 0.0,
                start_q: start.clone(),
                final_q: start,
                final_stack: plan.stack.clone(),
                events: vec![],
                final_error: vec![0.0; n],
                max_error: vec![0.0; n],
                max_cost: vec![0.0; m],
                violated: vec![false; m],
                trace: vec![],
                trace_error: None,
                qp: None,
                hqp: None,
            }
        }
    }
}

/// What a run has seen so far, for the result and the `expect`s.
#[derive(Clone, Debug)]
struct Stats {
    start_q: Vec<f64>,
    final_error: Vec<f64>,
    max_error: Vec<f64>,
    max_cost: Vec<f64>,
    violated: Vec<bool>,
}

/// A run in progress. It owns (shares) its plan, so a REPL can hold one.
pub struct Runner {
    plan: Arc<Plan>,
    model: Model,
    scene: Scene,
    state: State,
    lookahead: lookahead::Memory,
    max_steps: usize,
    next_action: usize,
    converged_for: usize,
    events: Vec<Event>,
    /// Events of edits made between two steps (a user's), reported with the next step.
    pending: Vec<Event>,
    /// A user edit since the last step: the law starts a transition.
    pending_change: bool,
    stats: Stats,
    sink: Option<Box<dyn TraceSink + Send>>,
    kept: Option<Vec<TraceRow>>,
    trace_error: Option<String>,
    done: Option<Outcome>,
    /// The image at the current `q`, computed by the last step's checks.
    cache: Option<Sensed>,
    /// The image the hold rule sensed one period ahead, with the `q` it was sensed at: the
    /// next `advance` takes it when it goes to that same `q` (the sensing needs no scene).
    ahead: Option<(DVector<f64>, Sensed)>,
    /// The QP check (`qp_check`), when on.
    qp: Option<qp::Slot>,
    /// The hierarchy of QPs in place of the law (`resolution { method: hqp }`).
    hqp: Option<hqp::Slot>,
    /// Checked at the start of every step: set, the run ends as interrupted.
    stop: Option<Arc<std::sync::atomic::AtomicBool>>,
    /// What the options overrode (`--qp-check`, `--resolution`, `--steps`), for a new plan
    /// ([`Runner::rebase`]).
    overrides: RunOptions,
    /// The robot holds still (`remove { hold: still }`): the `hold` event is said once.
    holding: bool,
    /// The scene at the end of layer 2's horizon, while an object moves (`remove { scene:
    /// ahead }`): layer 2's prediction (24), and layer 3's check of it with a subtask back,
    /// take the worse of it and the scene now; the segment (33) stays in the scene now.
    horizon_scene: Option<Scene>,
    /// The last net (`fallback`): the stack's best error so far and the rung of the ladder.
    watch: fallback::Watch,
}

impl Runner {
    /// Prepares a run. Fails when the world cannot be built (a degenerate desired view) or
    /// a start override has the wrong number of joints.
    pub fn new(plan: impl Into<Arc<Plan>>, opts: &RunOptions) -> Result<Runner, Fault> {
        let plan = with_overrides(plan.into(), opts);
        let k = plan.robot.dof();
        let start = opts.start.clone().unwrap_or_else(|| plan.start.clone());
        let bad = if start.len() != k {
            Some(format!("the start has {} joint values; the robot has {k} joints", start.len()))
        } else {
            start.iter().position(|x| !x.is_finite()).map(|j| format!("the start puts joint {} at {}", j + 1, start[j]))
        };
        if let Some(m) = bad {
            return Err(Fault::new(Failure::Numeric, m).at(plan.robot.span));
        }
        let model = Model::new(&plan)?;
        if let Some(f) = outside_limits(&model, &start) {
            return Err(f.at(plan.robot.span));
        }
        let (n, m) = (plan.tasks.len(), plan.constraints.len());
        Ok(Runner {
            model,
            scene: scene(&plan.objects),
            state: State::new(&plan, &start),
            lookahead: lookahead::Memory::default(),
            max_steps: opts.max_steps.unwrap_or(plan.run.max_steps),
            next_action: 0,
            converged_for: 0,
            events: vec![],
            pending: vec![],
            pending_change: false,
            stats: Stats {
                start_q: start,
                final_error: vec![0.0; n],
                max_error: vec![0.0; n],
                max_cost: vec![0.0; m],
                violated: vec![false; m],
            },
            sink: None,
            kept: opts.trace.then(Vec::new),
            trace_error: None,
            done: None,
            cache: None,
            ahead: None,
            horizon_scene: None,
            qp: (plan.qp_check.mode != QpMode::Off).then(|| qp::Slot::new(plan.qp_check, k)),
            hqp: (plan.resolution != Resolution::Paper).then(|| hqp::Slot::new(plan.qp_check, k)),
            stop: opts.stop.clone(),
            overrides: RunOptions {
                max_steps: opts.max_steps,
                qp_check: opts.qp_check,
                resolution: opts.resolution,
                ..RunOptions::default()
            },
            holding: false,
            watch: fallback::Watch::default(),
            plan,
        })
    }

    pub fn plan(&self) -> &Arc<Plan> {
        &self.plan
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn stack(&self) -> &Stack {
        &self.state.stack
    }

    /// Every event so far.
    /// The rung of the ladder the run is on (`fallback`): the script's method until it
    /// climbs.
    pub fn rung(&self) -> super::fallback::Rung {
        self.watch.rung
    }

    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The trace rows kept so far (`RunOptions::trace`; empty otherwise).
    pub fn trace(&self) -> &[TraceRow] {
        self.kept.as_deref().unwrap_or_default()
    }

    pub fn outcome(&self) -> Option<&Outcome> {
        self.done.as_ref()
    }

    /// Sends every following trace row to `sink` (replacing the one before).
    pub fn set_sink(&mut self, sink: Option<Box<dyn TraceSink + Send>>) {
        self.sink = sink;
    }

    /// Takes the trace sink away (to finish it, or hand it to another runner).
    pub fn take_sink(&mut self) -> Option<Box<dyn TraceSink + Send>> {
        self.sink.take()
    }

    /// The current snapshot, as the next step will see it (a REPL's `:show`).
    pub fn snapshot(&self) -> Result<Snapshot, Fault> {
        Snapshot::sense(&self.plan, &self.model, &self.scene, &self.state.q, self.cache.clone(), self.state.alpha)
    }

    /// Applies an action between two steps, as a user (`:push`, `:set`, …): through the same
    /// [`Stack`] and the same transition as a controller's edit.
    pub fn act(&mut self, action: &ActionPlan) -> Result<Event, StackError> {
        let plan = self.plan.clone();
        let a = actions::apply(&plan, &mut self.state, &mut self.scene, action, Origin::User)?;
        self.pending_change |= a.changed;
        self.pending.push(a.event.clone());
        Ok(a.event)
    }

    /// Protects a subtask from layer 2, or lifts the protection.
    pub fn protect(&mut self, task: usize, on: bool) -> Result<(), StackError> {
        self.state.stack.protect(task, on)
    }

    /// Raises a subtask one level, as a user (`:up`): through the [`Stack`], with the
    /// same clock, event and transition as [`Runner::act`].
    pub fn up(&mut self, task: usize) -> Result<Event, StackError> {
        let e = self.state.stack.up(task, Origin::User, self.state.clock())?;
        Ok(self.user_edit(e))
    }

    /// Lowers a subtask one level, as a user (`:down`); see [`Runner::up`].
    pub fn down(&mut self, task: usize) -> Result<Event, StackError> {
        let e = self.state.stack.down(task, Origin::User, self.state.clock())?;
        Ok(self.user_edit(e))
    }

    fn user_edit(&mut self, e: Event) -> Event {
        self.pending_change = true;
        self.pending.push(e.clone());
        e
    }

    /// A copy of the run as it stands, without its trace sink (a REPL's `:undo`).
    pub fn fork(&self) -> Runner {
        Runner {
            plan: self.plan.clone(),
            model: self.model.clone(),
            scene: self.scene.clone(),
            state: self.state.clone(),
            lookahead: self.lookahead.clone(),
            max_steps: self.max_steps,
            next_action: self.next_action,
            converged_for: self.converged_for,
            events: self.events.clone(),
            pending: self.pending.clone(),
            pending_change: self.pending_change,
            qp: self.qp.as_ref().map(qp::Slot::fork),
            hqp: self.hqp.as_ref().map(hqp::Slot::fork),
            stats: self.stats.clone(),
            sink: None,
            stop: self.stop.clone(),
            kept: self.kept.clone(),
            trace_error: self.trace_error.clone(),
            done: self.done.clone(),
            cache: self.cache.clone(),
            ahead: self.ahead.clone(),
            horizon_scene: self.horizon_scene.clone(),
            overrides: self.overrides.clone(),
            holding: self.holding,
            watch: self.watch.clone(),
        }
    }

    /// The iteration budget of this run.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// Runs to the end and returns the result.
    pub fn run(mut self) -> RunResult {
        while self.step().running() {}
        self.finish()
    }

    pub fn finish(mut self) -> RunResult {
        let outcome = self.done.clone().unwrap_or(Outcome::BudgetExhausted);
        if let Some(sink) = &mut self.sink {
            let end = outcome.trace_end(self.state.it, self.state.t());
            if let Err(e) = sink.end(&end).and_then(|()| sink.finish()) {
                self.trace_error.get_or_insert(e.to_string());
            }
        }
        RunResult {
            outcome,
            iterations: self.state.it,
            t: self.state.t(),
            start_q: self.stats.start_q,
            final_q: self.state.q.iter().copied().collect(),
            final_stack: self.state.stack.order().to_vec(),
            events: self.events,
            final_error: self.stats.final_error,
            max_error: self.stats.max_error,
            max_cost: self.stats.max_cost,
            violated: self.stats.violated,
            trace: self.kept.unwrap_or_default(),
            trace_error: self.trace_error,
            qp: self.qp.map(|s| s.stats),
            hqp: self.hqp.map(|s| s.stats),
        }
    }

    fn end(&mut self, o: Outcome, ev: Vec<Event>) -> Step {
        self.events.extend(ev.iter().cloned());
        self.done = Some(o.clone());
        Step { status: StepStatus::Done(o), events: ev }
    }

    fn fail(&mut self, f: Fault, ev: Vec<Event>) -> Step {
        let o = Outcome::failed(f, self.state.it, self.state.t());
        self.end(o, ev)
    }

    fn view<'a>(&'a self, snap: &'a Snapshot) -> View<'a> {
        let (plan, model, scene, state) = (&self.plan, &self.model, &self.scene, &self.state);
        View { plan, model, scene, horizon_scene: self.horizon_scene.as_ref(), state, snap }
    }

    /// Applies the decisions of a layer; returns whether the stack changed.
    fn apply(&mut self, decisions: Vec<Decision>, ev: &mut Vec<Event>) -> Result<(), Fault> {
        for d in decisions {
            match self.state.stack.apply(d, self.state.clock()) {
                Ok(e) => ev.extend(e),
                Err(e) => {
                    return Err(Fault::new(Failure::Numeric, format!("internal: a layer's decision failed: {e}")));
                }
            }
        }
        Ok(())
    }

    /// One control period of the built-in simulation: the command is integrated for `dt`
    /// and the ground truth checked at the configuration reached.
    pub fn step(&mut self) -> Step {
        self.period(true)
    }

    /// One control period; `simulate` false leaves the robot where it was measured (the
    /// caller applies the command: [`Runner::step_measured`]).
    fn period(&mut self, simulate: bool) -> Step {
        if let Some(o) = &self.done {
            return Step { status: StepStatus::Done(o.clone()), events: vec![] };
        }
        if self.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst)) {
            let ev = std::mem::take(&mut self.pending);
            return self.end(Outcome::Interrupted, ev);
        }
        // The budget spent, the state it reached is still sensed: a run that converges at
        // iteration N converges under a budget of N.
        let last = self.state.it >= self.max_steps;
        let t = self.state.t();
        let mut ev = std::mem::take(&mut self.pending);
        let mut changed = std::mem::take(&mut self.pending_change) | (!last && self.scenario(t, &mut ev));
        self.scene.advance(t);
        self.horizon_scene = self.plan.remove.as_ref().filter(|r| r.scene_ahead && self.scene.moving()).map(|r| {
            let mut s = self.scene.clone();
            s.advance(t + r.horizon);
            s
        });

        // 1. sensors → features, errors, Jacobians for every subtask (in or out)
        let cached = self.cache.take();
        self.ahead = None;
        let snap = match Snapshot::sense(&self.plan, &self.model, &self.scene, &self.state.q, cached, self.state.alpha)
        {
            Ok(x) => x,
            Err(f) => return self.fail(f, ev),
        };
        if let (Some(v), Some(s)) = (&self.model.vision, &snap.sensed) {
            self.state.alpha = v.alpha(s);
        }
        self.observe(&snap);
        if let Some(e) = self.fall_back(t) {
            ev.push(e);
            changed = true;
        }
        self.converged_for = if self.converged(&snap) { self.converged_for + 1 } else { 0 };
        if self.converged_for >= self.plan.run.settle.max(1) {
            self.record(&snap, &DVector::zeros(self.state.q.len()), &ev, None, None);
            return self.end(Outcome::Converged, ev);
        }
        if last {
            return self.end(Outcome::BudgetExhausted, ev);
        }

        // 2. layer 4 (start or stop a look-ahead), then layer 3 (push back what is safe)
        let layers = self.watch.rung.layers();
        if layers {
            let mut memory = std::mem::take(&mut self.lookahead);
            let decided = lookahead::decide(&self.view(&snap), &mut memory);
            self.lookahead = memory;
            let decided = self.apply(decided, &mut ev).and_then(|()| {
                let predicted = |order: &[usize], c: usize| layer1::predicted(&self.view(&snap), order, c);
                let back = pushback::decide(&self.view(&snap), &predicted);
                self.apply(back, &mut ev)
            });
            if let Err(f) = decided {
                return self.fail(f, ev);
            }
        }
        changed |= self.state.stack.take_changed();
        // 3. layer 1 → qd
        let mut qd = match self.law(&snap, t, changed) {
            Ok(qd) => qd,
            Err(f) => return self.fail(f, ev),
        };
        // 4. layer 2: predict, remove one subtask if a constraint would be violated.
        // **Choice**: the prediction uses the stack's own law, without the transition's
        // transient: a removal changes where the law heads at once, while the transient
        // (continuity) would make every removal look useless for 1/μ seconds.
        if self.plan.remove.is_some() && layers {
            qd = match self.layer2(&snap, t, qd, &mut ev) {
                Ok(qd) => qd,
                Err(f) => return self.fail(f, ev),
            };
        }
        let mut hqp_row = None;
        if let Some(mut slot) = self.hqp.take() {
            let (row, events) = slot.report(&self.view(&snap));
            self.hqp = Some(slot);
            hqp_row = row;
            ev.extend(events);
        }
        // 5. the QP check of the command (saturated first, so that a correction is about a
        // position, clearance or image limit, not the speed the saturation takes care of)
        saturate(&mut qd, &self.plan.robot.v_max);
        let mut qp_row = None;
        if let Some(mut slot) = self.qp.take() {
            let checked = slot.check(&self.view(&snap), qd);
            self.qp = Some(slot);
            match checked {
                Ok(c) => {
                    qd = c.qd;
                    qp_row = c.trace;
                    ev.extend(c.event);
                }
                Err(f) => return self.fail(f, ev),
            }
        }
        saturate(&mut qd, &self.plan.robot.v_max);
        if qd.iter().any(|x| !x.is_finite()) {
            let f = layer1::numeric_culprit(&self.view(&snap));
            return self.fail(f, ev);
        }
        if self.plan.remove.as_ref().is_some_and(|r| r.hold) {
            qd = self.hold(qd, t, &mut ev);
        }
        self.state.last_qd = qd.clone();
        // 6. apply qd for dt, log, check the hard limits at the new configuration
        let q_next = &self.state.q + &qd * self.plan.run.dt;
        self.record(&snap, &qd, &ev, qp_row, hqp_row);
        self.events.extend(ev.iter().cloned());
        self.state.it += 1;
        if !simulate {
            // The robot stays where it was measured: the image there is the measured one.
            self.cache = snap.sensed;
            return Step { status: StepStatus::Running, events: ev };
        }
        match self.advance(q_next, &qd, None) {
            Ok(()) => Step { status: StepStatus::Running, events: ev },
            Err(f) => {
                let o = Outcome::failed(f, self.state.it, self.state.t());
                self.done = Some(o.clone());
                Step { status: StepStatus::Done(o), events: ev }
            }
        }
    }

    /// Safe first (a rule of ours): the model's own ground truth one period ahead. A command
    /// that would cross a joint limit, hide a dot, lose one out of the image or touch an
    /// object there is replaced by holding still, when holding still keeps everything safe
    /// (a moving object may hide a dot whatever the robot does: then the command stands and
    /// the ground truth decides). A run that holds until its budget ends `budget_exhausted`,
    /// every constraint respected.
    fn hold(&mut self, qd: DVector<f64>, t: f64, ev: &mut Vec<Event>) -> DVector<f64> {
        let Some(f) = self.unsafe_ahead(&qd, t) else {
            self.holding = false;
            return qd;
        };
        let still = DVector::zeros(qd.len());
        if self.unsafe_ahead(&still, t).is_some() {
            return qd;
        }
        if !self.holding {
            let why =
                format!("the command would break the ground truth within one period ({}): holding still", f.message);
            ev.push(Event::new(self.state.it, t, super::events::EventKind::Hold, None, why));
        }
        self.holding = true;
        still
    }

    /// The fault the ground truth would find after `qd` for one period, with the scene
    /// where it will be then.
    fn unsafe_ahead(&mut self, qd: &DVector<f64>, t: f64) -> Option<Fault> {
        let dt = self.plan.run.dt;
        let q = &self.state.q + qd * dt;
        if let Some((j, lim, upper)) = self.model.crossed_limit(&q) {
            let side = if upper { "upper" } else { "lower" };
            return Some(Fault::new(Failure::JointLimit, format!("joint {} past its {side} limit {lim:.4}", j + 1)));
        }
        // The scene one period on: a copy only while an object moves (the hot path).
        let scene = if self.scene.moving() {
            let mut s = self.scene.clone();
            s.advance(t + dt);
            std::borrow::Cow::Owned(s)
        } else {
            std::borrow::Cow::Borrowed(&self.scene)
        };
        if let Err((_, f)) = self.model.links_clear(&q, &scene) {
            return Some(f);
        }
        let v = self.model.vision.as_ref()?;
        let s = match v.sense(&q) {
            Ok(s) => s,
            Err(e) => return Some(Fault::from(e)),
        };
        let fault = v.hard_check(&s, &scene).err().map(Fault::from);
        self.ahead = Some((q, s));
        fault
    }

    /// Every subtask in the stack under its tolerance, nothing out, no look-ahead, no
    /// scenario action to come.
    fn converged(&self, snap: &Snapshot) -> bool {
        let stack = &self.state.stack;
        self.next_action >= self.plan.scenario.len()
            && stack.out().is_empty()
            && stack.lookahead().is_none()
            && stack.order().iter().all(|&i| snap.tasks[i].e.norm() < self.state.tols[i])
            // An empty stack regulates nothing: its tasks are not converged, only left alone.
            && (!stack.order().is_empty() || self.plan.tasks.is_empty())
    }

    /// Layer 2 on the law's command `qd`: predict, remove one subtask if a constraint would
    /// be violated, and give the command of the stack that is left.
    fn layer2(
        &mut self,
        snap: &Snapshot,
        t: f64,
        qd: DVector<f64>,
        ev: &mut Vec<Event>,
    ) -> Result<DVector<f64>, Fault> {
        let mut target = &qd - self.state.transition.term(t);
        saturate(&mut target, &self.plan.robot.v_max);
        let removal = remove::decide(&self.view(snap), &target);
        if matches!(removal, Some(Decision::StopLookahead { .. })) {
            self.lookahead.stopped(self.state.it);
        }
        self.apply(removal.into_iter().collect(), ev)?;
        if self.state.stack.take_changed() { self.law(snap, t, true) } else { Ok(qd) }
    }

    /// Moves to `q_next` and checks the ground truth there: limits, hidden dots, contact;
    /// the image is the model's, or the caller's measured `dots`.
    fn advance(&mut self, q_next: DVector<f64>, qd: &DVector<f64>, dots: Option<&[Vector2<f64>]>) -> Result<(), Fault> {
        if let Some((j, lim, upper)) = self.model.crossed_limit(&q_next) {
            let mut q = q_next;
            q[j] = lim;
            self.state.q = q;
            let mut names = vec![];
            for (i, c) in self.plan.constraints.iter().enumerate() {
                if matches!(c.kind, ConstraintKind::JointLimits { .. }) {
                    self.stats.violated[i] = true;
                    names.push(format!("`{}`", c.name));
                }
            }
            let unit = if self.plan.robot.prismatic[j] { "m" } else { "rad" };
            let side = if upper { "upper" } else { "lower" };
            let mut message = format!("joint {} crossed its {side} limit {lim:.4} {unit}", j + 1);
            if !names.is_empty() {
                message += &format!(" (constraint {})", names.join(", "));
            }
            return Err(Fault::new(Failure::JointLimit, message).at(self.plan.robot.span));
        }
        self.state.q = q_next;
        if let Err((i, mut f)) = self.model.links_clear(&self.state.q, &self.scene) {
            f.span = Some(self.plan.objects[i].span);
            for (k, c) in self.plan.constraints.iter().enumerate() {
                if violates(&c.kind, &f) {
                    self.stats.violated[k] = true;
                }
            }
            return Err(f);
        }
        let Some(v) = &self.model.vision else {
            return Ok(());
        };
        // One projection at the new configuration serves the ground-truth checks, the
        // obstacle frame and the next iteration's sensing.
        let ahead = self.ahead.take().filter(|(q, _)| same_bits(q, &self.state.q)).map(|(_, s)| s);
        let sensed = match (dots, ahead) {
            (Some(d), _) => v.sense_measured(&self.state.q, d),
            (None, Some(s)) => Ok(s),
            (None, None) => v.sense(&self.state.q),
        };
        let checked = sensed.and_then(|s| v.hard_check(&s, &self.scene).map(|()| s));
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
                    if violates(&c.kind, &f) {
                        self.stats.violated[i] = true;
                    }
                }
                Err(f)
            }
            Ok(s) => {
                // The camera's translational velocity orients the obstacle frame (47).
                let lin = s.jc.rows(0, 3) * qd;
                self.scene.camera_velocity = s.f_m_c.rotation * nalgebra::Vector3::new(lin[0], lin[1], lin[2]);
                self.cache = Some(s);
                Ok(())
            }
        }
    }

    /// The last net: the next rung of the ladder when the stack's error has made no
    /// progress for the `fallback` block's share of the budget. Only under layers 2–4 (a
    /// script with `remove` on): the classical law and the HQP alone have no layer that
    /// stalls.
    fn fall_back(&mut self, t: f64) -> Option<Event> {
        let plan = self.plan.fallback.filter(|_| self.plan.remove.is_some())?;
        // The error norms `observe` just measured, with their tolerances.
        let errors: Vec<(f64, f64)> =
            self.stats.final_error.iter().copied().zip(self.state.tols.iter().copied()).collect();
        // The script's budget, not `--steps`: a shorter run is the start of the full one.
        let budget = self.plan.run.max_steps as f64 * self.plan.run.dt;
        let why = self.watch.observe(&plan, self.plan.resolution, &errors, t, budget)?;
        if self.hqp.is_none() {
            self.hqp = Some(hqp::Slot::new(self.plan.qp_check, self.plan.robot.dof()));
        }
        self.state.stack = self.state.stack.restarted(&self.plan.stack);
        self.lookahead = lookahead::Memory::default();
        Some(Event::new(self.state.it, t, super::events::EventKind::Fallback, None, why))
    }

    fn observe(&mut self, snap: &Snapshot) {
        for (i, e) in snap.tasks.iter().enumerate() {
            let n = e.e.norm();
            self.stats.final_error[i] = n;
            self.stats.max_error[i] = self.stats.max_error[i].max(n);
        }
        for (i, c) in snap.constraints.iter().enumerate() {
            self.stats.max_cost[i] = self.stats.max_cost[i].max(c.v);
        }
    }

    /// Layer 1: (6)/(7) over the stack (and the look-ahead task), avoidance (23), transition (17).
    fn law(&mut self, snap: &Snapshot, t: f64, changed: bool) -> Result<DVector<f64>, Fault> {
        // The HQP resolves when the script says so or the ladder climbed; a slot the ladder
        // made and a REPL edit left keeps its counts for the summary.
        let hqp = self.plan.resolution != Resolution::Paper || self.watch.rung != fallback::Rung::Script;
        let qd_n = match self.hqp.take() {
            Some(mut slot) if hqp => {
                let qd = slot.law(&self.view(snap), self.state.stack.order());
                self.hqp = Some(slot);
                qd?
            }
            idle => {
                self.hqp = idle;
                layer1::target(&self.view(snap), self.state.stack.order())
            }
        };
        if changed {
            let last = self.state.last_qd.clone();
            self.state.transition.change(t, &last, &qd_n);
        }
        Ok(qd_n + self.state.transition.term(t))
    }

    /// Applies the scenario actions due at `t`. Returns whether the law must start a
    /// transition.
    fn scenario(&mut self, t: f64, ev: &mut Vec<Event>) -> bool {
        let mut changed = false;
        let plan = self.plan.clone();
        while let Some(a) = plan.scenario.get(self.next_action) {
            if a.time > t + 1e-9 {
                break;
            }
            self.next_action += 1;
            match actions::apply(&plan, &mut self.state, &mut self.scene, &a.action, Origin::Scenario) {
                Ok(applied) => {
                    changed |= applied.changed;
                    ev.push(applied.event);
                }
                // An edit the stack cannot make is reported, not silently dropped.
                Err(e) => ev.push(rejected(&self.state, &plan, &a.action, &e)),
            }
        }
        self.state.stack.take_changed();
        changed
    }

    fn record(&mut self, snap: &Snapshot, qd: &DVector<f64>, ev: &[Event], qp: Option<QpTrace>, hqp: Option<HqpTrace>) {
        if self.sink.is_none() && self.kept.is_none() {
            return;
        }
        let s = &self.state;
        let view = self.model.vision.as_ref().zip(snap.sensed.as_ref()).map(|(v, x)| v.view(x, &self.scene));
        let row = TraceRow {
            it: s.it,
            t: s.t(),
            q: s.q.iter().copied().collect(),
            qd: qd.iter().copied().collect(),
            stack: s.stack.names(),
            tasks: self
                .plan
                .tasks
                .iter()
                .zip(&snap.tasks)
                .enumerate()
                .map(|(i, (t, e))| TaskRow {
                    name: t.name.clone(),
                    e: e.e.iter().copied().collect(),
                    norm: e.e.norm(),
                    in_stack: s.stack.contains(i),
                })
                .collect(),
            constraints: self
                .plan
                .constraints
                .iter()
                .zip(&snap.constraints)
                .map(|(c, e)| ConstraintRow { name: c.name.clone(), v: e.v })
                .collect(),
            events: ev.to_vec(),
            camera: view.as_ref().map(|v| v.camera),
            image: view.as_ref().map(|v| v.image.clone()),
            occluder: view.map(|v| v.objects),
            lookahead: s
                .stack
                .lookahead()
                .map(|l| LookaheadRow { name: l.name.clone(), norm: (&l.select * &s.q - &l.target).norm() }),
            qp,
            hqp,
        };
        if let Some(sink) = &mut self.sink {
            if let Err(e) = sink.row(&row) {
                self.trace_error = Some(e.to_string());
                self.sink = None;
            }
        }
        if let Some(kept) = &mut self.kept {
            kept.push(row);
        }
    }
}

/// The plan with the command line's `--qp-check` and `--resolution`; the `hqp` resolution
/// turns layers 2–4 off (it keeps the hard limits itself), `hqp_layers` keeps them.
pub fn with_overrides(plan: Arc<Plan>, opts: &RunOptions) -> Arc<Plan> {
    let mode = opts.qp_check.unwrap_or(plan.qp_check.mode);
    let resolution = opts.resolution.unwrap_or(plan.resolution);
    if mode == plan.qp_check.mode && resolution == plan.resolution && resolution != Resolution::Hqp {
        return plan;
    }
    let mut p = (*plan).clone();
    p.qp_check.mode = mode;
    p.resolution = resolution;
    if resolution == Resolution::Hqp {
        (p.remove, p.pushback, p.lookahead) = (None, None, None);
    }
    Arc::new(p)
}

/// A start outside the joint limits: no cost, prediction or criterion is defined there.
/// Whether `a` and `b` hold the same numbers, bit for bit.
fn same_bits(a: &DVector<f64>, b: &DVector<f64>) -> bool {
    a.len() == b.len() && a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn outside_limits(model: &Model, start: &[f64]) -> Option<Fault> {
    let (j, lim, upper) = model.crossed_limit(&DVector::from_column_slice(start))?;
    let side = if upper { "above its upper" } else { "below its lower" };
    Some(Fault::new(
        Failure::JointLimit,
        format!("the start puts joint {} at {:.4}, {side} limit {lim:.4}", j + 1, start[j]),
    ))
}

/// The event of a scenario action the stack could not carry out.
fn rejected(state: &State, plan: &Plan, action: &ActionPlan, e: &StackError) -> Event {
    use super::events::EventKind;
    let (kind, task) = match action {
        ActionPlan::Push(i) => (EventKind::Push, Some(*i)),
        ActionPlan::Remove(i) => (EventKind::Remove, Some(*i)),
        ActionPlan::Swap(a, _) => (EventKind::Swap, Some(*a)),
        _ => (EventKind::Set, None),
    };
    let c = state.clock();
    Event::new(c.it, c.t, kind, task.map(|i| plan.tasks[i].name.clone()), format!("scenario: {e}"))
}
