//! Constant values after evaluation: quantities with dimensions, lists, names and calls.

use crate::source::Span;
use crate::syntax::ast::Unit;
use std::collections::BTreeMap;
use std::fmt;

/// Bound arguments of a call or fields of a block, by parameter name, defaults filled in.
pub type Args = BTreeMap<String, Val>;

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

/// SI factor and dimension of a unit.
pub fn unit_scale(u: Unit) -> (f64, Dim) {
    match u {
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

/// A value with the span of the expression it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Val {
    pub kind: ValKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ValKind {
    /// A number in SI units and its dimension.
    Num(f64, Dim),
    List(Vec<Val>),
    /// A bare name that is not a constant: a task, a constraint, an object, a keyword.
    Name(String),
    Str(String),
    /// A call as written (before the checker binds it to a built-in).
    Call(CallVal),
    /// A call bound to a built-in: what every later stage reads.
    Bound(Bound),
}

/// A built-in call after binding: every argument under its parameter name, defaults filled
/// in, vectors as lists. Positional and named forms of a call give the same `Bound`.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub name: &'static str,
    pub args: Args,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CallVal {
    pub name: String,
    pub name_span: Span,
    pub args: Vec<(Option<(String, Span)>, Val)>,
}

impl Val {
    pub fn num(&self) -> Option<f64> {
        match self.kind {
            ValKind::Num(v, _) => Some(v),
            _ => None,
        }
    }

    pub fn name(&self) -> Option<&str> {
        match &self.kind {
            ValKind::Name(n) => Some(n),
            ValKind::Call(c) if c.args.is_empty() => Some(&c.name),
            _ => None,
        }
    }

    /// The elements of a list, or the positional arguments of a call like `joints(...)`.
    pub fn elements(&self) -> Option<Vec<&Val>> {
        match &self.kind {
            ValKind::List(items) => Some(items.iter().collect()),
            ValKind::Call(c) => Some(c.args.iter().map(|(_, v)| v).collect()),
            _ => None,
        }
    }

    /// A flat vector of numbers (list or positional call), if every element is a number.
    pub fn numbers(&self) -> Option<Vec<f64>> {
        self.elements()?.iter().map(|v| v.num()).collect()
    }

    pub fn kind_word(&self) -> &'static str {
        match self.kind {
            ValKind::Num(..) => "a number",
            ValKind::List(_) => "a list",
            ValKind::Name(_) => "a name",
            ValKind::Str(_) => "a string",
            ValKind::Call(_) | ValKind::Bound(_) => "a call",
        }
    }
}

/// Typed reads of bound arguments (the checker has validated every one of them).
pub trait Fields {
    fn num(&self, k: &str) -> Option<f64>;
    fn nums(&self, k: &str) -> Option<Vec<f64>>;
    fn rows(&self, k: &str) -> Option<Vec<Vec<f64>>>;
    fn word(&self, k: &str) -> Option<&str>;
    fn words(&self, k: &str) -> Option<Vec<&str>>;
    fn bound(&self, k: &str) -> Option<&Bound>;
}

impl Fields for Args {
    fn num(&self, k: &str) -> Option<f64> {
        self.get(k).and_then(Val::num)
    }

    fn nums(&self, k: &str) -> Option<Vec<f64>> {
        self.get(k).and_then(Val::numbers)
    }

    fn rows(&self, k: &str) -> Option<Vec<Vec<f64>>> {
        self.get(k)?.elements()?.iter().map(|r| r.numbers()).collect()
    }

    fn word(&self, k: &str) -> Option<&str> {
        self.get(k).and_then(Val::name)
    }

    fn words(&self, k: &str) -> Option<Vec<&str>> {
        self.get(k)?.elements()?.iter().map(|w| w.name()).collect()
    }

    fn bound(&self, k: &str) -> Option<&Bound> {
        match &self.get(k)?.kind {
            ValKind::Bound(b) => Some(b),
            _ => None,
        }
    }
}
