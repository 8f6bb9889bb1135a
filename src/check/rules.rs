//! The stack, `protect`, the scenario timeline and `expect`: the rules between declarations.

use super::builtins::{self, Category, Ty};
use super::conform::{Args, Conform, Names};
use super::eval::Env;
use super::program::*;
use super::value::Dim;
use crate::diag::{Code, Diagnostic, Diagnostics, did_you_mean};
use crate::source::Span;
use crate::syntax::ast::*;
use crate::syntax::pretty;
use std::collections::HashMap;

fn unknown_task(name: &Ident, tasks: &Names) -> Diagnostic {
    let hint = did_you_mean(&name.name, tasks.iter())
        .map(|c| format!("did you mean `{c}`?"))
        .unwrap_or_else(|| format!("declare it with `task {} = ...`", name.name));
    Diagnostic::new(Code::UnknownTask, name.span, format!("unknown task `{}`", name.name))
        .label("not declared")
        .help(hint)
}

/// A file without a `stack` is a library (what `import` brings in: a robot, settings,
/// constants, tasks) unless it also has what only a run reads (`expect`, `scenario`,
/// `protect`, `variant`): then `run` would refuse it, so `check` does.
fn run_only(root: &[Item]) -> Option<Span> {
    root.iter().find_map(|i| match i {
        Item::Expect(_) | Item::Scenario(_) | Item::Protect(_) | Item::Variant(_) => Some(i.span()),
        _ => None,
    })
}

pub fn stack_and_protect(p: &mut Program, layers: &[&[Item]], tasks: &Names, root: &[Item], diags: &mut Diagnostics) {
    let has_variant = p.variant.is_some();
    let mut stack: Option<&Stack> = None;
    let mut protects: Vec<&Protect> = vec![];
    for (li, layer) in layers.iter().enumerate() {
        let is_variant = has_variant && li == layers.len() - 1;
        let mut variant_protect = false;
        for i in *layer {
            match i {
                Item::Stack(s) => {
                    if let (Some(prev), false) = (stack, is_variant) {
                        diags.push(
                            Diagnostic::new(Code::NoStack, s.span, "a second `stack`")
                                .label("second stack")
                                .note(prev.span, "first stack")
                                .help("a script has one initial stack; use a `scenario` or a `variant` to change it"),
                        );
                    } else {
                        stack = Some(s);
                    }
                }
                Item::Protect(pr) => {
                    if is_variant && !variant_protect {
                        protects.clear();
                        variant_protect = true;
                    }
                    protects.push(pr);
                }
                _ => {}
            }
        }
    }
    match stack {
        // A library file declares tasks without a stack; a script to run needs one.
        None => {
            if let Some(at) = run_only(root) {
                diags.push(
                    Diagnostic::new(Code::NoStack, at, "nothing to run: the script has no `stack`")
                        .label("only a run reads this")
                        .help("add `stack [task, ...]`, highest priority first"),
                );
            }
        }
        Some(s) => {
            let mut seen: HashMap<&str, &Ident> = HashMap::new();
            for t in &s.tasks {
                if !tasks.contains(&t.name) {
                    diags.push(unknown_task(t, tasks));
                    continue;
                }
                if let Some(prev) = seen.get(t.name.as_str()) {
                    diags.push(
                        Diagnostic::new(
                            Code::DuplicateInStack,
                            t.span,
                            format!("task `{}` is twice in the stack", t.name),
                        )
                        .label("again here")
                        .note(prev.span, "first here")
                        .help("a task has one priority: keep one of them"),
                    );
                    continue;
                }
                seen.insert(&t.name, t);
                p.stack.push((t.name.clone(), t.span));
            }
        }
    }
    for pr in protects {
        for t in &pr.tasks {
            if !tasks.contains(&t.name) {
                diags.push(unknown_task(t, tasks));
            } else if !p.stack.iter().any(|(n, _)| *n == t.name) {
                diags.push(
                    Diagnostic::new(
                        Code::ProtectNotInStack,
                        t.span,
                        format!("`{}` is protected but not in the stack", t.name),
                    )
                    .label("not in the stack")
                    .help("protect keeps a task in the stack: add it to `stack [...]` or drop the protect"),
                );
            } else if !p.protect.iter().any(|(n, _)| *n == t.name) {
                p.protect.push((t.name.clone(), t.span));
            }
        }
    }
}

