//! What `twip identify` found, as a table, as JSON, as the robot's scenario file and as a figure.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::io::figure::{Figure, Panel, Series};
use crate::plant::params::{PARAM_NAMES, Params};
use crate::sim::sampled::Hardware;
use crate::study::identify::FreeKey;
use crate::study::identify::validation::Validation;
use crate::study::scenario::Scenario;
use crate::study::scenario::written::{comment_path, scenario_text};

/// A combination of free parameters that the log determines, where one alone is not.
#[derive(Debug, Clone, PartialEq)]
pub struct Combination {
    /// (name, coefficient) of each term, the leading coefficient 1.
    pub terms: Vec<(String, f64)>,
    /// Its value.
    pub value: f64,
    /// Its 95 % interval's low end.
    pub low: f64,
    /// Its 95 % interval's high end.
    pub high: f64,
}

impl Combination {
    /// The combination as text: `i3 + 2.00·j_v`.
    #[must_use]
    pub fn text(&self) -> String {
        let mut s = String::new();
        for (i, (name, c)) in self.terms.iter().enumerate() {
            let sign = if *c < 0.0 { " − " } else { " + " };
            match (i, (c.abs() - 1.0).abs() < 5e-3) {
                (0, true) if *c > 0.0 => s.push_str(name),
                (0, _) => write!(s, "{c:.3}·{name}").unwrap_or(()),
                (_, true) => write!(s, "{sign}{name}").unwrap_or(()),
                (_, false) => write!(s, "{sign}{:.3}·{name}", c.abs()).unwrap_or(()),
            }
        }
        s
    }
}

/// One fitted key.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The canonical key (`plant.l`, `sensor.bias[1]`, `sampling.delay`).
    pub key: String,
    /// The base scenario's value (the initial guess).
    pub initial: f64,
    /// The fitted value.
    pub value: f64,
    /// The 95 % interval's low end.
    pub low: f64,
    /// The 95 % interval's high end.
    pub high: f64,
    /// Whether the log determines the key (module docs of [`crate::study::identify`]).
    pub identifiable: bool,
    /// For a key the log does not determine, the combination it does, if any.
    pub combination: Option<Combination>,
    /// `Some("low")` or `Some("high")` when the fit ends on a bound of `--bounds`.
    pub at_bound: Option<&'static str>,
}

/// A reading's noise, as the filter assumed it.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSource {
    /// The reading's name.
    pub name: String,
    /// Its variance, in the model's unit squared.
    pub variance: f64,
    /// `[sensor]`, `--noise` or `estimated` (from the logs, refined from the fit's residuals).
    pub source: &'static str,
}

/// The result of `twip identify`.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The fitted keys, in the order given (the delay last).
    pub estimates: Vec<Estimate>,
    /// The fit in percent per reading, by its column's name (MATLAB's `compare`, NRMSE), of
    /// the predictions [`Identified::horizon`] ahead.
    pub fit: Vec<(String, f64)>,
    /// How far ahead the fit's predictions are made \[s\].
    pub horizon: f64,
    /// The log the fit is reported on (the validation log when one was given).
    pub fit_log: PathBuf,
    /// The first fitting log.
    pub log: PathBuf,
    /// Every fitting log, with what its reading found ([`crate::study::identify::Log::describe`]).
    pub logs: Vec<(PathBuf, String)>,
    /// The first log's rows.
    pub ticks: usize,
    /// The mean square of the whitened innovations (1 when the noise is as the sensors say).
    pub residual_variance: f64,
    /// Filter passes made.
    pub passes: usize,
    /// The identified plant's parameters.
    pub params: Params,
    /// The identified hardware (biases and delay fitted).
    pub hardware: Hardware,
    /// A gyro's bias on the pitch rate \[rad/s\].
    pub rate_bias: f64,
    /// Each reading's noise and its source.
    pub noise: Vec<NoiseSource>,
    /// The keys freed, in the order given.
    pub free: Vec<FreeKey>,
    /// The times of the reported predictions \[s\].
    pub shown_t: Vec<f64>,
    /// Each reading's column name and unit.
    pub labels: Vec<(String, &'static str)>,
    /// The readings there, one value per reading in each row.
    pub measured: Vec<Vec<f64>>,
    /// Their predictions.
    pub predicted: Vec<Vec<f64>>,
    /// The fitted robot's validation.
    pub validation: Validation,
    /// The scenario's robot as given, validated the same way (`None` where its filter
    /// diverges on the logs).
    pub validation_prior: Option<Validation>,
}

