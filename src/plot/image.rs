//! The camera image (the paper's figs 9 and 17): the trajectory of each dot from its start
//! (filled) to its end (open), the desired dots (crosses), and each scene object's outline
//! at a few instants with the path of its centre, clipped to the image. v points down.

use super::data::Trace;
use super::style::{self, Draw, FONT, Mark, Sample, color};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How many outlines of each object are drawn along the run.
const SNAPSHOTS: usize = 6;

/// Sutherland–Hodgman: the part of a polygon inside the rectangle `[0, w] × [0, h]`.
pub fn clip(poly: &[[f64; 2]], w: f64, h: f64) -> Vec<[f64; 2]> {
    // Each edge of the image as (axis, bound, keep the side below the bound?).
    let edges = [(0, 0.0, false), (0, w, true), (1, 0.0, false), (1, h, true)];
    let mut out = poly.to_vec();
    for (axis, bound, below) in edges {
        let inside = |p: &[f64; 2]| if below { p[axis] <= bound } else { p[axis] >= bound };
        let input = std::mem::take(&mut out);
        for (i, p) in input.iter().enumerate() {
            let q = &input[(i + input.len() - 1) % input.len()];
            let cross = |a: &[f64; 2], b: &[f64; 2]| {
                let s = (bound - a[axis]) / (b[axis] - a[axis]);
                [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
            };
            match (inside(p), inside(q)) {
                (true, true) => out.push(*p),
                (true, false) => {
                    out.push(cross(q, p));
                    out.push(*p);
                }
                (false, true) => out.push(cross(q, p)),
                (false, false) => {}
            }
        }
    }
    out
}

fn centre(poly: &[[f64; 2]]) -> Option<(f64, f64)> {
    let n = poly.len() as f64;
    (!poly.is_empty()).then(|| (poly.iter().map(|p| p[0]).sum::<f64>() / n, poly.iter().map(|p| p[1]).sum::<f64>() / n))
}

/// The room right of the image for the legend, px.
const LEGEND: u32 = 290;

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg((860 + LEGEND, 700), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, _marks: &[Mark]) -> Draw {
    let (w, h, desired) = match &trace.header.camera {
        Some(c) => (c.width, c.height, c.desired_image.clone()),
        None => (640.0, 480.0, vec![]),
    };
    // Plotted as (u, −v) so that v grows downwards, as in an image.
    let at = |p: &[f64; 2]| (p[0], -p[1]);
    let area = style::titled(root, "Camera image: dot trajectories and the scene objects", 18)?;
    let (image, _) = area.split_horizontally(860);
    let mut chart = ChartBuilder::on(&image)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..w, -h..0.0)?;
    // `+ 0.0` turns −0 into 0.
    let flip = |y: &f64| format!("{:.0}", -y + 0.0);
    chart
        .configure_mesh()
        .x_desc("u (px)")
        .y_desc("v (px)")
        .y_label_formatter(&flip)
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .draw()?;
    let mut legend = style::Legend::default();
    let rows: Vec<&Vec<[f64; 2]>> = trace.rows.iter().filter_map(|r| r.image.as_ref()).collect();
    let dots = rows.first().map_or(0, |r| r.len());
    for d in 0..dots {
        let c = color(d);
        let path: Vec<(f64, f64)> = rows.iter().filter_map(|r| r.get(d).map(at)).collect();
        chart.draw_series(LineSeries::new(path.clone(), c.stroke_width(2)))?;
        legend.add(format!("dot {}", d + 1), Sample::Line(c));
        if let (Some(&s), Some(&e)) = (path.first(), path.last()) {
            chart.draw_series([Circle::new(s, 5, c.filled()), Circle::new(e, 5, c.stroke_width(2))])?;
        }
    }
    legend.add("start (filled), end (open)", Sample::DotRing(RGBColor(102, 102, 102)));
    if !desired.is_empty() {
        chart.draw_series(desired.iter().map(|p| Cross::new(at(p), 6, BLACK.stroke_width(2))))?;
        legend.add("desired dots", Sample::Cross(BLACK));
    }
    objects(&mut chart, trace, w, h, &mut legend)?;
    legend.draw(root, style::legend_place(&chart, 0))
}

