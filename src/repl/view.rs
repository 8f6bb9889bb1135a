//! What the REPL prints about a run: `:stack`, `:show`, where a run stands, its end.

use super::error::{Kind, ReplError};
use crate::diag::did_you_mean;
use crate::runtime::stack::Status;
use crate::runtime::{EventKind, Runner, StepStatus};
use crate::source::SourceMap;
use std::fmt::Write as _;

/// `it 20  t 0.80 s  stack [eG, eAlpha, eZ, eR]`, and the outcome once the run is over.
pub fn status(map: &SourceMap, runner: &Runner) -> String {
    let s = runner.state();
    let mut out = format!("it {}  t {:.2} s  stack [{}]", s.it, s.t(), s.stack.names().join(", "));
    if runner.outcome().is_some() {
        let r = runner.fork().finish();
        let _ = write!(out, "\n{}", crate::report::outcome_line(map, &r));
    }
    out
}

/// The end of a run: the outcome, the final stack and errors, every `expect`.
pub fn finished(map: &SourceMap, runner: &Runner) -> String {
    let r = runner.fork().finish();
    let plan = runner.plan();
    let expects = crate::runtime::expect::check(plan, &r);
    let full = crate::report::text(map, plan, &r, &expects);
    // The report without its header and its timeline (already printed step by step).
    let from = full.find("outcome:").unwrap_or(0);
    full[from..].to_string()
}

/// `:stack`: the order, protection, error norms; what is out and why; the look-ahead.
pub fn stack(runner: &Runner) -> String {
    let plan = runner.plan();
    let s = runner.state();
    let st = &s.stack;
    let norms: Vec<Option<f64>> = match runner.snapshot() {
        Ok(snap) => snap.tasks.iter().map(|t| Some(t.e.norm())).collect(),
        Err(_) => vec![None; plan.tasks.len()],
    };
    let width = plan.tasks.iter().map(|t| t.name.len()).max().unwrap_or(4).max(4);
    let mut out = format!("it {}  t {:.2} s{}\n", s.it, s.t(), running(runner));
    for (level, &i) in st.order().iter().enumerate() {
        let norm = norms[i].map_or("?".into(), |n| format!("{n:.3e}"));
        let mark = if norm_ok(norms[i], s.tols[i]) { "✓" } else { " " };
        let protected = if st.is_protected(i) { "  protected" } else { "" };
        let _ = writeln!(
            out,
            "  {:>2}. {:<width$}  |e| {norm} {mark} (tol {:.0e}, gain {}){protected}",
            level + 1,
            plan.tasks[i].name,
            s.tols[i],
            s.gains[i],
        );
    }
    if st.order().is_empty() {
        out.push_str("  (the stack is empty)\n");
    }
    if runner.rung() != crate::runtime::fallback::Rung::Script {
        let since = runner.events().iter().rev().find(|e| e.kind == crate::vocab::EventKind::Fallback).map(|e| e.it);
        let _ = writeln!(
            out,
            "  ladder: {} since it {} (no progress; a new plan gives the script's method back)",
            runner.rung().describe(),
            since.unwrap_or(0)
        );
    }
    if let Some(l) = st.lookahead() {
        let _ = writeln!(out, "  look-ahead: {} since it {} (watching {})", l.name, l.started, st.task_name(l.watched));
    }
    for o in st.out() {
        let _ = writeln!(
            out,
            "  out: {:<width$}  removed by {} at it {} (layer 3 puts it back when it is safe)",
            st.task_name(o.task),
            st.constraint_name(o.by),
            o.since
        );
    }
    for i in 0..plan.tasks.len() {
        let line = match st.status(i) {
            Status::TakenOut { origin, since } => {
                format!(
                    "taken out by the {} at it {since}",
                    if origin == crate::runtime::Origin::User { "user" } else { "scenario" }
                )
            }
            Status::NeverPushed => "never pushed".into(),
            _ => continue,
        };
        let _ = writeln!(out, "  out: {:<width$}  {line}", plan.tasks[i].name);
    }
    out
}

fn norm_ok(norm: Option<f64>, tol: f64) -> bool {
    norm.is_some_and(|n| n < tol)
}

fn running(runner: &Runner) -> String {
    match runner.outcome() {
        None => String::new(),
        Some(o) => format!("  (run over: {})", o.name()),
    }
}

