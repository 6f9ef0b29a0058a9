//! N robots with their hardware, stepped together: [`Fleet`] (Rust) and its Python face
//! [`Robots`] (the low-level API: states in, torques in, states and readings out).

use std::f64::consts::FRAC_PI_2;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use twip::lti::pack::Pack;
use twip::model::{Input, Output, State};
use twip::scenario::Scenario;
use twip::sim::{HeldPlant, InFlight, LANE_WIDTH};

use crate::{Class, arg_err, count, err, fits, float_of, raise, scenario, seed_of, shield};

/// The names of Table 1's parameters in the order of the factors (`d`, `m_b`, …, `g`).
pub const PARAMETERS: [&str; 11] = [
    "d", "m_b", "m_w", "l", "r", "i1", "i2", "i3", "j", "j_v", "g",
];

/// The most robots one fleet holds (a `Robots`, a `Balance`, a vector env): 2^24.
pub const MAX_ROBOTS: u64 = 1 << 24;

/// What a robot takes in memory, about: its station, its share of a lane pack, its episode
/// generator, and an env step's buffers and numpy arrays.
const ROBOT_BYTES: usize =
    std::mem::size_of::<Station>() + std::mem::size_of::<HeldPlant>() / LANE_WIDTH + 1024;

/// One robot's hardware between actions: the sensors, the commands on their way, the command
/// at the motors, its step count.
#[derive(Clone)]
struct Station {
    sensor: twip::plant::sensor::Sensor,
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
    pub factors: [f64; 11],
    /// The sensor noise's stream of the scenario's sensor seed.
    pub stream: u64,
    /// The delay in steps of dt (at most `MAX_DELAY_PERIODS` periods).
    pub delay: usize,
    /// The sensors' σ [m, rad, rad].
    pub noise: [f64; 3],
}

/// N robots of one scenario with their hardware, stepped together: each [`Fleet::advance`]
/// holds each robot's command (the two wheel torques, clipped to the motors' limit) over one
/// control period, with the scenario's delay, motor envelope, disturbance and sensors, the
/// plant integrated by RK4 at the scenario's dt, eight robots at a time in SIMD lanes
/// ([`HeldPlant`]). The conventions are the sampled loop's (docs/reproduction.md §11), with
/// the agent as the law.
pub struct Fleet {
    pub base: Scenario,
    hw: twip::sim::Hardware,
    plants: Vec<HeldPlant>,
    stations: Vec<Station>,
    pub period_steps: usize,
    pub delay_steps: usize,
    pub dt: f64,
    /// Whether each robot's state stayed finite over the last period.
    finite: Vec<bool>,
}

impl Fleet {
    /// `num_envs` robots of `source` (path or TOML text), which must have `[sampling]`; all
    /// at rest at the origin until [`Fleet::reset`]. `num_envs` is a whole number from 1 to
    /// [`MAX_ROBOTS`] whose robots fit in half the memory available, checked before anything
    /// is allocated.
    pub fn new(source: &Bound<'_, PyAny>, num_envs: &Bound<'_, PyAny>) -> PyResult<Self> {
        let n = count(num_envs, "num_envs", 1, MAX_ROBOTS)?;
        fits("num_envs", n as u128 * ROBOT_BYTES as u128)?;
        let base = scenario(source)?;
        let hw = base.hardware.ok_or_else(|| {
            raise(
                Class::Scenario,
                "the scenario has no [sampling] table: the environment needs a control period",
            )
        })?;
        let (period_steps, delay_steps) = hw.sampling.steps(base.sim.dt).map_err(err)?;
        let station = Station {
            sensor: hw.sensor.sensor(0),
            in_flight: InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay: delay_steps,
        };
        Ok(Fleet {
            plants: vec![HeldPlant::new(); n.div_ceil(LANE_WIDTH)],
            stations: vec![station; n],
            period_steps,
            delay_steps,
            dt: base.sim.dt,
            finite: vec![true; n],
            hw,
            base,
        })
    }

    /// The number of robots.
    pub fn len(&self) -> usize {
        self.stations.len()
    }

    /// The scenario's sensor noise σ [m, rad, rad].
    pub fn noise(&self) -> [f64; 3] {
        self.hw.sensor.noise
    }

    /// The motors' torque limit [N·m], if any.
    pub fn torque_limit(&self) -> Option<f64> {
        self.hw.actuator.torque_limit
    }

    /// The scenario's Table 1 parameters in [`PARAMETERS`] order.
    pub fn params(&self) -> [f64; 11] {
        let p = &self.base.design.spec.params;
        [
            p.d, p.m_b, p.m_w, p.l, p.r, p.i1, p.i2, p.i3, p.j, p.j_v, p.g,
        ]
    }

    /// The control period [s].
    pub fn period(&self) -> f64 {
        self.period_steps as f64 * self.dt
    }

    /// Table 1's parameters by name, `[(name, value)]` in SI units.
    pub fn named_params(&self) -> Vec<(&'static str, f64)> {
        PARAMETERS.into_iter().zip(self.params()).collect()
    }

