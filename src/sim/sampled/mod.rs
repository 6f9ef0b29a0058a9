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

mod station;
use station::command_fault;
pub(crate) use station::{Station, non_finite_command};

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
    whole_multiple(name, v, dt, "steps of dt")
}

/// `v / unit` as a whole number (to 1e-9) of `units` (`"steps of dt"`, `"periods"`), or why
/// not, naming `name`.
pub(crate) fn whole_multiple(name: &str, v: f64, unit: f64, units: &str) -> Result<usize> {
    let n = v / unit;
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::input(name, format!("{v:?} must be finite and >= 0")));
    }
    if (n - n.round()).abs() > 1e-9 * n.max(1.0) || n > 1e12 {
        return Err(Error::input(
            name,
            format!("{v:?} is not a whole number of {units} = {unit:?}"),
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
    /// period is zero, or the delay exceeds [`MAX_DELAY_PERIODS`] periods.
    pub fn steps(&self, dt: f64) -> Result<(usize, usize)> {
        let n = whole_steps("period", self.period, dt)?;
        if n == 0 {
            return Err(Error::input(
                "period",
                format!("{:?} must be at least dt = {dt:?}", self.period),
            ));
        }
        let m = whole_steps("delay", self.delay, dt)?;
        if m > MAX_DELAY_PERIODS * n {
            return Err(Error::input(
                "delay",
                format!(
                    "{:?} is more than {MAX_DELAY_PERIODS} periods of {:?}: the longest delay \
                     twip simulates is {MAX_DELAY_PERIODS} periods",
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
    /// An identification experiment's excitation, added to the command at each tick.
    pub excitation: Option<twip_firmware::ExcitationSpec<f64>>,
}

/// The sampled loop of one controller: what [`simulate_sampled`] runs.
#[derive(Debug, Clone)]
pub struct SampledLoop {
    pub(in crate::sim) plant: PlantSchedule,
    pub(in crate::sim) disturbance: Disturbance,
    pub(in crate::sim) observer_input: ObserverInput,
    pub(in crate::sim) controller: SampledController,
    pub(in crate::sim) actuator: ActuatorSpec,
    pub(in crate::sim) sensor: SensorSpec,
    pub(in crate::sim) dt: f64,
    pub(in crate::sim) period_steps: usize,
    pub(in crate::sim) delay_steps: usize,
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
            hardware.actuator.command_limit(),
        )?
        .with_precision(hardware.sampling.precision)
        .with_excitation(hardware.excitation);
        if hardware.sampling.precision == Precision::F32 {
            controller.check_f32()?;
        }
        let plant = plant.with_drive(hardware.actuator.drive())?;
        hardware.actuator.check_step(plant.final_plant(), dt)?;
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

    /// The plant over time.
    #[must_use]
    pub fn plant(&self) -> &PlantSchedule {
        &self.plant
    }

    /// The disturbance.
    #[must_use]
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The motors' limits.
    #[must_use]
    pub fn actuator(&self) -> &ActuatorSpec {
        &self.actuator
    }

    /// The step dt \[s\] the loop was built for.
    #[must_use]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Refuses a run whose step is not the loop's.
    pub(crate) fn check_dt(&self, dt: f64) -> Result<()> {
        if dt == self.dt {
            return Ok(());
        }
        Err(Error::input(
            "dt",
            format!(
                "{dt:?} is not the {:?} the sampled loop was discretised for",
                self.dt
            ),
        ))
    }
}

/// The longest delay the sampled loop takes, in control periods (`sampling.delay`): a bus, a
/// motor driver's own loop and a slow IMU filter add up to a few periods on real robots.
pub const MAX_DELAY_PERIODS: usize = 10;

/// The commands a delay of [`MAX_DELAY_PERIODS`] keeps on their way at once, and one more.
const IN_FLIGHT: usize = MAX_DELAY_PERIODS + 1;

/// Commands on their way to the wheels, oldest first: one for each tick within the delay (at
/// most [`MAX_DELAY_PERIODS`] + 1), in a fixed ring (nothing allocated per step).
#[derive(Debug, Clone, Copy, Default)]
pub struct InFlight {
    slots: [(usize, Input); IN_FLIGHT],
    /// The oldest command's slot.
    head: usize,
    len: usize,
}

impl InFlight {
    /// The slot `i` places after the oldest.
    #[inline]
    fn at(&self, i: usize) -> usize {
        let k = self.head + i;
        if k >= IN_FLIGHT { k - IN_FLIGHT } else { k }
    }

    /// Queues command `u` to arrive at step `arrival`.
    #[inline]
    pub fn push(&mut self, arrival: usize, u: Input) {
        if self.len == IN_FLIGHT {
            // Cannot happen within the delay's cap; keep the newer commands if it ever does.
            self.head = self.at(1);
            self.len -= 1;
        }
        let k = self.at(self.len);
        self.slots[k] = (arrival, u);
        self.len += 1;
    }

    /// The latest command that has arrived by step j, if one arrived now.
    #[inline]
    pub fn arrived(&mut self, j: usize) -> Option<Input> {
        let mut got = None;
        while self.len > 0 && self.slots[self.head].0 <= j {
            got = Some(self.slots[self.head].1);
            self.head = self.at(1);
            self.len -= 1;
        }
        got
    }

    /// The command at the motors at step j: the latest to have arrived by then, which
    /// replaces `held`, or else `held`. Returned as the value, so that a caller need not load
    /// `held` back just after this store (the load would wait for the store to reach memory).
    #[inline]
    pub fn command_at(&mut self, j: usize, held: &mut Input) -> Input {
        match self.arrived(j) {
            Some(u) => {
                *held = u;
                u
            }
            None => *held,
        }
    }

    /// The step at which the oldest command arrives, if one is on its way.
    #[inline]
    #[must_use]
    pub fn next_arrival(&self) -> Option<usize> {
        (self.len > 0).then(|| self.slots[self.head].0)
    }
}

/// Runs the sampled loop of the built-in law from `config.x0`, handing every step's sample to
/// `recorder`; the sensor noise comes from stream `stream` of the sensor's seed.
///
/// The numbers are those of [`simulate_with`] with the built-in law as the controller, bit for
/// bit (a test checks it), reached with less work: the law is called directly and ticks once
/// (a `Station` of law, sensors and queue), its own estimate is the loop's x̂ where that is exact, and the plant's RK4
/// evaluates each distinct disturbance time once. Allocates nothing per step (the recorder
/// aside). [`crate::sim::simulate_sampled_lanes`] runs many at once.
///
/// # Errors
/// As [`simulate_with`].
pub fn simulate_sampled<R: Recorder + ?Sized>(
    sl: &SampledLoop,
    config: &SimConfig,
    recorder: &mut R,
    stream: u64,
) -> Result<RunSummary> {
    sl.check_dt(config.dt)?;
    let dt = config.dt;
    let mut x: State = config.x0;
    let mut station = Station::new(sl, stream);
    let geometry = *sl.plant.final_plant().params();
    let drive = *sl.plant.drive();
    let mut tally = Tally::new(config);
    for j in 0..=config.steps {
        let t = j as f64 * dt;
        station.step(sl, j, t, &x);
        if j.is_multiple_of(sl.period_steps)
            && let Some(fault) = command_fault(&station.tick.cmd, t)
        {
            return Ok(tally.finish(fault));
        }
        let torque = sl.actuator.deliver(&geometry, &station.command, &x);
        let d = sl.disturbance.at(t);
        let sample = Sample {
            t,
            x,
            xhat: station.xhat,
            u: drive.motor_torques(geometry.d, geometry.r, &torque, &x),
            d,
            s: station.s,
        };
        recorder.record_tick(&sample, &station.tick)?;
        if let Some(fell) = tally.push(&sample) {
            return Ok(tally.finish(fell));
        }
        if j == config.steps {
            break;
        }
        x = held_rk4(&sl.plant, &sl.disturbance, t, &x, &torque, &d, dt);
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

/// One RK4 step of the plant from (t, x) over dt with `torque` held over the step and the
/// disturbance added at the stages: what the sampled loop does between ticks, for one robot
/// ([`crate::sim::HeldPlant`] steps up to eight at once, with the same bits).
#[must_use]
pub fn plant_step(
    plant: &PlantSchedule,
    disturbance: &Disturbance,
    t: f64,
    x: &State,
    torque: &Input,
    dt: f64,
) -> State {
    held_rk4(plant, disturbance, t, x, torque, &disturbance.at(t), dt)
}

/// One RK4 step of the plant from (t, x) over dt with `torque` held and the disturbance added
/// at the stages (`d0` = d(t)): the operations of [`rk4_step`] over `PlantSchedule::deriv`,
/// with d(t + dt/2) evaluated once for the two middle stages.
#[inline(always)]
pub(crate) fn held_rk4(
    plant: &PlantSchedule,
    disturbance: &Disturbance,
    t: f64,
    x: &State,
    torque: &Input,
    d0: &Input,
    dt: f64,
) -> State {
    let h = 0.5 * dt;
    let (d_mid, d_end) = (disturbance.at(t + h), disturbance.at(t + dt));
    let f = |tau: f64, x: &State, d: &Input| plant.deriv_held(tau, x, torque, d);
    let k1 = f(t, x, d0);
    let k2 = f(t + h, &(x + k1 * h), &d_mid);
    let k3 = f(t + h, &(x + k2 * h), &d_mid);
    let k4 = f(t + dt, &(x + k3 * dt), &d_end);
    x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
}

/// Runs the loop with `controller` in place of the built-in law: the same plant, hardware,
/// disturbance and observer (which hands the controller its estimate x̂ in each [`Reading`]).
///
/// Allocates nothing per step (the recorder and the controller aside).
///
/// # Errors
/// [`Error::InvalidInput`] when `config.dt` is not the dt the loop was built for; what the
/// recorder returns. A fall or divergence is an [`Outcome`].
pub fn simulate_with<R: Recorder + ?Sized, C: Controller + ?Sized>(
    sl: &SampledLoop,
    controller: &mut C,
    config: &SimConfig,
    recorder: &mut R,
    stream: u64,
) -> Result<RunSummary> {
    sl.check_dt(config.dt)?;
    let dt = config.dt;
    let period = sl.period_steps as f64 * dt;
    let mut x: State = config.x0;
    // The observer that estimates x̂ for the controller: the built-in law's own update, fed
    // the command that was sent.
    let mut observer = sl.controller;
    let mut sensor = sl.sensor.sensor(stream);
    let geometry = *sl.plant.final_plant().params();
    let drive = *sl.plant.drive();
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
            let mut asked = controller.update(&reading);
            // The experiment's excitation, if any, is added to the law's command before the
            // limit, and the observer is told of it.
            let excitation = observer.next_excitation().map(Input::from);
            if let Some(e) = excitation {
                asked += e;
            }
            let u = sl.actuator.clip_command(&asked);
            if let Some(fault) = command_fault(&u, t) {
                return Ok(tally.finish(fault));
            }
            // The integral's input is the built-in law's own, so that for a built-in law the
            // observer's update is the law's, bit for bit.
            let nominal = observer.nominal(&xhat);
            observer.advance(
                &y,
                &(u + seen),
                &excitation.map_or(nominal, |e| nominal + e),
            );
            s = controller.sliding().unwrap_or_default();
            in_flight.push(j + sl.delay_steps, u);
            tick = TickInfo { y, cmd: u };
        }
        in_flight.command_at(j, &mut command);
        let torque = sl.actuator.deliver(&geometry, &command, &x);
        let sample = Sample {
            t,
            x,
            xhat,
            u: drive.motor_torques(geometry.d, geometry.r, &torque, &x),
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
        let mut f = |tau: f64, x: &State| {
            sl.plant
                .deriv_held(tau, x, &torque, &sl.disturbance.at(tau))
        };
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
