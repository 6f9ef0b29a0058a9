//! Performance indices of a sampled response: ITSE, ITAE, ISE, IAE, settling time, and
//! control indices (peak torque, effort, chattering). docs/reproduction.md §8.
//!
//! Integrals use the trapezoidal rule over the samples. For an error e(t) on [0, T]:
//!
//! - ITSE = ∫ t·e² dt, ITAE = ∫ t·|e| dt, ISE = ∫ e² dt, IAE = ∫ |e| dt;
//! - settling time: the last time |e| exceeds 2 % of its peak (the definition of MATLAB's
//!   `lsiminfo` with a final value of 0), found by linear interpolation between the samples;
//!   `None` when |e| still exceeds the band at the last sample;
//! - peak torque: max |u_i| over both wheels; effort: ∫ |u|² dt;
//! - chattering, two measures: the total variation of u per second,
//!   Σ|u(t_{k+1}) − u(t_k)| (both wheels) divided by T; and the share of the torque's power
//!   above [`HF_CUTOFF_HZ`], ∫ (H u)² dt / ∫ u² dt summed over the wheels, with H a
//!   second-order Butterworth high-pass at that frequency (bilinear transform, prewarped, its
//!   state started as if u had always been u(0), so the first sample is no step). The
//!   pendulum's own dynamics lie below 4 Hz (open-loop pole 0.83 Hz, observer poles up to
//!   3.2 Hz), so power above 10 Hz is switching, sampling or noise. It is `None` when the
//!   sample rate cannot represent the cutoff (a step of 50 ms or more) or u is zero.
//!
//! The accumulator is fed one sample at a time, so indices of a long run need no trace in
//! memory.

use serde::Serialize;

use crate::lti::pack::{Mask, PACK, Pack, unrolled};

/// Settling band, as a fraction of the peak error (2 %, as `lsiminfo`).
pub const SETTLING_FRACTION: f64 = 0.02;

/// The indices of one error signal.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ErrorIndices {
    /// ∫ t·e² dt.
    pub itse: f64,
    /// ∫ t·|e| dt.
    pub itae: f64,
    /// ∫ e² dt.
    pub ise: f64,
    /// ∫ |e| dt.
    pub iae: f64,
    /// The last time |e| exceeds 2 % of its peak \[s\]; `None` if not settled by the end.
    pub settling_time: Option<f64>,
    /// max |e|.
    pub peak: f64,
}

/// Indices of the control signal.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ControlIndices {
    /// max over time and wheels of |u_i| [N·m].
    pub peak_torque: f64,
    /// ∫ |u|² dt [N²·m²·s].
    pub effort: f64,
    /// Total variation of u divided by the duration [N·m/s].
    pub chattering: f64,
    /// The share of the torque's power above [`HF_CUTOFF_HZ`], in [0, 1]; `None` when the
    /// step is too long for that frequency or u is zero.
    pub hf_share: Option<f64>,
}

/// The cutoff of the chattering measure [`ControlIndices::hf_share`] \[Hz\].
pub const HF_CUTOFF_HZ: f64 = 10.0;

/// A second-order Butterworth high-pass, one per wheel.
#[derive(Debug, Clone, Copy)]
struct HighPass {
    b: [f64; 3],
    a: [f64; 2],
    /// Per wheel: x[n−1], x[n−2], y[n−1], y[n−2].
    state: [[f64; 4]; 2],
}

impl HighPass {
    /// The filter for step h, its state at rest on the constant input u0; `None` when the
    /// cutoff is at or above a quarter of the sample rate.
    fn new(h: f64, u0: &[f64; 2]) -> Option<Self> {
        if !(h > 0.0 && HF_CUTOFF_HZ * h < 0.25) {
            return None;
        }
        let k = (std::f64::consts::PI * HF_CUTOFF_HZ * h).tan();
        let r2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        Some(HighPass {
            b: [norm, -2.0 * norm, norm],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - r2 * k + k * k) * norm],
            state: u0.map(|u| [u, u, 0.0, 0.0]),
        })
    }

    /// The filtered value of one wheel's next input.
    fn step(&mut self, wheel: usize, x: f64) -> f64 {
        let [x1, x2, y1, y2] = self.state[wheel];
        let y = self.b[0] * x + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
        self.state[wheel] = [x, x1, y, y1];
        y
    }
}

