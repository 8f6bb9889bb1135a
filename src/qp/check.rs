//! The QP check of the stack's command: `min ½‖qd − qd_sot‖²` subject to the rows of one
//! period; no solve when `qd_sot` already meets them all.

use super::active;
use super::clarabel::{PFill, Qp, Solver, Status};
use super::{Bound, OneSided, Problem, QpError, Settings, check_finite};
use nalgebra::{DMatrix, DVector};

/// Weight of the total violation `Σ t` against `½‖qd − qd_sot‖²` in the relaxed solve of an
/// infeasible period (an exact penalty for any multiplier below it).
const RELAX_WEIGHT: f64 = 1e5;
/// A slack above this (relative to the bounds) names a conflict.
const CONFLICT_TOL: f64 = 1e-6;
/// A command this close past a bound (velocity units) meets it: the rounding of a
/// saturation `qd / ratio` leaves the fastest joint a few ulps over `v_max`.
const FAST_TOL: f64 = 1e-12;
/// How much past the needed slack the polishing solve loosens a limit (relative to its bound).
const POLISH_MARGIN: f64 = 1e-8;

/// What the check found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// `qd_sot` meets every row.
    Satisfied,
    /// `qd_sot` breaks a row and `qd_qp` is the closest velocity that meets them all.
    Corrected,
    /// No velocity meets every row; `qd_qp` is the least-violating one (relaxed solve).
    Infeasible,
    /// The solver stopped short (iteration cap, numerical trouble); `qd_qp` is `qd_sot`.
    Unsolved,
}

/// The result of one check.
#[derive(Clone, Debug)]
pub struct Check {
    pub verdict: Verdict,
    /// `qd_qp`.                                                             (k)
    pub qd: DVector<f64>,
    /// `‖qd_qp − qd_sot‖`.
    pub distance: f64,
    /// The limits `qd_sot` breaks.
    pub broken: Vec<Bound>,
    /// The limits `qd_qp` is on.
    pub active: Vec<Bound>,
    /// When infeasible (Clarabel's status): the limits that cannot hold together — the rows
    /// a relaxed solve had to loosen and the rows holding them back.
    pub conflict: Vec<Bound>,
    /// Interior-point iterations (0 on the fast path).
    pub iterations: u32,
    /// Clarabel's status, when it ran.
    pub status: Option<Status>,
}

impl Check {
    /// Can every limit hold this period?
    pub fn feasible(&self) -> bool {
        self.verdict != Verdict::Infeasible
    }
}

/// In the relaxed solve the distance term, tiny beside the penalty, is what splits the slack
/// between the rows of a conflict: that takes tolerances a thousand times tighter.
fn relaxed_settings(s: Settings) -> Settings {
    Settings { tol_feas: s.tol_feas * 1e-3, tol_gap: s.tol_gap * 1e-3, max_iter: 2 * s.max_iter, ..s }
}

/// The QP check, with its solvers kept from one period to the next.
pub struct Checker {
    /// Try the active-set guess ([`active::guess`]) before Clarabel (on by default).
    pub active_set: bool,
    /// How many checks the guess settled (without Clarabel).
    pub guessed: usize,
    settings: Settings,
    solver: Solver,
    relaxed: Solver,
}

impl Checker {
    pub fn new(settings: Settings) -> Checker {
        Checker {
            active_set: true,
            guessed: 0,
            settings,
            solver: Solver::new(settings),
            relaxed: Solver::new(relaxed_settings(settings)),
        }
    }

    /// How many times each solver was built (once per problem shape).
    pub fn builds(&self) -> (usize, usize) {
        (self.solver.builds, self.relaxed.builds)
    }

    /// Checks `qd_sot` against `problem`, solving only when it breaks a row: first the
    /// active-set guess, then Clarabel when the guess does not meet the KKT conditions.
    pub fn check(&mut self, problem: &Problem, qd_sot: &DVector<f64>) -> Result<Check, QpError> {
        check_finite(problem)?;
        if problem.holds(qd_sot, FAST_TOL) {
            return Ok(Check {
                verdict: Verdict::Satisfied,
                qd: qd_sot.clone(),
                distance: 0.0,
                broken: vec![],
                active: vec![],
                conflict: vec![],
                iterations: 0,
                status: None,
            });
        }
        if self.active_set {
            let rows = OneSided::new(problem, None, None, &[]);
            if let Some(mut qd) = active::guess(&rows, qd_sot) {
                self.guessed += 1;
                problem.clamp_boxes(&mut qd);
                return Ok(Check {
                    verdict: Verdict::Corrected,
                    distance: (&qd - qd_sot).norm(),
                    broken: problem.excess(qd_sot).map(|(i, side, _)| problem.bound(i, side)).collect(),
                    active: problem.at_bounds(&qd, self.settings.active_tol),
                    conflict: vec![],
                    iterations: 0,
                    status: None,
                    qd,
                });
            }
        }
        self.solve(problem, qd_sot)
    }

