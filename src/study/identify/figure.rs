//! The figures of `twip identify --plot`: the measured readings against their predictions,
//! and the one-step residuals' whiteness.

use crate::io::figure::{Figure, Panel, Series};
use crate::study::identify::Identified;

impl Identified {
    /// The measured and predicted readings, one panel per reading.
    #[must_use]
    pub fn figure(&self) -> Figure {
        let panels = self
            .labels
            .iter()
            .enumerate()
            .map(|(i, (label, unit))| Panel {
                ylabel: format!("{label} [{unit}]"),
                series: vec![
                    Series {
                        label: "measured".into(),
                        color: plotters::style::RGBColor(0, 0, 0),
                        points: self
                            .shown_t
                            .iter()
                            .zip(&self.measured)
                            .map(|(t, y)| (*t, y[i]))
                            .collect(),
                        fell: false,
                        dash: None,
                    },
                    Series {
                        label: format!(
                            "predicted {:.2} s ahead (fit {:.1} %)",
                            self.horizon,
                            self.fit.get(i).map_or(f64::NAN, |f| f.1)
                        ),
                        color: plotters::style::RGBColor(0, 114, 178),
                        points: self
                            .shown_t
                            .iter()
                            .zip(&self.predicted)
                            .map(|(t, y)| (*t, y[i]))
                            .collect(),
                        fell: false,
                        dash: Some((6, 3)),
                    },
                ],
            })
            .collect();
        let t0 = self.shown_t.first().copied().unwrap_or(0.0);
        let t1 = self.shown_t.last().copied().unwrap_or(1.0).max(t0 + 1e-9);
        Figure {
            title: format!("twip identify: {}", self.fit_log.display()),
            t_range: (t0, t1),
            panels,
            zoom: Some((t0, (t0 + 2.0).min(t1))),
        }
    }

    /// The validation's one-step residuals' autocorrelation per reading, against the band a
    /// white sequence stays in (±1.96/√N); the x axis is the lag in rows.
    #[must_use]
    pub fn whiteness_figure(&self) -> Figure {
        let lags = self
            .validation
            .readings
            .iter()
            .map(|r| r.whiteness.acf.len())
            .max()
            .unwrap_or(1);
        let panels = self
            .validation
            .readings
            .iter()
            .map(|r| {
                let w = &r.whiteness;
                let band = |sign: f64, label: &str| Series {
                    label: label.into(),
                    color: plotters::style::RGBColor(213, 94, 0),
                    points: vec![(0.0, sign * w.band), (lags as f64, sign * w.band)],
                    fell: false,
                    dash: Some((4, 3)),
                };
                Panel {
                    ylabel: format!("{}: ρ(lag)", r.name),
                    series: vec![
                        Series {
                            label: format!(
                                "residual autocorrelation (Ljung–Box Q {:.1} vs {:.1}: {})",
                                w.q,
                                w.critical,
                                if w.white { "white" } else { "not white" }
                            ),
                            color: plotters::style::RGBColor(0, 114, 178),
                            points: w
                                .acf
                                .iter()
                                .enumerate()
                                .map(|(k, v)| ((k + 1) as f64, *v))
                                .collect(),
                            fell: false,
                            dash: None,
                        },
                        band(1.0, "±1.96/√N"),
                        band(-1.0, ""),
                    ],
                }
            })
            .collect();
        Figure {
            title: "twip identify: one-step residuals' whiteness (x: lag in rows)".into(),
            t_range: (0.0, lags as f64),
            panels,
            zoom: None,
        }
    }
}
