//! The one file that talks to Clarabel: dense `nalgebra` data in, a solution out.
//!
//! `min ½ xᵀPx + qᵀx  s.t.  A x ≤ b` (Clarabel's `A x + s = b, s ∈ ℝ₊ᵐ`). A [`Solver`] is
//! built once per problem shape (sizes and sparsity pattern) and then updated in place:
//! presolve is off and structural zeros are kept, which is what allows the updates.

use super::Settings;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DataUpdateError, DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// Which entries of `P` (upper triangle) the solver keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PFill {
    Diagonal,
    Dense,
}

/// One QP in dense form, with the pattern the solver keeps.
pub struct Qp<'a> {
    pub p: &'a DMatrix<f64>, //                                              (n, n)
    pub p_fill: PFill,
    pub q: &'a DVector<f64>, //                                              (n)
    pub a: &'a DMatrix<f64>, //                                              (m, n)
    /// Which entries `(row, column)` of `A` the solver keeps (zero or not).
    pub keep: &'a dyn Fn(usize, usize) -> bool,
    pub b: &'a DVector<f64>, //                                              (m)
}

/// How the solve ended, in our words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Solved,
    /// Solved to Clarabel's reduced tolerances.
    AlmostSolved,
    /// No `x` meets every row; `z` is a certificate (`Aᵀz = 0`, `bᵀz < 0`, `z ≥ 0`).
    Infeasible,
    MaxIterations,
    /// Numerical trouble, no progress, or unbounded.
    Failed,
}

impl Status {
    /// The status as the trace and the events write it.
    pub fn word(self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::AlmostSolved => "almost_solved",
            Status::Infeasible => "infeasible",
            Status::MaxIterations => "max_iterations",
            Status::Failed => "failed",
        }
    }
}

pub struct Solved {
    pub status: Status,
    pub x: DVector<f64>, //                                                  (n)
    /// Multipliers of the rows (the infeasibility certificate when infeasible).  (m)
    pub z: DVector<f64>,
    pub iterations: u32,
}

/// The sizes and pattern a built solver was made for.
#[derive(Clone, PartialEq)]
struct Shape {
    p_fill: PFill,
    /// The kept entries of `A`.                                            (m, n)
    keep: DMatrix<bool>,
}

impl Shape {
    fn of(qp: &Qp) -> Shape {
        Shape { p_fill: qp.p_fill, keep: DMatrix::from_fn(qp.b.len(), qp.q.len(), |r, c| (qp.keep)(r, c)) }
    }

    fn fits(&self, qp: &Qp) -> bool {
        let keep = &self.keep;
        self.p_fill == qp.p_fill
            && keep.shape() == (qp.b.len(), qp.q.len())
            && (0..keep.ncols()).all(|c| (0..keep.nrows()).all(|r| keep[(r, c)] == (qp.keep)(r, c)))
    }
}

struct Built {
    shape: Shape,
    solver: DefaultSolver<f64>,
    /// The patterns (values unused) and the value buffers refilled at each update.
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    p_val: Vec<f64>,
    a_val: Vec<f64>,
    q_val: Vec<f64>,
    b_val: Vec<f64>,
}

/// A Clarabel solver kept across periods: rebuilt only when the shape changes.
pub struct Solver {
    settings: Settings,
    built: Option<Built>,
    /// How many times the solver was built (the tests check it is once per shape).
    pub builds: usize,
}

impl Solver {
    pub fn new(settings: Settings) -> Solver {
        Solver { settings, built: None, builds: 0 }
    }

    /// Solves `qp`, updating the solver built for its shape (building it the first time).
    pub fn solve(&mut self, qp: &Qp) -> Solved {
        let same = self.built.as_ref().is_some_and(|b| b.shape.fits(qp));
        if same {
            if let Some(b) = self.built.as_mut() {
                if update(b, qp).is_ok() {
                    b.solver.solve();
                    return solved(&b.solver);
                }
            }
        }
        match build(qp, &self.settings) {
            Some(mut b) => {
                self.builds += 1;
                b.solver.solve();
                let out = solved(&b.solver);
                self.built = Some(b);
                out
            }
            None => failed(qp),
        }
    }
}