    /// Solves the QP whatever `qd_sot` is (the check without its fast path).
    pub fn solve(&mut self, problem: &Problem, qd_sot: &DVector<f64>) -> Result<Check, QpError> {
        check_finite(problem)?;
        let broken: Vec<Bound> = problem.excess(qd_sot).map(|(i, side, _)| problem.bound(i, side)).collect();
        let rows = OneSided::new(problem, None, None, &[]);
        let k = problem.dof();
        let mut out = Check {
            verdict: if broken.is_empty() { Verdict::Satisfied } else { Verdict::Corrected },
            qd: qd_sot.clone(),
            distance: 0.0,
            broken,
            active: vec![],
            conflict: vec![],
            iterations: 0,
            status: None,
        };
        if rows.is_empty() {
            return Ok(out);
        }
        let p = DMatrix::identity(k, k); //                                  (k, k)
        let q = -qd_sot; //                                                  (k)
        let keep = |r: usize, c: usize| rows.keeps(r, c);
        let qp = Qp { p: &p, p_fill: PFill::Diagonal, q: &q, a: &rows.a, keep: &keep, b: &rows.b };
        let sol = self.solver.solve(&qp);
        out.iterations = sol.iterations;
        out.status = Some(sol.status);
        match sol.status {
            Status::Solved | Status::AlmostSolved => out.qd = sol.x,
            Status::Infeasible => {
                let (qd, conflict) = self.relax(problem, &rows, qd_sot);
                out.verdict = Verdict::Infeasible;
                out.qd = qd;
                out.conflict = conflict;
            }
            Status::MaxIterations | Status::Failed => out.verdict = Verdict::Unsolved,
        }
        if out.verdict != Verdict::Unsolved {
            problem.clamp_boxes(&mut out.qd);
        }
        out.distance = (&out.qd - qd_sot).norm();
        out.active = problem.at_bounds(&out.qd, self.settings.active_tol);
        Ok(out)
    }

    /// The relaxed solve `min ½‖qd − qd_sot‖² + w Σ t  s.t.  â qd ≤ b̂ + t, t ≥ 0` over the
    /// rows scaled to unit norm: the least-violating velocity, and the limits in conflict —
    /// those that need slack and those that hold them back (multiplier of the order of `w`,
    /// where a limit merely active has one of the order of `‖qd − qd_sot‖`).
    fn relax(&mut self, problem: &Problem, rows: &OneSided, qd_sot: &DVector<f64>) -> (DVector<f64>, Vec<Bound>) {
        let (k, m) = (problem.dof(), rows.len());
        let n = k + m;
        let p = DMatrix::from_fn(n, n, |r, c| if r == c && r < k { 1.0 } else { 0.0 }); //  (k + m, k + m)
        let q = DVector::from_fn(n, |r, _| if r < k { -qd_sot[r] } else { RELAX_WEIGHT }); //  (k + m)
        let mut a = DMatrix::zeros(2 * m, n); //                             (2m, k + m)
        let mut b = DVector::zeros(2 * m);
        for s in 0..m {
            let norm = rows.a.row(s).norm().max(f64::MIN_POSITIVE);
            a.view_mut((s, 0), (1, k)).copy_from(&(rows.a.row(s) / norm)); //  â qd − t ≤ b̂
            a[(s, k + s)] = -1.0;
            b[s] = rows.b[s] / norm;
            a[(m + s, k + s)] = -1.0; //                                     −t ≤ 0
        }
        let keep = |r: usize, c: usize| if c >= k { c - k == r % m } else { r < m && rows.keeps(r, c) };
        let qp = Qp { p: &p, p_fill: PFill::Diagonal, q: &q, a: &a, keep: &keep, b: &b };
        let sol = self.relaxed.solve(&qp);
        if !matches!(sol.status, Status::Solved | Status::AlmostSolved) {
            // Clarabel's verdict stands; name every limit qd_sot breaks.
            let conflict = problem.excess(qd_sot).map(|(i, side, _)| problem.bound(i, side)).collect();
            return (qd_sot.clone(), conflict);
        }
        let need: Vec<bool> =
            (0..m).map(|s| sol.x[k + s] > CONFLICT_TOL * (1.0 + b.amax()) || sol.z[s] > 1e-3 * RELAX_WEIGHT).collect();
        let conflict = (0..m).filter(|&s| need[s]).map(|s| problem.bound(rows.sides[s].0, rows.sides[s].1)).collect();
        // Polish: the QP itself with the needed slack (and a little more, to keep an
        // interior) is well scaled, so its solution is accurate where the relaxed one is not.
        let widen: Vec<f64> = (0..m)
            .map(|s| {
                let t = sol.x[k + s].max(0.0) * rows.a.row(s).norm();
                if t > CONFLICT_TOL * (1.0 + b.amax()) { t + POLISH_MARGIN * (1.0 + rows.b[s].abs()) } else { 0.0 }
            })
            .collect();
        let loose = OneSided::new(problem, None, None, &widen);
        let p = DMatrix::identity(k, k);
        let q = -qd_sot;
        let keep = |r: usize, c: usize| loose.keeps(r, c);
        let polished =
            self.solver.solve(&Qp { p: &p, p_fill: PFill::Diagonal, q: &q, a: &loose.a, keep: &keep, b: &loose.b });
        let qd = match polished.status {
            Status::Solved | Status::AlmostSolved => polished.x,
            _ => sol.x.rows(0, k).into_owned(),
        };
        (qd, conflict)
    }
}