/// Running state for one error signal.
#[derive(Debug, Clone, Copy, Default)]
struct ErrorAcc {
    idx: ErrorIndices,
    /// (t, |e|) of the last sample whose |e| exceeded the band of the peak at that time.
    last_exceed: Option<(f64, f64)>,
    /// (t, |e|) of the sample right after `last_exceed`, once seen.
    after_exceed: Option<(f64, f64)>,
}

impl ErrorAcc {
    fn push(&mut self, t: f64, e: f64, prev: Option<(f64, f64)>) {
        let a = e.abs();
        if let Some((t0, e0)) = prev {
            let h = t - t0;
            let a0 = e0.abs();
            self.idx.itse += 0.5 * h * (t0 * e0 * e0 + t * e * e);
            self.idx.itae += 0.5 * h * (t0 * a0 + t * a);
            self.idx.ise += 0.5 * h * (e0 * e0 + e * e);
            self.idx.iae += 0.5 * h * (a0 + a);
        }
        // A new peak exceeds its own band, so every earlier exceedance is superseded: checking
        // each sample against the running peak gives the band of the final peak exactly.
        self.idx.peak = self.idx.peak.max(a);
        if a > SETTLING_FRACTION * self.idx.peak {
            self.last_exceed = Some((t, a));
            self.after_exceed = None;
        } else if self.last_exceed.is_some() && self.after_exceed.is_none() {
            self.after_exceed = Some((t, a));
        }
    }

    fn finish(mut self) -> ErrorIndices {
        let band = SETTLING_FRACTION * self.idx.peak;
        self.idx.settling_time = match (self.last_exceed, self.after_exceed) {
            (None, _) => Some(0.0),
            (Some(_), None) => None,
            (Some((t0, a0)), Some((t1, a1))) => {
                // Linear interpolation of the crossing of the band between the two samples.
                let frac = if a0 > a1 {
                    (a0 - band) / (a0 - a1)
                } else {
                    0.0
                };
                Some(t0 + frac.clamp(0.0, 1.0) * (t1 - t0))
            }
        };
        self.idx
    }
}

/// Accumulates indices of P error signals and a two-channel control signal, sample by sample.
#[derive(Debug, Clone)]
pub struct IndexAccumulator<const P: usize> {
    errors: [ErrorAcc; P],
    prev: Option<(f64, [f64; P], [f64; 2])>,
    control: ControlIndices,
    t_first: Option<f64>,
    /// The high-pass filter, built at the second sample (from the step), and the last
    /// filtered values.
    hp: Option<(HighPass, [f64; 2])>,
    /// ∫ (H u)² dt, summed over the wheels (∫ u² dt is the effort).
    hf_power: f64,
}

impl<const P: usize> Default for IndexAccumulator<P> {
    fn default() -> Self {
        IndexAccumulator {
            errors: [ErrorAcc::default(); P],
            prev: None,
            control: ControlIndices::default(),
            t_first: None,
            hp: None,
            hf_power: 0.0,
        }
    }
}

impl<const P: usize> IndexAccumulator<P> {
    /// An empty accumulator.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// [`IndexAccumulator::push`] of the errors alone, for an accumulator whose control
    /// indices are not read (they stay as if every u were zero, but for the high-pass filter,
    /// which is not built). The error indices are the same bits either way.
    #[inline]
    pub(crate) fn push_errors(&mut self, t: f64, e: &[f64; P]) {
        self.push_error_channels(t, e);
        self.prev = Some((t, *e, [0.0; 2]));
    }

