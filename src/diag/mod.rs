//! Diagnostics as data: stable codes, spans, help lines; rendered rustc-style or as JSON.

mod render;
mod suggest;

pub use render::{RenderOptions, render, render_all, summary};
pub use suggest::{did_you_mean, levenshtein};

use crate::source::{SourceMap, Span};
use serde::Serialize;

/// How bad a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

macro_rules! codes {
    ($($variant:ident = $code:literal, $slug:literal, $doc:literal;)*) => {
        /// Every diagnostic code taskseq can emit. Codes are stable: never renumber one.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $(#[doc = $doc] $variant,)* }

        impl Code {
            /// All codes, in numeric order (the golden corpus has a case for each).
            pub const ALL: &'static [Code] = &[$(Code::$variant,)*];

            /// The short code shown in brackets, e.g. `E0102`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$variant => $code,)* }
            }

            /// The long name, e.g. `taskseq::check::unknown_task`.
            pub fn slug(self) -> &'static str {
                match self { $(Code::$variant => $slug,)* }
            }

            pub fn describe(self) -> &'static str {
                match self { $(Code::$variant => $doc,)* }
            }
        }
    };
}

codes! {
    Syntax = "E0001", "taskseq::parse::syntax", "the text does not parse";
    TooDeep = "E0002", "taskseq::parse::too_deep", "nesting too deep or input too long";
    UnknownName = "E0101", "taskseq::check::unknown_name", "a name that is not declared";
    UnknownTask = "E0102", "taskseq::check::unknown_task", "a task that is not declared";
    UnknownConstraint = "E0103", "taskseq::check::unknown_constraint", "a constraint that is not declared";
    UnknownObject = "E0104", "taskseq::check::unknown_object", "a scene object that is not declared";
    DuplicateName = "E0105", "taskseq::check::duplicate_name", "a name declared twice";
    UnknownKind = "E0106", "taskseq::check::unknown_kind", "an unknown built-in (feature, constraint, shape, strategy, setting)";
    UnknownArgument = "E0107", "taskseq::check::unknown_argument", "an argument or field the built-in does not take";
    MissingArgument = "E0108", "taskseq::check::missing_argument", "a required argument is missing";
    RepeatedArgument = "E0109", "taskseq::check::repeated_argument", "an argument or field given twice";
    TooManyArguments = "E0110", "taskseq::check::too_many_arguments", "more positional arguments than parameters";
    WrongType = "E0111", "taskseq::check::wrong_type", "a value of the wrong kind (number, list, name)";
    LetCycle = "E0112", "taskseq::check::let_cycle", "constants that depend on each other in a circle";
    WrongUnit = "E0201", "taskseq::check::wrong_unit", "a quantity in the wrong unit";
    NotPositive = "E0202", "taskseq::check::not_positive", "a gain, weight, period or budget that must be > 0";
    OutOfRange = "E0203", "taskseq::check::out_of_range", "a value outside its allowed range";
    WrongLength = "E0204", "taskseq::check::wrong_length", "a vector of the wrong length";
    BadArithmetic = "E0205", "taskseq::check::bad_arithmetic", "arithmetic that has no finite value";
    DuplicateInStack = "E0301", "taskseq::check::duplicate_in_stack", "a task twice in the stack";
    ProtectNotInStack = "E0302", "taskseq::check::protect_not_in_stack", "protect of a task that is not in the stack";
    NoStack = "E0303", "taskseq::check::no_stack", "tasks declared but no stack, or two stacks";
    ImportNotFound = "E0401", "taskseq::check::import_not_found", "an import that names no file";
    ImportCycle = "E0402", "taskseq::check::import_cycle", "files that import each other";
    NegativeTime = "E0501", "taskseq::check::negative_time", "a scenario time below zero";
    TimeOrder = "E0502", "taskseq::check::time_order", "scenario times out of order";
    UnknownEvent = "E0601", "taskseq::check::unknown_event", "an expectation of an unknown event kind";
    UnknownExpectation = "E0602", "taskseq::check::unknown_expectation", "an unknown expectation or measure";
    UnknownVariant = "E0701", "taskseq::check::unknown_variant", "a variant that is not declared";
    NotInVariant = "E0702", "taskseq::check::not_in_variant", "a declaration a variant may not override";
    DuplicateSection = "E0703", "taskseq::check::duplicate_section", "a settings block given twice in one file";
    Unavailable = "E0801", "taskseq::check::unavailable", "a built-in not available on this robot";
    BadOverride = "E0802", "taskseq::check::bad_override", "a --set that names no constant or does not parse";
    TransitionSlow = "W0001", "taskseq::check::transition_slow", "transition gain not above a task gain";
    StackOverDof = "W0002", "taskseq::check::stack_over_dof", "more stack rows than the robot has DOF";
    TaskUnused = "W0003", "taskseq::check::task_unused", "a task declared in no stack";
    ConstraintInert = "W0004", "taskseq::check::constraint_inert", "a constraint no controller can act on";
    UnusedLet = "W0005", "taskseq::check::unused_let", "a constant nothing uses";
    GainTooHigh = "W0006", "taskseq::check::gain_too_high", "a gain so high for the period that the discrete law overshoots";
    ImportAbsolute = "E0403", "taskseq::check::import_absolute", "an import by an absolute path";
    ImportEscapes = "E0404", "taskseq::check::import_escapes", "an import whose `..` leaves the allowed folders";
    ImportOutside = "E0405", "taskseq::check::import_outside", "an import through a symlink that resolves outside the allowed folders";
    ImportNotFile = "E0406", "taskseq::check::import_not_file", "an import of something that is not a regular file (a folder, FIFO, device)";
    ImportTooLarge = "E0407", "taskseq::check::import_too_large", "an import over 1 MiB, or imports over 8 MiB in all";
    ImportLimit = "E0408", "taskseq::check::import_limit", "more than 256 imported files, or an import chain more than 64 deep";
    LongBareDuration = "W0007", "taskseq::check::long_bare_duration", "a duration without a unit read as more than a minute";
    MeshNotChecked = "W0008", "taskseq::check::mesh_not_checked", "a URDF link whose collision shape is a mesh: not loaded, so not checked for contact";
    UrdfXml = "E1001", "taskseq::urdf::xml", "a URDF file that is not well-formed XML (an unclosed tag, a stray character)";
    UrdfMissing = "E1002", "taskseq::urdf::missing", "a URDF element or attribute that must be there (a joint's parent, a link's name) is not";
    UrdfUnknownLink = "E1003", "taskseq::urdf::unknown_link", "a URDF joint, base or tip naming a link the file does not declare";
    UrdfTree = "E1004", "taskseq::urdf::tree", "URDF links that do not form a tree (a link with two parents, a cycle, two roots)";
    UrdfChain = "E1005", "taskseq::urdf::chain", "no chain from the base to the tip (the tip not below the base, several leaves)";
    UrdfNumber = "E1006", "taskseq::urdf::number", "a URDF number that does not parse or is not finite (an origin, an axis, a limit)";
    UrdfRepeated = "E1008", "taskseq::urdf::repeated", "a URDF element given twice where one is allowed (two `<origin>` in a joint, two shapes in a `<geometry>`)";
    UrdfUnsupported = "E1007", "taskseq::urdf::unsupported", "a URDF joint taskseq cannot drive (mimic, floating, planar) in the chain";
    Internal = "E9001", "taskseq::internal", "a fault of taskseq itself, not of the script (please report it): a value the checker should have filled in, a stage given what it cannot take";
}

