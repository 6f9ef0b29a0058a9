//! The least-squares problem of a fit: the free keys as u, the logs' whitened innovations as
//! the residuals, solved by Levenberg–Marquardt within the keys' bounds (the module docs of
//! `identify`).

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use nalgebra_lm as lm;
use rayon::prelude::*;

use super::log::{Log, Timing};
use super::predictor::{Filtered, Model, Noise, filter};
use super::{
    BIAS_UNIT, FreeKey, LAG_UNIT, PRIOR_BIAS_SIGMA, PRIOR_LAG_SIGMA, PRIOR_LOG_SIGMA, U_MAX,
};
use crate::error::{Error, Result};
use crate::plant::actuator::ACTUATOR_KEYS;
use crate::plant::model::{B4Sign, Twip};
use crate::plant::params::Params;
use crate::sim::sampled::Hardware;
use crate::study::stop::Stop;

/// The fixed part of a fit: the base robot, the logs, the keys.
pub(super) struct Context<'a> {
    pub base: Params,
    pub b4: B4Sign,
    pub hardware: Hardware,
    /// A gyro's bias guess \[rad/s\].
    pub rate_bias: f64,
    /// The logs fitted, each with where its rows lie on dt.
    pub runs: Vec<(&'a Log, Timing)>,
    /// The continuous free keys, in the order of u.
    pub keys: Vec<FreeKey>,
    /// Each key's bounds in u (±[`U_MAX`] where none is given).
    pub bounds: Vec<(f64, f64)>,
    /// The rows each segment's filter takes to settle, dropped from the fit.
    pub burn: usize,
    pub noise: Noise,
    pub passes: &'a AtomicUsize,
    pub progress: &'a (dyn Fn(usize) + Sync),
}

