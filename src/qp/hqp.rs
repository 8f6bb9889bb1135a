//! The stack resolved as a hierarchy of QPs, the hard limits above every task: the
//! lexicographic optimum, exact.
//!
//! Level 0 is the set `A qd ≤ b` of the limits (loosened by the least total slack when it
//! is empty); the search starts from its point nearest 0. Level `i` minimises
//! `½‖J_i qd − ed_i‖²` over the optima of the levels above: the residual `J_i qd − ed_i`
//! at an optimum is unique (strictly convex in `J_i qd`), so those optima are the limits
//! and the equalities `J_j qd = J_j qd_j` of the levels above. With `qd = qd_{i−1} + N_{i−1} z`,
//! `N_{i−1}` an orthonormal basis of the null space of `J_1 … J_{i−1}`, that is a QP in `z`
//! under the limits only, solved by the active-set method of [`level`](super::level): its
//! optimum is an equality-constrained least squares on the rows it found active, exact to
//! rounding, and it is the value the levels below keep. A last level takes the `qd` nearest
//! `rest` (0 by default) among the optima, the choice of the law's pseudo-inverses, so that
//! without active limits the HQP is the law (6).
//!
//! When the active-set method stops at its cap, Clarabel solves the level and its solution
//! is polished on the rows it found active (the same method, started there); a level
//! neither solves is [`Step::Unsolved`] with the solver's status, and keeps the feasible
//! point the method reached.

use super::clarabel::{PFill, Qp, Solver, Status};
use super::level::{self, Ended, LevelQp};
use super::{Bound, Checker, OneSided, Problem, QpError, Settings, Verdict, check_finite};
use crate::math::{Tolerance, null_space};
use nalgebra::{DMatrix, DVector};

/// One level of the stack: its Jacobian and desired error velocity `ed* = −λ e` (9), as
/// `runtime::law::Level`.
pub struct Level<'a> {
    pub j: &'a DMatrix<f64>, //                                              (m_i, k)
    pub ed: DVector<f64>,    //                                              (m_i)
}

/// How one level was solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// No limit is active at the level's optimum: it is the least-squares step
    /// `(J_i N)⁺ (ed_i − J_i qd)`.
    Closed,
    /// The active-set method, on the limits it found active.
    ActiveSet,
    /// Clarabel, polished on the limits it found active.
    Qp,
    /// The higher levels left no freedom.
    NoFreedom,
    /// Neither solver reached the optimum (Clarabel's status): the level keeps the feasible
    /// point the active-set method reached, no worse than the higher levels' `qd`.
    Unsolved(Status),
}

impl Step {
    pub fn solved(self) -> bool {
        !matches!(self, Step::Unsolved(_))
    }
}

/// How level 0, the limits, went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limits {
    /// A velocity meets every limit.
    Feasible,
    /// None does: the limits in [`Hqp::relaxed`] were loosened by the least slack.
    Loosened,
    /// The solver of the start point stopped short (its status): the levels start from 0.
    Unsolved(Status),
}

#[derive(Clone, Debug)]
pub struct LevelResult {
    pub step: Step,
    /// `‖J_i qd − ed_i‖` at the final `qd`.
    pub residual: f64,
    /// Least-squares solves of the active-set method (the polish's included).
    pub iterations: u32,
}

#[derive(Clone, Debug)]
pub struct Hqp {
    pub qd: DVector<f64>, //                                                 (k)
    /// One per task level, in stack order.
    pub levels: Vec<LevelResult>,
    /// The last level (`qd` nearest the rest velocity).
    pub rest: Step,
    pub limits: Limits,
    /// The limits loosened because they could not all hold (empty when they can).
    pub relaxed: Vec<Bound>,
    /// The limits `qd` is on.
    pub active: Vec<Bound>,
}

/// The hierarchical resolution, its solvers kept from one period to the next (one per level).
pub struct HqpSolver {
    settings: Settings,
    top: Checker,
    solvers: Vec<Solver>,
    /// Solve each level by the active-set method first (off: Clarabel at every level, then
    /// the polish).
    pub active_set: bool,
    /// Try each level's last working set first (its least-squares point, kept when it meets
    /// the KKT conditions): periods in a row mostly share their active limits.
    pub warm_start: bool,
    /// Per level, the working set it ended on, and the number of one-sided rows then.
    warm: Vec<Vec<usize>>,
    warm_rows: usize,
}

impl HqpSolver {
    pub fn new(settings: Settings) -> HqpSolver {
        HqpSolver {
            settings,
            top: Checker::new(settings),
            solvers: vec![],
            active_set: true,
            warm_start: true,
            warm: vec![],
            warm_rows: 0,
        }
    }

