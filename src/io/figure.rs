//! Figures drawn from traces, as SVG: panels of overlaid controllers, and for any scenario its
//! outputs, torques, sliding variables and estimation errors.
//!
//! Drawn with plotters' SVG backend and no font machinery (text is left to the viewer), so it
//! works on a machine without system fonts. Long traces are reduced to the minimum and maximum
//! of each horizontal pixel bucket before drawing, which keeps every peak and keeps the files
//! small. A run that fell is drawn up to the fall and marked there with a cross.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::io::read::Trace;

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
    /// Draw dashed (to tell overlapping lines apart).
    pub dashed: bool,
}

/// One panel: a quantity with its unit, and its lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The y-axis label, quantity and unit.
    pub ylabel: String,
    /// The lines.
    pub series: Vec<Series>,
}

/// A figure: stacked panels sharing a time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The title.
    pub title: String,
    /// The time window \[s\].
    pub t_range: (f64, f64),
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// Where a figure's panels lie in the picture (pixels), for checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The picture's size.
    pub size: (u32, u32),
    /// Each panel's plotting area (x0, y0, x1, y1).
    pub areas: Vec<(i32, i32, i32, i32)>,
    /// The colours of the series drawn, per panel.
    pub colors: Vec<Vec<RGBColor>>,
}

/// Colour of a controller's line.
#[must_use]
pub fn controller_color(name: &str) -> RGBColor {
    match name {
        "ismc" => RGBColor(0x1f, 0x77, 0xb4),
        "state_feedback" => RGBColor(0xd6, 0x27, 0x28),
        "lqr" => RGBColor(0x2c, 0xa0, 0x2c),
        "smc" => RGBColor(0xff, 0x7f, 0x0e),
        "super_twisting" => RGBColor(0x8c, 0x56, 0x4b),
        "ismc_antiwindup" => RGBColor(0x17, 0xbe, 0xcf),
        _ => RGBColor(0x94, 0x67, 0xbd),
    }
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

/// Draws a figure to SVG text, and reports where its panels are.
///
/// # Errors
/// [`Error::InvalidInput`] for a figure without panels or an empty time window.
pub fn render_svg(fig: &Figure, width: u32, panel_height: u32) -> Result<(String, Layout)> {
    let window = fig.t_range.1 - fig.t_range.0;
    if fig.panels.is_empty() || window.is_nan() || window <= 0.0 {
        return Err(Error::input("figure", "needs panels and a time window"));
    }
    let height = 40 + panel_height * fig.panels.len() as u32 + 30;
    let mut svg = String::new();
    let mut layout = Layout {
        size: (width, height),
        areas: Vec::new(),
        colors: Vec::new(),
    };
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
        let root = root
            .titled(&fig.title, ("sans-serif", 24))
            .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
        let (body, _) = root.split_vertically(root.dim_in_pixel().1 - 10);
        let rows = body.split_evenly((fig.panels.len(), 1));
        let (t0, t1) = fig.t_range;
        for (k, (panel, area)) in fig.panels.iter().zip(rows.iter()).enumerate() {
            let last = k + 1 == fig.panels.len();
            let series: Vec<(Series, Vec<(f64, f64)>)> = panel
                .series
                .iter()
                .map(|s| {
                    (
                        s.clone(),
                        min_max_decimate(&s.points, t0, t1, width as usize),
                    )
                })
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
                .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(if last { "t [s]" } else { "" })
                .y_desc(panel.ylabel.as_str())
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 17))
                .max_light_lines(1)
                .light_line_style(RGBColor(0xf0, 0xf0, 0xf0))
                .bold_line_style(RGBColor(0xd8, 0xd8, 0xd8))
                .draw()
                .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
            let mut colors = Vec::new();
            for (s, pts) in &series {
                let color = s.color;
                colors.push(color);
                let drawn = if s.dashed {
                    chart.draw_series(DashedLineSeries::new(
                        pts.iter().copied(),
                        7,
                        5,
                        color.stroke_width(2),
                    ))
                } else {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                };
                drawn
                    .map_err(|e| plot_err(&fig.title)(e.to_string()))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
                if s.fell
                    && let Some(&(t, v)) = pts.last()
                {
                    chart
                        .draw_series(std::iter::once(Cross::new(
                            (t, v),
                            6,
                            color.stroke_width(2),
                        )))
                        .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(0xcc, 0xcc, 0xcc))
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            layout.areas.push((xr.start, yr.start, xr.end, yr.end));
            layout.colors.push(colors);
        }
        root.present()
            .map_err(|e| plot_err(&fig.title)(e.to_string()))?;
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

/// A series of `column` (or a function of the columns) from a trace.
fn series_of(
    trace: &Trace,
    label: &str,
    color: RGBColor,
    value: impl Fn(&Trace, usize) -> f64,
) -> Result<Series> {
    let t = trace.column("t")?;
    Ok(Series {
        label: label.to_string(),
        color,
        points: (0..t.len()).map(|i| (t[i], value(trace, i))).collect(),
        fell: trace.fell_at().is_some(),
        dashed: false,
    })
}

/// The series of one controller: solid for the ISMC, dashed for the others, so overlapping
/// responses stay visible.
fn controller_series(
    name: &str,
    tr: &Trace,
    value: impl Fn(&Trace, usize) -> f64,
) -> Result<Series> {
    let mut s = series_of(tr, &legend(name, tr), controller_color(name), value)?;
    s.dashed = name != "ismc";
    Ok(s)
}

fn legend(name: &str, trace: &Trace) -> String {
    match trace.fell_at() {
        Some(t) => format!("{} (fell at t = {t:.2} s)", controller_label(name)),
        None => controller_label(name).to_string(),
    }
}

const OUTPUT_AXES: [(&str, &str); 3] = [
    ("x1", "x1: position [m]"),
    ("x3", "x3: pitch [rad]"),
    ("x5", "x5: yaw [rad]"),
];

/// The latest end time among the traces \[s\].
#[must_use]
pub fn t_end(traces: &BTreeMap<String, Trace>) -> f64 {
    traces
        .values()
        .filter_map(|t| t.columns.get("t").and_then(|c| c.last().copied()))
        .fold(0.0, f64::max)
}

/// A panel's y label and its quantity, a linear combination Σ coefficient·column of a trace.
pub type PanelSpec<'a> = (&'a str, &'a [(&'a str, f64)]);

