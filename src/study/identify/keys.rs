//! The keys `twip identify` fits (`--free`): Table 1 parameters, the sensors' biases and the
//! delay, in the sweep's key syntax.

use crate::error::{Error, Result};
use crate::plant::actuator::{ACTUATOR_KEYS, ActuatorSpec};
use crate::plant::params::PARAM_NAMES;

/// A key `twip identify` fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FreeKey {
    /// A Table 1 parameter, by its index in [`PARAM_NAMES`] (`plant.l`, or `l`).
    Plant(usize),
    /// The bias of output i (`sensor.bias[1]`: the pitch reading's).
    Bias(usize),
    /// An `[actuator]` key, by its index in [`ACTUATOR_KEYS`] (`actuator.back_emf`).
    Actuator(usize),
    /// The delay from a tick to its command at the wheels (`sampling.delay`), in whole steps
    /// of dt.
    Delay,
}

impl FreeKey {
    /// The key of `text`: a Table 1 name (`l`), `plant.NAME`, `actuator.NAME`,
    /// `sensor.bias[I]` or `sampling.delay`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--free`) for anything else, naming what is accepted.
    pub fn parse(text: &str) -> Result<FreeKey> {
        let t = text.trim();
        let name = t.strip_prefix("plant.").unwrap_or(t);
        if let Some(i) = PARAM_NAMES.iter().position(|n| *n == name) {
            return Ok(FreeKey::Plant(i));
        }
        if t == "sampling.delay" {
            return Ok(FreeKey::Delay);
        }
        if let Some(i) = t
            .strip_prefix("actuator.")
            .and_then(|n| ACTUATOR_KEYS.iter().position(|k| *k == n))
        {
            return Ok(FreeKey::Actuator(i));
        }
        if let Some(i) = t
            .strip_prefix("sensor.bias[")
            .and_then(|r| r.strip_suffix(']'))
            .and_then(|i| i.trim().parse::<usize>().ok())
            .filter(|i| *i < 3)
        {
            return Ok(FreeKey::Bias(i));
        }
        Err(Error::input(
            "--free",
            format!(
                "`{t}` is not a key identify fits: a Table 1 parameter ({} or plant.NAME), \
                 actuator.NAME ({}), sensor.bias[0..2] or sampling.delay",
                PARAM_NAMES.join(", "),
                ACTUATOR_KEYS.join(", ")
            ),
        ))
    }

    /// Refuses an actuator key without a guess > 0 in `actuator` to start its fit from (the
    /// fit scales the guess); every other key passes.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--free`) naming the key.
    pub fn check_guess(self, actuator: &ActuatorSpec) -> Result<()> {
        let FreeKey::Actuator(a) = self else {
            return Ok(());
        };
        let guess = actuator.value_of(ACTUATOR_KEYS[a]);
        if guess.is_some_and(|g| g > 0.0 && g.is_finite()) {
            return Ok(());
        }
        Err(Error::input(
            "--free",
            format!(
                "{} has no guess to start from ({}): give it a value > 0 in the scenario's \
                 [actuator] table (the fit scales it)",
                self.canonical(),
                guess.map_or("not given".to_string(), |g| format!("{g:?}"))
            ),
        ))
    }

    /// The canonical key (`plant.l`, `sensor.bias[1]`, `sampling.delay`).
    #[must_use]
    pub fn canonical(self) -> String {
        match self {
            FreeKey::Plant(i) => format!("plant.{}", PARAM_NAMES[i]),
            FreeKey::Bias(i) => format!("sensor.bias[{i}]"),
            FreeKey::Actuator(i) => format!("actuator.{}", ACTUATOR_KEYS[i]),
            FreeKey::Delay => "sampling.delay".into(),
        }
    }

    /// The keys of `texts`, each a key or a comma-separated list of them (blanks skipped),
    /// each key once.
    ///
    /// # Errors
    /// As [`FreeKey::parse`]; a key named twice (in any spelling); no key at all.
    pub fn parse_all<S: AsRef<str>>(texts: &[S]) -> Result<Vec<FreeKey>> {
        let mut keys: Vec<FreeKey> = Vec::new();
        let items = texts.iter().flat_map(|t| t.as_ref().split(','));
        for t in items.filter(|t| !t.trim().is_empty()) {
            let k = FreeKey::parse(t)?;
            if keys.contains(&k) {
                return Err(Error::input(
                    "--free",
                    format!("{} is named twice", k.canonical()),
                ));
            }
            keys.push(k);
        }
        if keys.is_empty() {
            return Err(Error::input("--free", "names no key to fit"));
        }
        Ok(keys)
    }
}
