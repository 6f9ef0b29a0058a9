//! Parameter variation: the plant's parameters differ from the design's (the paper's Table 4).

use crate::error::{Error, Result};
use crate::plant::drive::Drive;
use crate::plant::model::{B4Sign, Input, Plant, State, Twip};
use crate::plant::params::{PARAM_COUNT, PARAM_NAMES, ParamMask, Params};

/// A change of the plant's parameters from the nominal (design) values.
///
/// Parameter i becomes `nominal_i · (1 + (f_i − 1)·ρ(t))` with f_i its final factor and
/// ρ(t) = min(t/ramp, 1) (ρ = 1 from the start when there is no ramp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    /// The final factor of each parameter, in the order of [`PARAM_NAMES`] (1 = unchanged).
    pub factors: [f64; PARAM_COUNT],
    /// Ramp time \[s\]: `None` for a step change at t = 0.
    pub ramp: Option<f64>,
}

impl Variation {
    /// No variation.
    #[must_use]
    pub fn none() -> Self {
        Variation {
            factors: [1.0; PARAM_COUNT],
            ramp: None,
        }
    }

    /// The `selected` parameters scaled by `scale` at t = 0, the others unchanged.
    #[must_use]
    pub fn scaled(scale: f64, selected: ParamMask) -> Self {
        Variation {
            factors: selected.as_array().map(|on| if on { scale } else { 1.0 }),
            ramp: None,
        }
    }

    /// Every Table 1 parameter except g scaled by `scale` at t = 0 (the paper's Table 4).
    #[must_use]
    pub fn all_but_g(scale: f64) -> Self {
        Self::scaled(scale, ParamMask::all_but_g())
    }

    /// Checks that every factor is finite and positive and the ramp, if any, positive.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the parameter or the ramp.
    pub fn validate(&self) -> Result<()> {
        for (name, f) in PARAM_NAMES.iter().zip(self.factors) {
            if !(f.is_finite() && f > 0.0) {
                return Err(Error::input(
                    format!("factor of {name}"),
                    format!("{f:?} must be > 0"),
                ));
            }
            // The factor enters as 1 + (f − 1)·ρ, which rounds to 0 below about 1.1e-16:
            // refused as what it is, not as a parameter of 0.
            if 1.0 + (f - 1.0) <= 0.0 {
                return Err(Error::input(
                    format!("factor of {name}"),
                    format!(
                        "{f:?} is too small to apply: 1 + (f − 1) rounds to 0 in f64 (the \
                         smallest factor is about 1.1e-16)"
                    ),
                ));
            }
        }
        if let Some(r) = self.ramp
            && !(r.is_finite() && r > 0.0)
        {
            return Err(Error::input("ramp", format!("{r:?} must be > 0")));
        }
        Ok(())
    }

    /// The fraction ρ(t) of the change in force at time t.
    #[inline]
    #[must_use]
    pub fn progress(&self, t: f64) -> f64 {
        match self.ramp {
            None => 1.0,
            Some(r) => (t / r).clamp(0.0, 1.0),
        }
    }

    /// The parameters at progress ρ.
    #[must_use]
    pub fn apply(&self, nominal: &Params, rho: f64) -> Params {
        let mut v = nominal.to_array();
        for (x, f) in v.iter_mut().zip(self.factors) {
            *x *= 1.0 + (f - 1.0) * rho;
        }
        Params::from_array(v)
    }
}

/// The plant over time: the nominal TWIP changed by a [`Variation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSchedule {
    nominal: Params,
    b4_sign: B4Sign,
    variation: Variation,
    /// The actuator's dynamics, the same throughout.
    drive: Drive,
    /// The plant once the variation is complete.
    end: Twip,
}

impl PlantSchedule {
    /// The plant `nominal` changed by `variation`.
    ///
    /// # Errors
    /// [`Error::InvalidParameters`] or [`Error::InvalidInput`] when the nominal parameters, the
    /// variation or the varied parameters are invalid.
    pub fn new(nominal: Params, b4_sign: B4Sign, variation: Variation) -> Result<Self> {
        nominal.validate()?;
        variation.validate()?;
        let end = Twip::new(variation.apply(&nominal, 1.0), b4_sign)?;
        Ok(PlantSchedule {
            nominal,
            b4_sign,
            variation,
            drive: Drive::PLAIN,
            end,
        })
    }

    /// This schedule with its plant driven by `drive` throughout ([`Twip::with_drive`]).
    ///
    /// # Errors
    /// As [`Twip::with_drive`].
    pub fn with_drive(mut self, drive: Drive) -> Result<Self> {
        self.end = self.end.with_drive(drive)?;
        self.drive = drive;
        Ok(self)
    }

    /// The actuator's dynamics.
    #[must_use]
    pub fn drive(&self) -> &Drive {
        &self.drive
    }

    /// A plant that does not vary.
    ///
    /// # Errors
    /// As [`Twip::new`].
    pub fn fixed(nominal: Params, b4_sign: B4Sign) -> Result<Self> {
        Self::new(nominal, b4_sign, Variation::none())
    }

    /// The plant in force at time t. Between two valid parameter sets every interpolated set
    /// is valid too (all factors stay positive), so this cannot fail.
    #[inline]
    #[must_use]
    pub fn at(&self, t: f64) -> Twip {
        let rho = self.variation.progress(t);
        if rho >= 1.0 {
            self.end
        } else {
            Twip::from_valid(self.variation.apply(&self.nominal, rho), self.b4_sign)
                .driven_by(self.drive)
        }
    }

    /// ẋ at time t with the input `held` at the wheels and the disturbance torque `d`
    /// ([`Twip::deriv_held`]).
    #[inline(always)]
    #[must_use]
    pub fn deriv_held(&self, t: f64, x: &State, held: &Input, d: &Input) -> State {
        match self.settled_from(t) {
            Some(plant) => plant.deriv_held(x, held, d),
            None => self.deriv_held_ramping(t, x, held, d),
        }
    }

    /// [`PlantSchedule::deriv_held`] while the parameters are still moving.
    #[cold]
    #[inline(never)]
    fn deriv_held_ramping(&self, t: f64, x: &State, held: &Input, d: &Input) -> State {
        self.at(t).deriv_held(x, held, d)
    }

    /// ẋ = f(x, u) of the plant in force at time t (without copying it when it is fixed).
    #[inline(always)]
    #[must_use]
    pub fn deriv(&self, t: f64, x: &State, u: &Input) -> State {
        match self.settled_from(t) {
            Some(plant) => plant.deriv(x, u),
            None => self.deriv_ramping(t, x, u),
        }
    }

    /// ẋ while the parameters are still moving (the plant is rebuilt for time t).
    #[cold]
    #[inline(never)]
    fn deriv_ramping(&self, t: f64, x: &State, u: &Input) -> State {
        self.at(t).deriv(x, u)
    }

    /// The plant in force from time t on, if it no longer changes after t.
    #[inline]
    #[must_use]
    pub fn settled_from(&self, t: f64) -> Option<&Twip> {
        match self.variation.ramp {
            Some(r) if t < r => None,
            _ => Some(&self.end),
        }
    }

    /// The plant once the variation is complete.
    #[must_use]
    pub fn final_plant(&self) -> &Twip {
        &self.end
    }

    /// The variation.
    #[must_use]
    pub fn variation(&self) -> &Variation {
        &self.variation
    }
}
