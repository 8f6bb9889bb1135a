//! The language's vocabularies — comparison operators, event kinds, failure reasons,
//! criteria, QP modes, resolutions, samplings, stop rules, robot models, settings blocks,
//! units and dimensions — each an enum whose words are derived from it (`strum`).
//!
//! The checker, the REPL's completion, the plot legends and the sweep read these words
//! from here, and the plan carries the enums: a word is written once. (The grammar lists
//! its units and settings blocks for the parser; a test holds it to these enums.)

use serde::{Deserialize, Serialize};
use std::fmt;
pub use strum::IntoEnumIterator;
use strum::{EnumIter, EnumString, IntoStaticStr, VariantNames};

/// A word of one vocabulary: its spelling, every spelling, and the reverse.
pub trait Word: Copy + Into<&'static str> + std::str::FromStr + VariantNames + IntoEnumIterator {
    /// Every word of the vocabulary, in declaration order.
    const WORDS: &'static [&'static str] = Self::VARIANTS;

    /// The word as a script writes it.
    fn word(self) -> &'static str {
        self.into()
    }

    /// The value a word names, if it is one.
    fn from_word(s: &str) -> Option<Self> {
        s.parse().ok()
    }

    /// `a, b, c`, for a help line.
    fn listed() -> String {
        Self::WORDS.join(", ")
    }

    /// `a, b or c`, for a label.
    fn alternatives() -> String {
        match Self::WORDS.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => Self::listed(),
        }
    }
}

macro_rules! vocabulary {
    ($($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $v:ident),+ $(,)? })+) => {$(
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
        #[strum(serialize_all = "snake_case")]
        #[serde(rename_all = "snake_case")]
        pub enum $name { $($(#[$vm])* $v),+ }

        impl Word for $name {}

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.word())
            }
        }
    )+};
}

