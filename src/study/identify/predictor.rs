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
//! [`Noise::torque`] on each wheel. The eight finite differences of a tick (six states, two
//! wheel torques) run together, one lane each of a [`Pack`], through the same generic step
//! as the scalar prediction, so they are the scalar steps bit for bit at about a quarter of
//! their cost.

use std::ops::{Div, Sub};

use multiversion::multiversion;
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::lti::pack::{PACK, Pack, unrolled};
use crate::plant::actuator::{ActuatorSpec, within_envelope};
use crate::plant::drive::wheel_speeds;
use crate::plant::model::{
    DrivenTerms, Input, OUTPUTS, State, Terms, Twip, accelerations, driven_accelerations,
};
use crate::plant::trig::{SinCos, TrigPacks};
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

/// The torque step of the Jacobian of a tick in the unknown wheel torques [N·m].
const TORQUE_STEP: f64 = 1e-3;

/// A [`Model`]'s numbers as one state's type T: f64, or a [`Pack`] of eight.
struct Numbers<T> {
    p: [T; 19],
    b4: T,
    /// Stall torque, free speed, half the track and the wheel radius, with an envelope.
    envelope: Option<[T; 4]>,
    /// The drive's terms, when the motors are more than a torque (`Twip::deriv_held`), and
    /// which of its optional terms it has.
    driven: Option<DrivenTerms<T>>,
    terms: Terms,
}

impl<T: SinCos> Numbers<T>
where
    f64: Div<T, Output = T>,
{
    /// ẋ at state x with `held` at the wheels and the unknown torque w added to theirs
    /// (`Twip::deriv_held`'s operations: Eqs. (1)–(6) with held + w, or the driven plant's).
    #[inline(always)]
    fn deriv(&self, trig: &TrigPacks, x: &[T; 6], held: [T; 2], w: [T; 2]) -> [T; 6] {
        let (sc, rates) = (x[2].sincos(trig), [x[1], x[3], x[5]]);
        let [dv, dw, dr] = match &self.driven {
            None => accelerations(
                &self.p,
                self.b4,
                sc,
                rates,
                [held[0] + w[0], held[1] + w[1]],
            ),
            Some(k) => driven_accelerations(k, sc, rates, held, w, self.terms),
        };
        [x[1], dv, x[3], dw, x[5], dr]
    }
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

    /// dt/6, RK4's weight (outside the generic code, where `f64: Div<T>` would claim `/`).
    fn sixth(&self) -> f64 {
        self.dt / 6.0
    }

    /// The model's numbers as T: p1..p18, b4's sign and the envelope (stall torque, free
    /// speed, half track, radius).
    fn numbers<T: SinCos>(&self) -> Numbers<T> {
        let params = self.twip.params();
        Numbers {
            p: self.twip.derived().p.map(T::splat),
            b4: T::splat(self.twip.b4_sign().factor()),
            envelope: match (self.actuator.stall_torque, self.actuator.free_speed) {
                (Some(stall), Some(free)) => Some([stall, free, params.d, params.r].map(T::splat)),
                _ => None,
            },
            driven: self.twip.driven_terms().map(DrivenTerms::splat),
            terms: Terms::of(&self.twip.drive()),
        }
    }

    /// The state at tick k + 1 from the state x at tick k, with torque `w` added at the
    /// wheels: the command clipped and delivered at each step's starting state, then RK4 of
    /// Eqs. (1)–(6) with it held. For one state (T = f64) or eight at once (T = [`Pack`], the
    /// finite differences of a tick), the same operations in the same order either way, so
    /// each lane is the scalar result bit for bit.
    #[inline(always)]
    fn advance_lanes<T: SinCos>(
        &self,
        numbers: &Numbers<T>,
        trig: &TrigPacks,
        log: &Log,
        k: usize,
        x: [T; 6],
        w: [T; 2],
    ) -> [T; 6]
    where
        f64: Div<T, Output = T> + Sub<T, Output = T>,
    {
        let (n, dt) = (self.period_steps, self.dt);
        let (h, sixth) = (0.5 * dt, self.sixth());
        let mut x = x;
        for s in 0..n {
            let sent = self.command(log, k * n + s);
            let sent = [T::splat(sent[0]), T::splat(sent[1])];
            let delivered = match numbers.envelope {
                Some([stall, free, d, r]) => {
                    within_envelope(stall, free, sent, wheel_speeds(d, r, [x[1], x[3], x[5]]))
                }
                None => sent,
            };
            let mut y = x;
            let k1 = numbers.deriv(trig, &x, delivered, w);
            unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = x[i] + k1[i] * h; });
            let k2 = numbers.deriv(trig, &y, delivered, w);
            unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = x[i] + k2[i] * h; });
            let k3 = numbers.deriv(trig, &y, delivered, w);
            unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = x[i] + k3[i] * dt; });
            let k4 = numbers.deriv(trig, &y, delivered, w);
            unrolled!(i in [0, 1, 2, 3, 4, 5] {
                x[i] = x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth;
            });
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
        let (numbers, trig) = (self.numbers::<f64>(), TrigPacks::new());
        let x = (k..k + ticks).fold((*x).into(), |x, i| {
            self.advance_lanes(&numbers, &trig, log, i, x, [0.0; 2])
        });
        State::from(x)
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
    let (scalar, packed) = (model.numbers::<f64>(), model.numbers::<Pack>());
    let trig = TrigPacks::new();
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
        // The prediction to tick k + 1, and its Jacobians by finite differences: the six
        // states' and the two wheels' steps, one lane each.
        let next = model.advance_lanes(&scalar, &trig, log, k, x.into(), [0.0; 2]);
        let next = State::from(next);
        let steps: [f64; PACK] = std::array::from_fn(|i| {
            if i < 6 {
                1e-6 * (1.0 + x[i].abs())
            } else {
                TORQUE_STEP
            }
        });
        let start: [Pack; 6] =
            std::array::from_fn(|j| Pack::from_fn(|l| if l == j { x[j] + steps[j] } else { x[j] }));
        let torque =
            [0, 1].map(|wheel| Pack::from_fn(|l| if l == 6 + wheel { TORQUE_STEP } else { 0.0 }));
        let moved = advance_packed(model, &packed, &trig, log, k, start, torque);
        let column = |l: usize| (State::from_fn(|j, _| moved[j][l]) - next) / steps[l];
        let mut f = Matrix6::zeros();
        for i in 0..6 {
            f.set_column(i, &column(i));
        }
        let mut q = Matrix6::zeros();
        if q_torque > 0.0 {
            for wheel in 0..2 {
                let g = column(6 + wheel);
                q += g * g.transpose() * q_torque;
            }
        }
        p = f * p * f.transpose() + q;
        x = next;
    }
    Ok(out)
}

