//! What a declaration needs of the rest of the program, once everything is bound: the
//! `fits` of its row in the built-in table (the robot's joints, the target's dots, the
//! robot's limits).

use super::lower::{Lower, Missing};
use super::program::{Declared, Program};
use super::value::Val;
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::vocab::Section;

/// Every declaration against its row's `fits`.
pub fn all(p: &Program, diags: &mut Diagnostics) {
    for d in p.tasks.iter().chain(&p.constraints).chain(&p.objects) {
        if let Some(fits) = d.kind.fits {
            fits(d, p, diags);
        }
    }
}

/// `linear(A, b)`: one column of A per joint, one value of b per row of A.
pub fn linear(t: &Declared, p: &Program, diags: &mut Diagnostics) {
    let dof = p.dof();
    let rows = t.args.get("A").and_then(Val::elements).unwrap_or_default();
    let cols = rows.first().and_then(|r| r.elements()).map(|e| e.len()).unwrap_or(0);
    if let Some(a) = t.args.get("A").filter(|_| dof > 0 && cols != dof) {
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

/// `point(k)`: a dot the target has.
pub fn point(t: &Declared, p: &Program, diags: &mut Diagnostics) {
    let Some(k) = t.args.get("k") else { return };
    let n = target_dots(p);
    let kv = k.num().unwrap_or(0.0) as usize;
    if n > 0 && kv > n {
        diags.push(
            Diagnostic::new(Code::OutOfRange, k.span, format!("the target has {n} dots, there is no dot {kv}"))
                .label("no such dot")
                .help(format!("dots are numbered 1 to {n}")),
        );
    }
}

/// A frame task (and `obstacle(link:)`): its link on the chain.
pub fn frame(t: &Declared, p: &Program, diags: &mut Diagnostics) {
    let Some(chain) = &p.robot.chain else { return };
    if let Some(super::value::Val { kind: super::value::ValKind::Str(name), span }) = t.args.get("link") {
        if chain.link(name).is_none() {
            diags.push(
                Diagnostic::new(Code::UrdfUnknownLink, *span, format!("`{name}` is not a link of the chain"))
                    .label("no such link")
                    .help(link_hint(chain, name)),
            );
        }
    }
}

/// What to write instead of a name that is no link of the chain: the nearest link, or all.
pub fn link_hint(chain: &crate::robot::Chain, name: &str) -> String {
    let links = chain.links.iter().map(|l| l.name.as_str());
    crate::diag::did_you_mean(name, links.clone()).map(|c| format!("did you mean `{c}`?")).unwrap_or_else(|| {
        format!("the chain's links: {}", links.map(|l| format!("`{l}`")).collect::<Vec<_>>().join(", "))
    })
}

/// `obstacle(link: …)`: a link of a URDF chain that has a collision shape.
pub fn obstacle(c: &Declared, p: &Program, diags: &mut Diagnostics) {
    let Some(v) = c.args.get("link") else { return };
    let Some(chain) = &p.robot.chain else {
        diags.push(
            Diagnostic::new(Code::Unavailable, v.span, "`link:` is not available on this robot")
                .label("needs a robot's links")
                .help("keep a link away on a robot read from its URDF: `robot urdf(\"arm.urdf\")`"),
        );
        return;
    };
    frame(c, p, diags);
    let shaped = |l: &crate::robot::chain::ChainLink| {
        l.collisions.iter().any(|k| !matches!(k.geometry, crate::robot::Geometry::Mesh { .. }))
    };
    if let super::value::ValKind::Str(name) = &v.kind {
        if chain.links.iter().find(|l| &l.name == name).is_some_and(|l| !shaped(l)) {
            let with: Vec<&str> = chain.links.iter().filter(|l| shaped(l)).map(|l| l.name.as_str()).collect();
            diags.push(
                Diagnostic::new(
                    Code::MissingArgument,
                    v.span,
                    format!("link `{name}` has no collision shape to keep away"),
                )
                .label("no box, cylinder, sphere or capsule")
                .help(format!("links with one: {}", if with.is_empty() { "none".into() } else { with.join(", ") })),
            );
        }
    }
}

/// `joint_limits`: a robot with finite limits.
pub fn joint_limits(c: &Declared, p: &Program, diags: &mut Diagnostics) {
    if let Some(chain) = &p.robot.chain {
        let open: Vec<&str> = chain
            .joints
            .iter()
            .filter(|j| !(j.lower.is_finite() && j.upper.is_finite()))
            .map(|j| j.name.as_str())
            .collect();
        if !open.is_empty() {
            diags.push(
                Diagnostic::new(Code::MissingArgument, c.span, "`joint_limits` needs finite joint limits")
                    .label(format!("continuous in the URDF: {}", open.join(", ")))
                    .help("give those joints `type=\"revolute\"` and a `<limit lower=… upper=…>` in the URDF"),
            );
        }
        return;
    }
    let list = |k: &str| matches!(p.robot.fields.get(k).map(|v| &v.kind), Some(super::value::ValKind::List(_)));
    if !list("q_min") || !list("q_max") {
        diags.push(
            Diagnostic::new(Code::MissingArgument, c.span, "`joint_limits` needs finite joint limits")
                .label("the robot has unlimited joints")
                .help("give the robot `q_min` and `q_max`"),
        );
    }
}

/// How many dots the scene's target has: its own lowering says.
fn target_dots(p: &Program) -> usize {
    let Some(t) = p.section(Section::Scene).fields.get("target") else {
        return 0;
    };
    match &t.kind {
        super::value::ValKind::Bound(b) => match b.builtin.lower {
            Lower::Target(dots) => {
                let missing = Missing::default();
                dots(&missing.of(b.builtin.name, &b.args, t.span, p)).len()
            }
            _ => 0,
        },
        _ => 0,
    }
}