vocabulary! {
    /// What happened to the stack or the scene (a trace's `kind`, `expect events(kind: …)`).
    EventKind {
        /// The scenario or a user pushed a task at the top of the stack.
        Push,
        Swap,
        Set,
        Move,
        /// A subtask left the stack: layer 2 removed it (`by` names the constraint), or the
        /// scenario's `remove` or a user's `:remove` took it out (no `by`; `why` says who) —
        /// one kind, named as the action that does it (a trace's older `pop` reads as it).
        #[serde(alias = "pop")]
        Remove,
        /// Layer 3 put a subtask back.
        Pushback,
        LookaheadStart,
        LookaheadStop,
        /// The QP check: the stack's command breaks a hard limit the QP can meet (once per episode).
        QpCorrect,
        /// The QP check or the HQP: no velocity meets every hard limit (once per episode).
        QpInfeasible,
        /// The HQP: a level its solvers did not solve (once per episode and level).
        QpUnsolved,
        /// Safe first: the command would break the ground truth within one period (a limit
        /// crossed, a dot hidden or out of the image, contact) and the robot holds still
        /// instead (`remove { hold: still }`, the default; once per episode).
        Hold,
        /// The last net: the stack's error made no progress for the `fallback` block's share
        /// of the budget, and the next method of the ladder (the HQP under layers 2–4, then
        /// the HQP alone) takes over with what layer 2 removed back in the stack.
        Fallback,
    }

    /// What layer 2 does with a command that would break the ground truth within one
    /// period (`remove { hold: … }`): hold the robot still, or never (the paper).
    HoldRule { Still, Never }

    /// Why a run failed (`expect failed(reason: …)`).
    Failure { JointLimit, Occlusion, Collision, BehindCamera, Degenerate, Singular, Numeric }

    /// Which removal criterion layer 2 ranks by (`remove { criterion: … }`).
    Criterion { C1, C2, Both }

    /// C1′ as printed, `⟨J⁺e, f⟩ / ‖e‖`, or its direction-only reading (`remove { c1: … }`).
    C1Form { Printed, Cosine }

    /// What starts a look-ahead (`lookahead { when: [...] }`).
    Detector { LocalMinimum, Deadlock }

    /// How layer 3 predicts a segment (`pushback { predict: … }`).
    Predictor { Linear, Full }

    /// What layer 1 does with a command over a joint's speed limit (`solver { saturation:
    /// … }`): damp the levels until it fits (ours), or scale it down (the law as printed).
    Saturation { Damp, Scale }

    /// When a look-ahead stops (`lookahead { stop: … }`).
    StopRule { Safe, Decreasing }

    /// What follows a look-ahead stopped by (35) (`lookahead { then: … }`): the subtask it
    /// served goes back at once (the paper, the default), or waits for layer 3.
    AfterLookahead { Wait, Pushback }

    /// What layer 3 checks before a subtask goes back (`pushback { check: … }`): the segment
    /// (32) alone, (33) as printed, or also layer 2's prediction with the subtask back.
    PushbackCheck { Segment, Prediction }

    /// Which removals a push-back waits for (`pushback { order: … }`): last out, first in
    /// over every removal (the paper), or per constraint.
    PushbackOrder { Global, PerConstraint }

    /// What layer 2 does while a look-ahead runs and another constraint is predicted
    /// violated (`remove { during_lookahead: … }`): stop the look-ahead first, or remove a
    /// subtask (the paper).
    DuringLookahead { StopLookahead, RemoveSubtask }

    /// Where layer 2's prediction (24) puts the objects (`remove { scene: … }`): where the
    /// scenario's moves in progress take them by the end of the horizon, the worse of that
    /// and now (a rule of ours), or where they are now (the paper).
    PredictedScene { Ahead, Now }

    /// What the QP check does with its verdict (`qp_check { mode: … }`, `--qp-check`).
    #[derive(Default)]
    QpMode {
        /// No check (the default).
        #[default]
        Off,
        /// Check and record; the stack's command is applied.
        Monitor,
        /// Check and apply the QP's command `qd_qp`.
        Enforce,
    }

    /// How layer 1 resolves the stack (`resolution { method: … }`, `--resolution`).
    #[derive(Default)]
    Resolution {
        /// The paper's law (6), (7) with removal, push-back and look-ahead.
        #[default]
        Paper,
        /// A hierarchy of QPs, the hard limits above every task, in place of the law and of
        /// layers 2–4 (removal, push-back and look-ahead are off).
        Hqp,
        /// The hierarchy of QPs in place of the law, layers 2–4 kept as the script sets them.
        HqpLayers,
    }

    /// How a sweep draws its samples (`sweep { sampling: … }`).
    Sampling {
        /// Every combination of the axes' points.
        Grid,
        /// Seeded low-discrepancy points (Halton, randomly shifted).
        Halton,
        /// Seeded independent uniform points.
        Uniform,
    }

    /// The robot a script drives (`robot gantry { … }`, `robot urdf("arm.urdf")`).
    RobotKind { Gantry, Generic, Urdf }

    /// A settings block.
    Section { Robot, Camera, Scene, Run, Solver, Transition, Avoidance, Remove, Pushback, Lookahead, QpCheck, Resolution, Fallback }
}

impl EventKind {
    pub fn name(self) -> &'static str {
        self.word()
    }

    /// Whether the event changes the stack (a set or a move changes a value, a QP event nothing).
    pub fn changes_stack(self) -> bool {
        !matches!(
            self,
            EventKind::Set
                | EventKind::Move
                | EventKind::QpCorrect
                | EventKind::QpInfeasible
                | EventKind::QpUnsolved
                | EventKind::Hold
        )
    }
}

impl Failure {
    pub fn name(self) -> &'static str {
        self.word()
    }

    /// The stable code of the failure, shown as `failed[R0101]` and in the JSON summary.
    /// Codes are stable: never renumber one.
    pub fn code(self) -> &'static str {
        match self {
            Failure::JointLimit => "R0101",
            Failure::Occlusion => "R0102",
            Failure::Collision => "R0103",
            Failure::BehindCamera => "R0201",
            Failure::Degenerate => "R0202",
            Failure::Singular => "R0203",
            Failure::Numeric => "R0301",
        }
    }

    /// One line for the README's table of runtime codes.
    pub fn describe(self) -> &'static str {
        match self {
            Failure::JointLimit => "a joint crossed one of its limits",
            Failure::Occlusion => "a target dot was hidden by an object or left the image",
            Failure::Collision => "the camera touched an obstacle",
            Failure::BehindCamera => "a target dot went behind the camera",
            Failure::Degenerate => "a visual feature is undefined in the image (e.g. no orientation)",
            Failure::Singular => "an interaction matrix is singular",
            Failure::Numeric => "a non-finite number in an error, a Jacobian or the command",
        }
    }
}

