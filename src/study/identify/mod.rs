//! `twip identify`: the robot's own parameters, fitted to its log (docs/reproduction.md §15).
//!
//! A log ([`Log`]) holds the readings and the commands of every tick. The fit chooses the
//! free keys ([`FreeKey`]: Table 1 parameters, the sensors' biases, the delay) that make the
//! log's readings most predictable by an extended Kalman filter of the robot
//! (`predictor`): a prediction-error method, solved by Levenberg–Marquardt (the
//! `levenberg-marquardt` crate) with the Jacobian by central differences, the filter passes
//! run in parallel. The delay is searched over whole steps of dt.
//!
//! **Parameterisation and prior.** A Table 1 parameter is fitted as θ = θ₀·e^u (it stays
//! positive), θ₀ the base scenario's value, with a weak prior u ~ N(0, 1) (a factor of e); a
//! bias as b = b₀ + u·0.01 with a prior σ of 0.05 (m or rad). The prior decides nothing the
//! log can see (the log's information on a parameter it determines is thousands of times the
//! prior's); where the log sees nothing, it keeps the value at the base's.
//!
//! **Uncertainty.** The covariance of u is (JᵀJ/σ̂² + prior)⁻¹, J the Jacobian of the whitened
//! innovations at the optimum and σ̂² their mean square (the residual's variance, which
//! widens the intervals when the model does not fit the noise it was told of). The 95 %
//! interval is u ± 1.96·σ_u mapped to the parameter. A parameter is **identifiable** when the
//! log shrinks its prior σ at least tenfold ([`IDENTIFIABLE_SHRINK`]); otherwise it is
//! reported `identifiable: false` with the combination of the free parameters that the log
//! does determine (from the Fisher information restricted to the parameters that trade off
//! with it), e.g. `i3 + 2·j_v` for the yaw inertia of a balancing log.

mod combinations;
mod figure;
mod fit;
mod inputs;
mod keys;
pub mod log;
pub(crate) mod predictor;
pub mod reading;
mod report;
mod uncertainty;
pub mod validation;

use combinations::name_combinations;
use fit::{Context, data_cost, fit_at};
use inputs::{check_lengths, names, noise_of};
use std::borrow::Cow;
use std::sync::atomic::{AtomicUsize, Ordering};
use uncertainty::{estimates_of, uncertainty};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::sim::sampled::MAX_DELAY_PERIODS;
use crate::study::scenario::Scenario;
use crate::study::stop::Stop;

pub use keys::{Bound, FreeKey};
pub use log::{ColumnMap, LOG_COLUMNS, Log, LogOptions, TICK_TOLERANCE};
pub use report::{Combination, Estimate, Identified, NoiseSource};
pub use validation::{HORIZONS, Validation};

use predictor::{Noise, filter, predict_ahead};

/// A bias is fitted in units of this \[m or rad\].
const BIAS_UNIT: f64 = 0.01;
/// The prior's standard deviation of a Table 1 parameter's u (θ = θ₀·e^u).
const PRIOR_LOG_SIGMA: f64 = 1.0;
/// The prior's standard deviation of a bias \[m or rad\].
const PRIOR_BIAS_SIGMA: f64 = 0.05;
/// A pitch lag is fitted in units of this \[s\], from no lag (τ = 0, its lower bound).
const LAG_UNIT: f64 = 0.01;
/// The prior's standard deviation of a pitch lag \[s\].
const PRIOR_LAG_SIGMA: f64 = 0.05;
/// The longest pitch lag a fit considers \[s\].
const MAX_LAG: f64 = 1.0;
/// A parameter is identifiable when the log shrinks its prior σ by at least this factor.
pub const IDENTIFIABLE_SHRINK: f64 = 0.1;
/// The filter's first ticks, dropped from the fit while it settles, in seconds.
const BURN_IN: f64 = 0.2;
/// The fewest ticks a fit takes per unknown (each free key and the six initial states).
pub const TICKS_PER_UNKNOWN: usize = 100;
/// The farthest the fit moves u from the guess, in prior σ units of a Table 1 parameter (a
/// factor of e⁵ ≈ 150) or in bias units (0.05 m or rad).
const U_MAX: f64 = 5.0;
/// The z-value of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// What `twip identify` is asked.
#[derive(Debug, Clone)]
pub struct IdentifySpec {
    /// The keys to fit.
    pub free: Vec<FreeKey>,
    /// Logs to report the fit on (`--validate`); none: the fitting logs.
    pub validate: Vec<Log>,
    /// How far ahead the reported fit predicts \[s\] (a whole number of periods, at least one).
    pub horizon: f64,
    /// The validation's horizons \[s\] (`--horizons`).
    pub horizons: Vec<f64>,
    /// The standard deviation of the unknown torque the filter allows for on each wheel [N·m].
    pub process_noise: f64,
    /// The most Levenberg–Marquardt evaluations of the residuals.
    pub max_evaluations: usize,
    /// Readings' noise σ by name (`--noise`), in the model's units.
    pub noise: Vec<(String, f64)>,
    /// The free keys' bounds (`--bounds`).
    pub bounds: Vec<Bound>,
    /// The fraction of each log's rows, its last, held out of the fit and validated on
    /// ([`Log::hold_out`]); `None` fits every row. It cannot go with `validate`.
    pub hold_out: Option<f64>,
}

