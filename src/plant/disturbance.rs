//! Disturbance torques added to the wheel torques: T_L = u_L + d_L(t), T_R = u_R + d_R(t)
//! (docs/reproduction.md §6).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::lti::pack::Pack;
use crate::plant::model::Input;
use crate::plant::trig::{TrigPacks, sincos_pack_medium};

/// The waveform of one disturbance term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Waveform {
    /// d(t) = amplitude.
    Constant,
    /// d(t) = amplitude·sin(frequency·t + phase).
    Sine,
    /// d(t) = amplitude·cos(frequency·t + phase).
    Cosine,
}

/// One term of a wheel's disturbance, active for start ≤ t < stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    /// The waveform.
    pub waveform: Waveform,
    /// Amplitude (the value, for a constant) [N·m].
    pub amplitude: f64,
    /// Angular frequency ω [rad/s] (sine and cosine).
    pub frequency: f64,
    /// Phase φ \[rad\] (sine and cosine).
    pub phase: f64,
    /// Time the term switches on \[s\].
    pub start: f64,
    /// Time the term switches off \[s\]; `f64::INFINITY` for never.
    pub stop: f64,
}

impl Term {
    /// A constant `value` [N·m] on start ≤ t < stop.
    #[must_use]
    pub fn constant(value: f64, start: f64, stop: f64) -> Self {
        Term {
            waveform: Waveform::Constant,
            amplitude: value,
            frequency: 0.0,
            phase: 0.0,
            start,
            stop,
        }
    }

    /// amplitude·sin(ω·t + φ) for all t ≥ 0.
    #[must_use]
    pub fn sine(amplitude: f64, omega: f64, phase: f64) -> Self {
        Term {
            waveform: Waveform::Sine,
            amplitude,
            frequency: omega,
            phase,
            start: 0.0,
            stop: f64::INFINITY,
        }
    }

    /// amplitude·cos(ω·t + φ) for all t ≥ 0.
    #[must_use]
    pub fn cosine(amplitude: f64, omega: f64, phase: f64) -> Self {
        Term {
            waveform: Waveform::Cosine,
            ..Term::sine(amplitude, omega, phase)
        }
    }

    /// The term's value at time t [N·m].
    #[inline]
    #[must_use]
    pub fn value(&self, t: f64) -> f64 {
        self.value_sharing(t, &mut SinCos::default())
    }

    /// [`Term::value`], taking sin and cos of ω·t + φ from `last` when a term before it had
    /// the same argument (and leaving them there for the next).
    #[inline]
    fn value_sharing(&self, t: f64, last: &mut SinCos) -> f64 {
        if t < self.start || t >= self.stop {
            return 0.0;
        }
        if self.waveform == Waveform::Constant {
            return self.amplitude;
        }
        let (sin, cos) = last.of(self.frequency * t + self.phase);
        match self.waveform {
            Waveform::Sine => self.amplitude * sin,
            _ => self.amplitude * cos,
        }
    }

    /// Checks that every number is finite (stop may be +∞) and start ≤ stop.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("amplitude", self.amplitude),
            ("frequency", self.frequency),
            ("phase", self.phase),
            ("start", self.start),
        ] {
            if !v.is_finite() {
                return Err(Error::input(name, format!("{v:?} is not finite")));
            }
        }
        if self.stop.is_nan() || self.stop < self.start {
            return Err(Error::input(
                "stop",
                format!("{:?} must be >= start ({:?})", self.stop, self.start),
            ));
        }
        Ok(())
    }
}

/// sin and cos of the last argument a term evaluated: terms with the same ω·t + φ (the paper's
/// 0.3·sin t on one wheel and 0.3·cos t on the other) share one argument reduction.
/// `libm::sincos` gives the bits of `libm::sin` and `libm::cos` (a test checks it), so
/// sharing changes no value.
#[derive(Debug, Default)]
struct SinCos {
    last: Option<(f64, (f64, f64))>,
}

impl SinCos {
    /// (sin x, cos x), computed unless x is the last argument.
    #[inline]
    fn of(&mut self, x: f64) -> (f64, f64) {
        match self.last {
            Some((at, sc)) if at.to_bits() == x.to_bits() => sc,
            _ => {
                let sc = libm::sincos(x);
                self.last = Some((x, sc));
                sc
            }
        }
    }
}

