//! Constant values after evaluation: quantities with dimensions, lists, names and calls.

use crate::source::Span;
pub use crate::vocab::Dim;
use std::collections::BTreeMap;

/// Bound arguments of a call or fields of a block, by parameter name, defaults filled in.
pub type Args = BTreeMap<String, Val>;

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
#[derive(Clone, Debug)]
pub struct Bound {
    pub builtin: &'static super::builtins::Builtin,
    pub args: Args,
}

impl Bound {
    pub fn name(&self) -> &'static str {
        self.builtin.name
    }
}

impl PartialEq for Bound {
    fn eq(&self, o: &Bound) -> bool {
        std::ptr::eq(self.builtin, o.builtin) && self.args == o.args
    }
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
