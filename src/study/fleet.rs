//! N robots of one scenario with their hardware, stepped together: [`Fleet`]. Each
//! [`Fleet::advance`] holds each robot's command (the two wheel torques, clipped to the
//! motors' limit) over one control period, with the scenario's delay, motor envelope,
//! disturbance and sensors, the plant integrated by RK4 at the scenario's dt, eight robots at
//! a time in SIMD lanes ([`HeldPlant`]). The conventions are the sampled loop's
//! (docs/reproduction.md §11), with the caller as the law: the Python binding's `Robots` and
//! its Gymnasium environments are this type, and a Rust user can step a fleet the same way.

use crate::error::{Error, Result};
use crate::lti::pack::Pack;
use crate::plant::model::{Input, Output, State};
use crate::plant::params::{PARAM_COUNT, PARAM_NAMES};
use crate::plant::sensor::{Sensor, SensorSpec};
use crate::plant::variation::PlantSchedule;
use crate::sim::{Hardware, HeldPlant, InFlight, LANE_WIDTH, SamplingSpec};
use crate::study::scenario::Scenario;

/// One robot's hardware between actions: the sensors, the commands on their way, the command
/// at the motors, its step count.
#[derive(Clone)]
struct Robot {
    sensor: Sensor,
    /// Commands on their way to the motors.
    in_flight: InFlight,
    command: Input,
    k: usize,
    /// This robot's delay, in steps of dt.
    delay: usize,
}

/// One robot's episode: its state, its parameters' factors, its delay (in steps of dt) and
/// its sensors' noise σ, and the stream of its sensor noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// The initial state.
    pub x0: [f64; 6],
    /// Factors on Table 1's parameters (on top of the scenario's own variation).
    pub factors: [f64; PARAM_COUNT],
    /// The sensor noise's stream of the scenario's sensor seed.
    pub stream: u64,
    /// The delay in steps of dt (at most `MAX_DELAY_PERIODS` periods).
    pub delay: usize,
    /// The sensors' σ \[m, rad, rad\].
    pub noise: [f64; 3],
    /// The episode's motors, when they are not the scenario's (a drive key scaled or set:
    /// its limits stay the scenario's).
    pub actuator: Option<crate::plant::actuator::ActuatorSpec>,
}

/// The robots after [`Fleet::step`], robot by robot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Snapshot {
    /// The states x1..x6, 6 values a robot.
    pub x: Vec<f64>,
    /// The sensors' readings y1..y3, 3 values a robot.
    pub y: Vec<f64>,
    /// Whether |pitch| ≥ π/2.
    pub fallen: Vec<bool>,
    /// Whether the state stayed finite over the period.
    pub finite: Vec<bool>,
}

/// N robots of one scenario with their hardware, stepped together: each [`Fleet::advance`]
/// holds each robot's command (the two wheel torques, clipped to the motors' limit) over one
/// control period, with the scenario's delay, motor envelope, disturbance and sensors, the
/// plant integrated by RK4 at the scenario's dt, eight robots at a time in SIMD lanes
/// ([`HeldPlant`]). The conventions are the sampled loop's (docs/reproduction.md §11), with
/// the agent as the law.
pub struct Fleet {
    base: Scenario,
    hw: Hardware,
    plants: Vec<HeldPlant>,
    robots: Vec<Robot>,
    /// The control period in steps of dt.
    pub period_steps: usize,
    /// The scenario's delay in steps of dt.
    pub delay_steps: usize,
    /// The plant's step \[s\].
    pub dt: f64,
    /// Whether each robot's state stayed finite over the last period.
    finite: Vec<bool>,
}

impl Fleet {
    /// The most robots one fleet holds: 2^24.
    pub const MAX_ROBOTS: u64 = 1 << 24;

    /// What a robot takes in memory, about: its hardware, its share of a lane pack, and
    /// 1 KiB for what a caller keeps per robot (an episode, an env step's buffers).
    pub const ROBOT_BYTES: usize =
        std::mem::size_of::<Robot>() + std::mem::size_of::<HeldPlant>() / LANE_WIDTH + 1024;

    /// The scenario the fleet runs.
    #[must_use]
    pub fn scenario(&self) -> &Scenario {
        &self.base
    }