    /// Resolves `levels` (highest priority first) under the limits `rows`.
    pub fn resolve(&mut self, rows: &Problem, levels: &[Level], tol: Tolerance) -> Result<Hqp, QpError> {
        self.resolve_toward(rows, levels, tol, None)
    }

    /// [`resolve`](Self::resolve) whose last level heads for `rest` in the freedom the
    /// stack leaves (the smallest `‖qd − rest‖` among the optima) instead of the smallest
    /// `qd`: with `rest = κ f` and no active limit that is the law with avoidance (23),
    /// `qd_n + κ P_n f`.                                                        rest: (k)
    pub fn resolve_toward(
        &mut self,
        rows: &Problem,
        levels: &[Level],
        tol: Tolerance,
        rest: Option<&DVector<f64>>,
    ) -> Result<Hqp, QpError> {
        let k = rows.dof();
        if rest.is_some_and(|r| r.len() != k || r.iter().any(|x| !x.is_finite())) {
            return Err(QpError { message: format!("the rest velocity is not {k} finite values") });
        }
        check_finite(rows)?;
        check_levels(levels, k)?;
        let start = self.limits(rows)?;
        let top = OneSided::new(rows, None, None, &start.widen); //           A (p, k), b (p)
        let row_norms: Vec<f64> = (0..top.len()).map(|s| top.a.row(s).norm()).collect();
        if self.warm_rows != top.len() {
            self.warm.clear();
            self.warm_rows = top.len();
        }
        let mut qd = start.qd; //                                             (k)
        let mut basis = DMatrix::identity(k, k); //                           (k, r)
        let mut steps = Vec::with_capacity(levels.len() + 1);
        let identity = DMatrix::identity(k, k);
        let smallest = Level { j: &identity, ed: rest.cloned().unwrap_or_else(|| DVector::zeros(k)) };
        for (i, level) in levels.iter().chain(std::iter::once(&smallest)).enumerate() {
            if basis.ncols() == 0 {
                steps.push((Step::NoFreedom, 0));
                continue;
            }
            let jn = level.j * &basis; //                                     (m_i, r)
            let scale = Some(level.j.norm());
            let mut residual = level.ed.clone(); //                           (m_i)
            residual.gemv(-1.0, level.j, &qd, 1.0);
            let g = &top.a * &basis; //                                       (p, r)
            let mut h = top.b.clone(); //                                     (p)
            h.gemv(-1.0, &top.a, &qd, 1.0);
            let qp = LevelQp { m: &jn, r: &residual, g: &g, h: &h, tol, scale, row_norms: &row_norms };
            let (z, step, iterations) = self.level(i, &qp);
            qd.gemv(1.0, &basis, &z, 1.0);
            steps.push((step, iterations));
            basis = &basis * null_space(&jn, tol, scale); //                  (k, r')
        }
        let rest = steps.pop().map_or(Step::NoFreedom, |s| s.0);
        rows.clamp_boxes(&mut qd);
        if qd.iter().any(|x| !x.is_finite()) {
            return Err(QpError { message: "the hierarchy's velocity is not finite".into() });
        }
        let results = levels
            .iter()
            .zip(steps)
            .map(|(l, (step, iterations))| LevelResult { step, residual: (l.j * &qd - &l.ed).norm(), iterations })
            .collect();
        let active = rows.at_bounds(&qd, self.settings.active_tol);
        Ok(Hqp { qd, levels: results, rest, limits: start.limits, relaxed: start.relaxed, active })
    }

    /// Level 0: the point of the limits nearest 0, where the levels start; when the limits
    /// cannot all hold, the slack of the least-violating velocity loosens each one-sided
    /// row (and names it).
    fn limits(&mut self, rows: &Problem) -> Result<Start, QpError> {
        let zero = DVector::zeros(rows.dof());
        let feasible = |qd| Start { qd, limits: Limits::Feasible, widen: vec![], relaxed: vec![] };
        if rows.holds(&zero, 0.0) {
            return Ok(feasible(zero));
        }
        let check = self.top.check(rows, &zero)?;
        match check.verdict {
            Verdict::Satisfied | Verdict::Corrected => Ok(feasible(check.qd)),
            Verdict::Unsolved => {
                Ok(Start { limits: Limits::Unsolved(check.status.unwrap_or(Status::Failed)), ..feasible(zero) })
            }
            Verdict::Infeasible => {
                let one = OneSided::new(rows, None, None, &[]);
                let over = &one.a * &check.qd - &one.b; //                    (m)
                // A little past the least slack keeps an interior for the levels below.
                let widen = over
                    .iter()
                    .zip(one.b.iter())
                    .map(|(e, b)| if *e > 0.0 { e + 1e-8 * (1.0 + b.abs()) } else { 0.0 })
                    .collect();
                Ok(Start { qd: check.qd, limits: Limits::Loosened, widen, relaxed: check.conflict })
            }
        }
    }

