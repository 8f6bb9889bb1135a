//! Whole-program checks: dimensions that must agree, and the warnings.

use super::program::{Declared, Program};
use super::value::Val;
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::syntax::ast::*;
use crate::vocab::{RobotKind, Section};
use std::collections::{HashMap, HashSet};

pub fn lints(p: &Program, files: &[File], clean: bool, diags: &mut Diagnostics) {
    super::limits::limits(p, diags);
    // Errors: what each declaration needs of the robot and the scene (its row's `fits`).
    super::fits::all(p, diags);
    let camera_on_arm = p.robot.model == RobotKind::Urdf && p.section(Section::Camera).fields.contains_key("px");
    if (p.robot.model == RobotKind::Gantry || camera_on_arm) && clean {
        scene_complete(p, diags);
    }
    // Warnings.
    // The first task of each name, as `Program::task` finds it: one pass, not one per entry.
    let mut by_name: HashMap<&str, &Declared> = HashMap::with_capacity(p.tasks.len());
    for t in &p.tasks {
        by_name.entry(t.name.as_str()).or_insert(t);
    }
    let stack: Vec<&Declared> = p.stack.iter().filter_map(|(n, _)| by_name.get(n.as_str()).copied()).collect();
    transition_slow(p, &stack, diags);
    gains_too_high(p, diags);
    stack_over_dof(p, &stack, diags);
    tasks_unused(p, files, diags);
    constraints_inert(p, diags);
    lets_unused(files, diags);
}

fn scene_complete(p: &Program, diags: &mut Diagnostics) {
    let scene = p.section(Section::Scene);
    for key in ["target", "start", "desired"] {
        if !scene.fields.contains_key(key) {
            diags.push(
                Diagnostic::new(Code::MissingArgument, scene.span, format!("the camera's scene needs `{key}`"))
                    .help("declare it in `scene { ... }`, e.g. `import std.gantry` gives defaults"),
            );
        }
    }
}

/// The transition's μ above every gain of the stack (17).
fn transition_slow(p: &Program, stack: &[&Declared], diags: &mut Diagnostics) {
    let transition = p.section(Section::Transition);
    let Some(mu) = transition.fields.get("mu").filter(|_| !transition.off) else { return };
    let mv = mu.num().unwrap_or(0.0);
    if let Some(t) = stack.iter().find(|t| t.modifier("gain") >= mv) {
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

/// e(t+dt) = (1 − λ dt) e(t): past λ dt = 1 the error changes sign every period.
fn gains_too_high(p: &Program, diags: &mut Diagnostics) {
    let dt = p.section(Section::Run).fields.get("dt").and_then(Val::num).unwrap_or(0.04);
    for t in p.tasks.iter().filter(|t| t.span.file == p.root_span.file) {
        let gain = t.modifier("gain");
        if gain * dt >= 1.0 {
            let span = t.modifiers.get("gain").map(|v| v.span).unwrap_or(t.name_span);
            let m =
                format!("gain {gain} with dt {dt} s gives λ·dt = {:.2}: the error overshoots every period", gain * dt);
            diags.push(
                Diagnostic::new(Code::GainTooHigh, span, m)
                    .label("too high for the period")
                    .help(format!("keep λ·dt well below 1: a gain under {:.3} at this dt, or a shorter dt", 0.5 / dt)),
            );
        }
    }
}

/// A task on every joint (a posture) at the bottom of the stack is the usual null-space
/// filler: it is meant to be only partly met, so its rows do not count.
fn stack_over_dof(p: &Program, stack: &[&Declared], diags: &mut Diagnostics) {
    let dof = p.dof();
    let counted = match stack.split_last() {
        Some((last, rest)) if last.kind.rows == super::builtins::Rows::Dof => rest,
        _ => stack,
    };
    let rows: usize = counted.iter().map(|t| p.rows(t)).sum();
    if dof == 0 || rows <= dof {
        return;
    }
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

/// Only the script's own tasks: a library (std.moments) declares more than a script uses.
fn tasks_unused(p: &Program, files: &[File], diags: &mut Diagnostics) {
    if p.stack.is_empty() {
        return;
    }
    let in_stack: HashSet<&str> = p.stack.iter().map(|(n, _)| n.as_str()).collect();
    let pushed: HashSet<&str> = p
        .scenario
        .iter()
        .filter_map(|t| match &t.action {
            super::program::ActionDecl::Push(n) => Some(n.as_str()),
            _ => None,
        })
        .collect();
    let in_variant_stacks = variant_stack_names(files);
    for t in p.tasks.iter().filter(|t| t.span.file == p.root_span.file) {
        let n = t.name.as_str();
        if !in_stack.contains(n) && !pushed.contains(n) && !in_variant_stacks.contains(n) {
            diags.push(
                Diagnostic::new(Code::TaskUnused, t.name_span, format!("task `{n}` is in no stack"))
                    .label("never used")
                    .help("add it to the `stack`, push it in the `scenario`, or delete it"),
            );
        }
    }
}

fn constraints_inert(p: &Program, diags: &mut Diagnostics) {
    if !(p.section(Section::Avoidance).off && p.section(Section::Remove).off) {
        return;
    }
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

/// Unused constants of the root file (the stdlib's are there to be used or not).
fn lets_unused(files: &[File], diags: &mut Diagnostics) {
    let Some(root) = files.last() else { return };
    let mut used: HashSet<&str> = HashSet::new();
    for i in files.iter().flat_map(|f| f.items.iter()) {
        names_in_item(i, &mut |n| {
            used.insert(n);
        });
    }
    for i in &root.items {
        let Item::Let(l) = i else { continue };
        if !used.contains(l.name.name.as_str()) {
            diags.push(
                Diagnostic::new(Code::UnusedLet, l.name.span, format!("constant `{}` is never used", l.name.name))
                    .label("unused")
                    .help("delete it, or use it (`--set` can only override constants that are used)"),
            );
        }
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

/// Every bare name in an item's expressions, handed to `out` (a name as often as it occurs).
pub(super) fn names_in_item<'a>(i: &'a Item, out: &mut impl FnMut(&'a str)) {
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

fn names_in_call<'a>(c: &'a Call, out: &mut impl FnMut(&'a str)) {
    c.args.iter().for_each(|a| names_in_expr(&a.value, out));
}

fn names_in_expr<'a>(e: &'a Expr, out: &mut impl FnMut(&'a str)) {
    match &e.kind {
        ExprKind::Name(n) => out(n),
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
