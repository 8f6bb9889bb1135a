//! The slot of the QP check between layer 2 and the integration (control-law.md, "The
//! order of one iteration", step 5). A pass-through until the Clarabel check lands: the
//! command leaves it as it came.

use super::snapshot::View;
use nalgebra::DVector;

/// What the check did to the command.
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    /// The command to apply.                                                   (k)
    pub qd: DVector<f64>,
}

/// Checks the stack's command `qd` against the hard limits of the next period.
pub fn check(_view: &View, qd: DVector<f64>) -> Checked {
    Checked { qd }
}