/// [`Model::advance_lanes`] of eight states at once, compiled for AVX-512, AVX2 + FMA and
/// the baseline, the best the CPU has chosen when it runs (the numbers are the same: nothing
/// is fused or reordered).
#[cfg_attr(
    not(twip_no_avx512),
    multiversion(targets("x86_64+avx512f+avx512dq+avx512vl+avx2+fma", "x86_64+avx2+fma"))
)]
#[cfg_attr(twip_no_avx512, multiversion(targets("x86_64+avx2+fma")))]
fn advance_packed(
    model: &Model,
    numbers: &Numbers<Pack>,
    trig: &TrigPacks,
    log: &Log,
    k: usize,
    x: [Pack; 6],
    w: [Pack; 2],
) -> [Pack; 6] {
    model.advance_lanes(numbers, trig, log, k, x, w)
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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::plant::model::B4Sign;
    use crate::plant::params::Params;

    #[test]
    fn the_packed_finite_differences_are_the_scalar_advances_bit_for_bit() {
        // Motors with an envelope that binds at these speeds, a delay of one step, and
        // commands that change each tick.
        let model = Model {
            twip: Twip::new(Params::default(), B4Sign::Physical).expect("valid"),
            actuator: ActuatorSpec {
                torque_limit: Some(6.0),
                stall_torque: Some(5.0),
                free_speed: Some(30.0),
                ..ActuatorSpec::default()
            },
            bias: [0.0; 3],
            dt: 0.001,
            period_steps: 4,
            delay_steps: 1,
        };
        let rows: Vec<(usize, [f64; 6])> = (0..4)
            .map(|i| {
                (
                    i + 2,
                    [0.004 * i as f64, 0.0, 0.0, 0.0, 7.0 - 3.0 * i as f64, -2.5],
                )
            })
            .collect();
        let log = Log::from_rows(Path::new("log.csv"), &rows, 0.004).expect("log");
        // Pitches from upright to past 3π/4 (each of sin and cos's paths), fast wheels.
        let pitch = [0.0, 1e-9, 0.3, -0.9, 1.5, 2.2, -2.9, 4.0];
        let x: [Pack; 6] = [
            Pack::from_fn(|l| 0.1 * l as f64),
            Pack::from_fn(|l| 2.0 - 0.7 * l as f64),
            Pack(pitch),
            Pack::from_fn(|l| 0.5 - 0.2 * l as f64),
            Pack::splat(0.3),
            Pack::from_fn(|l| 1.5 * l as f64 - 4.0),
        ];
        let w = [Pack::from_fn(|l| 0.01 * l as f64), Pack::splat(-1e-3)];
        let trig = TrigPacks::new();
        let (scalar, packed) = (model.numbers::<f64>(), model.numbers::<Pack>());
        let mut compared = 0;
        for k in 0..3 {
            let lanes = advance_packed(&model, &packed, &trig, &log, k, x, w);
            for l in 0..PACK {
                let one = model.advance_lanes(
                    &scalar,
                    &trig,
                    &log,
                    k,
                    x.map(|p| p[l]),
                    [w[0][l], w[1][l]],
                );
                for (i, v) in one.iter().enumerate() {
                    assert_eq!(v.to_bits(), lanes[i][l].to_bits(), "tick {k} lane {l} x{i}");
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 3 * PACK * 6);
    }
}