/// The name of a key inside a combination (`j_v`, `bias[1]`).
pub(crate) fn short_name(k: FreeKey) -> String {
    match k {
        FreeKey::Plant(i) => PARAM_NAMES[i].to_string(),
        FreeKey::Bias(i) => format!("bias[{i}]"),
        FreeKey::RateBias => "pitch_rate_bias".into(),
        FreeKey::Actuator(i) => crate::plant::actuator::ACTUATOR_KEYS[i].to_string(),
        FreeKey::Delay => "delay".into(),
    }
}

/// The delay's estimate from the scan of (delay in steps, the log's residual sum of squares):
/// its interval the delays within the 95 % band of the profile likelihood
/// (Δ cost / σ̂² < 3.84).
pub(crate) fn delay_estimate(
    scan: &[(usize, f64)],
    best: usize,
    dt: f64,
    initial: usize,
    sigma2: f64,
) -> Estimate {
    let least = scan.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let within: Vec<usize> = scan
        .iter()
        .filter(|s| (s.1 - least) / sigma2 < 3.841_458_820_694_124)
        .map(|s| s.0)
        .collect();
    let low = within.iter().copied().min().unwrap_or(best);
    let high = within.iter().copied().max().unwrap_or(best);
    Estimate {
        key: FreeKey::Delay.canonical(),
        initial: initial as f64 * dt,
        value: best as f64 * dt,
        low: low as f64 * dt,
        high: high as f64 * dt,
        identifiable: low == high,
        combination: None,
        at_bound: None,
    }
}

/// `v` to six significant digits (the written scenario's numbers: far below any interval).
fn six(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let digits = 5 - v.abs().log10().floor() as i32;
    let f = 10f64.powi(digits);
    let r = (v * f).round() / f;
    // Rounding at the 6th digit can leave a long binary tail: reparse the shortest text.
    format!("{r:.*}", digits.max(0) as usize)
        .parse()
        .unwrap_or(r)
}

impl Identified {
    /// The estimate of `key` (canonical), if it was fitted.
    #[must_use]
    pub fn estimate(&self, key: &str) -> Option<&Estimate> {
        self.estimates.iter().find(|e| e.key == key)
    }

    /// The report as `--json` prints it.
    #[must_use]
    pub fn to_json(&self) -> Value {
        let mut parameters = serde_json::Map::new();
        for e in &self.estimates {
            let mut v = json!({
                "value": e.value,
                "low": e.low,
                "high": e.high,
                "identifiable": e.identifiable,
                "initial": e.initial,
            });
            if let Some(b) = e.at_bound {
                v["at_bound"] = json!(b);
            }
            if let Some(c) = &e.combination {
                v["determined"] = json!({
                    "combination": c.text(),
                    "terms": c.terms.iter().map(|(n, k)| json!([n, k])).collect::<Vec<_>>(),
                    "value": c.value,
                    "low": c.low,
                    "high": c.high,
                });
            }
            parameters.insert(e.key.clone(), v);
        }
        json!({
            "parameters": parameters,
            "fit": self.fit.iter().map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "fit_horizon": self.horizon,
            "fit_log": self.fit_log.display().to_string(),
            "log": self.log.display().to_string(),
            "ticks": self.ticks,
            "residual_variance": self.residual_variance,
            "filter_passes": self.passes,
            "logs": self.logs.iter().map(|(p, d)| json!({"log": p.display().to_string(), "read": d})).collect::<Vec<_>>(),
            "noise": self.noise.iter().map(|n| (n.name.clone(), json!({"sigma": n.variance.sqrt(), "source": n.source}))).collect::<serde_json::Map<_, _>>(),
            "validation": validation_json(&self.validation),
            "validation_prior": self.validation_prior.as_ref().map(validation_json),
            "validation_logs": self.validation.logs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "validation_in_sample": self.validation.in_sample,
            "unexplained": self.validation.readings.iter().filter(|r| !r.explained).map(|r| r.name.clone()).collect::<Vec<_>>(),
        })
    }

