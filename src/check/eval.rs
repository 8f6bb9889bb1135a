//! Constant folding: `let` values, arithmetic with units, cycle detection.

use super::value::{CallVal, Dim, Val, ValKind, unit_scale};
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::source::Span;
use crate::syntax::ast::{BinOp, Expr, ExprKind};
use std::collections::{BTreeMap, HashMap};

/// The constants of one program, evaluated on demand.
pub struct Env<'a> {
    lets: &'a BTreeMap<String, (Expr, Span)>,
    done: HashMap<String, Option<Val>>,
    visiting: Vec<String>,
    pub diags: Vec<Diagnostic>,
    /// Constants that something referred to (for the unused-let warning).
    pub used: std::collections::HashSet<String>,
}

impl<'a> Env<'a> {
    pub fn new(lets: &'a BTreeMap<String, (Expr, Span)>) -> Env<'a> {
        Env { lets, done: HashMap::new(), visiting: vec![], diags: vec![], used: Default::default() }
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
                let hint = did_you_mean(n, lets.keys().map(String::as_str))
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

    /// Evaluates every constant (so each error is reported once, at its `let`).
    pub fn eval_all(&mut self) {
        let names: Vec<String> = self.lets.keys().cloned().collect();
        for n in names {
            self.lookup(&n, None);
        }
    }

    fn lookup(&mut self, name: &str, at: Option<Span>) -> Option<Val> {
        if let Some(v) = self.done.get(name) {
            return v.clone();
        }
        let (expr, decl_span) = self.lets.get(name)?.clone();
        if let Some(pos) = self.visiting.iter().position(|n| n == name) {
            let cycle: Vec<&str> = self.visiting[pos..].iter().map(String::as_str).chain([name]).collect();
            self.diags.push(
                Diagnostic::new(
                    Code::LetCycle,
                    at.unwrap_or(decl_span),
                    format!("constant `{name}` depends on itself: {}", cycle.join(" → ")),
                )
                .label("used here")
                .help("give one of these constants a value that does not refer back"),
            );
            return None;
        }
        self.visiting.push(name.to_string());
        let v = self.eval(&expr);
        self.visiting.pop();
        self.done.insert(name.to_string(), v.clone());
        v
    }

    /// Evaluates an expression. Names that are not constants stay names (tasks, words).
    pub fn eval(&mut self, e: &Expr) -> Option<Val> {
        let span = e.span;
        let kind = match &e.kind {
            ExprKind::Number { value, unit, .. } => {
                if !value.is_finite() {
                    self.diags.push(
                        Diagnostic::new(Code::BadArithmetic, span, "number too large").label("not a finite number"),
                    );
                    return None;
                }
                let (k, d) = unit.map(unit_scale).unwrap_or((1.0, Dim::NONE));
                ValKind::Num(value * k, d)
            }
            ExprKind::Name(n) => {
                if self.lets.contains_key(n) {
                    self.used.insert(n.clone());
                    let v = self.lookup(n, Some(span))?;
                    return Some(Val { span, ..v });
                }
                ValKind::Name(n.clone())
            }
            ExprKind::Str(s) => ValKind::Str(s.clone()),
            ExprKind::Paren(x) => return self.eval(x).map(|v| Val { span, ..v }),
            ExprKind::List(items) => {
                let vals: Vec<Option<Val>> = items.iter().map(|x| self.eval(x)).collect();
                ValKind::List(vals.into_iter().collect::<Option<Vec<_>>>()?)
            }
            ExprKind::Call(c) => {
                let mut args = vec![];
                let mut ok = true;
                for a in &c.args {
                    match self.eval(&a.value) {
                        Some(v) => args.push((a.name.as_ref().map(|n| (n.name.clone(), n.span)), v)),
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                ValKind::Call(CallVal { name: c.name.name.clone(), name_span: c.name.span, args })
            }
            ExprKind::Neg(x) => {
                let v = self.eval(x)?;
                return self.arith(BinOp::Mul, num(-1.0, span), v, span);
            }
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (self.eval(a), self.eval(b));
                return self.arith(*op, a?, b?, span);
            }
        };
        Some(Val { kind, span })
    }

    fn arith(&mut self, op: BinOp, a: Val, b: Val, span: Span) -> Option<Val> {
        let kind = match (&a.kind, &b.kind) {
            (ValKind::Num(x, dx), ValKind::Num(y, dy)) => {
                let (v, d) = match op {
                    BinOp::Add | BinOp::Sub => {
                        if dx != dy && !dx.is_none() && !dy.is_none() {
                            self.diags.push(
                                Diagnostic::new(
                                    Code::WrongUnit,
                                    span,
                                    format!(
                                        "cannot {} {} and {}",
                                        if op == BinOp::Add { "add" } else { "subtract" },
                                        dx.describe(),
                                        dy.describe()
                                    ),
                                )
                                .label("mixed units")
                                .help("write both sides in units of the same kind"),
                            );
                            return None;
                        }
                        let d = if dx.is_none() { *dy } else { *dx };
                        (if op == BinOp::Add { x + y } else { x - y }, d)
                    }
                    BinOp::Mul => (x * y, dx.times(*dy)),
                    BinOp::Div => {
                        if *y == 0.0 {
                            self.diags.push(
                                Diagnostic::new(Code::BadArithmetic, b.span, "division by zero").label("this is zero"),
                            );
                            return None;
                        }
                        (x / y, dx.per(*dy))
                    }
                };
                if !v.is_finite() {
                    self.diags.push(
                        Diagnostic::new(Code::BadArithmetic, span, "the result is not a finite number")
                            .label("overflows"),
                    );
                    return None;
                }
                ValKind::Num(v, d)
            }
            (ValKind::List(xs), ValKind::Num(..)) if matches!(op, BinOp::Mul | BinOp::Div) => {
                let mut out = vec![];
                for x in xs {
                    out.push(self.arith(op, x.clone(), b.clone(), x.span)?);
                }
                ValKind::List(out)
            }
            (ValKind::Num(..), ValKind::List(ys)) if op == BinOp::Mul => {
                let mut out = vec![];
                for y in ys {
                    out.push(self.arith(op, a.clone(), y.clone(), y.span)?);
                }
                ValKind::List(out)
            }
            (ValKind::List(xs), ValKind::List(ys)) if matches!(op, BinOp::Add | BinOp::Sub) => {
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
                ValKind::List(out)
            }
            _ => {
                let bad = if matches!(a.kind, ValKind::Num(..) | ValKind::List(_)) { &b } else { &a };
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
                return None;
            }
        };
        Some(Val { kind, span })
    }
}

fn num(v: f64, span: Span) -> Val {
    Val { kind: ValKind::Num(v, Dim::NONE), span }
}

/// Every bare name of an expression (not the names of calls), with its span.
fn bare_names(e: &Expr, f: &mut impl FnMut(&str, Span)) {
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
