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
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::lti::pack::{PACK, Pack, unrolled};
use crate::plant::actuator::{ActuatorSpec, within_envelope};
use crate::plant::drive::wheel_speeds;
use crate::plant::model::{
    DrivenTerms, Input, State, Terms, Twip, accelerations, driven_accelerations,
};
use crate::plant::trig::{SinCos, TrigPacks};
use crate::study::identify::log::{Log, Timing};
use crate::study::identify::reading::Quantity;

/// A candidate robot as the predictor runs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Model {
    /// The plant.
    pub twip: Twip,
    /// The motors.
    pub actuator: ActuatorSpec,
    /// The sensors' biases [m, rad, rad].
    pub bias: [f64; 3],
    /// A gyro's bias on the pitch rate \[rad/s\] (`sensor.pitch_rate_bias`).
    pub rate_bias: f64,
    /// The delay from a tick to its command reaching the wheels, in steps of dt.
    pub delay_steps: usize,
    /// The time constant τ \[s\] of a first-order lag on the pitch reading
    /// (`sensor.pitch_lag`: a firmware's filtered tilt), or `None` for a reading of the pitch
    /// itself. With a lag the filter carries a seventh state z, the lagged pitch, stepped
    /// with the plant by backward Euler, z ← (τ·z + dt·θ)/(τ + dt), which is θ itself at
    /// τ = 0 and smooth through it, so a fit can start there.
    pub pitch_lag: Option<f64>,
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
    /// The pitch reading's lag τ \[s\] ([`Model::pitch_lag`]).
    lag: Option<f64>,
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
#[derive(Debug, Clone)]
pub(crate) struct Noise {
    /// The readings' variances, in the logs' order of their channels.
    pub variance: Vec<f64>,
    /// The standard deviation of an unknown torque on each wheel, held over a tick [N·m].
    pub torque: f64,
}

/// What a pass of the filter over a log gives.
#[derive(Debug, Clone, Default)]
pub(crate) struct Filtered {
    /// The whitened innovations, three per tick from the burn-in on.
    pub residuals: Vec<f64>,
    /// The filtered state x̂(k|k) at every row (kept on request).
    pub states: Vec<State>,
    /// The filtered lagged pitch ẑ(k|k) at every row, with a pitch lag (kept on request).
    pub lagged: Vec<f64>,
    /// Each reading's one-step innovation over the square root of its variance in S, row by
    /// row from each segment's burn-in on (kept on request; M per row).
    pub normalised: Vec<f64>,
}

impl Model {
    /// The command at the motors during step j of the segment whose row k that step follows
    /// (steps counted from the segment's first row): the latest row's whose step is at least
    /// the delay before, clipped to the actuator's limit; zero before the segment's first
    /// command arrives.
    #[inline]
    fn command(&self, log: &Log, timing: &Timing, first: usize, k: usize, j: usize) -> Input {
        let mut r = k;
        while timing.at[r] + self.delay_steps > j {
            if r == first {
                return Input::zeros();
            }
            r -= 1;
        }
        let c = log.cmd[r];
        self.actuator.clip_command(&Input::new(c[0], c[1]))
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
            lag: self.pitch_lag,
        }
    }

    /// The state at row k + 1 from the state x at row k of the segment starting at row
    /// `first`, with torque `w` added at the wheels: the command clipped and delivered at each
    /// step's starting state, then RK4 of Eqs. (1)–(6) with it held, over the interval's
    /// steps of [`Timing`]; with a pitch lag, the lagged pitch z after each step
    /// ([`Model::pitch_lag`]; z is returned as given without one). For one state (T = f64)
    /// or eight at once (T = [`Pack`], the finite differences of a row), the same operations
    /// in the same order either way, so each lane is the scalar result bit for bit.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn advance_lanes<T: SinCos>(
        &self,
        numbers: &Numbers<T>,
        trig: &TrigPacks,
        (log, timing, first): (&Log, &Timing, usize),
        k: usize,
        (x, z): ([T; 6], T),
        w: [T; 2],
    ) -> ([T; 6], T)
    where
        f64: Div<T, Output = T> + Sub<T, Output = T>,
    {
        let (from, to) = (timing.at[k], timing.at[k + 1]);
        let dt = timing.h[k];
        let (h, sixth) = (0.5 * dt, sixth(dt));
        let lag = numbers.lag.map(|tau| lag_weights(tau, dt));
        let (mut x, mut z) = (x, z);
        for j in from..to {
            let sent = self.command(log, timing, first, k, j);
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
            if let Some((a, b)) = lag {
                z = z * a + x[2] * b;
            }
        }
        (x, z)
    }

    /// The bias of a reading of `q` (`sensor.bias[i]`, `sensor.pitch_rate_bias`, or none).
    fn bias_of(&self, q: Quantity) -> f64 {
        match (q.sensor_index(), q) {
            (Some(i), _) => self.bias[i],
            (None, Quantity::PitchRate) => self.rate_bias,
            _ => 0.0,
        }
    }

    /// The readings of `log` as this robot makes them: each one's row h over (x, z) and its
    /// bias. With a pitch lag the pitch reading reads z, the lagged pitch.
    pub(crate) fn sensors(&self, log: &Log) -> Sensors {
        let p = self.twip.params();
        Sensors(
            log.channels
                .iter()
                .map(|c| {
                    let h = c.quantity.row(p.d, p.r);
                    let mut full = [h[0], h[1], h[2], h[3], h[4], h[5], 0.0];
                    if self.pitch_lag.is_some() && c.quantity == Quantity::Pitch {
                        full.swap(2, LAGGED);
                    }
                    (full, self.bias_of(c.quantity))
                })
                .collect(),
        )
    }

    /// The state and lagged pitch `rows` rows after row k of the segment from row `first`,
    /// from (x, z) at row k, with no correction.
    pub(crate) fn run(
        &self,
        at: (&Log, &Timing, usize),
        k: usize,
        (x, z): (&State, f64),
        rows: usize,
    ) -> (State, f64) {
        let (numbers, trig) = (self.numbers::<f64>(), TrigPacks::new());
        let (x, z) = (k..k + rows).fold(((*x).into(), z), |xz, i| {
            self.advance_lanes(&numbers, &trig, at, i, xz, [0.0; 2])
        });
        (State::from(x), z)
    }
}