    /// The table the CLI prints.
    #[must_use]
    pub fn table(&self) -> String {
        // The key column fits the longest key (`actuator.viscous_friction`), 16 at least.
        let w = self
            .estimates
            .iter()
            .map(|e| e.key.len())
            .fold(16, usize::max);
        let mut s = format!(
            "{:<w$} {:>12} {:>12} {:>12} {:>12}  identifiable\n",
            "key", "initial", "fitted", "95% low", "95% high"
        );
        for e in &self.estimates {
            let _ = writeln!(
                s,
                "{:<w$} {:>12.6} {:>12.6} {:>12.6} {:>12.6}  {}",
                e.key,
                e.initial,
                e.value,
                e.low,
                e.high,
                if e.identifiable { "yes" } else { "no" }
            );
            if !e.identifiable {
                let _ = match &e.combination {
                    Some(c) => writeln!(
                        s,
                        "    the log determines {} = {:.6} (95%: {:.6} … {:.6}), not {} alone",
                        c.text(),
                        c.value,
                        c.low,
                        c.high,
                        e.key
                    ),
                    None => writeln!(s, "    the log does not determine {}", e.key),
                };
            }
        }
        let _ = writeln!(
            s,
            "fit {:.3} s ahead on {}: {} (residual variance {:.3})",
            self.horizon,
            comment_path(&self.fit_log),
            self.fit_text(),
            self.residual_variance
        );
        s
    }

