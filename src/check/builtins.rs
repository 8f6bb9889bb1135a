//! The one table of built-ins: features, constraints, shapes, strategies, settings, expectations.
//!
//! The checker validates every call and block against this table; later stages give each
//! entry its behaviour. Names, parameters, units and row counts live here and nowhere else.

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
    Inherit(&'static str, &'static str),
}

#[derive(Clone, Copy, Debug)]
pub struct Param {
    pub name: &'static str,
    pub ty: Ty,
    pub default: Dflt,
    /// Lower bound (inclusive unless `strict`), upper bound (inclusive).
    pub range: Option<(f64, f64, bool)>,
}

const fn p(name: &'static str, ty: Ty, default: Dflt) -> Param {
    Param { name, ty, default, range: None }
}

const fn pr(name: &'static str, ty: Ty, default: Dflt, lo: f64, hi: f64, strict: bool) -> Param {
    Param { name, ty, default, range: Some((lo, hi, strict)) }
}

/// Which robots a built-in works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Robots {
    Any,
    /// Needs the camera and scene of the gantry world.
    Vision,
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
    pub category: Category,
    pub params: &'static [Param],
    pub rows: Rows,
    pub robots: Robots,
    /// Extra positional arguments are collected as the elements of a vector (`joints(...)`).
    pub variadic: bool,
    pub doc: &'static str,
}

const fn b(
    name: &'static str,
    category: Category,
    params: &'static [Param],
    rows: Rows,
    robots: Robots,
    doc: &'static str,
) -> Builtin {
    Builtin { name, category, params, rows, robots, variadic: false, doc }
}

use Category as C;
use Dflt as D;

const POSINF: f64 = f64::INFINITY;
use super::sizes::{MAX_DOF, MAX_DT, MAX_SEED, MAX_STEPS};
pub const FAILURES: &[&str] =
    &["joint_limit", "occlusion", "collision", "behind_camera", "degenerate", "singular", "numeric"];
pub const CRITERIA: &[&str] = &["c1", "c2", "both"];
pub const DETECTORS: &[&str] = &["local_minimum", "deadlock"];
pub const PREDICTORS: &[&str] = &["linear", "full"];
pub const STOP_RULES: &[&str] = &["safe", "decreasing"];
/// C1′ as printed, `⟨J⁺e, f⟩ / ‖e‖`, or its direction-only reading, the cosine.
pub const C1_FORMS: &[&str] = &["printed", "cosine"];
pub const ROBOT_MODELS: &[&str] = &["gantry", "generic"];

