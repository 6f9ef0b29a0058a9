//! [`Balance`]: the Gymnasium environment's core, every part of an env step in one call into
//! Rust — actions to torques, the robots' period ([`Fleet::advance`]), observations, rewards,
//! terminated and truncated, and the autoresets with their episodes drawn in Rust.
//!
//! Each robot has its own episode generator (ChaCha8, seeded by [`Balance::seed`]); an
//! episode's draws come in a fixed order whatever is randomised (19 uniforms in [−1, 1): six
//! for x0, eleven for the parameters' factors, one for the delay, one for the noise; then 64
//! bits for the sensor stream), so robot i seeded s is the single env seeded s, step for step.

use std::f64::consts::FRAC_PI_2;
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use twip::model::Input;

use twip::params::PARAM_NAMES;

use crate::fleet::{Fleet, Start, fleet};
use crate::{arg_err, count, err, float_of, seed_of, shield, type_err};

/// The largest |x1|, |x3|, |x5| of a reset state: the paper's x0 (the rates start at zero).
pub const RESET_BOUND: [f64; 6] = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0];

/// The reward's weights on x1² … x6²: position, speed, pitch (1/(π/2)², so a fall costs 1),
/// pitch rate, yaw, yaw rate.
const WEIGHTS: [f64; 6] = [0.1, 0.01, 1.0 / (FRAC_PI_2 * FRAC_PI_2), 0.01, 0.1, 0.01];

/// The reward's weight on |a|², a the action in [−1, 1]².
const ACTION_WEIGHT: f64 = 0.001;

/// The observation space's bound on every entry: f32's largest (a state that is no longer
/// finite is reported as ±this).
const BOUND: f64 = f32::MAX as f64;

/// What happens after an episode ends (Gymnasium's autoreset modes; `None` for the single
/// env, which its caller resets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Autoreset {
    None,
    NextStep,
    SameStep,
}

/// Per-episode randomisation: spreads of the parameters' factors (1 + w·U(−1, 1)), the
/// largest delay (in steps of dt; uniform over 0..=max) and the noise's spread.
#[derive(Debug, Clone, Copy, Default)]
struct Randomize {
    spreads: [f64; 11],
    delay: Option<usize>,
    noise: Option<f64>,
}

/// The bounded reward, in [0, 1]: 1 − min(1, Σ wᵢ·xᵢ² + 0.001·|a|²), 0 on an ending fall.
fn reward(x: &[f64; 6], a: [f64; 2], terminated: bool) -> f64 {
    let mut cost = ACTION_WEIGHT * (a[0] * a[0] + a[1] * a[1]);
    for (xi, w) in x.iter().zip(WEIGHTS) {
        cost += w * xi * xi;
    }
    // Beyond 1 and NaN alike cost 1.
    if terminated || cost.is_nan() || cost > 1.0 {
        cost = 1.0;
    }
    1.0 - cost
}

/// An observation entry within ±[`BOUND`] (NaN as +BOUND).
fn bounded(v: f64) -> f64 {
    if v.is_nan() {
        BOUND
    } else {
        v.clamp(-BOUND, BOUND)
    }
}

/// N robots' episodes: the environments' core (see the module docs).
#[pyclass(module = "twip")]
pub struct Balance {
    fleet: Fleet,
    rngs: Vec<ChaCha8Rng>,
    /// Steps of each robot's episode.
    steps: Vec<u64>,
    /// The robots whose episode ended at the last step (next-step autoreset).
    done: Vec<bool>,
    /// Whether each robot has been reset once: a step before that is refused.
    started: Vec<bool>,
    randomize: Randomize,
    sensors: bool,
    float32: bool,
    max_steps: u64,
    autoreset: Autoreset,
    limit: f64,
    /// The clipped actions of the step.
    actions: Vec<[f64; 2]>,
    /// Time spent inside Rust stepping.
    busy: Duration,
}

impl Balance {
    /// Observation width.
    fn width(&self) -> usize {
        if self.sensors { 3 } else { 6 }
    }

