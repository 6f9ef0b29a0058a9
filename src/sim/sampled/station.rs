//! One robot's hardware in the sampled loop ([`Station`]): its law, its sensors and the commands
//! on their way to the motors, ticked at the loop's period; and the checks of a command.

use crate::control::sampled::{Precision, SampledController};
use crate::plant::model::{Input, Output, State};
use crate::plant::sensor::Sensor;
use crate::sim::closed_loop::ObserverInput;
use crate::sim::outcome::Outcome;
use crate::sim::run::TickInfo;
use nalgebra::Vector2;

use super::*;

/// What a run of the built-in law keeps between steps: the law, the sensors, the commands on
/// their way, and what the latest tick left (the scalar loop and the lane engine share it).
#[derive(Debug, Clone)]
pub(crate) struct Station {
    pub(super) law: SampledController,
    /// A copy of the law that only estimates x̂, as [`simulate_with`] runs it beside a user's
    /// law; `None` where the law's own estimate is the same number ([`own_estimate_is_exact`]).
    pub(super) observer: Option<SampledController>,
    pub(super) sensor: Sensor,
    pub(super) in_flight: InFlight,
    /// The command at the wheels' motors (zero until the first arrives).
    pub(crate) command: Input,
    /// The estimate x̂ and the sliding variable s of the latest tick.
    pub(crate) xhat: State,
    pub(crate) s: Vector2<f64>,
    /// The reading and the command of the latest tick.
    pub(crate) tick: TickInfo,
}

/// Whether the law's own estimate x̂ is, at every tick, the one a separate copy fed as
/// [`simulate_with`] feeds it would make. That copy is fed the sent command and u_c = −K·x̂:
/// in f64 the law feeds its observer the same numbers, except the anti-windup law's integral
/// input, which does not reach q̂ when Φ and Γ keep q̂ apart from z exactly (they do for the
/// TWIP's designs; zeros in the update add ±0, and the update's flush makes every zero +0). In
/// f32 the copy's inputs are rounded from f64 sums, so it is kept.
pub(super) fn own_estimate_is_exact(c: &SampledController) -> bool {
    let k = c.constants();
    let decoupled = (0..3).all(|i| {
        k.phi[i][3] == 0.0 && k.phi[i][4] == 0.0 && k.gamma[i][5] == 0.0 && k.gamma[i][6] == 0.0
    });
    c.precision() == Precision::F64
        && k.flush_below > 0.0
        && (k.law != twip_firmware::Law::IsmcAntiwindup || decoupled)
}

impl Station {
    /// The station of a run of `sl`'s law, its noise from stream `stream`.
    pub(crate) fn new(sl: &SampledLoop, stream: u64) -> Self {
        Station {
            law: sl.controller,
            observer: (!own_estimate_is_exact(&sl.controller)).then_some(sl.controller),
            sensor: sl.sensor.sensor(stream),
            in_flight: InFlight::default(),
            command: Input::zeros(),
            xhat: State::zeros(),
            s: Vector2::zeros(),
            tick: TickInfo {
                y: Output::zeros(),
                cmd: Input::zeros(),
            },
        }
    }

    /// Step j, at t = j·dt with the plant at x: the tick, if one is due, then the command
    /// that has arrived, if one has.
    #[inline]
    pub(crate) fn step(&mut self, sl: &SampledLoop, j: usize, t: f64, x: &State) {
        if j.is_multiple_of(sl.period_steps) {
            self.tick(sl, j, t, x);
        }
        self.arrive(j);
    }

    /// Takes the command that has arrived by step j, if one has.
    #[inline]
    pub(crate) fn arrive(&mut self, j: usize) {
        self.in_flight.command_at(j, &mut self.command);
    }

    /// Whether x̂ is the law's own (no separate copy estimates it).
    pub(crate) fn exact_estimate(&self) -> bool {
        self.observer.is_none()
    }

    /// The law's states (q̂, z) for its next tick.
    pub(crate) fn law_state(&self) -> [f64; 5] {
        self.law.state().into()
    }

    /// The first step after j at which [`Station::step`] has something to do.
    pub(crate) fn next_event(&self, sl: &SampledLoop, j: usize) -> usize {
        let n = sl.period_steps;
        let tick = (j / n + 1) * n;
        match self.in_flight.next_arrival() {
            None => tick,
            Some(arrival) => tick.min(arrival),
        }
    }

    /// The tick at step j: read the sensors, run the law, send its command.
    #[inline(never)]
    pub(super) fn tick(&mut self, sl: &SampledLoop, j: usize, t: f64, x: &State) {
        let (y, seen) = self.read(sl, j, t, x);
        let tick = self.law.tick(&y, &seen);
        let u = sl.actuator.clip_command(&tick.u);
        let xhat = match &mut self.observer {
            None => tick.xhat,
            Some(o) => {
                let xhat = o.estimate(&y);
                o.advance(&y, &(u + seen), &o.nominal(&xhat));
                xhat
            }
        };
        self.send(sl, j, y, u, xhat, tick.s);
    }

    /// The sensors' reading at the tick of step j, and what the observer is told of the
    /// disturbance; at j = 0 the law (and its copy) start from that reading.
    #[inline]
    pub(crate) fn read(
        &mut self,
        sl: &SampledLoop,
        j: usize,
        t: f64,
        x: &State,
    ) -> (Output, Input) {
        let y = self.sensor.read(x);
        let seen = match sl.observer_input {
            ObserverInput::Applied => sl.disturbance.at(t),
            ObserverInput::Commanded => Input::zeros(),
        };
        if j == 0 {
            self.law.start(&y);
            if let Some(o) = &mut self.observer {
                o.start(&y);
            }
        }
        (y, seen)
    }

    /// Sends the command `u` of the tick at step j (already clipped to the motors' limit):
    /// queued for the delay; x̂ and s kept.
    #[inline]
    pub(crate) fn send(
        &mut self,
        sl: &SampledLoop,
        j: usize,
        y: Output,
        u: Input,
        xhat: State,
        s: Vector2<f64>,
    ) {
        self.xhat = xhat;
        self.s = s;
        self.in_flight.push(j + sl.delay_steps, u);
        self.tick = TickInfo { y, cmd: u };
    }
}

/// The names of the command's entries in an outcome.
pub(super) const COMMAND_NAMES: [&str; 2] = ["cmd_l", "cmd_r"];

/// A command that is not finite after the clip (a law that computed NaN or ∞) is a fault: the
/// run ends there, with this outcome, and the command never reaches the motors or the trace.
pub(super) fn command_fault(u: &Input, t: f64) -> Option<Outcome> {
    non_finite_command(u).map(|variable| Outcome::NonFinite { t, variable })
}

/// The name of a command's first entry that is not finite, if one is not.
pub(crate) fn non_finite_command(u: &Input) -> Option<&'static str> {
    u.iter()
        .position(|v| !v.is_finite())
        .map(|i| COMMAND_NAMES[i])
}
