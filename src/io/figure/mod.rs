//! Figures drawn from traces, as SVG: panels of overlaid controllers, and for any scenario its
//! outputs, torques, sliding variables and estimation errors.
//!
//! Drawn with plotters' SVG backend and no font machinery (text is left to the viewer), so it
//! works on a machine without system fonts. Long traces are reduced to the minimum and maximum
//! of each horizontal pixel bucket before drawing, which keeps every peak and keeps the files
//! small. A run that fell is drawn up to the fall and marked there with a cross.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::atomic::write_text;

mod traces;
pub use traces::*;

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// (t, value) points.
    pub points: Vec<(f64, f64)>,
    /// Mark the last point as a fall.
    pub fell: bool,
    /// Dashes (drawn, gap) in pixels; `None` for a solid line. The legend draws the same.
    pub dash: Option<(u32, u32)>,
}

/// One panel: a quantity with its unit, and its lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The y-axis label, quantity and unit.
    pub ylabel: String,
    /// The lines.
    pub series: Vec<Series>,
}

/// A figure: stacked panels sharing a time axis, one legend for all of them above the
/// panels, and optionally a zoomed copy of each panel beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The title.
    pub title: String,
    /// The time window \[s\].
    pub t_range: (f64, f64),
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
    /// A window \[s\] drawn beside each panel, where the action is (the first seconds).
    pub zoom: Option<(f64, f64)>,
}

impl Figure {
    /// The figure with a zoomed window beside each panel.
    #[must_use]
    pub fn zoomed(mut self, window: (f64, f64)) -> Self {
        self.zoom = Some(window);
        self
    }
}

/// Where a figure's panels lie in the picture (pixels), for checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The picture's size.
    pub size: (u32, u32),
    /// Each panel's plotting area (x0, y0, x1, y1), the zoomed copy after its panel.
    pub areas: Vec<(i32, i32, i32, i32)>,
    /// The colours of the series drawn, per area.
    pub colors: Vec<Vec<RGBColor>>,
    /// The legend's box (x0, y0, x1, y1), outside every plotting area.
    pub legend: (i32, i32, i32, i32),
}

/// Colour and dashes of a controller's line: the Okabe–Ito palette, which stays distinct for
/// colour-blind readers and in greyscale print, and a dash pattern of its own for each law
/// (solid for the paper's ISMC), so that overlapping curves can be told apart.
#[must_use]
pub fn controller_style(name: &str) -> (RGBColor, Option<(u32, u32)>) {
    match name {
        "ismc" => (RGBColor(0x00, 0x72, 0xb2), None),
        "state_feedback" => (RGBColor(0xd5, 0x5e, 0x00), Some((10, 5))),
        "lqr" => (RGBColor(0x00, 0x9e, 0x73), Some((3, 3))),
        "smc" => (RGBColor(0xcc, 0x79, 0xa7), Some((16, 4))),
        "super_twisting" => (RGBColor(0x56, 0xb4, 0xe9), Some((2, 5))),
        "ismc_antiwindup" => (RGBColor(0xe6, 0x9f, 0x00), Some((6, 3))),
        _ => (RGBColor(0x88, 0x44, 0xaa), Some((12, 3))),
    }
}

/// Colour of a controller's line ([`controller_style`]).
#[must_use]
pub fn controller_color(name: &str) -> RGBColor {
    controller_style(name).0
}

/// Legend name of a controller (the paper's "LQR" for the state-feedback baseline).
#[must_use]
pub fn controller_label(name: &str) -> &str {
    match name {
        "ismc" => "ISMC",
        "state_feedback" => "state feedback (paper's \"LQR\")",
        "lqr" => "optimal LQR",
        "smc" => "conventional SMC",
        "super_twisting" => "super-twisting SMC",
        "ismc_antiwindup" => "ISMC + anti-windup",
        other => other,
    }
}

/// Reduces points to at most two per bucket (the minimum and maximum, in time order) over
/// `buckets` equal slices of [t0, t1], dropping points outside.
#[must_use]
pub fn min_max_decimate(
    points: &[(f64, f64)],
    t0: f64,
    t1: f64,
    buckets: usize,
) -> Vec<(f64, f64)> {
    let inside: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(t, _)| *t >= t0 && *t <= t1)
        .collect();
    if inside.len() <= 2 * buckets || buckets == 0 {
        return inside;
    }
    let width = (t1 - t0) / buckets as f64;
    let mut out = Vec::with_capacity(2 * buckets + 1);
    let mut i = 0;
    while i < inside.len() {
        let b = (((inside[i].0 - t0) / width) as usize).min(buckets - 1);
        let mut lo = i;
        let mut hi = i;
        let mut j = i;
        while j < inside.len() && (((inside[j].0 - t0) / width) as usize).min(buckets - 1) == b {
            if inside[j].1 < inside[lo].1 {
                lo = j;
            }
            if inside[j].1 > inside[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let (a, c) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(inside[a]);
        if c != a {
            out.push(inside[c]);
        }
        i = j;
    }
    out
}

fn plot_err(title: &str) -> impl Fn(String) -> Error + '_ {
    move |message| Error::Figure {
        title: title.to_string(),
        message,
    }
}

