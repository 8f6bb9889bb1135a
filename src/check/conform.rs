//! Checks values against the built-in table: argument binding, types, units, ranges.

use super::builtins::{self, Builtin, Category, Dflt, Param, Robots, Ty};
pub use super::value::Args;
use super::value::{Bound, CallVal, Dim, Val, ValKind};
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::source::Span;
use std::collections::{BTreeMap, HashSet};

/// Declared names of one kind: in order (for suggestions) and hashed (for lookups).
#[derive(Default)]
pub struct Names {
    list: Vec<String>,
    set: HashSet<String>,
}

impl Names {
    pub fn new(list: Vec<String>) -> Names {
        let set = list.iter().cloned().collect();
        Names { list, set }
    }

    pub fn contains(&self, name: &str) -> bool {
        self.set.contains(name)
    }

    pub fn as_slice(&self) -> &[String] {
        &self.list
    }

    pub fn iter(&self) -> impl Iterator<Item = &str> + Clone {
        self.list.iter().map(String::as_str)
    }
}

/// What the conformance checks need to know about the rest of the program.
pub struct Scope<'a> {
    pub tasks: &'a Names,
    pub constraints: &'a Names,
    pub objects: &'a Names,
    pub lets: Vec<&'a str>,
    /// Dimension of each joint (length or angle); `None` when any unit is accepted.
    pub joint_dims: Option<Vec<Dim>>,
    pub dof: Option<usize>,
    /// Whether the robot has the camera and scene of the gantry world (`None`: unknown).
    pub vision: Option<bool>,
    /// Whether the robot is a chain read from a URDF (`None`: unknown).
    pub chain: Option<bool>,
}

pub struct Conform<'a> {
    pub scope: Scope<'a>,
    pub diags: Vec<Diagnostic>,
}

