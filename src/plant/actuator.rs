//! The wheel motors: a torque limit on the command, and a DC motor's torque–speed envelope.
//!
//! The controller's command is clipped to ±`torque_limit` on each wheel before it is sent (so
//! the observer is fed the clipped command). A DC motor cannot deliver its stall torque at
//! speed: with `stall_torque` and `free_speed` set, the torque that reaches the wheel during a
//! step is further clipped to
//!
//! |T| ≤ T_stall · max(0, 1 − |ω| / ω_free),
//!
//! with ω the wheel's speed relative to the body (the motor's shaft speed), taken from the
//! plant state at the start of the step:
//!
//! ω_L = (x2 − d·x6)/r − x4,  ω_R = (x2 + d·x6)/r − x4
//!
//! (x2 the forward speed, x4 the pitch rate, x6 the yaw rate, d half the track, r the wheel
//! radius; a positive yaw rate turns the right wheel faster, as b6 = −d/r in Eq. (12) implies).
//! The envelope is the same in both directions, which is conservative when the motor brakes.

use std::ops::Sub;

use crate::error::{Error, Result};
use crate::lti::pack::Real;
use crate::plant::model::{Input, State, X2, X4, X6};
use crate::plant::params::Params;

/// The actuator's limits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorSpec {
    /// The most torque the controller may command on a wheel [N·m]; `None` for no limit.
    pub torque_limit: Option<f64>,
    /// The DC motor's torque at zero speed [N·m]; with `free_speed`, enables the envelope.
    pub stall_torque: Option<f64>,
    /// The DC motor's speed at zero torque [rad/s].
    pub free_speed: Option<f64>,
}

/// `u` clipped to ±`limit` on each wheel (unchanged without a limit).
#[inline]
#[must_use]
pub fn clip(u: &Input, limit: Option<f64>) -> Input {
    match limit {
        Some(l) => u.map(|v| v.clamp(-l, l)),
        None => *u,
    }
}

impl ActuatorSpec {
    /// Checks the limits: each positive and finite, and the envelope given whole (both
    /// `stall_torque` and `free_speed`, or neither).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field (`torque_limit`, `stall_torque`, `free_speed`).
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("torque_limit", self.torque_limit),
            ("stall_torque", self.stall_torque),
            ("free_speed", self.free_speed),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(Error::input(name, format!("{v:?} must be > 0")));
            }
        }
        match (self.stall_torque, self.free_speed) {
            (Some(_), None) => Err(Error::input(
                "free_speed",
                "is needed with stall_torque (the envelope needs both)",
            )),
            (None, Some(_)) => Err(Error::input(
                "stall_torque",
                "is needed with free_speed (the envelope needs both)",
            )),
            _ => Ok(()),
        }
    }

    /// Whether the actuator limits anything.
    #[must_use]
    pub fn is_ideal(&self) -> bool {
        self.torque_limit.is_none() && self.stall_torque.is_none()
    }

    /// The command clipped to ±`torque_limit` (unchanged without a limit).
    #[inline]
    #[must_use]
    pub fn clip_command(&self, u: &Input) -> Input {
        clip(u, self.torque_limit)
    }

    /// The wheels' speeds relative to the body (ω_L, ω_R) [rad/s] at state x.
    #[inline]
    #[must_use]
    pub fn wheel_speeds(params: &Params, x: &State) -> [f64; 2] {
        wheel_speeds(params.d, params.r, [x[X2], x[X4], x[X6]])
    }

    /// The torque a wheel's motor delivers when asked for `u` at state x: `u` clipped to the
    /// torque–speed envelope (unchanged without one).
    #[inline]
    #[must_use]
    pub fn deliver(&self, params: &Params, u: &Input, x: &State) -> Input {
        let (Some(stall), Some(free)) = (self.stall_torque, self.free_speed) else {
            return *u;
        };
        let w = Self::wheel_speeds(params, x);
        Input::from(within_envelope(stall, free, [u[0], u[1]], w))
    }
}

/// (ω_L, ω_R) from half the track d, the wheel radius r and the rates (x2, x4, x6), for one
/// state or a pack of states (the lane engine, the identifier's finite differences).
#[inline(always)]
pub(crate) fn wheel_speeds<T: Real>(d: T, r: T, [x2, x4, x6]: [T; 3]) -> [T; 2] {
    let turn = d * x6;
    [(x2 - turn) / r - x4, (x2 + turn) / r - x4]
}

/// The torques `u` clipped to T_stall·max(0, 1 − |ω|/ω_free) at the wheel speeds ω, for one
/// state or a pack of states.
#[inline(always)]
pub(crate) fn within_envelope<T: Real>(stall: T, free: T, u: [T; 2], w: [T; 2]) -> [T; 2]
where
    f64: Sub<T, Output = T>,
{
    let left = stall * (1.0 - w[0].abs() / free).max(T::splat(0.0));
    let right = stall * (1.0 - w[1].abs() / free).max(T::splat(0.0));
    [u[0].clamp(-left, left), u[1].clamp(-right, right)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_clips_and_the_envelope_shrinks_with_speed() {
        let a = ActuatorSpec {
            torque_limit: Some(10.0),
            stall_torque: Some(8.0),
            free_speed: Some(40.0),
        };
        a.validate().expect("valid");
        assert_eq!(
            a.clip_command(&Input::new(12.0, -11.0)),
            Input::new(10.0, -10.0)
        );
        let p = Params::default();
        // Straight at 2 m/s, no pitch rate: both wheels at 2/r ≈ 9.84 rad/s.
        let x = State::new(0.0, 2.0, 0.0, 0.0, 0.0, 0.0);
        let w = 2.0 / p.r;
        let u = a.deliver(&p, &Input::new(10.0, -10.0), &x);
        let cap = 8.0 * (1.0 - w / 40.0);
        assert!(
            (u[0] - cap).abs() < 1e-12 && (u[1] + cap).abs() < 1e-12,
            "{u}"
        );
        // Turning: the right wheel is faster.
        let x = State::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let [wl, wr] = ActuatorSpec::wheel_speeds(&p, &x);
        assert!(wr > 0.0 && (wl + wr).abs() < 1e-12);
        // Beyond the free speed, nothing.
        let x = State::new(0.0, 50.0, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(a.deliver(&p, &Input::new(5.0, 5.0), &x), Input::zeros());
        for bad in [
            ActuatorSpec {
                torque_limit: Some(0.0),
                ..ActuatorSpec::default()
            },
            ActuatorSpec {
                stall_torque: Some(1.0),
                ..ActuatorSpec::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
