//! The removal criteria at each removal (the paper's figs 11, 19, 24): for each removal, a
//! group of bars, one per candidate subtask, for C1′ (top) and C2 (bottom), each bar with
//! its value; the removed subtask's bar is outlined, a protected one is marked. A panel
//! whose values span orders of magnitude (A and B: eR's C1′ of −230 beside the values of
//! about 1 that decide) is drawn on a symmetric log scale, labelled as such, so that every
//! bar stays visible; the removals' labels are staggered over rows so that none overlaps.

use super::data::{Criteria, Event, Trace};
use super::style::{self, Draw, FONT, Mark, Sample, color};
use crate::vocab::EventKind;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Which criterion a panel shows.
type Pick = fn(&Criteria) -> f64;

/// The removals that carry criteria, each with the number of its event marker.
fn removals<'a>(trace: &'a Trace, marks: &[Mark]) -> Vec<(&'a Event, usize)> {
    trace
        .events()
        .enumerate()
        .filter(|(_, e)| e.kind == EventKind::Remove && !e.criteria.is_empty())
        .map(|(i, e)| (e, marks.iter().find(|m| m.events.contains(&i)).map_or(0, |m| m.n)))
        .collect()
}

/// The figure's height, px: the title and two panels.
const HEIGHT: u32 = 800;
/// The px a removal's label line takes, and the most rows labels are staggered over.
const ROW: u32 = 15;
const MAX_ROWS: usize = 4;
/// The rendered width of a character of a `size` px label, at most (plotters writes a font
/// of `size` px as `size / 1.24`; a sans-serif character is under 0.6 em wide).
pub fn char_px(size: f64) -> f64 {
    0.6 * size / 1.24
}

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg((style::WIDTH, HEIGHT), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let area = style::titled(root, "Removal criteria of every candidate at each removal", 18)?;
    let list = removals(trace, marks);
    if list.is_empty() {
        area.draw(&Text::new("no removal in this run", (40, 40), (FONT, 16)))?;
        return Ok(());
    }
    let panels = area.split_evenly((2, 1));
    let pick: [(&str, Pick); 2] = [("C1′", |c| c.c1), ("C2", |c| c.c2)];
    for (k, ((name, value), panel_area)) in pick.iter().zip(&panels).enumerate() {
        panel(root, panel_area, trace, &list, name, *value, k == 0)?;
    }
    Ok(())
}

/// How a panel maps a criterion's value to its y axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    Linear,
    /// `sign(v) · log10(1 + |v| / c)`: linear near 0, logarithmic past `c`.
    SymLog(f64),
}

impl Scale {
    /// Linear unless the largest |value| is over 20 times the median of the non-zero ones:
    /// then a symmetric log whose linear part ends at the decade below that median.
    pub fn for_values(values: &[f64]) -> Scale {
        let mut mags: Vec<f64> = values.iter().map(|v| v.abs()).filter(|v| *v > 0.0 && v.is_finite()).collect();
        if mags.is_empty() {
            return Scale::Linear;
        }
        mags.sort_by(f64::total_cmp);
        let (median, max) = (mags[mags.len() / 2], mags[mags.len() - 1]);
        if max <= 20.0 * median {
            return Scale::Linear;
        }
        Scale::SymLog(10f64.powf(median.log10().floor()))
    }

    pub fn map(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::SymLog(c) => v.signum() * (v.abs() / c).ln_1p() / std::f64::consts::LN_10,
        }
    }

    /// The axis description: the criterion, and the scale when it is not linear.
    pub fn describe(self, name: &str) -> String {
        match self {
            Scale::Linear => format!("{name} (no unit)"),
            Scale::SymLog(c) => format!("{name} (no unit), symmetric log scale, linear within ±{}", tick(c)),
        }
    }
}

/// A value as a bar's label: three significant digits at most.
pub fn number(v: f64) -> String {
    let a = v.abs();
    let s = if a == 0.0 {
        "0".to_string()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        let decimals = (2.0 - a.log10().floor()).clamp(0.0, 12.0) as usize;
        format!("{v:.decimals$}")
    };
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() { s[1..].to_string() } else { s }
}

/// A tick of a symmetric log axis: a power of ten as written by hand (`100`, `0.01`).
pub fn tick(v: f64) -> String {
    if v.fract() == 0.0 { format!("{v:.0}") } else { number(v) }
}

