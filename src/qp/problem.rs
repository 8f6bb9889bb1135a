//! The hard limits of one period, linearised into named rows `lo ≤ a·qd ≤ hi`.
//!
//! Every limit `g(q) ≥ 0` holds after the period when `g + Δt·∇g·qd ≥ 0`; dividing by `Δt`
//! keeps every row in joint-velocity units, so a tolerance means the same on every row.

use nalgebra::{DMatrix, DVector, DVectorView};
use std::fmt;
use std::sync::Arc;

/// What a row limits; the report's words for it come from [`Bound`]'s `Display`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RowName {
    /// Joint position `q_j` (0-based) within `[q_min, q_max]` after the period.
    Joint(usize),
    /// Joint velocity `|qd_j| ≤ v_max`.
    Speed(usize),
    /// Clearance to an object: `d + Δt·∇d·qd ≥ margin`.
    Clearance(Arc<str>),
    /// Target dot (0-based) inside the image, horizontally and vertically.
    DotX(usize),
    DotY(usize),
    /// Any other row (tests, generic robots).
    Other(Arc<str>),
}

/// Which side of a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Lower,
    Upper,
}

/// One side of one row, as the report names it (`q3 ≤ q_max`, `dot 2 inside the left edge`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bound {
    pub row: RowName,
    pub side: Side,
}

impl fmt::Display for Bound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let up = self.side == Side::Upper;
        match &self.row {
            RowName::Joint(j) => write!(f, "q{} {}", j + 1, if up { "≤ q_max" } else { "≥ q_min" }),
            RowName::Speed(j) => write!(f, "qd{} {}", j + 1, if up { "≤ v_max" } else { "≥ −v_max" }),
            RowName::Clearance(o) => write!(f, "clearance to `{o}` {}", if up { "≤ max" } else { "≥ margin" }),
            RowName::DotX(i) => write!(f, "dot {} inside the {} edge", i + 1, if up { "right" } else { "left" }),
            RowName::DotY(i) => write!(f, "dot {} inside the {} edge", i + 1, if up { "bottom" } else { "top" }),
            RowName::Other(n) => write!(f, "{n} {}", if up { "≤ max" } else { "≥ min" }),
        }
    }
}

/// Which joint velocities a row involves: the solver keeps this pattern (structural zeros
/// included) so that it can be updated in place from one period to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// Only joint `j` (the joint position and velocity rows).
    Joint(usize),
    /// Every joint.
    All,
}

/// A row `lo ≤ a·qd ≤ hi`; an infinite side is no limit.
#[derive(Clone, Debug)]
pub struct Row {
    pub name: RowName,
    pub support: Support,
    pub lo: f64,
    pub hi: f64,
}

/// The image window in normalised coordinates, `x ∈ [x_min, x_max]`, `y ∈ [y_min, y_max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

/// The rows of one period over `k` joint velocities, built apart from any solver.
#[derive(Clone, Debug)]
pub struct Problem {
    k: usize,
    rows: Vec<Row>,
    /// Coefficients, one row of `k` after another.                         (m · k)
    coef: Vec<f64>,
}

impl Problem {
    pub fn new(k: usize) -> Problem {
        Problem { k, rows: vec![], coef: vec![] }
    }

    /// Empties the rows, keeping the allocations (one problem rebuilt every period).
    pub fn clear(&mut self) {
        self.rows.clear();
        self.coef.clear();
    }

    pub fn dof(&self) -> usize {
        self.k
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// The coefficients `a` of row `i`.                                     (k)
    pub fn a(&self, i: usize) -> DVectorView<'_, f64> {
        DVectorView::from_slice(&self.coef[i * self.k..(i + 1) * self.k], self.k)
    }

