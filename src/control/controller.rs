//! Bring your own controller: the [`Controller`] trait, one required method.
//!
//! A controller is a peer of the plant, as in Drake's systems framework: it reads what a real
//! controller reads — the time, the measurement y = (x1, x3, x5), the estimate x̂ of the
//! crate's reduced-order observer — and its own state (`&mut self`), and returns the wheel
//! torques. It is a discrete-time law, called once per controller tick:
//!
//! - in a scenario with a hardware layer (`[sampling]`, `[actuator]`, `[sensor]`) at every
//!   tick, through the sensors, the delay and the motors, exactly as the built-in laws;
//! - in the paper's continuous mode, where the built-in ISMC, state feedback and LQR are
//!   evaluated at every RK4 stage, a `Controller` is called once per step (period = dt, no
//!   delay, the torque held over the step). That is the sampled loop nearest to the
//!   continuous one: for the same law the two differ by O(dt) (docs/reproduction.md §11).
//!
//! The loop runs the observer for the controller: x̂ in the [`Reading`] is the crate's
//! reduced-order observer (Eqs. 53–65), advanced between ticks like the built-in laws' own
//! (zero-order hold), and fed the torque command that was sent (after the torque limit). A
//! controller that wants its own estimator reads `y` and ignores `xhat`.
//!
//! The built-in laws implement the trait too ([`crate::control::SampledController`]), which
//! is how the sampled loop runs them; a user's law that computes u = −K·x̂ from the reading
//! reproduces the built-in state feedback bit for bit (`tests/it/controllers.rs`).

use nalgebra::Vector2;

use crate::control::sampled::SampledController;
use crate::plant::model::{Input, Output, State};

/// What a controller reads at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The tick's time t_k \[s\].
    pub t: f64,
    /// The tick's period Tc \[s\].
    pub period: f64,
    /// The measurement y = (x1, x3, x5) through the sensors [m, rad, rad].
    pub y: Output,
    /// The observer's estimate x̂ of the whole state at t_k.
    pub xhat: State,
    /// The disturbance the observer is fed with the command (zero unless the scenario's
    /// `observer_input = "applied"`) [N·m]: what a law with its own observer should add.
    pub seen_disturbance: Input,
}

/// A discrete-time controller: called once per tick with the reading, it returns the wheel
/// torques (T_L, T_R) [N·m] and updates its own state.
///
/// ```
/// use twip::control::{Controller, Reading};
/// use twip::model::Input;
///
/// /// PD on pitch, the same torque on both wheels.
/// struct PitchPd {
///     kp: f64,
///     kd: f64,
/// }
///
/// impl Controller for PitchPd {
///     fn update(&mut self, r: &Reading) -> Input {
///         let u = self.kp * r.xhat[2] + self.kd * r.xhat[3];
///         Input::new(u, u)
///     }
/// }
/// ```
pub trait Controller: Send {
    /// The torques for this tick.
    fn update(&mut self, reading: &Reading) -> Input;

    /// Called once before the first tick, with the first reading (default: nothing).
    fn start(&mut self, _reading: &Reading) {}

    /// The law's sliding variable after the latest tick, if it has one (for the trace's s1,
    /// s2 and the reaching time; default: none).
    fn sliding(&self) -> Option<Vector2<f64>> {
        None
    }
}

impl Controller for SampledController {
    fn update(&mut self, r: &Reading) -> Input {
        self.tick(&r.y, &r.seen_disturbance).u
    }

    fn start(&mut self, r: &Reading) {
        SampledController::start(self, &r.y);
    }

    fn sliding(&self) -> Option<Vector2<f64>> {
        Some(self.last_sliding())
    }
}

/// Makes a fresh controller for each run (sweeps run many at once, so it must be `Sync`).
pub type ControllerFactory = dyn Fn() -> Box<dyn Controller> + Send + Sync;
