//! How well a robot predicts logs: per reading, the k-step-ahead prediction at several
//! horizons (NRMSE and MATLAB's fit percentage), and the whiteness of the one-step residuals
//! (docs/identify.md, "Validation").
//!
//! - A window starts at a row's filtered state x̂(k|k) and runs the model through the logged
//!   commands, uncorrected, for the horizon's rows; its reading there is compared with the
//!   log's. Windows start at every row past the filter's settling, or at every n-th where a
//!   log has more than [`MAX_WINDOWS`].
//! - NRMSE = RMS(y − ŷ) / RMS(y − mean y) over the windows' ends, pooled over the logs; the fit
//!   is 100·(1 − NRMSE) %.
//! - Whiteness: the one-step innovations of each reading over their predicted σ, their
//!   autocorrelation ρ_k at lags 1..L (L = 20, fewer for short logs), and Ljung–Box's
//!   Q = N(N + 2)·Σ ρ_k²/(N − k) against χ²_L's 95 % point. White residuals mean the model
//!   and its noise explain the reading to the log's resolution; coloured ones, that something
//!   (a lag, a friction, a filter in the firmware) is left.
//! - A reading whose prediction at the shortest horizon has an NRMSE above
//!   [`UNEXPLAINED_NRMSE`] is named as one the model does not explain.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::study::scenario::written::comment_path;

use super::log::{Log, Timing};
use super::predictor::{Model, Noise, filter, predict_ahead};
use crate::error::Result;

/// The most windows a horizon's prediction takes per log.
pub const MAX_WINDOWS: usize = 1000;
/// The most lags of the whiteness test.
pub const MAX_LAGS: usize = 20;
/// A reading predicted at the shortest horizon with an NRMSE above this is one the model does
/// not explain.
pub const UNEXPLAINED_NRMSE: f64 = 0.5;
/// The default horizons \[s\].
pub const HORIZONS: [f64; 4] = [0.15, 0.3, 0.6, 1.0];

/// One reading's prediction at one horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// The horizon asked \[s\].
    pub horizon: f64,
    /// The horizon in rows, times the log's row period \[s\] (the first log's).
    pub actual: f64,
    /// RMS error over the signal's RMS about its mean.
    pub nrmse: f64,
    /// 100·(1 − NRMSE) %.
    pub fit: f64,
    /// The windows compared.
    pub windows: usize,
}

/// The whiteness test of one reading's one-step residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct Whiteness {
    /// The autocorrelation at lags 1..=L.
    pub acf: Vec<f64>,
    /// ±1.96/√N: the band of a white sequence's autocorrelation.
    pub band: f64,
    /// Ljung–Box's Q.
    pub q: f64,
    /// χ²_L's 95 % point.
    pub critical: f64,
    /// Q below it.
    pub white: bool,
    /// The residuals tested.
    pub n: usize,
}

/// One reading's validation.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingCheck {
    /// The quantity's name (`pitch`, `wheel_speed_l`).
    pub name: String,
    /// The column as the log names it.
    pub label: String,
    /// The unit of its values.
    pub unit: &'static str,
    /// Its prediction at each horizon.
    pub scores: Vec<Score>,
    /// The whiteness of its one-step residuals.
    pub whiteness: Whiteness,
    /// Whether the model explains it ([`UNEXPLAINED_NRMSE`]).
    pub explained: bool,
}

/// A robot's validation on some logs.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    /// The logs.
    pub logs: Vec<PathBuf>,
    /// Whether they are logs the fit saw.
    pub in_sample: bool,
    /// Per reading.
    pub readings: Vec<ReadingCheck>,
}

/// χ²_L's 95 % point by Wilson and Hilferty's cube (within 0.2 % for L ≥ 3).
fn chi2_95(l: usize) -> f64 {
    let l = l as f64;
    let a = 2.0 / (9.0 * l);
    l * (1.0 - a + 1.644_853_626_951_472 * a.sqrt()).powi(3)
}

/// The whiteness test of `e` (see the module docs).
#[must_use]
pub fn whiteness(e: &[f64]) -> Whiteness {
    let n = e.len();
    let lags = MAX_LAGS.min(n / 5).max(1);
    let mean = e.iter().sum::<f64>() / n.max(1) as f64;
    let c0: f64 = e.iter().map(|v| (v - mean).powi(2)).sum();
    let acf: Vec<f64> = (1..=lags)
        .map(|k| {
            if c0 <= 0.0 || k >= n {
                return 0.0;
            }
            e.windows(k + 1)
                .map(|w| (w[0] - mean) * (w[k] - mean))
                .sum::<f64>()
                / c0
        })
        .collect();
    let nf = n as f64;
    let q = nf
        * (nf + 2.0)
        * acf
            .iter()
            .enumerate()
            .map(|(i, r)| r * r / (nf - (i + 1) as f64).max(1.0))
            .sum::<f64>();
    let critical = chi2_95(lags);
    Whiteness {
        acf,
        band: 1.96 / nf.max(1.0).sqrt(),
        q,
        critical,
        white: q <= critical,
        n,
    }
}