/// dt/6, RK4's weight (outside the generic code, where `f64: Div<T>` would claim `/`).
fn sixth(dt: f64) -> f64 {
    dt / 6.0
}

/// The index of the lagged pitch z in the filter's state with a lag (after x1..x6).
const LAGGED: usize = 6;

/// (τ/(τ + dt), dt/(τ + dt)): the backward-Euler step of a first-order lag of time constant
/// τ, z ← a·z + b·θ.
fn lag_weights(tau: f64, dt: f64) -> (f64, f64) {
    (tau / (tau + dt), dt / (tau + dt))
}

/// The readings of a log as a robot makes them: y_j = h_j·(x, z) + b_j ([`Quantity::row`],
/// z the lagged pitch where there is one).
#[derive(Debug, Clone)]
pub(crate) struct Sensors(pub Vec<([f64; 7], f64)>);

impl Sensors {
    /// Reading j of the state whose entry i is `v(i)` (x1..x6, then the lagged pitch z):
    /// h_j·(x, z) + b_j over h's nonzero entries (a plain copy is x_i + b exactly).
    #[inline]
    pub(crate) fn reading(&self, j: usize, v: impl Fn(usize) -> f64) -> f64 {
        let (h, b) = &self.0[j];
        dot(h, v) + b
    }
}

/// Σ h_i·v(i) over h's nonzero entries, from the first (no 0 + … in front).
#[inline]
fn dot(h: &[f64; 7], v: impl Fn(usize) -> f64) -> f64 {
    let mut sum: Option<f64> = None;
    for (i, c) in h.iter().enumerate() {
        if *c != 0.0 {
            let term = v(i) * c;
            sum = Some(sum.map_or(term, |s| s + term));
        }
    }
    sum.unwrap_or(0.0)
}

/// The prior variance of a position state no reading copies (x1, ψ: they do not enter the
/// dynamics, so the readings alone set them) [m², rad²].
const UNSEEN_POSITION: f64 = 1e4;
/// The prior variance of a pitch no reading copies [rad²].
const UNSEEN_PITCH: f64 = 0.01;
/// The prior variance of a rate at a segment's start [(m/s)², (rad/s)²].
const RATE_PRIOR: f64 = 0.25;

/// The filter's pass over `log`, its residuals from each segment's row `burn` on.
///
/// # Errors
/// [`Error::Numerical`] naming the time when the filter's state or covariance stops being
/// finite (a candidate robot far from the log's), or a log with more readings than the
/// filter takes ([`MAX_READINGS`]).
pub(crate) fn filter(
    model: &Model,
    noise: &Noise,
    run: (&Log, &Timing),
    burn: usize,
    keep_states: bool,
) -> Result<Filtered> {
    let m = run.0.channels.len();
    let lagged = model.pitch_lag.is_some();
    macro_rules! readings {
        ($($n:literal)*) => {
            match (m, lagged) {
                $(($n, false) => filter_of::<$n, 6>(model, noise, run, burn, keep_states),
                  ($n, true) => filter_of::<$n, 7>(model, noise, run, burn, keep_states),)*
                _ => Err(Error::Numerical(format!(
                    "{} has {m} readings: the filter takes 1 to {MAX_READINGS}",
                    run.0.origin.display()
                ))),
            }
        };
    }
    readings!(1 2 3 4 5 6 7 8 9)
}

