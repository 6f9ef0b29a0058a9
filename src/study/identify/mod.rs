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
mod keys;
pub mod log;
pub(crate) mod predictor;
mod report;
mod uncertainty;

use combinations::name_combinations;
use std::sync::atomic::{AtomicUsize, Ordering};
use uncertainty::{estimates_of, uncertainty};

use nalgebra::DMatrix;
use nalgebra_lm as lm;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::plant::actuator::ACTUATOR_KEYS;
use crate::plant::model::Twip;
use crate::plant::params::Params;
use crate::sim::sampled::{Hardware, MAX_DELAY_PERIODS};
use crate::study::scenario::Scenario;

pub use keys::FreeKey;
pub use log::{LOG_COLUMNS, Log, TICK_TOLERANCE};
pub use report::{Combination, Estimate, Identified};

use predictor::{Filtered, Model, Noise, filter, nrmse_fit, predict_ahead};

/// A bias is fitted in units of this \[m or rad\].
const BIAS_UNIT: f64 = 0.01;
/// The prior's standard deviation of a Table 1 parameter's u (θ = θ₀·e^u).
const PRIOR_LOG_SIGMA: f64 = 1.0;
/// The prior's standard deviation of a bias \[m or rad\].
const PRIOR_BIAS_SIGMA: f64 = 0.05;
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
    /// A second log to report the fit on (`--validate`); `None`: the fitting log.
    pub validate: Option<Log>,
    /// How far ahead the reported fit predicts \[s\] (a whole number of periods, at least one).
    pub horizon: f64,
    /// The standard deviation of the unknown torque the filter allows for on each wheel [N·m].
    pub process_torque: f64,
    /// The most Levenberg–Marquardt evaluations of the residuals.
    pub max_evaluations: usize,
}

impl IdentifySpec {
    /// The spec for `free`, with the defaults: fit reported on the fitting log 0.2 s ahead,
    /// an unknown torque of 0.02 N·m per wheel, at most 200 evaluations.
    #[must_use]
    pub fn new(free: Vec<FreeKey>) -> Self {
        IdentifySpec {
            free,
            validate: None,
            horizon: 0.2,
            process_torque: 0.02,
            max_evaluations: 200,
        }
    }
}

/// The fixed part of a fit: the base robot, the log, the keys.
struct Context<'a> {
    base: Params,
    b4: crate::plant::model::B4Sign,
    hardware: Hardware,
    dt: f64,
    period_steps: usize,
    log: &'a Log,
    /// The continuous free keys, in the order of u.
    keys: Vec<FreeKey>,
    burn: usize,
    noise: Noise,
    passes: &'a AtomicUsize,
    progress: &'a (dyn Fn(usize) + Sync),
}

