//! The wheel motors: what the controller's command is (a torque, a voltage or a wheel speed),
//! how it becomes a torque, and the motors' rotors and frictions (docs/actuators.md).
//!
//! Three kinds, per wheel, the command c held over each control period:
//! - `torque`: the wheel takes the torque asked for, c [N·m], clipped to ±`torque_limit` and,
//!   with `stall_torque` and `free_speed`, to a DC motor's torque–speed envelope
//!   |T| ≤ T_stall · max(0, 1 − |ω| / ω_free), taken at the step's starting state;
//! - `dc_motor`: c is a voltage \[V\] clipped to ±`supply`, and the motor gives
//!   τ = n·k_t·(c − n·k_e·ω)/R (the inductance neglected);
//! - `velocity`: c is a wheel speed relative to the body [rad/s] clipped to ±`speed_limit`,
//!   and a speed loop gives τ = clip(k_v·(c − ω), ±`torque_limit`).
//!
//! ω is the wheel's speed relative to the body (φ̇ − θ̇, the motor shaft's speed over the
//! gear):
//!
//! ω_L = (x2 − d·x6)/r − x4,  ω_R = (x2 + d·x6)/r − x4
//!
//! (x2 the forward speed, x4 the pitch rate, x6 the yaw rate, d half the track, r the wheel
//! radius; a positive yaw rate turns the right wheel faster, as b6 = −d/r in Eq. (12) implies).
//! The envelope is the same in both directions, which is conservative when the motor brakes.
//!
//! Every kind may add a gear n, a rotor inertia J_m (kinetic energy ½·J_m·n²·ω² per wheel),
//! a viscous friction b_m on ω, a floor friction b_w on the wheel's spin φ̇ and a Coulomb
//! friction c_f·tanh(ω/ω_c). The torques that depend on the state are evaluated inside the
//! plant's derivative ([`Drive`], [`crate::plant::model::Twip::deriv_held`]), at every RK4
//! stage, the command held.

use std::ops::Sub;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::lti::pack::Real;
use crate::plant::drive::{COULOMB_SPEED, Drive, wheel_speeds};
use crate::plant::model::{Input, State, Twip, X2, X4, X6};
use crate::plant::params::Params;

/// What the controller's command is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorKind {
    /// The command is the wheel torque [N·m] (the paper's robot). The default.
    #[default]
    Torque,
    /// The command is a DC motor's voltage \[V\].
    DcMotor,
    /// The command is the wheel's speed relative to the body [rad/s], held by a speed loop.
    Velocity,
}

impl ActuatorKind {
    /// Every kind, in order.
    pub const ALL: [ActuatorKind; 3] = [
        ActuatorKind::Torque,
        ActuatorKind::DcMotor,
        ActuatorKind::Velocity,
    ];

    /// The kind's name in scenario files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ActuatorKind::Torque => "torque",
            ActuatorKind::DcMotor => "dc_motor",
            ActuatorKind::Velocity => "velocity",
        }
    }

    /// The command's unit: `N·m`, `V` or `rad/s`.
    #[must_use]
    pub fn command_unit(self) -> &'static str {
        match self {
            ActuatorKind::Torque => "N·m",
            ActuatorKind::DcMotor => "V",
            ActuatorKind::Velocity => "rad/s",
        }
    }

    /// The command's unit in ASCII, for CSV headers and C comments: `N*m`, `V`, `rad/s`.
    #[must_use]
    pub fn command_unit_ascii(self) -> &'static str {
        match self {
            ActuatorKind::Torque => "N*m",
            ActuatorKind::DcMotor => "V",
            ActuatorKind::Velocity => "rad/s",
        }
    }

    /// The keys only this kind takes.
    fn own_keys(self) -> &'static [&'static str] {
        match self {
            ActuatorKind::Torque => &["stall_torque", "free_speed"],
            ActuatorKind::DcMotor => &["supply", "back_emf", "torque_constant", "resistance"],
            ActuatorKind::Velocity => &["speed_gain", "speed_limit"],
        }
    }
}

crate::names::closed_set!(ActuatorKind, "actuator.kind");

