//! An episode's start as an agent asks for it: the per-episode randomisation
//! (`randomize={...}`) and exact values (`reset(options={"params": {...}})`), by name: Table 1's
//! parameters, the delay, the sensors' noise and the drive's keys (`actuator.back_emf`).

use crate::error::{Error, Result};
use crate::plant::params::{PARAM_COUNT, PARAM_NAMES};
use crate::study::fleet::Fleet;

/// The `[actuator]` keys an episode may scale or set (`actuator.NAME`): those of the drive's
/// dynamics. The limits (`supply`, `torque_limit`, `speed_limit`, the envelope) stay the
/// scenario's: the action space is built on them.
pub const DRIVE_KEYS: [&str; 10] = [
    "gear",
    "rotor_inertia",
    "viscous_friction",
    "floor_friction",
    "coulomb_friction",
    "coulomb_speed",
    "back_emf",
    "torque_constant",
    "resistance",
    "speed_gain",
];

/// The index in [`DRIVE_KEYS`] of `actuator.NAME`, if `name` is one.
fn drive_key(name: &str) -> Option<usize> {
    let key = name.strip_prefix("actuator.")?;
    DRIVE_KEYS.iter().position(|k| *k == key)
}

/// The names an episode takes, for messages.
fn expected() -> String {
    format!(
        "one of {PARAM_NAMES:?}, delay, noise or actuator.NAME (NAME one of {})",
        DRIVE_KEYS.join(", ")
    )
}

/// Per-episode randomisation: spreads of the parameters' factors (1 + w·U(−1, 1)), the
/// largest delay (in steps of dt; uniform over 0..=max) and the noise's spread.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Randomize {
    /// The spread of each Table 1 factor, in [`PARAM_NAMES`] order.
    pub spreads: [f64; PARAM_COUNT],
    /// The largest delay, in steps of dt.
    pub delay: Option<usize>,
    /// The spread of the sensors' σ (a factor 1 + w·U(−1, 1) on all three).
    pub noise: Option<f64>,
    /// The spread of each drive key's factor, in [`DRIVE_KEYS`] order (0: not randomised).
    pub actuator: [f64; 10],
}

impl Randomize {
    /// Sets `name` (a Table 1 name, `delay` \[s\], `noise` or `actuator.NAME` of
    /// [`DRIVE_KEYS`]) to `w` for `fleet`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`randomize`) for an unknown name, a spread outside [0, 1) or a
    /// delay the fleet's sampling refuses.
    pub fn set(&mut self, fleet: &Fleet, name: &str, w: f64) -> Result<()> {
        let bad = |why: String| Error::input("randomize", format!("{name} = {w}: {why}"));
        if name == "delay" {
            if w.is_nan() || w < 0.0 {
                return Err(bad("the largest delay [s] must be >= 0".into()));
            }
            self.delay = Some(fleet.delay_steps_of(w).map_err(|e| bad(e.to_string()))?);
            return Ok(());
        }
        if !(0.0..1.0).contains(&w) {
            return Err(bad("the spread must be in [0, 1)".into()));
        }
        if name == "noise" {
            self.noise = Some(w);
            return Ok(());
        }
        if let Some(k) = drive_key(name) {
            let has = fleet.actuator().value_of(DRIVE_KEYS[k]);
            if !has.is_some_and(|v| v > 0.0) {
                return Err(bad(format!(
                    "the scenario's actuator has no {name} to scale (give it a value > 0)"
                )));
            }
            self.actuator[k] = w;
            return Ok(());
        }
        let j = PARAM_NAMES.iter().position(|p| *p == name).ok_or_else(|| {
            Error::input(
                "randomize",
                format!("unknown parameter {name:?}; expected {}", expected()),
            )
        })?;
        self.spreads[j] = w;
        Ok(())
    }
}

/// An exact value for an episode's start (`reset(options={"params": …})`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exact {
    /// A Table 1 parameter's value (by its index in [`PARAM_NAMES`]), finite and positive.
    Param(usize, f64),
    /// The delay \[s\].
    Delay(f64),
    /// The sensors' σ \[m, rad, rad\].
    Noise([f64; 3]),
    /// A drive key's value (by its index in [`DRIVE_KEYS`]), finite and positive.
    Actuator(usize, f64),
}

impl Exact {
    /// The exact value of `name` (a Table 1 name, `delay` or `noise`) from `values` (one
    /// number, or three for `noise`).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`params: NAME`) for an unknown name or a value of the wrong
    /// size or sign.
    pub fn of(name: &str, values: &[f64]) -> Result<Self> {
        let bad = |why: String| Error::input(format!("params: {name}"), why);
        let one = || match values {
            [v] => Ok(*v),
            _ => Err(bad(format!("expected one number, got {values:?}"))),
        };
        match name {
            "delay" => Ok(Exact::Delay(one()?)),
            "noise" => values
                .try_into()
                .map(Exact::Noise)
                .map_err(|_| bad("expected three σ [m, rad, rad]".into())),
            _ => {
                if let Some(k) = drive_key(name) {
                    let v = one()?;
                    if !(v.is_finite() && v > 0.0) {
                        return Err(bad(format!("{v} must be a finite positive value")));
                    }
                    return Ok(Exact::Actuator(k, v));
                }
                let j = PARAM_NAMES
                    .iter()
                    .position(|p| *p == name)
                    .ok_or_else(|| bad(format!("unknown; expected {}", expected())))?;
                let v = one()?;
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(format!("{v} must be a finite positive value")));
                }
                Ok(Exact::Param(j, v))
            }
        }
    }
}