    /// `n` robots of `base`, which must have `[sampling]` (its period is the control period);
    /// all at rest at the origin until [`Fleet::reset`].
    ///
    /// # Errors
    /// [`Error::Scenario`] for a scenario without `[sampling]`, [`Error::InvalidInput`] for
    /// `n` = 0 or above [`Fleet::MAX_ROBOTS`], and the sampling's own errors.
    pub fn new(base: Scenario, n: usize) -> Result<Self> {
        if n == 0 || n as u64 > Fleet::MAX_ROBOTS {
            return Err(Error::input(
                "num_envs",
                format!("{n} robots: expected 1 to {}", Fleet::MAX_ROBOTS),
            ));
        }
        let hw = base.hardware.ok_or_else(|| Error::Scenario {
            path: base.origin.clone(),
            message: "the scenario has no [sampling] table: a fleet needs a control period".into(),
        })?;
        let (period_steps, delay_steps) = hw.sampling.steps(base.sim.dt)?;
        let robot = Robot {
            sensor: hw.sensor.sensor(0),
            in_flight: InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay: delay_steps,
        };
        Ok(Fleet {
            plants: vec![HeldPlant::new(); n.div_ceil(LANE_WIDTH)],
            robots: vec![robot; n],
            period_steps,
            delay_steps,
            dt: base.sim.dt,
            finite: vec![true; n],
            hw,
            base,
        })
    }

    /// The number of robots.
    #[must_use]
    pub fn len(&self) -> usize {
        self.robots.len()
    }