    /// The draws of robot i's next episode from its generator.
    fn draw(&mut self, i: usize) -> Start {
        let rng = &mut self.rngs[i];
        let mut u = [0.0; 19];
        for v in &mut u {
            *v = 2.0 * rng.random::<f64>() - 1.0;
        }
        let stream = rng.next_u64() >> 1;
        let r = &self.randomize;
        Start {
            x0: std::array::from_fn(|j| RESET_BOUND[j] * u[j]),
            factors: std::array::from_fn(|j| 1.0 + r.spreads[j] * u[6 + j]),
            stream,
            delay: match r.delay {
                None => self.fleet.delay_steps,
                // Uniform over 0..=max steps.
                Some(max) => (((u[17] + 1.0) / 2.0 * (max + 1) as f64) as usize).min(max),
            },
            noise: {
                let s = r.noise.map_or(1.0, |w| 1.0 + w * u[18]);
                self.fleet.noise().map(|v| v * s)
            },
        }
    }

    /// Sets the exact values of `params` (`{name: value}`, `delay` [s], `noise` [m, rad,
    /// rad]) in an episode's start.
    fn set_params(&self, start: &mut Start, params: &Bound<'_, PyDict>) -> PyResult<()> {
        let nominal = self.fleet.params();
        for (key, value) in params.iter() {
            let name: String = key
                .extract()
                .map_err(|_| type_err(format!("params: the key {key}: expected a name (str)")))?;
            let bad = |why: String| arg_err(format!("params: {name}: {why}"));
            match name.as_str() {
                "delay" => {
                    let d = float_of(&value, &format!("params: {name}"))?;
                    start.delay = self
                        .fleet
                        .delay_steps_of(d)
                        .map_err(|e| bad(e.to_string()))?;
                }
                "noise" => {
                    start.noise = value
                        .extract()
                        .map_err(|_| bad("expected three σ [m, rad, rad]".into()))?;
                }
                _ => {
                    let j = PARAM_NAMES.iter().position(|p| *p == name).ok_or_else(|| {
                        bad(format!(
                            "unknown; expected one of {PARAM_NAMES:?}, delay or noise"
                        ))
                    })?;
                    let v = float_of(&value, &format!("params: {name}"))?;
                    if !(v.is_finite() && v > 0.0) {
                        return Err(bad(format!("{v} must be a finite positive value")));
                    }
                    start.factors[j] = v / nominal[j];
                }
            }
        }
        Ok(())
    }

    /// Starts robot i's episode at `start`, writing its first observation to `obs`.
    fn restart(&mut self, i: usize, start: &Start, obs: &mut [f64]) -> twip::Result<()> {
        let y = self.fleet.reset(i, start)?;
        self.steps[i] = 0;
        self.done[i] = false;
        self.started[i] = true;
        let v: &[f64] = if self.sensors {
            y.as_slice()
        } else {
            &start.x0
        };
        for (o, v) in obs.iter_mut().zip(v) {
            *o = bounded(*v);
        }
        Ok(())
    }

    /// Starts robot i's next episode (with exact values from `params`); returns its start and
    /// writes its first observation to `obs`.
    fn start(
        &mut self,
        i: usize,
        params: Option<&Bound<'_, PyDict>>,
        obs: &mut [f64],
    ) -> PyResult<Start> {
        let mut start = self.draw(i);
        if let Some(p) = params {
            self.set_params(&mut start, p)?;
        }
        self.restart(i, &start, obs).map_err(err)?;
        Ok(start)
    }