pub static BUILTINS: &[Builtin] = &[
    // ---- features (task kinds) --------------------------------------------------------
    b("centroid", C::Feature, &[], Rows::Fixed(2), Robots::Vision, "centre of gravity (xg, yg) of the image points"),
    b("area", C::Feature, &[], Rows::Fixed(1), Robots::Vision, "normalised area an = Z* sqrt(a*/a)"),
    b("orientation", C::Feature, &[], Rows::Fixed(1), Robots::Vision, "orientation α = ½ atan2(2μ11, μ20 − μ02)"),
    b("moments3", C::Feature, &[], Rows::Fixed(2), Robots::Vision, "third-order invariants (Sx, Sy)"),
    b("point", C::Feature, &[p("k", Ty::Index, D::Required)], Rows::Fixed(2), Robots::Vision, "one image point (x, y)"),
    b("pose", C::Feature, &[], Rows::Fixed(6), Robots::Vision, "the 6-D camera pose relative to the desired one"),
    b(
        "joint",
        C::Feature,
        &[p("j", Ty::Joint, D::Required), p("target", Ty::JointValue, D::Required)],
        Rows::Fixed(1),
        Robots::Any,
        "one joint to a value: e = q_j − target",
    ),
    b(
        "posture",
        C::Feature,
        &[p("q", Ty::Joints, D::Required)],
        Rows::Dof,
        Robots::Any,
        "every joint to a posture: e = q − q*",
    ),
    b(
        "linear",
        C::Feature,
        &[p("A", Ty::Matrix, D::Required), p("b", Ty::Numbers, D::Required)],
        Rows::MatrixRows,
        Robots::Any,
        "e = A q − b, J = A",
    ),
    // ---- constraints ---------------------------------------------------------------------
    b(
        "joint_limits",
        C::Constraint,
        &[pr("rho", Ty::Quantity(Dim::NONE), D::Num(0.1), 0.0, 0.5, false)],
        Rows::None,
        Robots::Any,
        "joint-limit cost (43) with activation band ρ",
    ),
    b(
        "occlusion",
        C::Constraint,
        &[p("object", Ty::Object, D::Required), pr("beta", Ty::Quantity(Dim::NONE), D::Num(2000.0), 0.0, POSINF, true)],
        Rows::None,
        Robots::Vision,
        "occlusion cost (44)–(46): exp(−β d²) in the image",
    ),
    b(
        "obstacle",
        C::Constraint,
        &[
            p("object", Ty::Object, D::Required),
            pr("n_bar", Ty::Quantity(Dim::LENGTH), D::Num(0.1), 0.0, POSINF, true),
            pr("k1", Ty::Quantity(Dim::NONE), D::Num(1.0), 0.0, POSINF, true),
            pr("k2", Ty::Quantity(Dim::NONE), D::Num(0.01), 0.0, POSINF, false),
        ],
        Rows::None,
        Robots::Vision,
        "obstacle cost (47)–(48) with a rotational part",
    ),
    b(
        "field_of_view",
        C::Constraint,
        &[pr("margin", Ty::Quantity(Dim::PIXEL), D::Num(40.0), 0.0, POSINF, false)],
        Rows::None,
        Robots::Vision,
        "field-of-view cost: (43) on every dot's pixel coordinates, band `margin` px inside the image",
    ),
    // ---- object shapes -----------------------------------------------------------------
    b(
        "ball",
        C::Shape,
        &[
            pr("radius", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            p("center", Ty::Point3, D::Required),
        ],
        Rows::None,
        Robots::Vision,
        "a sphere",
    ),
    b(
        "cuboid",
        C::Shape,
        &[p("half", Ty::Point3, D::Required), p("center", Ty::Point3, D::Required)],
        Rows::None,
        Robots::Vision,
        "an axis-aligned box given its half extents",
    ),
    b(
        "capsule",
        C::Shape,
        &[
            p("a", Ty::Point3, D::Required),
            p("b", Ty::Point3, D::Required),
            pr("radius", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Vision,
        "a segment from a to b, thickened by radius",
    ),
    // ---- targets and poses ----------------------------------------------------------------
    b(
        "rectangle",
        C::Target,
        &[
            pr("width", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            pr("height", Ty::Quantity(Dim::LENGTH), D::Required, 0.0, POSINF, true),
            p("center", Ty::Point3, D::Required),
        ],
        Rows::None,
        Robots::Vision,
        "four dots at the corners of a rectangle in a plane facing the camera",
    ),
    b(
        "dots",
        C::Target,
        &[p("points", Ty::Matrix, D::Required), p("center", Ty::Point3, D::Required)],
        Rows::None,
        Robots::Vision,
        "dots at (x, y) offsets in the target plane",
    ),
    Builtin {
        variadic: true,
        ..b("joints", C::Pose, &[], Rows::None, Robots::Any, "a joint configuration, one value per joint")
    },
    b(
        "camera_pose",
        C::Camera,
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
        "the camera pose in the target frame (translation, then x-y-z rotations)",
    ),
    // ---- look-ahead strategies -----------------------------------------------------------
    b(
        "opposite_joint_limit",
        C::Strategy,
        &[pr("gain", Ty::Quantity(Dim::RATE), D::Optional, 0.0, POSINF, true)],
        Rows::None,
        Robots::Any,
        "servo the blocking joint to its opposite limit (49)",
    ),
    b(
        "intermediate",
        C::Strategy,
        &[
            p("joints", Ty::Joints, D::Optional),
            p("camera", Ty::Call(C::Camera), D::Optional),
            pr("gain", Ty::Quantity(Dim::RATE), D::Optional, 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Any,
        "servo to a secondary goal (joints or a camera pose)",
    ),
    b(
        "path",
        C::Strategy,
        &[
            p("waypoints", Ty::JointPath, D::Required),
            pr("gain", Ty::Quantity(Dim::RATE), D::Optional, 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Any,
        "follow joint waypoints in order",
    ),
    b(
        "random",
        C::Strategy,
        &[
            pr("seed", Ty::Count, D::Inherit("run", "seed"), 0.0, MAX_SEED, false),
            pr("amplitude", Ty::Quantity(Dim::NONE), D::Num(0.2), 0.0, POSINF, true),
            pr("duration", Ty::Quantity(Dim::TIME), D::Num(2.0), 0.0, POSINF, true),
        ],
        Rows::None,
        Robots::Any,
        "an open-loop random joint displacement (seeded; the seed defaults to the run's)",
    ),
    // ---- events, outcomes and measures for `expect` ---------------------------------------
    b(
        "remove",
        C::Event,
        &[p("task", Ty::Task, D::Optional), p("by", Ty::Constraint, D::Optional)],
        Rows::None,
        Robots::Any,
        "a subtask left the stack: removed by layer 2 (`by`: the constraint), or by the scenario or a user",
    ),
    b("pushback", C::Event, &[p("task", Ty::Task, D::Optional)], Rows::None, Robots::Any, "layer 3 put a subtask back"),
    b("lookahead_start", C::Event, &[], Rows::None, Robots::Any, "layer 4 started a look-ahead"),
    b("lookahead_stop", C::Event, &[], Rows::None, Robots::Any, "layer 4 stopped a look-ahead"),
    b("push", C::Event, &[p("task", Ty::Task, D::Optional)], Rows::None, Robots::Any, "the scenario pushed a task"),
    b("swap", C::Event, &[], Rows::None, Robots::Any, "the scenario swapped two tasks"),
    b("converged", C::Outcome, &[], Rows::None, Robots::Any, "every subtask in the stack and under its tolerance"),
    b("budget_exhausted", C::Outcome, &[], Rows::None, Robots::Any, "the iteration budget ran out"),
    b(
        "failed",
        C::Outcome,
        &[p("reason", Ty::Word(FAILURES), D::Optional)],
        Rows::None,
        Robots::Any,
        "the run failed (optionally: for this reason)",
    ),
    b("all_in_stack", C::Outcome, &[], Rows::None, Robots::Any, "every declared stack task is in the final stack"),
    b(
        "error",
        C::Measure,
        &[p("task", Ty::Task, D::Required)],
        Rows::None,
        Robots::Any,
        "the final error norm of a task",
    ),
    b(
        "max_error",
        C::Measure,
        &[p("task", Ty::Task, D::Required)],
        Rows::None,
        Robots::Any,
        "the largest error norm of a task over the run",
    ),
    b(
        "travel",
        C::Measure,
        &[p("joint", Ty::Joint, D::Required)],
        Rows::None,
        Robots::Any,
        "final minus start value of a joint",
    ),
    b(
        "final_joint",
        C::Measure,
        &[p("joint", Ty::Joint, D::Required)],
        Rows::None,
        Robots::Any,
        "the final value of a joint",
    ),
    b(
        "max_cost",
        C::Measure,
        &[p("constraint", Ty::Constraint, D::Required)],
        Rows::None,
        Robots::Any,
        "the largest cost V of a constraint over the run",
    ),
    b("iterations", C::Measure, &[], Rows::None, Robots::Any, "the number of iterations run"),
    b(
        "events",
        C::Measure,
        &[p("kind", Ty::Word(EVENT_KINDS), D::Required)],
        Rows::None,
        Robots::Any,
        "how many events of a kind happened",
    ),
];

pub const EVENT_KINDS: &[&str] =
    &["remove", "pushback", "lookahead_start", "lookahead_stop", "push", "swap", "qp_correct", "qp_infeasible"];

/// Whether a bare name is a word of the language: a built-in or one of the choices.
pub fn is_word(name: &str) -> bool {
    BUILTINS.iter().any(|b| b.name == name)
        || [FAILURES, CRITERIA, DETECTORS, PREDICTORS, STOP_RULES, ROBOT_MODELS, EVENT_KINDS]
            .iter()
            .any(|words| words.contains(&name))
}

pub fn find(category: Category, name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.category == category && b.name == name)
}

pub fn names(category: Category) -> impl Iterator<Item = &'static str> {
    BUILTINS.iter().filter(move |b| b.category == category).map(|b| b.name)
}

/// One field of a settings block.
#[derive(Clone, Copy, Debug)]
pub struct Setting {
    pub section: &'static str,
    /// For `robot`: the model the field belongs to; otherwise "".
    pub model: &'static str,
    pub param: Param,
}

const fn s(section: &'static str, param: Param) -> Setting {
    Setting { section, model: "", param }
}

const fn sm(model: &'static str, param: Param) -> Setting {
    Setting { section: "robot", model, param }
}

const L: Ty = Ty::Quantity(Dim::LENGTH);
const N: Ty = Ty::Quantity(Dim::NONE);
const T: Ty = Ty::Quantity(Dim::TIME);
const PX: Ty = Ty::Quantity(Dim::PIXEL);
const RATE: Ty = Ty::Quantity(Dim::RATE);

pub const SECTIONS: &[&str] = &[
    "robot",
    "camera",
    "scene",
    "run",
    "solver",
    "transition",
    "avoidance",
    "remove",
    "pushback",
    "lookahead",
    "qp_check",
    "resolution",
];

/// Sections that may be switched `off`.
pub const SWITCHABLE: &[&str] = &["transition", "avoidance", "remove", "pushback", "lookahead", "qp_check"];
/// `qp_check { mode: … }`.
pub const QP_MODES: &[&str] = &["monitor", "enforce"];
/// `resolution { method: … }`: the paper's law, or a hierarchy of QPs.
pub const RESOLUTIONS: &[&str] = &["paper", "hqp", "hqp_layers"];

pub static SETTINGS: &[Setting] = &[
    sm("gantry", p("coupling", N, D::Required)),
    sm("gantry", p("wrist_offset", L, D::Required)),
    sm("gantry", p("q_min", Ty::Joints, D::Required)),
    sm("gantry", p("q_max", Ty::Joints, D::Required)),
    sm("gantry", pr("v_max", Ty::Quantity(Dim::SPEED), D::Required, 0.0, POSINF, true)),
    sm("gantry", pr("w_max", Ty::Quantity(Dim::ANGULAR_SPEED), D::Required, 0.0, POSINF, true)),
    sm("gantry", p("emc_t", Ty::Point3, D::Required)),
    sm("gantry", p("emc_r", Ty::Numbers, D::Required)),
    sm("generic", pr("dof", Ty::Count, D::Required, 1.0, MAX_DOF as f64, false)),
    sm("generic", p("q_min", Ty::Joints, D::Optional)),
    sm("generic", p("q_max", Ty::Joints, D::Optional)),
    sm("generic", pr("v_max", N, D::Num(POSINF), 0.0, POSINF, true)),
    // Absent limits: unlimited joints.
    sm("generic", p("start", Ty::Joints, D::Num(0.0))),
    s("camera", pr("px", PX, D::Required, 0.0, POSINF, true)),
    s("camera", pr("py", PX, D::Required, 0.0, POSINF, true)),
    s("camera", p("u0", PX, D::Required)),
    s("camera", p("v0", PX, D::Required)),
    s("camera", pr("width", PX, D::Required, 0.0, POSINF, true)),
    s("camera", pr("height", PX, D::Required, 0.0, POSINF, true)),
    s("scene", p("target", Ty::Call(C::Target), D::Optional)),
    s("scene", p("start", Ty::Joints, D::Optional)),
    s("scene", p("desired", Ty::Call(C::Camera), D::Optional)),
    // At most a minute: a control period; dt × max_steps then stays a finite time.
    s("run", pr("dt", T, D::Num(0.04), 0.0, MAX_DT, true)),
    s("run", pr("max_steps", Ty::Count, D::Num(2000.0), 1.0, MAX_STEPS as f64, false)),
    s("run", pr("seed", Ty::Count, D::Num(1.0), 0.0, MAX_SEED, false)),
    s("run", pr("settle", Ty::Count, D::Num(3.0), 1.0, 1e6, false)),
    s("solver", pr("rel_tol", N, D::Num(1e-6), 0.0, 1.0, true)),
    s("solver", pr("abs_tol", N, D::Num(1e-10), 0.0, POSINF, true)),
    s("solver", pr("damping", N, D::Num(0.0), 0.0, 1.0, false)),
    s("transition", pr("mu", RATE, D::Optional, 0.0, POSINF, true)),
    s("avoidance", pr("kappa", N, D::Num(0.5), 0.0, POSINF, true)),
    s("remove", pr("horizon", T, D::Num(0.08), 0.0, POSINF, true)),
    s("remove", p("criterion", Ty::Word(CRITERIA), D::Word("both"))),
    s("remove", p("c1", Ty::Word(C1_FORMS), D::Word("printed"))),
    s("pushback", pr("samples", Ty::Count, D::Num(20.0), 1.0, 1e5, false)),
    s("pushback", p("predict", Ty::Word(PREDICTORS), D::Word("linear"))),
    s("pushback", pr("delay", Ty::Count, D::Num(0.0), 0.0, 1e6, false)),
    s("pushback", pr("hysteresis", N, D::Num(0.25), 0.0, 1.0, false)),
    s("lookahead", p("when", Ty::Words(DETECTORS), D::Word("local_minimum"))),
    s("lookahead", p("strategy", Ty::Call(C::Strategy), D::Word("opposite_joint_limit"))),
    s("lookahead", p("stop", Ty::Word(STOP_RULES), D::Word("decreasing"))),
    s("lookahead", pr("window", Ty::Count, D::Num(5.0), 1.0, 1e6, false)),
    s("lookahead", pr("settle", Ty::Count, D::Num(10.0), 1.0, 1e6, false)),
    s("lookahead", pr("cycles", Ty::Count, D::Num(3.0), 1.0, 1e6, false)),
    s("lookahead", pr("epsilon", N, D::Num(1e-3), 0.0, POSINF, true)),
    s("lookahead", pr("min_duration", Ty::Count, D::Num(0.0), 0.0, 1e6, false)),
    s("qp_check", p("mode", Ty::Word(QP_MODES), D::Optional)),
    s("qp_check", pr("tol_feas", N, D::Optional, 0.0, 1.0, true)),
    s("qp_check", pr("tol_gap", N, D::Optional, 0.0, 1.0, true)),
    s("qp_check", pr("max_iter", Ty::Count, D::Optional, 1.0, 1e5, false)),
    s("qp_check", pr("margin", L, D::Optional, 0.0, POSINF, false)),
    s("resolution", p("method", Ty::Word(RESOLUTIONS), D::Optional)),
];

pub fn settings(section: &str, model: &str) -> impl Iterator<Item = &'static Setting> {
    let (section, model) = (section.to_string(), model.to_string());
    SETTINGS.iter().filter(move |s| s.section == section && (s.model.is_empty() || s.model == model))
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
