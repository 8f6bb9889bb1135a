//! Why a run failed: the reason (`expect failed(REASON)`), its stable code, and the fault
//! found while sensing or stepping, with the declaration at fault.

use crate::source::Span;

/// Why a run failed (the words `expect failed(REASON)` uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    JointLimit,
    Occlusion,
    Collision,
    BehindCamera,
    Degenerate,
    Singular,
    Numeric,
}

impl Failure {
    pub const ALL: [Failure; 7] = [
        Failure::JointLimit,
        Failure::Occlusion,
        Failure::Collision,
        Failure::BehindCamera,
        Failure::Degenerate,
        Failure::Singular,
        Failure::Numeric,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Failure::JointLimit => "joint_limit",
            Failure::Occlusion => "occlusion",
            Failure::Collision => "collision",
            Failure::BehindCamera => "behind_camera",
            Failure::Degenerate => "degenerate",
            Failure::Singular => "singular",
            Failure::Numeric => "numeric",
        }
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

/// A fault found while sensing or stepping: the reason and a message naming the culprit.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    pub reason: Failure,
    pub message: String,
    /// The declaration at fault (task, constraint, object), when known.
    pub span: Option<Span>,
    /// A dot left the image (an occlusion failure that also violates a field of view).
    pub left_image: bool,
}

impl Fault {
    pub fn new(reason: Failure, message: impl Into<String>) -> Fault {
        Fault { reason, message: message.into(), span: None, left_image: false }
    }

    /// Points at a declaration, unless a more precise one is already known.
    pub fn at(mut self, span: Span) -> Fault {
        self.span.get_or_insert(span);
        self
    }
}
