//! What a run shows a person: the event timeline, the outcome, the expects; the trace
//! files (JSON Lines or CSV) and the one-object JSON summary.

pub mod trace;

use crate::compile::Plan;
use crate::runtime::expect::ExpectResult;
use crate::runtime::{Event, EventKind, Outcome, RunResult};
use crate::source::SourceMap;
use std::fmt::Write as _;

/// One timeline line for an event.
pub fn event_line(e: &Event) -> String {
    let subject = e.task.as_deref().unwrap_or("-");
    let mut line = format!("it {:>5}  t {:>7.2} s  {:<15} {:<10} {}", e.it, e.t, e.kind.name(), subject, e.why);
    if e.kind == EventKind::Remove && !e.criteria.is_empty() {
        let parts: Vec<String> = e
            .criteria
            .iter()
            .map(|c| {
                if c.protected {
                    format!("{} protected", c.task)
                } else {
                    format!("{} C1'={} C2={}", c.task, fixed(c.c1), fixed(c.c2))
                }
            })
            .collect();
        let _ = write!(line, "\n{:>34}criteria: {}", "", parts.join(", "));
    }
    line
}

/// The outcome in one line, with the script place of a failure.
pub fn outcome_line(map: &SourceMap, r: &RunResult) -> String {
    match &r.outcome {
        Outcome::Converged => format!("outcome: converged at it {} (t {:.2} s){}", r.iterations, r.t, unsolved(r)),
        Outcome::BudgetExhausted => {
            format!("outcome: budget exhausted after {} iterations (t {:.2} s){}", r.iterations, r.t, unsolved(r))
        }
        Outcome::Interrupted => {
            format!("outcome: interrupted after {} iterations (t {:.2} s){}", r.iterations, r.t, unsolved(r))
        }
        Outcome::Failed { reason, message, span } => {
            let at = span.map(|s| format!("\n  --> {}", crate::diag::place(map, s))).unwrap_or_default();
            format!("outcome: failed[{}] ({}): {message}{}{at}", reason.code(), reason.name(), unsolved(r))
        }
    }
}

/// What the outcome line adds when the hierarchy of QPs left levels unsolved: the run's
/// velocities were not its optima then.
fn unsolved(r: &RunResult) -> String {
    match &r.hqp {
        Some(h) if h.unsolved > 0 => format!(
            "; the HQP left a level unsolved in {} of {} iterations ({} level solves, see `qp_unsolved`)",
            h.unsolved, h.resolved, h.unsolved_levels
        ),
        _ => String::new(),
    }
}

/// The whole text report of `taskseq run`.
pub fn text(map: &SourceMap, plan: &Plan, r: &RunResult, expects: &[ExpectResult]) -> String {
    let mut out = String::new();
    let names: Vec<&str> = plan.stack.iter().map(|&i| plan.tasks[i].name.as_str()).collect();
    let variant = plan.variant.as_deref().map(|v| format!(" (variant {v})")).unwrap_or_default();
    let _ = writeln!(
        out,
        "run{variant}: dt {} ms, budget {} iterations, stack [{}]",
        plan.run.dt * 1000.0,
        plan.run.max_steps,
        names.join(", ")
    );
    if plan.resolution != crate::compile::Resolution::Paper {
        let _ = writeln!(out, "resolution: {} (a hierarchy of QPs, the hard limits first)", plan.resolution.name());
    }
    for e in &r.events {
        let _ = writeln!(out, "{}", event_line(e));
    }
    let _ = writeln!(out, "{}", outcome_line(map, r));
    if let Some(q) = &r.qp {
        let _ = writeln!(
            out,
            "qp check ({}): {} of {} commands broke a hard limit the QP could meet, {} infeasible, {} unsolved; max |qd_qp − qd_sot| = {:.3e}",
            plan.qp_check.mode.name(),
            q.corrected,
            q.checked,
            q.infeasible,
            q.unsolved,
            q.max_distance
        );
    }
    if let Some(h) = &r.hqp {
        let _ = writeln!(
            out,
            "hqp: {} iterations, {} with a level unsolved ({} level solves), {} with limits that could not all hold",
            h.resolved, h.unsolved, h.unsolved_levels, h.loosened
        );
    }
    let fin: Vec<&str> = r.final_stack.iter().map(|&i| plan.tasks[i].name.as_str()).collect();
    let _ = writeln!(out, "final stack: [{}]", fin.join(", "));
    for (i, t) in plan.tasks.iter().enumerate() {
        let (e, max) = (sci(r.final_error[i]), sci(r.max_error[i]));
        let _ = writeln!(out, "  {:<10} |e| = {e}  (tol {:.0e}, max {max})", t.name, t.tol);
    }
    for (i, c) in plan.constraints.iter().enumerate() {
        let v = if r.max_cost[i].is_finite() { format!("{:.4}", r.max_cost[i]) } else { NOT_FINITE.into() };
        let _ = writeln!(out, "  {:<10} max V = {v}  (threshold {})", c.name, c.threshold);
    }
    let passed = expects.iter().filter(|e| e.pass).count();
    for e in expects {
        let _ = writeln!(out, "{} expect {}  [{}]", if e.pass { "pass" } else { "FAIL" }, e.text, e.got);
    }
    let _ = writeln!(out, "{} passed, {} failed", passed, expects.len() - passed);
    out
}

