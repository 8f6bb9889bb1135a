//! The robot's joint limits: `q_min` below `q_max`, and a start inside them.

use super::program::Program;
use super::value::{Val, ValKind};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::vocab::{RobotKind, Section};

/// The elements of a list field, when it is one.
fn items(v: Option<&Val>) -> Option<&[Val]> {
    match &v?.kind {
        ValKind::List(xs) => Some(xs),
        _ => None,
    }
}

/// A URDF robot's start inside the limits of its chain.
fn urdf_start(p: &Program, chain: &crate::robot::Chain, diags: &mut Diagnostics) {
    let Some(start) = items(p.section(Section::Scene).fields.get("start")) else { return };
    for (q, j) in start.iter().zip(&chain.joints) {
        let Some(x) = q.num() else { continue };
        let (side, bound) = if x < j.lower {
            ("below", j.lower)
        } else if x > j.upper {
            ("above", j.upper)
        } else {
            continue;
        };
        diags.push(
            Diagnostic::new(
                Code::OutOfRange,
                q.span,
                format!("joint `{}` starts at {x}, {side} its URDF limit {bound}", j.name),
            )
            .label("outside the joint limits")
            .help("start the robot inside its limits: the first iteration would fail"),
        );
    }
}

pub fn limits(p: &Program, diags: &mut Diagnostics) {
    if let Some(chain) = &p.robot.chain {
        urdf_start(p, chain, diags);
        return;
    }
    let f = &p.robot.fields;
    let (lo, hi) = (items(f.get("q_min")), items(f.get("q_max")));
    if let (Some(lo), Some(hi)) = (lo, hi) {
        for (j, (a, b)) in lo.iter().zip(hi).enumerate() {
            let (Some(x), Some(y)) = (a.num(), b.num()) else { continue };
            if x >= y {
                diags.push(
                    Diagnostic::new(
                        Code::OutOfRange,
                        a.span,
                        format!("joint {}: q_min {x} is not below q_max {y}", j + 1),
                    )
                    .label("not below q_max")
                    .note(b.span, "q_max of this joint")
                    .help("give each joint a lower limit below its upper limit"),
                );
            }
        }
    }
    let start = if p.robot.model == RobotKind::Gantry {
        items(p.section(Section::Scene).fields.get("start"))
    } else {
        items(f.get("start"))
    };
    if let Some(start) = start {
        for (j, q) in start.iter().enumerate() {
            let Some(x) = q.num() else { continue };
            let crossed = |l: &[Val], h: &[Val]| matches!((l.get(j).and_then(Val::num), h.get(j).and_then(Val::num)), (Some(a), Some(b)) if a >= b);
            if lo.zip(hi).is_some_and(|(l, h)| crossed(l, h)) {
                continue; // reported above
            }
            let below = lo.and_then(|l| l.get(j)).and_then(Val::num).filter(|m| x < *m);
            let above = hi.and_then(|h| h.get(j)).and_then(Val::num).filter(|m| x > *m);
            if let Some(bound) = below.or(above) {
                let side = if below.is_some() { "below q_min" } else { "above q_max" };
                diags.push(
                    Diagnostic::new(Code::OutOfRange, q.span, format!("joint {} starts at {x}, {side} {bound}", j + 1))
                        .label("outside the joint limits")
                        .help("start the robot inside its limits: the first iteration would fail"),
                );
            }
        }
    }
}
