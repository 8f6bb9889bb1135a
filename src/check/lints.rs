//! Whole-program checks: dimensions that must agree, and the warnings.

use super::program::Program;
use super::value::Val;
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::syntax::ast::*;
use crate::vocab::{RobotKind, Section};
use std::collections::HashSet;

pub fn lints(p: &Program, files: &[File], clean: bool, diags: &mut Diagnostics) {
    let dof = p.dof();
    super::limits::limits(p, diags);
    // Errors: indices and shapes that depend on the robot.
    for t in &p.tasks {
        match t.kind.name {
            "linear" => {
                let rows = t.args.get("A").and_then(Val::elements).unwrap_or_default();
                let cols = rows.first().and_then(|r| r.elements()).map(|e| e.len()).unwrap_or(0);
                if dof > 0 && cols != dof {
                    if let Some(a) = t.args.get("A") {
                        diags.push(
                            Diagnostic::new(
                                Code::WrongLength,
                                a.span,
                                format!("`A` has {cols} columns but the robot has {dof} joints"),
                            )
                            .label("one column per joint")
                            .help(format!("give each row of A {dof} values")),
                        );
                    }
                }
                if let Some(b) = t.args.get("b") {
                    let n = b.elements().map(|e| e.len()).unwrap_or(0);
                    if n != rows.len() {
                        diags.push(
                            Diagnostic::new(
                                Code::WrongLength,
                                b.span,
                                format!("`b` has {n} values but `A` has {} rows", rows.len()),
                            )
                            .label("one value per row of A"),
                        );
                    }
                }
            }
            "point" => {
                if let Some(k) = t.args.get("k") {
                    let n = target_points(p);
                    let kv = k.num().unwrap_or(0.0) as usize;
                    if n > 0 && kv > n {
                        diags.push(
                            Diagnostic::new(
                                Code::OutOfRange,
                                k.span,
                                format!("the target has {n} dots, there is no dot {kv}"),
                            )
                            .label("no such dot")
                            .help(format!("dots are numbered 1 to {n}")),
                        );
                    }
                }
            }
            _ => {}
        }
    }
    let gantry = p.robot.model == RobotKind::Gantry;
    if gantry && clean {
        let scene = p.section(Section::Scene);
        for key in ["target", "start", "desired"] {
            if !scene.fields.contains_key(key) {
                diags.push(
                    Diagnostic::new(Code::MissingArgument, scene.span, format!("the gantry scene needs `{key}`"))
                        .help("declare it in `scene { ... }`, e.g. `import std.gantry` gives defaults"),
                );
            }
        }
    }

    // Warnings.
    let by_name: std::collections::HashMap<&str, &super::program::Declared> =
        p.tasks.iter().map(|t| (t.name.as_str(), t)).collect();
    let in_stack: HashSet<&str> = p.stack.iter().map(|(n, _)| n.as_str()).collect();
    let stack_tasks: Vec<&super::program::Declared> =
        p.stack.iter().filter_map(|(n, _)| by_name.get(n.as_str()).copied()).collect();
    let transition = p.section(Section::Transition);
    if !transition.off {
        if let Some(mu) = transition.fields.get("mu") {
            let mv = mu.num().unwrap_or(0.0);
            if let Some(t) = stack_tasks.iter().find(|t| t.modifier("gain") >= mv) {
                diags.push(
                    Diagnostic::new(
                        Code::TransitionSlow,
                        mu.span,
                        format!("transition μ = {mv} is not above the gain {} of `{}`", t.modifier("gain"), t.name),
                    )
                    .label("transition slower than a task")
                    .note(t.name_span, "task declared here")
                    .help("the transient should die faster than the tasks converge: the paper uses μ = 10 λ"),
                );
            }
        }
    }
    // e(t+dt) = (1 − λ dt) e(t): past λ dt = 1 the error changes sign every period.
    let dt = p.section(Section::Run).fields.get("dt").and_then(Val::num).unwrap_or(0.04);
    for t in p.tasks.iter().filter(|t| t.span.file == p.root_span.file) {
        let gain = t.modifier("gain");
        if gain * dt >= 1.0 {
            let span = t.modifiers.get("gain").map(|v| v.span).unwrap_or(t.name_span);
            diags.push(
                Diagnostic::new(
                    Code::GainTooHigh,
                    span,
                    format!(
                        "gain {gain} with dt {} s gives λ·dt = {:.2}: the error overshoots every period",
                        dt,
                        gain * dt
                    ),
                )
                .label("too high for the period")
                .help(format!("keep λ·dt well below 1: a gain under {:.3} at this dt, or a shorter dt", 0.5 / dt)),
            );
        }
    }
    // A posture at the bottom of the stack is the usual null-space filler: it is meant to be
    // only partly met, so its rows do not count.
    let counted = match stack_tasks.split_last() {
        Some((last, rest)) if last.kind.name == "posture" => rest,
        _ => &stack_tasks[..],
    };
    let rows: usize = counted.iter().map(|t| p.rows(t)).sum();
    if dof > 0 && rows > dof {
        if let (Some((_, first)), Some((_, last))) = (p.stack.first(), p.stack.last()) {
            diags.push(
                Diagnostic::new(
                    Code::StackOverDof,
                    first.join(*last),
                    format!("the stack has {rows} rows but the robot has {dof} DOF"),
                )
                .label("more rows than joints")
                .help("the lowest tasks can only be partly met; this is intended if you want layer 2 to choose"),
            );
        }
    }
    let pushed: HashSet<&str> = p
        .scenario
        .iter()
        .filter_map(|t| match &t.action {
            super::program::ActionDecl::Push(n) => Some(n.as_str()),
            _ => None,
        })
        .collect();
    let in_variant_stacks = variant_stack_names(files);
    // Only the script's own tasks: a library (std.moments) declares more than a script uses.
    let root = p.root_span.file;
    for t in p.tasks.iter().filter(|t| t.span.file == root) {
        if !p.stack.is_empty()
            && !in_stack.contains(t.name.as_str())
            && !pushed.contains(t.name.as_str())
            && !in_variant_stacks.contains(&t.name)
        {
            diags.push(
                Diagnostic::new(Code::TaskUnused, t.name_span, format!("task `{}` is in no stack", t.name))
                    .label("never used")
                    .help("add it to the `stack`, push it in the `scenario`, or delete it"),
            );
        }
    }
    let avoid_off = p.section(Section::Avoidance).off;
    let remove_off = p.section(Section::Remove).off;
    if avoid_off && remove_off {
        for c in &p.constraints {
            diags.push(
                Diagnostic::new(
                    Code::ConstraintInert,
                    c.name_span,
                    format!("constraint `{}` has no effect: avoidance and remove are both off", c.name),
                )
                .label("nothing acts on it")
                .help("switch on `avoidance` or `remove`, or delete the constraint"),
            );
        }
    }
    // Unused constants of the root file (the stdlib's are there to be used or not).
    if let Some(root) = files.last() {
        let mut used = HashSet::new();
        for f in files {
            for i in &f.items {
                names_in_item(i, &mut used);
            }
        }
        for i in &root.items {
            if let Item::Let(l) = i {
                if !used.contains(&l.name.name) {
                    diags.push(
                        Diagnostic::new(
                            Code::UnusedLet,
                            l.name.span,
                            format!("constant `{}` is never used", l.name.name),
                        )
                        .label("unused")
                        .help("delete it, or use it (`--set` can only override constants that are used)"),
                    );
                }
            }
        }
    }
}