impl Conform<'_> {
    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Binds a call's arguments to a built-in's parameters.
    pub fn bind_call(&mut self, b: &Builtin, call: &CallVal, call_span: Span) -> Option<Args> {
        if b.variadic {
            // `joints(a, b, c)`: the elements are checked by the caller, as a vector.
            if let Some((Some((_, s)), _)) = call.args.iter().find(|(n, _)| n.is_some()) {
                self.err(
                    Diagnostic::new(Code::UnknownArgument, *s, format!("`{}` takes only positional values", b.name))
                        .label("named argument"),
                );
                return None;
            }
            return Some(Args::new());
        }
        let pairs: Vec<(Option<(String, Span)>, Val)> = call.args.clone();
        self.bind(b.name, b.params, &pairs, call_span, "argument")
    }

    /// Binds `(name?, value)` pairs to parameters: positional first, then named.
    pub fn bind(
        &mut self,
        owner: &str,
        params: &[Param],
        pairs: &[(Option<(String, Span)>, Val)],
        span: Span,
        what: &str,
    ) -> Option<Args> {
        let mut out = Args::new();
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut ok = true;
        let mut positional = 0;
        let by_position: Vec<&Param> = params.iter().filter(|p| !p.named_only).collect();
        for (name, val) in pairs {
            let (param, at) = match name {
                None => {
                    let Some(p) = by_position.get(positional).copied() else {
                        let n = by_position.len();
                        self.err(
                            Diagnostic::new(
                                Code::TooManyArguments,
                                val.span,
                                match n {
                                    0 if !params.is_empty() => format!("`{owner}` takes no {what} by position"),
                                    _ => format!("`{owner}` takes {n} {what}{}", if n == 1 { "" } else { "s" }),
                                },
                            )
                            .label("extra value")
                            .help(signature(owner, params)),
                        );
                        ok = false;
                        continue;
                    };
                    positional += 1;
                    (p, val.span)
                }
                Some((n, s)) => match params.iter().find(|p| p.name == n) {
                    Some(p) => (p, *s),
                    None => {
                        let hint = did_you_mean(n, params.iter().map(|p| p.name))
                            .map(|c| format!("did you mean `{c}`?"))
                            .unwrap_or_else(|| signature(owner, params));
                        self.err(
                            Diagnostic::new(Code::UnknownArgument, *s, format!("`{owner}` has no {what} `{n}`"))
                                .label(format!("unknown {what}"))
                                .help(hint),
                        );
                        ok = false;
                        continue;
                    }
                },
            };
            if let Some(first) = seen.get(param.name) {
                self.err(
                    Diagnostic::new(Code::RepeatedArgument, at, format!("{what} `{}` given twice", param.name))
                        .label("again here")
                        .note(*first, "first given here")
                        .help("keep one of them"),
                );
                ok = false;
                continue;
            }
            seen.insert(param.name, at);
            if let Some(d) = over_limit(owner, param, val) {
                self.err(d);
                ok = false;
                continue;
            }
            match self.conform(val, &param.ty, param.range, &out) {
                Some(v) => {
                    out.insert(param.name.to_string(), v);
                }
                None => ok = false,
            }
        }
        for p in params {
            if out.contains_key(p.name) || seen.contains_key(p.name) {
                continue;
            }
            match p.default {
                Dflt::Required => {
                    self.err(
                        Diagnostic::new(
                            Code::MissingArgument,
                            span,
                            format!("`{owner}` needs the {what} `{}`", p.name),
                        )
                        .label(format!("`{}` missing", p.name))
                        .help(signature(owner, params)),
                    );
                    ok = false;
                }
                Dflt::Num(v) => {
                    let d = match p.ty {
                        Ty::Quantity(d) => d,
                        _ => Dim::NONE,
                    };
                    let x = Val { kind: ValKind::Num(v, d), span };
                    if p.ty == Ty::Joints {
                        // Every joint at this value.
                        if let Some(k) = self.scope.dof {
                            out.insert(p.name.into(), Val { kind: ValKind::List(vec![x; k]), span });
                        }
                    } else {
                        out.insert(p.name.into(), x);
                    }
                }
                Dflt::Word(w) => {
                    let word = Val { kind: ValKind::Name(w.into()), span };
                    let v = match p.ty {
                        Ty::Words(_) => Val { kind: ValKind::List(vec![word]), span },
                        Ty::Call(cat) => self.call(&word, cat).map(|(_, v)| v).unwrap_or(word),
                        _ => word,
                    };
                    out.insert(p.name.into(), v);
                }
                Dflt::Optional | Dflt::Inherit(..) => {}
            }
        }
        ok.then_some(out)
    }

    /// Checks one value against a type and range. `sibling` holds the arguments bound so far.
    pub fn value(&mut self, v: &Val, ty: &Ty, range: Option<(f64, f64, bool)>, sibling: &Args) -> bool {
        self.conform(v, ty, range, sibling).is_some()
    }

    /// Checks one value and returns it in the form later stages read: calls bound to their
    /// built-in, vectors (`joints(…)` too) as lists, a single word of a word list as a list.
    pub fn conform(&mut self, v: &Val, ty: &Ty, range: Option<(f64, f64, bool)>, sibling: &Args) -> Option<Val> {
        let ok = match *ty {
            Ty::Quantity(d) => self.quantity(v, d, range),
            Ty::Count | Ty::Index | Ty::Joint => self.index(v, ty, range),
            Ty::Word(words) => self.word(v, words),
            Ty::Words(words) => {
                return match &v.kind {
                    ValKind::List(items) => items.iter().all(|i| self.word(i, words)).then(|| v.clone()),
                    _ => self.word(v, words).then(|| Val { kind: ValKind::List(vec![v.clone()]), span: v.span }),
                };
            }
            Ty::Point3 => self.vector(v, Some(3), |_| Some(Dim::LENGTH)),
            Ty::Angles3 => self.vector(v, Some(3), |_| Some(Dim::ANGLE)),
            Ty::Numbers => self.vector(v, None, |_| None),
            Ty::Matrix => match &v.kind {
                ValKind::List(rows) if !rows.is_empty() => {
                    let n = rows[0].elements().map(|e| e.len()).unwrap_or(0);
                    rows.iter().all(|r| self.vector(r, Some(n), |_| None))
                }
                _ => self.wrong_type(v, "a list of rows, like [[1, 0], [0, 1]]"),
            },
            Ty::Joints => self.joints(v),
            Ty::JointPath => {
                return match &v.kind {
                    ValKind::List(items) if !items.is_empty() => {
                        let rows: Option<Vec<Val>> =
                            items.iter().map(|i| self.conform(i, &Ty::Joints, None, sibling)).collect();
                        Some(Val { kind: ValKind::List(rows?), span: v.span })
                    }
                    _ => {
                        self.wrong_type(v, "a list of joint vectors");
                        None
                    }
                };
            }
            Ty::JointValue => self.joint_value(v, sibling),
            Ty::Text => matches!(v.kind, ValKind::Str(_)) || self.wrong_type(v, "a string in quotes, like \"tool0\""),
            Ty::Task => self.reference(v, "task", self.scope.tasks, Code::UnknownTask),
            Ty::Constraint => self.reference(v, "constraint", self.scope.constraints, Code::UnknownConstraint),
            Ty::Object => self.reference(v, "object", self.scope.objects, Code::UnknownObject),
            Ty::Call(cat) => return self.call(v, cat).map(|(_, v)| v),
        };
        ok.then(|| as_list(v))
    }

    /// A whole number ≥ 0, a 1-based index, or a joint number of this robot.
    fn index(&mut self, v: &Val, ty: &Ty, range: Option<(f64, f64, bool)>) -> bool {
        if !self.quantity(v, Dim::NONE, range) {
            return false;
        }
        let x = v.num().unwrap_or(0.0);
        let lo = if *ty == Ty::Count { 0.0 } else { 1.0 };
        if x.fract() != 0.0 || x < lo {
            let what = if *ty == Ty::Count { "a whole number ≥ 0" } else { "an index (1, 2, …)" };
            self.err(
                Diagnostic::new(Code::OutOfRange, v.span, format!("expected {what}, found {x}"))
                    .label("not allowed here"),
            );
            return false;
        }
        if let (Ty::Joint, Some(dof)) = (ty, self.scope.dof) {
            if x > dof as f64 {
                self.err(
                    Diagnostic::new(
                        Code::OutOfRange,
                        v.span,
                        format!("joint {x} does not exist: the robot has {dof} joints"),
                    )
                    .label("no such joint")
                    .help(format!("joints are numbered 1 to {dof}")),
                );
                return false;
            }
        }
        true
    }

    /// A joint vector: `[a, b, c]`, or `joints(a, b, c)` (a call of another name is refused).
    fn joints(&mut self, v: &Val) -> bool {
        match v.kind {
            ValKind::Call(_) => self.call(v, Category::Pose).is_some(),
            _ => self.joint_vector(v),
        }
    }

    fn joint_vector(&mut self, v: &Val) -> bool {
        let dims = self.scope.joint_dims.clone();
        let n = self.scope.dof;
        self.vector(v, n, |i| dims.as_ref().and_then(|d| d.get(i).copied()))
    }

    /// One joint value; its unit is the unit of the joint named by the sibling `j`.
    fn joint_value(&mut self, v: &Val, sibling: &Args) -> bool {
        let j = sibling.get("j").and_then(Val::num).map(|x| x as usize);
        let dim = match (&self.scope.joint_dims, j) {
            (Some(d), Some(j)) if j >= 1 && j <= d.len() => Some(d[j - 1]),
            _ => None,
        };
        match dim {
            Some(d) => self.quantity(v, d, None),
            None => match v.kind {
                ValKind::Num(..) => true,
                ValKind::Name(_) => self.quantity(v, Dim::NONE, None),
                _ => self.wrong_type(v, "a joint value"),
            },
        }
    }

    /// Checks that a value is a call (or a bare name) of a built-in of `cat`; returns it bound.
    pub fn call(&mut self, v: &Val, cat: Category) -> Option<(&'static Builtin, Val)> {
        let bare;
        let call = match &v.kind {
            ValKind::Bound(b) if b.builtin.category() == cat => return Some((b.builtin, v.clone())),
            ValKind::Call(c) => c,
            ValKind::Name(n) => {
                bare = CallVal { name: n.clone(), name_span: v.span, args: vec![] };
                &bare
            }
            _ => {
                self.wrong_type(v, &format!("a {}", cat.word()));
                return None;
            }
        };
        let Some(b) = builtins::find(cat, &call.name) else {
            let hint = did_you_mean(&call.name, builtins::names(cat))
                .map(|c| format!("did you mean `{c}`?"))
                .unwrap_or_else(|| format!("known: {}", builtins::names(cat).collect::<Vec<_>>().join(", ")));
            self.err(
                Diagnostic::new(Code::UnknownKind, call.name_span, format!("unknown {} `{}`", cat.word(), call.name))
                    .label("not a built-in")
                    .help(hint),
            );
            return None;
        };
        let missing = match b.robots {
            Robots::Vision if self.scope.vision == Some(false) => Some((
                "needs a camera",
                "vision features, camera poses, occlusion and obstacles need a camera: `import std.gantry`, \
                 or an arm from its URDF with a `camera { on: … }`",
            )),
            Robots::Chain if self.scope.chain == Some(false) => Some((
                "needs a robot's links",
                "frame tasks need a robot read from its URDF: `robot urdf(\"arm.urdf\")`",
            )),
            _ => None,
        };
        if let Some((label, help)) = missing {
            self.err(
                Diagnostic::new(
                    Code::Unavailable,
                    call.name_span,
                    format!("`{}` is not available on this robot", b.name),
                )
                .label(label)
                .help(help),
            );
            return None;
        }
        let mut args = self.bind_call(b, call, v.span)?;
        if let Some(o) = b.one_of.filter(|o| args.contains_key(o.args.0) == args.contains_key(o.args.1)) {
            let (name, (a, c)) = (b.name, o.args);
            let (code, msg) = if args.contains_key(a) {
                (Code::RepeatedArgument, format!("`{name}` takes `{a}` or `{c}`, not both"))
            } else {
                (Code::MissingArgument, format!("`{name}` needs a {}: `{a}` or `{c}`", o.noun))
            };
            self.err(Diagnostic::new(code, v.span, msg).label(format!("one {}", o.noun)).help(o.example));
            return None;
        }
        if b.variadic && cat == Category::Pose {
            // joints(...): a joint vector, kept as the list of its values.
            if !self.joint_vector(v) {
                return None;
            }
            args.insert("q".into(), as_list(v));
        }
        Some((b, Val { kind: ValKind::Bound(Bound { builtin: b, args }), span: v.span }))
    }

    fn reference(&mut self, v: &Val, what: &str, known: &Names, code: Code) -> bool {
        let Some(name) = v.name() else {
            return self.wrong_type(v, &format!("the name of a {what}"));
        };
        if known.contains(name) {
            return true;
        }
        let hint = did_you_mean(name, known.iter())
            .map(|c| format!("did you mean `{c}`?"))
            .unwrap_or_else(|| format!("declare it with `{what} {name} = ...`"));
        self.err(Diagnostic::new(code, v.span, format!("unknown {what} `{name}`")).label("not declared").help(hint));
        false
    }

    fn word(&mut self, v: &Val, words: &[&str]) -> bool {
        match v.name() {
            Some(n) if words.contains(&n) => true,
            Some(n) => {
                let hint = did_you_mean(n, words.iter().copied())
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("one of: {}", words.join(", ")));
                self.err(
                    Diagnostic::new(Code::UnknownKind, v.span, format!("unknown choice `{n}`"))
                        .label("not one of the choices")
                        .help(hint),
                );
                false
            }
            None => self.wrong_type(v, &format!("one of: {}", words.join(", "))),
        }
    }

    fn vector(&mut self, v: &Val, len: Option<usize>, dim: impl Fn(usize) -> Option<Dim>) -> bool {
        let Some(items) = v.elements() else {
            return self.wrong_type(v, "a vector like [a, b, c]");
        };
        if let Some(n) = len {
            if items.len() != n {
                self.err(
                    Diagnostic::new(Code::WrongLength, v.span, format!("expected {n} values, found {}", items.len()))
                        .label(format!("{} values", items.len()))
                        .help(format!("give exactly {n} values")),
                );
                return false;
            }
        }
        let mut ok = true;
        for (i, item) in items.iter().enumerate() {
            ok &= match dim(i) {
                Some(d) => self.quantity(item, d, None),
                None => match item.kind {
                    ValKind::Num(..) => true,
                    _ => self.wrong_type(item, "a number"),
                },
            };
        }
        ok
    }

    fn quantity(&mut self, v: &Val, want: Dim, range: Option<(f64, f64, bool)>) -> bool {
        let (x, d) = match &v.kind {
            ValKind::Num(x, d) => (*x, *d),
            ValKind::Name(n) => {
                let hint = did_you_mean(n, self.scope.lets.iter().copied())
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("declare it with `let {n} = ...`"));
                self.err(
                    Diagnostic::new(Code::UnknownName, v.span, format!("unknown constant `{n}`"))
                        .label("not declared")
                        .help(hint),
                );
                return false;
            }
            _ => return self.wrong_type(v, &want.describe()),
        };
        if !d.is_none() && d != want {
            self.err(
                Diagnostic::new(
                    Code::WrongUnit,
                    v.span,
                    format!("expected {}, found {}", want.describe(), d.describe()),
                )
                .label(format!("this is {}", d.describe()))
                .help(format!("write it in {}", want.units_hint())),
            );
            return false;
        }
        if let Some((lo, hi, strict)) = range {
            let below = if strict { x <= lo } else { x < lo };
            if below || x > hi {
                let code = if strict && lo == 0.0 && below { Code::NotPositive } else { Code::OutOfRange };
                let n = crate::diag::number;
                let want = if code == Code::NotPositive {
                    "must be greater than 0".to_string()
                } else if hi.is_infinite() {
                    format!("must be at least {}", n(lo))
                } else {
                    format!("must lie in {}{}, {}]", if strict { "(" } else { "[" }, n(lo), n(hi))
                };
                self.err(
                    Diagnostic::new(code, v.span, format!("value {} out of range: {want}", n(x))).label("out of range"),
                );
                return false;
            }
        }
        true
    }

    fn wrong_type(&mut self, v: &Val, want: &str) -> bool {
        self.err(
            Diagnostic::new(Code::WrongType, v.span, format!("expected {want}, found {}", v.kind_word()))
                .label(format!("{} here", v.kind_word())),
        );
        false
    }
}