/// A box in pixels: (x0, y0, x1, y1).
pub type Rect = (i32, i32, i32, i32);

/// An axis tick's label, as plotters writes it, except that a zero is `0`: the tick at zero is
/// computed as a sum that may land at -1e-17 (`-0.0`) or print as `0.0`.
fn tick_label(v: &f64) -> String {
    let text =
        <plotters::coord::types::RangedCoordf64 as plotters::coord::ranged1d::ValueFormatter<
            f64,
        >>::format(v);
    if text.chars().all(|c| matches!(c, '-' | '0' | '.')) {
        "0".to_string()
    } else {
        text
    }
}

/// One legend entry: the label, the colour and the dashes of its line.
type LegendEntry = (String, RGBColor, Option<(u32, u32)>);

/// The legend's entries: each (label, colour, dash) once, in the order of the panels.
fn legend_entries(fig: &Figure) -> Vec<LegendEntry> {
    let mut out: Vec<LegendEntry> = Vec::new();
    for s in fig.panels.iter().flat_map(|p| &p.series) {
        if !out
            .iter()
            .any(|(l, c, d)| *l == s.label && *c == s.color && *d == s.dash)
        {
            out.push((s.label.clone(), s.color, s.dash));
        }
    }
    out
}

/// The width of a legend entry [px]: its swatch and its text at 16 px (an estimate without
/// fonts, 8.6 px a character, generous for DejaVu Sans and Helvetica).
fn entry_width(label: &str) -> i32 {
    44 + (label.chars().count() as f64 * 8.6) as i32 + 24
}

/// The legend's rows: entries packed left to right within `width`.
fn legend_rows(entries: &[LegendEntry], width: i32) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = width;
    for (i, (label, _, _)) in entries.iter().enumerate() {
        let w = entry_width(label);
        if used + w > width && rows.last().is_none_or(|r| !r.is_empty()) {
            rows.push(Vec::new());
            used = 0;
        }
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
        used += w;
    }
    rows
}

/// A line of `points` drawn solid or with `dash` (drawn, gap) px, as the series are.
fn dashed_segments(a: (i32, i32), b: (i32, i32), dash: Option<(u32, u32)>) -> Vec<[(i32, i32); 2]> {
    let Some((on, off)) = dash else {
        return vec![[a, b]];
    };
    let mut out = Vec::new();
    let mut x = a.0;
    while x < b.0 {
        out.push([(x, a.1), ((x + on as i32).min(b.0), a.1)]);
        x += (on + off) as i32;
    }
    out
}

/// Draws one panel over `t_range` into `area`: its plotting area and the colours drawn.
fn draw_panel<DB: DrawingBackend>(
    fig: &Figure,
    panel: &Panel,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    (t0, t1): (f64, f64),
    last: bool,
    width: u32,
) -> Result<(Rect, Vec<RGBColor>)> {
    let err = plot_err(&fig.title);
    let series: Vec<(&Series, Vec<(f64, f64)>)> = panel
        .series
        .iter()
        .map(|s| (s, min_max_decimate(&s.points, t0, t1, width as usize)))
        .collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, pts) in &series {
        for &(_, v) in pts {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9 * hi.abs().max(1.0)).max(1e-12);
    let (lo, hi) = (lo - pad, hi + pad);
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(6)
        .x_label_area_size(if last { 40 } else { 18 })
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_desc(if last { "t [s]" } else { "" })
        .y_desc(panel.ylabel.as_str())
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 17))
        .max_light_lines(1)
        .light_line_style(RGBColor(0xf0, 0xf0, 0xf0))
        .bold_line_style(RGBColor(0xd8, 0xd8, 0xd8))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let mut colors = Vec::new();
    for (s, pts) in &series {
        let color = s.color;
        colors.push(color);
        match s.dash {
            Some((on, off)) => chart.draw_series(DashedLineSeries::new(
                pts.iter().copied(),
                on,
                off,
                color.stroke_width(2),
            )),
            None => chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2))),
        }
        .map_err(|e| err(e.to_string()))?;
        // A fall inside this window is marked where it happened.
        if s.fell
            && let (Some(&(t, v)), Some(&(tl, _))) = (pts.last(), s.points.last())
            && t == tl
        {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (t, v),
                    6,
                    color.stroke_width(2),
                )))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    Ok(((xr.start, yr.start, xr.end, yr.end), colors))
}

