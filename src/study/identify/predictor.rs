//! The predictor `twip identify` fits: an extended Kalman filter that runs the candidate robot
//! through the log's commands and corrects it with the log's readings.
//!
//! Between two ticks the plant of Eqs. (1)–(14) is integrated by RK4 at the scenario's dt, with
//! the torque the loop of [`crate::sim::sampled`] delivers: the command sent `delay` earlier
//! (zero before the log's first command arrives), clipped to the torque limit, then to the
//! motors' torque–speed envelope at each step's starting state. At a tick the reading
//! y = (x1, x3, x5) + bias is compared with its prediction: the innovation e, with covariance
//! S = H·P·Hᵀ + R, R the sensors' variances (σ² + q²/12 per output). The fit minimises the
//! sum of the whitened innovations L⁻¹·e (S = L·Lᵀ) over the log: a prediction-error method,
//! which keeps the information of the whole log because the filter ties every tick to the
//! last (a plain simulation of the unstable plant diverges within seconds; the filter does
//! not). The filter's own uncertainty grows between ticks by the state-transition Jacobian
//! (finite differences over the tick) and by an unknown torque of standard deviation
//! [`Noise::torque`] on each wheel.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::plant::actuator::ActuatorSpec;
use crate::plant::model::{Input, OUTPUTS, Plant, State, Twip};
use crate::study::identify::log::Log;

/// A candidate robot as the predictor runs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Model {
    /// The plant.
    pub twip: Twip,
    /// The motors.
    pub actuator: ActuatorSpec,
    /// The sensors' biases [m, rad, rad].
    pub bias: [f64; 3],
    /// The RK4 step \[s\].
    pub dt: f64,
    /// The period, in steps of dt.
    pub period_steps: usize,
    /// The delay from a tick to its command reaching the wheels, in steps of dt.
    pub delay_steps: usize,
}

/// The noise the filter assumes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Noise {
    /// The readings' variances (y1, y2, y3).
    pub variance: [f64; 3],
    /// The standard deviation of an unknown torque on each wheel, held over a tick [N·m].
    pub torque: f64,
}

/// What a pass of the filter over a log gives.
#[derive(Debug, Clone, Default)]
pub(crate) struct Filtered {
    /// The whitened innovations, three per tick from the burn-in on.
    pub residuals: Vec<f64>,
    /// The filtered state x̂(k|k) at every tick (kept on request).
    pub states: Vec<State>,
}

impl Model {
    /// The command at the motors during step j, clipped to the torque limit.
    #[inline]
    fn command(&self, log: &Log, j: usize) -> Input {
        if j < self.delay_steps {
            return Input::zeros();
        }
        let c = log.cmd[(j - self.delay_steps) / self.period_steps];
        self.actuator.clip_command(&Input::new(c[0], c[1]))
    }

    /// The state at tick k + 1 from the state x at tick k, with torque `w` added at the wheels.
    #[inline]
    fn advance(&self, log: &Log, k: usize, x: &State, w: &Input) -> State {
        let (n, dt) = (self.period_steps, self.dt);
        let h = 0.5 * dt;
        let mut x = *x;
        for s in 0..n {
            let sent = self.command(log, k * n + s);
            let u = self.actuator.deliver(self.twip.params(), &sent, &x) + w;
            // (Calls, not a closure: a closure is a function of its own, which a build with
            // many codegen units, as the test profile's, does not always inline.)
            let k1 = self.twip.deriv(&x, &u);
            let k2 = self.twip.deriv(&(x + k1 * h), &u);
            let k3 = self.twip.deriv(&(x + k2 * h), &u);
            let k4 = self.twip.deriv(&(x + k3 * dt), &u);
            x += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
        }
        x
    }

    /// The reading the model predicts at state x.
    #[inline]
    pub(crate) fn reading(&self, x: &State) -> [f64; 3] {
        std::array::from_fn(|i| x[OUTPUTS[i]] + self.bias[i])
    }

    /// The state `ticks` ticks after tick k, from x at tick k, with no correction.
    pub(crate) fn run(&self, log: &Log, k: usize, x: &State, ticks: usize) -> State {
        (k..k + ticks).fold(*x, |x, i| self.advance(log, i, &x, &Input::zeros()))
    }
}

