//! The loop as it runs on a robot: the plant integrated by RK4 at dt, the controller sampled
//! every period Tc = N·dt ([`SampledController`]), its command delayed by τ = M·dt, limited
//! by the motors, and its readings taken through the sensors (docs/reproduction.md §11).
//!
//! Step j covers [t_j, t_j + dt), t_j = j·dt. At a tick (j a multiple of N) the sensors read
//! y from the true state, the controller computes and sends its command, and the command is
//! queued to reach the wheels at step j + M; it then stays until the next command arrives.
//! Before the first command arrives the torque is zero. The motors deliver the arrived
//! command, clipped to their torque–speed envelope at the step's starting state, as a torque
//! held over the step; the disturbance is added at the RK4 stages. The trace's torque columns
//! are that delivered torque; x̂ and s are the controller's values from its latest tick.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::control::controller::{Controller, Reading};
use crate::control::design::Design;
use crate::control::ismc::ControllerKind;
use crate::control::sampled::{Discretization, Precision, SampledController};
use crate::error::{Error, Result};
use crate::lti::flush_tiny;
use crate::plant::actuator::ActuatorSpec;
use crate::plant::disturbance::Disturbance;
use crate::plant::model::{Input, Output, STATE_NAMES, State};
use crate::plant::sensor::SensorSpec;
use crate::plant::variation::PlantSchedule;
use crate::sim::closed_loop::{ObserverInput, Sample};
use crate::sim::outcome::Outcome;
use crate::sim::rk4::rk4_step;
use crate::sim::run::TickInfo;
use crate::sim::run::{Recorder, RunSummary, SimConfig, Tally};

/// When the controller runs and how its states advance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SamplingSpec {
    /// The sample period Tc \[s\], a whole number of dt.
    pub period: f64,
    /// The delay τ from a tick to its command reaching the wheels \[s\], a whole number of dt,
    /// 0 ≤ τ ≤ Tc.
    pub delay: f64,
    /// How the controller's states advance between ticks.
    pub discretization: Discretization,
    /// The precision the law computes in.
    #[serde(default)]
    pub precision: Precision,
}

/// `v / dt` as a whole number of steps, or why not.
fn whole_steps(name: &str, v: f64, dt: f64) -> Result<usize> {
    let n = v / dt;
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::input(name, format!("{v:?} must be finite and >= 0")));
    }
    if (n - n.round()).abs() > 1e-9 * n.max(1.0) || n > 1e12 {
        return Err(Error::input(
            name,
            format!("{v:?} is not a whole number of steps of dt = {dt:?}"),
        ));
    }
    Ok(n.round() as usize)
}

impl SamplingSpec {
    /// The controller at every step, no delay: the sampled loop nearest the continuous one.
    #[must_use]
    pub fn every_step(dt: f64) -> Self {
        SamplingSpec {
            period: dt,
            delay: 0.0,
            discretization: Discretization::Zoh,
            precision: Precision::F64,
        }
    }

    /// (N, M): the period and the delay in steps of dt.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming `period` or `delay` when it is not on the dt grid, the
    /// period is zero, or the delay exceeds the period.
    pub fn steps(&self, dt: f64) -> Result<(usize, usize)> {
        let n = whole_steps("period", self.period, dt)?;
        if n == 0 {
            return Err(Error::input(
                "period",
                format!("{:?} must be at least dt = {dt:?}", self.period),
            ));
        }
        let m = whole_steps("delay", self.delay, dt)?;
        if m > n {
            return Err(Error::input(
                "delay",
                format!(
                    "{:?} must not exceed the period {:?}",
                    self.delay, self.period
                ),
            ));
        }
        Ok((n, m))
    }
}

/// The hardware around the controller: sampling, motors, sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hardware {
    /// When the controller runs.
    pub sampling: SamplingSpec,
    /// The motors' limits.
    pub actuator: ActuatorSpec,
    /// The sensors.
    pub sensor: SensorSpec,
}

/// The sampled loop of one controller: what [`simulate_sampled`] runs.
#[derive(Debug, Clone)]
pub struct SampledLoop {
    plant: PlantSchedule,
    disturbance: Disturbance,
    observer_input: ObserverInput,
    controller: SampledController,
    actuator: ActuatorSpec,
    sensor: SensorSpec,
    dt: f64,
    period_steps: usize,
    delay_steps: usize,
}

impl SampledLoop {
    /// The sampled loop of a design's law for `kind` on `plant`, with the hardware, for runs
    /// of step `dt`.
    ///
    /// # Errors
    /// As [`Design::controller`], [`SamplingSpec::steps`], [`ActuatorSpec::validate`],
    /// [`SensorSpec::validate`] and [`SampledController::new`].
    pub fn from_design(
        design: &Design,
        kind: ControllerKind,
        plant: PlantSchedule,
        disturbance: Disturbance,
        observer_input: ObserverInput,
        hardware: &Hardware,
        dt: f64,
    ) -> Result<Self> {
        let (period_steps, delay_steps) = hardware.sampling.steps(dt)?;
        hardware.actuator.validate()?;
        hardware.sensor.validate()?;
        let controller = SampledController::new(
            design.controller(kind)?,
            design.observer,
            (&design.linear.a, &design.linear.b),
            period_steps as f64 * dt,
            hardware.sampling.discretization,
            hardware.actuator.torque_limit,
        )?
        .with_precision(hardware.sampling.precision);
        Ok(SampledLoop {
            plant,
            disturbance,
            observer_input,
            controller,
            actuator: hardware.actuator,
            sensor: hardware.sensor,
            dt,
            period_steps,
            delay_steps,
        })
    }

