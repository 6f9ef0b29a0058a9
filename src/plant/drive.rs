//! The actuator's dynamics as the plant's derivative sees them: per wheel, the drive's torque
//! law, the frictions and the rotor (docs/actuators.md). [`crate::plant::actuator`] reads the
//! scenario's keys into a [`Drive`]; [`crate::plant::model::Twip`] carries it.

use nalgebra::{Vector2, Vector6};

use crate::lti::pack::Real;

/// The default smoothing speed of the Coulomb friction, ω_c [rad/s].
pub const COULOMB_SPEED: f64 = 0.5;

/// The actuator's dynamics inside the plant's derivative (docs/actuators.md): per wheel,
/// with ω the wheel's speed relative to the body and φ̇ its spin,
///
/// τ = clip(gain·c − back·ω, ±limit),  T = τ − b_m·ω − c_f·tanh(ω/ω_c),  F = −b_w·φ̇,
///
/// T acting +T on the wheel and −T on the body, F on the wheel alone, and a rotor inertia
/// J_m·n² turning at ω. `torque`: gain 1, back 0; `dc_motor`: gain n·k_t/R, back
/// n²·k_t·k_e/R; `velocity`: gain = back = k_v, limit the torque limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Whether the command is the torque (`kind = "torque"`).
    pub torque: bool,
    /// The command's unit: `N·m`, `V` or `rad/s`.
    pub command_unit: &'static str,
    /// Torque per unit of command [N·m per unit].
    pub gain: f64,
    /// Torque per rad/s of ω from the drive: back-EMF, or the speed loop [N·m·s/rad].
    pub back: f64,
    /// The clip of the drive's torque [N·m] (∞ for none).
    pub limit: f64,
    /// b_m [N·m·s/rad].
    pub viscous: f64,
    /// b_w [N·m·s/rad].
    pub floor: f64,
    /// c_f [N·m].
    pub coulomb: f64,
    /// ω_c [rad/s].
    pub coulomb_speed: f64,
    /// J_m·n², the rotor's inertia seen at the wheel [kg·m²].
    pub rotor: f64,
}

impl Default for Drive {
    fn default() -> Self {
        Drive::PLAIN
    }
}

impl Drive {
    /// The paper's wheels: the command is the torque, nothing added.
    pub const PLAIN: Drive = Drive {
        torque: true,
        command_unit: "N·m",
        gain: 1.0,
        back: 0.0,
        limit: f64::INFINITY,
        viscous: 0.0,
        floor: 0.0,
        coulomb: 0.0,
        coulomb_speed: COULOMB_SPEED,
        rotor: 0.0,
    };

    /// Whether this drive adds nothing to the paper's plant (so the plant keeps the paper's
    /// formulas, bit for bit).
    #[must_use]
    pub fn is_plain(&self) -> bool {
        self.torque
            && self.viscous == 0.0
            && self.floor == 0.0
            && self.coulomb == 0.0
            && self.rotor == 0.0
    }

    /// This drive without its Coulomb friction: what a design linearises (the smoothed
    /// friction's slope at ω = 0 is no damping at speed; the law meets it as a disturbance).
    #[must_use]
    pub fn without_coulomb(mut self) -> Self {
        self.coulomb = 0.0;
        self
    }

    /// The motors' torques τ (before the frictions) for the held input `held` at state x of
    /// a plant with half-track d and radius r: the trace's `u_l, u_r`.
    #[must_use]
    pub fn motor_torques(
        &self,
        d: f64,
        r: f64,
        held: &Vector2<f64>,
        x: &Vector6<f64>,
    ) -> Vector2<f64> {
        if self.torque {
            return *held;
        }
        let w = wheel_speeds(d, r, [x[1], x[3], x[5]]);
        Vector2::new(
            motor_torque(self.gain, self.back, self.limit, held[0], w[0]),
            motor_torque(self.gain, self.back, self.limit, held[1], w[1]),
        )
    }
}

/// The drive's torque clip(gain·c − back·ω, ±limit), for one wheel or a pack of wheels.
#[inline(always)]
pub(crate) fn motor_torque<T: Real>(gain: T, back: T, limit: T, c: T, w: T) -> T {
    (gain * c - back * w).clamp(-limit, limit)
}

/// (ω_L, ω_R) from half the track d, the wheel radius r and the rates (x2, x4, x6), for one
/// state or a pack of states (the lane engine, the identifier's finite differences).
#[inline(always)]
pub(crate) fn wheel_speeds<T: Real>(d: T, r: T, [x2, x4, x6]: [T; 3]) -> [T; 2] {
    let turn = d * x6;
    [(x2 - turn) / r - x4, (x2 + turn) / r - x4]
}
