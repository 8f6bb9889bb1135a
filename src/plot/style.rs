//! What every figure shares: the SVG canvas, colours, the time axis, and the event markers
//! (a vertical line per group of events, labelled e.g. `(1) remove eR (occ)`).

use super::data::Trace;
use crate::vocab::EventKind;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// What a drawing step returns (plotters' errors, boxed).
pub type Draw = Result<(), Box<dyn std::error::Error>>;
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

pub const FONT: &str = "sans-serif";
/// The width of every figure but the image, px.
pub const WIDTH: u32 = 1200;
/// The size of a time plot, px.
pub const TALL: (u32, u32) = (WIDTH, 640);

/// Tableau 10: one colour per task, joint or dot, by index.
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

pub fn color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// The look-ahead task's colour (darker than any task's).
pub const LOOKAHEAD: RGBColor = RGBColor(84, 39, 143);

/// Draws one figure into an SVG string.
pub fn svg(size: (u32, u32), draw: impl FnOnce(&Area) -> Draw) -> Result<String, String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// The strip above a time plot kept for the event labels, px (outside the data's axes, so
/// a y axis shows only the data).
pub const LABEL_STRIP: u32 = 170;
/// The room right of a plot kept for its legend, px (the legend never covers data or labels).
pub const LEGEND_W: u32 = 240;
/// The label of a marker is cut to this many characters (it fits in [`LABEL_STRIP`]).
const LABEL_CHARS: usize = 36;
/// The least distance between two event labels' centres, px: more than the rendered
/// height of their 11 px font (plotters writes it as 11 / 1.24 ≈ 8.9 px).
pub const LABEL_GAP: i32 = 13;

/// A y range with a little room around `lo..hi` (3 % of the span each side).
pub fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let span = if hi - lo > 1e-12 { hi - lo } else { 1.0 };
    let (lo, hi) = (lo - 0.03 * span, hi + 0.03 * span);
    if lo.is_finite() && hi.is_finite() { lo..hi } else { 0.0..1.0 }
}

/// The area under a figure's (or a panel's) title.
pub fn titled<'b>(area: &Area<'b>, caption: &str, size: u32) -> Result<Area<'b>, Box<dyn std::error::Error>> {
    Ok(area.titled(caption, (FONT, size))?)
}

/// What a time chart keeps room for around its plot.
#[derive(Clone, Copy)]
pub struct Room {
    /// Px above the plot for the event labels.
    pub labels: u32,
    /// A legend right of the plot.
    pub legend: bool,
    /// Px for a secondary y axis right of the plot (0: none).
    pub right_axis: u32,
}

impl Room {
    pub const FULL: Room = Room { labels: LABEL_STRIP, legend: true, right_axis: 0 };
}

/// A chart with time (s) on x and `lo..hi` (with a little room) on y, on an area already
/// titled, with `room` around it; returns the chart and its y range.
pub fn time_chart<'a, 'b>(
    area: &'a Area<'b>,
    trace: &Trace,
    (lo, hi): (f64, f64),
    room: Room,
) -> Result<(Chart<'a, 'b>, std::ops::Range<f64>), Box<dyn std::error::Error>> {
    let y = padded(lo, hi);
    let right = 12 + if room.legend { LEGEND_W } else { 0 } + room.right_axis;
    let right = right - room.right_axis;
    let chart = ChartBuilder::on(area)
        .margin(12)
        .margin_top(room.labels.max(12))
        .margin_right(right)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .right_y_label_area_size(room.right_axis)
        .build_cartesian_2d(0.0..trace.t_end(), y.clone())?;
    Ok((chart, y))
}

/// The mesh of a time chart: `time (s)` and the y description.
pub fn time_mesh(chart: &mut Chart, y_desc: &str) -> Draw {
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .light_line_style(BLACK.mix(0.03))
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .draw()?;
    Ok(())
}

/// What a legend entry shows beside its text.
#[derive(Clone, Copy)]
pub enum Sample {
    Line(RGBColor),
    Dashed(RGBColor),
    /// A filled box, its colour mixed to the alpha given.
    Box(RGBColor, f64),
    Outline(RGBColor),
    Dot(RGBColor),
    Ring(RGBColor),
    /// A filled and an open circle: start and end.
    DotRing(RGBColor),
    Cross(RGBColor),
}

/// A legend drawn where the figure says — beside a plot, never over it — since plotters'
/// own legend stays inside the plotting area.
#[derive(Default)]
pub struct Legend(Vec<(String, Sample)>);

impl Legend {
    pub fn add(&mut self, label: impl Into<String>, sample: Sample) {
        self.0.push((label.into(), sample));
    }