    /// The step of every robot after [`Balance::take_actions`], batch by batch: the period,
    /// then each robot's observation, reward, ends and autoreset (see `step`).
    fn advance_all(&mut self, out: &mut StepBuffers) -> twip::Result<()> {
        let w = self.width();
        let n = self.fleet.len();
        for c in 0..self.fleet.batches() {
            let (actions, limit) = (&self.actions, self.limit);
            self.fleet.advance_batch(c, |i| {
                Input::new(actions[i][0] * limit, actions[i][1] * limit)
            });
            for i in self.fleet.members(c) {
                let row = &mut out.obs[i * w..(i + 1) * w];
                if self.autoreset == Autoreset::NextStep && self.done[i] {
                    // The episode ended at the last step: this step starts the next one.
                    let start = self.draw(i);
                    self.restart(i, &start, row)?;
                    continue;
                }
                let x: [f64; 6] = self.fleet.state(i).into();
                self.steps[i] += 1;
                // (A NaN pitch is a fall too.)
                let term = !self.fleet.finite(i) || x[2].is_nan() || x[2].abs() >= FRAC_PI_2;
                let trunc = !term && self.steps[i] >= self.max_steps;
                if self.sensors {
                    let y = self.fleet.read(i);
                    for (o, v) in row.iter_mut().zip(y.iter()) {
                        *o = bounded(*v);
                    }
                } else {
                    for (o, v) in row.iter_mut().zip(x) {
                        *o = bounded(v);
                    }
                }
                out.rewards[i] = reward(&x, self.actions[i], term);
                (out.terminated[i], out.truncated[i]) = (term, trunc);
                match self.autoreset {
                    Autoreset::NextStep if term || trunc => {
                        // Reset at the next step; until then the robot is parked (its
                        // observation is already written).
                        self.done[i] = true;
                        self.fleet.park(i);
                    }
                    Autoreset::SameStep if term || trunc => {
                        let (final_obs, mask) = out
                            .finals
                            .get_or_insert_with(|| (vec![0.0; n * w], vec![false; n]));
                        final_obs[i * w..(i + 1) * w].copy_from_slice(row);
                        mask[i] = true;
                        let start = self.draw(i);
                        self.restart(i, &start, row)?;
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Observations as numpy, in the env's dtype.
    fn observations<'py>(&self, py: Python<'py>, obs: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let rows = obs.len() / self.width();
        if self.float32 {
            let v: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
            Ok(PyArray1::from_vec(py, v)
                .reshape([rows, self.width()])?
                .into_any())
        } else {
            Ok(PyArray1::from_vec(py, obs)
                .reshape([rows, self.width()])?
                .into_any())
        }
    }

    /// The actions (N, 2) of any float dtype, checked and clipped to [−1, 1].
    fn take_actions(&mut self, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.fleet.len();
        if let Some(i) = self.started.iter().position(|s| !s) {
            return Err(arg_err(format!(
                "step before reset: env {i} has not been reset; call reset() first"
            )));
        }
        let wrong = |shape: &[usize]| {
            arg_err(format!(
                "actions: shape {shape:?}, expected ({n}, 2) floats in [-1, 1]"
            ))
        };
        let mut take = |i: usize, a: [f64; 2]| -> PyResult<()> {
            if !(a[0].is_finite() && a[1].is_finite()) {
                return Err(arg_err(format!("actions[{i}]: {a:?} is not finite")));
            }
            self.actions[i] = a.map(|v| v.clamp(-1.0, 1.0));
            Ok(())
        };
        if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f32>>() {
            let v = a.as_array();
            if v.shape() != [n, 2] {
                return Err(wrong(v.shape()));
            }
            for i in 0..n {
                take(i, [f64::from(v[[i, 0]]), f64::from(v[[i, 1]])])?;
            }
        } else {
            let a: PyReadonlyArray2<'_, f64> = actions.extract().map_err(|_| {
                arg_err(format!(
                    "actions: expected a float32 or float64 array of shape ({n}, 2)"
                ))
            })?;
            let v = a.as_array();
            if v.shape() != [n, 2] {
                return Err(wrong(v.shape()));
            }
            for i in 0..n {
                take(i, [v[[i, 0]], v[[i, 1]]])?;
            }
        }
        Ok(())
    }
}

/// What a step writes, before it is handed to Python.
struct StepBuffers {
    obs: Vec<f64>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    /// Same-step autoresets: the final observations and which robots have one.
    finals: Option<(Vec<f64>, Vec<bool>)>,
}

/// What one env step returns: observations, rewards, terminated, truncated, and for the
/// same-step autoreset the final observations of the episodes that ended (with their mask).
type StepResult<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Option<(Bound<'py, PyAny>, Bound<'py, PyArray1<bool>>)>,
);

#[pymethods]
impl Balance {
    /// `num_envs` robots of the scenario `source` (path or TOML text, with `[sampling]`).
    /// `randomize`: `{name: w}` spreads of Table 1 factors (1 + w·U(−1, 1), 0 ≤ w < 1),
    /// `delay`: the largest delay [s] (uniform over the whole steps of dt up to it), `noise`:
    /// the spread of the sensors' σ. `observe`: `"state"` or `"sensors"`. `autoreset`:
    /// `"next_step"`, `"same_step"` or `"none"`.
    #[new]
    #[pyo3(signature = (source, num_envs, randomize=None, observe="state", float32=false,
        max_episode_steps=None, autoreset="none"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        source: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        randomize: Option<&Bound<'_, PyDict>>,
        observe: &str,
        float32: bool,
        max_episode_steps: Option<&Bound<'_, PyAny>>,
        autoreset: &str,
    ) -> PyResult<Self> {
        shield(|| {
            let max_episode_steps = max_episode_steps
                .map(|m| crate::whole(m, "max_episode_steps", 1, u64::MAX))
                .transpose()?;
            Self::build(
                fleet(source, num_envs)?,
                randomize,
                observe,
                float32,
                max_episode_steps,
                autoreset,
            )
        })
    }