    /// `y1 99.1 %, y2 97.0 %, …`: the fit per reading.
    fn fit_text(&self) -> String {
        self.fit
            .iter()
            .map(|(n, v)| format!("{n} {v:.1} %"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The report beyond the fit: how each log was read, each reading's noise, the
    /// validation against the scenario as given, and what the model does not explain.
    #[must_use]
    pub fn details(&self) -> String {
        let mut s = String::new();
        for (p, d) in &self.logs {
            let _ = writeln!(s, "log {}: {d}", comment_path(p));
        }
        for n in &self.noise {
            let _ = writeln!(
                s,
                "noise {}: σ = {:.4e} ({})",
                n.name,
                n.variance.sqrt(),
                n.source
            );
        }
        for e in self.estimates.iter().filter(|e| e.at_bound.is_some()) {
            let _ = writeln!(
                s,
                "{} ended on its {} bound ({:.6}): the log wants it beyond; widen the bound or \
                 doubt the model",
                e.key,
                e.at_bound.unwrap_or(""),
                e.value
            );
        }
        s.push_str(&validation_table(
            &self.validation,
            self.validation_prior.as_ref(),
        ));
        s
    }

    /// The base scenario with the fitted values, a comment block first.
    ///
    /// # Errors
    /// [`Error::Scenario`] when the base's TOML cannot be re-read or written.
    pub fn robot_toml(&self, base: &Scenario) -> Result<String> {
        let bad = |message: String| Error::Scenario {
            path: base.origin.clone(),
            message,
        };
        let mut table: toml::Table = base
            .source
            .parse()
            .map_err(|e| bad(format!("the scenario's TOML cannot be re-read: {e}")))?;
        let section = |table: &mut toml::Table, name: &str| -> Result<toml::Table> {
            match table.remove(name) {
                None => Ok(toml::Table::new()),
                Some(toml::Value::Table(t)) => Ok(t),
                Some(_) => Err(bad(format!("`{name}` is not a table"))),
            }
        };
        let mut plant = section(&mut table, "plant")?;
        let mut sensor = section(&mut table, "sensor")?;
        let mut sampling = section(&mut table, "sampling")?;
        let mut actuator = section(&mut table, "actuator")?;
        let fitted = self.params.to_array();
        for key in &self.free {
            match *key {
                FreeKey::Plant(i) => {
                    plant.insert(PARAM_NAMES[i].into(), toml::Value::Float(six(fitted[i])));
                }
                FreeKey::Actuator(i) => {
                    let name = crate::plant::actuator::ACTUATOR_KEYS[i];
                    if let Some(v) = self.hardware.actuator.value_of(name) {
                        actuator.insert(name.into(), toml::Value::Float(six(v)));
                    }
                }
                FreeKey::Bias(_) => {
                    let bias = self
                        .hardware
                        .sensor
                        .bias
                        .map(|b| toml::Value::Float(six(b)));
                    sensor.insert("bias".into(), toml::Value::Array(bias.to_vec()));
                }
                // The scenario's sensor model has no gyro: the bias is in the comment block.
                FreeKey::RateBias => {}
                FreeKey::Delay => {
                    sampling.insert(
                        "delay".into(),
                        toml::Value::Float(self.hardware.sampling.delay),
                    );
                }
            }
        }
        for (name, t) in [
            ("plant", plant),
            ("actuator", actuator),
            ("sensor", sensor),
            ("sampling", sampling),
        ] {
            if !t.is_empty() {
                table.insert(name.into(), toml::Value::Table(t));
            }
        }
        let mut head = format!(
            "# Identified by `twip identify` (twip {}) from the log {} ({} ticks)\n\
             # on the robot of {}; free: {}.\n\
             # fit {:.3} s ahead on {}: {}.\n\
             # key: fitted (95 % interval), initial\n",
            env!("CARGO_PKG_VERSION"),
            comment_path(&self.log),
            self.ticks,
            comment_path(&base.origin),
            self.free
                .iter()
                .map(|k| k.canonical())
                .collect::<Vec<_>>()
                .join(", "),
            self.horizon,
            comment_path(&self.fit_log),
            self.fit_text(),
        );
        for e in &self.estimates {
            let _ = write!(
                head,
                "#   {}: {:.6} ({:.6} … {:.6}), initial {:.6}",
                e.key, e.value, e.low, e.high, e.initial
            );
            if !e.identifiable {
                let _ = match &e.combination {
                    Some(c) => write!(
                        head,
                        " — NOT identifiable from this log; it determines {} = {:.6}",
                        c.text(),
                        c.value
                    ),
                    None => write!(
                        head,
                        " — NOT identifiable from this log (kept near the initial)"
                    ),
                };
            }
            head.push('\n');
        }
        head.push('\n');
        scenario_text(&head, &table, &base.origin)
    }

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

/// A validation as JSON: `{"pitch": {"0.3": {"nrmse": …, "fit": …}, "whiteness": {…}}}`.
fn validation_json(v: &Validation) -> Value {
    let mut out = serde_json::Map::new();
    for r in &v.readings {
        let mut one = serde_json::Map::new();
        for s in &r.scores {
            one.insert(
                format!("{}", s.horizon),
                json!({"nrmse": s.nrmse, "fit": s.fit, "horizon": s.actual, "windows": s.windows}),
            );
        }
        let w = &r.whiteness;
        one.insert(
            "whiteness".into(),
            json!({"white": w.white, "q": w.q, "critical": w.critical, "lags": w.acf.len(),
                   "band": w.band, "acf": w.acf, "n": w.n}),
        );
        one.insert("explained".into(), json!(r.explained));
        out.insert(r.name.clone(), Value::Object(one));
    }
    Value::Object(out)
}

/// The validation as the CLI prints it: NRMSE per reading and horizon, fitted against the
/// scenario as given, the whiteness verdict, and the readings the model does not explain.
fn validation_table(v: &Validation, prior: Option<&Validation>) -> String {
    let mut s = format!(
        "validation on {} ({}): NRMSE of the prediction ahead, fitted (as given)\n",
        v.logs
            .iter()
            .map(|p| comment_path(p))
            .collect::<Vec<_>>()
            .join(", "),
        if v.in_sample {
            "the fitting logs: in sample"
        } else {
            "logs the fit never saw"
        }
    );
    let horizons: Vec<String> = v
        .readings
        .first()
        .map(|r| {
            r.scores
                .iter()
                .map(|s| format!("{} s", s.horizon))
                .collect()
        })
        .unwrap_or_default();
    let _ = write!(s, "{:<16}", "reading");
    for h in &horizons {
        let _ = write!(s, " {h:>18}");
    }
    s.push_str("  one-step residuals\n");
    for (j, r) in v.readings.iter().enumerate() {
        let _ = write!(s, "{:<16}", r.name);
        for (hi, sc) in r.scores.iter().enumerate() {
            let before = prior
                .and_then(|p| p.readings.get(j))
                .and_then(|p| p.scores.get(hi))
                .map_or("—".to_string(), |p| format!("{:.3}", p.nrmse));
            let _ = write!(s, " {:>18}", format!("{:.3} ({before})", sc.nrmse));
        }
        let w = &r.whiteness;
        let _ = writeln!(
            s,
            "  {} (Q {:.0}, 95 % {:.0})",
            if w.white { "white" } else { "not white" },
            w.q,
            w.critical
        );
    }
    for r in v.readings.iter().filter(|r| !r.explained) {
        let _ = writeln!(
            s,
            "the model does not explain {} ({}): its prediction {} s ahead errs by {:.2} of the \
             signal's spread; a filter in the firmware (a tilt estimate leaning on the \
             accelerometer), a lag or a sensor the model lacks — leave it out of --columns \
             rather than let it bend the physical parameters",
            r.name,
            r.label,
            r.scores.first().map_or(f64::NAN, |s| s.horizon),
            r.scores.first().map_or(f64::NAN, |s| s.nrmse)
        );
    }
    if prior.is_none() {
        s.push_str("the scenario as given diverges on these logs: no validation before the fit\n");
    }
    s
}
