//! The activation graph (the paper's figs 10, 16, 21): one band per subtask, filled while
//! it is in the stack (with its priority, 1 = highest), a thin line while it is out, and a
//! band for the look-ahead task while it runs; a vertical line per event.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, Sample, color};
use crate::vocab::EventKind;
use plotters::element::EmptyElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One row of the graph: a subtask (by its index in the header) or the look-ahead task.
#[derive(Clone, Copy, PartialEq)]
enum Lane {
    Task(usize),
    Lookahead,
}

/// A stretch of time in one state: `Some(priority)` in the stack, `None` out.
struct Run {
    from: f64,
    to: f64,
    rank: Option<usize>,
}

/// The lanes, top to bottom: the initial stack, the other tasks, the look-ahead task.
fn lanes(trace: &Trace) -> Vec<(Lane, String)> {
    let tasks = &trace.header.tasks;
    let pos = |name: &str| trace.header.stack.iter().position(|s| s == name).unwrap_or(usize::MAX);
    let mut order: Vec<usize> = (0..tasks.len()).collect();
    order.sort_by_key(|&i| (pos(&tasks[i].name), i));
    let mut out: Vec<(Lane, String)> = order.into_iter().map(|i| (Lane::Task(i), tasks[i].name.clone())).collect();
    if let Some(name) = trace.rows.iter().find_map(|r| r.lookahead.as_ref().map(|l| l.name.clone())) {
        out.push((Lane::Lookahead, name));
    }
    out
}

/// The state of a lane at each row, run-length encoded.
fn runs(trace: &Trace, lane: Lane, name: &str) -> Vec<Run> {
    let mut out: Vec<Run> = vec![];
    for (k, r) in trace.rows.iter().enumerate() {
        let to = trace.rows.get(k + 1).map_or(trace.t_end(), |n| n.t);
        let rank = match lane {
            Lane::Task(_) => r.stack.iter().position(|s| s == name).map(|p| p + 1),
            Lane::Lookahead => r.lookahead.as_ref().map(|_| 1),
        };
        match out.last_mut() {
            Some(last) if last.rank == rank => last.to = to,
            _ => out.push(Run { from: r.t, to, rank }),
        }
    }
    out
}

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    let lanes = lanes(trace);
    let height = 110 + 46 * lanes.len() as u32 + style::LABEL_STRIP;
    style::svg((style::WIDTH, height), |root| plot(root, trace, marks, &lanes))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark], lanes: &[(Lane, String)]) -> Draw {
    let n = lanes.len() as f64;
    let y = 0.0..n;
    let area = style::titled(root, "Activation graph: subtasks in the stack (priority), events", 18)?;
    let mut chart = ChartBuilder::on(&area)
        .margin(12)
        .margin_top(style::LABEL_STRIP)
        .margin_right(12 + style::LEGEND_W)
        .x_label_area_size(40)
        .y_label_area_size(110)
        .build_cartesian_2d(0.0..trace.t_end(), y.clone())?;
    let no_label = |_: &f64| String::new();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .y_label_formatter(&no_label)
        .x_desc("time (s)")
        .y_desc("subtask")
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .draw()?;
    let min_width = 0.02 * trace.t_end();
    for (k, (lane, name)) in lanes.iter().enumerate() {
        // Top lane first: the lane's centre line.
        let mid = n - k as f64 - 0.5;
        let c = match lane {
            Lane::Task(i) => color(*i),
            Lane::Lookahead => style::LOOKAHEAD,
        };
        let label = TextStyle::from((FONT, 13).into_font()).pos(Pos::new(HPos::Right, VPos::Center));
        chart.draw_series(std::iter::once(EmptyElement::at((0.0, mid)) + Text::new(name.clone(), (-8, 0), label)))?;
        for run in runs(trace, *lane, name) {
            let Some(rank) = run.rank else {
                chart.draw_series(LineSeries::new([(run.from, mid), (run.to, mid)], c.mix(0.6).stroke_width(1)))?;
                continue;
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(run.from, mid - 0.32), (run.to, mid + 0.32)],
                c.mix(0.75).filled(),
            )))?;
            if run.to - run.from >= min_width && *lane != Lane::Lookahead {
                let s = TextStyle::from((FONT, 12).into_font()).color(&WHITE).pos(Pos::new(HPos::Left, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(
                    rank.to_string(),
                    (run.from + 0.25 * min_width, mid),
                    s,
                )))?;
            }
        }
    }
    style::draw_marks(root, &mut chart, marks, (y.start, y.end), true)?;
    // What the markers' colours mean, where the other time figures have their legends.
    let mut legend = style::Legend::default();
    let kinds = [
        (EventKind::Remove, "removed"),
        (EventKind::Pushback, "put back"),
        (EventKind::LookaheadStart, "look-ahead"),
        (EventKind::Move, "scenario, user"),
    ];
    for (kind, what) in kinds {
        legend.add(format!("event: {what}"), Sample::Dashed(style::kind_color(kind)));
    }
    legend.draw(root, style::legend_place(&chart, 0))
}