impl Context<'_> {
    /// The parameter of key i at u.
    fn value(&self, i: usize, u: f64) -> f64 {
        match self.keys[i] {
            FreeKey::Plant(p) => self.base.to_array()[p] * u.exp(),
            FreeKey::Actuator(a) => {
                let guess = self.hardware.actuator.value_of(ACTUATOR_KEYS[a]);
                guess.unwrap_or(f64::NAN) * u.exp()
            }
            FreeKey::Bias(b) => self.hardware.sensor.bias[b] + BIAS_UNIT * u,
            FreeKey::Delay => f64::NAN,
        }
    }

    /// dθ/du of key i at u (the scale of u in the key's units).
    fn slope(&self, i: usize, u: f64) -> f64 {
        match self.keys[i] {
            FreeKey::Plant(_) | FreeKey::Actuator(_) => self.value(i, u),
            FreeKey::Bias(_) => BIAS_UNIT,
            FreeKey::Delay => f64::NAN,
        }
    }

    /// The prior σ of u for key i.
    fn prior(&self, i: usize) -> f64 {
        match self.keys[i] {
            FreeKey::Bias(_) => PRIOR_BIAS_SIGMA / BIAS_UNIT,
            _ => PRIOR_LOG_SIGMA,
        }
    }

    /// The candidate robot at u with the delay of `delay` steps.
    fn model(&self, u: &[f64], delay: usize) -> Result<Model> {
        let mut params = self.base.to_array();
        let mut bias = self.hardware.sensor.bias;
        let mut actuator = self.hardware.actuator;
        for (i, &ui) in u.iter().enumerate() {
            match self.keys[i] {
                FreeKey::Plant(p) => params[p] = self.value(i, ui),
                FreeKey::Actuator(a) => {
                    actuator = actuator.with(ACTUATOR_KEYS[a], self.value(i, ui))
                }
                FreeKey::Bias(b) => bias[b] = self.value(i, ui),
                FreeKey::Delay => {}
            }
        }
        Ok(Model {
            twip: Twip::new(Params::from_array(params), self.b4)?.with_drive(actuator.drive())?,
            actuator,
            bias,
            dt: self.dt,
            period_steps: self.period_steps,
            delay_steps: delay,
        })
    }

    /// One pass of the filter over the log at (u, delay).
    fn pass(&self, u: &[f64], delay: usize, keep: bool) -> Result<Filtered> {
        crate::study::interrupt::check("the fit")?;
        let out = filter(
            &self.model(u, delay)?,
            &self.noise,
            self.log,
            self.burn,
            keep,
        );
        (self.progress)(self.passes.fetch_add(1, Ordering::Relaxed) + 1);
        out
    }

    /// The residuals at (u, delay): the log's whitened innovations, then the prior's terms.
    fn residuals(&self, u: &[f64], delay: usize) -> Result<Vec<f64>> {
        let mut r = self.pass(u, delay, false)?.residuals;
        r.extend(u.iter().enumerate().map(|(i, ui)| ui / self.prior(i)));
        Ok(r)
    }

    /// The Jacobian of [`Context::residuals`] by central differences, column by column in
    /// parallel.
    fn jacobian(&self, u: &[f64], delay: usize) -> Result<DMatrix<f64>> {
        const H: f64 = 1e-5;
        let columns: Vec<Result<Vec<f64>>> = (0..u.len())
            .into_par_iter()
            .map(|i| {
                let at = |s: f64| {
                    let mut v = u.to_vec();
                    v[i] += s * H;
                    self.residuals(&v, delay)
                };
                let (plus, minus) = rayon::join(|| at(1.0), || at(-1.0));
                let (plus, minus) = (plus?, minus?);
                Ok(plus
                    .iter()
                    .zip(&minus)
                    .map(|(a, b)| (a - b) / (2.0 * H))
                    .collect())
            })
            .collect();
        let columns = columns.into_iter().collect::<Result<Vec<_>>>()?;
        let rows = columns.first().map_or(0, Vec::len);
        Ok(DMatrix::from_fn(rows, u.len(), |r, c| columns[c][r]))
    }
}

/// The least-squares problem as the `levenberg-marquardt` crate takes it (nalgebra 0.34's
/// types: u and the residuals cross as slices).
struct Problem<'a, 'b> {
    ctx: &'a Context<'b>,
    delay: usize,
    u: lm::DVector<f64>,
    residuals: Option<Vec<f64>>,
    /// The first error a pass met (a candidate the plant refuses, a filter that diverged).
    failure: Option<Error>,
}