/// One panel per spec, every controller's trace overlaid.
///
/// # Errors
/// When a trace lacks a column.
pub fn panels_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
    panels: &[PanelSpec<'_>],
) -> Result<Figure> {
    let mut out = Vec::new();
    for &(ylabel, terms) in panels {
        let mut series = Vec::new();
        for (name, tr) in traces {
            let cols: Vec<(&[f64], f64)> = terms
                .iter()
                .map(|&(c, k)| Ok((tr.column(c)?, k)))
                .collect::<Result<_>>()?;
            series.push(controller_series(name, tr, |_, i| {
                cols.iter().map(|(c, k)| k * c[i]).sum()
            })?);
        }
        out.push(Panel {
            ylabel: ylabel.to_string(),
            series,
        });
    }
    Ok(Figure {
        title: title.to_string(),
        t_range,
        panels: out,
    })
}

/// One panel per (column, y label), every controller's trace of that column overlaid.
///
/// # Errors
/// When a trace lacks a column.
pub fn columns_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
    columns: &[(&str, &str)],
) -> Result<Figure> {
    let terms: Vec<[(&str, f64); 1]> = columns.iter().map(|&(c, _)| [(c, 1.0)]).collect();
    let specs: Vec<PanelSpec<'_>> = columns
        .iter()
        .zip(&terms)
        .map(|(&(_, ylabel), t)| (ylabel, &t[..]))
        .collect();
    panels_figure(title, traces, t_range, &specs)
}

/// The outputs x1, x3, x5 of every controller, overlaid.
///
/// # Errors
/// When a trace lacks a column.
pub fn outputs_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
) -> Result<Figure> {
    columns_figure(title, traces, t_range, &OUTPUT_AXES)
}

/// The wheel torques u_L, u_R of every controller.
///
/// # Errors
/// When a trace lacks a column.
pub fn torques_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
) -> Result<Figure> {
    let axes = [
        ("u_l", "T_L: left torque [N·m]"),
        ("u_r", "T_R: right torque [N·m]"),
    ];
    columns_figure(title, traces, t_range, &axes)
}

/// The sliding variables s1, s2 of every controller.
///
/// # Errors
/// When a trace lacks a column.
pub fn sliding_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
) -> Result<Figure> {
    columns_figure(
        title,
        traces,
        t_range,
        &[("s1", "s1 [—]"), ("s2", "s2 [—]")],
    )
}

/// The estimation errors x2 − x̂2, x4 − x̂4, x6 − x̂6 of every controller.
///
/// # Errors
/// When a trace lacks a column.
pub fn estimation_figure(
    title: &str,
    traces: &BTreeMap<String, Trace>,
    t_range: (f64, f64),
) -> Result<Figure> {
    let specs: [PanelSpec<'_>; 3] = [
        ("x2 − x̂2 [m/s]", &[("x2", 1.0), ("xhat2", -1.0)]),
        ("x4 − x̂4 [rad/s]", &[("x4", 1.0), ("xhat4", -1.0)]),
        ("x6 − x̂6 [rad/s]", &[("x6", 1.0), ("xhat6", -1.0)]),
    ];
    panels_figure(title, traces, t_range, &specs)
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