/// How many rows the removals' labels are staggered over so that none overlaps its
/// neighbours: a label may take as many groups' widths as there are rows.
pub fn label_rows(labels: &[String], group_px: f64, font: f64) -> usize {
    let widest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64 * char_px(font);
    ((widest + 6.0) / group_px.max(1.0)).ceil().max(1.0) as usize
}

fn panel(
    figure: &style::Area,
    area: &style::Area,
    trace: &Trace,
    list: &[(&Event, usize)],
    name: &str,
    value: Pick,
    with_legend: bool,
) -> Draw {
    let tasks = &trace.header.tasks;
    let values: Vec<f64> =
        list.iter().flat_map(|(e, _)| e.criteria.iter().filter(|c| !c.protected).map(value)).collect();
    let scale = Scale::for_values(&values);
    let (lo, hi) = style::bounds(values.iter().map(|&v| scale.map(v)).chain([0.0]));
    let span = if hi - lo > 1e-12 { hi - lo } else { 1.0 };
    // Room past each end for the bars' values.
    let y = (lo - if lo < 0.0 { 0.3 * span } else { 0.02 * span })..(hi + 0.3 * span);
    let labels: Vec<String> = list
        .iter()
        .map(|(e, n)| {
            let by = e.by.as_deref().map(|b| format!(" ({b})")).unwrap_or_default();
            format!("({n}) it {}: {}{by}", e.it, e.task.as_deref().unwrap_or("-"))
        })
        .collect();
    let area = style::titled(area, &format!("criterion {name}"), 15)?;
    let plot_w = f64::from(area.dim_in_pixel().0) - 24.0 - 64.0 - f64::from(style::LEGEND_W);
    let group_px = plot_w / list.len() as f64;
    let rows = label_rows(&labels, group_px, 12.0);
    let numbers_only = rows > MAX_ROWS;
    let rows = if numbers_only { 1 } else { rows };
    let mut chart = ChartBuilder::on(&area)
        .margin(12)
        .margin_right(12 + style::LEGEND_W)
        .x_label_area_size(10 + ROW * rows as u32)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..list.len() as f64, y.clone())?;
    let no_label = |_: &f64| String::new();
    let mut mesh = chart.configure_mesh();
    mesh.disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&no_label)
        .y_desc(scale.describe(name))
        .axis_desc_style((FONT, 13))
        .label_style((FONT, 12));
    if scale != Scale::Linear {
        mesh.disable_y_mesh().y_labels(0).y_label_formatter(&no_label);
    }
    mesh.draw()?;
    if let Scale::SymLog(c) = scale {
        symlog_ticks(&mut chart, scale, c, (lo, hi))?;
    }
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, 0.0), (list.len() as f64, 0.0)],
        BLACK.mix(0.5).stroke_width(1),
    )))?;
    let w = 0.8 / tasks.len().max(1) as f64;
    for (g, (e, _)) in list.iter().enumerate() {
        for c in &e.criteria {
            let Some(j) = tasks.iter().position(|t| t.name == c.task) else { continue };
            let x0 = g as f64 + 0.1 + j as f64 * w;
            let mid = x0 + w * 0.45;
            if c.protected {
                let s = TextStyle::from((FONT, 10).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Bottom));
                chart.draw_series(std::iter::once(Text::new("prot.", (mid, 0.0), s)))?;
                continue;
            }
            let v = scale.map(value(c));
            chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x0 + w * 0.9, v)], color(j).filled())))?;
            if e.task.as_deref() == Some(c.task.as_str()) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x0 + w * 0.9, v)],
                    BLACK.stroke_width(2),
                )))?;
                // The removed one is marked on the zero line too: its bar may be of no height.
                let (px, py) = chart.backend_coord(&(mid, 0.0));
                let (bx, by) = chart.plotting_area().get_base_pixel();
                let (px, py) = (px - bx, py - by);
                chart
                    .plotting_area()
                    .strip_coord_spec()
                    .draw(&Polygon::new(vec![(px, py - 1), (px - 4, py - 8), (px + 4, py - 8)], BLACK.filled()))?;
            }
            // The value, reading upwards from the bar's end (down from a negative one's).
            let up = v >= 0.0;
            let anchor = if up { HPos::Left } else { HPos::Right };
            let s = TextStyle::from((FONT, 10).into_font())
                .transform(FontTransform::Rotate270)
                .color(&BLACK)
                .pos(Pos::new(anchor, VPos::Center));
            let (px, py) = chart.backend_coord(&(mid, v));
            let (x0p, y0p) = chart.plotting_area().get_base_pixel();
            let py = if up { py - 3 } else { py + 3 };
            chart.plotting_area().strip_coord_spec().draw(&Text::new(number(value(c)), (px - x0p, py - y0p), s))?;
        }
        // The removal's label under its group, on its row of the stagger.
        let text = if numbers_only { format!("({})", list[g].1) } else { labels[g].clone() };
        let s = TextStyle::from((FONT, 12).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        let (px, py) = chart.backend_coord(&(g as f64 + 0.5, y.start));
        let row = g % rows;
        figure.draw(&Text::new(text, (px, py + 6 + ROW as i32 * row as i32), s))?;
    }
    if with_legend {
        let mut legend = style::Legend::default();
        for (j, t) in tasks.iter().enumerate() {
            legend.add(t.name.clone(), Sample::Box(color(j), 1.0));
        }
        legend.add("removed (outlined, ▼)", Sample::Outline(BLACK));
        legend.add("prot.: protected", Sample::Box(WHITE, 1.0));
        legend.draw(figure, style::legend_place(&chart, 0))?;
    }
    Ok(())
}

