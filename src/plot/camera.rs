//! The camera trajectory in the target frame (the paper's figs 12 and 18): the 3-D path
//! seen from above (X–Y) and from two sides (X–Z, Y–Z), with the start, the end, the
//! desired position and the camera's place at each numbered event.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, Sample, bounds, color};
use crate::vocab::EventKind;
use plotters::element::EmptyElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const AXES: [&str; 3] = ["X", "Y", "Z"];

/// A tick in metres, `-0.00` written `0.00`.
fn metres(v: &f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" { "0.00".into() } else { s }
}
/// The three views: the pairs of coordinates they show.
const VIEWS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// The room right of the three views for the legend, px.
const LEGEND: u32 = 150;

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg((1200 + LEGEND, 500), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let area = style::titled(root, "Camera trajectory in the target frame (origin: the centre of the dots)", 18)?;
    let path: Vec<(usize, [f64; 3])> =
        trace.rows.iter().filter_map(|r| r.camera.map(|c| (r.it, [c[0], c[1], c[2]]))).collect();
    let desired = trace.header.camera.as_ref().map(|c| [c.desired[0], c.desired[1], c.desired[2]]);
    let (views, _) = area.split_horizontally(1200);
    let panels = views.split_evenly((1, 3));
    for (&(a, b), panel) in VIEWS.iter().zip(&panels) {
        view(panel, &path, desired, marks, (a, b))?;
    }
    let mut legend = style::Legend::default();
    legend.add("camera", Sample::Line(color(0)));
    legend.add("start", Sample::Dot(color(2)));
    legend.add("end", Sample::Ring(color(3)));
    if desired.is_some() {
        legend.add("desired", Sample::Cross(BLACK));
    }
    legend.add("event (n), by kind", Sample::Dot(style::kind_color(EventKind::Remove)));
    let (x0, y0) = area.get_base_pixel();
    legend.draw(root, (x0 + 1200 + 4, y0 + 40))
}

/// A range around `values` with 8 % room, at least 1 cm wide.
fn around(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = bounds(values);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.08).max(0.005);
    (lo - pad)..(hi + pad)
}

/// Equal axes: both ranges widened about their middles to one scale (metres per px), the
/// larger of the two, for a plot of `px` (width, height) pixels.
pub fn equal_axes(
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    px: (u32, u32),
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let scale = ((x.end - x.start) / w).max((y.end - y.start) / h);
    let widen = |r: std::ops::Range<f64>, n: f64| {
        let mid = 0.5 * (r.start + r.end);
        (mid - 0.5 * scale * n)..(mid + 0.5 * scale * n)
    };
    (widen(x, w), widen(y, h))
}

/// The margin, tick label areas of a view (px).
const MARGIN: u32 = 10;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 60;

fn view(
    area: &style::Area,
    path: &[(usize, [f64; 3])],
    desired: Option<[f64; 3]>,
    marks: &[Mark],
    (a, b): (usize, usize),
) -> Draw {
    let area = style::titled(area, &format!("plane {}–{} (equal axes)", AXES[a], AXES[b]), 15)?;
    let extra: Vec<[f64; 3]> = desired.into_iter().collect();
    let pts = || path.iter().map(|p| p.1).chain(extra.iter().copied());
    let (w, h) = area.dim_in_pixel();
    let plot_px = (w.saturating_sub(2 * MARGIN + Y_LABELS), h.saturating_sub(2 * MARGIN + X_LABELS));
    let (xr, yr) = equal_axes(around(pts().map(|p| p[a])), around(pts().map(|p| p[b])), plot_px);
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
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
    chart.draw_series(LineSeries::new(path.iter().map(|p| (p.1[a], p.1[b])), color(0).stroke_width(2)))?;
    if let Some(&(_, s)) = path.first() {
        chart.draw_series(std::iter::once(Circle::new((s[a], s[b]), 5, color(2).filled())))?;
    }
    if let Some(&(_, e)) = path.last() {
        chart.draw_series(std::iter::once(Circle::new((e[a], e[b]), 5, color(3).stroke_width(2))))?;
    }
    if let Some(d) = desired {
        chart.draw_series(std::iter::once(Cross::new((d[a], d[b]), 6, BLACK.stroke_width(2))))?;
    }
    // The camera's place at each event: a dot; the numbers of events within a few px of
    // one another share one label (`12–16`), written once, so that they do not overlap.
    let mut groups: Vec<Place> = vec![];
    for m in marks {
        let Some(&(_, p)) = path.iter().find(|p| p.0 >= m.it) else { continue };
        let c = style::kind_color(m.kind);
        chart.draw_series(std::iter::once(Circle::new((p[a], p[b]), 2, c.filled())))?;
        let px = chart.backend_coord(&(p[a], p[b]));
        match groups.iter_mut().find(|g| (g.0.0 - px.0).abs() < 14 && (g.0.1 - px.1).abs() < 10) {
            Some(g) => g.2.push(m.n),
            None => groups.push((px, (p[a], p[b]), vec![m.n], c)),
        }
    }
    for (_, at, ns, c) in groups {
        let text = numbers(&ns);
        let s = TextStyle::from((FONT, 10).into_font()).color(&c).pos(Pos::new(HPos::Left, VPos::Bottom));
        chart.draw_series(std::iter::once(EmptyElement::at(at) + Text::new(text, (3, -2), s)))?;
    }
    Ok(())
}

/// Where events happened on a view: the px, the point, the events' numbers, the first's colour.
type Place = ((i32, i32), (f64, f64), Vec<usize>, RGBColor);

/// Event numbers in order as a person writes them: runs of three or more as `a–b`.
pub fn numbers(ns: &[usize]) -> String {
    let mut parts: Vec<String> = vec![];
    let mut i = 0;
    while i < ns.len() {
        let mut j = i;
        while j + 1 < ns.len() && ns[j + 1] == ns[j] + 1 {
            j += 1;
        }
        if j >= i + 2 {
            parts.push(format!("{}–{}", ns[i], ns[j]));
        } else {
            parts.extend(ns[i..=j].iter().map(|n| n.to_string()));
        }
        i = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::{equal_axes, numbers};

    #[test]
    fn event_numbers_at_one_place_are_written_as_runs() {
        assert_eq!(numbers(&[2, 3, 4, 5, 9, 12, 13, 28]), "2–5, 9, 12, 13, 28");
        assert_eq!(numbers(&[7]), "7");
    }

    #[test]
    fn equal_axes_give_both_one_scale_and_keep_the_data() {
        let (x, y) = equal_axes(-0.2..0.0, -0.5..-0.45, (300, 400));
        let (sx, sy) = ((x.end - x.start) / 300.0, (y.end - y.start) / 400.0);
        assert!((sx - sy).abs() < 1e-12, "{sx} {sy}");
        assert!(x.start <= -0.2 && x.end >= 0.0 && y.start <= -0.5 && y.end >= -0.45, "{x:?} {y:?}");
        assert!(((x.start + x.end) / 2.0 + 0.1).abs() < 1e-12, "centred");
    }
}