impl Context<'_> {
    /// The parameter of key i at u.
    pub fn value(&self, i: usize, u: f64) -> f64 {
        match self.keys[i] {
            FreeKey::Plant(p) => self.base.to_array()[p] * u.exp(),
            FreeKey::Actuator(a) => {
                let guess = self.hardware.actuator.value_of(ACTUATOR_KEYS[a]);
                guess.unwrap_or(f64::NAN) * u.exp()
            }
            FreeKey::Bias(b) => self.hardware.sensor.bias[b] + BIAS_UNIT * u,
            FreeKey::RateBias => self.rate_bias + BIAS_UNIT * u,
            FreeKey::PitchLag => LAG_UNIT * u,
            FreeKey::Delay => f64::NAN,
        }
    }

    /// u of key i at the value v (the inverse of [`Context::value`]).
    pub fn u_of(&self, i: usize, v: f64) -> f64 {
        match self.keys[i] {
            FreeKey::Bias(_) | FreeKey::RateBias => (v - self.value(i, 0.0)) / BIAS_UNIT,
            FreeKey::PitchLag => v / LAG_UNIT,
            FreeKey::Delay => f64::NAN,
            _ => (v / self.value(i, 0.0)).ln(),
        }
    }

    /// dθ/du of key i at u (the scale of u in the key's units).
    pub fn slope(&self, i: usize, u: f64) -> f64 {
        match self.keys[i] {
            FreeKey::Plant(_) | FreeKey::Actuator(_) => self.value(i, u),
            FreeKey::Bias(_) | FreeKey::RateBias => BIAS_UNIT,
            FreeKey::PitchLag => LAG_UNIT,
            FreeKey::Delay => f64::NAN,
        }
    }

    /// The prior σ of u for key i.
    pub fn prior(&self, i: usize) -> f64 {
        match self.keys[i] {
            FreeKey::Bias(_) | FreeKey::RateBias => PRIOR_BIAS_SIGMA / BIAS_UNIT,
            FreeKey::PitchLag => PRIOR_LAG_SIGMA / LAG_UNIT,
            _ => PRIOR_LOG_SIGMA,
        }
    }

    /// The candidate robot at u with the delay of `delay` steps.
    pub fn model(&self, u: &[f64], delay: usize) -> Result<Model> {
        let mut params = self.base.to_array();
        let mut bias = self.hardware.sensor.bias;
        let mut rate_bias = self.rate_bias;
        let mut pitch_lag = None;
        let mut actuator = self.hardware.actuator;
        for (i, &ui) in u.iter().enumerate() {
            match self.keys[i] {
                FreeKey::Plant(p) => params[p] = self.value(i, ui),
                FreeKey::Actuator(a) => {
                    actuator = actuator.with(ACTUATOR_KEYS[a], self.value(i, ui))
                }
                FreeKey::Bias(b) => bias[b] = self.value(i, ui),
                FreeKey::RateBias => rate_bias = self.value(i, ui),
                FreeKey::PitchLag => pitch_lag = Some(self.value(i, ui)),
                FreeKey::Delay => {}
            }
        }
        Ok(Model {
            twip: Twip::new(Params::from_array(params), self.b4)?.with_drive(actuator.drive())?,
            actuator,
            bias,
            rate_bias,
            delay_steps: delay,
            pitch_lag,
        })
    }

    /// One pass of the filter over every log at (u, delay), the logs in parallel.
    pub fn pass(&self, u: &[f64], delay: usize, keep: bool) -> Result<Vec<Filtered>> {
        crate::study::interrupt::check("the fit")?;
        let model = self.model(u, delay)?;
        let out: Result<Vec<Filtered>> = if self.runs.len() == 1 {
            let (log, timing) = &self.runs[0];
            filter(&model, &self.noise, (log, timing), self.burn, keep).map(|f| vec![f])
        } else {
            self.runs
                .par_iter()
                .map(|(log, timing)| filter(&model, &self.noise, (log, timing), self.burn, keep))
                .collect()
        };
        (self.progress)(self.passes.fetch_add(1, Ordering::Relaxed) + 1);
        out
    }

    /// The residuals at (u, delay): the logs' whitened innovations, then the prior's terms.
    pub fn residuals(&self, u: &[f64], delay: usize) -> Result<Vec<f64>> {
        let mut passes = self.pass(u, delay, false)?.into_iter();
        let mut r = passes.next().map(|f| f.residuals).unwrap_or_default();
        for f in passes {
            r.extend_from_slice(&f.residuals);
        }
        r.extend(u.iter().enumerate().map(|(i, ui)| ui / self.prior(i)));
        Ok(r)
    }

    /// The Jacobian of [`Context::residuals`] by central differences, column by column in
    /// parallel.
    pub fn jacobian(&self, u: &[f64], delay: usize) -> Result<DMatrix<f64>> {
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

    /// Whether u's entry i lies on one of its bounds (given by `--bounds`): `Some("low")` or
    /// `Some("high")`.
    pub fn on_bound(&self, i: usize, u: f64) -> Option<&'static str> {
        let (low, high) = self.bounds[i];
        let near = |b: f64| b.abs() != U_MAX && (u - b).abs() <= 1e-6 * (1.0 + b.abs());
        if near(low) {
            Some("low")
        } else if near(high) {
            Some("high")
        } else {
            None
        }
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
        // A step past a bound (by default U_MAX: a factor of e^U_MAX on a parameter, U_MAX bias
        // units) is held there: a key the log does not see cannot wander to 1e11 and take the
        // filter with it.
        let bounds = &self.ctx.bounds;
        self.u.copy_from(&lm::DVector::from_fn(u.len(), |i, _| {
            u[i].clamp(bounds[i].0, bounds[i].1)
        }));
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

/// The sum of squares of the logs' part of the residuals (the prior's terms left out).
pub(super) fn data_cost(r: &[f64], free: usize) -> f64 {
    r[..r.len() - free].iter().map(|v| v * v).sum()
}

/// Fits u at a fixed delay from `start`: the best u and why the search stopped
/// ([`Stop::Budget`] when `max_evaluations` ran out first; u is then the best so far).
///
/// # Errors
/// [`Error::Numerical`] when the search fails otherwise (a step it cannot take), with its
/// best fit.
pub(super) fn fit_at(
    ctx: &Context,
    delay: usize,
    start: &[f64],
    max_evaluations: usize,
) -> Result<(Vec<f64>, Stop)> {
    let p = start.len();
    if p == 0 {
        return Ok((Vec::new(), Stop::Converged));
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
        return Ok((u, Stop::Converged));
    }
    if matches!(
        report.termination,
        levenberg_marquardt::TerminationReason::LostPatience
    ) {
        return Ok((u, Stop::Budget));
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