/// What a stage gives when it succeeds: its value and the warnings found on the way. Every
/// stage returns `Result<Checked<T>, Diagnostics>` (or `Result<T, Diagnostics>` when it
/// cannot warn): the error side holds every diagnostic, warnings included.
#[derive(Clone, Debug)]
pub struct Checked<T> {
    pub value: T,
    pub warnings: Diagnostics,
}

impl<T> Checked<T> {
    pub fn new(value: T, warnings: Diagnostics) -> Checked<T> {
        Checked { value, warnings }
    }

    /// The same warnings beside another value.
    pub fn map<U>(self, f: impl FnOnce(T) -> U) -> Checked<U> {
        Checked { value: f(self.value), warnings: self.warnings }
    }
}

/// `file:line:column` of a span, the file's name escaped: where every diagnostic and every
/// runtime failure points.
pub fn place(map: &SourceMap, span: Span) -> String {
    let at = map.locate(span);
    format!("{}:{}:{}", escape(&at.file), at.line, at.column)
}

/// [`escape`] line by line: a message of several lines keeps its line breaks.
pub fn escape_lines(text: &str) -> String {
    text.split('\n').map(|l| escape(l).into_owned()).collect::<Vec<_>>().join("\n")
}

/// A number as a message shows it: as written for ordinary sizes (`0.04`, `1000`), with an
/// exponent when very large or very small (`1e300`, `3.95e-7`), never 300 digits.
pub fn number(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e9).contains(&a) { format!("{x:e}") } else { format!("{x}") }
}