/// The disturbance torques on both wheels, each a sum of terms.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Disturbance {
    /// Terms of d_L [N·m].
    pub left: Vec<Term>,
    /// Terms of d_R [N·m].
    pub right: Vec<Term>,
}

impl Disturbance {
    /// No disturbance.
    #[must_use]
    pub fn none() -> Self {
        Disturbance::default()
    }

    /// Whether there is no term on either wheel (d(t) = 0 for all t).
    #[inline]
    #[must_use]
    pub fn is_none(&self) -> bool {
        self.left.is_empty() && self.right.is_empty()
    }

    /// (d_L(t), d_R(t)) [N·m].
    #[inline]
    #[must_use]
    pub fn at(&self, t: f64) -> Input {
        let mut last = SinCos::default();
        let mut sum = |terms: &[Term]| {
            terms
                .iter()
                .fold(0.0, |acc, term| acc + term.value_sharing(t, &mut last))
        };
        let left = sum(&self.left);
        Input::new(left, sum(&self.right))
    }

    /// (d_L, d_R) at the eight times of `t`, each lane equal bit for bit to
    /// [`Disturbance::at`] there: the same terms summed in the same order, sin and cos by
    /// [`sincos_pack_medium`] (libm's bits, in lanes for ω·t + φ past 9π/4). A run evaluates
    /// its disturbance ahead in eights of stage times this way (`sim::run`).
    #[inline(always)]
    #[must_use]
    pub fn at_pack(&self, t: Pack, trig: &TrigPacks) -> [Pack; 2] {
        let zero = Pack::splat(0.0);
        // The last (ω, φ) and its sin and cos: terms with the same argument share them, as
        // `at` shares them (which changes no value either way).
        let mut last: Option<(u64, u64, (Pack, Pack))> = None;
        // (A loop over the wheels, not a closure called twice: a closure is compiled out of
        // line, without the instruction set of the function it is in.)
        let mut sums = [zero; 2];
        for (acc, terms) in sums.iter_mut().zip([&self.left, &self.right]) {
            for term in terms {
                let value = match term.waveform {
                    Waveform::Constant => Pack::splat(term.amplitude),
                    waveform => {
                        let key = (term.frequency.to_bits(), term.phase.to_bits());
                        let (sin, cos) = match last {
                            Some((f, p, sc)) if (f, p) == key => sc,
                            _ => {
                                let sc = sincos_pack_medium(term.frequency * t + term.phase, trig);
                                last = Some((key.0, key.1, sc));
                                sc
                            }
                        };
                        term.amplitude * if waveform == Waveform::Sine { sin } else { cos }
                    }
                };
                let off = t.lt(Pack::splat(term.start)) | t.ge(Pack::splat(term.stop));
                *acc += off.select(zero, value);
            }
        }
        sums
    }

