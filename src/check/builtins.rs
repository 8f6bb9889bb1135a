//! The one table of built-ins: features, constraints, shapes, strategies, settings, expectations.
//!
//! The checker validates every call and block against this table; later stages give each
//! entry its behaviour. Names, parameters, units and row counts live here and nowhere else.

use super::lower::{Lower, Read};
use super::typed::{ConstraintKind, ExpectPred, FrameGoal, Measure, Shape, ShapePlan, Strategy, TaskKind};
use super::value::Dim;

/// What a parameter accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ty {
    /// A number of the given dimension (a bare number is read in SI units).
    Quantity(Dim),
    /// A positive integer.
    Count,
    /// A 1-based index (of a dot).
    Index,
    /// A 1-based joint number, at most the robot's DOF.
    Joint,
    /// One of these words.
    Word(&'static [&'static str]),
    /// A list of these words.
    Words(&'static [&'static str]),
    /// A vector of three lengths.
    Point3,
    /// Three angles (x-y-z).
    Angles3,
    /// A vector of numbers, any length (dimensionless or any unit).
    Numbers,
    /// A list of rows of numbers (a matrix).
    Matrix,
    /// One value per joint, in the joint's unit (m for prismatic, rad for revolute).
    Joints,
    /// A list of joint vectors.
    JointPath,
    /// One joint value; the unit depends on the joint named by the `j` argument.
    JointValue,
    /// A string in quotes: a file name, a link's name.
    Text,
    /// A task, a constraint, an object declared in the script.
    Task,
    Constraint,
    Object,
    /// A call to a built-in of this category.
    Call(Category),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    Feature,
    Constraint,
    Shape,
    Target,
    Pose,
    /// A camera pose (the only pose a desired view or an intermediate goal can be).
    Camera,
    Strategy,
    Event,
    Outcome,
    Measure,
}

impl Category {
    pub fn word(self) -> &'static str {
        match self {
            Category::Feature => "feature",
            Category::Constraint => "constraint kind",
            Category::Shape => "object shape",
            Category::Target => "target",
            Category::Pose => "pose",
            Category::Camera => "camera pose",
            Category::Strategy => "look-ahead strategy",
            Category::Event => "event kind",
            Category::Outcome => "expectation",
            Category::Measure => "measure",
        }
    }
}

/// A default value, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dflt {
    Required,
    Num(f64),
    Word(&'static str),
    /// Absent unless given (an optional filter, an optional alternative).
    Optional,
    /// The value of another setting, `(section, field)`: compile reads it from there.
    Inherit(Section, &'static str),
}

#[derive(Clone, Copy, Debug)]
pub struct Param {
    pub name: &'static str,
    pub ty: Ty,
    pub default: Dflt,
    /// Lower bound (inclusive unless `strict`), upper bound (inclusive).
    pub range: Option<(f64, f64, bool)>,
    /// Given by name only (`before: lookahead_start`), never by position.
    pub named_only: bool,
}

const fn p(name: &'static str, ty: Ty, default: Dflt) -> Param {
    Param { name, ty, default, range: None, named_only: false }
}

const fn pr(name: &'static str, ty: Ty, default: Dflt, lo: f64, hi: f64, strict: bool) -> Param {
    Param { name, ty, default, range: Some((lo, hi, strict)), named_only: false }
}

/// Which robots a built-in works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Robots {
    Any,
    /// Needs the camera and scene of the gantry world.
    Vision,
    /// Needs a chain read from a URDF (its links).
    Chain,
}

/// How many rows a task of this feature has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rows {
    Fixed(usize),
    /// One per robot joint.
    Dof,
    /// As many as the rows of the `A` argument.
    MatrixRows,
    None,
}

#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    pub name: &'static str,
    pub params: &'static [Param],
    pub rows: Rows,
    pub robots: Robots,
    /// Extra positional arguments are collected as the elements of a vector (`joints(...)`).
    pub variadic: bool,
    /// What the call means: the typed node its bound arguments lower to.
    pub lower: Lower,
    /// Exactly one of two arguments must be given (`intermediate`: `joints` or `camera`).
    pub one_of: Option<OneOf>,
    /// What the rest of the program must allow (the robot's joints, the target's dots):
    /// checked once every declaration is bound.
    pub fits: Option<Fits>,
    pub doc: &'static str,
}

/// Two arguments of which exactly one is given, and what they are (`a goal`).
#[derive(Clone, Copy, Debug)]
pub struct OneOf {
    pub args: (&'static str, &'static str),
    pub noun: &'static str,
    pub example: &'static str,
}

