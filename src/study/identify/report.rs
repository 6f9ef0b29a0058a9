//! What `twip identify` found, as a table, as JSON, as the robot's scenario file and as a figure.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::io::figure::{Figure, Panel, Series};
use crate::plant::params::{PARAM_NAMES, Params};
use crate::sim::sampled::Hardware;
use crate::study::identify::FreeKey;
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
}

/// The result of `twip identify`.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The fitted keys, in the order given (the delay last).
    pub estimates: Vec<Estimate>,
    /// The fit in percent per output (MATLAB's `compare`, NRMSE) of the predictions
    /// [`Identified::horizon`] ahead.
    pub fit: [f64; 3],
    /// How far ahead the fit's predictions are made \[s\].
    pub horizon: f64,
    /// The log the fit is reported on (the validation log when one was given).
    pub fit_log: PathBuf,
    /// The fitting log.
    pub log: PathBuf,
    /// Its ticks.
    pub ticks: usize,
    /// The mean square of the whitened innovations (1 when the noise is as the sensors say).
    pub residual_variance: f64,
    /// Filter passes made.
    pub passes: usize,
    /// The identified plant's parameters.
    pub params: Params,
    /// The identified hardware (biases and delay fitted).
    pub hardware: Hardware,
    /// The keys freed, in the order given.
    pub free: Vec<FreeKey>,
    /// The times of the reported predictions \[s\].
    pub shown_t: Vec<f64>,
    /// The readings there.
    pub measured: Vec<[f64; 3]>,
    /// Their predictions.
    pub predicted: Vec<[f64; 3]>,
}

/// The name of a key inside a combination (`j_v`, `bias[1]`).
pub(crate) fn short_name(k: FreeKey) -> String {
    match k {
        FreeKey::Plant(i) => PARAM_NAMES[i].to_string(),
        FreeKey::Bias(i) => format!("bias[{i}]"),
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
            "fit": {"y1": self.fit[0], "y2": self.fit[1], "y3": self.fit[2]},
            "fit_horizon": self.horizon,
            "fit_log": self.fit_log.display().to_string(),
            "log": self.log.display().to_string(),
            "ticks": self.ticks,
            "residual_variance": self.residual_variance,
            "filter_passes": self.passes,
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
            "fit {:.3} s ahead on {}: y1 {:.1} %, y2 {:.1} %, y3 {:.1} % (residual variance {:.3})",
            self.horizon,
            comment_path(&self.fit_log),
            self.fit[0],
            self.fit[1],
            self.fit[2],
            self.residual_variance
        );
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
             # fit {:.3} s ahead on {}: y1 {:.1} %, y2 {:.1} %, y3 {:.1} %.\n\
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
            self.fit[0],
            self.fit[1],
            self.fit[2],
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

    /// The measured and predicted readings, one panel per output.
    #[must_use]
    pub fn figure(&self) -> Figure {
        const UNITS: [&str; 3] = ["y1: position [m]", "y2: pitch [rad]", "y3: yaw [rad]"];
        let panels = (0..3)
            .map(|i| Panel {
                ylabel: UNITS[i].into(),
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
                            self.horizon, self.fit[i]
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
}