    /// A delay [s] as whole steps of dt, checked as the scenario's `[sampling] delay` is.
    pub fn delay_steps_of(&self, delay: f64) -> twip::Result<usize> {
        let sampling = twip::sim::SamplingSpec {
            delay,
            ..self.hw.sampling
        };
        Ok(sampling.steps(self.dt)?.1)
    }

    /// Puts robot `i` (below [`Fleet::len`]) at the start `s`; returns the sensors' first
    /// reading of x0.
    pub fn reset(&mut self, i: usize, s: &Start) -> twip::Result<Output> {
        let spec = &self.base.design.spec;
        let mut variation = *self.base.plant.variation();
        for (v, f) in variation.factors.iter_mut().zip(s.factors) {
            *v *= f;
        }
        let plant = twip::variation::PlantSchedule::new(spec.params, spec.b4_sign, variation)?;
        let sensors = twip::plant::sensor::SensorSpec {
            noise: s.noise,
            ..self.hw.sensor
        };
        sensors.validate()?;
        let x0 = State::from(s.x0);
        self.plants[i / LANE_WIDTH].load(i % LANE_WIDTH, &plant, &self.base.disturbance, &x0);
        let mut sensor = sensors.sensor(s.stream);
        let y = sensor.read(&x0);
        self.stations[i] = Station {
            sensor,
            in_flight: InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay: s.delay,
        };
        self.finite[i] = true;
        Ok(y)
    }

    /// Parks robot `i` upright at rest until its next [`Fleet::reset`]: a robot whose episode
    /// has ended is not stepped through its fall again (a fallen lane takes the slow
    /// trigonometry of large angles, for the whole batch).
    pub fn park(&mut self, i: usize) {
        self.plants[i / LANE_WIDTH].set_state(i % LANE_WIDTH, &State::zeros());
    }

    /// Robot `i`'s state.
    pub fn state(&self, i: usize) -> State {
        self.plants[i / LANE_WIDTH].state(i % LANE_WIDTH)
    }

    /// Whether robot `i`'s state stayed finite over the last period.
    pub fn finite(&self, i: usize) -> bool {
        self.finite[i]
    }

    /// The sensors' reading of robot `i`'s state (three noise draws).
    pub fn read(&mut self, i: usize) -> Output {
        let x = self.state(i);
        self.stations[i].sensor.read(&x)
    }

    /// The number of batches of [`LANE_WIDTH`] robots.
    pub fn batches(&self) -> usize {
        self.plants.len()
    }

    /// The robots of batch `c`.
    pub fn members(&self, c: usize) -> std::ops::Range<usize> {
        (c * LANE_WIDTH)..(self.stations.len().min((c + 1) * LANE_WIDTH))
    }

    /// One control period of every robot, robot i commanding `torques(i)` [N·m] (clipped to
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
            let st = &mut self.stations[i];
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
                *slot = self.stations[i].delay % nsteps;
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
                    let st = &mut self.stations[i];
                    if let Some(u) = st.in_flight.arrived(st.k) {
                        st.command = u;
                    }
                    (torque[0][l], torque[1][l]) = (st.command[0], st.command[1]);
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
                    let st = &mut self.stations[i];
                    if let Some(u) = st.in_flight.arrived(st.k) {
                        st.command = u;
                    }
                    let u = self
                        .hw
                        .actuator
                        .deliver(&geometry, &st.command, &plant.state(l));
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

/// What `Robots.step` returns: the states, the readings, fallen, finite.
type Stepped<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

/// N robots with their hardware, stepped together in Rust with the torques you give them (the
/// low-level API under the Gymnasium environments: no episodes, rewards or resets of its own).
#[pyclass(module = "twip")]
pub struct Robots {
    fleet: Fleet,
}

#[pymethods]
impl Robots {
    /// `num_envs` robots of the scenario `source` (path or TOML text), which must have a
    /// `[sampling]` table (its period is the control period); all at rest at the origin until
    /// [`Robots::reset`].
    #[new]
    fn new(source: &Bound<'_, PyAny>, num_envs: &Bound<'_, PyAny>) -> PyResult<Self> {
        shield(|| {
            Ok(Robots {
                fleet: Fleet::new(source, num_envs)?,
            })
        })
    }

    /// The number of robots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.fleet.len()
    }

    /// The control period [s].
    #[getter]
    fn period(&self) -> f64 {
        self.fleet.period()
    }