/// The ticks of a symmetric log axis: 0 and ±c·10^k within the data, labelled with the
/// values they stand for, with a light line across.
fn symlog_ticks(chart: &mut style::Chart, scale: Scale, c: f64, (lo, hi): (f64, f64)) -> Draw {
    let x_end = chart.x_range().end;
    let mut ticks = vec![0.0];
    for k in 0..12 {
        let v = c * 10f64.powi(k);
        for t in [v, -v] {
            let y = scale.map(t);
            if y >= lo - 0.05 && y <= hi + 0.05 {
                ticks.push(t);
            }
        }
    }
    for t in ticks {
        let y = scale.map(t);
        chart.draw_series(std::iter::once(PathElement::new(vec![(0.0, y), (x_end, y)], BLACK.mix(0.12))))?;
        let s = TextStyle::from((FONT, 12).into_font()).pos(Pos::new(HPos::Right, VPos::Center));
        let (px, py) = chart.backend_coord(&(0.0, y));
        let (x0, y0) = chart.plotting_area().get_base_pixel();
        chart.plotting_area().strip_coord_spec().draw(&Text::new(tick(t), (px - x0 - 6, py - y0), s))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{Scale, label_rows, number};

    #[test]
    fn a_panel_spanning_orders_of_magnitude_is_symmetric_log_and_keeps_small_bars_visible() {
        // Experiment B's C1′ at one removal: eR's −267.7 beside the values that decide.
        let v = [-4.434, -6.222, -0.309, -267.687, -4.5, 32.6, 5.5, -1.36];
        let s = Scale::for_values(&v);
        assert_eq!(s, Scale::SymLog(1.0));
        // On a linear axis −0.309 is 0.1 % of the range; here over twenty times that.
        let linear = 0.309 / (32.6 + 267.687);
        let share = s.map(-0.309).abs() / (s.map(32.6) - s.map(-267.687));
        assert!(share > 20.0 * linear, "{share} against {linear}");
        assert!(s.map(5.5) > s.map(1.0) && s.map(-267.687) < s.map(-6.222), "monotone");
        assert_eq!(Scale::for_values(&[0.026, 0.001, 0.025, 0.028]), Scale::Linear);
        assert!(s.describe("C1′").contains("symmetric log"));
    }

    #[test]
    fn bar_values_have_three_significant_digits() {
        assert_eq!(
            [-267.687, 32.58, 5.542, 0.0256, -0.0004, 0.0].map(number),
            ["-268", "32.6", "5.54", "0.0256", "-0.000400", "0"]
        );
    }

    #[test]
    fn labels_wider_than_a_group_are_staggered() {
        let l = vec!["(12) it 1038: eAlpha (limits)".to_string(); 3];
        assert_eq!(label_rows(&l, 400.0, 12.0), 1);
        assert!(label_rows(&l, 70.0, 12.0) >= 2);
    }
}