/// A whole count over its table's upper bound (`dof: 1e9`), told with the limit and what
/// to write instead; other values go through the ordinary range check.
fn over_limit(owner: &str, param: &Param, v: &Val) -> Option<Diagnostic> {
    let (Ty::Count, Some((_, hi, _)), ValKind::Num(x, d)) = (param.ty, param.range, &v.kind) else {
        return None;
    };
    (d.is_none() && x.fract() == 0.0 && *x > hi).then(|| {
        let help = super::sizes::help(owner.split(' ').next().unwrap_or(owner), param.name, hi);
        super::sizes::over(&format!("`{}`", param.name), *x, hi, v.span, help)
    })
}

/// A vector written as a call (`joints(a, b)`) becomes the list of its values.
fn as_list(v: &Val) -> Val {
    match &v.kind {
        ValKind::Call(c) if !c.args.is_empty() => {
            Val { kind: ValKind::List(c.args.iter().map(|(_, x)| x.clone()).collect()), span: v.span }
        }
        _ => v.clone(),
    }
}

/// `name(a, b: default)` for help lines.
pub fn signature(owner: &str, params: &[Param]) -> String {
    let ps: Vec<String> = params
        .iter()
        .map(|p| match p.default {
            _ if p.named_only => format!("{}: …?", p.name),
            Dflt::Required => p.name.to_string(),
            _ => format!("{}?", p.name),
        })
        .collect();
    format!("expected `{owner}({})`", ps.join(", "))
}