    /// Whether the fleet has no robot (never: [`Fleet::new`] refuses none).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.robots.is_empty()
    }

    /// The scenario's sensor noise σ \[m, rad, rad\].
    #[must_use]
    pub fn noise(&self) -> [f64; 3] {
        self.hw.sensor.noise
    }

    /// The limit on the motors' command, in its unit (`Fleet::actuator_kind`'s `command_unit`), if any.
    #[must_use]
    pub fn command_limit(&self) -> Option<f64> {
        self.hw.actuator.command_limit()
    }

    /// The torque kind's limit \[N·m\], if any (`None` too for a DC motor or a speed loop,
    /// whose limit is not a torque: [`Fleet::command_limit`]).
    #[must_use]
    pub fn torque_limit(&self) -> Option<f64> {
        let torque = self.hw.actuator.kind == crate::plant::actuator::ActuatorKind::Torque;
        self.hw.actuator.command_limit().filter(|_| torque)
    }

    /// The scenario's motors.
    #[must_use]
    pub fn actuator(&self) -> crate::plant::actuator::ActuatorSpec {
        self.hw.actuator
    }

    /// What the motors' command is: a torque, a voltage or a wheel speed.
    #[must_use]
    pub fn actuator_kind(&self) -> crate::plant::actuator::ActuatorKind {
        self.hw.actuator.kind
    }

    /// The scenario's Table 1 parameters in [`PARAM_NAMES`] order.
    #[must_use]
    pub fn params(&self) -> [f64; PARAM_COUNT] {
        self.base.design.spec.params.to_array()
    }

    /// The control period \[s\].
    #[must_use]
    pub fn period(&self) -> f64 {
        self.period_steps as f64 * self.dt
    }

    /// Table 1's parameters by name, `[(name, value)]` in SI units.
    #[must_use]
    pub fn named_params(&self) -> Vec<(&'static str, f64)> {
        PARAM_NAMES.into_iter().zip(self.params()).collect()
    }

    /// A delay \[s\] as whole steps of dt, checked as the scenario's `[sampling] delay` is.
    ///
    /// # Errors
    /// As [`SamplingSpec::steps`].
    pub fn delay_steps_of(&self, delay: f64) -> Result<usize> {
        let sampling = SamplingSpec {
            delay,
            ..self.hw.sampling
        };
        Ok(sampling.steps(self.dt)?.1)
    }

    /// Puts robot `i` (below [`Fleet::len`]) at the start `s`; returns the sensors' first
    /// reading of x0.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a robot out of range, and the errors of a plant or of
    /// sensors that cannot be (a factor that makes a parameter invalid, a negative noise).
    pub fn reset(&mut self, i: usize, s: &Start) -> Result<Output> {
        if i >= self.robots.len() {
            return Err(Error::input(
                "i",
                format!("robot {i}: the fleet has {}", self.robots.len()),
            ));
        }
        let spec = &self.base.design.spec;
        let mut variation = *self.base.plant.variation();
        for (v, f) in variation.factors.iter_mut().zip(s.factors) {
            *v *= f;
        }
        let drive = s.actuator.map_or(spec.drive, |a| a.drive());
        let plant = PlantSchedule::new(spec.params, spec.b4_sign, variation)?.with_drive(drive)?;
        let sensors = SensorSpec {
            noise: s.noise,
            ..self.hw.sensor
        };
        sensors.validate()?;
        let x0 = State::from(s.x0);
        self.plants[i / LANE_WIDTH].load(i % LANE_WIDTH, &plant, &self.base.disturbance, &x0);
        let mut sensor = sensors.sensor(s.stream);
        let y = sensor.read(&x0);
        self.robots[i] = Robot {
            sensor,
            in_flight: InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay: s.delay,
        };
        self.finite[i] = true;
        Ok(y)
    }

    /// A [`Start`] from values as a caller holds them, checked: `x0` 6 finite values,
    /// `factors` 11 (all ones when `None`), `delay` \[s\] a whole number of dt as
    /// [`Fleet::delay_steps_of`] checks it (the scenario's when `None`), `noise` the sensors'
    /// σ (the scenario's when `None`).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the argument of the wrong length or not finite, and
    /// [`Fleet::delay_steps_of`]'s.
    pub fn start_of(
        &self,
        x0: &[f64],
        factors: Option<&[f64]>,
        stream: u64,
        delay: Option<f64>,
        noise: Option<[f64; 3]>,
    ) -> Result<Start> {
        let x0: [f64; 6] = x0
            .try_into()
            .map_err(|_| Error::input("x0", format!("needs 6 values, got {}", x0.len())))?;
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(Error::input("x0", format!("{x0:?} must be finite")));
        }
        let factors = match factors {
            None => [1.0; PARAM_COUNT],
            Some(f) => f.try_into().map_err(|_| {
                Error::input(
                    "factors",
                    format!("needs {PARAM_COUNT} values, got {}", f.len()),
                )
            })?,
        };
        let delay = match delay {
            None => self.delay_steps,
            Some(d) => self.delay_steps_of(d)?,
        };
        let noise = noise.unwrap_or(self.noise());
        Ok(Start {
            x0,
            factors,
            stream,
            delay,
            noise,
            actuator: None,
        })
    }

    /// One control period of every robot, robot i commanding `torques[2i]`, `torques[2i+1]`
    /// (T_L, T_R) \[N·m\], clipped to the limit; then each robot's state, its sensors'
    /// reading (zeros, and no noise drawn, when not `read`), whether it fell (|pitch| ≥ π/2)
    /// and whether it stayed finite. For callers that hold torques as one array (the Python
    /// binding); [`Fleet::advance`] allocates nothing.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a length other than 2·[`Fleet::len`] or a torque that is
    /// not finite (naming the robot), before any robot moves.
    pub fn step(&mut self, torques: &[f64], read: bool) -> Result<Snapshot> {
        let n = self.len();
        if torques.len() != 2 * n {
            return Err(Error::input(
                "torques",
                format!("{} values, expected ({n}, 2)", torques.len()),
            ));
        }
        if let Some(k) = torques.iter().position(|v| !v.is_finite()) {
            let i = k / 2;
            return Err(Error::input(
                format!("torques[{i}]"),
                format!("{:?} is not finite", [torques[2 * i], torques[2 * i + 1]]),
            ));
        }
        self.advance(|i| Input::new(torques[2 * i], torques[2 * i + 1]));
        let mut out = Snapshot {
            x: Vec::with_capacity(6 * n),
            y: Vec::with_capacity(3 * n),
            fallen: Vec::with_capacity(n),
            finite: Vec::with_capacity(n),
        };
        for i in 0..n {
            let x = self.state(i);
            out.x.extend(x.iter());
            let y = if read { self.read(i) } else { Output::zeros() };
            out.y.extend(y.iter());
            out.fallen.push(x[2].abs() >= std::f64::consts::FRAC_PI_2);
            out.finite.push(self.finite(i));
        }
        Ok(out)
    }

    /// Parks robot `i` upright at rest until its next [`Fleet::reset`]: a robot whose episode
    /// has ended is not stepped through its fall again (a fallen lane takes the slow
    /// trigonometry of large angles, for the whole batch).
    pub fn park(&mut self, i: usize) {
        self.plants[i / LANE_WIDTH].set_state(i % LANE_WIDTH, &State::zeros());
    }

    /// Robot `i`'s state.
    #[must_use]
    pub fn state(&self, i: usize) -> State {
        self.plants[i / LANE_WIDTH].state(i % LANE_WIDTH)
    }

    /// The states of batch `c`'s robots ([`Fleet::members`]), a pack per state x1..x6, robot
    /// `i` in lane `i − members.start`.
    #[must_use]
    pub fn states_of(&self, c: usize) -> &[Pack; 6] {
        self.plants[c].x()
    }

    /// Whether robot `i`'s state stayed finite over the last period.
    #[must_use]
    pub fn finite(&self, i: usize) -> bool {
        self.finite[i]
    }

    /// The sensors' reading of robot `i`'s state (three noise draws).
    pub fn read(&mut self, i: usize) -> Output {
        let x = self.state(i);
        self.robots[i].sensor.read(&x)
    }

    /// The number of batches of [`LANE_WIDTH`] robots.
    #[must_use]
    pub fn batches(&self) -> usize {
        self.plants.len()
    }

    /// The robots of batch `c`.
    #[must_use]
    pub fn members(&self, c: usize) -> std::ops::Range<usize> {
        (c * LANE_WIDTH)..(self.robots.len().min((c + 1) * LANE_WIDTH))
    }

    /// One control period of every robot, robot i commanding `torques(i)` \[N·m\] (clipped to
    /// the motors' limit). Nothing is allocated.
    pub fn advance(&mut self, torques: impl Fn(usize) -> Input) {
        for c in 0..self.plants.len() {
            self.advance_batch(c, &torques);
        }
    }

    /// One control period of batch `c` ([`Fleet::members`]), robot i commanding `torques(i)`.
    pub fn advance_batch(&mut self, c: usize, torques: impl Fn(usize) -> Input) {
        let members = self.members(c);
        let (nsteps, dt) = (self.period_steps, self.dt);
        // Each robot's tick: the command sent now, to arrive `delay` steps later.
        for i in members.clone() {
            let st = &mut self.robots[i];
            st.in_flight
                .push(st.k + st.delay, self.hw.actuator.clip_command(&torques(i)));
            self.finite[i] = true;
        }
        let plant = &mut self.plants[c];
        if self.hw.actuator.stall_torque.is_none() {
            // Every robot ticks at a multiple of the period and its command arrives its delay
            // later: within a period, the torque of a batch changes only at its robots'
            // delays, and each span between those is stepped in lanes at once
            // (`HeldPlant::steps`). The span boundaries: 0, each delay, the period (fixed
            // arrays: nothing is allocated per step).
            let mut cuts = [nsteps; LANE_WIDTH + 2];
            cuts[0] = 0;
            // A delay of several periods lands its commands at the same offset in each
            // period: delay mod period (0, the period's start, for whole periods).
            for (slot, i) in cuts[2..].iter_mut().zip(members.clone()) {
                *slot = self.robots[i].delay % nsteps;
            }
            cuts.sort_unstable();
            let mut from = 0;
            for &to in &cuts[1..] {
                if to == from {
                    continue;
                }
                let mut torque = [Pack::default(); 2];
                let mut k = Pack::default();
                for i in members.clone() {
                    let l = i - members.start;
                    let st = &mut self.robots[i];
                    let u = st.in_flight.command_at(st.k, &mut st.command);
                    (torque[0][l], torque[1][l]) = (u[0], u[1]);
                    k[l] = st.k as f64;
                    st.k += to - from;
                }
                let ok = plant.steps(k, Pack::splat(dt), &torque, to - from);
                for i in members.clone() {
                    self.finite[i] &= ok.get(i - members.start);
                }
                from = to;
            }
        } else {
            let geometry = *self.base.plant.final_plant().params();
            for _ in 0..nsteps {
                let mut torque = [Pack::default(); 2];
                let mut t = Pack::default();
                for i in members.clone() {
                    let l = i - members.start;
                    let st = &mut self.robots[i];
                    let command = st.in_flight.command_at(st.k, &mut st.command);
                    let u = self
                        .hw
                        .actuator
                        .deliver(&geometry, &command, &plant.state(l));
                    (torque[0][l], torque[1][l]) = (u[0], u[1]);
                    t[l] = st.k as f64 * dt;
                    st.k += 1;
                }
                let ok = plant.step(t, Pack::splat(dt), &torque);
                for i in members.clone() {
                    self.finite[i] &= ok.get(i - members.start);
                }
            }
        }
    }
}
