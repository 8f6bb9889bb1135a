//! Joint trajectories normalised by their ranges (the paper's figs 13, 22), with the
//! activation bands of the joint-limit constraint (43) shaded.

use super::data::Trace;
use super::style::{self, Draw, Mark, Sample, bounds, color};
use plotters::prelude::*;

/// The range a joint is normalised by, and its legend: its limits, or its travel when it
/// has none.
fn range(trace: &Trace, j: usize) -> ((f64, f64), String) {
    let h = &trace.header.joints;
    let prismatic = h.prismatic.get(j).copied().unwrap_or(false);
    let limits = (h.q_min.get(j).copied().flatten(), h.q_max.get(j).copied().flatten());
    match limits {
        (Some(lo), Some(hi)) if hi > lo => {
            let text = if prismatic {
                format!("q{} ∈ [{lo:.3}, {hi:.3}] m", j + 1)
            } else {
                format!("q{} ∈ [{:.0}, {:.0}] deg", j + 1, lo.to_degrees(), hi.to_degrees())
            };
            ((lo, hi), text)
        }
        _ => {
            let (lo, hi) = bounds(trace.rows.iter().filter_map(|r| r.q.get(j).copied()));
            let hi = if hi - lo > 1e-12 { hi } else { lo + 1.0 };
            ((lo, hi), format!("q{} (no limits: its travel)", j + 1))
        }
    }
}

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg(style::TALL, |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let k = trace.header.joints.q_min.len();
    let normalised: Vec<Vec<(f64, f64)>> = (0..k)
        .map(|j| {
            let ((lo, hi), _) = range(trace, j);
            trace.rows.iter().filter_map(|r| r.q.get(j).map(|q| (r.t, (q - lo) / (hi - lo)))).collect()
        })
        .collect();
    // [0, 1] with a little room; wider only when a joint left its range (a failed run).
    let (lo, hi) = bounds(normalised.iter().flatten().map(|p| p.1).chain([0.0, 1.0]));
    let area = style::titled(root, "Joint trajectories, normalised by their ranges", 18)?;
    let (mut chart, y) = style::time_chart(&area, trace, (lo, hi), style::Room::FULL)?;
    style::time_mesh(&mut chart, "(q − q_min) / (q_max − q_min)")?;
    let t_end = trace.t_end();
    let mut legend = style::Legend::default();
    if let Some(rho) = trace.header.rho {
        let red = RGBColor(214, 39, 40);
        let band = red.mix(0.12).filled();
        chart.draw_series([
            Rectangle::new([(0.0, 0.0), (t_end, rho)], band),
            Rectangle::new([(0.0, 1.0 - rho), (t_end, 1.0)], band),
        ])?;
        legend.add(format!("activation bands (ρ = {rho})"), Sample::Box(red, 0.12));
    }
    for bound in [0.0, 1.0] {
        chart.draw_series(LineSeries::new([(0.0, bound), (t_end, bound)], BLACK.mix(0.5).stroke_width(1)))?;
    }
    for (j, pts) in normalised.into_iter().enumerate() {
        let (_, text) = range(trace, j);
        chart.draw_series(LineSeries::new(pts, color(j).stroke_width(2)))?;
        legend.add(text, Sample::Line(color(j)));
    }
    style::draw_marks(root, &mut chart, marks, (y.start, y.end), true)?;
    legend.draw(root, style::legend_place(&chart, 0))
}
