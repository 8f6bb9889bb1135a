//! Task errors over time (the paper's figs 14, 20, 23): one curve per subtask, in the stack
//! or not, and the look-ahead task's error while it runs.

use super::data::Trace;
use super::style::{self, Draw, Mark, bounds, color};
use plotters::prelude::*;

/// The runs of consecutive rows where the look-ahead task is active: `(t, ‖e‖)` points.
fn lookahead_runs(trace: &Trace) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![];
    let mut open = false;
    for r in &trace.rows {
        match &r.lookahead {
            Some(l) if open => runs.last_mut().into_iter().for_each(|run| run.push((r.t, l.norm))),
            Some(l) => {
                runs.push(vec![(r.t, l.norm)]);
                open = true;
            }
            None => open = false,
        }
    }
    runs
}

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg(style::TALL, |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let tasks = &trace.header.tasks;
    let looks = lookahead_runs(trace);
    let all = trace.rows.iter().flat_map(|r| r.tasks.iter().map(|t| t.norm));
    let (_, hi) = bounds(all.chain(looks.iter().flatten().map(|p| p.1)));
    let (mut chart, y) = style::time_chart(root, trace, "Task errors", (0.0, hi))?;
    style::time_mesh(&mut chart, "error norm ‖e‖ (feature units)")?;
    for (i, task) in tasks.iter().enumerate() {
        let pts: Vec<(f64, f64)> = trace.rows.iter().filter_map(|r| r.tasks.get(i).map(|t| (r.t, t.norm))).collect();
        let c = color(i);
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
            .label(task.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    let name = trace.rows.iter().find_map(|r| r.lookahead.as_ref().map(|l| l.name.clone()));
    for (k, run) in looks.into_iter().enumerate() {
        let series = chart.draw_series(LineSeries::new(run, style::LOOKAHEAD.stroke_width(2)))?;
        if k == 0 {
            series
                .label(format!("{} (look-ahead)", name.clone().unwrap_or_default()))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style::LOOKAHEAD.stroke_width(2)));
        }
    }
    style::draw_marks(&mut chart, marks, (y.start, y.end), true)?;
    style::legend(&mut chart, SeriesLabelPosition::UpperRight)
}