    /// The error part of a sample, before `prev` moves on to it.
    #[inline]
    fn push_error_channels(&mut self, t: f64, e: &[f64; P]) {
        self.t_first.get_or_insert(t);
        for (i, acc) in self.errors.iter_mut().enumerate() {
            acc.push(t, e[i], self.prev.map(|(t0, e0, _)| (t0, e0[i])));
        }
    }

    /// Adds the sample at time t (strictly after the previous one) with errors e and control u.
    pub fn push(&mut self, t: f64, e: &[f64; P], u: &[f64; 2]) {
        self.push_error_channels(t, e);
        let c = &mut self.control;
        c.peak_torque = c.peak_torque.max(u[0].abs()).max(u[1].abs());
        if let Some((t0, _, u0)) = self.prev {
            let h = t - t0;
            let sq = |v: &[f64; 2]| v[0] * v[0] + v[1] * v[1];
            c.effort += 0.5 * h * (sq(&u0) + sq(u));
            // Until `finish`, `chattering` holds the total variation.
            c.chattering += (u[0] - u0[0]).abs() + (u[1] - u0[1]).abs();
            if self.hp.is_none()
                && let Some(f) = HighPass::new(h, &u0)
            {
                self.hp = Some((f, [0.0; 2]));
            }
            if let Some((f, last)) = &mut self.hp {
                let y = [f.step(0, u[0]), f.step(1, u[1])];
                self.hf_power += 0.5 * h * (sq(last) + sq(&y));
                *last = y;
            }
        }
        self.prev = Some((t, *e, *u));
    }

    /// The indices of everything pushed so far.
    #[must_use]
    pub fn finish(&self) -> ([ErrorIndices; P], ControlIndices) {
        let errors = self.errors.map(ErrorAcc::finish);
        let mut control = self.control;
        let duration = match (self.t_first, self.prev) {
            (Some(t0), Some((t1, _, _))) => t1 - t0,
            _ => 0.0,
        };
        control.chattering = if duration > 0.0 {
            control.chattering / duration
        } else {
            0.0
        };
        control.hf_share = (self.hp.is_some() && control.effort > 0.0)
            .then(|| (self.hf_power / control.effort).clamp(0.0, 1.0));
        (errors, control)
    }
}

/// The indices of one sampled error signal e(t_k) (times strictly increasing).
#[must_use]
pub fn error_indices(t: &[f64], e: &[f64]) -> ErrorIndices {
    let mut acc = IndexAccumulator::<1>::new();
    for (&ti, &ei) in t.iter().zip(e) {
        acc.push(ti, &[ei], &[0.0, 0.0]);
    }
    acc.finish().0[0]
}

/// `new` where `on` is set, `old` elsewhere; `new` everywhere when `ALL` (the caller knows
/// every lane is set).
#[inline(always)]
fn keep<const ALL: bool>(on: Mask, new: Pack, old: Pack) -> Pack {
    if ALL { new } else { on.select(new, old) }
}

/// The channels of a [`LaneIndices`].
const P: usize = 3;

