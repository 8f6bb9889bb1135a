//! The SVG map of a sweep: a 2-D slice (the first two swept quantities as axes), one mark
//! per sample coloured by outcome, the variants side by side. A figure shows the first
//! [`MAP_ROWS`] samples of each variant: more marks would not be seen, only weigh.

use super::summary::Summary;
use super::{Manifest, Row};
use plotters::prelude::*;

const FONT: &str = "sans-serif";

/// The most samples of one variant the map draws.
pub const MAP_ROWS: usize = 20_000;

/// The rows a map draws, kept as a sweep's rows go by: the first [`MAP_ROWS`] of each variant.
#[derive(Clone, Debug, Default)]
pub struct Kept {
    rows: Vec<Row>,
    per_variant: Vec<(String, usize)>,
}

impl Kept {
    pub fn add(&mut self, r: &Row) {
        let i = match self.per_variant.iter().position(|(v, _)| *v == r.variant) {
            Some(i) => i,
            None => {
                self.per_variant.push((r.variant.clone(), 0));
                self.per_variant.len() - 1
            }
        };
        if self.per_variant[i].1 < MAP_ROWS {
            self.per_variant[i].1 += 1;
            self.rows.push(r.clone());
        }
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }
}

/// The colour and legend word of a row's outcome.
fn style(r: &super::Row) -> (RGBColor, &'static str) {
    match (r.ok, r.outcome.as_str()) {
        (true, _) => (RGBColor(0x1a, 0x98, 0x50), "converged"),
        (false, "converged") => (RGBColor(0x75, 0x3e, 0xa0), "converged, violated"),
        (false, "budget_exhausted") => (RGBColor(0xf0, 0x8c, 0x00), "budget exhausted"),
        (false, "failed") => (RGBColor(0xd7, 0x19, 0x1c), "failed"),
        _ => (RGBColor(0x99, 0x99, 0x99), "not run"),
    }
}

/// The map as SVG text; a one-axis sweep puts the samples on a line.
pub fn svg(manifest: &Manifest, rows: &[Row], summary: &Summary) -> String {
    let mut out = String::new();
    let n = manifest.variants.len().max(1);
    if draw(manifest, rows, summary, &mut out, (420 * n as u32, 460)).is_err() {
        out = String::from("<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n");
    }
    out
}

fn draw(
    manifest: &Manifest,
    rows: &[Row],
    summary: &Summary,
    out: &mut String,
    size: (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    let axes = &manifest.axes;
    let label = |i: usize| {
        axes.get(i).map_or(String::new(), |(n, u)| if u.is_empty() { n.clone() } else { format!("{n} ({u})") })
    };
    let coord = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
    let range = |i: usize| {
        let (lo, hi) = rows
            .iter()
            .map(|r| coord(&r.values, i))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        if !(lo.is_finite() && hi.is_finite()) {
            (-1.0, 1.0)
        } else if hi - lo < 1e-12 {
            (lo - 1.0, hi + 1.0)
        } else {
            let pad = 0.04 * (hi - lo);
            (lo - pad, hi + pad)
        }
    };
    let (xr, yr) = (range(0), if axes.len() > 1 { range(1) } else { (-1.0, 1.0) });
    let root = SVGBackend::with_string(out, size).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, manifest.variants.len().max(1)));
    for (panel, (variant, vs)) in panels.iter().zip(manifest.variants.iter().zip(&summary.variants)) {
        let mut caption = format!("{variant}: {} of {} ({:.0} %)", vs.ok, vs.runs, 100.0 * vs.share);
        if vs.runs + vs.invalid > MAP_ROWS {
            caption.push_str(&format!(", the first {MAP_ROWS} drawn"));
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, (FONT, 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
        chart.configure_mesh().x_desc(label(0)).y_desc(label(1)).label_style((FONT, 12)).draw()?;
        let mut shown: Vec<&str> = vec![];
        for r in rows.iter().filter(|r| &r.variant == variant) {
            let (c, word) = style(r);
            let y = if axes.len() > 1 { coord(&r.values, 1) } else { 0.0 };
            let series = chart.draw_series(std::iter::once(Circle::new((coord(&r.values, 0), y), 3, c.filled())))?;
            if !shown.contains(&word) {
                shown.push(word);
                series.label(word).legend(move |(x, y)| Circle::new((x + 6, y), 4, c.filled()));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 12))
            .draw()?;
    }
    root.present()?;
    Ok(())
}
