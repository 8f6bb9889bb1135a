//! Quadratic programs over the joint velocity: the QP check of the stack's command against
//! the hard limits of one period ([`check`]), and the stack resolved as a hierarchy of QPs
//! ([`hqp`]). The rows are built in [`problem`] apart from any solver; only [`clarabel`]
//! talks to the solver.
//!
//! Below the runtime, beside `math`: it imports `math` and nothing else of the crate.

pub mod active;
pub mod check;
pub mod clarabel;
pub mod hqp;
pub mod level;
pub mod problem;

pub use check::{Check, Checker, Verdict};
pub use hqp::{Hqp, HqpSolver, Level};
pub use problem::{Bound, Problem, Row, RowName, Side, Support, Window};

use nalgebra::{DMatrix, DVector};

/// The solver's tolerances and iteration cap (the script's `qp_check { … }` block).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Primal and dual feasibility tolerance.
    pub tol_feas: f64,
    /// Duality gap tolerance (absolute and relative).
    pub tol_gap: f64,
    pub max_iter: u32,
    /// A row is active at a solution when `qd` is within this of its bound (velocity units).
    pub active_tol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings { tol_feas: 1e-9, tol_gap: 1e-9, max_iter: 50, active_tol: 1e-6 }
    }
}

/// Input the QP cannot take: a non-finite coefficient or bound, named by its row.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct QpError {
    pub message: String,
}

pub(crate) fn check_finite(problem: &Problem) -> Result<(), QpError> {
    match problem.non_finite() {
        Some(r) => {
            let b = Bound { row: r.name.clone(), side: Side::Upper };
            Err(QpError { message: format!("the row of `{b}` is not finite") })
        }
        None => Ok(()),
    }
}

/// The rows as one-sided inequalities `A x ≤ b` in the coordinates `x` of
/// `qd = base + N x` (`N = I`, `base = 0` when `basis` is None): an upper side gives
/// `a N x ≤ hi − a·base`, a lower side `−a N x ≤ a·base − lo`; infinite sides give no row.
/// The rows of one joint (position and speed) become one box, its tighter sides, so the
/// solver sees one pair per joint.
#[derive(Clone, Debug, Default)]
pub struct OneSided {
    pub a: DMatrix<f64>, //                                                  (m, n)
    pub b: DVector<f64>, //                                                  (m)
    pub support: Vec<Support>,
    /// Which row and side of the problem each inequality is (the tighter one of a joint box).
    pub sides: Vec<(usize, Side)>,
}

impl OneSided {
    /// `widen[i]` loosens inequality `i` (the slack of a relaxed solve), when given.
    pub fn new(problem: &Problem, base: Option<&DVector<f64>>, basis: Option<&DMatrix<f64>>, widen: &[f64]) -> Self {
        let sides = sides(problem);
        let n = basis.map_or(problem.dof(), |nb| nb.ncols());
        let mut a = DMatrix::zeros(sides.len(), n);
        let mut b = DVector::zeros(sides.len());
        let mut support = Vec::with_capacity(sides.len());
        for (s, &(i, side)) in sides.iter().enumerate() {
            let row = problem.a(i); //                                        (k)
            let sign = if side == Side::Upper { 1.0 } else { -1.0 };
            let bound = if side == Side::Upper { problem.rows()[i].hi } else { problem.rows()[i].lo };
            let at_base = base.map_or(0.0, |q| row.dot(q));
            b[s] = sign * (bound - at_base) + widen.get(s).copied().unwrap_or(0.0);
            match basis {
                Some(nb) => {
                    a.row_mut(s).copy_from(&(row.transpose() * nb * sign)); //  (1, n)
                    support.push(Support::All);
                }
                None => {
                    for (c, x) in row.iter().enumerate() {
                        a[(s, c)] = sign * x;
                    }
                    support.push(problem.rows()[i].support);
                }
            }
        }
        OneSided { a, b, support, sides }
    }

    pub fn len(&self) -> usize {
        self.sides.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sides.is_empty()
    }

    /// Does inequality `r` involve `x_c` (the pattern the solver keeps)?
    pub fn keeps(&self, r: usize, c: usize) -> bool {
        match self.support[r] {
            Support::All => true,
            Support::Joint(j) => j == c,
        }
    }
}

/// The one-sided rows: per joint the tighter upper and lower side of its rows (in joint
/// order), then both finite sides of every other row (in row order).
fn sides(problem: &Problem) -> Vec<(usize, Side)> {
    let k = problem.dof();
    let (mut upper, mut lower): (Vec<Option<usize>>, Vec<Option<usize>>) = (vec![None; k], vec![None; k]);
    let mut dense = vec![];
    let rows = problem.rows();
    for (i, r) in rows.iter().enumerate() {
        match r.support {
            Support::Joint(j) => {
                if r.hi.is_finite() && upper[j].is_none_or(|u| r.hi < rows[u].hi) {
                    upper[j] = Some(i);
                }
                if r.lo.is_finite() && lower[j].is_none_or(|l| r.lo > rows[l].lo) {
                    lower[j] = Some(i);
                }
            }
            Support::All => {
                if r.hi.is_finite() {
                    dense.push((i, Side::Upper));
                }
                if r.lo.is_finite() {
                    dense.push((i, Side::Lower));
                }
            }
        }
    }
    let boxes = (0..k).flat_map(|j| [upper[j].map(|i| (i, Side::Upper)), lower[j].map(|i| (i, Side::Lower))]);
    boxes.flatten().chain(dense).collect()
}