    /// Draws the legend with its top left corner at `at` (px of the figure), on `root`.
    pub fn draw(&self, root: &Area, at: (i32, i32)) -> Draw {
        if self.0.is_empty() {
            return Ok(());
        }
        let (bx, by) = root.get_base_pixel();
        let (x, y) = (at.0 - bx, at.1 - by);
        let chars = self.0.iter().map(|(l, _)| l.chars().count()).max().unwrap_or(0) as i32;
        // 13 px text is written 10.5 px high; a character is about half of that wide.
        let (w, h) = (44 + (chars as f64 * 5.4) as i32, 10 + 18 * self.0.len() as i32);
        root.draw(&Rectangle::new([(x, y), (x + w, y + h)], WHITE.mix(0.85).filled()))?;
        root.draw(&Rectangle::new([(x, y), (x + w, y + h)], BLACK.mix(0.4)))?;
        for (k, (label, sample)) in self.0.iter().enumerate() {
            let (sx, sy) = (x + 8, y + 14 + 18 * k as i32);
            match *sample {
                Sample::Line(c) => root.draw(&PathElement::new(vec![(sx, sy), (sx + 20, sy)], c.stroke_width(2)))?,
                Sample::Dashed(c) => {
                    for d in [0, 8, 16] {
                        root.draw(&PathElement::new(vec![(sx + d, sy), (sx + d + 4, sy)], c.stroke_width(1)))?;
                    }
                }
                Sample::Box(c, a) => {
                    root.draw(&Rectangle::new([(sx, sy - 5), (sx + 20, sy + 5)], c.mix(a).filled()))?
                }
                Sample::Outline(c) => {
                    root.draw(&Rectangle::new([(sx, sy - 5), (sx + 20, sy + 5)], c.stroke_width(2)))?
                }
                Sample::Dot(c) => root.draw(&Circle::new((sx + 10, sy), 5, c.filled()))?,
                Sample::Ring(c) => root.draw(&Circle::new((sx + 10, sy), 5, c.stroke_width(2)))?,
                Sample::DotRing(c) => {
                    root.draw(&Circle::new((sx + 4, sy), 4, c.filled()))?;
                    root.draw(&Circle::new((sx + 16, sy), 4, c.stroke_width(2)))?;
                }
                Sample::Cross(c) => root.draw(&Cross::new((sx + 10, sy), 6, c.stroke_width(2)))?,
            }
            let style = TextStyle::from((FONT, 13).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(label.clone(), (sx + 30, sy), style))?;
        }
        Ok(())
    }
}

/// Where a chart's legend goes: right of its plot, past `right_axis` px of a secondary
/// axis (px of the figure).
pub fn legend_place<X: Ranged, Y: Ranged>(
    chart: &ChartContext<SVGBackend, Cartesian2d<X, Y>>,
    right_axis: u32,
) -> (i32, i32) {
    let (x0, y0) = chart.plotting_area().get_base_pixel();
    let w = chart.plotting_area().dim_in_pixel().0 as i32;
    (x0 + w + right_axis as i32 + 14, y0)
}

/// Events that happen together, drawn as one marker.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// Number from 1, as the paper numbers its events.
    pub n: usize,
    pub t: f64,
    pub it: usize,
    pub kind: EventKind,
    /// `(1) remove eR, eZ (occ)`.
    pub label: String,
    /// The events it stands for, as indices into [`Trace::events`].
    pub events: std::ops::Range<usize>,
}

/// The colour of an event kind: removals red, push-backs green, look-ahead purple,
/// scenario actions grey.
pub fn kind_color(kind: EventKind) -> RGBColor {
    match kind {
        EventKind::Remove => RGBColor(200, 30, 30),
        EventKind::Pushback => RGBColor(20, 140, 60),
        EventKind::LookaheadStart | EventKind::LookaheadStop => LOOKAHEAD,
        _ => RGBColor(110, 110, 110),
    }
}

/// Groups the trace's events: same kind, same cause, at most 1 % of the run apart.
pub fn marks(trace: &Trace) -> Vec<Mark> {
    let gap = (0.01 * trace.t_end()).max(3.0 * trace.header.dt);
    struct Group {
        t: f64,
        it: usize,
        kind: EventKind,
        by: Option<String>,
        subjects: Vec<String>,
        last: f64,
        events: std::ops::Range<usize>,
    }
    let mut groups: Vec<Group> = vec![];
    for (i, e) in trace.events().enumerate() {
        if let Some(g) = groups.last_mut().filter(|g| g.kind == e.kind && g.by == e.by && e.t - g.last <= gap) {
            if let Some(t) = e.task.as_ref().filter(|t| !g.subjects.contains(t)) {
                g.subjects.push(t.clone());
            }
            g.last = e.t;
            g.events.end = i + 1;
            continue;
        }
        let (kind, by) = (e.kind, e.by.clone());
        let subjects = e.task.iter().cloned().collect();
        groups.push(Group { t: e.t, it: e.it, kind, by, subjects, last: e.t, events: i..i + 1 });
    }
    groups
        .into_iter()
        .enumerate()
        .map(|(i, g)| {
            // `remove eR, eZ (occ)`; `move blocker` when no task is involved.
            let what = match (&g.by, g.subjects.is_empty()) {
                (Some(b), true) => b.clone(),
                (Some(b), false) => format!("{} ({b})", g.subjects.join(", ")),
                (None, _) => g.subjects.join(", "),
            };
            let label = format!("({}) {} {what}", i + 1, g.kind);
            Mark { n: i + 1, t: g.t, it: g.it, kind: g.kind, label, events: g.events }
        })
        .collect()
}

