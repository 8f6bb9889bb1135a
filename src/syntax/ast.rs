//! The syntax tree of one script file: what was written, with spans, nothing resolved.

use crate::source::{SourceId, Span};
pub use crate::vocab::{CmpOp, Unit};

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub source: SourceId,
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Import(Import),
    Let(Let),
    Decl(Decl),
    Stack(Stack),
    Protect(Protect),
    Section(Section),
    Scenario(Scenario),
    Expect(Expect),
    Variant(Variant),
    Sweep(Sweep),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Import(i) => i.span,
            Item::Let(l) => l.span,
            Item::Decl(d) => d.span,
            Item::Stack(s) => s.span,
            Item::Protect(p) => p.span,
            Item::Section(s) => s.span,
            Item::Scenario(s) => s.span,
            Item::Expect(e) => e.span,
            Item::Variant(v) => v.span,
            Item::Sweep(s) => s.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ImportPath {
    /// `import std.NAME`
    Std(String),
    /// `import "path.task"`, relative to the importing file's folder.
    Relative(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Import {
    pub path: ImportPath,
    pub path_span: Span,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DeclKind {
    Task,
    Constraint,
    Object,
}

impl DeclKind {
    pub fn word(self) -> &'static str {
        match self {
            DeclKind::Task => "task",
            DeclKind::Constraint => "constraint",
            DeclKind::Object => "object",
        }
    }
}

/// `task|constraint|object NAME = call modifiers`
#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    pub name: Ident,
    pub call: Call,
    pub modifiers: Vec<Modifier>,
    pub span: Span,
}

/// `gain EXPR`, `tol EXPR`, `weight EXPR`, `threshold EXPR`.
#[derive(Clone, Debug, PartialEq)]
pub struct Modifier {
    pub keyword: Ident,
    pub value: Expr,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Stack {
    pub tasks: Vec<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Protect {
    pub tasks: Vec<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    pub keyword: Ident,
    /// `robot gantry { … }`: the model name.
    pub model: Option<Ident>,
    /// `robot urdf("arm.urdf", tip: "tool0")`: the model's arguments (`None`: no parentheses).
    pub model_args: Option<Vec<Arg>>,
    pub body: SectionBody,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SectionBody {
    Off(Span),
    Fields(Vec<Field>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub key: Ident,
    pub value: Expr,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub entries: Vec<Timed>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    pub time: Expr,
    pub action: Action,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Push(Ident),
    Remove(Ident),
    Swap(Ident, Ident),
    Set { target: Ident, field: Ident, value: Expr },
    Move { object: Ident, to: Expr, over: Option<Expr> },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expect {
    pub negated: bool,
    pub predicate: Predicate,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Predicate {
    /// `converged`, `failed(joint_limit)`, `all_in_stack` …
    Bare(Call),
    /// `event remove(eR, by: occ) >= 2`
    Event(Call, Option<(CmpOp, Expr)>),
    /// `never violated limits`
    Never(Ident),
    /// `final_stack [eG, eZ]`
    FinalStack(Vec<Ident>),
    /// `error(eZ) < 1e-3`
    Compare(Call, CmpOp, Expr),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub name: Ident,
    pub items: Vec<Item>,
    pub span: Span,
}

/// A call: `centroid()`, `joint_limits(rho: 0.1)`. A bare name in call position
/// (`expect converged`) is a call with no arguments and `parens: false`.
#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    pub name: Ident,
    pub args: Vec<Arg>,
    pub parens: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// The number as written (for `fmt`) and its value.
    Number {
        text: String,
        value: f64,
        unit: Option<Unit>,
    },
    Name(String),
    Str(String),
    List(Vec<Expr>),
    Call(Call),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `( expr )`, kept so that `fmt` prints what the user wrote.
    Paren(Box<Expr>),
}

/// `sweep { … }`: the quantities a sweep varies and its settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub fields: Vec<SweepField>,
    pub span: Span,
}

/// `q4: 150 deg .. 356 deg`, `pillar.x: within(2 cm)`, `samples: 200`.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepField {
    /// A name, or `object.coordinate` (`pillar.x`, `camera.z`).
    pub name: Ident,
    pub value: SweepValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SweepValue {
    /// `lo .. hi`
    Range(Expr, Expr),
    /// A list, a call (`within(2 cm)`, `normal(1 cm)`) or a setting's value.
    Expr(Expr),
}