impl Problem<'_, '_> {
    fn evaluate(&mut self) {
        match self.ctx.residuals(self.u.as_slice(), self.delay) {
            Ok(r) => self.residuals = Some(r),
            Err(e) => {
                self.residuals = None;
                self.failure.get_or_insert(e);
            }
        }
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, lm::Dyn, lm::Dyn> for Problem<'_, '_> {
    type ResidualStorage = lm::VecStorage<f64, lm::Dyn, lm::U1>;
    type JacobianStorage = lm::VecStorage<f64, lm::Dyn, lm::Dyn>;
    type ParameterStorage = lm::VecStorage<f64, lm::Dyn, lm::U1>;

    fn set_params(&mut self, u: &lm::DVector<f64>) {
        // A step past U_MAX (a factor of e^U_MAX on a parameter, U_MAX bias units) is held
        // there: a key the log does not see cannot wander to 1e11 and take the filter with it.
        self.u.copy_from(&u.map(|v| v.clamp(-U_MAX, U_MAX)));
        self.evaluate();
    }

    fn params(&self) -> lm::DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<lm::DVector<f64>> {
        self.residuals.clone().map(lm::DVector::from_vec)
    }

    fn jacobian(&self) -> Option<lm::DMatrix<f64>> {
        let j = self.ctx.jacobian(self.u.as_slice(), self.delay).ok()?;
        Some(lm::DMatrix::from_column_slice(
            j.nrows(),
            j.ncols(),
            j.as_slice(),
        ))
    }
}

/// The sum of squares of the log's part of the residuals (the prior's terms left out).
fn data_cost(r: &[f64], free: usize) -> f64 {
    r[..r.len() - free].iter().map(|v| v * v).sum()
}

/// Fits u at a fixed delay from `start`.
///
/// # Errors
/// [`Error::Numerical`] when the search does not converge, with its best fit.
fn fit_at(ctx: &Context, delay: usize, start: &[f64], max_evaluations: usize) -> Result<Vec<f64>> {
    let p = start.len();
    if p == 0 {
        return Ok(Vec::new());
    }
    let mut problem = Problem {
        ctx,
        delay,
        u: lm::DVector::from_column_slice(start),
        residuals: None,
        failure: None,
    };
    problem.evaluate();
    if let Some(e) = problem.failure.take() {
        return Err(e);
    }
    let patience = max_evaluations.div_ceil(p + 1).max(1);
    let (problem, report) = levenberg_marquardt::LevenbergMarquardt::new()
        .with_patience(patience)
        .with_ftol(1e-10)
        .with_xtol(1e-8)
        .minimize(problem);
    let u: Vec<f64> = problem.u.as_slice().to_vec();
    if report.termination.was_successful() {
        return Ok(u);
    }
    let best: Vec<String> = u
        .iter()
        .enumerate()
        .map(|(i, &ui)| format!("{} = {:.6}", ctx.keys[i].canonical(), ctx.value(i, ui)))
        .collect();
    Err(Error::Numerical(format!(
        "the fit did not converge ({:?}, {} evaluations): its best has a residual sum of \
         squares {:.6e} at {}; nothing written — check the base scenario's guesses, the \
         period and the delay, or free fewer keys",
        report.termination,
        report.number_of_evaluations,
        2.0 * report.objective_function,
        best.join(", ")
    )))
}

/// Fits the free keys of `spec` to `log` for the robot of `base` (see the module docs),
/// calling `progress(passes)` as filter passes finish.
///
/// # Errors
/// [`Error::InvalidInput`] for a scenario without `[sampling]` or a bad horizon;
/// [`Error::Log`] for a log too short for the free keys; [`Error::Numerical`] when the fit does
/// not converge (with its best fit) or the filter diverges at the base's guesses.
pub fn identify(
    base: &Scenario,
    log: &Log,
    spec: &IdentifySpec,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Identified> {
    let hardware = base.hardware.ok_or_else(|| {
        Error::input(
            "--scenario",
            format!(
                "{} has no [sampling]: identify needs the robot's period and delay",
                base.origin.display()
            ),
        )
    })?;
    let dt = base.sim.dt;
    let (period_steps, base_delay) = hardware.sampling.steps(dt)?;
    let period = period_steps as f64 * dt;
    let ahead = whole_ticks(spec.horizon, period)?;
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
    let burn = (BURN_IN / period).ceil() as usize;
    let needed = burn + TICKS_PER_UNKNOWN * (spec.free.len() + 6);
    if log.len() < needed {
        return Err(log.error(format!(
            "{} ticks ({:.2} s) is too short to fit {} key(s): identify needs at least {needed} \
             ({:.1} s at this period: {} per unknown, the six initial states included, and \
             {BURN_IN} s to settle)",
            log.len(),
            log.len() as f64 * period,
            spec.free.len(),
            needed as f64 * period,
            TICKS_PER_UNKNOWN
        )));
    }
    let a = &hardware.actuator;
    let limit = a.command_limit().map(|l| {
        let what = a.command_limit_key().replace('_', " ");
        (l, format!("{what} of {l} {}", a.kind.command_unit()))
    });
    log.check_informative(limit.clone())?;
    if let Some(v) = &spec.validate {
        v.check_informative(limit)?;
    }
    let shown_len = spec.validate.as_ref().unwrap_or(log).len();
    if burn.max(ahead) + TICKS_PER_UNKNOWN > shown_len {
        return Err(Error::input(
            "horizon",
            format!(
                "{:?} s ({ahead} ticks) with {BURN_IN} s to settle leaves fewer than \
                 {TICKS_PER_UNKNOWN} of the {shown_len} ticks of {} to report the fit on",
                spec.horizon,
                spec.validate.as_ref().unwrap_or(log).origin.display()
            ),
        ));
    }
    for (name, v) in [
        ("process_torque", spec.process_torque),
        ("horizon", spec.horizon),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::input(name, format!("{v:?} must be finite and >= 0")));
        }
    }
    let s = &hardware.sensor;
    let variance = std::array::from_fn(|i| {
        let v = s.noise[i].powi(2) + s.quantum[i].powi(2) / 12.0;
        // A perfect sensor is still read in floating point: a floor keeps S invertible.
        v.max(1e-12)
    });
    let passes = AtomicUsize::new(0);
    let ctx = Context {
        base: *base.plant.at(0.0).params(),
        b4: base.plant.at(0.0).b4_sign(),
        hardware,
        dt,
        period_steps,
        log,
        keys,
        burn,
        noise: Noise {
            variance,
            torque: spec.process_torque,
        },
        passes: &passes,
        progress,
    };
    let p = ctx.keys.len();
    let mut delay = base_delay;
    let mut u = fit_at(&ctx, delay, &vec![0.0; p], spec.max_evaluations)?;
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
            u = fit_at(&ctx, delay, &u, spec.max_evaluations)?;
        }
    }
    // The uncertainty at the optimum.
    let (sigma2, cov, fisher) = uncertainty(&ctx, &u, delay)?;
    let mut estimates = estimates_of(&ctx, &u, &cov);
    name_combinations(&ctx, &u, &fisher, &cov, &mut estimates);
    // A key the log does not see stays at its guess (its interval the prior's), and the keys
    // it sees are fitted again with those held there.
    let seen: Vec<usize> = (0..p).filter(|&i| estimates[i].identifiable).collect();
    let mut sigma2 = sigma2;
    if seen.len() < p {
        let sub = Context {
            keys: seen.iter().map(|&i| ctx.keys[i]).collect(),
            ..ctx
        };
        let start: Vec<f64> = seen.iter().map(|&i| u[i]).collect();
        let refit = fit_at(&sub, delay, &start, spec.max_evaluations)?;
        let (s2, sub_cov, _) = uncertainty(&sub, &refit, delay)?;
        sigma2 = s2;
        let refitted = estimates_of(&sub, &refit, &sub_cov);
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
    if search_delay {
        estimates.push(report::delay_estimate(&scan, delay, dt, base_delay, sigma2));
    }
    // The fit in percent, on the validation log when there is one.
    let shown = spec.validate.as_ref().unwrap_or(log);
    let model = ctx.model(&u, delay)?;
    let states = filter(&model, &ctx.noise, shown, burn.min(shown.len()), true)?.states;
    let from = burn.max(ahead);
    let predicted = predict_ahead(&model, shown, &states, from, ahead);
    let measured = &shown.y[from.min(shown.len())..];
    let fit = nrmse_fit(measured, &predicted);
    let mut fitted = hardware;
    fitted.actuator = model.actuator;
    fitted.sensor.bias = model.bias;
    fitted.sampling.delay = delay as f64 * dt;
    Ok(Identified {
        estimates,
        fit,
        horizon: ahead as f64 * period,
        fit_log: shown.origin.clone(),
        log: log.origin.clone(),
        ticks: log.len(),
        residual_variance: sigma2,
        passes: passes.load(Ordering::Relaxed),
        params: *model.twip.params(),
        hardware: fitted,
        free: spec.free.clone(),
        shown_t: shown.t[from.min(shown.len())..].to_vec(),
        measured: measured.to_vec(),
        predicted,
    })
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
