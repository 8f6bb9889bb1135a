//! Constant folding: `let` values, arithmetic with units, cycle detection.

use super::sizes::{MAX_EVAL_DEPTH, MAX_VALUES};
use super::value::{CallVal, Dim, Val, ValKind};
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::source::Span;
use crate::syntax::ast::{BinOp, Call, Expr, ExprKind, Unit};
use std::collections::{BTreeMap, HashMap};

/// The constants of one program, evaluated on demand.
pub struct Env<'a> {
    /// Each constant's expression, borrowed from the parsed files (or `--set`).
    lets: &'a BTreeMap<String, (&'a Expr, Span)>,
    /// Each constant's value and its size (values in it, see [`size`]).
    done: HashMap<String, Option<(Val, usize)>>,
    visiting: Vec<String>,
    pub diags: Vec<Diagnostic>,
    /// Constants that something referred to (for the unused-let warning).
    pub used: std::collections::HashSet<String>,
    /// Values made so far, copies of constants included, against [`MAX_VALUES`].
    made: usize,
    /// Evaluations in progress, one inside the other, against [`MAX_EVAL_DEPTH`].
    depth: usize,
    /// Whether each limit was told (once: a value refused later says nothing more).
    told: (bool, bool),
}

impl<'a> Env<'a> {
    pub fn new(lets: &'a BTreeMap<String, (&'a Expr, Span)>) -> Env<'a> {
        Env {
            lets,
            done: HashMap::new(),
            visiting: vec![],
            diags: vec![],
            used: Default::default(),
            made: 0,
            depth: 0,
            told: (false, false),
        }
    }

    /// Counts `n` new values made at `span`; false (told once) when they would take the
    /// count past [`MAX_VALUES`]: they are not made, smaller values still may be.
    fn spend(&mut self, n: usize, span: Span) -> bool {
        if self.made.saturating_add(n) <= MAX_VALUES {
            self.made += n;
            return true;
        }
        if !std::mem::replace(&mut self.told.0, true) {
            self.diags.push(
                Diagnostic::new(
                    Code::OutOfRange,
                    span,
                    format!("the script's values come to more than {MAX_VALUES} numbers, names and lists"),
                )
                .label("over the limit here")
                .help("each use of a `let` copies its value: build large lists from fewer copies"),
            );
        }
        false
    }

    /// Reports each bare name in a `let` that is neither a constant nor `known` (a declared
    /// task, constraint or object, a built-in, a keyword), once, at the `let`. Such a constant
    /// has no value: its uses are not reported again.
    pub fn check_names(&mut self, known: impl Fn(&str) -> bool) {
        let lets = self.lets;
        for (name, (expr, _)) in lets {
            let mut bad = vec![];
            bare_names(expr, &mut |n, span| {
                if !lets.contains_key(n) && !known(n) {
                    bad.push((n.to_string(), span));
                }
            });
            for (n, span) in &bad {
                // A constant's name, or a word of the language (`let k = lookahed_start`).
                let mut words: Vec<&str> = lets.keys().map(String::as_str).collect();
                for w in super::builtins::words() {
                    words.push(w);
                }
                let hint = did_you_mean(n, words.iter().copied())
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("declare it with `let {n} = ...`"));
                self.diags.push(
                    Diagnostic::new(Code::UnknownName, *span, format!("unknown constant `{n}`"))
                        .label("not declared")
                        .help(hint),
                );
            }
            if !bad.is_empty() {
                self.done.insert(name.clone(), None);
            }
        }
    }

    /// The values made so far (against [`MAX_VALUES`]).
    pub fn made(&self) -> usize {
        self.made
    }

    /// Evaluates every constant (so each error is reported once, at its `let`).
    pub fn eval_all(&mut self) {
        let names: Vec<String> = self.lets.keys().cloned().collect();
        for n in names {
            self.lookup(&n, None);
        }
    }

    // The recursion of a chain of constants goes eval → node → lookup → eval: these keep
    // small frames (diagnostics are made in functions of their own), so that the deepest
    // nesting allowed fits a thread's stack even in a debug build.
    fn lookup(&mut self, name: &str, at: Option<Span>) -> Option<Val> {
        if self.done.contains_key(name) {
            return self.copy(name, at);
        }
        let lets = self.lets;
        let (expr, decl_span) = lets.get(name)?;
        if self.visiting.iter().any(|n| n == name) {
            self.cycle(name, at.unwrap_or(*decl_span));
            return None;
        }
        self.visiting.push(name.to_string());
        let v = self.eval(expr);
        self.visiting.pop();
        self.done.insert(name.to_string(), v.as_ref().map(|v| (v.clone(), size(v))));
        v
    }

    /// A copy of an evaluated constant, counted before it is made.
    fn copy(&mut self, name: &str, at: Option<Span>) -> Option<Val> {
        let n = self.done.get(name)?.as_ref()?.1;
        let span = at.or_else(|| self.lets.get(name).map(|l| l.1)).unwrap_or_default();
        if !self.spend(n, span) {
            return None;
        }
        self.done.get(name)?.as_ref().map(|(v, _)| v.clone())
    }

    #[cold]
    fn cycle(&mut self, name: &str, at: Span) {
        let pos = self.visiting.iter().position(|n| n == name).unwrap_or(0);
        let cycle: Vec<&str> = self.visiting[pos..].iter().map(String::as_str).chain([name]).collect();
        self.diags.push(
            Diagnostic::new(Code::LetCycle, at, format!("constant `{name}` depends on itself: {}", cycle.join(" → ")))
                .label("used here")
                .help("give one of these constants a value that does not refer back"),
        );
    }

    /// Evaluates an expression. Names that are not constants stay names (tasks, words).
    /// Every value made is counted against [`MAX_VALUES`] before it is made, and nesting
    /// (a `let` naming a `let` …, brackets, operators) is bounded by [`MAX_EVAL_DEPTH`].
    pub fn eval(&mut self, e: &Expr) -> Option<Val> {
        if self.depth >= MAX_EVAL_DEPTH {
            self.too_deep(e.span);
            return None;
        }
        self.depth += 1;
        let v = self.node(e);
        self.depth -= 1;
        v
    }

    /// [`Env::eval`] of a call written at `span`, without making an expression of it.
    pub fn eval_call(&mut self, c: &Call, span: Span) -> Option<Val> {
        if self.depth >= MAX_EVAL_DEPTH {
            self.too_deep(span);
            return None;
        }
        self.depth += 1;
        let v = self.call(c, span);
        self.depth -= 1;
        v
    }

    #[cold]
    fn too_deep(&mut self, at: Span) {
        if !std::mem::replace(&mut self.told.1, true) {
            self.diags.push(
                Diagnostic::new(Code::OutOfRange, at, format!("constants nested more than {MAX_EVAL_DEPTH} deep"))
                    .label("too deep")
                    .help("give the constants of this chain their values directly"),
            );
        }
    }

    /// One node, by its kind (each in a function of its own: this frame stays small).
    fn node(&mut self, e: &Expr) -> Option<Val> {
        match &e.kind {
            ExprKind::Name(n) if self.lets.contains_key(n) => self.constant(n, e.span),
            ExprKind::Paren(x) => self.paren(x, e.span),
            ExprKind::Neg(x) => self.neg(x, e.span),
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, e.span),
            ExprKind::List(items) => self.list(items, e.span),
            ExprKind::Call(c) => self.call(c, e.span),
            _ => self.leaf(e),
        }
    }

    fn constant(&mut self, name: &str, span: Span) -> Option<Val> {
        if !self.used.contains(name) {
            self.used.insert(name.to_string());
        }
        let v = self.lookup(name, Some(span))?;
        Some(Val { span, ..v })
    }

    fn paren(&mut self, x: &Expr, span: Span) -> Option<Val> {
        let v = self.eval(x)?;
        Some(Val { span, ..v })
    }

    fn neg(&mut self, x: &Expr, span: Span) -> Option<Val> {
        let v = self.eval(x)?;
        self.arith(BinOp::Mul, num(-1.0, span), v, span)
    }

    fn binary(&mut self, op: BinOp, a: &Expr, b: &Expr, span: Span) -> Option<Val> {
        let (a, b) = (self.eval(a), self.eval(b));
        self.arith(op, a?, b?, span)
    }

    fn list(&mut self, items: &[Expr], span: Span) -> Option<Val> {
        if !self.spend(1, span) {
            return None;
        }
        // A loop, not an iterator chain: a debug build would spend a frame per adapter.
        let mut vals = Vec::with_capacity(items.len());
        let mut ok = true;
        for x in items {
            match self.eval(x) {
                Some(v) => vals.push(v),
                None => ok = false,
            }
        }
        ok.then_some(Val { kind: ValKind::List(vals), span })
    }

    fn call(&mut self, c: &crate::syntax::ast::Call, span: Span) -> Option<Val> {
        if !self.spend(1, span) {
            return None;
        }
        let mut args = vec![];
        let mut ok = true;
        for a in &c.args {
            match self.eval(&a.value) {
                Some(v) => args.push((a.name.as_ref().map(|n| (n.name.clone(), n.span)), v)),
                None => ok = false,
            }
        }
        let call = CallVal { name: c.name.name.clone(), name_span: c.name.span, args };
        ok.then_some(Val { kind: ValKind::Call(call), span })
    }

    /// A number, a string, a name that is not a constant.
    fn leaf(&mut self, e: &Expr) -> Option<Val> {
        let span = e.span;
        if !self.spend(1, span) {
            return None;
        }
        let kind = match &e.kind {
            ExprKind::Number { value, unit, .. } => {
                if !value.is_finite() {
                    self.diags.push(
                        Diagnostic::new(Code::BadArithmetic, span, "number too large").label("not a finite number"),
                    );
                    return None;
                }
                let (k, d) = unit.map(Unit::scale).unwrap_or((1.0, Dim::NONE));
                ValKind::Num(value * k, d)
            }
            ExprKind::Name(n) => ValKind::Name(n.clone()),
            ExprKind::Str(s) => ValKind::Str(s.clone()),
            // `node` sends only numbers, strings and names here.
            _ => return None,
        };
        Some(Val { kind, span })
    }

    /// `a op b`: numbers with units, a list times or over a number (a number times a list),
    /// lists added elementwise. Lists recurse through small frames however deep they nest.
    fn arith(&mut self, op: BinOp, a: Val, b: Val, span: Span) -> Option<Val> {
        if !self.spend(1, span) {
            return None;
        }
        let kind = match (&a.kind, &b.kind) {
            (ValKind::Num(x, dx), ValKind::Num(y, dy)) => self.numbers(op, (*x, *dx), (*y, *dy), b.span, span)?,
            (ValKind::List(xs), ValKind::Num(..)) if matches!(op, BinOp::Mul | BinOp::Div) => {
                ValKind::List(self.scale(op, xs, &b, false)?)
            }
            (ValKind::Num(..), ValKind::List(ys)) if op == BinOp::Mul => ValKind::List(self.scale(op, ys, &a, true)?),
            (ValKind::List(xs), ValKind::List(ys)) if matches!(op, BinOp::Add | BinOp::Sub) => {
                ValKind::List(self.elementwise(op, xs, ys, span)?)
            }
            _ => {
                self.not_numbers(&a, &b);
                return None;
            }
        };
        Some(Val { kind, span })
    }

    /// Two numbers: units must agree for `+` and `-`; the result must be finite.
    fn numbers(
        &mut self,
        op: BinOp,
        (x, dx): (f64, Dim),
        (y, dy): (f64, Dim),
        at_b: Span,
        span: Span,
    ) -> Option<ValKind> {
        let (v, d) = match op {
            BinOp::Add | BinOp::Sub => {
                if dx != dy && !dx.is_none() && !dy.is_none() {
                    self.mixed_units(op, dx, dy, span);
                    return None;
                }
                let d = if dx.is_none() { dy } else { dx };
                (if op == BinOp::Add { x + y } else { x - y }, d)
            }
            BinOp::Mul => (x * y, dx.times(dy)),
            BinOp::Div => {
                if y == 0.0 {
                    self.diags
                        .push(Diagnostic::new(Code::BadArithmetic, at_b, "division by zero").label("this is zero"));
                    return None;
                }
                (x / y, dx.per(dy))
            }
        };
        if !v.is_finite() {
            self.diags.push(
                Diagnostic::new(Code::BadArithmetic, span, "the result is not a finite number").label("overflows"),
            );
            return None;
        }
        Some(ValKind::Num(v, d))
    }

    /// Each element of a list times (or over) a number; `number_first`: `k * [..]`.
    fn scale(&mut self, op: BinOp, xs: &[Val], k: &Val, number_first: bool) -> Option<Vec<Val>> {
        let mut out = vec![];
        for x in xs {
            let (a, b) = if number_first { (k.clone(), x.clone()) } else { (x.clone(), k.clone()) };
            out.push(self.arith(op, a, b, x.span)?);
        }
        Some(out)
    }

    fn elementwise(&mut self, op: BinOp, xs: &[Val], ys: &[Val], span: Span) -> Option<Vec<Val>> {
        if xs.len() != ys.len() {
            self.diags.push(
                Diagnostic::new(
                    Code::WrongLength,
                    span,
                    format!("cannot combine lists of {} and {} elements", xs.len(), ys.len()),
                )
                .label("lengths differ"),
            );
            return None;
        }
        let mut out = vec![];
        for (x, y) in xs.iter().zip(ys) {
            out.push(self.arith(op, x.clone(), y.clone(), x.span.join(y.span))?);
        }
        Some(out)
    }

    #[cold]
    fn mixed_units(&mut self, op: BinOp, dx: Dim, dy: Dim, span: Span) {
        let verb = if op == BinOp::Add { "add" } else { "subtract" };
        self.diags.push(
            Diagnostic::new(Code::WrongUnit, span, format!("cannot {verb} {} and {}", dx.describe(), dy.describe()))
                .label("mixed units")
                .help("write both sides in units of the same kind"),
        );
    }

    #[cold]
    fn not_numbers(&mut self, a: &Val, b: &Val) {
        let bad = if matches!(a.kind, ValKind::Num(..) | ValKind::List(_)) { b } else { a };
        let d = match &bad.kind {
            ValKind::Name(n) => {
                let hint = did_you_mean(n, self.lets.keys().map(String::as_str))
                    .map(|s| format!("did you mean `{s}`?"))
                    .unwrap_or_else(|| format!("declare it with `let {n} = ...`"));
                Diagnostic::new(Code::UnknownName, bad.span, format!("unknown constant `{n}`"))
                    .label("not declared")
                    .help(hint)
            }
            _ => Diagnostic::new(Code::WrongType, bad.span, format!("arithmetic on {}", bad.kind_word()))
                .label("not a number"),
        };
        self.diags.push(d);
    }
}

