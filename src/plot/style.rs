//! What every figure shares: the SVG canvas, colours, the time axis, and the event markers
//! (a vertical line per group of events, labelled e.g. `(1) remove eR (occ)`).

use super::data::Trace;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::EmptyElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// What a drawing step returns (plotters' errors, boxed).
pub type Draw = Result<(), Box<dyn std::error::Error>>;
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

pub const FONT: &str = "sans-serif";
/// The width of every figure but the image, px.
pub const WIDTH: u32 = 1000;
/// The size of a time plot, px.
pub const TALL: (u32, u32) = (WIDTH, 600);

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

/// The strip above the data kept for the event labels, px.
pub const LABEL_STRIP: f64 = 175.0;
/// The label of a marker is cut to this many characters.
const LABEL_CHARS: usize = 40;

/// The y range that shows `lo..hi` in the bottom of a plot `plot_px` high and leaves
/// [`LABEL_STRIP`] px above it for the event labels.
pub fn with_label_strip(lo: f64, hi: f64, plot_px: f64) -> std::ops::Range<f64> {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let span = if hi - lo > 1e-12 { hi - lo } else { 1.0 };
    let data_px = (plot_px - LABEL_STRIP).max(0.3 * plot_px);
    let lo = lo - 0.03 * span;
    let hi = hi + (hi - lo) * (plot_px - data_px) / data_px;
    if lo.is_finite() && hi.is_finite() { lo..hi } else { 0.0..1.0 }
}

/// A chart with time (s) on x and the data `lo..hi` on y under the label strip; returns the
/// chart and its y range.
pub fn time_chart<'a, 'b>(
    area: &'a Area<'b>,
    trace: &Trace,
    caption: &str,
    (lo, hi): (f64, f64),
) -> Result<(Chart<'a, 'b>, std::ops::Range<f64>), Box<dyn std::error::Error>> {
    // Caption, margins and the x label area.
    let plot_px = f64::from(area.dim_in_pixel().1) - 100.0;
    let y = with_label_strip(lo, hi, plot_px);
    let chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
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

/// The legend box.
pub fn legend<'a, 'b: 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
    at: SeriesLabelPosition,
) -> Draw {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

/// Events that happen together, drawn as one marker.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// Number from 1, as the paper numbers its events.
    pub n: usize,
    pub t: f64,
    pub it: usize,
    pub kind: String,
    /// `(1) remove eR, eZ (occ)`.
    pub label: String,
    /// The events it stands for, as indices into [`Trace::events`].
    pub events: std::ops::Range<usize>,
}

/// The colour of an event kind: removals red, push-backs green, look-ahead purple,
/// scenario actions grey.
pub fn kind_color(kind: &str) -> RGBColor {
    match kind {
        "remove" => RGBColor(200, 30, 30),
        "pushback" => RGBColor(20, 140, 60),
        "lookahead_start" | "lookahead_stop" => LOOKAHEAD,
        _ => RGBColor(110, 110, 110),
    }
}

/// Groups the trace's events: same kind, same cause, at most 1 % of the run apart.
pub fn marks(trace: &Trace) -> Vec<Mark> {
    let gap = (0.01 * trace.t_end()).max(3.0 * trace.header.dt);
    struct Group {
        t: f64,
        it: usize,
        kind: String,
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
        let (kind, by) = (e.kind.clone(), e.by.clone());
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

/// A dashed vertical line per mark across `y`, labelled along the line at the top (or
/// with its number only); labels that would overlap are moved right.
pub fn draw_marks<Y>(
    chart: &mut ChartContext<SVGBackend, Cartesian2d<RangedCoordf64, Y>>,
    marks: &[Mark],
    y: (Y::ValueType, Y::ValueType),
    labels: bool,
) -> Draw
where
    Y: Ranged,
    Y::ValueType: Clone + 'static,
{
    let mut last_px: Option<i32> = None;
    for m in marks {
        let c = kind_color(&m.kind);
        chart.draw_series(DashedLineSeries::new(
            [(m.t, y.0.clone()), (m.t, y.1.clone())],
            4,
            3,
            c.mix(0.8).stroke_width(1),
        ))?;
        let text: String = if labels { m.label.chars().take(LABEL_CHARS).collect() } else { format!("({})", m.n) };
        let px = chart.backend_coord(&(m.t, y.1.clone())).0;
        let at = last_px.map_or(px, |l| px.max(l + 14));
        last_px = Some(at);
        let style = TextStyle::from((FONT, 11).into_font())
            .transform(FontTransform::Rotate270)
            .color(&c)
            .pos(Pos::new(HPos::Right, VPos::Top));
        chart.draw_series(std::iter::once(
            EmptyElement::at((m.t, y.1.clone())) + Text::new(text, (at - px - 6, 2), style),
        ))?;
    }
    Ok(())
}

/// The series' values' range.
pub fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}
