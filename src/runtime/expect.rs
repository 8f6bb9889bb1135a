//! `expect` statements checked against a finished run.

use super::outcome::{Outcome, RunResult};
use crate::compile::{ExpectPlan, ExpectPred, Measure, Plan};
use crate::vocab::EventKind;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ExpectResult {
    pub text: String,
    pub pass: bool,
    /// What was observed, in words.
    pub got: String,
    #[serde(skip)]
    pub span: crate::source::Span,
}

/// A measured value as a person reads it: six decimals (`0.989922`, `-300.012345`), and
/// three significant digits below 0.001, which six decimals would show as `0.000000`
/// (`3.95e-7`); `not finite` for an overflow.
fn measured(x: f64) -> String {
    if !x.is_finite() {
        return "not finite".into();
    }
    if x != 0.0 && x.abs() < 1e-3 {
        return format!("{x:.2e}");
    }
    format!("{x:.6}")
}

/// Checks every expectation; a script without any expects convergence.
pub fn check(plan: &Plan, r: &RunResult) -> Vec<ExpectResult> {
    if plan.expects.is_empty() {
        let pass = r.outcome == Outcome::Converged;
        return vec![ExpectResult {
            text: "converged (implicit)".into(),
            pass,
            got: r.outcome.name().into(),
            span: plan.span,
        }];
    }
    plan.expects.iter().map(|e| one(plan, r, e)).collect()
}

fn one(plan: &Plan, r: &RunResult, e: &ExpectPlan) -> ExpectResult {
    let task = |i: usize| plan.tasks[i].name.as_str();
    let (holds, got) = match &e.pred {
        ExpectPred::Converged => (r.outcome == Outcome::Converged, r.outcome.name().to_string()),
        ExpectPred::BudgetExhausted => (r.outcome == Outcome::BudgetExhausted, r.outcome.name().to_string()),
        ExpectPred::Failed(reason) => match &r.outcome {
            Outcome::Failed { reason: got, .. } => {
                (reason.is_none_or(|x| x == *got), format!("failed ({})", got.name()))
            }
            o => (false, o.name().to_string()),
        },
        ExpectPred::AllInStack => {
            let missing: Vec<&str> =
                plan.stack.iter().filter(|i| !r.final_stack.contains(i)).map(|&i| task(i)).collect();
            (
                missing.is_empty(),
                if missing.is_empty() { "all in the stack".into() } else { format!("out: {}", missing.join(", ")) },
            )
        }
        ExpectPred::Event { kind, task: t, by, before, count } => {
            // `before: K`: only the events logged before the first event of kind K (all of
            // them if none of kind K happened).
            let end = before.and_then(|k| r.events.iter().position(|ev| ev.kind == k)).unwrap_or(r.events.len());
            let n = r.events[..end]
                .iter()
                .filter(|ev| {
                    ev.kind == *kind
                        && t.is_none_or(|t| ev.task.as_deref() == Some(task(t)))
                        && by.is_none_or(|b| ev.by.as_deref() == Some(plan.constraints[b].name.as_str()))
                        && !(*kind == EventKind::Remove && ev.task.is_none())
                })
                .count() as f64;
            let holds = match count {
                Some((op, c)) => op.holds(n, *c),
                None => n >= 1.0,
            };
            (holds, format!("{n} such events"))
        }
        ExpectPred::Never(c) => {
            (!r.violated[*c], if r.violated[*c] { "violated".into() } else { "never violated".into() })
        }
        ExpectPred::FinalStack(want) => {
            let names: Vec<&str> = r.final_stack.iter().map(|&i| task(i)).collect();
            (&r.final_stack == want, format!("[{}]", names.join(", ")))
        }
        ExpectPred::Measure { measure, op, value } => {
            let x = match measure {
                Measure::Error(i) => r.final_error[*i],
                Measure::MaxError(i) => r.max_error[*i],
                Measure::Travel(j) => {
                    r.final_q.get(*j).copied().unwrap_or(0.0) - r.start_q.get(*j).copied().unwrap_or(0.0)
                }
                Measure::FinalJoint(j) => r.final_q.get(*j).copied().unwrap_or(0.0),
                Measure::MaxCost(c) => r.max_cost[*c],
                Measure::Iterations => r.iterations as f64,
                Measure::Events(k) => r.events.iter().filter(|e| e.kind == *k).count() as f64,
            };
            let got = match measure {
                // A joint's angle in radians, as the comparison reads it, and in degrees, as
                // a script most often writes it (`travel(joint: 4) ~= -300 deg`).
                Measure::Travel(j) | Measure::FinalJoint(j)
                    if !plan.robot.prismatic.get(*j).copied().unwrap_or(true) =>
                {
                    format!("{} rad, {:.2}°", measured(x), x.to_degrees())
                }
                _ => measured(x),
            };
            (op.holds(x, *value), got)
        }
    };
    let pass = holds != e.negated;
    ExpectResult { text: e.text.clone(), pass, got, span: e.span }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_small_measured_value_is_not_printed_as_zero() {
        assert_eq!(super::measured(3.95e-7), "3.95e-7");
        assert_eq!(super::measured(-9.7e-5), "-9.70e-5");
        assert_eq!(super::measured(0.0), "0.000000");
        assert_eq!(super::measured(0.989922), "0.989922");
        assert_eq!(super::measured(f64::INFINITY), "not finite");
    }
}
