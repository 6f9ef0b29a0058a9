//! Bode diagrams of loops, as SVG: |L| in dB and ∠L in degrees against ω on a logarithmic
//! axis, one line per loop, with the margins marked — a vertical line at each loop's gain
//! crossover down to its phase, and one at its phase crossover up to its gain — and the 0 dB
//! and −180° references. Drawn with plotters' SVG backend, as the other figures.

use std::path::Path;

use nalgebra::Complex;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::lti::margins::Margins;

/// One loop of a Bode diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct BodeLoop {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// (ω \[rad/s\], L(jω)) points, ω increasing.
    pub response: Vec<(f64, Complex<f64>)>,
    /// Its margins, marked on the diagram.
    pub margins: Margins,
}

fn fig_err(title: &str) -> impl Fn(String) -> Error + '_ {
    move |message| Error::Figure {
        title: title.to_string(),
        message,
    }
}

/// The phase of each point in degrees, unwrapped along ω (no jumps of 360°).
fn unwrapped_phase(response: &[(f64, Complex<f64>)]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(response.len());
    for (_, l) in response {
        let mut p = l.arg().to_degrees();
        if let Some(prev) = out.last() {
            while p - prev > 180.0 {
                p -= 360.0;
            }
            while p - prev < -180.0 {
                p += 360.0;
            }
        }
        out.push(p);
    }
    out
}

/// Draws the Bode diagram of `loops` to SVG text.
///
/// # Errors
/// [`Error::InvalidInput`] without loops or points; [`Error::Figure`] from the backend.
pub fn render_bode(title: &str, loops: &[BodeLoop]) -> Result<String> {
    let points = loops.iter().flat_map(|l| l.response.iter());
    let (mut w_lo, mut w_hi) = (f64::INFINITY, 0.0f64);
    for (w, _) in points {
        if *w > 0.0 {
            w_lo = w_lo.min(*w);
            w_hi = w_hi.max(*w);
        }
    }
    if loops.is_empty() || w_lo >= w_hi {
        return Err(Error::input(
            "bode",
            "needs loops with points at two frequencies",
        ));
    }
    let err = fig_err(title);
    let mags: Vec<Vec<f64>> = loops
        .iter()
        .map(|l| {
            l.response
                .iter()
                .map(|(_, v)| 20.0 * v.norm().log10())
                .collect()
        })
        .collect();
    let phases: Vec<Vec<f64>> = loops.iter().map(|l| unwrapped_phase(&l.response)).collect();
    let range = |vals: &[Vec<f64>], pad: f64, must: f64| {
        let finite = vals.iter().flatten().copied().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((must, must), |(a, b), v| (a.min(v), b.max(v)));
        (lo.max(-200.0) - pad, hi.min(200.0) + pad)
    };
    let (m_lo, m_hi) = range(&mags, 5.0, 0.0);
    let (p_lo, p_hi) = range(&phases, 20.0, -180.0);
    let (width, height) = (900u32, 640u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| err(e.to_string()))?;
        let (top, bottom) = root.split_vertically((height - 40) / 2);
        let mut mag = ChartBuilder::on(&top)
            .margin(10)
            .x_label_area_size(20)
            .y_label_area_size(60)
            .build_cartesian_2d((w_lo..w_hi).log_scale(), m_lo..m_hi)
            .map_err(|e| err(e.to_string()))?;
        mag.configure_mesh()
            .y_desc("|L| [dB]")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let mut ph = ChartBuilder::on(&bottom)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((w_lo..w_hi).log_scale(), p_lo..p_hi)
            .map_err(|e| err(e.to_string()))?;
        ph.configure_mesh()
            .x_desc("ω [rad/s]")
            .y_desc("∠L [deg]")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let grey = RGBColor(0x99, 0x99, 0x99);
        mag.draw_series(LineSeries::new(
            [(w_lo, 0.0), (w_hi, 0.0)],
            grey.stroke_width(1),
        ))
        .map_err(|e| err(e.to_string()))?;
        // −180° and its 360° repeats within the range.
        let mut reference = -180.0;
        while reference > p_lo {
            reference -= 360.0;
        }
        while reference < p_hi {
            if reference > p_lo {
                ph.draw_series(LineSeries::new(
                    [(w_lo, reference), (w_hi, reference)],
                    grey.stroke_width(1),
                ))
                .map_err(|e| err(e.to_string()))?;
            }
            reference += 360.0;
        }
        for ((l, m), p) in loops.iter().zip(&mags).zip(&phases) {
            let style = l.color.stroke_width(2);
            let pts = |vals: &[f64]| -> Vec<(f64, f64)> {
                l.response
                    .iter()
                    .zip(vals)
                    .filter(|((w, _), v)| *w > 0.0 && v.is_finite())
                    .map(|((w, _), v)| (*w, v.clamp(-1e3, 1e3)))
                    .collect()
            };
            mag.draw_series(LineSeries::new(pts(m), style))
                .map_err(|e| err(e.to_string()))?
                .label(l.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
            ph.draw_series(LineSeries::new(pts(p), style))
                .map_err(|e| err(e.to_string()))?;
            let thin = l.color.stroke_width(1);
            // The gain crossover: from 0 dB, and in the phase panel from −180° to the phase.
            if let (Some(wc), Some(pm)) = (l.margins.crossover, l.margins.phase_deg) {
                let at = p
                    .iter()
                    .zip(&l.response)
                    .min_by(|a, b| (a.1.0 - wc).abs().total_cmp(&(b.1.0 - wc).abs()))
                    .map_or(-180.0 + pm, |(v, _)| *v);
                let base = at - pm;
                ph.draw_series(LineSeries::new([(wc, base), (wc, at)], thin))
                    .map_err(|e| err(e.to_string()))?;
                ph.draw_series([Circle::new((wc, at), 4, l.color.filled())])
                    .map_err(|e| err(e.to_string()))?;
                ph.draw_series([Text::new(
                    format!("PM {pm:.1}° at {wc:.2} rad/s"),
                    (wc, at),
                    ("sans-serif", 13).into_font().color(&l.color),
                )])
                .map_err(|e| err(e.to_string()))?;
            }
            // The phase crossover: from |L| up (or down) to 0 dB.
            if let Some(wp) = l.margins.phase_crossover {
                let g = l.margins.gain_high.unwrap_or(l.margins.gain_low);
                if g > 0.0 && wp > 0.0 && wp.is_finite() {
                    let level = -20.0 * g.log10();
                    mag.draw_series(LineSeries::new([(wp, level), (wp, 0.0)], thin))
                        .map_err(|e| err(e.to_string()))?;
                    mag.draw_series([Circle::new((wp, level), 4, l.color.filled())])
                        .map_err(|e| err(e.to_string()))?;
                    mag.draw_series([Text::new(
                        format!("GM {:+.1} dB", 20.0 * g.log10()),
                        (wp, level),
                        ("sans-serif", 13).into_font().color(&l.color),
                    )])
                    .map_err(|e| err(e.to_string()))?;
                }
            }
        }
        mag.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(grey)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(svg)
}

/// Draws the Bode diagram of `loops` to `path` (written atomically).
///
/// # Errors
/// As [`render_bode`] and [`write_text`].
pub fn write_bode(path: &Path, title: &str, loops: &[BodeLoop]) -> Result<()> {
    write_text(path, &render_bode(title, loops)?)
}
