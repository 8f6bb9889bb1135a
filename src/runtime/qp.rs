//! The slot of the QP check between layer 2 and the integration (control-law.md, "The
//! order of one iteration", step 5): the hard limits of the next period as rows, built from
//! the snapshot, and the check of the stack's command against them (`src/qp`). `monitor`
//! records, `enforce` applies `qd_qp`; off, the command leaves it as it came.

use super::events::{Event, EventKind};
use super::fault::{Failure, Fault};
use super::outcome::QpStats;
use super::snapshot::View;
use super::trace::QpTrace;
use crate::compile::{ConstraintKind, QpCheckPlan, QpMode};
use crate::qp::{Check, Checker, Problem, Settings, Verdict, Window};
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// What the check did to the command.
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    /// The command to apply.                                                   (k)
    pub qd: DVector<f64>,
    pub trace: Option<QpTrace>,
    /// `qp_correct` or `qp_infeasible`, once per episode.
    pub event: Option<Event>,
}

/// The check kept by the runner: one solver per problem shape, updated in place.
pub struct Slot {
    plan: QpCheckPlan,
    checker: Checker,
    problem: Problem,
    /// The verdict of the last iteration (an episode lasts while it repeats).
    last: Verdict,
    pub stats: QpStats,
}

pub fn settings(p: &QpCheckPlan) -> Settings {
    Settings { tol_feas: p.tol_feas, tol_gap: p.tol_gap, max_iter: p.max_iter, ..Settings::default() }
}

impl Slot {
    pub fn new(plan: QpCheckPlan, k: usize) -> Slot {
        let checker = Checker::new(settings(&plan));
        Slot { plan, checker, problem: Problem::new(k), last: Verdict::Satisfied, stats: QpStats::default() }
    }

    /// Checks the stack's command `qd` (already saturated: the speed rows then hold, and a
    /// correction means a position, clearance or image limit) against the next period.
    pub fn check(&mut self, view: &View, qd: DVector<f64>) -> Result<Checked, Fault> {
        rows(view, self.plan.margin, &mut self.problem);
        let c = self.checker.check(&self.problem, &qd).map_err(|e| Fault::new(Failure::Numeric, e.message))?;
        let trace = trace(&c);
        let event = self.episode(view, &c);
        self.count(&c);
        let qd = if self.plan.mode == QpMode::Enforce && c.verdict != Verdict::Unsolved { c.qd } else { qd };
        Ok(Checked { qd, trace: Some(trace), event })
    }

    /// A copy for a forked run (a REPL's `:undo`): the counts and the episode kept, the
    /// solver built afresh at the next check.
    pub fn fork(&self) -> Slot {
        Slot { last: self.last, stats: self.stats.clone(), ..Slot::new(self.plan, self.problem.dof()) }
    }

    /// The check under new settings (a REPL's new plan): the counts and the episode kept.
    pub fn with_plan(&self, plan: QpCheckPlan) -> Slot {
        Slot { last: self.last, stats: self.stats.clone(), ..Slot::new(plan, self.problem.dof()) }
    }

    fn count(&mut self, c: &Check) {
        let s = &mut self.stats;
        s.checked += 1;
        match c.verdict {
            Verdict::Satisfied => {}
            Verdict::Corrected => s.corrected += 1,
            Verdict::Infeasible => s.infeasible += 1,
            Verdict::Unsolved => s.unsolved += 1,
        }
        s.max_distance = s.max_distance.max(c.distance);
    }

    /// One event when an episode of corrections or of infeasibility starts.
    fn episode(&mut self, view: &View, c: &Check) -> Option<Event> {
        let starts = c.verdict != self.last;
        self.last = c.verdict;
        if !starts {
            return None;
        }
        let names = |b: &[crate::qp::Bound]| b.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", ");
        let clock = view.state.clock();
        let applied = if self.plan.mode == QpMode::Enforce { "applied" } else { "not applied (monitor)" };
        let (kind, why) = match c.verdict {
            Verdict::Corrected => (
                EventKind::QpCorrect,
                format!(
                    "the stack's command breaks {}; the QP meets every limit, |qd_qp − qd_sot| = {:.3e} ({applied})",
                    names(&c.broken),
                    c.distance
                ),
            ),
            Verdict::Infeasible => {
                (EventKind::QpInfeasible, format!("no velocity meets every limit: {} conflict", names(&c.conflict)))
            }
            _ => return None,
        };
        let mut e = Event::new(clock.it, clock.t, kind, None, why);
        e.predicted = Some(c.distance);
        Some(e)
    }
}

