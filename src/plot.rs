//! Figures drawn from trace files, as SVG: the paper's Fig. 5–9 and, for any scenario, its
//! outputs, torques, sliding variables and estimation errors.
//!
//! Drawn with plotters' SVG backend and no font machinery (text is left to the viewer), so it
//! works on a machine without system fonts. Long traces are reduced to the minimum and maximum
//! of each horizontal pixel bucket before drawing, which keeps every peak and keeps the files
//! small. A run that fell is drawn up to the fall and marked there with a cross.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::output::write_text;

/// A trace file read back: its columns by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column name → values.
    pub columns: BTreeMap<String, Vec<f64>>,
    /// The run's outcome as written in `indices.csv` (`completed`, `fell at t = …`), if known.
    pub outcome: Option<String>,
}

impl Trace {
    /// Reads `trace_<controller>.csv`.
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Csv`] when the file cannot be read; [`Error::InvalidInput`]
    /// for a non-numeric cell or a file without a `t` column.
    pub fn read(path: &Path) -> Result<Self> {
        let csv_err = |source| Error::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut r = csv::Reader::from_path(path).map_err(csv_err)?;
        let names: Vec<String> = r
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (line, rec) in r.records().enumerate() {
            let rec = rec.map_err(csv_err)?;
            for (i, cell) in rec.iter().enumerate().take(names.len()) {
                let v: f64 = cell.parse().map_err(|_| {
                    Error::input(
                        format!("{} line {}", path.display(), line + 2),
                        format!("`{cell}` in column {} is not a number", names[i]),
                    )
                })?;
                cols[i].push(v);
            }
        }
        if !names.iter().any(|n| n == "t") {
            return Err(Error::input(
                path.display().to_string(),
                "has no `t` column",
            ));
        }
        Ok(Trace {
            columns: names.into_iter().zip(cols).collect(),
            outcome: None,
        })
    }

    /// A column, or an error naming it.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the trace has no such column.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        self.columns
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| Error::input("trace", format!("has no column `{name}`")))
    }

    /// The time of the fall, if the outcome says the run fell or diverged.
    #[must_use]
    pub fn fell_at(&self) -> Option<f64> {
        let o = self.outcome.as_deref()?;
        if o == "completed" {
            return None;
        }
        self.columns.get("t").and_then(|t| t.last().copied())
    }
}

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

fn plot_err(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(format!("drawing: {e}")),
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
    let fake = Path::new("<svg>");
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| plot_err(fake)(e.to_string()))?;
        let root = root
            .titled(&fig.title, ("sans-serif", 24))
            .map_err(|e| plot_err(fake)(e.to_string()))?;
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
                .map_err(|e| plot_err(fake)(e.to_string()))?;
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
                .map_err(|e| plot_err(fake)(e.to_string()))?;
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
                    .map_err(|e| plot_err(fake)(e.to_string()))?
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
                        .map_err(|e| plot_err(fake)(e.to_string()))?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(0xcc, 0xcc, 0xcc))
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(|e| plot_err(fake)(e.to_string()))?;
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            layout.areas.push((xr.start, yr.start, xr.end, yr.end));
            layout.colors.push(colors);
        }
        root.present().map_err(|e| plot_err(fake)(e.to_string()))?;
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

/// The traces of a scenario folder, by controller name, with outcomes from `indices.csv`.
///
/// # Errors
/// [`Error::Io`] when the folder cannot be read; as [`Trace::read`].
pub fn read_scenario(dir: &Path) -> Result<BTreeMap<String, Trace>> {
    let mut traces = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(ctrl) = name
            .strip_prefix("trace_")
            .and_then(|n| n.strip_suffix(".csv"))
        {
            traces.insert(ctrl.to_string(), Trace::read(&e.path())?);
        }
    }
    let indices = dir.join("indices.csv");
    if let Ok(mut r) = csv::Reader::from_path(&indices) {
        for rec in r.records().flatten() {
            if let (Some(ctrl), Some(outcome)) = (rec.get(1), rec.get(3))
                && let Some(t) = traces.get_mut(ctrl)
            {
                t.outcome = Some(outcome.to_string());
            }
        }
    }
    Ok(traces)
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

fn t_end(traces: &BTreeMap<String, Trace>) -> f64 {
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

/// A figure written, with its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    /// The SVG file.
    pub path: PathBuf,
    /// Where its panels lie.
    pub layout: Layout,
}

/// Draws the four generic figures of every scenario folder under `dir` (those holding
/// `trace_*.csv`) and, where the paper's scenarios are there, its Fig. 5–9. Returns the files
/// written.
///
/// # Errors
/// [`Error::InvalidInput`] when `dir` holds no traces; I/O and CSV errors.
pub fn plot_dir(dir: &Path) -> Result<Vec<Drawn>> {
    let mut scenarios: BTreeMap<String, BTreeMap<String, Trace>> = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        if e.path().is_dir() {
            let traces = read_scenario(&e.path())?;
            if !traces.is_empty() {
                scenarios.insert(e.file_name().to_string_lossy().into_owned(), traces);
            }
        }
    }
    if scenarios.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "holds no <scenario>/trace_<controller>.csv to plot (run `twip run` or `twip paper` first)",
        ));
    }
    let mut drawn = Vec::new();
    let mut draw = |path: PathBuf, fig: Figure| -> Result<()> {
        let layout = write_figure(&path, &fig)?;
        drawn.push(Drawn { path, layout });
        Ok(())
    };
    for (name, traces) in &scenarios {
        let d = dir.join(name);
        let full = (0.0, t_end(traces).max(1e-9));
        draw(
            d.join("outputs.svg"),
            outputs_figure(&format!("{name}: outputs"), traces, full)?,
        )?;
        draw(
            d.join("torques.svg"),
            torques_figure(&format!("{name}: wheel torques"), traces, full)?,
        )?;
        draw(
            d.join("sliding.svg"),
            sliding_figure(&format!("{name}: sliding variables"), traces, full)?,
        )?;
        draw(
            d.join("estimation.svg"),
            estimation_figure(&format!("{name}: estimation errors"), traces, full)?,
        )?;
    }
    // The paper's figures.
    if let Some(reg) = scenarios.get("regulation") {
        let ismc: BTreeMap<String, Trace> = reg
            .iter()
            .filter(|(k, _)| *k == "ismc")
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        if !ismc.is_empty() {
            draw(
                dir.join("fig5_estimation_errors.svg"),
                estimation_figure(
                    "Fig. 5: estimation errors of x2, x4, x6 (regulation, ISMC)",
                    &ismc,
                    (0.0, 5.0),
                )?,
            )?;
            draw(
                dir.join("fig6a_regulation_outputs.svg"),
                outputs_figure("Fig. 6(a): regulation, outputs (ISMC)", &ismc, (0.0, 10.0))?,
            )?;
            draw(
                dir.join("fig6b_regulation_torques.svg"),
                torques_figure(
                    "Fig. 6(b): regulation, wheel torques (ISMC)",
                    &ismc,
                    (0.0, 10.0),
                )?,
            )?;
        }
    }
    for (scenario, file, title) in [
        (
            "continuous",
            "fig7_continuous.svg",
            "Fig. 7: continuous disturbance d_L = 0.3 sin t, d_R = 0.3 cos t",
        ),
        (
            "constant",
            "fig8_constant.svg",
            "Fig. 8: constant disturbance d_L = 0.3 N·m, 10 s ≤ t < 30 s",
        ),
        (
            "parameter",
            "fig9_parameter.svg",
            "Fig. 9: parameter variation",
        ),
    ] {
        if let Some(traces) = scenarios.get(scenario) {
            let pair: BTreeMap<String, Trace> = traces
                .iter()
                .filter(|(k, _)| *k == "ismc" || *k == "state_feedback")
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect();
            if !pair.is_empty() {
                draw(
                    dir.join(file),
                    outputs_figure(title, &pair, (0.0, t_end(&pair).max(1e-9)))?,
                )?;
            }
        }
    }
    Ok(drawn)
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