fn target_points(p: &Program) -> usize {
    let Some(t) = p.section(Section::Scene).fields.get("target") else {
        return 0;
    };
    match &t.kind {
        // The target's own lowering says how many dots it has.
        super::value::ValKind::Bound(b) => match b.builtin.lower {
            super::lower::Lower::Target(dots) => {
                let missing = super::lower::Missing::default();
                dots(&missing.of(b.builtin.name, &b.args, t.span, p)).len()
            }
            _ => 0,
        },
        _ => 0,
    }
}

fn variant_stack_names(files: &[File]) -> HashSet<String> {
    let mut out = HashSet::new();
    for f in files {
        for i in &f.items {
            if let Item::Variant(v) = i {
                for vi in &v.items {
                    if let Item::Stack(s) = vi {
                        out.extend(s.tasks.iter().map(|t| t.name.clone()));
                    }
                }
            }
        }
    }
    out
}

fn names_in_item(i: &Item, out: &mut HashSet<String>) {
    match i {
        Item::Let(l) => names_in_expr(&l.value, out),
        Item::Decl(d) => {
            names_in_call(&d.call, out);
            d.modifiers.iter().for_each(|m| names_in_expr(&m.value, out));
        }
        Item::Section(s) => {
            if let SectionBody::Fields(fs) = &s.body {
                fs.iter().for_each(|f| names_in_expr(&f.value, out));
            }
        }
        Item::Scenario(s) => {
            for t in &s.entries {
                names_in_expr(&t.time, out);
                match &t.action {
                    Action::Set { value, .. } => names_in_expr(value, out),
                    Action::Move { to, over, .. } => {
                        names_in_expr(to, out);
                        if let Some(o) = over {
                            names_in_expr(o, out);
                        }
                    }
                    _ => {}
                }
            }
        }
        Item::Expect(e) => match &e.predicate {
            Predicate::Bare(c) => names_in_call(c, out),
            Predicate::Event(c, cmp) => {
                names_in_call(c, out);
                if let Some((_, x)) = cmp {
                    names_in_expr(x, out);
                }
            }
            Predicate::Compare(c, _, x) => {
                names_in_call(c, out);
                names_in_expr(x, out);
            }
            _ => {}
        },
        Item::Variant(v) => v.items.iter().for_each(|x| names_in_item(x, out)),
        _ => {}
    }
}

fn names_in_call(c: &Call, out: &mut HashSet<String>) {
    c.args.iter().for_each(|a| names_in_expr(&a.value, out));
}

fn names_in_expr(e: &Expr, out: &mut HashSet<String>) {
    match &e.kind {
        ExprKind::Name(n) => {
            out.insert(n.clone());
        }
        ExprKind::List(xs) => xs.iter().for_each(|x| names_in_expr(x, out)),
        ExprKind::Call(c) => names_in_call(c, out),
        ExprKind::Neg(x) | ExprKind::Paren(x) => names_in_expr(x, out),
        ExprKind::Binary(_, a, b) => {
            names_in_expr(a, out);
            names_in_expr(b, out);
        }
        _ => {}
    }
}