/// The values in `v`: one for itself and one for each value inside it.
fn size(v: &Val) -> usize {
    1 + match &v.kind {
        ValKind::List(xs) => xs.iter().map(size).sum(),
        ValKind::Call(c) => c.args.iter().map(|(_, x)| size(x)).sum(),
        ValKind::Bound(b) => b.args.values().map(size).sum(),
        ValKind::Num(..) | ValKind::Name(_) | ValKind::Str(_) => 0,
    }
}

fn num(v: f64, span: Span) -> Val {
    Val { kind: ValKind::Num(v, Dim::NONE), span }
}

/// Every bare name of an expression (not the names of calls), with its span.
pub(super) fn bare_names(e: &Expr, f: &mut impl FnMut(&str, Span)) {
    match &e.kind {
        ExprKind::Name(n) => f(n, e.span),
        ExprKind::List(xs) => xs.iter().for_each(|x| bare_names(x, f)),
        ExprKind::Call(c) => c.args.iter().for_each(|a| bare_names(&a.value, f)),
        ExprKind::Neg(x) | ExprKind::Paren(x) => bare_names(x, f),
        ExprKind::Binary(_, a, b) => {
            bare_names(a, f);
            bare_names(b, f);
        }
        ExprKind::Number { .. } | ExprKind::Str(_) => {}
    }
}
