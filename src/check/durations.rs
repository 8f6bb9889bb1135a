//! W0007: a duration written without a unit is read in seconds; more than a minute is
//! almost always a forgotten `ms` (`remove { horizon: 400 }` predicts 400 s ahead).

use crate::diag::{Code, Diagnostic};
use crate::syntax::ast::{Action, Call, Expr, ExprKind, File, Item, SectionBody};

/// Longer than this, a bare duration is suspect (seconds).
const MINUTE: f64 = 60.0;

/// The settings whose value is a duration: (section, field).
const FIELDS: &[(&str, &str)] = &[("run", "dt"), ("remove", "horizon")];

/// Warnings for every bare number over a minute where a duration is read.
pub fn lint(file: &File) -> Vec<Diagnostic> {
    let mut out = vec![];
    items(&file.items, &mut out);
    out
}

fn items(list: &[Item], out: &mut Vec<Diagnostic>) {
    for item in list {
        match item {
            Item::Section(s) => {
                if let SectionBody::Fields(fields) = &s.body {
                    for f in fields {
                        if FIELDS.contains(&(s.keyword.name.as_str(), f.key.name.as_str())) {
                            bare(&f.value, &format!("{}.{}", s.keyword.name, f.key.name), out);
                        }
                        calls(&f.value, out);
                    }
                }
            }
            Item::Scenario(sc) => {
                for t in &sc.entries {
                    if let Action::Move { over: Some(e), .. } = &t.action {
                        bare(e, "move … over", out);
                    }
                }
            }
            Item::Variant(v) => items(&v.items, out),
            _ => {}
        }
    }
}

/// `random(seed, amplitude, duration: 90)` inside a setting.
fn calls(e: &Expr, out: &mut Vec<Diagnostic>) {
    match &e.kind {
        ExprKind::Call(c) => call(c, out),
        ExprKind::List(xs) => xs.iter().for_each(|x| calls(x, out)),
        _ => {}
    }
}

fn call(c: &Call, out: &mut Vec<Diagnostic>) {
    if c.name.name != "random" {
        return;
    }
    for (i, a) in c.args.iter().enumerate() {
        let named = a.name.as_ref().map(|n| n.name == "duration");
        if named.unwrap_or(i == 2) {
            bare(&a.value, "random(duration)", out);
        }
    }
}

fn bare(e: &Expr, what: &str, out: &mut Vec<Diagnostic>) {
    if let ExprKind::Number { value, unit: None, text } = &e.kind {
        if *value > MINUTE {
            out.push(
                Diagnostic::new(
                    Code::LongBareDuration,
                    e.span,
                    format!("{what} `{text}` has no unit: it is {value} s"),
                )
                .label("read in seconds")
                .help(format!("write the unit: `{text} ms`, or `{text} s` if you mean more than a minute")),
            );
        }
    }
}
