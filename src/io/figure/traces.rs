//! The standard figures of a run's traces: outputs, torques, sliding variables and estimation
//! errors, one series per controller in its colour and dash.

use crate::error::Result;
use crate::io::read::Trace;
use plotters::prelude::*;
use std::collections::BTreeMap;

use super::*;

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
        dash: None,
    })
}

/// The series of one controller, in its colour and dashes ([`controller_style`]).
fn controller_series(
    name: &str,
    tr: &Trace,
    value: impl Fn(&Trace, usize) -> f64,
) -> Result<Series> {
    let (color, dash) = controller_style(name);
    let mut s = series_of(tr, &legend(name, tr), color, value)?;
    s.dash = dash;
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
        zoom: None,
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
