//! The runtime plan: plain numbers and indices, no AST, every element with its span.

pub use crate::check::typed::{ConstraintKind, ExpectPred, FrameGoal, Measure, Shape, ShapePlan, Strategy, TaskKind};
use crate::source::Span;
pub use crate::vocab::{
    AfterLookahead, C1Form, CmpOp, Criterion, Detector, DuringLookahead, HoldRule, PredictedScene, Predictor,
    PushbackCheck, PushbackOrder, QpMode, Resolution, Saturation, StopRule,
};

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
    /// The last net (`fallback { … }`): the ladder of methods after layers 2–4 stall.
    pub fallback: Option<FallbackPlan>,
    pub run: RunPlan,
    pub scenario: Vec<TimedAction>,
    pub expects: Vec<ExpectPlan>,
    pub variant: Option<String>,
    /// What `taskseq sweep` varies, if the script (or `--vary`) says.
    pub sweep: Option<super::sweep::SweepPlan>,
    pub span: Span,
}

/// `fallback { after, then, progress }`: shares of the run's budget and the fall of the
/// stack's error that counts as progress (README, "When the layers stall").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallbackPlan {
    /// Share of the budget without progress before the first step of the ladder.
    pub after: f64,
    /// Share of the budget without progress before each next step.
    pub then: f64,
    /// Progress: the stack's error falls this share below its best so far.
    pub progress: f64,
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
    /// A serial chain read from a URDF; the camera, when there is one, on one of its links.
    Urdf {
        chain: std::sync::Arc<crate::robot::Chain>,
        camera: Option<Mount>,
    },
    Gantry {
        coupling: f64,
        wrist_offset: f64,
        /// eMc: translation (m) and x-y-z rotation angles (rad).
        emc_t: [f64; 3],
        emc_r: [f64; 3],
    },
}

/// Where the camera sits on a URDF robot: a link of the chain (an index into its links) and
/// the camera frame in the link's frame (translation, then x-y-z rotation angles).
#[derive(Clone, Debug)]
pub struct Mount {
    pub link: usize,
    pub pose: [f64; 6],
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

#[derive(Clone, Debug)]
pub struct ConstraintPlan {
    pub name: String,
    pub kind: ConstraintKind,
    pub weight: f64,
    pub threshold: f64,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct ObjectPlan {
    pub name: String,
    pub shape: ShapePlan,
    pub center: [f64; 3],
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct RemovePlan {
    pub horizon: f64,
    /// C1′ as printed (26), or the cosine between J⁺e and f (`c1: cosine`).
    pub c1: C1Form,
    pub criterion: Criterion,
    /// Safe first: a command that would break the ground truth within one period is
    /// replaced by holding still (`hold: still`, the default; a rule of ours).
    pub hold: bool,
    /// While a look-ahead runs, a violation predicted of another constraint stops the
    /// look-ahead first (`stop_lookahead`, a rule of ours) or removes a subtask (the paper).
    pub during_lookahead: DuringLookahead,
    /// While an object moves, (24) predicts with the worse of the scene now and the scene
    /// at the end of the horizon (`scene: ahead`, a rule of ours), not only now.
    pub scene_ahead: bool,
}

#[derive(Clone, Debug)]
pub struct PushbackPlan {
    pub samples: usize,
    /// The segment's costs by the linearised constraint (32), or by the full model.
    pub predict: Predictor,
    /// Iterations a removed task stays out before a push-back is tried (0: none).
    pub delay: usize,
    /// A subtask goes back only while its segment stays under `(1 − h)·V_max`: the band
    /// between that and the removal threshold keeps removal and push-back from alternating.
    pub hysteresis: f64,
    /// The segment (32) alone, or also layer 2's prediction with the subtask back (a rule
    /// of ours: without it a subtask can go back and be removed again at once).
    pub check: PushbackCheck,
    /// Last out, first in over every removal (the paper) or per constraint (ours).
    pub order: PushbackOrder,
}

#[derive(Clone, Debug)]
pub struct LookaheadPlan {
    /// What starts a look-ahead (`when: [local_minimum, deadlock]`).
    pub when: Vec<Detector>,
    pub strategy: Strategy,
    /// Stop only once layer 3 would put the watched subtask back (`stop: safe`), or on the
    /// decrease of its error alone (`stop: decreasing`, (35) as printed).
    pub stop: StopRule,
    /// A stop by (35) puts the watched subtask back at once (`pushback`, the paper, the
    /// default), or leaves it to layer 3 (`wait`).
    pub then: AfterLookahead,
    pub window: usize,
    pub settle: usize,
    pub cycles: usize,
    pub epsilon: f64,
    pub min_duration: usize,
}

#[derive(Clone, Copy, Debug)]
pub struct SolverPlan {
    pub rel_tol: f64,
    pub abs_tol: f64,
    /// Damped least squares near singularities, relative to each task's size (0: off).
    pub damping: f64,
    /// A command over a joint's speed limit: the least damping that brings it within the
    /// limits (`damp`, a rule of ours), or the command scaled down (`scale`, as printed).
    pub saturation: Saturation,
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
