//! The runtime plan: plain numbers and indices, no AST, every element with its span.

pub use crate::check::program::CmpOp;
use crate::source::Span;

/// Everything the runtime needs to run one script (or one variant of it).
#[derive(Clone, Debug)]
pub struct Plan {
    pub robot: RobotPlan,
    pub world: Option<WorldPlan>,
    pub start: Vec<f64>,
    pub tasks: Vec<TaskPlan>,
    pub constraints: Vec<ConstraintPlan>,
    pub objects: Vec<ObjectPlan>,
    /// Initial stack, highest priority first (indices into `tasks`).
    pub stack: Vec<usize>,
    pub protected: Vec<bool>,
    pub transition: Option<f64>,
    pub kappa: Option<f64>,
    pub remove: Option<RemovePlan>,
    pub pushback: Option<PushbackPlan>,
    pub lookahead: Option<LookaheadPlan>,
    pub solver: SolverPlan,
    /// The QP check of the stack's command (`qp_check { … }`, `--qp-check`).
    pub qp_check: QpCheckPlan,
    /// How layer 1 resolves the stack (`resolution { method: … }`, `--resolution`).
    pub resolution: Resolution,
    pub run: RunPlan,
    pub scenario: Vec<TimedAction>,
    pub expects: Vec<ExpectPlan>,
    pub variant: Option<String>,
    /// What `taskseq sweep` varies, if the script (or `--vary`) says.
    pub sweep: Option<super::sweep::SweepPlan>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct RobotPlan {
    pub model: RobotModel,
    pub q_min: Vec<f64>,
    pub q_max: Vec<f64>,
    /// Per-joint velocity limit (rad/s or m/s); `f64::INFINITY` for none.
    pub v_max: Vec<f64>,
    /// Which joints are prismatic (metres) rather than revolute (radians).
    pub prismatic: Vec<bool>,
    pub span: Span,
}

impl RobotPlan {
    pub fn dof(&self) -> usize {
        self.q_min.len()
    }
}

#[derive(Clone, Debug)]
pub enum RobotModel {
    Generic,
    Gantry {
        coupling: f64,
        wrist_offset: f64,
        /// eMc: translation (m) and x-y-z rotation angles (rad).
        emc_t: [f64; 3],
        emc_r: [f64; 3],
    },
}

/// The camera, target and desired view of the gantry world.
#[derive(Clone, Debug)]
pub struct WorldPlan {
    /// (px, py, u0, v0) and the image size in pixels.
    pub intrinsics: [f64; 4],
    pub image: [f64; 2],
    /// Target dots in the base frame.
    pub target: Vec<[f64; 3]>,
    /// Desired camera pose in the target frame: translation and x-y-z angles.
    pub desired: [f64; 6],
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct TaskPlan {
    pub name: String,
    pub kind: TaskKind,
    pub gain: f64,
    pub tol: f64,
    pub rows: usize,
    pub span: Span,
}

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
}

impl TaskKind {
    pub fn is_visual(&self) -> bool {
        !matches!(self, TaskKind::Linear { .. } | TaskKind::Joint { .. } | TaskKind::Posture { .. })
    }
}

#[derive(Clone, Debug)]
pub struct ConstraintPlan {
    pub name: String,
    pub kind: ConstraintKind,
    pub weight: f64,
    pub threshold: f64,
    pub span: Span,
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
    },
    /// Every dot's pixel coordinates kept `margin` px inside the image (beyond the paper).
    FieldOfView {
        margin: f64,
    },
}

