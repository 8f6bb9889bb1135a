//! Joint trajectories normalised by their ranges (the paper's figs 13, 22), with the
//! activation bands of the joint-limit constraint (43) shaded.

use super::data::Trace;
use super::style::{self, Draw, Mark, bounds, color};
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
    let (mut chart, y) = style::time_chart(root, trace, "Joint trajectories, normalised by their ranges", (0.0, 1.0))?;
    style::time_mesh(&mut chart, "(q − q_min) / (q_max − q_min)")?;
    let t_end = trace.t_end();
    if let Some(rho) = trace.header.rho {
        let band = RGBColor(214, 39, 40).mix(0.12).filled();
        chart
            .draw_series([
                Rectangle::new([(0.0, 0.0), (t_end, rho)], band),
                Rectangle::new([(0.0, 1.0 - rho), (t_end, 1.0)], band),
            ])?
            .label(format!("activation bands (ρ = {rho})"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], band));
    }
    for bound in [0.0, 1.0] {
        chart.draw_series(LineSeries::new([(0.0, bound), (t_end, bound)], BLACK.mix(0.5).stroke_width(1)))?;
    }
    for j in 0..k {
        let ((lo, hi), text) = range(trace, j);
        let pts: Vec<(f64, f64)> =
            trace.rows.iter().filter_map(|r| r.q.get(j).map(|q| (r.t, (q - lo) / (hi - lo)))).collect();
        let c = color(j);
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
            .label(text)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    style::draw_marks(&mut chart, marks, (y.start, y.end), true)?;
    style::legend(&mut chart, SeriesLabelPosition::UpperRight)
}
