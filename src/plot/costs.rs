//! Constraint costs over time with their thresholds (the paper's fig. 15): one panel per
//! constraint, since their scales differ by orders of magnitude.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, bounds, color};
use plotters::prelude::*;

/// The height of one constraint's panel, px.
const PANEL: u32 = 440;

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    let n = trace.header.constraints.len().max(1);
    style::svg((style::WIDTH, 40 + PANEL * n as u32), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let root = root.titled("Constraint costs and their thresholds", (FONT, 18))?;
    let cs = &trace.header.constraints;
    if cs.is_empty() {
        root.draw(&Text::new("no constraint in this script", (40, 40), (FONT, 16)))?;
        return Ok(());
    }
    let panels = root.split_evenly((cs.len(), 1));
    for (i, (c, area)) in cs.iter().zip(&panels).enumerate() {
        let pts: Vec<(f64, f64)> = trace.rows.iter().filter_map(|r| r.constraints.get(i).map(|v| (r.t, v.v))).collect();
        let (_, hi) = bounds(pts.iter().map(|p| p.1).chain([c.threshold]));
        let caption = format!("{} ({})", c.name, c.kind.replace('_', " "));
        let (mut chart, y) = style::time_chart(area, trace, &caption, (0.0, hi))?;
        style::time_mesh(&mut chart, "cost V")?;
        let col = color(i);
        chart
            .draw_series(LineSeries::new(pts, col.stroke_width(2)))?
            .label(format!("V of {}", c.name))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        let (t_end, th) = (trace.t_end(), c.threshold);
        chart
            .draw_series(DashedLineSeries::new([(0.0, th), (t_end, th)], 8, 4, BLACK.stroke_width(1)))?
            .label(format!("threshold {th}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
        style::draw_marks(&mut chart, marks, (y.start, y.end), true)?;
        style::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}