    /// The plant's step dt [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.fleet.dt
    }

    /// The scenario's sensor noise σ [m, rad, rad].
    #[getter]
    fn noise(&self) -> [f64; 3] {
        self.fleet.noise()
    }

    /// The motors' torque limit [N·m], `None` for none.
    #[getter]
    fn torque_limit(&self) -> Option<f64> {
        self.fleet.torque_limit()
    }

    /// The scenario's Table 1 parameters, `[(name, value)]` in SI units (d, m_b, m_w, l, r,
    /// i1, i2, i3, j, j_v, g): what `reset`'s factors scale.
    #[getter]
    fn params(&self) -> Vec<(&'static str, f64)> {
        self.fleet.named_params()
    }

    /// Puts robot `i` at state `x0` (6 values) with its Table 1 parameters scaled by `factors`
    /// (11 values in the order of `params`; all ones by default) and its sensor noise drawn
    /// from stream `stream` of the scenario's sensor seed. `delay` [s] replaces the scenario's
    /// delay for this robot (a whole number of dt, at most ten periods) and `noise`
    /// [m, rad, rad] its sensors' standard deviations. Returns the sensors' first reading y
    /// (3 values).
    #[pyo3(signature = (i, x0, factors=None, stream=None, delay=None, noise=None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
        x0: PyReadonlyArray1<'py, f64>,
        factors: Option<PyReadonlyArray1<'py, f64>>,
        stream: Option<&Bound<'py, PyAny>>,
        delay: Option<&Bound<'py, PyAny>>,
        noise: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet.len() as u64 - 1)?;
            let stream = stream
                .map(|s| seed_of(s, "stream"))
                .transpose()?
                .unwrap_or(0);
            let delay = delay.map(|d| float_of(d, "delay")).transpose()?;
            self.reset_in(py, i, x0, factors, stream, delay, noise)
        })
    }

    /// One control period of every robot, robot i commanding `torques[i]` = (T_L, T_R) [N·m]
    /// (clipped to the limit; NaN or ∞ refused, naming the robot). Returns
    /// `(x, y, fallen, finite)`: the states after the period (shape (N, 6)), the sensors'
    /// readings of them (N, 3; zeros with `read=False`, which draws no noise), whether
    /// |pitch| ≥ π/2 and whether the state stayed finite.
    #[pyo3(signature = (torques, read=true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        torques: PyReadonlyArray2<'py, f64>,
        read: bool,
    ) -> PyResult<Stepped<'py>> {
        shield(|| self.step_in(py, torques, read))
    }
}

impl Robots {
    #[allow(clippy::too_many_arguments)]
    fn reset_in<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        x0: PyReadonlyArray1<'py, f64>,
        factors: Option<PyReadonlyArray1<'py, f64>>,
        stream: u64,
        delay: Option<f64>,
        noise: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x0 = x0.as_slice()?;
        let x0: [f64; 6] = x0
            .try_into()
            .map_err(|_| arg_err(format!("x0: needs 6 values, got {}", x0.len())))?;
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(arg_err(format!("x0: {x0:?} must be finite")));
        }
        let factors = match factors {
            None => [1.0; 11],
            Some(f) => {
                let f = f.as_slice()?;
                f.try_into()
                    .map_err(|_| arg_err(format!("factors: needs 11 values, got {}", f.len())))?
            }
        };
        let delay = match delay {
            None => self.fleet.delay_steps,
            Some(d) => self.fleet.delay_steps_of(d).map_err(err)?,
        };
        let start = Start {
            x0,
            factors,
            stream,
            delay,
            noise: noise.unwrap_or(self.fleet.noise()),
        };
        let y = self.fleet.reset(i, &start).map_err(err)?;
        Ok(PyArray1::from_vec(py, y.iter().copied().collect()))
    }

    fn step_in<'py>(
        &mut self,
        py: Python<'py>,
        torques: PyReadonlyArray2<'py, f64>,
        read: bool,
    ) -> PyResult<Stepped<'py>> {
        let n = self.fleet.len();
        let shape = torques.as_array().shape().to_vec();
        if shape != [n, 2] {
            return Err(arg_err(format!(
                "torques: shape {shape:?}, expected ({n}, 2)"
            )));
        }
        let torques: Vec<f64> = torques.as_array().iter().copied().collect();
        if let Some(k) = torques.iter().position(|v| !v.is_finite()) {
            return Err(arg_err(format!(
                "torques[{}]: {:?} is not finite",
                k / 2,
                [torques[k - k % 2], torques[k - k % 2 + 1]]
            )));
        }
        let fleet = &mut self.fleet;
        let (x, y, fallen, finite) = py.detach(|| {
            fleet.advance(|i| Input::new(torques[2 * i], torques[2 * i + 1]));
            let mut x = Vec::with_capacity(6 * n);
            let mut y = Vec::with_capacity(3 * n);
            let mut fallen = Vec::with_capacity(n);
            let mut finite = Vec::with_capacity(n);
            for i in 0..n {
                let xi = fleet.state(i);
                x.extend(xi.iter());
                let yi = if read { fleet.read(i) } else { Output::zeros() };
                y.extend(yi.iter());
                fallen.push(xi[2].abs() >= FRAC_PI_2);
                finite.push(fleet.finite(i));
            }
            (x, y, fallen, finite)
        });
        Ok((
            PyArray1::from_vec(py, x).reshape([n, 6])?,
            PyArray1::from_vec(py, y).reshape([n, 3])?,
            PyArray1::from_vec(py, fallen),
            PyArray1::from_vec(py, finite),
        ))
    }
}
