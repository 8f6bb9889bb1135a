//! Task errors over time (the paper's figs 14, 20, 23): one curve per subtask, in the stack
//! or not, and the look-ahead task's error while it runs.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, Sample, bounds, color};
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

/// The px of the secondary (right) axis that carries the look-ahead task's error.
const RIGHT_AXIS: u32 = 70;

/// The look-ahead task's error is a joint-space error: `e_art(qN)` one joint's (rad, or m
/// for a prismatic joint), the other strategies' a joint vector (m and rad).
pub fn lookahead_unit(trace: &Trace, name: &str) -> &'static str {
    let joint = name.strip_prefix("e_art(q").and_then(|r| r.strip_suffix(')')).and_then(|n| n.parse::<usize>().ok());
    match joint {
        Some(j) if trace.header.joints.prismatic.get(j.wrapping_sub(1)).copied().unwrap_or(false) => "m",
        Some(_) => "rad",
        None => "joint units: m, rad",
    }
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let tasks = &trace.header.tasks;
    let looks = lookahead_runs(trace);
    let name = trace.rows.iter().find_map(|r| r.lookahead.as_ref().map(|l| l.name.clone()));
    let (_, hi) = bounds(trace.rows.iter().flat_map(|r| r.tasks.iter().map(|t| t.norm)));
    let area = style::titled(root, "Task errors", 18)?;
    let right_axis = if looks.is_empty() { 0 } else { RIGHT_AXIS };
    let room = style::Room { right_axis, ..style::Room::FULL };
    let (chart, y) = style::time_chart(&area, trace, (0.0, hi), room)?;
    // The look-ahead error on its own axis, right: its unit is not the features'.
    let (_, look_hi) = bounds(looks.iter().flatten().map(|p| p.1));
    let mut chart = chart.set_secondary_coord(0.0..trace.t_end(), style::padded(0.0, look_hi));
    style::time_mesh(&mut chart, "feature error norm ‖e‖ (feature units)")?;
    if let Some(n) = &name {
        chart
            .configure_secondary_axes()
            .y_desc(format!("look-ahead error ‖{n}‖ ({})", lookahead_unit(trace, n)))
            .axis_desc_style((FONT, 14).into_font().color(&style::LOOKAHEAD))
            .label_style((FONT, 12).into_font().color(&style::LOOKAHEAD))
            .draw()?;
    }
    let mut legend = style::Legend::default();
    for (i, task) in tasks.iter().enumerate() {
        let pts: Vec<(f64, f64)> = trace.rows.iter().filter_map(|r| r.tasks.get(i).map(|t| (r.t, t.norm))).collect();
        chart.draw_series(LineSeries::new(pts, color(i).stroke_width(2)))?;
        legend.add(task.name.clone(), Sample::Line(color(i)));
    }
    if let Some(n) = &name {
        legend.add(format!("{n}: look-ahead (right axis)"), Sample::Line(style::LOOKAHEAD));
    }
    for run in looks {
        chart.draw_secondary_series(LineSeries::new(run, style::LOOKAHEAD.stroke_width(2)))?;
    }
    style::draw_marks(root, &mut chart, marks, (y.start, y.end), true)?;
    legend.draw(root, style::legend_place(&chart, right_axis))
}