/// `:show NAME`: a task, a constraint or an object.
pub fn show(map: &SourceMap, runner: &Runner, name: &str) -> Result<String, ReplError> {
    let plan = runner.plan();
    if let Some(i) = plan.tasks.iter().position(|t| t.name == name) {
        return Ok(show_task(map, runner, i));
    }
    if let Some(i) = plan.constraints.iter().position(|c| c.name == name) {
        let c = &plan.constraints[i];
        let s = runner.state();
        let mut out = format!("{}\n", map.snippet(c.span).trim());
        match runner.snapshot() {
            Ok(snap) => {
                let _ = write!(out, "  V = {:.6}", snap.constraints[i].v);
            }
            Err(f) => {
                let _ = write!(out, "  V unknown: {}", f.message);
            }
        }
        let _ = writeln!(out, "  (threshold {}, weight {})", s.thresholds[i], s.weights[i]);
        let removed: Vec<String> = runner
            .events()
            .iter()
            .filter(|e| e.kind == EventKind::Remove && e.by.as_deref() == Some(name))
            .map(|e| format!("{} at it {}", e.task.as_deref().unwrap_or("nothing"), e.it))
            .collect();
        if !removed.is_empty() {
            let _ = writeln!(out, "  removed: {}", removed.join(", "));
        }
        return Ok(out);
    }
    if let Some(o) = plan.objects.iter().find(|o| o.name == name) {
        return Ok(format!(
            "{}\n  centre at the start [{:.3}, {:.3}, {:.3}] m\n",
            map.snippet(o.span).trim(),
            o.center[0],
            o.center[1],
            o.center[2]
        ));
    }
    let all = plan
        .tasks
        .iter()
        .map(|t| t.name.as_str())
        .chain(plan.constraints.iter().map(|c| c.name.as_str()))
        .chain(plan.objects.iter().map(|o| o.name.as_str()));
    let help = match did_you_mean(name, all) {
        Some(c) => format!("did you mean `{c}`?"),
        None => "`:show` takes a task, a constraint or an object (`:stack` lists the tasks)".into(),
    };
    Err(ReplError::new(Kind::UnknownName, format!("no task, constraint or object `{name}`")).help(help))
}

fn show_task(map: &SourceMap, runner: &Runner, i: usize) -> String {
    let plan = runner.plan();
    let t = &plan.tasks[i];
    let s = runner.state();
    let st = &s.stack;
    let mut out = format!("{}\n", map.snippet(t.span).trim());
    let place = match st.status(i) {
        Status::InStack => {
            let level = st.order().iter().position(|&x| x == i).map_or(0, |p| p + 1);
            format!("in the stack, level {level} of {}", st.order().len())
        }
        Status::RemovedBy { constraint, since } => {
            format!("out: removed by {} at it {since}", st.constraint_name(constraint))
        }
        Status::TakenOut { since, .. } => format!("out: taken out at it {since}"),
        Status::NeverPushed => "never pushed".into(),
    };
    let protected = if st.is_protected(i) { ", protected" } else { "" };
    let rows = if t.rows == 1 { "1 row".to_string() } else { format!("{} rows", t.rows) };
    let _ = writeln!(out, "  {place}{protected}; gain {}, tol {:.0e}, {rows}", s.gains[i], s.tols[i]);
    match runner.snapshot() {
        Ok(snap) => {
            let e = &snap.tasks[i];
            let vals: Vec<String> = e.e.iter().map(|x| format!("{x:.4e}")).collect();
            let _ = writeln!(out, "  e = [{}]  |e| = {:.4e}", vals.join(", "), e.e.norm());
            let sv = crate::math::singular_values(&e.j);
            let top = sv.iter().copied().fold(0.0, f64::max);
            let tol = plan.solver.rel_tol * e.j.norm() + plan.solver.abs_tol;
            let rank = sv.iter().filter(|&&x| x > tol).count();
            let svs: Vec<String> = sv.iter().map(|x| format!("{x:.3e}")).collect();
            let _ = writeln!(
                out,
                "  J: {}×{}, rank {rank}, singular values [{}]{}",
                e.j.nrows(),
                e.j.ncols(),
                svs.join(", "),
                if top > 0.0 { "" } else { " (zero)" }
            );
        }
        Err(f) => {
            let _ = writeln!(out, "  cannot sense the task here: {}", f.message);
        }
    }
    let last = runner
        .events()
        .iter()
        .rev()
        .find(|e| e.kind == EventKind::Remove && e.criteria.iter().any(|c| c.task == t.name));
    if let Some(e) = last {
        if let Some(c) = e.criteria.iter().find(|c| c.task == t.name) {
            let by = e.by.as_deref().unwrap_or("?");
            let what = if c.protected { "protected".to_string() } else { format!("C1'={:.3} C2={:.3}", c.c1, c.c2) };
            let _ = writeln!(out, "  criteria at the last removal (it {}, by {by}): {what}", e.it);
        }
    }
    out
}

/// The events of some steps and where the run stands.
pub fn steps(events: &[crate::runtime::Event], map: &SourceMap, runner: &Runner, last: &StepStatus) -> String {
    let mut out = String::new();
    // A user's edit was printed when it was made.
    for e in events.iter().filter(|e| !e.why.starts_with("user: ")) {
        let _ = writeln!(out, "{}", crate::report::event_line(e));
    }
    if matches!(last, StepStatus::Done(_)) {
        out.push_str(&finished(map, runner));
    } else {
        let _ = writeln!(out, "{}", status(map, runner));
    }
    out
}
