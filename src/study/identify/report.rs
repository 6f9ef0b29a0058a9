//! What `twip identify` found, as a table, as JSON, as the robot's scenario file and as a figure.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::plant::params::{PARAM_NAMES, Params};
use crate::sim::sampled::Hardware;
use crate::study::identify::FreeKey;
use crate::study::identify::validation::{Validation, validation_json, validation_table};
use crate::study::scenario::Scenario;
use crate::study::scenario::written::{comment_path, scenario_text};
use crate::study::stop::Stop;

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
    /// How much the logs excite the key: the prior's σ over the σ the logs alone give (above
    /// 10 the logs decide it; near 0 they do not see it). NaN for the delay.
    pub excitation: f64,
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
    /// Why the fit stopped: [`Stop::Converged`], or [`Stop::Budget`] when `max_evaluations`
    /// ran out first (the values are then the best so far, and not an optimum).
    pub stop: Stop,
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
    /// What the fit cannot vouch for (rows between ticks, …).
    pub warnings: Vec<String>,
}

/// The name of a key inside a combination (`j_v`, `bias[1]`).
pub(crate) fn short_name(k: FreeKey) -> String {
    match k {
        FreeKey::Plant(i) => PARAM_NAMES[i].to_string(),
        FreeKey::Bias(i) => format!("bias[{i}]"),
        FreeKey::RateBias => "pitch_rate_bias".into(),
        FreeKey::PitchLag => "pitch_lag".into(),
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
        excitation: f64::NAN,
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
            if e.excitation.is_finite() {
                v["excitation"] = json!(e.excitation);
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
            "stop": self.stop.name(),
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
            "warnings": self.warnings,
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
        let excited: Vec<String> = self
            .estimates
            .iter()
            .filter(|e| e.excitation.is_finite())
            .map(|e| format!("{} {:.0}", e.key, e.excitation))
            .collect();
        if !excited.is_empty() {
            let _ = writeln!(
                s,
                "excitation (prior σ / the logs' σ; above 10 the logs decide the key): {}",
                excited.join(", ")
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
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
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
                FreeKey::RateBias | FreeKey::PitchLag => {}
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
}
