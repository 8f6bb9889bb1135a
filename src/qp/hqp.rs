//! The stack resolved as a hierarchy of QPs, the hard limits above every task.
//!
//! Level 0 is the set `A qd ≤ b` of the limits (loosened by the least total slack when it
//! is empty). Level `i` minimises `½‖J_i qd − ed_i‖²` over the optima of the levels above:
//! with `qd = qd_{i−1} + N_{i−1} z`, `N_{i−1}` an orthonormal basis of the null space of
//! `J_1 … J_{i−1}`, that is a QP in `z` under the limits only — the higher tasks keep their
//! optimum `J_j qd = J_j qd_j` as equalities by construction, and an infeasible task keeps
//! its least-squares slack. A last level takes the smallest `qd` among the optima, the
//! choice of the law's pseudo-inverses, so that without active limits the HQP is the law (6).

use super::clarabel::{PFill, Qp, Solver, Status};
use super::{Bound, Checker, OneSided, Problem, QpError, Settings, Verdict, check_finite};
use crate::math::{Tolerance, null_space, pinv_scaled};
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
    /// The least-squares step `(J_i N)⁺ (ed_i − J_i qd)` met every limit: no QP.
    Closed,
    /// A QP under the limits.
    Qp,
    /// The higher levels left no freedom.
    NoFreedom,
    /// The solver stopped short; the level kept the higher levels' `qd`.
    Unsolved,
}

#[derive(Clone, Debug)]
pub struct LevelResult {
    pub step: Step,
    /// `‖J_i qd − ed_i‖` at the final `qd`.
    pub residual: f64,
}

#[derive(Clone, Debug)]
pub struct Hqp {
    pub qd: DVector<f64>, //                                                 (k)
    /// One per task level, in stack order.
    pub levels: Vec<LevelResult>,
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
    /// Try the least-squares step before a QP at each level (off: a QP at every level).
    pub closed_form: bool,
}

impl HqpSolver {
    pub fn new(settings: Settings) -> HqpSolver {
        HqpSolver { settings, top: Checker::new(settings), solvers: vec![], closed_form: true }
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
        let (widen, relaxed) = self.loosen(rows)?;
        let top = OneSided::new(rows, None, None, &widen);
        let mut qd = DVector::zeros(k); //                                    (k)
        let mut basis = DMatrix::identity(k, k); //                           (k, r)
        let mut steps = Vec::with_capacity(levels.len());
        let identity = DMatrix::identity(k, k);
        let smallest = Level { j: &identity, ed: rest.cloned().unwrap_or_else(|| DVector::zeros(k)) };
        for (i, level) in levels.iter().chain(std::iter::once(&smallest)).enumerate() {
            if basis.ncols() == 0 {
                steps.push(Step::NoFreedom);
                continue;
            }
            let jn = level.j * &basis; //                                     (m_i, r)
            let scale = Some(level.j.norm());
            let mut residual = level.ed.clone(); //                           (m_i)
            residual.gemv(-1.0, level.j, &qd, 1.0);
            let z = pinv_scaled(&jn, tol, scale) * &residual; //              (r)
            let candidate = &qd + &basis * &z;
            let step = if top.is_empty() || (self.closed_form && holds(&top, &candidate)) {
                qd = candidate;
                Step::Closed
            } else {
                self.level_qp(i, rows, &widen, &mut qd, &basis, &jn, &residual)
            };
            steps.push(step);
            basis = &basis * null_space(&jn, tol, scale); //                  (k, r')
        }
        steps.pop(); // the smallest-qd level is not one of the stack's
        rows.clamp_boxes(&mut qd);
        let results = levels
            .iter()
            .zip(steps)
            .map(|(l, step)| LevelResult { step, residual: (l.j * &qd - &l.ed).norm() })
            .collect();
        let active = rows.at_bounds(&qd, self.settings.active_tol);
        Ok(Hqp { qd, levels: results, relaxed, active })
    }

    /// Level 0: when the limits cannot all hold, the slack of the least-violating velocity
    /// loosens each one-sided row (and names it).
    fn loosen(&mut self, rows: &Problem) -> Result<(Vec<f64>, Vec<Bound>), QpError> {
        let zero = DVector::zeros(rows.dof());
        if rows.holds(&zero, 0.0) {
            return Ok((vec![], vec![]));
        }
        let check = self.top.solve(rows, &zero)?;
        if check.verdict != Verdict::Infeasible {
            return Ok((vec![], vec![]));
        }
        let one = OneSided::new(rows, None, None, &[]);
        let over = &one.a * &check.qd - &one.b; //                            (m)
        // A little past the least slack keeps an interior for the levels below.
        let widen = over
            .iter()
            .zip(one.b.iter())
            .map(|(e, b)| if *e > 0.0 { e + 1e-8 * (1.0 + b.abs()) } else { 0.0 })
            .collect();
        Ok((widen, check.conflict))
    }

    /// `min ½‖J N z − r‖²  s.t.  the limits at qd + N z`, then `qd += N z`.
    #[allow(clippy::too_many_arguments)]
    fn level_qp(
        &mut self,
        i: usize,
        rows: &Problem,
        widen: &[f64],
        qd: &mut DVector<f64>,
        basis: &DMatrix<f64>,
        jn: &DMatrix<f64>,
        residual: &DVector<f64>,
    ) -> Step {
        let one = OneSided::new(rows, Some(qd), Some(basis), widen);
        let p = jn.transpose() * jn; //                                      (r, r)
        let q = -(jn.transpose() * residual); //                             (r)
        let keep = |_: usize, _: usize| true;
        let qp = Qp { p: &p, p_fill: PFill::Dense, q: &q, a: &one.a, keep: &keep, b: &one.b };
        while self.solvers.len() <= i {
            self.solvers.push(Solver::new(self.settings));
        }
        let sol = self.solvers[i].solve(&qp);
        match sol.status {
            Status::Solved | Status::AlmostSolved => {
                qd.gemv(1.0, basis, &sol.x, 1.0);
                Step::Qp
            }
            _ => Step::Unsolved,
        }
    }
}

/// Does `qd` meet every (loosened) one-sided row?
fn holds(top: &OneSided, qd: &DVector<f64>) -> bool {
    (&top.a * qd - &top.b).iter().all(|e| *e <= 0.0)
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
