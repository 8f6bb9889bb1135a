//! Constraint costs over time with their thresholds (the paper's fig. 15): one panel per
//! constraint, since their scales differ by orders of magnitude.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, Sample, bounds, color};
use plotters::prelude::*;

/// The height of one constraint's panel, px, without the event labels' strip.
const PANEL: u32 = 300;
/// The strip of the panels under the first: the markers' numbers only, px.
const NUMBERS: u32 = 40;

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    let n = trace.header.constraints.len().max(1) as u32;
    let height = 40 + style::LABEL_STRIP + PANEL * n + NUMBERS * (n - 1);
    style::svg((style::WIDTH, height), |root| plot(root, trace, marks))
}

fn plot(figure: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let root = figure.titled("Constraint costs and their thresholds", (FONT, 18))?;
    let cs = &trace.header.constraints;
    if cs.is_empty() {
        root.draw(&Text::new("no constraint in this script", (40, 40), (FONT, 16)))?;
        return Ok(());
    }
    // The first panel carries the event labels; the others the markers' numbers.
    let mut rest = root;
    for (i, c) in cs.iter().enumerate() {
        let labels = if i == 0 { style::LABEL_STRIP } else { NUMBERS };
        let (area, below) = rest.split_vertically(labels + PANEL);
        rest = below;
        let pts: Vec<(f64, f64)> = trace.rows.iter().filter_map(|r| r.constraints.get(i).map(|v| (r.t, v.v))).collect();
        let (_, hi) = bounds(pts.iter().map(|p| p.1).chain([c.threshold]));
        let caption = format!("{} ({})", c.name, c.kind.replace('_', " "));
        let area = style::titled(&area, &caption, 15)?;
        let (mut chart, y) = style::time_chart(&area, trace, (0.0, hi), style::Room { labels, ..style::Room::FULL })?;
        style::time_mesh(&mut chart, "cost V")?;
        let col = color(i);
        chart.draw_series(LineSeries::new(pts, col.stroke_width(2)))?;
        let (t_end, th) = (trace.t_end(), c.threshold);
        chart.draw_series(DashedLineSeries::new([(0.0, th), (t_end, th)], 8, 4, BLACK.stroke_width(1)))?;
        style::draw_marks(figure, &mut chart, marks, (y.start, y.end), i == 0)?;
        let mut legend = style::Legend::default();
        legend.add(format!("V of {}", c.name), Sample::Line(col));
        legend.add(format!("threshold {th}"), Sample::Dashed(BLACK));
        legend.draw(figure, style::legend_place(&chart, 0))?;
    }
    Ok(())
}