/// [`IndexAccumulator`] for [`PACK`] runs at once, lane by lane (for the lane engine
/// `sim::lanes`). Each lane performs the operations of the scalar accumulator in the same
/// order, so [`LaneIndices::lane`] gives the scalar accumulator's bits; the one rare branch
/// (building the high-pass filter) is taken lane by lane. Three channels, as both
/// accumulators of a run have.
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneIndices {
    itse: [Pack; P],
    itae: [Pack; P],
    ise: [Pack; P],
    iae: [Pack; P],
    peak: [Pack; P],
    /// The last sample above the band (t, |e|), if any.
    last: [Mask; P],
    last_t: [Pack; P],
    last_a: [Pack; P],
    /// The first sample back in the band after it, if any.
    after: [Mask; P],
    after_t: [Pack; P],
    after_a: [Pack; P],
    /// Whether a sample has been taken (the scalar `prev.is_some()`), and that sample.
    pushed: Mask,
    t_first: Pack,
    prev_t: Pack,
    prev_e: [Pack; P],
    /// t·e², t·|e|, e² and |e| of the previous sample, the left ends of the trapezoids (the
    /// scalar accumulator computes them again from (t0, e0): the same products, the same bits).
    prev_te2: [Pack; P],
    prev_ta: [Pack; P],
    prev_e2: [Pack; P],
    prev_a: [Pack; P],
    prev_u: [Pack; 2],
    peak_torque: Pack,
    effort: Pack,
    variation: Pack,
    hf_power: Pack,
    /// The high-pass filter of each lane, once built: coefficients, states, last outputs.
    hp_ready: Mask,
    hp_b: [Pack; 3],
    hp_a: [Pack; 2],
    hp_state: [[Pack; 4]; 2],
    hp_last: [Pack; 2],
}

impl LaneIndices {
    /// Which lanes have taken a sample.
    #[inline(always)]
    pub(crate) fn pushed(&self) -> Mask {
        self.pushed
    }

    /// Starts lane `l` afresh, as a new scalar accumulator.
    pub(crate) fn reset(&mut self, l: usize) {
        let packs = [
            &mut self.itse,
            &mut self.itae,
            &mut self.ise,
            &mut self.iae,
            &mut self.peak,
            &mut self.last_t,
            &mut self.last_a,
            &mut self.after_t,
            &mut self.after_a,
            &mut self.prev_e,
            &mut self.prev_te2,
            &mut self.prev_ta,
            &mut self.prev_e2,
            &mut self.prev_a,
        ];
        for field in packs {
            for v in field.iter_mut() {
                v[l] = 0.0;
            }
        }
        for m in self.last.iter_mut().chain(self.after.iter_mut()) {
            m.set(l, false);
        }
        let singles = [
            &mut self.t_first,
            &mut self.prev_t,
            &mut self.peak_torque,
            &mut self.effort,
            &mut self.variation,
            &mut self.hf_power,
        ];
        for v in singles {
            v[l] = 0.0;
        }
        let small = self
            .prev_u
            .iter_mut()
            .chain(&mut self.hp_b)
            .chain(&mut self.hp_a);
        for v in small
            .chain(&mut self.hp_last)
            .chain(self.hp_state.iter_mut().flatten())
        {
            v[l] = 0.0;
        }
        self.pushed.set(l, false);
        self.hp_ready.set(l, false);
    }

    /// [`IndexAccumulator::push`] in every lane: errors `e`, and the control `u` when given
    /// (without, the control part is left as it is, as for an accumulator of estimation errors
    /// whose control indices are not read).
    #[inline(always)]
    pub(crate) fn push(&mut self, t: Pack, e: &[Pack; P], u: Option<&[Pack; 2]>) {
        let on = self.pushed;
        let h = t - self.prev_t;
        // After a run's first sample every lane has a previous one, and the selects that
        // keep a lane's sums until then are left out.
        if on.all() {
            unrolled!(i in [0, 1, 2] {
                self.push_channel::<true>(i, t, e[i], on);
            });
        } else {
            unrolled!(i in [0, 1, 2] {
                self.push_channel::<false>(i, t, e[i], on);
            });
        }
        if let Some(u) = u {
            if (on & self.hp_ready).all() {
                self.push_control::<true>(t, h, u);
            } else {
                self.push_control::<false>(t, h, u);
            }
        }
        self.t_first = on.select(self.t_first, t);
        self.prev_t = t;
        self.pushed = Mask::splat(true);
        self.prev_e = *e;
    }