/// A declaration's check against the whole program.
pub type Fits = fn(&super::program::Declared, &super::program::Program, &mut crate::diag::Diagnostics);

/// A built-in is one row of the table: two are equal when they are the same row.
impl PartialEq for Builtin {
    fn eq(&self, o: &Builtin) -> bool {
        self.name == o.name && self.category() == o.category()
    }
}

impl Builtin {
    /// The category follows from what the built-in lowers to.
    pub fn category(&self) -> Category {
        match self.lower {
            Lower::Task(_) => Category::Feature,
            Lower::Constraint(_) => Category::Constraint,
            Lower::Shape(_) => Category::Shape,
            Lower::Target(_) => Category::Target,
            Lower::Camera(_) => Category::Camera,
            Lower::Joints => Category::Pose,
            Lower::Strategy(_) => Category::Strategy,
            Lower::Event(_) => Category::Event,
            Lower::Outcome(_) => Category::Outcome,
            Lower::Measure(_) => Category::Measure,
        }
    }
}

const fn b(
    name: &'static str,
    params: &'static [Param],
    rows: Rows,
    robots: Robots,
    lower: Lower,
    doc: &'static str,
) -> Builtin {
    Builtin { name, params, rows, robots, variadic: false, lower, one_of: None, fits: None, doc }
}

/// A feature of the image: `rows` rows, on the gantry's camera.
const fn feature(
    name: &'static str,
    params: &'static [Param],
    rows: usize,
    f: fn(&Read) -> TaskKind,
    doc: &'static str,
) -> Builtin {
    b(name, params, Rows::Fixed(rows), Robots::Vision, Lower::Task(f), doc)
}

/// A frame task: needs a URDF chain, and names one of its links (checked by `fits`).
const fn frame(
    name: &'static str,
    params: &'static [Param],
    rows: usize,
    f: fn(&Read) -> TaskKind,
    doc: &'static str,
) -> Builtin {
    Builtin { fits: Some(super::fits::frame), ..b(name, params, Rows::Fixed(rows), Robots::Chain, Lower::Task(f), doc) }
}

/// An event `expect event …` counts, with its filters.
const fn event(kind: EventKind, name: &'static str, params: &'static [Param], doc: &'static str) -> Builtin {
    b(name, params, Rows::None, Robots::Any, Lower::Event(kind), doc)
}

const fn outcome(
    name: &'static str,
    params: &'static [Param],
    f: fn(&Read) -> ExpectPred,
    doc: &'static str,
) -> Builtin {
    b(name, params, Rows::None, Robots::Any, Lower::Outcome(f), doc)
}

const fn measure(name: &'static str, params: &'static [Param], f: fn(&Read) -> Measure, doc: &'static str) -> Builtin {
    b(name, params, Rows::None, Robots::Any, Lower::Measure(f), doc)
}

use Dflt as D;

const POSINF: f64 = f64::INFINITY;
use super::sizes::{MAX_DOF, MAX_DT, MAX_SEED, MAX_STEPS};
use crate::vocab::{
    AfterLookahead, C1Form, Criterion, Detector, DuringLookahead, EventKind, Failure, HoldRule, PredictedScene,
    Predictor, PushbackCheck, PushbackOrder, QpMode, Resolution, Saturation, StopRule, Word,
};
use crate::vocab::{RobotKind, Section};

const TASK_FILTER: &[Param] = &[p("task", Ty::Task, D::Optional), BEFORE];
/// `before: KIND`: count only the events logged before the first event of that kind.
const BEFORE: Param = Param { named_only: true, ..p("before", Ty::Word(EventKind::WORDS), D::Optional) };
const ONLY_BEFORE: &[Param] = &[BEFORE];
const GAIN: Param = pr("gain", Ty::Quantity(Dim::RATE), D::Optional, 0.0, POSINF, true);