/// The most readings a log may map (one of each quantity).
pub const MAX_READINGS: usize = 9;

/// [`filter`] with M readings and N states: the plant's six, and the lagged pitch z as the
/// seventh when the model has a pitch lag.
fn filter_of<const M: usize, const N: usize>(
    model: &Model,
    noise: &Noise,
    (log, timing): (&Log, &Timing),
    burn: usize,
    keep_states: bool,
) -> Result<Filtered> {
    let rows = log.len();
    let mut out = Filtered {
        residuals: Vec::with_capacity(M * rows),
        states: Vec::with_capacity(if keep_states { rows } else { 0 }),
        lagged: Vec::new(),
        normalised: Vec::new(),
    };
    let sensors = model.sensors(log);
    let r =
        SMatrix::<f64, M, M>::from_diagonal(&SVector::<f64, M>::from_fn(|i, _| noise.variance[i]));
    let q_torque = noise.torque * noise.torque;
    let (scalar, packed) = (model.numbers::<f64>(), model.numbers::<Pack>());
    let trig = TrigPacks::new();
    let plant = |x: &SVector<f64, N>| -> [f64; 6] { std::array::from_fn(|i| x[i]) };
    let lag_of = |x: &SVector<f64, N>| if N > LAGGED { x[LAGGED] } else { 0.0 };
    for seg in &log.segments {
        let first = seg.rows.start;
        // The readings that copy a state set it, the rates start unknown; a lagged pitch sets
        // z, and θ starts there with the unseen pitch's variance.
        let mut x = SVector::<f64, N>::zeros();
        let mut p0 = SVector::<f64, N>::from_fn(|i, _| match i {
            0 | 4 => UNSEEN_POSITION,
            2 | LAGGED => UNSEEN_PITCH,
            _ => RATE_PRIOR,
        });
        for (j, c) in log.channels.iter().enumerate() {
            if let Some(o) = c.quantity.copies() {
                let v = c.values[first] - sensors.0[j].1;
                if N > LAGGED && o == 2 {
                    x[2] = v;
                    x[LAGGED] = v;
                    p0[LAGGED] = noise.variance[j];
                } else {
                    x[o] = v;
                    p0[o] = noise.variance[j];
                }
            }
        }
        let mut p = SMatrix::<f64, N, N>::from_diagonal(&p0);
        for k in seg.rows.clone() {
            // The update with the readings of row k.
            let e = SVector::<f64, M>::from_fn(|j, _| {
                log.channels[j].values[k] - sensors.reading(j, |i| x[i])
            });
            let ph: SMatrix<f64, N, M> =
                SMatrix::from_fn(|i, j| dot(&sensors.0[j].0, |c| p[(i, c)]));
            let s = SMatrix::<f64, M, M>::from_fn(|i, j| dot(&sensors.0[i].0, |c| ph[(c, j)])) + r;
            let Some(chol) = s.cholesky() else {
                return Err(diverged(log, k));
            };
            if k - first >= burn {
                let w = chol.l().solve_lower_triangular(&e).unwrap_or(e);
                out.residuals.extend_from_slice(w.as_slice());
                if keep_states {
                    out.normalised
                        .extend((0..M).map(|j| e[j] / s[(j, j)].max(f64::MIN_POSITIVE).sqrt()));
                }
            }
            let gain = ph * chol.inverse();
            x += gain * e;
            // Joseph's form keeps P symmetric and positive.
            let mut a = SMatrix::<f64, N, N>::identity();
            for (j, (h, _)) in sensors.0.iter().enumerate() {
                for (c, hc) in h.iter().enumerate().filter(|(_, hc)| **hc != 0.0) {
                    for i in 0..N {
                        a[(i, c)] -= gain[(i, j)] * hc;
                    }
                }
            }
            p = a * p * a.transpose() + gain * r * gain.transpose();
            if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
                return Err(diverged(log, k));
            }
            if keep_states {
                out.states.push(State::from(plant(&x)));
                out.lagged.extend((N > LAGGED).then(|| x[LAGGED]));
            }
            if k + 1 == seg.rows.end {
                break;
            }
            // The prediction to row k + 1, and its Jacobians by finite differences: the six
            // states' and the two wheels' steps, one lane each. The lagged pitch rides in every
            // lane from the same start, so its row comes from the lanes too; its own column is
            // the lag's decay over the interval, a^steps (z does not move the plant).
            let at = (log, timing, first);
            let z = lag_of(&x);
            let (next, next_z) =
                model.advance_lanes(&scalar, &trig, at, k, (plant(&x), z), [0.0; 2]);
            let steps: [f64; PACK] = std::array::from_fn(|i| {
                if i < 6 {
                    1e-6 * (1.0 + x[i].abs())
                } else {
                    TORQUE_STEP
                }
            });
            let start: [Pack; 6] = std::array::from_fn(|j| {
                Pack::from_fn(|l| if l == j { x[j] + steps[j] } else { x[j] })
            });
            let torque = [0, 1]
                .map(|wheel| Pack::from_fn(|l| if l == 6 + wheel { TORQUE_STEP } else { 0.0 }));
            let (moved, moved_z) = advance_packed(
                model,
                &packed,
                &trig,
                at,
                k,
                (start, Pack::splat(z)),
                torque,
            );
            let column = |l: usize| {
                SVector::<f64, N>::from_fn(|j, _| {
                    if j < 6 {
                        (moved[j][l] - next[j]) / steps[l]
                    } else {
                        (moved_z[l] - next_z) / steps[l]
                    }
                })
            };
            let mut f = SMatrix::<f64, N, N>::zeros();
            for i in 0..6 {
                f.set_column(i, &column(i));
            }
            if N > LAGGED {
                let (a, _) = lag_weights(model.pitch_lag.unwrap_or(0.0), timing.h[k]);
                f[(LAGGED, LAGGED)] = a.powi((timing.at[k + 1] - timing.at[k]) as i32);
            }
            let mut q = SMatrix::<f64, N, N>::zeros();
            if q_torque > 0.0 {
                for wheel in 0..2 {
                    let g = column(6 + wheel);
                    q += g * g.transpose() * q_torque;
                }
            }
            p = f * p * f.transpose() + q;
            x = SVector::<f64, N>::from_fn(|i, _| if i < 6 { next[i] } else { next_z });
        }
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
    at: (&Log, &Timing, usize),
    k: usize,
    xz: ([Pack; 6], Pack),
    w: [Pack; 2],
) -> ([Pack; 6], Pack) {
    model.advance_lanes(numbers, trig, at, k, xz, w)
}