/// A row where an object is in view: its row, the outline's centre (plotted), the outline
/// clipped to the image.
type Seen = (usize, (f64, f64), Vec<[f64; 2]>);

/// A time label's box (px of the figure) does not overlap any placed before it.
fn free(placed: &[(i32, i32)], (x, y): (i32, i32)) -> bool {
    placed.iter().all(|&(px, py)| (px - x).abs() >= 48 || (py - y).abs() >= 12)
}

/// Each object's outline at [`SNAPSHOTS`] instants while it is in the image (darker
/// later), each labelled with its time, and the path of its outline's centre.
fn objects(chart: &mut style::Chart, trace: &Trace, w: f64, h: f64, legend: &mut style::Legend) -> Draw {
    let at = |p: &[f64; 2]| (p[0], -p[1]);
    let mut placed: Vec<(i32, i32)> = vec![];
    for (o, name) in trace.header.objects.iter().enumerate() {
        let c = color(7 + o);
        // Per row: the outline's centre and its part inside the image (none when out of it).
        let seen: Vec<Seen> = trace
            .rows
            .iter()
            .enumerate()
            .filter_map(|(k, r)| {
                let raw = r.occluder.as_ref().and_then(|v| v.get(o)).filter(|p| p.len() >= 3)?;
                let inside = clip(raw, w, h);
                let (u, v) = centre(raw)?;
                (inside.len() >= 3).then_some((k, (u, -v), inside))
            })
            .collect();
        legend.add(format!("{name}: outline at {SNAPSHOTS} instants (t), centre path"), Sample::Box(c, 0.4));
        // The centre's path, one dashed line per stretch of consecutive rows in view.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![];
        for (i, (k, p, _)) in seen.iter().enumerate() {
            match runs.last_mut() {
                Some(run) if i > 0 && seen[i - 1].0 + 1 == *k => run.push(*p),
                _ => runs.push(vec![*p]),
            }
        }
        for run in runs {
            chart.draw_series(DashedLineSeries::new(run, 5, 4, c.stroke_width(1)))?;
        }
        for s in 0..SNAPSHOTS.min(seen.len()) {
            let k = if SNAPSHOTS > 1 { s * (seen.len() - 1) / (SNAPSHOTS - 1) } else { 0 };
            let poly: Vec<(f64, f64)> = seen[k].2.iter().map(at).collect();
            let alpha = 0.10 + 0.30 * s as f64 / SNAPSHOTS as f64;
            chart.draw_series(std::iter::once(Polygon::new(poly.clone(), c.mix(alpha).filled())))?;
            let mut closed = poly.clone();
            closed.push(poly[0]);
            chart.draw_series(LineSeries::new(closed, c.mix(0.8).stroke_width(1)))?;
            // Its time, at the middle of the part in view, moved down past a label in the way.
            let Some(mid) = centre(&seen[k].2) else { continue };
            let (x, mut y) = chart.backend_coord(&at(&[mid.0, mid.1]));
            // Inside the image: a label is about 48 px wide.
            let (x0, _) = chart.plotting_area().get_base_pixel();
            let x = x.clamp(x0 + 26, x0 + chart.plotting_area().dim_in_pixel().0 as i32 - 26);
            for _ in 0..6 {
                if free(&placed, (x, y)) {
                    break;
                }
                y += 12;
            }
            placed.push((x, y));
            let t = trace.rows[seen[k].0].t;
            let style = TextStyle::from((FONT, 12).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
            let (x0, y0) = chart.plotting_area().get_base_pixel();
            chart.plotting_area().strip_coord_spec().draw(&Text::new(
                format!("t = {t:.1} s"),
                (x - x0, y - y0),
                style,
            ))?;
        }
    }
    Ok(())
}