    /// `ErrorAcc::push` of channel i in every lane.
    #[inline(always)]
    fn push_channel<const ALL: bool>(&mut self, i: usize, t: Pack, ei: Pack, on: Mask) {
        let h = t - self.prev_t;
        let a = ei.abs();
        let (te2, ta, e2) = (t * ei * ei, t * a, ei * ei);
        let itse = self.itse[i] + 0.5 * h * (self.prev_te2[i] + te2);
        let itae = self.itae[i] + 0.5 * h * (self.prev_ta[i] + ta);
        let ise = self.ise[i] + 0.5 * h * (self.prev_e2[i] + e2);
        let iae = self.iae[i] + 0.5 * h * (self.prev_a[i] + a);
        (
            self.prev_te2[i],
            self.prev_ta[i],
            self.prev_e2[i],
            self.prev_a[i],
        ) = (te2, ta, e2, a);
        self.itse[i] = keep::<ALL>(on, itse, self.itse[i]);
        self.itae[i] = keep::<ALL>(on, itae, self.itae[i]);
        self.ise[i] = keep::<ALL>(on, ise, self.ise[i]);
        self.iae[i] = keep::<ALL>(on, iae, self.iae[i]);
        // `f64::max` for the finite, non-negative values a run's samples have.
        let peak = a.gt(self.peak[i]).select(a, self.peak[i]);
        self.peak[i] = peak;
        let over = a.gt(SETTLING_FRACTION * peak);
        let back = !over & self.last[i] & !self.after[i];
        self.last[i] = self.last[i] | over;
        self.last_t[i] = over.select(t, self.last_t[i]);
        self.last_a[i] = over.select(a, self.last_a[i]);
        self.after[i] = !over & (self.after[i] | back);
        self.after_t[i] = back.select(t, self.after_t[i]);
        self.after_a[i] = back.select(a, self.after_a[i]);
    }

    /// The control part of [`IndexAccumulator::push`], before the previous sample moves on.
    #[inline(always)]
    fn push_control<const ALL: bool>(&mut self, t: Pack, h: Pack, u: &[Pack; 2]) {
        let sq = |a: Pack, b: Pack| a * a + b * b;
        let [u0, u1] = *u;
        let [p0, p1] = self.prev_u;
        let on = self.pushed;
        self.peak_torque = self.peak_torque.max(u0.abs()).max(u1.abs());
        let effort = self.effort + 0.5 * h * (sq(p0, p1) + sq(u0, u1));
        let variation = self.variation + ((u0 - p0).abs() + (u1 - p1).abs());
        self.effort = keep::<ALL>(on, effort, self.effort);
        self.variation = keep::<ALL>(on, variation, self.variation);
        // The filter is built at the first pair of samples whose step it can represent.
        if !ALL && (on & !self.hp_ready).any() {
            self.build_filters(t);
        }
        let on = on & self.hp_ready;
        let (b, a) = (self.hp_b, self.hp_a);
        let mut y = [Pack::default(); 2];
        unrolled!(wheel in [0, 1] {
            let [x1, x2, y1, y2] = self.hp_state[wheel];
            let x = u[wheel];
            y[wheel] = b[0] * x + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
            let next = [x, x1, y[wheel], y1];
            unrolled!(j in [0, 1, 2, 3] {
                self.hp_state[wheel][j] = keep::<ALL>(on, next[j], self.hp_state[wheel][j]);
            });
        });
        let [l0, l1] = self.hp_last;
        let hf = self.hf_power + 0.5 * h * (sq(l0, l1) + sq(y[0], y[1]));
        self.hf_power = keep::<ALL>(on, hf, self.hf_power);
        unrolled!(wheel in [0, 1] {
            self.hp_last[wheel] = keep::<ALL>(on, y[wheel], self.hp_last[wheel]);
        });
        self.prev_u = *u;
    }