/// What the text report shows for a number that overflowed (never `inf` or `NaN`).
const NOT_FINITE: &str = "not finite";

fn fixed(x: f64) -> String {
    if x.is_finite() { format!("{x:.3}") } else { NOT_FINITE.into() }
}

fn sci(x: f64) -> String {
    if x.is_finite() { format!("{x:.3e}") } else { NOT_FINITE.into() }
}

#[derive(serde::Serialize)]
struct JsonSummary<'a> {
    outcome: &'static str,
    reason: Option<&'static str>,
    /// The stable code of a failure (`R0101` …) and the declaration at fault.
    code: Option<&'static str>,
    message: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    file: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    line: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    column: Option<usize>,
    iterations: usize,
    #[serde(serialize_with = "crate::runtime::finite::num")]
    t: f64,
    stack: Vec<&'a str>,
    events: &'a [Event],
    expects: &'a [ExpectResult],
    /// The QP check's counts, when it was on.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "qp_stats")]
    qp: Option<&'a crate::runtime::outcome::QpStats>,
    /// The hierarchy of QPs' counts, under the `hqp` resolutions.
    #[serde(skip_serializing_if = "Option::is_none")]
    hqp: Option<&'a crate::runtime::outcome::HqpStats>,
}

/// The QP counts, their distance finite (else an error, never a `null`).
fn qp_stats<S: serde::Serializer>(q: &Option<&crate::runtime::outcome::QpStats>, s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    match q {
        Some(q) if !q.max_distance.is_finite() => {
            Err(serde::ser::Error::custom(format!("a non-finite number ({}) where a number belongs", q.max_distance)))
        }
        q => q.serialize(s),
    }
}

/// The one JSON object of `taskseq run --format json`; an error when a number in it is
/// not finite (never a `null` in its place).
pub fn json(map: &SourceMap, plan: &Plan, r: &RunResult, expects: &[ExpectResult]) -> serde_json::Result<String> {
    let (reason, message, span) = match &r.outcome {
        Outcome::Failed { reason, message, span } => (Some(*reason), Some(message.as_str()), *span),
        _ => (None, None, None),
    };
    let at = span.map(|s| map.locate(s));
    let s = JsonSummary {
        outcome: r.outcome.name(),
        reason: reason.map(|r| r.name()),
        code: reason.map(|r| r.code()),
        message,
        file: at.as_ref().map(|l| l.file.clone()),
        line: at.as_ref().map(|l| l.line),
        column: at.as_ref().map(|l| l.column),
        iterations: r.iterations,
        t: r.t,
        stack: r.final_stack.iter().map(|&i| plan.tasks[i].name.as_str()).collect(),
        events: &r.events,
        expects,
        qp: r.qp.as_ref(),
        hqp: r.hqp.as_ref(),
    };
    serde_json::to_string_pretty(&s)
}

/// The plan's start joints as a script writes them, `joints(0.1 m, …, 30 deg)` on the
/// gantry (`[0.1, …]` on a generic robot), so that a replayed sample can be pasted into
/// the script's start.
pub fn start_line(plan: &Plan) -> String {
    if matches!(plan.robot.model, crate::compile::RobotModel::Generic) {
        let q: Vec<String> = plan.start.iter().map(|q| format!("{q:.6}")).collect();
        return format!("[{}]", q.join(", "));
    }
    let joints: Vec<String> = plan
        .start
        .iter()
        .zip(&plan.robot.prismatic)
        .map(|(&q, &p)| if p { format!("{:.6} m", q) } else { format!("{:.4} deg", q.to_degrees()) })
        .collect();
    format!("joints({})", joints.join(", "))
}