impl QpMode {
    pub fn name(self) -> &'static str {
        self.word()
    }
}

impl Resolution {
    pub fn name(self) -> &'static str {
        self.word()
    }
}

impl RobotKind {
    /// Whether the robot can carry the camera and look at a scene.
    pub fn vision(self) -> bool {
        matches!(self, RobotKind::Gantry | RobotKind::Urdf)
    }
}

impl Section {
    /// The blocks that may be switched `off`.
    pub fn switchable(self) -> bool {
        matches!(
            self,
            Section::Transition
                | Section::Avoidance
                | Section::Remove
                | Section::Pushback
                | Section::Lookahead
                | Section::QpCheck
                | Section::Fallback
        )
    }

    /// Blocks that only the gantry's world has.
    pub fn needs_vision(self) -> bool {
        matches!(self, Section::Camera | Section::Scene)
    }
}

/// How an `expect` compares a measure with its value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, EnumString, IntoStaticStr, VariantNames, EnumIter)]
pub enum CmpOp {
    #[strum(serialize = "<")]
    Lt,
    #[strum(serialize = "<=")]
    Le,
    #[strum(serialize = ">")]
    Gt,
    #[strum(serialize = ">=")]
    Ge,
    #[strum(serialize = "==")]
    Eq,
    #[strum(serialize = "!=")]
    Ne,
    /// `~=`: equal within 5 %.
    #[strum(serialize = "~=")]
    Approx,
}

impl Word for CmpOp {}

impl CmpOp {
    pub fn symbol(self) -> &'static str {
        self.word()
    }

    /// Whether `a OP b` holds (`~=`: within 5 % of `b`).
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
            CmpOp::Eq => a == b,
            CmpOp::Ne => a != b,
            CmpOp::Approx => (a - b).abs() <= 0.05 * b.abs().max(1e-12),
        }
    }
}

/// A unit a number may carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "lowercase")]
pub enum Unit {
    M,
    Cm,
    Mm,
    Deg,
    Rad,
    S,
    Ms,
    Px,
}

impl Word for Unit {}

impl Unit {
    pub fn parse(s: &str) -> Option<Unit> {
        Unit::from_word(s)
    }

    pub fn as_str(self) -> &'static str {
        self.word()
    }

    /// SI factor and dimension.
    pub fn scale(self) -> (f64, Dim) {
        match self {
            Unit::M => (1.0, Dim::LENGTH),
            Unit::Cm => (0.01, Dim::LENGTH),
            Unit::Mm => (0.001, Dim::LENGTH),
            Unit::Deg => (std::f64::consts::PI / 180.0, Dim::ANGLE),
            Unit::Rad => (1.0, Dim::ANGLE),
            Unit::S => (1.0, Dim::TIME),
            Unit::Ms => (0.001, Dim::TIME),
            Unit::Px => (1.0, Dim::PIXEL),
        }
    }
}

/// Physical dimension as exponents of (length, angle, time, pixel).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Dim {
    pub length: i8,
    pub angle: i8,
    pub time: i8,
    pub pixel: i8,
}

impl Dim {
    pub const NONE: Dim = Dim::new(0, 0, 0, 0);
    pub const LENGTH: Dim = Dim::new(1, 0, 0, 0);
    pub const ANGLE: Dim = Dim::new(0, 1, 0, 0);
    pub const TIME: Dim = Dim::new(0, 0, 1, 0);
    pub const PIXEL: Dim = Dim::new(0, 0, 0, 1);
    pub const RATE: Dim = Dim::new(0, 0, -1, 0);
    pub const SPEED: Dim = Dim::new(1, 0, -1, 0);
    pub const ANGULAR_SPEED: Dim = Dim::new(0, 1, -1, 0);