    /// Builds the high-pass filter of each lane that has a previous sample and none yet.
    #[cold]
    #[inline(never)]
    fn build_filters(&mut self, t: Pack) {
        for l in 0..PACK {
            if !self.pushed.get(l) || self.hp_ready.get(l) {
                continue;
            }
            let u0 = [self.prev_u[0][l], self.prev_u[1][l]];
            if let Some(f) = HighPass::new(t[l] - self.prev_t[l], &u0) {
                self.hp_ready.set(l, true);
                for (dst, v) in self.hp_b.iter_mut().zip(f.b) {
                    dst[l] = v;
                }
                for (dst, v) in self.hp_a.iter_mut().zip(f.a) {
                    dst[l] = v;
                }
                for last in &mut self.hp_last {
                    last[l] = 0.0;
                }
                for (wheel, state) in self.hp_state.iter_mut().enumerate() {
                    for (dst, v) in state.iter_mut().zip(f.state[wheel]) {
                        dst[l] = v;
                    }
                }
            }
        }
    }

    /// Lane `l` as the scalar accumulator that took the same samples.
    pub(crate) fn lane(&self, l: usize) -> IndexAccumulator<P> {
        let errors = std::array::from_fn(|i| ErrorAcc {
            idx: ErrorIndices {
                itse: self.itse[i][l],
                itae: self.itae[i][l],
                ise: self.ise[i][l],
                iae: self.iae[i][l],
                settling_time: None,
                peak: self.peak[i][l],
            },
            last_exceed: self.last[i]
                .get(l)
                .then_some((self.last_t[i][l], self.last_a[i][l])),
            after_exceed: self.after[i]
                .get(l)
                .then_some((self.after_t[i][l], self.after_a[i][l])),
        });
        let pushed = self.pushed.get(l);
        let hp = self.hp_ready.get(l).then(|| {
            (
                HighPass {
                    b: self.hp_b.map(|v| v[l]),
                    a: self.hp_a.map(|v| v[l]),
                    state: self.hp_state.map(|s| s.map(|v| v[l])),
                },
                self.hp_last.map(|v| v[l]),
            )
        });
        IndexAccumulator {
            errors,
            prev: pushed.then(|| {
                (
                    self.prev_t[l],
                    self.prev_e.map(|v| v[l]),
                    self.prev_u.map(|v| v[l]),
                )
            }),
            control: ControlIndices {
                peak_torque: self.peak_torque[l],
                effort: self.effort[l],
                chattering: self.variation[l],
                hf_share: None,
            },
            t_first: pushed.then_some(self.t_first[l]),
            hp,
            hf_power: self.hf_power[l],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settling_time_of_a_late_bump() {
        // e = 1 at t = 0, decays to 0, then a bump of 0.5 at t = 3 s: settles after the bump.
        let t: Vec<f64> = (0..=500).map(|k| k as f64 * 0.01).collect();
        let e: Vec<f64> = t
            .iter()
            .map(|&t| (-5.0 * t).exp() + if (3.0..3.1).contains(&t) { 0.5 } else { 0.0 })
            .collect();
        let st = error_indices(&t, &e).settling_time.expect("settles");
        assert!((3.09..=3.1).contains(&st), "{st}");
    }

    #[test]
    fn never_settling_is_none_and_zero_is_settled() {
        let t = [0.0, 1.0, 2.0];
        assert_eq!(error_indices(&t, &[1.0, -1.0, 1.0]).settling_time, None);
        assert_eq!(error_indices(&t, &[0.0, 0.0, 0.0]).settling_time, Some(0.0));
    }

    #[test]
    fn control_indices() {
        let mut acc = IndexAccumulator::<1>::new();
        acc.push(0.0, &[0.0], &[1.0, 0.0]);
        acc.push(1.0, &[0.0], &[-1.0, 2.0]);
        acc.push(2.0, &[0.0], &[-1.0, 2.0]);
        let (_, c) = acc.finish();
        assert_eq!(c.peak_torque, 2.0);
        // Trapezoid of |u|²: (1 + 5)/2 + 5 = 8; variation 2 + 2 = 4 over 2 s.
        assert!((c.effort - 8.0).abs() < 1e-12 && (c.chattering - 2.0).abs() < 1e-12);
    }
}