    /// Seeds robot i's episode generator with `seeds[i]` (whole numbers from 0 to 2^64 − 1).
    fn seed(&mut self, seeds: &Bound<'_, PyAny>) -> PyResult<()> {
        shield(|| {
            let seeds: Vec<Bound<'_, PyAny>> = seeds
                .try_iter()
                .and_then(|it| it.collect::<PyResult<_>>())
                .map_err(|_| type_err("seed: expected a list of whole numbers"))?;
            if seeds.len() != self.fleet.len() {
                return Err(arg_err(format!(
                    "seed: {} seeds for {} envs",
                    seeds.len(),
                    self.fleet.len()
                )));
            }
            let seeds = seeds
                .iter()
                .enumerate()
                .map(|(i, s)| seed_of(s, &format!("seed[{i}]")))
                .collect::<PyResult<Vec<u64>>>()?;
            self.rngs = seeds.into_iter().map(ChaCha8Rng::seed_from_u64).collect();
            Ok(())
        })
    }

    /// Starts a new episode of robot `i` from its generator, with exact values from `params`.
    /// Returns its first observation and its info: `factors` (on Table 1's parameters),
    /// `delay` [s] and `noise` [m, rad, rad].
    #[pyo3(signature = (i, params=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
        params: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet.len() as u64 - 1)?;
            let mut obs = vec![0.0; self.width()];
            let start = self.start(i, params, &mut obs)?;
            let info = PyDict::new(py);
            info.set_item("factors", PyArray1::from_slice(py, &start.factors))?;
            info.set_item("delay", start.delay as f64 * self.fleet.dt)?;
            info.set_item("noise", start.noise.to_vec())?;
            let obs = self.observations(py, obs)?;
            Ok((obs.call_method1("reshape", (self.width(),))?, info))
        })
    }

    /// Starts a new episode of every robot; returns the observations (N, width) and the
    /// episodes' info as the vector env reports it: `factors` (N, 11), `delay` (N,) [s] and
    /// `noise` (N, 3) [m, rad, rad], each with its mask `_factors`, `_delay`, `_noise`.
    #[pyo3(signature = (params=None))]
    fn reset_all<'py>(
        &mut self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        shield(|| {
            let (w, n) = (self.width(), self.fleet.len());
            let mut obs = vec![0.0; n * w];
            let (mut factors, mut delay, mut noise) = (Vec::new(), Vec::new(), Vec::new());
            for i in 0..n {
                let start = self.start(i, params, &mut obs[i * w..(i + 1) * w])?;
                factors.extend_from_slice(&start.factors);
                delay.push(start.delay as f64 * self.fleet.dt);
                noise.extend_from_slice(&start.noise);
            }
            let info = PyDict::new(py);
            let all = || PyArray1::from_vec(py, vec![true; n]);
            info.set_item("factors", PyArray1::from_vec(py, factors).reshape([n, 11])?)?;
            info.set_item("_factors", all())?;
            info.set_item("delay", PyArray1::from_vec(py, delay))?;
            info.set_item("_delay", all())?;
            info.set_item("noise", PyArray1::from_vec(py, noise).reshape([n, 3])?)?;
            info.set_item("_noise", all())?;
            Ok((self.observations(py, obs)?, info))
        })
    }

    /// One env step of every robot, robot i taking `actions[i]` in [−1, 1]² (float32 or
    /// float64, clipped), scaled to ±torque_limit and held over the period. Returns
    /// `(obs, reward, terminated, truncated, final)`, `final` being `(final_obs, mask)` when
    /// same-step autoresets restarted episodes at this step and `None` otherwise. Refused
    /// before every robot has been reset once.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepResult<'py>> {
        shield(|| self.step_in(py, actions))
    }

    /// Robot i's state x1..x6 (for drawing it).
    fn state(&self, i: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet.len() as u64 - 1)?;
            Ok(self.fleet.state(i).into())
        })
    }

    /// The number of robots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.fleet.len()
    }

    /// The env step: the scenario's control period [s].
    #[getter]
    fn period(&self) -> f64 {
        self.fleet.period()
    }

    /// The torque [N·m] that an action of 1 commands: the motors' limit, 10 N·m without one.
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.limit
    }

    /// The scenario's Table 1 parameters, `[(name, value)]` in SI units.
    #[getter]
    fn params(&self) -> Vec<(&'static str, f64)> {
        self.fleet.named_params()
    }

    /// Seconds spent in Rust by `step` since construction, from the actions read to the
    /// results built as numpy arrays (the rest of a step's time is Python's overhead).
    #[getter]
    fn busy(&self) -> f64 {
        self.busy.as_secs_f64()
    }
}