    /// Every row's coefficients as a matrix.                                (m, k)
    pub fn matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.rows.len(), self.k, &self.coef)
    }

    /// Adds `lo ≤ a·qd ≤ hi`. `a` has `k` entries.
    pub fn push(&mut self, name: RowName, a: &[f64], lo: f64, hi: f64) {
        debug_assert_eq!(a.len(), self.k);
        self.rows.push(Row { name, support: Support::All, lo, hi });
        self.coef.extend_from_slice(a);
    }

    /// Adds `lo ≤ qd_j ≤ hi`.
    fn push_joint(&mut self, name: RowName, j: usize, lo: f64, hi: f64) {
        self.rows.push(Row { name, support: Support::Joint(j), lo, hi });
        let start = self.coef.len();
        self.coef.resize(start + self.k, 0.0);
        self.coef[start + j] = 1.0;
    }

    /// `q_min ≤ q + Δt·qd ≤ q_max`, i.e. `(q_min − q)/Δt ≤ qd ≤ (q_max − q)/Δt`, per joint;
    /// a joint with no finite limit has no row.
    pub fn joint_positions(&mut self, q: &[f64], q_min: &[f64], q_max: &[f64], dt: f64) {
        for j in 0..self.k.min(q.len()) {
            let (lo, hi) = ((q_min[j] - q[j]) / dt, (q_max[j] - q[j]) / dt);
            if lo != f64::NEG_INFINITY || hi != f64::INFINITY {
                self.push_joint(RowName::Joint(j), j, lo, hi);
            }
        }
    }

    /// `−v_max ≤ qd ≤ v_max`, per joint with a finite limit.
    pub fn joint_velocities(&mut self, v_max: &[f64]) {
        for (j, v) in v_max.iter().enumerate().take(self.k) {
            if v.is_finite() {
                self.push_joint(RowName::Speed(j), j, -v, *v);
            }
        }
    }

    /// `d + Δt·∇d·qd ≥ margin`, i.e. `∇d·qd ≥ (margin − d)/Δt`.            grad: (k)
    pub fn clearance(&mut self, object: Arc<str>, d: f64, grad: &[f64], margin: f64, dt: f64) {
        self.push(RowName::Clearance(object), grad, (margin - d) / dt, f64::INFINITY);
    }

    /// A dot at `p` (normalised) stays inside `w` after the period: `x + Δt·(L·J)_x·qd` and
    /// `y + Δt·(L·J)_y·qd` within the window. `lj` is the dot's two rows of `L·J`.  lj: (2, k)
    pub fn dot(&mut self, i: usize, p: [f64; 2], lj: &DMatrix<f64>, w: Window, dt: f64) {
        for (axis, (name, range)) in [(RowName::DotX(i), w.x), (RowName::DotY(i), w.y)].into_iter().enumerate() {
            let a: Vec<f64> = (0..self.k).map(|c| lj[(axis, c)]).collect();
            self.push(name, &a, (range[0] - p[axis]) / dt, (range[1] - p[axis]) / dt);
        }
    }

    /// Puts each joint velocity inside its per-joint rows (position and speed), where they
    /// can hold together: an interior-point solution on a joint's bound may be past it by
    /// the solver's tolerance, and a joint-position row is exact (the limit is linear in
    /// `q`), so that much would cross the limit. Moves `qd` by at most that tolerance.
    pub fn clamp_boxes(&self, qd: &mut DVector<f64>) {
        for r in &self.rows {
            if let Support::Joint(j) = r.support {
                if r.lo <= r.hi {
                    qd[j] = qd[j].clamp(r.lo, r.hi);
                }
            }
        }
    }

    /// The first row with a non-finite coefficient or a NaN bound, if any.
    pub fn non_finite(&self) -> Option<&Row> {
        self.rows.iter().enumerate().find_map(|(i, r)| {
            let bad = r.lo.is_nan() || r.hi.is_nan() || self.a(i).iter().any(|c| !c.is_finite());
            bad.then_some(r)
        })
    }

    /// How far `qd` is past each side of each row (0 when inside): `(row, side, excess)`.
    pub fn excess<'a>(&'a self, qd: &'a DVector<f64>) -> impl Iterator<Item = (usize, Side, f64)> + 'a {
        self.rows.iter().enumerate().flat_map(move |(i, r)| {
            let v = self.a(i).dot(qd);
            [(i, Side::Lower, r.lo - v), (i, Side::Upper, v - r.hi)].into_iter().filter(|(_, _, e)| *e > 0.0)
        })
    }

    /// Does `qd` meet every row to within `tol`?
    pub fn holds(&self, qd: &DVector<f64>, tol: f64) -> bool {
        self.rows.iter().enumerate().all(|(i, r)| {
            let v = self.a(i).dot(qd);
            v >= r.lo - tol && v <= r.hi + tol
        })
    }

    /// The sides of every row within `tol` of `qd` (the active limits at a solution).
    pub fn at_bounds(&self, qd: &DVector<f64>, tol: f64) -> Vec<Bound> {
        let mut out = vec![];
        for (i, r) in self.rows.iter().enumerate() {
            let v = self.a(i).dot(qd);
            for (side, gap) in [(Side::Lower, v - r.lo), (Side::Upper, r.hi - v)] {
                if gap <= tol {
                    out.push(Bound { row: r.name.clone(), side });
                }
            }
        }
        out
    }

    pub fn bound(&self, i: usize, side: Side) -> Bound {
        Bound { row: self.rows[i].name.clone(), side }
    }
}