/// The filter's pass over `log`, its residuals from tick `burn` on.
///
/// # Errors
/// [`Error::Numerical`] naming the time when the filter's state or covariance stops being
/// finite (a candidate robot far from the log's).
pub(crate) fn filter(
    model: &Model,
    noise: &Noise,
    log: &Log,
    burn: usize,
    keep_states: bool,
) -> Result<Filtered> {
    let ticks = log.len();
    let mut out = Filtered {
        residuals: Vec::with_capacity(3 * ticks.saturating_sub(burn)),
        states: Vec::with_capacity(if keep_states { ticks } else { 0 }),
    };
    let r = Matrix3::from_diagonal(&Vector3::from(noise.variance));
    // The first reading sets the position, pitch and yaw, the rates start unknown.
    let y0 = log.y[0];
    let mut x = State::zeros();
    for (i, &o) in OUTPUTS.iter().enumerate() {
        x[o] = y0[i] - model.bias[i];
    }
    let mut p = Matrix6::from_diagonal(&State::new(
        noise.variance[0],
        0.25,
        noise.variance[1],
        0.25,
        noise.variance[2],
        0.25,
    ));
    let q_torque = noise.torque * noise.torque;
    for k in 0..ticks {
        // The update with the reading of tick k.
        let predicted = model.reading(&x);
        let e = Vector3::from_fn(|i, _| log.y[k][i] - predicted[i]);
        let ph: SMatrix<f64, 6, 3> = SMatrix::from_fn(|i, j| p[(i, OUTPUTS[j])]);
        let s = Matrix3::from_fn(|i, j| ph[(OUTPUTS[i], j)]) + r;
        let Some(chol) = s.cholesky() else {
            return Err(diverged(log, k));
        };
        if k >= burn {
            let w = chol.l().solve_lower_triangular(&e).unwrap_or(e);
            out.residuals.extend_from_slice(w.as_slice());
        }
        let gain = ph * chol.inverse();
        x += gain * e;
        // Joseph's form keeps P symmetric and positive.
        let mut a = Matrix6::<f64>::identity();
        for j in 0..3 {
            for i in 0..6 {
                a[(i, OUTPUTS[j])] -= gain[(i, j)];
            }
        }
        p = a * p * a.transpose() + gain * r * gain.transpose();
        if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return Err(diverged(log, k));
        }
        if keep_states {
            out.states.push(x);
        }
        if k + 1 == ticks {
            break;
        }
        // The prediction to tick k + 1, with its Jacobians by finite differences.
        let next = model.advance(log, k, &x, &Input::zeros());
        let mut f = Matrix6::zeros();
        for i in 0..6 {
            let h = 1e-6 * (1.0 + x[i].abs());
            let mut xp = x;
            xp[i] += h;
            f.set_column(
                i,
                &((model.advance(log, k, &xp, &Input::zeros()) - next) / h),
            );
        }
        let mut q = Matrix6::zeros();
        if q_torque > 0.0 {
            let h = 1e-3;
            for wheel in 0..2 {
                let mut w = Input::zeros();
                w[wheel] = h;
                let g = (model.advance(log, k, &x, &w) - next) / h;
                q += g * g.transpose() * q_torque;
            }
        }
        p = f * p * f.transpose() + q;
        x = next;
    }
    Ok(out)
}

fn diverged(log: &Log, k: usize) -> Error {
    Error::Numerical(format!(
        "the predictor diverged at t = {:?} s of {}: the candidate robot is far from the log's",
        log.t[k],
        log.origin.display()
    ))
}

/// The readings predicted `ahead` ticks before, from the filtered states: for each tick k
/// from `from` on, the model run from x̂(k − ahead | k − ahead) through the logged commands.
pub(crate) fn predict_ahead(
    model: &Model,
    log: &Log,
    states: &[State],
    from: usize,
    ahead: usize,
) -> Vec<[f64; 3]> {
    (from.max(ahead)..log.len())
        .into_par_iter()
        .map(|k| model.reading(&model.run(log, k - ahead, &states[k - ahead], ahead)))
        .collect()
}

/// MATLAB's `compare` fit in percent: 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖), per output.
pub(crate) fn nrmse_fit(measured: &[[f64; 3]], predicted: &[[f64; 3]]) -> [f64; 3] {
    std::array::from_fn(|i| {
        let n = measured.len().max(1) as f64;
        let mean = measured.iter().map(|y| y[i]).sum::<f64>() / n;
        let (mut err, mut spread) = (0.0, 0.0);
        for (y, p) in measured.iter().zip(predicted) {
            err += (y[i] - p[i]).powi(2);
            spread += (y[i] - mean).powi(2);
        }
        if spread > 0.0 {
            100.0 * (1.0 - (err / spread).sqrt())
        } else {
            f64::NAN
        }
    })
}