    /// Level `i` in the coordinates `z` of the freedom left: the active-set method from
    /// `z = 0`; at its cap, Clarabel, polished on the rows it found active. (With the
    /// active set off, Clarabel first, and the active set only when Clarabel fails.)
    fn level(&mut self, i: usize, qp: &LevelQp) -> (DVector<f64>, Step, u32) {
        let zero = DVector::zeros(qp.m.ncols());
        let cap = self.settings.max_iter;
        let (mut reached, mut iterations) = (zero.clone(), 0);
        if self.active_set {
            let warm = self.warm.get(i).filter(|_| self.warm_start && cap > 0);
            let guessed = warm.and_then(|w| level::guess(qp, w));
            iterations = u32::from(warm.is_some() && guessed.is_none());
            let s = guessed.unwrap_or_else(|| level::solve(qp, zero.clone(), 0.0, cap));
            if s.ended == Ended::Optimal {
                let closed = s.work.is_empty();
                while self.warm.len() <= i {
                    self.warm.push(vec![]);
                }
                self.warm[i].clone_from(&s.work);
                let step = if closed { Step::Closed } else { Step::ActiveSet };
                return (s.z, step, iterations + s.iterations);
            }
            (reached, iterations) = (s.z, iterations + s.iterations);
        }
        let sol = self.clarabel(i, qp);
        match sol.status {
            Status::Solved | Status::AlmostSolved => {
                let polished = level::solve(qp, sol.x.clone(), self.settings.active_tol, cap);
                iterations += polished.iterations;
                // A polish that did not settle gives way to the active set from z = 0 when
                // that has not been tried, else leaves Clarabel's point as it is (to its
                // tolerance).
                let settled = polished.ended == Ended::Optimal;
                if !settled && !self.active_set {
                    let s = level::solve(qp, zero, 0.0, cap);
                    if s.ended == Ended::Optimal {
                        return (s.z, Step::ActiveSet, iterations + s.iterations);
                    }
                }
                (if settled { polished.z } else { sol.x }, Step::Qp, iterations)
            }
            // Clarabel first (the active set off) and it failed: the active set is the last resort.
            _ if !self.active_set => {
                let s = level::solve(qp, zero, 0.0, cap);
                match s.ended {
                    Ended::Optimal => (s.z, Step::ActiveSet, s.iterations),
                    Ended::Capped => (s.z, Step::Unsolved(sol.status), s.iterations),
                }
            }
            status => (reached, Step::Unsolved(status), iterations),
        }
    }

    /// `min ½‖M z − r‖²  s.t.  G z ≤ h` by Clarabel (one solver per level, updated in place).
    fn clarabel(&mut self, i: usize, qp: &LevelQp) -> super::clarabel::Solved {
        let p = qp.m.tr_mul(qp.m); //                                         (r, r)
        let q = -qp.m.tr_mul(qp.r); //                                        (r)
        let keep = |_: usize, _: usize| true;
        let qp = Qp { p: &p, p_fill: PFill::Dense, q: &q, a: qp.g, keep: &keep, b: qp.h };
        while self.solvers.len() <= i {
            self.solvers.push(Solver::new(self.settings));
        }
        self.solvers[i].solve(&qp)
    }
}

/// Where the levels start: level 0's point and its loosening.
struct Start {
    qd: DVector<f64>, //                                                     (k)
    limits: Limits,
    /// Per one-sided row, how much it is loosened.
    widen: Vec<f64>,
    relaxed: Vec<Bound>,
}

fn check_levels(levels: &[Level], k: usize) -> Result<(), QpError> {
    for (i, l) in levels.iter().enumerate() {
        let fail = |what: &str| Err(QpError { message: format!("level {}: {what}", i + 1) });
        if l.j.ncols() != k || l.ed.len() != l.j.nrows() {
            return fail(&format!(
                "J is {}×{} and ed has {} rows for {k} joints",
                l.j.nrows(),
                l.j.ncols(),
                l.ed.len()
            ));
        }
        if l.j.iter().chain(l.ed.iter()).any(|x| !x.is_finite()) {
            return fail("J or ed is not finite");
        }
    }
    Ok(())
}