pub fn scenario(p: &mut Program, layers: &[&[Item]], env: &mut Env, cf: &mut Conform, diags: &mut Diagnostics) {
    for layer in layers {
        for i in *layer {
            let Item::Scenario(s) = i else { continue };
            let mut last: Option<(f64, Span)> = None;
            for t in &s.entries {
                let Some(time) = env.eval(&t.time) else {
                    continue;
                };
                if !cf.value(&time, &Ty::Quantity(Dim::TIME), None, &Args::new()) {
                    continue;
                }
                let at = time.num().unwrap_or(0.0);
                if at < 0.0 {
                    diags.push(
                        Diagnostic::new(
                            Code::NegativeTime,
                            t.time.span,
                            format!("scenario time {at} s is before the start"),
                        )
                        .label("negative time")
                        .help("times count from the start of the run, at 0 s"),
                    );
                    continue;
                }
                if let Some((prev, ps)) = last {
                    if at < prev {
                        diags.push(
                            Diagnostic::new(
                                Code::TimeOrder,
                                t.time.span,
                                format!("scenario time {at} s comes after {prev} s"),
                            )
                            .label("earlier than the entry above")
                            .note(ps, "previous entry")
                            .help("write the entries of a scenario in time order"),
                        );
                        continue;
                    }
                }
                last = Some((at, t.time.span));
                if let Some(action) = action(&t.action, env, cf) {
                    p.scenario.push(TimedDecl { time: at, action, span: t.span });
                }
            }
        }
    }
    p.scenario.sort_by(|a, b| a.time.total_cmp(&b.time));
}

/// Names are looked up among the declared ones, so that a declaration with an error of
/// its own does not also make every use of it an error.
fn action(a: &Action, env: &mut Env, cf: &mut Conform) -> Option<ActionDecl> {
    let tasks = cf.scope.tasks;
    let task = |cf: &mut Conform, t: &Ident| -> Option<String> {
        if tasks.contains(&t.name) {
            Some(t.name.clone())
        } else {
            cf.diags.push(unknown_task(t, tasks));
            None
        }
    };
    match a {
        Action::Push(t) => task(cf, t).map(ActionDecl::Push),
        Action::Remove(t) => task(cf, t).map(ActionDecl::Remove),
        Action::Swap(a, b) => {
            let (a, b) = (task(cf, a), task(cf, b));
            Some(ActionDecl::Swap(a?, b?))
        }
        Action::Set { target, field, value } => {
            let kind = if tasks.contains(&target.name) {
                DeclKind::Task
            } else if cf.scope.constraints.contains(&target.name) {
                DeclKind::Constraint
            } else {
                let all: Vec<&str> = tasks.iter().chain(cf.scope.constraints.iter()).collect();
                let hint =
                    did_you_mean(&target.name, all).map(|c| format!("did you mean `{c}`?")).unwrap_or_else(|| {
                        "`set` changes a task's gain or tol, or a constraint's weight or threshold".into()
                    });
                cf.diags.push(
                    Diagnostic::new(Code::UnknownName, target.span, format!("no task or constraint `{}`", target.name))
                        .label("not declared")
                        .help(hint),
                );
                return None;
            };
            let params = builtins::modifiers(kind);
            let Some(param) = params.iter().find(|q| q.name == field.name) else {
                let names: Vec<&str> = params.iter().map(|q| q.name).collect();
                cf.diags.push(
                    Diagnostic::new(
                        Code::UnknownArgument,
                        field.span,
                        format!("a {} has no setting `{}`", kind.word(), field.name),
                    )
                    .label("unknown setting")
                    .help(format!("settable: {}", names.join(", "))),
                );
                return None;
            };
            let v = env.eval(value)?;
            cf.value(&v, &param.ty, param.range, &Args::new())
                .then(|| ActionDecl::Set(target.name.clone(), field.name.clone(), v.num().unwrap_or(0.0)))
        }
        Action::Move { object, to, over } => {
            if !cf.scope.objects.contains(&object.name) {
                let hint = did_you_mean(&object.name, cf.scope.objects.iter())
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("declare it with `object {} = cuboid(...)`", object.name));
                cf.diags.push(
                    Diagnostic::new(Code::UnknownObject, object.span, format!("unknown object `{}`", object.name))
                        .label("not declared")
                        .help(hint),
                );
                return None;
            }
            let to_v = env.eval(to)?;
            if !cf.value(&to_v, &Ty::Point3, None, &Args::new()) {
                return None;
            }
            let xyz = to_v.numbers().unwrap_or_default();
            let dur = match over {
                Some(e) => {
                    let v = env.eval(e)?;
                    if !cf.value(&v, &Ty::Quantity(Dim::TIME), Some((0.0, f64::INFINITY, false)), &Args::new()) {
                        return None;
                    }
                    v.num().unwrap_or(0.0)
                }
                None => 0.0,
            };
            Some(ActionDecl::Move(object.name.clone(), [xyz[0], xyz[1], xyz[2]], dur))
        }
    }
}