fn diverged(log: &Log, k: usize) -> Error {
    Error::Numerical(format!(
        "the predictor diverged at t = {:?} s of {}: the candidate robot is far from the log's",
        log.t[k],
        log.origin.display()
    ))
}

/// The readings predicted `ahead` rows before, from the filtered states: for each row k of
/// each segment from its row `from` on (every `stride`-th), the model run from
/// x̂(k − ahead | k − ahead) (and ẑ, with a pitch lag) through the logged commands. Returns (row, readings) pairs, M
/// readings each.
pub(crate) fn predict_ahead(
    model: &Model,
    (log, timing): (&Log, &Timing),
    filtered: &Filtered,
    from: usize,
    ahead: usize,
    stride: usize,
) -> Vec<(usize, Vec<f64>)> {
    let sensors = model.sensors(log);
    let m = log.channels.len();
    let starts: Vec<(usize, usize)> = log
        .segments
        .iter()
        .flat_map(|s| {
            let first = s.rows.start;
            (first + from.max(ahead)..s.rows.end)
                .step_by(stride.max(1))
                .map(move |k| (first, k))
        })
        .collect();
    starts
        .into_par_iter()
        .map(|(first, k)| {
            let at = k - ahead;
            let z = filtered.lagged.get(at).copied().unwrap_or(0.0);
            let (x, z) = model.run((log, timing, first), at, (&filtered.states[at], z), ahead);
            let v = |i: usize| if i < 6 { x[i] } else { z };
            (k, (0..m).map(|j| sensors.reading(j, v)).collect())
        })
        .collect()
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
            rate_bias: 0.0,
            delay_steps: 1,
            pitch_lag: Some(0.02),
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
        let timing = log.timing(0.001, 4);
        let at = (&log, &timing, 0);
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
        let z = Pack::from_fn(|l| 0.05 * l as f64 - 0.1);
        let trig = TrigPacks::new();
        let (scalar, packed) = (model.numbers::<f64>(), model.numbers::<Pack>());
        let mut compared = 0;
        for k in 0..3 {
            let (lanes, lanes_z) = advance_packed(&model, &packed, &trig, at, k, (x, z), w);
            for l in 0..PACK {
                let (one, one_z) = model.advance_lanes(
                    &scalar,
                    &trig,
                    at,
                    k,
                    (x.map(|p| p[l]), z[l]),
                    [w[0][l], w[1][l]],
                );
                for (i, v) in one.iter().enumerate() {
                    assert_eq!(v.to_bits(), lanes[i][l].to_bits(), "tick {k} lane {l} x{i}");
                    compared += 1;
                }
                assert_eq!(one_z.to_bits(), lanes_z[l].to_bits(), "tick {k} lane {l} z");
                compared += 1;
            }
        }
        assert_eq!(compared, 3 * PACK * 7);
    }
}