    pub const fn new(length: i8, angle: i8, time: i8, pixel: i8) -> Dim {
        Dim { length, angle, time, pixel }
    }

    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }

    pub fn times(self, o: Dim) -> Dim {
        Dim::new(
            self.length.saturating_add(o.length),
            self.angle.saturating_add(o.angle),
            self.time.saturating_add(o.time),
            self.pixel.saturating_add(o.pixel),
        )
    }

    pub fn per(self, o: Dim) -> Dim {
        Dim::new(
            self.length.saturating_sub(o.length),
            self.angle.saturating_sub(o.angle),
            self.time.saturating_sub(o.time),
            self.pixel.saturating_sub(o.pixel),
        )
    }

    /// A word for messages: "a length", "an angle", "a time".
    pub fn describe(self) -> String {
        match self {
            Dim::NONE => "a plain number".into(),
            Dim::LENGTH => "a length".into(),
            Dim::ANGLE => "an angle".into(),
            Dim::TIME => "a time".into(),
            Dim::PIXEL => "a pixel count".into(),
            Dim::RATE => "a rate (1/s)".into(),
            Dim::SPEED => "a speed".into(),
            Dim::ANGULAR_SPEED => "an angular speed".into(),
            d => format!("a quantity in {d}"),
        }
    }

    /// The units a user would write for this dimension.
    pub fn units_hint(self) -> &'static str {
        match self {
            Dim::LENGTH => "m, cm or mm",
            Dim::ANGLE => "deg or rad",
            Dim::TIME => "s or ms",
            Dim::PIXEL => "px",
            Dim::SPEED => "m / s",
            Dim::ANGULAR_SPEED => "rad / s or deg / s",
            Dim::RATE => "a bare number (read in 1/s)",
            _ => "no unit",
        }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = vec![];
        for (e, u) in [(self.length, "m"), (self.angle, "rad"), (self.time, "s"), (self.pixel, "px")] {
            match e {
                0 => {}
                1 => parts.push(u.to_string()),
                e => parts.push(format!("{u}^{e}")),
            }
        }
        if parts.is_empty() { f.write_str("1") } else { f.write_str(&parts.join("·")) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_word_reads_back_as_its_value() {
        fn round<W: Word + PartialEq + fmt::Debug>() {
            for w in W::iter() {
                assert_eq!(W::from_word(w.word()), Some(w), "{w:?}");
            }
            assert_eq!(W::WORDS.len(), W::iter().count());
        }
        round::<EventKind>();
        round::<Failure>();
        round::<Criterion>();
        round::<QpMode>();
        round::<Resolution>();
        round::<Sampling>();
        round::<Section>();
        round::<CmpOp>();
        round::<Unit>();
        assert_eq!(EventKind::LookaheadStart.word(), "lookahead_start");
        assert_eq!(Section::QpCheck.word(), "qp_check");
        assert_eq!(CmpOp::Approx.word(), "~=");
        assert_eq!(Resolution::HqpLayers.word(), "hqp_layers");
    }

    /// A trace reads its event kinds back as the enum (the plots draw from it); a trace of
    /// an older version, whose scenario removals were `pop`, still reads.
    #[test]
    fn traces_read_their_event_kinds_back() {
        for k in EventKind::iter() {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.word()));
            assert_eq!(serde_json::from_str::<EventKind>(&json).unwrap(), k);
        }
        assert_eq!(serde_json::from_str::<EventKind>("\"pop\"").unwrap(), EventKind::Remove);
        assert!(serde_json::from_str::<EventKind>("\"explode\"").is_err());
    }

    /// The grammar spells the units and the settings blocks for the parser: every word of
    /// these enums must be one the grammar reads, or a script could not write it.
    #[test]
    fn the_grammar_knows_every_unit_and_block() {
        let grammar = include_str!("../grammar/taskseq.pest");
        let rule = |name: &str| {
            let at = grammar.find(&format!("\n{name} ")).expect("rule") + 1;
            grammar[at..].split("}\n").next().unwrap_or_default().to_string()
        };
        let (unit, section) = (rule("unit"), rule("section_kw"));
        for u in Unit::WORDS {
            assert!(unit.contains(&format!("\"{u}\"")), "grammar's unit rule lacks {u}");
        }
        for s in Section::WORDS {
            assert!(section.contains(&format!("\"{s}\"")), "grammar's section_kw lacks {s}");
        }
    }
}