/// RMS(y − ŷ) / RMS(y − mean y) over the (y, ŷ) pairs: the NRMSE (NaN for a constant y).
pub(crate) fn nrmse<I: Iterator<Item = (f64, f64)> + Clone>(pairs: I) -> f64 {
    let n = pairs.clone().count().max(1) as f64;
    let mean = pairs.clone().map(|(y, _)| y).sum::<f64>() / n;
    let (mut err, mut spread) = (0.0, 0.0);
    for (y, p) in pairs {
        err += (y - p).powi(2);
        spread += (y - mean).powi(2);
    }
    if spread > 0.0 {
        (err / spread).sqrt()
    } else {
        f64::NAN
    }
}

/// MATLAB's `compare` fit in percent, 100·(1 − NRMSE), per reading (each row of `measured`
/// and `predicted` holds one value per reading).
pub(crate) fn fit_percent(measured: &[Vec<f64>], predicted: &[Vec<f64>]) -> Vec<f64> {
    let m = measured.first().map_or(0, Vec::len);
    (0..m)
        .map(|i| {
            let pairs = measured.iter().zip(predicted).map(|(y, p)| (y[i], p[i]));
            100.0 * (1.0 - nrmse(pairs))
        })
        .collect()
}

/// The validation of `model` on `runs` (see the module docs).
///
/// # Errors
/// As the filter (a model that diverges on a log).
pub(super) fn validate(
    model: &Model,
    noise: &Noise,
    runs: &[(&Log, Timing)],
    burn: usize,
    horizons: &[f64],
    in_sample: bool,
) -> Result<Validation> {
    let first = runs[0].0;
    let m = first.channels.len();
    let mut normalised: Vec<Vec<f64>> = vec![Vec::new(); m];
    // Per horizon and reading: the (measured, predicted) pairs of every log.
    let mut pairs: Vec<Vec<Vec<(f64, f64)>>> = vec![vec![Vec::new(); m]; horizons.len()];
    for (log, timing) in runs {
        let run = (*log, timing);
        let f = filter(model, noise, run, burn, true)?;
        for (i, v) in f.normalised.iter().enumerate() {
            normalised[i % m].push(*v);
        }
        let stride = log.len().div_ceil(MAX_WINDOWS).max(1);
        for (hi, &h) in horizons.iter().enumerate() {
            let ahead = ((h / log.row_period()).round() as usize).max(1);
            let predicted = predict_ahead(model, run, &f, burn, ahead, stride);
            for (k, y) in &predicted {
                for j in 0..m {
                    pairs[hi][j].push((log.channels[j].values[*k], y[j]));
                }
            }
        }
    }
    let period = first.row_period();
    let readings = first
        .channels
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let scores: Vec<Score> = horizons
                .iter()
                .enumerate()
                .map(|(hi, &h)| {
                    let nrmse = nrmse(pairs[hi][j].iter().copied());
                    Score {
                        horizon: h,
                        actual: ((h / period).round()).max(1.0) * period,
                        nrmse,
                        fit: 100.0 * (1.0 - nrmse),
                        windows: pairs[hi][j].len(),
                    }
                })
                .collect();
            let explained = scores
                .first()
                .is_none_or(|s| s.nrmse.is_nan() || s.nrmse <= UNEXPLAINED_NRMSE);
            ReadingCheck {
                name: c.quantity.name(),
                label: c.label.clone(),
                unit: c.quantity.unit(),
                scores,
                whiteness: whiteness(&normalised[j]),
                explained,
            }
        })
        .collect();
    Ok(Validation {
        logs: runs.iter().map(|(l, _)| l.origin.clone()).collect(),
        in_sample,
        readings,
    })
}

/// A validation as JSON: `{"pitch": {"0.3": {"nrmse": …, "fit": …}, "whiteness": {…}}}`.
pub(crate) fn validation_json(v: &Validation) -> Value {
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
pub(crate) fn validation_table(v: &Validation, prior: Option<&Validation>) -> String {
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
             accelerometer), a lag or a sensor the model lacks — leave it out of `columns` \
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_noise_passes_and_a_random_walk_fails() {
        // A fixed pseudo-random sequence (xorshift), uniform, then its running sum.
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let noise: Vec<f64> = (0..5000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let white = whiteness(&noise);
        assert!(white.white, "Q = {} vs {}", white.q, white.critical);
        let walk: Vec<f64> = noise
            .iter()
            .scan(0.0, |a, v| {
                *a += v;
                Some(*a)
            })
            .collect();
        let coloured = whiteness(&walk);
        assert!(
            !coloured.white && coloured.acf[0] > 0.9,
            "{:?}",
            coloured.acf[0]
        );
        // χ²'s 95 % points: 31.410 for 20 degrees, 18.307 for 10 (tables).
        assert!((chi2_95(20) - 31.410).abs() < 0.05 && (chi2_95(10) - 18.307).abs() < 0.05);
    }
}