impl Balance {
    /// The core of `Balance(...)`, its arguments checked.
    fn build(
        fleet: Fleet,
        randomize: Option<&Bound<'_, PyDict>>,
        observe: &str,
        float32: bool,
        max_episode_steps: Option<u64>,
        autoreset: &str,
    ) -> PyResult<Self> {
        let sensors = match observe {
            "state" => false,
            "sensors" => true,
            _ => {
                return Err(arg_err(format!(
                    "observe: {observe:?}; expected 'state' or 'sensors'"
                )));
            }
        };
        let autoreset = match autoreset {
            "none" => Autoreset::None,
            "next_step" | "NextStep" => Autoreset::NextStep,
            "same_step" | "SameStep" => Autoreset::SameStep,
            _ => {
                return Err(arg_err(format!(
                    "autoreset_mode: {autoreset:?}; expected next_step or same_step"
                )));
            }
        };
        let mut r = Randomize::default();
        for (key, value) in randomize.into_iter().flat_map(|d| d.iter()) {
            let name: String = key.extract().map_err(|_| {
                type_err(format!("randomize: the key {key}: expected a name (str)"))
            })?;
            let w = float_of(&value, &format!("randomize: {name}"))?;
            match name.as_str() {
                "delay" => {
                    if w.is_nan() || w < 0.0 {
                        return Err(arg_err(format!(
                            "randomize: delay = {w}; the largest delay [s] must be >= 0"
                        )));
                    }
                    let max = fleet
                        .delay_steps_of(w)
                        .map_err(|e| arg_err(format!("randomize: delay = {w}: {e}")))?;
                    r.delay = Some(max);
                }
                _ => {
                    if !(0.0..1.0).contains(&w) {
                        return Err(arg_err(format!(
                            "randomize: {name} = {w}; the spread must be in [0, 1)"
                        )));
                    }
                    if name == "noise" {
                        r.noise = Some(w);
                    } else {
                        let j = PARAM_NAMES.iter().position(|p| *p == name).ok_or_else(|| {
                            arg_err(format!(
                                "randomize: unknown parameter {name:?}; expected one of \
                                 {PARAM_NAMES:?}, delay or noise"
                            ))
                        })?;
                        r.spreads[j] = w;
                    }
                }
            }
        }
        let n = fleet.len();
        Ok(Balance {
            limit: fleet.torque_limit().unwrap_or(10.0),
            fleet,
            rngs: (0..n as u64).map(ChaCha8Rng::seed_from_u64).collect(),
            steps: vec![0; n],
            done: vec![false; n],
            started: vec![false; n],
            randomize: r,
            sensors,
            float32,
            max_steps: max_episode_steps.unwrap_or(u64::MAX),
            autoreset,
            actions: vec![[0.0; 2]; n],
            busy: Duration::ZERO,
        })
    }

    fn step_in<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepResult<'py>> {
        let t0 = Instant::now();
        self.take_actions(actions)?;
        let (n, w) = (self.fleet.len(), self.width());
        let mut out = StepBuffers {
            obs: vec![0.0; n * w],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            finals: None,
        };
        py.detach(|| self.advance_all(&mut out)).map_err(err)?;
        let StepBuffers {
            obs,
            rewards,
            terminated,
            truncated,
            finals,
        } = out;
        let finals = match finals {
            None => None,
            Some((o, m)) => Some((self.observations(py, o)?, PyArray1::from_vec(py, m))),
        };
        let out = (
            self.observations(py, obs)?,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            finals,
        );
        self.busy += t0.elapsed();
        Ok(out)
    }
}