pub fn expects(
    p: &mut Program,
    layers: &[&[Item]],
    has_variant: bool,
    env: &mut Env,
    cf: &mut Conform,
    diags: &mut Diagnostics,
) {
    let split = if has_variant { layers.len() - 1 } else { layers.len() };
    let variant_has = has_variant && layers[split].iter().any(|i| matches!(i, Item::Expect(_)));
    let chosen: Vec<&[Item]> = if variant_has { vec![layers[split]] } else { layers[..split].to_vec() };
    for layer in chosen {
        for i in layer {
            let Item::Expect(e) = i else { continue };
            if let Some(pred) = predicate(&e.predicate, env, cf, diags) {
                let not = match (e.negated, &e.predicate) {
                    (true, Predicate::Event(..)) => "no ",
                    (true, _) => "not ",
                    _ => "",
                };
                p.expects.push(ExpectDecl {
                    negated: e.negated,
                    pred,
                    text: format!("{not}{}", pretty::predicate(&e.predicate)),
                    span: e.span,
                });
            }
        }
    }
}

fn predicate(pred: &Predicate, env: &mut Env, cf: &mut Conform, diags: &mut Diagnostics) -> Option<PredDecl> {
    match pred {
        Predicate::Bare(c) => {
            let b = expectation(c, Category::Outcome, diags)?;
            let args = bind_expectation(cf, env, b, c)?;
            Some(PredDecl::Call { builtin: b, args, cmp: None })
        }
        Predicate::Event(c, cmp) => {
            let b = expectation(c, Category::Event, diags)?;
            let args = bind_expectation(cf, env, b, c)?;
            let count = match cmp {
                Some((op, e)) => {
                    let v = env.eval(e)?;
                    if !cf.value(&v, &Ty::Count, None, &Args::new()) {
                        return None;
                    }
                    Some((*op, v.num().unwrap_or(0.0)))
                }
                None => None,
            };
            Some(PredDecl::Call { builtin: b, args, cmp: count })
        }
        Predicate::Never(c) => {
            if cf.scope.constraints.contains(&c.name) {
                return Some(PredDecl::Never(c.name.clone()));
            }
            let hint = did_you_mean(&c.name, cf.scope.constraints.iter())
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("declare it with `constraint {} = ...`", c.name));
            diags.push(
                Diagnostic::new(Code::UnknownConstraint, c.span, format!("unknown constraint `{}`", c.name))
                    .label("not declared")
                    .help(hint),
            );
            None
        }
        Predicate::FinalStack(names) => {
            let tasks = cf.scope.tasks;
            let unknown: Vec<&Ident> = names.iter().filter(|n| !tasks.contains(&n.name)).collect();
            for n in &unknown {
                diags.push(unknown_task(n, tasks));
            }
            unknown.is_empty().then(|| PredDecl::FinalStack(names.iter().map(|n| n.name.clone()).collect()))
        }
        Predicate::Compare(c, op, e) => {
            let b = expectation(c, Category::Measure, diags)?;
            let args = bind_expectation(cf, env, b, c)?;
            let v = env.eval(e)?;
            let want = measure_dim(b, &args, &v, cf);
            if !cf.value(&v, &Ty::Quantity(want), None, &Args::new()) {
                return None;
            }
            Some(PredDecl::Call { builtin: b, args, cmp: Some((*op, v.num().unwrap_or(0.0))) })
        }
    }
}