#[derive(Clone, Debug)]
pub struct ObjectPlan {
    pub name: String,
    pub shape: ShapePlan,
    pub center: [f64; 3],
    pub span: Span,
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Criterion {
    C1,
    C2,
    Both,
}

#[derive(Clone, Debug)]
pub struct RemovePlan {
    pub horizon: f64,
    /// C1′ as the cosine between J⁺e and f (`c1: cosine`) instead of (26) as printed.
    pub cosine: bool,
    pub criterion: Criterion,
}

#[derive(Clone, Debug)]
pub struct PushbackPlan {
    pub samples: usize,
    pub full_model: bool,
    /// Iterations a removed task stays out before a push-back is tried (0: none).
    pub delay: usize,
    /// A subtask goes back only while its segment stays under `(1 − h)·V_max`: the band
    /// between that and the removal threshold keeps removal and push-back from alternating.
    pub hysteresis: f64,
}

#[derive(Clone, Debug)]
pub struct LookaheadPlan {
    pub local_minimum: bool,
    pub deadlock: bool,
    pub strategy: Strategy,
    /// Stop only once layer 3 would put the watched subtask back (`stop: safe`), or on the
    /// decrease of its error alone (`stop: decreasing`, (35) as printed).
    pub stop_when_safe: bool,
    pub window: usize,
    pub settle: usize,
    pub cycles: usize,
    pub epsilon: f64,
    pub min_duration: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Strategy {
    OppositeJointLimit { gain: Option<f64> },
    IntermediateJoints { q: Vec<f64>, gain: Option<f64> },
    IntermediateCamera { pose: [f64; 6], gain: Option<f64> },
    Path { waypoints: Vec<Vec<f64>>, gain: Option<f64> },
    Random { seed: u64, amplitude: f64, duration: f64 },
}

#[derive(Clone, Copy, Debug)]
pub struct SolverPlan {
    pub rel_tol: f64,
    pub abs_tol: f64,
    /// Damped least squares near singularities, relative to each task's size (0: off).
    pub damping: f64,
}

/// What the QP check does with its verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpMode {
    /// No check (the default).
    Off,
    /// Check and record; the stack's command is applied.
    Monitor,
    /// Check and apply the QP's command `qd_qp`.
    Enforce,
}

/// The `qp_check { mode, tol_feas, tol_gap, max_iter, margin }` block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpCheckPlan {
    pub mode: QpMode,
    pub tol_feas: f64,
    pub tol_gap: f64,
    pub max_iter: u32,
    /// Clearance the camera keeps from every obstacle (metres).
    pub margin: f64,
}

impl Default for QpCheckPlan {
    fn default() -> Self {
        QpCheckPlan { mode: QpMode::Off, tol_feas: 1e-9, tol_gap: 1e-9, max_iter: 50, margin: 0.01 }
    }
}

impl QpMode {
    pub fn name(self) -> &'static str {
        match self {
            QpMode::Off => "off",
            QpMode::Monitor => "monitor",
            QpMode::Enforce => "enforce",
        }
    }
}

impl Resolution {
    /// The script's word (`resolution { method: hqp }`).
    pub fn name(self) -> &'static str {
        match self {
            Resolution::Paper => "paper",
            Resolution::Hqp => "hqp",
            Resolution::HqpLayers => "hqp_layers",
        }
    }
}

/// How layer 1 resolves the stack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resolution {
    /// The paper's law (6), (7) with removal, push-back and look-ahead.
    #[default]
    Paper,
    /// A hierarchy of QPs, the hard limits above every task (`qp::HqpSolver`), in place of
    /// the law and of layers 2–4 (removal, push-back and look-ahead are off).
    Hqp,
    /// The hierarchy of QPs in place of the law, layers 2–4 kept as the script sets them.
    HqpLayers,
}

#[derive(Clone, Copy, Debug)]
pub struct RunPlan {
    pub dt: f64,
    pub max_steps: usize,
    pub seed: u64,
    /// Iterations every error must stay under tolerance to count as converged.
    pub settle: usize,
}

#[derive(Clone, Debug)]
pub struct TimedAction {
    pub time: f64,
    pub action: ActionPlan,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ActionPlan {
    Push(usize),
    Remove(usize),
    Swap(usize, usize),
    SetTask { task: usize, field: TaskField, value: f64 },
    SetConstraint { constraint: usize, field: ConstraintField, value: f64 },
    Move { object: usize, to: [f64; 3], over: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskField {
    Gain,
    Tol,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintField {
    Weight,
    Threshold,
}

#[derive(Clone, Debug)]
pub struct ExpectPlan {
    pub negated: bool,
    pub pred: ExpectPred,
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExpectPred {
    Converged,
    BudgetExhausted,
    Failed(Option<String>),
    AllInStack,
    Event { kind: String, task: Option<usize>, by: Option<usize>, count: Option<(CmpOp, f64)> },
    Never(usize),
    FinalStack(Vec<usize>),
    Measure { measure: Measure, op: CmpOp, value: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Measure {
    Error(usize),
    MaxError(usize),
    Travel(usize),
    FinalJoint(usize),
    MaxCost(usize),
    Iterations,
    Events(String),
}
