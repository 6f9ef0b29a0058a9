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
    /// A gyro's bias on the pitch rate (`sensor.pitch_rate_bias`) \[rad/s\].
    RateBias,
    /// The time constant of a first-order lag on the pitch reading (`sensor.pitch_lag`) \[s\]:
    /// a firmware's filtered tilt.
    PitchLag,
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
        if t == "sensor.pitch_rate_bias" {
            return Ok(FreeKey::RateBias);
        }
        if t == "sensor.pitch_lag" {
            return Ok(FreeKey::PitchLag);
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
            "free",
            format!(
                "`{t}` is not a key identify fits: a Table 1 parameter ({} or plant.NAME), \
                 actuator.NAME ({}), sensor.bias[0..2], sensor.pitch_rate_bias, sensor.pitch_lag or sampling.delay",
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
            "free",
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
            FreeKey::RateBias => "sensor.pitch_rate_bias".into(),
            FreeKey::PitchLag => "sensor.pitch_lag".into(),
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
                    "free",
                    format!("{} is named twice", k.canonical()),
                ));
            }
            keys.push(k);
        }
        if keys.is_empty() {
            return Err(Error::input("free", "names no key to fit"));
        }
        Ok(keys)
    }

    /// The bounds of `text`: `KEY=LOW:HIGH,…` (either end may be left out: `plant.l=0.01:`),
    /// each key one of `free`, each in the key's units.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--bounds`) naming the entry: not KEY=LOW:HIGH, a key that is
    /// not free (or the delay), a bound that is not a number, LOW ≥ HIGH, a key bounded twice.
    pub fn parse_bounds(text: &str, free: &[FreeKey]) -> Result<Vec<Bound>> {
        let bad = |why: String| Error::input("bounds", why);
        let mut out: Vec<Bound> = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, range) = item
                .split_once('=')
                .and_then(|(k, r)| r.split_once(':').map(|(lo, hi)| (k, (lo, hi))))
                .ok_or_else(|| bad(format!("`{item}` is not KEY=LOW:HIGH")))?;
            let key =
                FreeKey::parse(key).map_err(|_| bad(format!("`{item}`: `{key}` is not a key")))?;
            if !free.contains(&key) || key == FreeKey::Delay {
                return Err(bad(format!(
                    "`{item}`: {} is not a continuous key among the `free` ones",
                    key.canonical()
                )));
            }
            let end = |s: &str, none: f64| -> Result<f64> {
                let s = s.trim();
                if s.is_empty() {
                    return Ok(none);
                }
                s.parse::<f64>()
                    .ok()
                    .filter(|v| !v.is_nan())
                    .ok_or_else(|| bad(format!("`{item}`: `{s}` is not a number")))
            };
            let (low, high) = (
                end(range.0, f64::NEG_INFINITY)?,
                end(range.1, f64::INFINITY)?,
            );
            if low >= high {
                return Err(bad(format!("`{item}`: the low end must be below the high")));
            }
            if out.iter().any(|b| b.key == key) {
                return Err(bad(format!("{} is bounded twice", key.canonical())));
            }
            out.push(Bound { key, low, high });
        }
        Ok(out)
    }
}

/// A free key's bounds (`--bounds`), in its units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The key.
    pub key: FreeKey,
    /// The least value.
    pub low: f64,
    /// The greatest value.
    pub high: f64,
}