    /// Validates every term.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the wheel, the term's index and the field.
    pub fn validate(&self) -> Result<()> {
        for (wheel, terms) in [("left", &self.left), ("right", &self.right)] {
            for (i, term) in terms.iter().enumerate() {
                term.validate().map_err(|e| match e {
                    Error::InvalidInput { what, why } => {
                        Error::input(format!("{wheel}[{i}].{what}"), why)
                    }
                    other => other,
                })?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_is_on_in_its_window_only() {
        let d = Term::constant(0.3, 10.0, 30.0);
        assert_eq!(
            [
                d.value(9.999),
                d.value(10.0),
                d.value(29.999),
                d.value(30.0)
            ],
            [0.0, 0.3, 0.3, 0.0]
        );
    }

    /// `at_pack` is `at` in every lane: the paper's sin/cos pair (one shared argument), a
    /// windowed constant, a term with its own ω and φ, and a window that closes mid-run, at
    /// the stage times of a 1 ms run over 120 s and at times straddling the windows' edges.
    #[test]
    fn at_pack_is_at_in_every_lane_bit_for_bit() {
        let dist = Disturbance {
            left: vec![
                Term::sine(0.3, 1.0, 0.0),
                Term::constant(-0.2, 10.0, 30.0),
                Term {
                    stop: 80.0,
                    ..Term::cosine(0.05, 7.3, 0.4)
                },
            ],
            right: vec![Term::cosine(0.3, 1.0, 0.0), Term::sine(-0.1, 2.5, -1.0)],
        };
        let trig = TrigPacks::new();
        let (dt, h) = (1e-3, 0.5e-3);
        let mut times: Vec<f64> = (0..120_000)
            .flat_map(|k| [k as f64 * dt + h, (k + 1) as f64 * dt])
            .collect();
        for edge in [10.0_f64, 30.0, 80.0] {
            for ulps in -3i64..=3 {
                times.push(f64::from_bits((edge.to_bits() as i64 + ulps) as u64));
            }
        }
        while !times.len().is_multiple_of(8) {
            times.push(0.0);
        }
        let bits = |v: f64| v.to_bits();
        let mut on = 0;
        for chunk in times.chunks_exact(8) {
            let t = Pack::from_fn(|l| chunk[l]);
            let d = dist.at_pack(t, &trig);
            for (l, &tl) in chunk.iter().enumerate() {
                let want = dist.at(tl);
                assert_eq!(
                    (bits(d[0][l]), bits(d[1][l])),
                    (bits(want[0]), bits(want[1])),
                    "t = {tl:e}"
                );
                on += usize::from(want[0] != 0.0);
            }
        }
        assert!(on > 200_000, "{on}");
    }

    #[test]
    fn paper_continuous_disturbance() {
        let dist = Disturbance {
            left: vec![Term::sine(0.3, 1.0, 0.0)],
            right: vec![Term::cosine(0.3, 1.0, 0.0)],
        };
        let d = dist.at(1.0);
        assert!((d[0] - 0.3 * 1f64.sin()).abs() < 1e-15 && (d[1] - 0.3 * 1f64.cos()).abs() < 1e-15);
    }

    /// `SinCos` rests on libm's sincos giving the bits of its sin and cos: checked over the
    /// thresholds where their small-argument shortcuts differ (2^-27·√2 and 2^-26), the
    /// reduction boundaries, and a sweep of t·ω up to 10^6.
    #[test]
    fn libm_sincos_is_libm_sin_and_cos_bit_for_bit() {
        let mut xs: Vec<f64> = [
            0.0,
            -0.0,
            1e-300,
            1.0e-8,
            f64::from_bits(0x3e46_a09e_0000_0000),
            f64::from_bits(0x3e46_a09d_ffff_ffff),
            f64::from_bits(0x3e50_0000_0000_0000),
            f64::from_bits(0x3e4f_ffff_ffff_ffff),
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            1e9,
            f64::INFINITY,
            f64::NAN,
        ]
        .to_vec();
        xs.extend((0..200_000).map(|k| (k as f64 * 5.000_37).powf(1.1) * 1e-3));
        xs.extend((0..2_000).map(|k| 1.5e-8 * (k as f64 / 1000.0)));
        let bits = |v: f64| if v.is_nan() { u64::MAX } else { v.to_bits() };
        for x in xs.iter().flat_map(|&x| [x, -x]) {
            let (s, c) = libm::sincos(x);
            assert_eq!(
                (bits(s), bits(c)),
                (bits(libm::sin(x)), bits(libm::cos(x))),
                "x = {x:e}"
            );
        }
    }

    #[test]
    fn shared_arguments_give_each_terms_own_value() {
        let dist = Disturbance {
            left: vec![
                Term::sine(0.3, 1.0, 0.0),
                Term::cosine(-0.1, 1.0, 0.0),
                Term::constant(0.05, 2.0, 4.0),
            ],
            right: vec![Term::cosine(0.3, 1.0, 0.0), Term::sine(0.2, 3.0, 0.5)],
        };
        for k in 0..5_000 {
            let t = k as f64 * 1.7e-3;
            let own = |terms: &[Term]| terms.iter().fold(0.0, |acc, term| acc + term.value(t));
            let sin = |a: f64, w: f64, p: f64| a * libm::sin(w * t + p);
            let d = dist.at(t);
            assert_eq!(d[0].to_bits(), own(&dist.left).to_bits(), "t = {t}");
            assert_eq!(d[1].to_bits(), own(&dist.right).to_bits(), "t = {t}");
            let cos = 0.3 * libm::cos(t);
            assert_eq!(
                d[1].to_bits(),
                (cos + sin(0.2, 3.0, 0.5)).to_bits(),
                "t = {t}"
            );
        }
    }

    #[test]
    fn bad_term_names_wheel_and_field() {
        let dist = Disturbance {
            left: vec![],
            right: vec![Term::sine(f64::NAN, 1.0, 0.0)],
        };
        let msg = dist.validate().unwrap_err().to_string();
        assert!(msg.contains("right[0].amplitude"), "{msg}");
    }
}