/// Builds a fresh Clarabel solver for `qp` and solves it (what [`Solver`] avoids redoing).
pub fn solve_from_scratch(qp: &Qp, settings: &Settings) -> Solved {
    match build(qp, settings) {
        Some(mut b) => {
            b.solver.solve();
            solved(&b.solver)
        }
        None => failed(qp),
    }
}

fn failed(qp: &Qp) -> Solved {
    Solved { status: Status::Failed, x: DVector::zeros(qp.q.len()), z: DVector::zeros(qp.b.len()), iterations: 0 }
}

fn clarabel_settings(s: &Settings) -> Option<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(s.max_iter)
        .tol_feas(s.tol_feas)
        .tol_gap_abs(s.tol_gap)
        .tol_gap_rel(s.tol_gap)
        // Iterative refinement of each KKT solve costs 40 % of a gantry solve and changes
        // nothing at the default tolerances (tests/qp.rs checks 1e-7 without it); only the
        // thousandfold tighter relaxed solve needs it.
        .iterative_refinement_enable(s.tol_feas < 1e-10)
        .build()
        .ok()
}

/// The CSC pattern of `P`'s upper triangle and of `A`, values in column order.
fn pattern(qp: &Qp) -> (CscMatrix<f64>, CscMatrix<f64>) {
    let n = qp.q.len();
    let (mut colptr, mut rowval) = (vec![0], vec![]);
    for c in 0..n {
        match qp.p_fill {
            PFill::Diagonal => rowval.push(c),
            PFill::Dense => rowval.extend(0..=c),
        }
        colptr.push(rowval.len());
    }
    let p_val = vec![0.0; rowval.len()];
    let p = CscMatrix::new(n, n, colptr, rowval, p_val);
    let (mut colptr, mut rowval) = (vec![0], vec![]);
    for c in 0..n {
        rowval.extend((0..qp.b.len()).filter(|&r| (qp.keep)(r, c)));
        colptr.push(rowval.len());
    }
    let a_val = vec![0.0; rowval.len()];
    let a = CscMatrix::new(qp.b.len(), n, colptr, rowval, a_val);
    (p, a)
}

/// Copies the dense values at the pattern's entries.
fn fill(m: &CscMatrix<f64>, dense: &DMatrix<f64>, out: &mut Vec<f64>) {
    out.clear();
    for c in 0..m.n {
        out.extend(m.rowval[m.colptr[c]..m.colptr[c + 1]].iter().map(|&r| dense[(r, c)]));
    }
}

fn build(qp: &Qp, settings: &Settings) -> Option<Built> {
    let (mut p, mut a) = pattern(qp);
    let (mut p_val, mut a_val) = (vec![], vec![]);
    fill(&p, qp.p, &mut p_val);
    fill(&a, qp.a, &mut a_val);
    p.nzval.copy_from_slice(&p_val);
    a.nzval.copy_from_slice(&a_val);
    let cones = [SupportedConeT::NonnegativeConeT(qp.b.len())];
    let solver =
        DefaultSolver::new(&p, qp.q.as_slice(), &a, qp.b.as_slice(), &cones, clarabel_settings(settings)?).ok()?;
    let shape = Shape::of(qp);
    Some(Built { shape, solver, p, a, p_val, a_val, q_val: vec![], b_val: vec![] })
}

/// Overwrites `P`, `q`, `A`, `b` in place (same pattern, no allocation).
fn update(b: &mut Built, qp: &Qp) -> Result<(), DataUpdateError> {
    fill(&b.p, qp.p, &mut b.p_val);
    fill(&b.a, qp.a, &mut b.a_val);
    b.solver.update_P(&b.p_val)?;
    b.solver.update_A(&b.a_val)?;
    b.q_val.clear();
    b.q_val.extend_from_slice(qp.q.as_slice());
    b.b_val.clear();
    b.b_val.extend_from_slice(qp.b.as_slice());
    b.solver.update_q(&b.q_val)?;
    b.solver.update_b(&b.b_val)?;
    Ok(())
}

fn solved(s: &DefaultSolver<f64>) -> Solved {
    let sol = &s.solution;
    let status = match sol.status {
        SolverStatus::Solved => Status::Solved,
        SolverStatus::AlmostSolved => Status::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Status::Infeasible,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::MaxIterations,
        _ => Status::Failed,
    };
    Solved {
        status,
        x: DVector::from_column_slice(&sol.x),
        z: DVector::from_column_slice(&sol.z),
        iterations: sol.iterations,
    }
}
