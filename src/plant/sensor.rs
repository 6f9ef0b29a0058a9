//! The sensors of the outputs x1, x3, x5: y = quantise(C·x + bias + noise).
//!
//! Per output: a constant `bias`, a Gaussian `noise` of standard deviation σ drawn once per
//! controller tick, and a resolution `quantum` q: quantise(v) = q·round(v/q) with ties away
//! from zero (q = 0: none). An encoder of N counts per wheel revolution gives q = 2π·r/N on
//! x1. The noise comes from a ChaCha8 generator seeded from the scenario's `seed` and a
//! stream number (a Monte-Carlo sample's index), so a run is reproducible on any number of
//! threads and every sample has its own stream. Three numbers are drawn per tick (x1, x3, x5,
//! in that order), whatever the σ, so the streams of two settings line up.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result};
use crate::plant::model::{OUTPUTS, Output, State};

/// The sensor model of the three outputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorSpec {
    /// Standard deviation of the noise per tick [m, rad, rad].
    pub noise: [f64; 3],
    /// Constant offset [m, rad, rad].
    pub bias: [f64; 3],
    /// Resolution [m, rad, rad]; 0 for none.
    pub quantum: [f64; 3],
    /// The generator's seed.
    pub seed: u64,
}

/// SplitMix64 of (seed, stream): one well-mixed seed per stream.
fn mix(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// q·round(v/q), ties away from zero; v itself for q = 0.
#[inline]
#[must_use]
pub fn quantise(v: f64, q: f64) -> f64 {
    if q > 0.0 { q * (v / q).round() } else { v }
}

impl SensorSpec {
    /// Checks every number: finite, σ ≥ 0, q ≥ 0.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field and entry (`noise[1]`, …).
    pub fn validate(&self) -> Result<()> {
        for (name, values, nonneg) in [
            ("noise", self.noise, true),
            ("bias", self.bias, false),
            ("quantum", self.quantum, true),
        ] {
            for (i, v) in values.iter().enumerate() {
                if !v.is_finite() || (nonneg && *v < 0.0) {
                    let rule = if nonneg { "finite and >= 0" } else { "finite" };
                    return Err(Error::input(
                        format!("{name}[{i}]"),
                        format!("{v:?} must be {rule}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether the sensors are perfect.
    #[must_use]
    pub fn is_ideal(&self) -> bool {
        self.noise == [0.0; 3] && self.bias == [0.0; 3] && self.quantum == [0.0; 3]
    }

    /// The sensors of one run, their noise drawn from stream `stream`.
    #[must_use]
    pub fn sensor(&self, stream: u64) -> Sensor {
        Sensor {
            spec: *self,
            rng: ChaCha8Rng::seed_from_u64(mix(self.seed, stream)),
        }
    }
}

/// The sensors of one run: the model and its noise generator.
#[derive(Debug, Clone)]
pub struct Sensor {
    spec: SensorSpec,
    rng: ChaCha8Rng,
}

impl Sensor {
    /// One reading of y at state x: three noise draws, then bias, then quantisation.
    pub fn read(&mut self, x: &State) -> Output {
        let s = &self.spec;
        Output::from_fn(|i, _| {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            quantise(x[OUTPUTS[i]] + s.bias[i] + s.noise[i] * n, s.quantum[i])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_ties_away_from_zero() {
        assert_eq!(quantise(0.25, 0.5), 0.5);
        assert_eq!(quantise(-0.25, 0.5), -0.5);
        assert_eq!(quantise(0.24, 0.5), 0.0);
        assert_eq!(quantise(0.123, 0.0), 0.123);
    }

    #[test]
    fn bias_and_quantum_act_on_the_reading_and_streams_differ() {
        let spec = SensorSpec {
            noise: [0.0; 3],
            bias: [0.0, 0.01, 0.0],
            quantum: [0.001, 0.0, 0.0],
            seed: 7,
        };
        let x = State::new(0.12345, 0.0, 0.2, 0.0, 0.3, 0.0);
        let y = spec.sensor(0).read(&x);
        assert_eq!(y[0], 0.123);
        assert!((y[1] - 0.21).abs() < 1e-15 && y[2] == 0.3);
        let noisy = SensorSpec {
            noise: [1e-3; 3],
            ..spec
        };
        let (a, b) = (noisy.sensor(0).read(&x), noisy.sensor(1).read(&x));
        assert_ne!(a, b, "two streams give two readings");
        assert_eq!(a, noisy.sensor(0).read(&x), "one stream gives one reading");
        assert!(
            SensorSpec {
                noise: [-1.0, 0.0, 0.0],
                ..spec
            }
            .validate()
            .is_err()
        );
    }
}