/// Where labels wanted at the px `want` (in order) go: at least `gap` apart, inside
/// `lo..=hi`, each as near its own place as that allows (pushed right past a crowded
/// neighbour, then back left from the right edge). When more labels are wanted than fit,
/// every k-th is placed and the others get none (their number is in the table).
pub fn place_labels(want: &[i32], gap: i32, lo: i32, hi: i32) -> Vec<Option<i32>> {
    let room = (hi - lo).max(0) / gap.max(1) + 1;
    let step = want.len().div_ceil(room.max(1) as usize).max(1);
    let chosen: Vec<usize> = (0..want.len()).step_by(step).collect();
    let mut at: Vec<i32> = Vec::with_capacity(chosen.len());
    for &i in &chosen {
        let prev = at.last().map_or(lo, |&p| p + gap);
        at.push(want[i].max(prev).max(lo));
    }
    let mut limit = hi;
    for a in at.iter_mut().rev() {
        *a = (*a).min(limit);
        limit = *a - gap;
    }
    let mut out = vec![None; want.len()];
    for (k, &i) in chosen.iter().enumerate() {
        out[i] = Some(at[k]);
    }
    out
}

/// A dashed vertical line per mark across `y`, and its label — `(n) kind task (by)`, or its
/// number only — above the plot, reading upwards, in the strip [`time_chart`] keeps;
/// labels are at least [`LABEL_GAP`] px apart ([`place_labels`]) and one moved off its line
/// is joined to it by a short stroke.
pub fn draw_marks<Y>(
    root: &Area,
    chart: &mut ChartContext<SVGBackend, Cartesian2d<RangedCoordf64, Y>>,
    marks: &[Mark],
    y: (Y::ValueType, Y::ValueType),
    labels: bool,
) -> Draw
where
    Y: Ranged,
    Y::ValueType: Clone + 'static,
{
    let want: Vec<i32> = marks.iter().map(|m| chart.backend_coord(&(m.t, y.1.clone())).0).collect();
    let (left, top) = chart.backend_coord(&(0.0, y.1.clone()));
    let right = left + chart.plotting_area().dim_in_pixel().0 as i32;
    let places = place_labels(&want, LABEL_GAP, left + LABEL_GAP / 2, right - LABEL_GAP / 2);
    for ((m, &px), place) in marks.iter().zip(&want).zip(places) {
        let c = kind_color(m.kind);
        chart.draw_series(DashedLineSeries::new(
            [(m.t, y.0.clone()), (m.t, y.1.clone())],
            4,
            3,
            c.mix(0.8).stroke_width(1),
        ))?;
        let Some(at) = place else { continue };
        let text: String = if labels { m.label.chars().take(LABEL_CHARS).collect() } else { format!("({})", m.n) };
        let (x0, y0) = root.get_base_pixel();
        let (lx, ly) = (at - x0, top - y0);
        root.draw(&PathElement::new(vec![(px - x0, ly), (lx, ly - 6)], c.mix(0.8).stroke_width(1)))?;
        let style = TextStyle::from((FONT, 11).into_font())
            .transform(FontTransform::Rotate270)
            .color(&c)
            .pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(text, (lx, ly - 8), style))?;
    }
    Ok(())
}

/// The series' values' range.
pub fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

#[cfg(test)]
mod tests {
    use super::place_labels;

    #[test]
    fn crowded_labels_are_spread_inside_the_plot_and_never_closer_than_the_gap() {
        // Five events within 4 px at the right edge, one alone on the left.
        let got: Vec<i32> = place_labels(&[10, 996, 997, 998, 999, 1000], 13, 0, 1000).into_iter().flatten().collect();
        assert_eq!(got, vec![10, 948, 961, 974, 987, 1000]);
        assert!(got.windows(2).all(|w| w[1] - w[0] >= 13));
        // More labels than fit: every other one is placed, still apart and inside.
        let want: Vec<i32> = (0..20).collect();
        let placed = place_labels(&want, 13, 0, 130);
        let at: Vec<i32> = placed.iter().flatten().copied().collect();
        assert!(placed.iter().filter(|p| p.is_none()).count() > 0 && at.len() <= 11, "{placed:?}");
        assert!(at.windows(2).all(|w| w[1] - w[0] >= 13) && at.iter().all(|&x| (0..=130).contains(&x)), "{at:?}");
    }
}