impl IdentifySpec {
    /// The spec for `free`, with the defaults: fit reported on the fitting log 0.2 s ahead,
    /// validated at [`HORIZONS`], an unknown torque of 0.02 N·m per wheel, at most 200
    /// evaluations, no bounds but the search's own.
    #[must_use]
    pub fn new(free: Vec<FreeKey>) -> Self {
        IdentifySpec {
            free,
            validate: Vec::new(),
            horizon: 0.2,
            horizons: HORIZONS.to_vec(),
            process_noise: 0.02,
            max_evaluations: 200,
            noise: Vec::new(),
            bounds: Vec::new(),
            hold_out: None,
        }
    }

    /// Checks every field that can be judged without the scenario and the logs: the
    /// horizons, the process noise, the budget, the readings' noise and the held-out share,
    /// each problem at once.
    ///
    /// # Errors
    /// [`Error::Spec`] naming each bad field (`horizons`, `hold_out`), never a CLI flag.
    pub fn validate(&self) -> Result<()> {
        let mut problems: Vec<(String, String)> = Vec::new();
        let mut bad = |field: &str, why: String| problems.push((field.to_string(), why));
        if !(self.horizon.is_finite() && self.horizon > 0.0) {
            bad(
                "horizon",
                format!("{:?} must be finite and > 0", self.horizon),
            );
        }
        if let Some(h) = self.horizons.iter().find(|h| !(h.is_finite() && **h > 0.0)) {
            bad("horizons", format!("{h:?} must be finite and > 0"));
        }
        if !(self.process_noise.is_finite() && self.process_noise >= 0.0) {
            bad(
                "process_noise",
                format!("{:?} must be finite and >= 0", self.process_noise),
            );
        }
        if self.max_evaluations == 0 {
            bad("max_evaluations", "must be at least 1".into());
        }
        for (name, sigma) in &self.noise {
            if !(sigma.is_finite() && *sigma > 0.0) {
                bad(
                    "noise",
                    format!("{name} = {sigma:?}: a σ must be finite and > 0"),
                );
            }
        }
        match self.hold_out {
            Some(f) if !(f > 0.0 && f < 1.0) => bad(
                "hold_out",
                format!("{f:?} must lie strictly between 0 and 1 (a fraction of the rows)"),
            ),
            Some(_) if !self.validate.is_empty() => bad(
                "hold_out",
                "validates on the logs' tails: it cannot go with validation logs (`validate`)"
                    .into(),
            ),
            _ => {}
        }
        Error::spec_verdict("identify spec", problems)
    }
}