/// Draws a figure to SVG text, and reports where its panels and its legend are.
///
/// The legend sits in a band of its own between the title and the panels, one entry per
/// line style, each drawn with its line's colour and dashes. With [`Figure::zoom`], each
/// panel's zoomed window is drawn to its right (38 % of the width).
///
/// # Errors
/// [`Error::InvalidInput`] for a figure without panels or an empty time window.
pub fn render_svg(fig: &Figure, width: u32, panel_height: u32) -> Result<(String, Layout)> {
    let window = fig.t_range.1 - fig.t_range.0;
    let zoom_ok = fig
        .zoom
        .is_none_or(|(a, b)| a < b && a.is_finite() && b.is_finite());
    if fig.panels.is_empty() || window.is_nan() || window <= 0.0 || !zoom_ok {
        return Err(Error::input("figure", "needs panels and a time window"));
    }
    let err = plot_err(&fig.title);
    let entries = legend_entries(fig);
    let rows = legend_rows(&entries, width as i32 - 40);
    let legend_height = 12 + 26 * rows.len() as u32;
    let title_height = 40;
    let height = title_height + legend_height + panel_height * fig.panels.len() as u32 + 30;
    let mut svg = String::new();
    let mut layout = Layout {
        size: (width, height),
        areas: Vec::new(),
        colors: Vec::new(),
        legend: (0, 0, 0, 0),
    };
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let root = root
            .titled(&fig.title, ("sans-serif", 24))
            .map_err(|e| err(e.to_string()))?;
        // The legend: a box of its own between the title and the panels.
        let (ox, oy) = root.get_base_pixel();
        let (x0, x1) = (10 - ox, width as i32 - 10 - ox);
        let (top, bottom) = (2, legend_height as i32 - 4);
        layout.legend = (x0 + ox, top + oy, x1 + ox, bottom + oy);
        root.draw(&Rectangle::new(
            [(x0, top), (x1, bottom)],
            RGBColor(0xcc, 0xcc, 0xcc).stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?;
        for (r, row) in rows.iter().enumerate() {
            let y = top + 6 + 13 + 26 * r as i32;
            let mut x = x0 + 12;
            for &i in row {
                let (label, color, dash) = &entries[i];
                for seg in dashed_segments((x, y), (x + 36, y), *dash) {
                    root.draw(&PathElement::new(seg.to_vec(), color.stroke_width(2)))
                        .map_err(|e| err(e.to_string()))?;
                }
                root.draw(&Text::new(
                    label.clone(),
                    (x + 44, y - 8),
                    ("sans-serif", 16).into_font(),
                ))
                .map_err(|e| err(e.to_string()))?;
                x += entry_width(label);
            }
        }
        let (_, body) = root.split_vertically(legend_height);
        let (body, _) = body.split_vertically(body.dim_in_pixel().1 - 10);
        let panel_rows = body.split_evenly((fig.panels.len(), 1));
        for (k, (panel, area)) in fig.panels.iter().zip(panel_rows.iter()).enumerate() {
            let last = k + 1 == fig.panels.len();
            match fig.zoom {
                None => {
                    let (a, c) = draw_panel(fig, panel, area, fig.t_range, last, width)?;
                    layout.areas.push(a);
                    layout.colors.push(c);
                }
                Some(z) => {
                    let split = (f64::from(width) * 0.62) as u32;
                    let (left, right) = area.split_horizontally(split);
                    let (a, c) = draw_panel(fig, panel, &left, fig.t_range, last, split)?;
                    layout.areas.push(a);
                    layout.colors.push(c);
                    let (a, c) = draw_panel(fig, panel, &right, z, last, width - split)?;
                    layout.areas.push(a);
                    layout.colors.push(c);
                }
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok((svg, layout))
}

/// Draws a figure to `path` (written atomically).
///
/// # Errors
/// As [`render_svg`] and [`write_text`].
pub fn write_figure(path: &Path, fig: &Figure) -> Result<Layout> {
    let (svg, layout) = render_svg(fig, 900, 220)?;
    write_text(path, &svg)?;
    Ok(layout)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64 * 1e-3, ((k * 37) % 101) as f64))
            .collect();
        let d = min_max_decimate(&pts, 0.0, 10.0, 100);
        assert!(d.len() <= 200);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
        let max = d.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = d.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!((min, max), (0.0, 100.0));
    }
}