/// Text a user controls (a path, a name from the command line) as a diagnostic shows it:
/// control characters (ESC, BEL, backspace, the C1 codes) and the bidirectional overrides
/// become escapes like `\x1b` or `\u{9b}`, so printing a diagnostic never sends a terminal
/// an escape sequence. Text without them comes back as it is.
pub fn escape(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(is_hostile) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if is_hostile(c) && c.is_ascii() => out.push_str(&format!("\\x{:02x}", c as u32)),
            c if is_hostile(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

/// A character a terminal may act on instead of showing.
fn is_hostile(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

impl Code {
    pub fn severity(self) -> Severity {
        if self.as_str().starts_with('W') { Severity::Warning } else { Severity::Error }
    }
}

/// A secondary place a diagnostic points at (`declared here`).
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    pub span: Span,
    pub label: String,
}

/// One diagnostic: a code, where, what is wrong, and the fix where it is known.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub code: Code,
    pub span: Span,
    pub message: String,
    pub label: String,
    pub help: Option<String>,
    pub notes: Vec<Note>,
}

impl Diagnostic {
    pub fn new(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic { code, span, message: message.into(), label: String::new(), help: None, notes: Vec::new() }
    }

    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    pub fn maybe_help(mut self, help: Option<String>) -> Self {
        self.help = help;
        self
    }

    pub fn note(mut self, span: Span, label: impl Into<String>) -> Self {
        self.notes.push(Note { span, label: label.into() });
        self
    }

    pub fn severity(&self) -> Severity {
        self.code.severity()
    }

    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
    }
}

/// All diagnostics of one check, in source order, errors and warnings mixed.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }

    pub fn has_errors(&self) -> bool {
        self.0.iter().any(Diagnostic::is_error)
    }

    pub fn errors(&self) -> usize {
        self.0.iter().filter(|d| d.is_error()).count()
    }

    pub fn warnings(&self) -> usize {
        self.0.len() - self.errors()
    }

    /// Sort by file and position, drop exact repeats (a variant re-checks the base).
    pub fn normalize(&mut self) {
        self.0.sort_by_key(|a| (a.span.file, a.span.start, a.code));
        self.0.dedup_by(|a, b| a.code == b.code && a.span == b.span && a.message == b.message);
    }

    pub fn extend(&mut self, other: Diagnostics) {
        self.0.extend(other.0);
    }
}

/// The JSON form for editors: one object per diagnostic.
#[derive(Serialize)]
pub struct JsonDiagnostic {
    pub code: &'static str,
    pub name: &'static str,
    pub severity: Severity,
    pub message: String,
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub span: JsonSpan,
    pub label: String,
    pub help: Option<String>,
}

#[derive(Serialize)]
pub struct JsonSpan {
    pub start: u32,
    pub end: u32,
}

pub fn to_json(map: &SourceMap, d: &Diagnostic) -> JsonDiagnostic {
    let loc = map.locate(d.span);
    JsonDiagnostic {
        code: d.code.as_str(),
        name: d.code.slug(),
        severity: d.severity(),
        message: escape(&d.message).into_owned(),
        file: escape(&loc.file).into_owned(),
        line: loc.line,
        column: loc.column,
        span: JsonSpan { start: d.span.start, end: d.span.end },
        label: escape(&d.label).into_owned(),
        help: d.help.as_deref().map(|h| escape(h).into_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn control_characters_are_escaped_and_plain_text_kept() {
        assert_eq!(escape("lib/m.task"), "lib/m.task");
        assert_eq!(escape("a\u{1b}[31mred\u{7}"), "a\\x1b[31mred\\x07");
        assert_eq!(escape("tab\there\n"), "tab\\there\\n");
        assert_eq!(escape("csi\u{9b}2J rtl\u{202e}"), "csi\\u{9b}2J rtl\\u{202e}");
        assert_eq!(escape("ünïcode ✓"), "ünïcode ✓");
        let once = escape("x\u{1b}y").into_owned();
        assert_eq!(escape(&once), once, "escaping twice changes nothing");
    }
}
