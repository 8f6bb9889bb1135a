//! Why a run failed: the reason (`expect failed(REASON)`), its stable code, and the fault
//! found while sensing or stepping, with the declaration at fault.

use crate::source::Span;

pub use crate::vocab::Failure;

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