/// The `[actuator]` table: the wheel motors, as a scenario file writes them. Every key is
/// optional; `kind` defaults to `torque`, whose keys without the others are today's limits.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSpec {
    /// What the command is: `torque`, `dc_motor` or `velocity`.
    #[serde(skip_serializing_if = "is_torque")]
    pub kind: ActuatorKind,
    /// `torque`: the most torque the controller may command on a wheel [N·m]. `velocity`: the
    /// most torque the speed loop gives. `None` for no limit.
    pub torque_limit: Option<f64>,
    /// `torque`: a DC motor's torque at zero speed [N·m]; with `free_speed`, the envelope.
    pub stall_torque: Option<f64>,
    /// `torque`: a DC motor's speed at zero torque [rad/s].
    pub free_speed: Option<f64>,
    /// n: motor turns per wheel turn; default 1.
    pub gear: Option<f64>,
    /// J_m: each rotor's inertia on the motor side [kg·m²]; default 0.
    pub rotor_inertia: Option<f64>,
    /// b_m: viscous friction between wheel and body, at the wheel [N·m·s/rad]; default 0.
    pub viscous_friction: Option<f64>,
    /// b_w: viscous friction between wheel and floor [N·m·s/rad]; default 0.
    pub floor_friction: Option<f64>,
    /// c_f: Coulomb friction between wheel and body, at the wheel [N·m]; default 0.
    pub coulomb_friction: Option<f64>,
    /// ω_c: the speed over which the Coulomb friction's tanh rises [rad/s]; default 0.5.
    pub coulomb_speed: Option<f64>,
    /// `dc_motor`: the bridge's supply voltage: the command is clipped to ±supply \[V\].
    pub supply: Option<f64>,
    /// `dc_motor`: k_e, the back-EMF constant [V·s/rad, motor side].
    pub back_emf: Option<f64>,
    /// `dc_motor`: k_t, the torque constant [N·m/A, motor side]; default `back_emf` (in SI
    /// units the two are one constant).
    pub torque_constant: Option<f64>,
    /// `dc_motor`: R, the winding's resistance \[Ω\].
    pub resistance: Option<f64>,
    /// `velocity`: k_v, the speed loop's gain [N·m·s/rad, at the wheel].
    pub speed_gain: Option<f64>,
    /// `velocity`: the most speed the controller may command [rad/s]; `None` for no limit.
    pub speed_limit: Option<f64>,
}

/// The `[actuator]` table's numeric keys, in order (`kind` aside).
pub const ACTUATOR_KEYS: [&str; 15] = [
    "torque_limit",
    "stall_torque",
    "free_speed",
    "gear",
    "rotor_inertia",
    "viscous_friction",
    "floor_friction",
    "coulomb_friction",
    "coulomb_speed",
    "supply",
    "back_emf",
    "torque_constant",
    "resistance",
    "speed_gain",
    "speed_limit",
];

