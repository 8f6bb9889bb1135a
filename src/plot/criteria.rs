//! The removal criteria at each removal (the paper's figs 11, 19, 24): for each removal, a
//! group of bars, one per candidate subtask, for C1′ (top) and C2 (bottom); the removed
//! subtask's bar is outlined, a protected one is marked.

use super::data::{Criteria, Event, Trace};
use super::style::{self, Draw, FONT, Mark, color};
use plotters::element::EmptyElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Which criterion a panel shows.
type Pick = fn(&Criteria) -> f64;

/// The removals that carry criteria, each with the number of its event marker.
fn removals<'a>(trace: &'a Trace, marks: &[Mark]) -> Vec<(&'a Event, usize)> {
    trace
        .events()
        .enumerate()
        .filter(|(_, e)| e.kind == "remove" && !e.criteria.is_empty())
        .map(|(i, e)| (e, marks.iter().find(|m| m.events.contains(&i)).map_or(0, |m| m.n)))
        .collect()
}

pub fn draw(trace: &Trace, marks: &[Mark]) -> Result<String, String> {
    style::svg((style::WIDTH, 720), |root| plot(root, trace, marks))
}

fn plot(root: &style::Area, trace: &Trace, marks: &[Mark]) -> Draw {
    let root = root.titled("Removal criteria of every candidate at each removal", (FONT, 18))?;
    let list = removals(trace, marks);
    if list.is_empty() {
        root.draw(&Text::new("no removal in this run", (40, 40), (FONT, 16)))?;
        return Ok(());
    }
    let panels = root.split_evenly((2, 1));
    let pick: [(&str, Pick); 2] = [("C1′", |c| c.c1), ("C2", |c| c.c2)];
    for (k, ((name, value), area)) in pick.iter().zip(&panels).enumerate() {
        panel(area, trace, &list, name, *value, k == 0)?;
    }
    Ok(())
}

fn panel(
    area: &style::Area,
    trace: &Trace,
    list: &[(&Event, usize)],
    name: &str,
    value: Pick,
    with_legend: bool,
) -> Draw {
    let tasks = &trace.header.tasks;
    let (lo, hi) = style::bounds(list.iter().flat_map(|(e, _)| e.criteria.iter().map(value)).chain([0.0]));
    let span = if hi - lo > 1e-12 { hi - lo } else { 1.0 };
    let y = lo..hi + 0.35 * span;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("criterion {name}"), (FONT, 15))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..list.len() as f64, y.clone())?;
    let no_label = |_: &f64| String::new();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&no_label)
        .y_desc(format!("{name} (no unit)"))
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .draw()?;
    let w = 0.8 / tasks.len().max(1) as f64;
    for (g, (e, n)) in list.iter().enumerate() {
        for c in &e.criteria {
            let Some(j) = tasks.iter().position(|t| t.name == c.task) else { continue };
            let x0 = g as f64 + 0.1 + j as f64 * w;
            let v = value(c);
            chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x0 + w * 0.9, v)], color(j).filled())))?;
            if e.task.as_deref() == Some(c.task.as_str()) {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x0 + w * 0.9, v)],
                    BLACK.stroke_width(2),
                )))?;
            }
            if c.protected {
                let s = TextStyle::from((FONT, 10).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Bottom));
                chart.draw_series(std::iter::once(Text::new("prot.", (x0 + w * 0.45, v), s)))?;
            }
        }
        let by = e.by.as_deref().map(|b| format!(" ({b})")).unwrap_or_default();
        let text = format!("({n}) it {}: {}{by}", e.it, e.task.as_deref().unwrap_or("-"));
        let s = TextStyle::from((FONT, 12).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        chart.draw_series(std::iter::once(EmptyElement::at((g as f64 + 0.5, y.start)) + Text::new(text, (0, 6), s)))?;
    }
    if with_legend {
        for (j, t) in tasks.iter().enumerate() {
            let c = color(j);
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                .label(t.name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.filled()));
        }
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label("removed (outlined)")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], BLACK.stroke_width(2)));
        style::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}
