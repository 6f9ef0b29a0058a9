//! The Monte-Carlo draws of a sweep: each sample's factors on Table 1's parameters and on
//! perturbed keys ([`MonteCarlo::draw`]), from a stream of its own (seed, index).

use rand::SeedableRng;
use rand_distr::{Distribution, Normal, Uniform};

use crate::error::{Error, Result};
use crate::plant::params::{PARAM_COUNT, ParamMask};

/// The distribution of a Monte-Carlo factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spread {
    /// factor = 1 + w·U(−1, 1), 0 < w < 1.
    Uniform(f64),
    /// factor = 1 + σ·N(0, 1), 0 < σ ≤ 0.3, redrawn while the factor is below 0.05.
    Normal(f64),
}

impl Spread {
    /// Parses `uniform:W` or `normal:SIGMA`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for another form or a width out of range.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| Error::input(format!("spread {spec}"), why.to_string());
        let (kind, w) = spec
            .split_once(':')
            .ok_or_else(|| bad("expected uniform:W or normal:SIGMA"))?;
        let w: f64 = w
            .trim()
            .parse()
            .map_err(|_| bad("the width is not a number"))?;
        match kind.trim() {
            "uniform" if w > 0.0 && w < 1.0 => Ok(Spread::Uniform(w)),
            "normal" if w > 0.0 && w <= 0.3 => Ok(Spread::Normal(w)),
            "uniform" => Err(bad("W must lie in (0, 1)")),
            "normal" => Err(bad("SIGMA must lie in (0, 0.3]")),
            _ => Err(bad("the distribution is uniform or normal")),
        }
    }

    /// Draws a factor for each slot of `out` whose `on` is set, in order, from `rng`.
    fn fill(self, rng: &mut impl rand::Rng, out: &mut [f64], on: &[bool]) -> Result<()> {
        match self {
            Spread::Uniform(w) => {
                let d = Uniform::new_inclusive(-1.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("uniform distribution: {e}")))?;
                for (fi, _) in out.iter_mut().zip(on).filter(|(_, on)| **on) {
                    *fi = 1.0 + w * d.sample(rng);
                }
            }
            Spread::Normal(s) => {
                let d = Normal::new(0.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("normal distribution: {e}")))?;
                for (fi, _) in out.iter_mut().zip(on).filter(|(_, on)| **on) {
                    *fi = loop {
                        let v = 1.0 + s * d.sample(rng);
                        if v >= 0.05 {
                            break v;
                        }
                    };
                }
            }
        }
        Ok(())
    }
}

/// Monte-Carlo sampling of the plant parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarlo {
    /// The number of samples.
    pub samples: usize,
    /// The factor distribution.
    pub spread: Spread,
    /// The base seed.
    pub seed: u64,
    /// Which parameters are perturbed; default all but g.
    pub parameters: ParamMask,
}

/// A mix of the seed and the sample index (SplitMix64), so each sample has its own stream.
fn sample_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl MonteCarlo {
    /// Sample `index`'s draws: the factors of Table 1's parameters (1 for those not
    /// perturbed), and those of `keys` scenario keys (`--perturb` with key paths) from a
    /// stream of their own, so that the parameters' factors do not depend on the keys.
    ///
    /// # Errors
    /// [`Error::Numerical`] if the distribution cannot be built (not for parsed spreads).
    pub fn draw(&self, index: usize, keys: usize) -> Result<([f64; PARAM_COUNT], Vec<f64>)> {
        let mut params = [1.0; PARAM_COUNT];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sample_seed(self.seed, index));
        self.spread
            .fill(&mut rng, &mut params, &self.parameters.as_array())?;
        let mut key_factors = vec![1.0; keys];
        if keys > 0 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sample_seed(
                self.seed ^ 0x6b65_7973_5f73_616c, // "keys_sal": another stream of the same seed
                index,
            ));
            self.spread
                .fill(&mut rng, &mut key_factors, &vec![true; keys])?;
        }
        Ok((params, key_factors))
    }
}