    /// The controller, before its first tick.
    #[must_use]
    pub fn controller(&self) -> &SampledController {
        &self.controller
    }

    /// (N, M): the period and the delay in steps.
    #[must_use]
    pub fn steps(&self) -> (usize, usize) {
        (self.period_steps, self.delay_steps)
    }
}

/// Commands on their way to the wheels: at most two (the delay is at most one period).
#[derive(Debug, Clone, Copy, Default)]
struct InFlight {
    slots: [(usize, Input); 2],
    len: usize,
}

impl InFlight {
    fn push(&mut self, arrival: usize, u: Input) {
        if self.len == 2 {
            // Cannot happen with delay ≤ period; keep the newer commands if it ever does.
            self.slots[0] = self.slots[1];
            self.len = 1;
        }
        self.slots[self.len] = (arrival, u);
        self.len += 1;
    }

    /// The latest command that has arrived by step j, if one arrived now.
    fn arrived(&mut self, j: usize) -> Option<Input> {
        let mut got = None;
        while self.len > 0 && self.slots[0].0 <= j {
            got = Some(self.slots[0].1);
            self.slots[0] = self.slots[1];
            self.len -= 1;
        }
        got
    }
}

/// Runs the sampled loop of the built-in law from `config.x0`, handing every step's sample to
/// `recorder`; the sensor noise comes from stream `stream` of the sensor's seed.
///
/// Allocates nothing per step (the recorder aside).
///
/// # Errors
/// As [`simulate_with`].
pub fn simulate_sampled<R: Recorder + ?Sized>(
    sl: &SampledLoop,
    config: &SimConfig,
    recorder: &mut R,
    stream: u64,
) -> Result<RunSummary> {
    let mut law = sl.controller;
    simulate_with(sl, &mut law, config, recorder, stream)
}

/// Runs the loop with `controller` in place of the built-in law: the same plant, hardware,
/// disturbance and observer (which hands the controller its estimate x̂ in each [`Reading`]).
///
/// Allocates nothing per step (the recorder and the controller aside).
///
/// # Errors
/// [`Error::InvalidInput`] when `config.dt` is not the dt the loop was built for; what the
/// recorder returns. A fall or divergence is an [`Outcome`].
pub fn simulate_with<R: Recorder + ?Sized>(
    sl: &SampledLoop,
    controller: &mut dyn Controller,
    config: &SimConfig,
    recorder: &mut R,
    stream: u64,
) -> Result<RunSummary> {
    if config.dt != sl.dt {
        return Err(Error::input(
            "dt",
            format!(
                "{:?} is not the {:?} the sampled loop was discretised for",
                config.dt, sl.dt
            ),
        ));
    }
    let dt = config.dt;
    let period = sl.period_steps as f64 * dt;
    let mut x: State = config.x0;
    // The observer that estimates x̂ for the controller: the built-in law's own update, fed
    // the command that was sent.
    let mut observer = sl.controller;
    let mut sensor = sl.sensor.sensor(stream);
    let geometry = *sl.plant.final_plant().params();
    let mut in_flight = InFlight::default();
    let mut command = Input::zeros();
    let mut xhat = State::zeros();
    let mut s = Vector2::zeros();
    let mut tick = TickInfo {
        y: Output::zeros(),
        cmd: Input::zeros(),
    };
    let mut tally = Tally::new(config);
    for j in 0..=config.steps {
        let t = j as f64 * dt;
        if j % sl.period_steps == 0 {
            let y = sensor.read(&x);
            let seen = match sl.observer_input {
                ObserverInput::Applied => sl.disturbance.at(t),
                ObserverInput::Commanded => Input::zeros(),
            };
            if j == 0 {
                observer.start(&y);
            }
            xhat = observer.estimate(&y);
            let reading = Reading {
                t,
                period,
                y,
                xhat,
                seen_disturbance: seen,
            };
            if j == 0 {
                controller.start(&reading);
            }
            let asked = controller.update(&reading);
            let u = sl.actuator.clip_command(&asked);
            // The integral's input is the built-in law's own, so that for a built-in law the
            // observer's update is the law's, bit for bit.
            observer.advance(&y, &(u + seen), &observer.nominal(&xhat));
            s = controller.sliding().unwrap_or_default();
            in_flight.push(j + sl.delay_steps, u);
            tick = TickInfo { y, cmd: u };
        }
        if let Some(u) = in_flight.arrived(j) {
            command = u;
        }
        let torque = sl.actuator.deliver(&geometry, &command, &x);
        let sample = Sample {
            t,
            x,
            xhat,
            u: torque,
            d: sl.disturbance.at(t),
            s,
        };
        recorder.record_tick(&sample, &tick)?;
        if let Some(fell) = tally.push(&sample) {
            return Ok(tally.finish(fell));
        }
        if j == config.steps {
            break;
        }
        let mut f =
            |tau: f64, x: &State| sl.plant.deriv(tau, x, &(torque + sl.disturbance.at(tau)));
        x = rk4_step(&mut f, t, &x, dt);
        // States too small to matter are flushed to zero, so a loop at rest stays fast.
        flush_tiny(x.as_mut_slice());
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Ok(tally.finish(Outcome::NonFinite {
                t: (j + 1) as f64 * dt,
                variable: STATE_NAMES[i],
            }));
        }
    }
    Ok(tally.finish(Outcome::Completed))
}
