//! What a built-in means, as data: the typed task, constraint, shape, strategy, outcome
//! and measure that each row of the built-in table lowers its bound arguments to
//! (`check::lower`). The plan carries these; names are indices into the plan's lists.

use crate::vocab::{CmpOp, EventKind, Failure};

#[derive(Clone, Debug, PartialEq)]
pub enum TaskKind {
    /// e = A q − b (A row-major, `rows × dof`).
    Linear {
        a: Vec<Vec<f64>>,
        b: Vec<f64>,
    },
    /// e = q_j − target (j 0-based).
    Joint {
        j: usize,
        target: f64,
    },
    /// e = q − q*.
    Posture {
        q: Vec<f64>,
    },
    Centroid,
    Area,
    Orientation,
    Moments3,
    /// One image point (0-based dot index).
    Point(usize),
    Pose,
    /// The camera's distance to an object's centre: e = ‖c − o‖ − target (metres).
    Distance {
        object: usize,
        target: f64,
    },
    /// A frame task on link `link` of a URDF chain (an index into its links).
    Frame {
        link: usize,
        goal: FrameGoal,
    },
}

/// What a frame task regulates, in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameGoal {
    /// The link's origin to a point (m).
    Position([f64; 3]),
    /// The link's orientation to x-y-z angles (rad).
    Orientation([f64; 3]),
    /// Both: a point, then x-y-z angles.
    Pose([f64; 3], [f64; 3]),
    /// The link's z axis towards a point.
    LookAt([f64; 3]),
}

impl TaskKind {
    pub fn is_visual(&self) -> bool {
        !matches!(
            self,
            TaskKind::Linear { .. } | TaskKind::Joint { .. } | TaskKind::Posture { .. } | TaskKind::Frame { .. }
        )
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintKind {
    JointLimits {
        rho: f64,
    },
    Occlusion {
        object: usize,
        beta: f64,
    },
    Obstacle {
        object: usize,
        n_bar: f64,
        k1: f64,
        k2: f64,
        /// The link of a URDF chain kept away (its collision shapes); `None`: the camera.
        link: Option<usize>,
    },
    /// Every dot's pixel coordinates kept `margin` px inside the image (beyond the paper).
    FieldOfView {
        margin: f64,
    },
}

/// An object's shape and where its centre is (base frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub shape: ShapePlan,
    pub center: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub enum ShapePlan {
    Ball {
        radius: f64,
    },
    Cuboid {
        half: [f64; 3],
    },
    /// Segment ends relative to `center` (their midpoint), and the radius.
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Strategy {
    OppositeJointLimit { gain: Option<f64> },
    IntermediateJoints { q: Vec<f64>, gain: Option<f64> },
    IntermediateCamera { pose: [f64; 6], gain: Option<f64> },
    Path { waypoints: Vec<Vec<f64>>, gain: Option<f64> },
    Random { seed: u64, amplitude: f64, duration: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExpectPred {
    Converged,
    BudgetExhausted,
    Failed(Option<Failure>),
    AllInStack,
    /// Events of a kind (for one task, by one constraint, before the first event of another
    /// kind: `remove(eR, before: lookahead_start)`), at least one or `count` of them.
    Event {
        kind: EventKind,
        task: Option<usize>,
        by: Option<usize>,
        before: Option<EventKind>,
        count: Option<(CmpOp, f64)>,
    },
    Never(usize),
    FinalStack(Vec<usize>),
    Measure {
        measure: Measure,
        op: CmpOp,
        value: f64,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Measure {
    Error(usize),
    MaxError(usize),
    Travel(usize),
    FinalJoint(usize),
    MaxCost(usize),
    Iterations,
    Events(EventKind),
}