fn is_torque(kind: &ActuatorKind) -> bool {
    *kind == ActuatorKind::Torque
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
    /// The numeric keys' values, in the order of [`ACTUATOR_KEYS`]: the one list of them.
    pub fn slots_mut(&mut self) -> [&mut Option<f64>; 15] {
        [
            &mut self.torque_limit,
            &mut self.stall_torque,
            &mut self.free_speed,
            &mut self.gear,
            &mut self.rotor_inertia,
            &mut self.viscous_friction,
            &mut self.floor_friction,
            &mut self.coulomb_friction,
            &mut self.coulomb_speed,
            &mut self.supply,
            &mut self.back_emf,
            &mut self.torque_constant,
            &mut self.resistance,
            &mut self.speed_gain,
            &mut self.speed_limit,
        ]
    }

    /// Every numeric key with its value, in the order of [`ACTUATOR_KEYS`].
    #[must_use]
    pub fn keys(&self) -> [(&'static str, Option<f64>); 15] {
        let mut copy = *self;
        let values = copy.slots_mut().map(|v| *v);
        std::array::from_fn(|i| (ACTUATOR_KEYS[i], values[i]))
    }

    /// The value key `name` takes in the model: as given, or its default (`gear` 1,
    /// `coulomb_speed` 0.5, `torque_constant` the back-EMF constant, the inertia and the
    /// frictions 0); `None` for a limit or constant not given.
    #[must_use]
    pub fn value_of(&self, name: &str) -> Option<f64> {
        let given = self.keys().into_iter().find(|(k, _)| *k == name)?.1;
        given.or(match name {
            "gear" => Some(1.0),
            "coulomb_speed" => Some(COULOMB_SPEED),
            "torque_constant" => self.back_emf,
            "rotor_inertia" | "viscous_friction" | "floor_friction" | "coulomb_friction" => {
                Some(0.0)
            }
            _ => None,
        })
    }

    /// This actuator with key `name` (one of [`ACTUATOR_KEYS`]) set to `v`.
    #[must_use]
    pub fn with(mut self, name: &str, v: f64) -> Self {
        if let Some(i) = ACTUATOR_KEYS.iter().position(|k| *k == name) {
            *self.slots_mut()[i] = Some(v);
        }
        self
    }

    /// Checks the table: every value finite; gains, limits and constants > 0; inertia and
    /// frictions ≥ 0; the keys of the kind given and no key of another kind; the envelope
    /// whole (both `stall_torque` and `free_speed`, or neither).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the key.
    pub fn validate(&self) -> Result<()> {
        let at_least_zero = [
            "rotor_inertia",
            "viscous_friction",
            "floor_friction",
            "coulomb_friction",
        ];
        for (name, v) in self.keys() {
            let Some(v) = v else { continue };
            if at_least_zero.contains(&name) {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::input(name, format!("{v:?} must be finite and >= 0")));
                }
            } else if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(name, format!("{v:?} must be > 0")));
            }
            let owner = ActuatorKind::ALL
                .into_iter()
                .find(|k| k.own_keys().contains(&name));
            if let Some(owner) = owner
                && owner != self.kind
            {
                return Err(Error::input(
                    name,
                    format!(
                        "is a key of kind = \"{}\", not of kind = \"{}\"",
                        owner.name(),
                        self.kind.name()
                    ),
                ));
            }
        }
        match self.kind {
            ActuatorKind::Torque => match (self.stall_torque, self.free_speed) {
                (Some(_), None) => Err(Error::input(
                    "free_speed",
                    "is needed with stall_torque (the envelope needs both)",
                )),
                (None, Some(_)) => Err(Error::input(
                    "stall_torque",
                    "is needed with free_speed (the envelope needs both)",
                )),
                _ => Ok(()),
            },
            ActuatorKind::DcMotor => {
                if self.back_emf.is_none() {
                    return Err(Error::input(
                        "back_emf",
                        "is needed with kind = \"dc_motor\": the motor's k_e [V·s/rad]",
                    ));
                }
                if self.resistance.is_none() {
                    return Err(Error::input(
                        "resistance",
                        "is needed with back_emf: the winding's resistance [Ω] sets the \
                         current a voltage drives",
                    ));
                }
                if self.supply.is_none() {
                    return Err(Error::input(
                        "supply",
                        "is needed with kind = \"dc_motor\": the voltage the bridge can give \
                         [V]",
                    ));
                }
                Ok(())
            }
            ActuatorKind::Velocity => {
                if self.speed_gain.is_none() {
                    return Err(Error::input(
                        "speed_gain",
                        "is needed with kind = \"velocity\": the speed loop's gain \
                         [N·m·s/rad]",
                    ));
                }
                Ok(())
            }
        }
    }

    /// Whether the actuator limits or shapes nothing: the command is the torque, unclipped.
    #[must_use]
    pub fn is_ideal(&self) -> bool {
        self.kind == ActuatorKind::Torque
            && self.torque_limit.is_none()
            && self.stall_torque.is_none()
            && self.drive().is_plain()
    }

    /// The limit on the command, in its unit: `torque_limit` [N·m], `supply` \[V\] or
    /// `speed_limit` [rad/s].
    #[must_use]
    pub fn command_limit(&self) -> Option<f64> {
        match self.kind {
            ActuatorKind::Torque => self.torque_limit,
            ActuatorKind::DcMotor => self.supply,
            ActuatorKind::Velocity => self.speed_limit,
        }
    }

    /// The most command the law can send, in its unit: the command's limit, or for the
    /// torque kind without one the envelope's stall torque.
    #[must_use]
    pub fn command_bound(&self) -> Option<f64> {
        match self.kind {
            ActuatorKind::Torque => self.torque_limit.or(self.stall_torque),
            _ => self.command_limit(),
        }
    }

    /// The key that bounds the wheels' effort, which `tune --objective torque` lowers: the
    /// DC motor's `supply`, the others' `torque_limit`.
    #[must_use]
    pub fn effort_key(&self) -> &'static str {
        match self.kind {
            ActuatorKind::DcMotor => "supply",
            _ => "torque_limit",
        }
    }

    /// The key of the command's limit.
    #[must_use]
    pub fn command_limit_key(&self) -> &'static str {
        match self.kind {
            ActuatorKind::Torque => "torque_limit",
            ActuatorKind::DcMotor => "supply",
            ActuatorKind::Velocity => "speed_limit",
        }
    }

    /// The most torque a wheel can get [N·m], if bounded: the torque limit, the stall torque,
    /// or a DC motor's stall torque at its supply, n·k_t·V/R.
    #[must_use]
    pub fn torque_bound(&self) -> Option<f64> {
        match self.kind {
            ActuatorKind::Torque => self.torque_limit.or(self.stall_torque),
            ActuatorKind::DcMotor => {
                let d = self.drive();
                self.supply.map(|v| d.gain * v)
            }
            ActuatorKind::Velocity => self.torque_limit,
        }
    }

    /// The command clipped to its limit (unchanged without one).
    #[inline]
    #[must_use]
    pub fn clip_command(&self, u: &Input) -> Input {
        clip(u, self.command_limit())
    }

    /// The wheels' speeds relative to the body (ω_L, ω_R) [rad/s] at state x.
    #[inline]
    #[must_use]
    pub fn wheel_speeds(params: &Params, x: &State) -> [f64; 2] {
        wheel_speeds(params.d, params.r, [x[X2], x[X4], x[X6]])
    }

    /// What is held at the wheels over a step for the command `u` at state x: for `torque`,
    /// `u` clipped to the torque–speed envelope (unchanged without one); for the other
    /// kinds the command itself, turned into torque inside the derivative.
    #[inline]
    #[must_use]
    pub fn deliver(&self, params: &Params, u: &Input, x: &State) -> Input {
        let (Some(stall), Some(free)) = (self.stall_torque, self.free_speed) else {
            return *u;
        };
        let w = Self::wheel_speeds(params, x);
        Input::from(within_envelope(stall, free, [u[0], u[1]], w))
    }

    /// Refuses a drive too stiff for RK4 at step `dt` on `plant` (the plant driven by this
    /// actuator): its fastest time constant must be at least 2·dt. A speed loop's gain over a
    /// light rotor, or a Coulomb friction smoothed over too small a speed, is a time
    /// constant of a millisecond or less, and RK4 diverges beyond dt ≈ 2.8 of them.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the key to change (`speed_gain`, `coulomb_speed`,
    /// `back_emf` or `viscous_friction`), with the time constant and the largest dt that
    /// integrates it.
    pub fn check_step(&self, plant: &Twip, dt: f64) -> Result<()> {
        if plant.drive().is_plain() {
            return Ok(());
        }
        let tau = crate::plant::linearize::fastest_time_constant(plant)?;
        if tau >= 2.0 * dt {
            return Ok(());
        }
        let without = plant.driven_by(plant.drive().without_coulomb());
        let smooth_ok = self.coulomb_friction.is_some_and(|c| c > 0.0)
            && crate::plant::linearize::fastest_time_constant(&without)? >= 2.0 * dt;
        let key = if smooth_ok {
            "coulomb_speed"
        } else {
            match self.kind {
                ActuatorKind::Velocity => "speed_gain",
                ActuatorKind::DcMotor => "back_emf",
                ActuatorKind::Torque => "viscous_friction",
            }
        };
        let value = self
            .keys()
            .into_iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, v)| v);
        Err(Error::input(
            key,
            format!(
                "{} with rotor_inertia = {:?} makes a time constant of {tau:.3e} s, under \
                 2·dt = {:.3e} s: RK4 would be unstable at this step. Use simulation.dt <= \
                 {:.3e} s (a whole fraction of the period), or {}",
                value.map_or_else(|| "the default".to_string(), |v| format!("{v:?}")),
                self.rotor_inertia.unwrap_or(0.0),
                2.0 * dt,
                0.5 * tau,
                if key == "coulomb_speed" {
                    "a larger coulomb_speed"
                } else {
                    "a smaller gain or a larger rotor_inertia"
                }
            ),
        ))
    }

    /// The dynamics this actuator adds to the plant.
    #[must_use]
    pub fn drive(&self) -> Drive {
        let n = self.gear.unwrap_or(1.0);
        let viscous = self.viscous_friction.unwrap_or(0.0);
        let (gain, back, limit) = match self.kind {
            ActuatorKind::Torque => (1.0, 0.0, f64::INFINITY),
            ActuatorKind::DcMotor => {
                let ke = self.back_emf.unwrap_or(0.0);
                let kt = self.torque_constant.unwrap_or(ke);
                let r = self.resistance.unwrap_or(f64::INFINITY);
                (n * kt / r, n * kt * n * ke / r, f64::INFINITY)
            }
            ActuatorKind::Velocity => {
                let k = self.speed_gain.unwrap_or(0.0);
                (k, k, self.torque_limit.unwrap_or(f64::INFINITY))
            }
        };
        Drive {
            torque: self.kind == ActuatorKind::Torque,
            command_unit: self.kind.command_unit(),
            gain,
            back,
            limit,
            viscous,
            floor: self.floor_friction.unwrap_or(0.0),
            coulomb: self.coulomb_friction.unwrap_or(0.0),
            coulomb_speed: self.coulomb_speed.unwrap_or(COULOMB_SPEED),
            rotor: self.rotor_inertia.unwrap_or(0.0) * n * n,
        }
    }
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
            ..ActuatorSpec::default()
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
