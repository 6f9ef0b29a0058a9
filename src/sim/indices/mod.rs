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

/// The three outputs y = (x1, x3, x5) by name: indices into [`crate::sim::run::RunSummary`]'s
/// `outputs`, and into every ITSE or ITAE triple made from them (`itse[PITCH]`).
pub mod output {
    /// x1, the wheels' position.
    pub const POSITION: usize = 0;
    /// x3, the pitch θ.
    pub const PITCH: usize = 1;
    /// x5, the yaw ψ.
    pub const YAW: usize = 2;
}

use serde::Serialize;

mod lanes;

pub(crate) use lanes::LaneIndices;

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
    #[inline(always)]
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

    /// The error part of a sample, before `prev` moves on to it.
    #[inline(always)]
    fn push_error_channels(&mut self, t: f64, e: &[f64; P]) {
        self.t_first.get_or_insert(t);
        for (i, acc) in self.errors.iter_mut().enumerate() {
            acc.push(t, e[i], self.prev.map(|(t0, e0, _)| (t0, e0[i])));
        }
    }

    /// Adds the sample at time t (strictly after the previous one) with errors e and control u.
    #[inline(always)]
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