/// The built-in an expectation names, in the category its form asks for.
fn expectation(c: &Call, cat: Category, diags: &mut Diagnostics) -> Option<&'static builtins::Builtin> {
    if let Some(b) = builtins::find(cat, &c.name.name) {
        return Some(b);
    }
    let listed = |cat| builtins::names(cat).collect::<Vec<_>>().join(", ");
    let suggest = |cats: &[Category]| {
        did_you_mean(&c.name.name, cats.iter().flat_map(|&k| builtins::names(k)))
            .map(|s| format!("did you mean `{s}`?"))
    };
    let (code, message, label, help) = match cat {
        Category::Event => (
            Code::UnknownEvent,
            format!("unknown event kind `{}`", c.name.name),
            "not an event",
            if c.name.name == "pop" {
                // The old name of a scenario's or a user's removal.
                "a task the scenario or a user takes out is the event `remove` (its `why` says who)".to_string()
            } else {
                suggest(&[Category::Event]).unwrap_or_else(|| format!("events: {}", listed(Category::Event)))
            },
        ),
        Category::Measure => (
            Code::UnknownExpectation,
            format!("unknown measure `{}`", c.name.name),
            "not a measure",
            suggest(&[Category::Measure]).unwrap_or_else(|| format!("measures: {}", listed(Category::Measure))),
        ),
        _ if builtins::find(Category::Event, &c.name.name).is_some() => (
            Code::UnknownExpectation,
            format!("unknown expectation `{}`", c.name.name),
            "not an expectation",
            format!("events are expected with `expect event {}`", pretty::call(c)),
        ),
        _ => (
            Code::UnknownExpectation,
            format!("unknown expectation `{}`", c.name.name),
            "not an expectation",
            suggest(&[Category::Outcome, Category::Measure])
                .unwrap_or_else(|| format!("outcomes: {}", listed(Category::Outcome))),
        ),
    };
    diags.push(Diagnostic::new(code, c.name.span, message).label(label).help(help));
    None
}

fn bind_expectation(cf: &mut Conform, env: &mut Env, b: &builtins::Builtin, c: &Call) -> Option<Args> {
    let v = env.eval_call(c, c.span)?;
    match &v.kind {
        super::value::ValKind::Call(cv) => cf.bind_call(b, cv, c.span),
        _ => Some(Args::new()),
    }
}

/// The dimension a measure's value is compared in: a joint's unit for a measure of a
/// joint (its number was checked against the robot's DOF when it was bound), else none.
fn measure_dim(b: &builtins::Builtin, args: &Args, v: &super::value::Val, cf: &Conform) -> Dim {
    let joint = b.params.iter().find(|p| p.ty == Ty::Joint).and_then(|p| args.get(p.name)).and_then(|a| a.num());
    match (joint, &cf.scope.joint_dims) {
        (Some(j), Some(dims)) => dims.get((j as usize).saturating_sub(1)).copied().unwrap_or(Dim::NONE),
        // Any unit on a generic robot: accept the number as written.
        (Some(_), None) => match &v.kind {
            super::value::ValKind::Num(_, d) => *d,
            _ => Dim::NONE,
        },
        (None, _) => Dim::NONE,
    }
}