fn trace(c: &Check) -> QpTrace {
    let words = |b: &[crate::qp::Bound]| b.iter().map(|b| b.to_string()).collect();
    QpTrace {
        verdict: match c.verdict {
            Verdict::Satisfied => "satisfied",
            Verdict::Corrected => "corrected",
            Verdict::Infeasible => "infeasible",
            Verdict::Unsolved => "unsolved",
        },
        feasible: c.feasible(),
        distance: c.distance,
        active: words(&c.active),
        broken: words(&c.broken),
        conflict: words(&c.conflict),
    }
}

/// **Choice**: the image rows keep every dot this far inside the border (pixels). A dot
/// held on the border by the linearised row ends a period a rounding or a second-order
/// term past it (experiment C, classical, enforce: dot 1 at (12, −0) px); 2 px is far
/// above that error at the gantry's speeds.
const IMAGE_MARGIN_PX: f64 = 2.0;

/// **Choice**: the joint-position rows stop this far (m or rad) inside each limit. An exact
/// solution (the HQP's active set, the check's active-set guess) holds a joint *on* its
/// row, `qd = (q_max − q)/Δt`, and `q + Δt·qd` then rounds to an ulp past `q_max`
/// (experiment B, `hqp_layers`: joint 6 "crossed" 1.5901 rad at it 601); a nanometre or a
/// nanoradian is far above that rounding and far below anything the gantry resolves.
const JOINT_MARGIN: f64 = 1e-9;

/// The hard limits of the next period from the snapshot: joint positions and speeds (the
/// positions [`JOINT_MARGIN`] inside their limits),
/// clearance to every object of an `obstacle` constraint (`phi[0] + Δt·dphi.row(0)·qd ≥
/// margin`), every target dot inside the image, [`IMAGE_MARGIN_PX`] from its border (its
/// velocity `L_i · J_c · qd`).
pub fn rows(view: &View, margin: f64, problem: &mut Problem) {
    let plan = view.plan;
    let dt = plan.run.dt;
    let q: Vec<f64> = view.q().iter().copied().collect();
    problem.clear();
    let inside = |limits: &[f64], sign: f64| -> Vec<f64> { limits.iter().map(|l| l + sign * JOINT_MARGIN).collect() };
    problem.joint_positions(&q, &inside(&view.model.q_min, 1.0), &inside(&view.model.q_max, -1.0), dt);
    problem.joint_velocities(&plan.robot.v_max);
    for (c, eval) in plan.constraints.iter().zip(&view.snap.constraints) {
        if let ConstraintKind::Obstacle { object, .. } = c.kind {
            let grad: Vec<f64> = eval.dphi.row(0).iter().copied().collect(); //     (k)
            let name: Arc<str> = plan.objects[object].name.as_str().into();
            problem.clearance(name, eval.phi[0], &grad, margin, dt);
        }
    }
    let (Some(s), Some(v)) = (&view.snap.sensed, &view.model.vision) else {
        return;
    };
    let cam = v.camera;
    let m = IMAGE_MARGIN_PX;
    let w = Window {
        x: [(m - cam.u0) / cam.px, (cam.width - m - cam.u0) / cam.px],
        y: [(m - cam.v0) / cam.py, (cam.height - m - cam.v0) / cam.py],
    };
    let lj = &s.l_points * &s.jc; //                                             (2N, k)
    for (i, p) in s.points.iter().enumerate() {
        let rows: DMatrix<f64> = lj.rows(2 * i, 2).into_owned(); //                  (2, k)
        problem.dot(i, [p.x, p.y], &rows, w, dt);
    }
}
