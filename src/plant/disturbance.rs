//! Disturbance torques added to the wheel torques: T_L = u_L + d_L(t), T_R = u_R + d_R(t)
//! (docs/reproduction.md §6).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::plant::model::Input;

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
        if t < self.start || t >= self.stop {
            return 0.0;
        }
        match self.waveform {
            Waveform::Constant => self.amplitude,
            Waveform::Sine => self.amplitude * libm::sin(self.frequency * t + self.phase),
            Waveform::Cosine => self.amplitude * libm::cos(self.frequency * t + self.phase),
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
        let sum = |terms: &[Term]| terms.iter().fold(0.0, |acc, term| acc + term.value(t));
        Input::new(sum(&self.left), sum(&self.right))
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

    #[test]
    fn paper_continuous_disturbance() {
        let dist = Disturbance {
            left: vec![Term::sine(0.3, 1.0, 0.0)],
            right: vec![Term::cosine(0.3, 1.0, 0.0)],
        };
        let d = dist.at(1.0);
        assert!((d[0] - 0.3 * 1f64.sin()).abs() < 1e-15 && (d[1] - 0.3 * 1f64.cos()).abs() < 1e-15);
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