/// Fits the free keys of `spec` to `logs` for the robot of `base` (see the module docs),
/// calling `progress(passes)` as filter passes finish.
///
/// # Errors
/// [`Error::InvalidInput`] for a scenario without `[sampling]`, a bad horizon, noise or bound;
/// [`Error::Log`] for logs too short for the free keys or with other readings than the first;
/// [`Error::Numerical`] when the fit does not converge (with its best fit) or the filter
/// diverges at the base's guesses.
pub fn identify(
    base: &Scenario,
    logs: &[Log],
    spec: &IdentifySpec,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Identified> {
    let hardware = base.hardware.ok_or_else(|| {
        Error::input(
            "scenario",
            format!(
                "{} has no [sampling]: identify needs the robot's period and delay",
                base.origin.display()
            ),
        )
    })?;
    spec.validate()?;
    let (logs, spec) = held_out(logs, spec)?;
    let (logs, spec) = (&*logs, &*spec);
    let Some(first) = logs.first() else {
        return Err(Error::input("log", "no log to fit"));
    };
    let dt = base.sim.dt;
    let (period_steps, base_delay) = hardware.sampling.steps(dt)?;
    let period = period_steps as f64 * dt;
    let ahead_ticks = whole_ticks(spec.horizon, period)?;
    let keys: Vec<FreeKey> = spec
        .free
        .iter()
        .copied()
        .filter(|k| *k != FreeKey::Delay)
        .collect();
    let search_delay = spec.free.contains(&FreeKey::Delay);
    for key in &keys {
        key.check_guess(&hardware.actuator)?;
    }
    for log in logs.iter().chain(&spec.validate) {
        if log.quantities() != first.quantities() {
            return Err(log.error(format!(
                "has the readings {}, the first log {}: every log of a fit maps the same",
                names(log),
                names(first)
            )));
        }
    }
    let row_period = first.row_period().max(period);
    let burn = (BURN_IN / row_period).ceil() as usize;
    check_lengths(logs, burn, spec.free.len(), row_period)?;
    let a = &hardware.actuator;
    let limit = a.command_limit().map(|l| {
        let what = a.command_limit_key().replace('_', " ");
        (l, format!("{what} of {l} {}", a.kind.command_unit()))
    });
    for log in logs.iter().chain(&spec.validate) {
        log.check_informative(limit.clone())?;
    }
    let shown = spec.validate.first().unwrap_or(first);
    let ahead = ((ahead_ticks as f64 * period / shown.row_period()).round() as usize).max(1);
    if burn.max(ahead) + TICKS_PER_UNKNOWN > shown.len() {
        return Err(Error::input(
            "horizon",
            format!(
                "{:?} s ({ahead} rows) with {BURN_IN} s to settle leaves fewer than \
                 {TICKS_PER_UNKNOWN} of the {} rows of {} to report the fit on",
                spec.horizon,
                shown.len(),
                shown.origin.display()
            ),
        ));
    }
    let fitted_logs: Vec<&Log> = logs.iter().collect();
    let trace = first
        .channels
        .iter()
        .all(|c| c.quantity.sensor_index().is_some())
        && first.channels.len() == 3;
    let mut sources = noise_of(&fitted_logs, &hardware.sensor, &spec.noise, trace)?;
    let passes = AtomicUsize::new(0);
    let mut ctx = Context {
        base: *base.plant.at(0.0).params(),
        b4: base.plant.at(0.0).b4_sign(),
        hardware,
        rate_bias: 0.0,
        runs: logs
            .iter()
            .map(|l| (l, l.timing(dt, period_steps)))
            .collect(),
        keys,
        bounds: Vec::new(),
        burn,
        noise: Noise {
            variance: sources.iter().map(|s| s.variance).collect(),
            torque: spec.process_noise,
        },
        passes: &passes,
        progress,
    };
    ctx.bounds = (0..ctx.keys.len())
        .map(|i| {
            // A lag is at least none and at most MAX_LAG; the rest move U_MAX either way.
            let (low, high) = match ctx.keys[i] {
                FreeKey::PitchLag => (0.0, ctx.u_of(i, MAX_LAG)),
                _ => (-U_MAX, U_MAX),
            };
            match spec.bounds.iter().find(|b| b.key == ctx.keys[i]) {
                Some(b) => (ctx.u_of(i, b.low).max(low), ctx.u_of(i, b.high).min(high)),
                None => (low, high),
            }
        })
        .collect();
    if let Some(i) =
        (0..ctx.keys.len()).find(|&i| !(ctx.bounds[i].0 <= 0.0 && 0.0 <= ctx.bounds[i].1))
    {
        return Err(Error::input(
            "bounds",
            format!(
                "{}'s guess {:?} lies outside its bounds",
                ctx.keys[i].canonical(),
                ctx.value(i, 0.0)
            ),
        ));
    }
    let p = ctx.keys.len();
    let mut delay = base_delay;
    let (mut u, mut stop) = fit_at(&ctx, delay, &vec![0.0; p], spec.max_evaluations)?;
    if sources.iter().any(|s| s.source == "estimated") {
        // The estimated noise again, from the fitted robot's one-step residuals, and the fit
        // from there.
        let passes = ctx.pass(&u, delay, true)?;
        let m = sources.len();
        for (j, s) in sources
            .iter_mut()
            .enumerate()
            .filter(|(_, s)| s.source == "estimated")
        {
            let (sum, n) = passes
                .iter()
                .flat_map(|f| f.normalised.iter().skip(j).step_by(m))
                .fold((0.0, 0usize), |(a, n), v| (a + v * v, n + 1));
            s.variance = (s.variance * sum / n.max(1) as f64).max(1e-12);
            ctx.noise.variance[j] = s.variance;
        }
        let again;
        (u, again) = fit_at(&ctx, delay, &u, spec.max_evaluations)?;
        stop = stop.and(again);
    }
    let mut scan = Vec::new();
    if search_delay {
        // Coordinate search: the delay that fits best at u, then u at that delay, until the
        // delay stays.
        for _ in 0..4 {
            scan = (0..=MAX_DELAY_PERIODS * period_steps)
                .into_par_iter()
                .map(|d| {
                    let cost = ctx
                        .residuals(&u, d)
                        .map_or(f64::INFINITY, |r| data_cost(&r, p));
                    (d, cost)
                })
                .collect();
            let best = scan
                .iter()
                .copied()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(delay, |(d, _)| d);
            if best == delay {
                break;
            }
            delay = best;
            let again;
            (u, again) = fit_at(&ctx, delay, &u, spec.max_evaluations)?;
            stop = stop.and(again);
        }
    }
    // The uncertainty at the optimum.
    let (sigma2, cov, fisher) = uncertainty(&ctx, &u, delay)?;
    let mut estimates = estimates_of(&ctx, &u, &cov, &fisher);
    name_combinations(&ctx, &u, &fisher, &cov, &mut estimates);
    // A key the log does not see stays at its guess (its interval the prior's), and the keys
    // it sees are fitted again with those held there.
    let seen: Vec<usize> = (0..p).filter(|&i| estimates[i].identifiable).collect();
    let mut sigma2 = sigma2;
    if seen.len() < p {
        let sub = Context {
            keys: seen.iter().map(|&i| ctx.keys[i]).collect(),
            bounds: seen.iter().map(|&i| ctx.bounds[i]).collect(),
            runs: ctx.runs.clone(),
            noise: ctx.noise.clone(),
            ..ctx
        };
        let start: Vec<f64> = seen.iter().map(|&i| u[i]).collect();
        let (refit, again) = fit_at(&sub, delay, &start, spec.max_evaluations)?;
        stop = stop.and(again);
        let (s2, sub_cov, sub_fisher) = uncertainty(&sub, &refit, delay)?;
        sigma2 = s2;
        let refitted = estimates_of(&sub, &refit, &sub_cov, &sub_fisher);
        for (e, &i) in refitted.into_iter().zip(&seen) {
            estimates[i] = Estimate {
                combination: estimates[i].combination.take(),
                ..e
            };
        }
        for (i, e) in estimates
            .iter_mut()
            .enumerate()
            .filter(|(_, e)| !e.identifiable)
        {
            let sd = ctx.prior(i);
            (e.value, e.low, e.high) = (
                ctx.value(i, 0.0),
                ctx.value(i, -Z95 * sd),
                ctx.value(i, Z95 * sd),
            );
        }
        u = vec![0.0; p];
        for (&i, v) in seen.iter().zip(refit) {
            u[i] = v;
        }
    }
    for (i, e) in estimates.iter_mut().enumerate() {
        e.at_bound = ctx.on_bound(i, u[i]);
    }
    if search_delay {
        estimates.push(report::delay_estimate(&scan, delay, dt, base_delay, sigma2));
    }
    // The fit in percent, on the first validation log when there is one.
    let model = ctx.model(&u, delay)?;
    let timing = shown.timing(dt, period_steps);
    let filtered = filter(
        &model,
        &ctx.noise,
        (shown, &timing),
        burn.min(shown.len()),
        true,
    )?;
    let from = burn.max(ahead);
    let predicted = predict_ahead(&model, (shown, &timing), &filtered, from, ahead, 1);
    let measured: Vec<Vec<f64>> = predicted
        .iter()
        .map(|(k, _)| shown.channels.iter().map(|c| c.values[*k]).collect())
        .collect();
    let shown_t: Vec<f64> = predicted.iter().map(|(k, _)| shown.t[*k]).collect();
    let predicted: Vec<Vec<f64>> = predicted.into_iter().map(|(_, y)| y).collect();
    let fit = validation::fit_percent(&measured, &predicted);
    // The validation, of the fitted robot and of the scenario as given.
    let (checked, in_sample): (Vec<&Log>, bool) = if spec.validate.is_empty() {
        (fitted_logs.clone(), true)
    } else {
        (spec.validate.iter().collect(), false)
    };
    let runs: Vec<(&Log, log::Timing)> = checked
        .iter()
        .map(|l| (*l, l.timing(dt, period_steps)))
        .collect();
    let validation =
        validation::validate(&model, &ctx.noise, &runs, burn, &spec.horizons, in_sample)?;
    let prior = ctx
        .model(&vec![0.0; p], base_delay)
        .and_then(|m| validation::validate(&m, &ctx.noise, &runs, burn, &spec.horizons, in_sample))
        .ok();
    let mut warnings = Vec::new();
    if let Some(log) = logs
        .iter()
        .find(|l| l.ticks.is_none() || l.row_period() > 1.5 * period)
    {
        warnings.push(format!(
            "{} has a row every {:.4} s, not every tick ({period} s): the commands sent between \
             rows are unseen and taken as held, which biases the fitted values by a few percent \
             (the Coulomb friction most); the 95 % intervals do not cover that bias — log every \
             tick to remove it",
            log.origin.display(),
            log.row_period()
        ));
    }
    if stop == Stop::Budget {
        warnings.push(format!(
            "the fit ran out of its budget of {} evaluations before it converged (stop: budget): \
             the values are the best it reached, not an optimum, and their intervals are taken \
             there; raise `max_evaluations` to finish it",
            spec.max_evaluations
        ));
    }
    let mut fitted = hardware;
    fitted.actuator = model.actuator;
    fitted.sensor.bias = model.bias;
    fitted.sampling.delay = delay as f64 * dt;
    Ok(Identified {
        estimates,
        fit: shown
            .channels
            .iter()
            .map(|c| c.label.clone())
            .zip(fit)
            .collect(),
        horizon: ahead_ticks as f64 * period,
        fit_log: shown.origin.clone(),
        log: first.origin.clone(),
        logs: logs
            .iter()
            .map(|l| (l.origin.clone(), l.describe()))
            .collect(),
        ticks: first.len(),
        residual_variance: sigma2,
        passes: passes.load(Ordering::Relaxed),
        params: *model.twip.params(),
        hardware: fitted,
        rate_bias: model.rate_bias,
        stop,
        free: spec.free.clone(),
        noise: sources,
        shown_t,
        labels: shown
            .channels
            .iter()
            .map(|c| {
                (
                    format!("{} ({})", c.quantity.name(), c.label),
                    c.quantity.unit(),
                )
            })
            .collect(),
        measured,
        predicted,
        validation,
        validation_prior: prior,
        warnings,
    })
}

/// The logs to fit and the spec to fit them by, with `spec.hold_out`'s tails moved from the
/// logs to `validate`; the caller's own, uncopied, without a hold-out.
fn held_out<'a>(
    logs: &'a [Log],
    spec: &'a IdentifySpec,
) -> Result<(Cow<'a, [Log]>, Cow<'a, IdentifySpec>)> {
    let Some(tail) = spec.hold_out else {
        return Ok((Cow::Borrowed(logs), Cow::Borrowed(spec)));
    };
    let parts = logs
        .iter()
        .map(|l| l.hold_out(tail))
        .collect::<Result<Vec<_>>>()?;
    let (fitted, held): (Vec<Log>, Vec<Log>) = parts.into_iter().unzip();
    let spec = IdentifySpec {
        validate: held,
        hold_out: None,
        ..spec.clone()
    };
    Ok((Cow::Owned(fitted), Cow::Owned(spec)))
}

/// `horizon` in whole ticks of `period` (at least one).
fn whole_ticks(horizon: f64, period: f64) -> Result<usize> {
    let n = crate::sim::sampled::whole_multiple("horizon", horizon, period, "periods")?;
    if n == 0 {
        return Err(Error::input(
            "horizon",
            format!("{horizon:?} must be at least one period ({period:?})"),
        ));
    }
    Ok(n)
}