pub static BUILTINS: &[Builtin] = &[
    // ---- features (task kinds) --------------------------------------------------------
    feature("centroid", &[], 2, |_| TaskKind::Centroid, "centre of gravity (xg, yg) of the image points"),
    feature("area", &[], 1, |_| TaskKind::Area, "normalised area an = Z* sqrt(a*/a)"),
    feature("orientation", &[], 1, |_| TaskKind::Orientation, "orientation α = ½ atan2(2μ11, μ20 − μ02)"),
    feature("moments3", &[], 2, |_| TaskKind::Moments3, "third-order invariants (Sx, Sy)"),
    Builtin {
        fits: Some(super::fits::point),
        ..feature(
            "point",
            &[p("k", Ty::Index, D::Required)],
            2,
            |r| TaskKind::Point(r.index("k")),
            "one image point (x, y)",
        )
    },
    feature("pose", &[], 6, |_| TaskKind::Pose, "the 6-D camera pose relative to the desired one"),
    feature(
        "distance",
        &[
            p("object", Ty::Object, D::Required),
            pr("target", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, false),
        ],
        1,
        |r| TaskKind::Distance { object: r.object("object"), target: r.num("target") },
        "the camera's distance to an object's centre: e = ‖c − o‖ − target",
    ),
    b(
        "joint",
        &[p("j", Ty::Joint, D::Required), p("target", Ty::JointValue, D::Required)],
        Rows::Fixed(1),
        Robots::Any,
        Lower::Task(|r| TaskKind::Joint { j: r.index("j"), target: r.num("target") }),
        "one joint to a value: e = q_j − target",
    ),
    b(
        "posture",
        &[p("q", Ty::Joints, D::Required)],
        Rows::Dof,
        Robots::Any,
        Lower::Task(|r| TaskKind::Posture { q: r.nums("q") }),
        "every joint to a posture: e = q − q*",
    ),
    Builtin {
        fits: Some(super::fits::linear),
        ..b(
            "linear",
            &[p("A", Ty::Matrix, D::Required), p("b", Ty::Numbers, D::Required)],
            Rows::MatrixRows,
            Robots::Any,
            Lower::Task(|r| TaskKind::Linear { a: r.rows("A"), b: r.nums("b") }),
            "e = A q − b, J = A",
        )
    },
    // ---- frame tasks on a URDF chain's link (base frame) ----------------------------------
    frame(
        "link_position",
        &[p("link", Ty::Text, D::Required), p("target", Ty::Point3, D::Required)],
        3,
        |r| TaskKind::Frame { link: r.link("link"), goal: FrameGoal::Position(r.xyz("target")) },
        "a link's origin to a point: e = p − p*",
    ),
    frame(
        "link_orientation",
        &[p("link", Ty::Text, D::Required), p("target", Ty::Angles3, D::Required)],
        3,
        |r| TaskKind::Frame { link: r.link("link"), goal: FrameGoal::Orientation(r.xyz("target")) },
        "a link's orientation to x-y-z angles: e = θu of R R*ᵀ",
    ),
    frame(
        "link_pose",
        &[
            p("link", Ty::Text, D::Required),
            p("position", Ty::Point3, D::Required),
            p("angles", Ty::Angles3, D::Required),
        ],
        6,
        |r| TaskKind::Frame { link: r.link("link"), goal: FrameGoal::Pose(r.xyz("position"), r.xyz("angles")) },
        "a link's origin to a point and its orientation to x-y-z angles (6 rows)",
    ),
    frame(
        "look_at",
        &[p("link", Ty::Text, D::Required), p("point", Ty::Point3, D::Required)],
        3,
        |r| TaskKind::Frame { link: r.link("link"), goal: FrameGoal::LookAt(r.xyz("point")) },
        "a link's z axis towards a point: e = z − u (3 rows, rank 2)",
    ),
    // ---- constraints ---------------------------------------------------------------------
    Builtin {
        fits: Some(super::fits::joint_limits),
        ..b(
            "joint_limits",
            &[pr("rho", Ty::Quantity(Dim::NONE), D::Num(0.1), 0.0, 0.5, false)],
            Rows::None,
            Robots::Any,
            Lower::Constraint(|r| ConstraintKind::JointLimits { rho: r.num("rho") }),
            "joint-limit cost (43) with activation band ρ",
        )
    },
    b(
        "occlusion",
        &[p("object", Ty::Object, D::Required), pr("beta", Ty::Quantity(Dim::NONE), D::Num(2000.0), 0.0, POSINF, true)],
        Rows::None,
        Robots::Vision,
        Lower::Constraint(|r| ConstraintKind::Occlusion { object: r.object("object"), beta: r.num("beta") }),
        "occlusion cost (44)–(46): exp(−β d²) in the image",
    ),
    Builtin {
        fits: Some(super::fits::obstacle),
        ..b(
            "obstacle",
            &[
                p("object", Ty::Object, D::Required),
                pr("n_bar", Ty::Quantity(Dim::LENGTH), D::Num(0.1), 0.0, POSINF, true),
                pr("k1", Ty::Quantity(Dim::NONE), D::Num(1.0), 0.0, POSINF, true),
                pr("k2", Ty::Quantity(Dim::NONE), D::Num(0.01), 0.0, POSINF, false),
                p("link", Ty::Text, D::Optional),
            ],
            Rows::None,
            Robots::Vision,
            Lower::Constraint(|r| ConstraintKind::Obstacle {
                object: r.object("object"),
                n_bar: r.num("n_bar"),
                k1: r.num("k1"),
                k2: r.num("k2"),
                link: r.opt_link("link"),
            }),
            "obstacle cost (47)–(48) with a rotational part; of the camera, or of a URDF link (`link:`)",
        )
    },
    b(
        "field_of_view",
        &[pr("margin", Ty::Quantity(Dim::PIXEL), D::Num(40.0), 0.0, POSINF, false)],
        Rows::None,
        Robots::Vision,
        Lower::Constraint(|r| ConstraintKind::FieldOfView { margin: r.num("margin") }),
        "field-of-view cost: (43) on every dot's pixel coordinates, band `margin` px inside the image",
    ),
    // ---- object shapes -----------------------------------------------------------------
    b(
        "ball",
        &[
            pr("radius", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            p("center", Ty::Point3, D::Required),
        ],
        Rows::None,
        Robots::Vision,
        Lower::Shape(|r| Shape { shape: ShapePlan::Ball { radius: r.num("radius") }, center: r.xyz("center") }),
        "a sphere",
    ),
    b(
        "cuboid",
        &[p("half", Ty::Point3, D::Required), p("center", Ty::Point3, D::Required)],
        Rows::None,
        Robots::Vision,
        Lower::Shape(|r| Shape { shape: ShapePlan::Cuboid { half: r.xyz("half") }, center: r.xyz("center") }),
        "an axis-aligned box given its half extents",
    ),
    b(
        "capsule",
        &[
            p("a", Ty::Point3, D::Required),
            p("b", Ty::Point3, D::Required),
            pr("radius", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Vision,
        Lower::Shape(capsule),
        "a segment from a to b, thickened by radius",
    ),
    // ---- targets and poses ----------------------------------------------------------------
    b(
        "rectangle",
        &[
            pr("width", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            pr("height", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            p("center", Ty::Point3, D::Required),
        ],
        Rows::None,
        Robots::Vision,
        Lower::Target(|r| {
            let (w, h) = (r.num("width") / 2.0, r.num("height") / 2.0);
            in_plane(r.xyz("center"), &[[-w, -h], [w, -h], [w, h], [-w, h]])
        }),
        "four dots at the corners of a rectangle in a plane facing the camera",
    ),
    b(
        "dots",
        &[p("points", Ty::Matrix, D::Required), p("center", Ty::Point3, D::Required)],
        Rows::None,
        Robots::Vision,
        Lower::Target(|r| {
            let offsets: Vec<[f64; 2]> = r
                .rows("points")
                .iter()
                .map(|p| [p.first().copied().unwrap_or(0.0), p.get(1).copied().unwrap_or(0.0)])
                .collect();
            in_plane(r.xyz("center"), &offsets)
        }),
        "dots at (x, y) offsets in the target plane",
    ),
    Builtin {
        variadic: true,
        ..b("joints", &[], Rows::None, Robots::Any, Lower::Joints, "a joint configuration, one value per joint")
    },
    b(
        "camera_pose",
        &[
            p("x", Ty::Quantity(Dim::LENGTH), D::Num(0.0)),
            p("y", Ty::Quantity(Dim::LENGTH), D::Num(0.0)),
            p("z", Ty::Quantity(Dim::LENGTH), D::Required),
            p("rx", Ty::Quantity(Dim::ANGLE), D::Num(0.0)),
            p("ry", Ty::Quantity(Dim::ANGLE), D::Num(0.0)),
            p("rz", Ty::Quantity(Dim::ANGLE), D::Num(0.0)),
        ],
        Rows::None,
        Robots::Vision,
        Lower::Camera(|r| ["x", "y", "z", "rx", "ry", "rz"].map(|k| r.num(k))),
        "the camera pose in the target frame (translation, then x-y-z rotations)",
    ),
    // ---- look-ahead strategies -----------------------------------------------------------
    b(
        "opposite_joint_limit",
        &[GAIN],
        Rows::None,
        Robots::Any,
        Lower::Strategy(|r| Strategy::OppositeJointLimit { gain: r.opt("gain") }),
        "servo the blocking joint to its opposite limit (49)",
    ),
    Builtin {
        one_of: Some(OneOf {
            args: ("joints", "camera"),
            noun: "goal",
            example: "write `intermediate(joints: [...])` or `intermediate(camera: camera_pose(...))`",
        }),
        ..b(
            "intermediate",
            &[p("joints", Ty::Joints, D::Optional), p("camera", Ty::Call(Category::Camera), D::Optional), GAIN],
            Rows::None,
            Robots::Any,
            Lower::Strategy(intermediate),
            "servo to a secondary goal (joints or a camera pose)",
        )
    },
    b(
        "path",
        &[p("waypoints", Ty::JointPath, D::Required), GAIN],
        Rows::None,
        Robots::Any,
        Lower::Strategy(|r| Strategy::Path { waypoints: r.rows("waypoints"), gain: r.opt("gain") }),
        "follow joint waypoints in order",
    ),
    b(
        "random",
        &[
            pr("seed", Ty::Count, D::Inherit(Section::Run, "seed"), 0.0, MAX_SEED, false),
            pr("amplitude", Ty::Quantity(Dim::NONE), D::Num(0.2), 0.0, POSINF, true),
            pr("duration", Ty::Quantity(Dim::TIME), D::Num(2.0), 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Any,
        Lower::Strategy(|r| Strategy::Random {
            seed: r.opt("seed").map_or_else(|| r.run_seed(), |s| s as u64),
            amplitude: r.num("amplitude"),
            duration: r.num("duration"),
        }),
        "an open-loop random joint displacement (seeded; the seed defaults to the run's)",
    ),
    // ---- events, outcomes and measures for `expect` ---------------------------------------
    event(
        EventKind::Remove,
        "remove",
        &[p("task", Ty::Task, D::Optional), p("by", Ty::Constraint, D::Optional), BEFORE],
        "a subtask left the stack: removed by layer 2 (`by`: the constraint), or by the scenario or a user",
    ),
    event(EventKind::Pushback, "pushback", TASK_FILTER, "layer 3 put a subtask back"),
    event(EventKind::LookaheadStart, "lookahead_start", ONLY_BEFORE, "layer 4 started a look-ahead"),
    event(EventKind::LookaheadStop, "lookahead_stop", ONLY_BEFORE, "layer 4 stopped a look-ahead"),
    event(EventKind::Push, "push", TASK_FILTER, "the scenario pushed a task"),
    event(EventKind::Swap, "swap", ONLY_BEFORE, "the scenario swapped two tasks"),
    event(EventKind::Set, "set", ONLY_BEFORE, "the scenario set a gain, a tolerance, a weight or a threshold"),
    event(EventKind::Move, "move", ONLY_BEFORE, "the scenario moved an object"),
    event(EventKind::QpCorrect, "qp_correct", ONLY_BEFORE, "the QP check found a command breaking a hard limit"),
    event(
        EventKind::QpInfeasible,
        "qp_infeasible",
        ONLY_BEFORE,
        "the QP check or the HQP found no command meeting every hard limit",
    ),
    event(
        EventKind::QpUnsolved,
        "qp_unsolved",
        TASK_FILTER,
        "the HQP did not solve a level (its task and the solver's status)",
    ),
    event(
        EventKind::Hold,
        "hold",
        ONLY_BEFORE,
        "the command would break the ground truth within a period: the robot held still",
    ),
    event(
        EventKind::Fallback,
        "fallback",
        ONLY_BEFORE,
        "no progress for the `fallback` share of the budget: the next method of the ladder took over",
    ),
    outcome("converged", &[], |_| ExpectPred::Converged, "every subtask in the stack and under its tolerance"),
    outcome("budget_exhausted", &[], |_| ExpectPred::BudgetExhausted, "the iteration budget ran out"),
    outcome(
        "failed",
        &[p("reason", Ty::Word(Failure::WORDS), D::Optional)],
        |r| ExpectPred::Failed(r.opt_choice("reason")),
        "the run failed (optionally: for this reason)",
    ),
    outcome("all_in_stack", &[], |_| ExpectPred::AllInStack, "every declared stack task is in the final stack"),
    measure(
        "error",
        &[p("task", Ty::Task, D::Required)],
        |r| Measure::Error(r.task("task")),
        "the final error norm of a task",
    ),
    measure(
        "max_error",
        &[p("task", Ty::Task, D::Required)],
        |r| Measure::MaxError(r.task("task")),
        "the largest error norm of a task over the run",
    ),
    measure(
        "travel",
        &[p("joint", Ty::Joint, D::Required)],
        |r| Measure::Travel(r.index("joint")),
        "final minus start value of a joint",
    ),
    measure(
        "final_joint",
        &[p("joint", Ty::Joint, D::Required)],
        |r| Measure::FinalJoint(r.index("joint")),
        "the final value of a joint",
    ),
    measure(
        "max_cost",
        &[p("constraint", Ty::Constraint, D::Required)],
        |r| Measure::MaxCost(r.constraint("constraint")),
        "the largest cost V of a constraint over the run",
    ),
    measure("iterations", &[], |_| Measure::Iterations, "the number of iterations run"),
    measure(
        "events",
        &[p("kind", Ty::Word(EventKind::WORDS), D::Required)],
        |r| Measure::Events(r.choice("kind").unwrap_or(EventKind::Remove)),
        "how many events of a kind happened",
    ),
];

/// Dots at `(x, y)` offsets from `center`, in the plane `z = center.z`.
fn in_plane(center: [f64; 3], offsets: &[[f64; 2]]) -> Vec<[f64; 3]> {
    offsets.iter().map(|o| [center[0] + o[0], center[1] + o[1], center[2]]).collect()
}

/// A capsule's centre is its segment's midpoint; its ends are kept relative to it.
fn capsule(r: &Read) -> Shape {
    let (pa, pb) = (r.xyz("a"), r.xyz("b"));
    let c = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0, (pa[2] + pb[2]) / 2.0];
    let rel = |q: [f64; 3]| [q[0] - c[0], q[1] - c[1], q[2] - c[2]];
    Shape { shape: ShapePlan::Capsule { a: rel(pa), b: rel(pb), radius: r.num("radius") }, center: c }
}

/// The checker accepts exactly one of `joints` and `camera`.
fn intermediate(r: &Read) -> Strategy {
    let gain = r.opt("gain");
    match (r.opt_nums("joints"), r.opt_bound("camera")) {
        (Some(q), _) => Strategy::IntermediateJoints { q, gain },
        (None, camera) => {
            Strategy::IntermediateCamera { pose: camera.map(|c| camera_pose(&r.nested(c))).unwrap_or_default(), gain }
        }
    }
}

/// A `Ty::Call(Camera)` argument, lowered by its own row.
pub fn camera_pose(r: &Read) -> [f64; 6] {
    match find(Category::Camera, "camera_pose").map(|b| b.lower) {
        Some(Lower::Camera(f)) => f(r),
        _ => [0.0; 6],
    }
}

/// Whether a bare name is a word of the language: a built-in or one of the choices.
pub fn is_word(name: &str) -> bool {
    words().any(|w| w == name)
}

/// Every word of the language: the built-ins' names and every choice's words.
pub fn words() -> impl Iterator<Item = &'static str> {
    BUILTINS.iter().map(|b| b.name).chain(
        [
            Failure::WORDS,
            Criterion::WORDS,
            C1Form::WORDS,
            Detector::WORDS,
            Predictor::WORDS,
            StopRule::WORDS,
            HoldRule::WORDS,
            AfterLookahead::WORDS,
            Saturation::WORDS,
            PushbackCheck::WORDS,
            PushbackOrder::WORDS,
            DuringLookahead::WORDS,
            PredictedScene::WORDS,
            QpMode::WORDS,
            Resolution::WORDS,
            crate::vocab::Sampling::WORDS,
            crate::vocab::RobotKind::WORDS,
            EventKind::WORDS,
        ]
        .into_iter()
        .flatten()
        .copied(),
    )
}

pub fn find(category: Category, name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.category() == category && b.name == name)
}

pub fn names(category: Category) -> impl Iterator<Item = &'static str> {
    BUILTINS.iter().filter(move |b| b.category() == category).map(|b| b.name)
}

/// One field of a settings block.
#[derive(Clone, Copy, Debug)]
pub struct Setting {
    pub section: Section,
    /// For `robot`: the model the field belongs to.
    pub model: Option<RobotKind>,
    pub param: Param,
}

const fn s(section: Section, param: Param) -> Setting {
    Setting { section, model: None, param }
}

const fn sm(model: RobotKind, param: Param) -> Setting {
    Setting { section: Section::Robot, model: Some(model), param }
}

const L: Ty = Ty::Quantity(Dim::LENGTH);
const N: Ty = Ty::Quantity(Dim::NONE);
const T: Ty = Ty::Quantity(Dim::TIME);
const PX: Ty = Ty::Quantity(Dim::PIXEL);
const RATE: Ty = Ty::Quantity(Dim::RATE);

pub static SETTINGS: &[Setting] = &[
    sm(RobotKind::Gantry, p("coupling", N, D::Required)),
    sm(RobotKind::Gantry, p("wrist_offset", L, D::Required)),
    sm(RobotKind::Gantry, p("q_min", Ty::Joints, D::Required)),
    sm(RobotKind::Gantry, p("q_max", Ty::Joints, D::Required)),
    sm(RobotKind::Gantry, pr("v_max", Ty::Quantity(Dim::SPEED), D::Required, 0.0, POSINF, true)),
    sm(RobotKind::Gantry, pr("w_max", Ty::Quantity(Dim::ANGULAR_SPEED), D::Required, 0.0, POSINF, true)),
    sm(RobotKind::Gantry, p("emc_t", Ty::Point3, D::Required)),
    sm(RobotKind::Gantry, p("emc_r", Ty::Numbers, D::Required)),
    // `robot urdf("arm.urdf", base: "…", tip: "…")`: the chain and its limits from the file.
    sm(RobotKind::Urdf, p("file", Ty::Text, D::Required)),
    sm(RobotKind::Urdf, p("base", Ty::Text, D::Optional)),
    sm(RobotKind::Urdf, p("tip", Ty::Text, D::Optional)),
    Setting { section: Section::Camera, model: Some(RobotKind::Urdf), param: p("on", Ty::Text, D::Optional) },
    Setting {
        section: Section::Camera,
        model: Some(RobotKind::Urdf),
        param: p("pose", Ty::Call(Category::Camera), D::Optional),
    },
    sm(RobotKind::Generic, pr("dof", Ty::Count, D::Required, 1.0, MAX_DOF as f64, false)),
    sm(RobotKind::Generic, p("q_min", Ty::Joints, D::Optional)),
    sm(RobotKind::Generic, p("q_max", Ty::Joints, D::Optional)),
    sm(RobotKind::Generic, pr("v_max", N, D::Num(POSINF), 0.0, POSINF, true)),
    // Absent limits: unlimited joints.
    sm(RobotKind::Generic, p("start", Ty::Joints, D::Num(0.0))),
    s(Section::Camera, pr("px", PX, D::Required, 0.0, POSINF, true)),
    s(Section::Camera, pr("py", PX, D::Required, 0.0, POSINF, true)),
    s(Section::Camera, p("u0", PX, D::Required)),
    s(Section::Camera, p("v0", PX, D::Required)),
    s(Section::Camera, pr("width", PX, D::Required, 0.0, POSINF, true)),
    s(Section::Camera, pr("height", PX, D::Required, 0.0, POSINF, true)),
    s(Section::Scene, p("target", Ty::Call(Category::Target), D::Optional)),
    s(Section::Scene, p("start", Ty::Joints, D::Optional)),
    s(Section::Scene, p("desired", Ty::Call(Category::Camera), D::Optional)),
    // At most a minute: a control period; dt × max_steps then stays a finite time.
    s(Section::Run, pr("dt", T, D::Num(0.04), 0.0, MAX_DT, true)),
    s(Section::Run, pr("max_steps", Ty::Count, D::Num(2000.0), 1.0, MAX_STEPS as f64, false)),
    s(Section::Run, pr("seed", Ty::Count, D::Num(1.0), 0.0, MAX_SEED, false)),
    s(Section::Run, pr("settle", Ty::Count, D::Num(3.0), 1.0, 1e6, false)),
    s(Section::Solver, pr("rel_tol", N, D::Num(1e-6), 0.0, 1.0, true)),
    s(Section::Solver, pr("abs_tol", N, D::Num(1e-10), 0.0, POSINF, true)),
    s(Section::Solver, pr("damping", N, D::Num(0.0), 0.0, 1.0, false)),
    s(Section::Solver, p("saturation", Ty::Word(Saturation::WORDS), D::Word("damp"))),
    s(Section::Transition, pr("mu", RATE, D::Optional, 0.0, POSINF, true)),
    s(Section::Avoidance, pr("kappa", N, D::Num(0.5), 0.0, POSINF, true)),
    s(Section::Remove, pr("horizon", T, D::Num(0.08), 0.0, POSINF, true)),
    s(Section::Remove, p("criterion", Ty::Word(Criterion::WORDS), D::Word("both"))),
    s(Section::Remove, p("c1", Ty::Word(C1Form::WORDS), D::Word("printed"))),
    s(Section::Remove, p("hold", Ty::Word(HoldRule::WORDS), D::Word("still"))),
    s(Section::Remove, p("during_lookahead", Ty::Word(DuringLookahead::WORDS), D::Word("stop_lookahead"))),
    s(Section::Remove, p("scene", Ty::Word(PredictedScene::WORDS), D::Word("ahead"))),
    s(Section::Pushback, pr("samples", Ty::Count, D::Num(20.0), 1.0, 1e5, false)),
    s(Section::Pushback, p("predict", Ty::Word(Predictor::WORDS), D::Word("linear"))),
    s(Section::Pushback, pr("delay", Ty::Count, D::Num(0.0), 0.0, 1e6, false)),
    s(Section::Pushback, pr("hysteresis", N, D::Num(0.25), 0.0, 1.0, false)),
    s(Section::Pushback, p("check", Ty::Word(PushbackCheck::WORDS), D::Word("prediction"))),
    s(Section::Pushback, p("order", Ty::Word(PushbackOrder::WORDS), D::Word("per_constraint"))),
    s(Section::Lookahead, p("when", Ty::Words(Detector::WORDS), D::Word("local_minimum"))),
    s(Section::Lookahead, p("strategy", Ty::Call(Category::Strategy), D::Word("opposite_joint_limit"))),
    s(Section::Lookahead, p("stop", Ty::Word(StopRule::WORDS), D::Word("decreasing"))),
    s(Section::Lookahead, p("then", Ty::Word(AfterLookahead::WORDS), D::Word("pushback"))),
    s(Section::Lookahead, pr("window", Ty::Count, D::Num(5.0), 1.0, 1e6, false)),
    s(Section::Lookahead, pr("settle", Ty::Count, D::Num(10.0), 1.0, 1e6, false)),
    s(Section::Lookahead, pr("cycles", Ty::Count, D::Num(3.0), 1.0, 1e6, false)),
    s(Section::Lookahead, pr("epsilon", N, D::Num(1e-3), 0.0, POSINF, true)),
    s(Section::Lookahead, pr("min_duration", Ty::Count, D::Num(0.0), 0.0, 1e6, false)),
    s(Section::QpCheck, p("mode", Ty::Word(QpMode::WORDS), D::Optional)),
    s(Section::QpCheck, pr("tol_feas", N, D::Optional, 0.0, 1.0, true)),
    s(Section::QpCheck, pr("tol_gap", N, D::Optional, 0.0, 1.0, true)),
    s(Section::QpCheck, pr("max_iter", Ty::Count, D::Optional, 1.0, 1e5, false)),
    s(Section::QpCheck, pr("margin", L, D::Optional, 0.0, POSINF, false)),
    s(Section::Resolution, p("method", Ty::Word(Resolution::WORDS), D::Optional)),
    // Shares of the run's budget (dt × max_steps): a default that follows the script.
    s(Section::Fallback, pr("after", N, D::Num(0.3), 0.0, 1.0, true)),
    s(Section::Fallback, pr("then", N, D::Num(0.2), 0.0, 1.0, true)),
    // A fall of the whole error (1) could never happen: at most half.
    s(Section::Fallback, pr("progress", N, D::Num(0.1), 0.0, 0.5, true)),
];

pub fn settings(section: Section, model: Option<RobotKind>) -> impl Iterator<Item = &'static Setting> {
    SETTINGS.iter().filter(move |s| s.section == section && (s.model.is_none() || s.model == model))
}

/// Modifiers after a declaration: `gain`, `tol` on tasks; `weight`, `threshold` on constraints.
pub fn modifiers(kind: crate::syntax::ast::DeclKind) -> &'static [Param] {
    use crate::syntax::ast::DeclKind;
    const TASK: &[Param] =
        &[pr("gain", RATE, D::Num(0.5), 0.0, POSINF, true), pr("tol", N, D::Num(1e-3), 0.0, POSINF, true)];
    const CONSTRAINT: &[Param] =
        &[pr("weight", N, D::Num(1.0), 0.0, POSINF, true), pr("threshold", N, D::Required, 0.0, POSINF, true)];
    match kind {
        DeclKind::Task => TASK,
        DeclKind::Constraint => CONSTRAINT,
        DeclKind::Object => &[],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A word default is a word of its vocabulary (or a built-in of its category), and the
    /// table's event rows are the vocabulary's event kinds: the table and the enums cannot
    /// drift apart.
    #[test]
    fn the_table_speaks_the_vocabulary() {
        let params = BUILTINS.iter().flat_map(|b| b.params.iter()).chain(SETTINGS.iter().map(|s| &s.param));
        for p in params {
            let Dflt::Word(w) = p.default else { continue };
            match p.ty {
                Ty::Word(words) | Ty::Words(words) => assert!(words.contains(&w), "{}: {w}", p.name),
                Ty::Call(cat) => assert!(find(cat, w).is_some(), "{}: {w}", p.name),
                t => panic!("{}: a word default for {t:?}", p.name),
            }
        }
        for b in BUILTINS.iter().filter(|b| b.category() == Category::Event) {
            let Lower::Event(kind) = b.lower else { unreachable!("an event row lowers to its kind") };
            assert_eq!(kind.word(), b.name, "an event row is named as its kind");
        }
        assert_eq!(names(Category::Event).count(), EventKind::WORDS.len(), "every event kind has its row");
    }
}
