//! The camera trajectory in the target frame (the paper's figs 12 and 18): the 3-D path
//! seen from above (X–Y) and from two sides (X–Z, Y–Z), with the start, the end, the
//! desired position and the camera's place at each numbered event.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, bounds, color};
use plotters::element::EmptyElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const AXES: [&str; 3] = ["X", "Y", "Z"];

/// A tick in metres, `-0.00` written `0.00`.
fn metres(v: &f64) -> String {
    format!("{:.2}", v + 0.0)
}
/// The three views: the pairs of coordinates they show.
const VIEWS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg((1200, 480), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let root = root.titled("Camera trajectory in the target frame (origin: the centre of the dots)", (FONT, 18))?;
    let path: Vec<(usize, [f64; 3])> =
        trace.rows.iter().filter_map(|r| r.camera.map(|c| (r.it, [c[0], c[1], c[2]]))).collect();
    let desired = trace.header.camera.as_ref().map(|c| [c.desired[0], c.desired[1], c.desired[2]]);
    let panels = root.split_evenly((1, 3));
    for (k, (&(a, b), area)) in VIEWS.iter().zip(&panels).enumerate() {
        view(area, &path, desired, marks, (a, b), k == 0)?;
    }
    Ok(())
}

/// A range around `values` with 8 % room, at least 1 cm wide.
fn around(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = bounds(values);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.08).max(0.005);
    (lo - pad)..(hi + pad)
}

fn view(
    area: &style::Area,
    path: &[(usize, [f64; 3])],
    desired: Option<[f64; 3]>,
    marks: &[Mark],
    (a, b): (usize, usize),
    with_legend: bool,
) -> Draw {
    let extra: Vec<[f64; 3]> = desired.into_iter().collect();
    let pts = || path.iter().map(|p| p.1).chain(extra.iter().copied());
    let (xr, yr) = (around(pts().map(|p| p[a])), around(pts().map(|p| p[b])));
    let mut chart = ChartBuilder::on(area)
        .caption(format!("plane {}–{}", AXES[a], AXES[b]), (FONT, 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(format!("{} (m)", AXES[a]))
        .y_desc(format!("{} (m)", AXES[b]))
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 11))
        .x_labels(6)
        .x_label_formatter(&metres)
        .y_label_formatter(&metres)
        .draw()?;
    let line = color(0);
    chart
        .draw_series(LineSeries::new(path.iter().map(|p| (p.1[a], p.1[b])), line.stroke_width(2)))?
        .label("camera")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line.stroke_width(2)));
    if let Some(&(_, s)) = path.first() {
        let c = color(2);
        chart
            .draw_series(std::iter::once(Circle::new((s[a], s[b]), 5, c.filled())))?
            .label("start")
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
    }
    if let Some(&(_, e)) = path.last() {
        let c = color(3);
        chart
            .draw_series(std::iter::once(Circle::new((e[a], e[b]), 5, c.stroke_width(2))))?
            .label("end")
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.stroke_width(2)));
    }
    if let Some(d) = desired {
        chart
            .draw_series(std::iter::once(Cross::new((d[a], d[b]), 6, BLACK.stroke_width(2))))?
            .label("desired")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(2)));
    }
    for m in marks {
        let Some(&(_, p)) = path.iter().find(|p| p.0 >= m.it) else { continue };
        let c = style::kind_color(&m.kind);
        let s = TextStyle::from((FONT, 10).into_font()).color(&c).pos(Pos::new(HPos::Left, VPos::Bottom));
        chart.draw_series(std::iter::once(
            EmptyElement::at((p[a], p[b]))
                + Circle::new((0, 0), 2, c.filled())
                + Text::new(format!("{}", m.n), (3, -2), s),
        ))?;
    }
    if with_legend {
        style::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}
