//! [`Balance`]: the Gymnasium environment's core, the library's [`BalanceTask`] with numpy
//! around it — an env step of N robots (actions to torques, the robots' period,
//! observations, rewards, terminated and truncated, the autoresets with their episodes drawn
//! in Rust) in one call.

use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use twip::study::balance::{Autoreset, BalanceTask, Exact, Observe, Randomize, StepBuffers};

use crate::fleet::{Fleet, fleet};
use crate::{arg_err, count, err, float_of, seed_of, shield, type_err};

/// N robots' episodes: the environments' core (see the module docs).
#[pyclass(module = "twip")]
pub struct Balance {
    task: BalanceTask,
    float32: bool,
    /// Time spent inside Rust stepping.
    busy: Duration,
}

impl Balance {
    /// The robots.
    fn fleet(&self) -> &Fleet {
        self.task.fleet()
    }

    /// Observation width.
    fn width(&self) -> usize {
        self.task.width()
    }

    /// The exact values of `params` (`{name: value}`, `delay` [s], `noise` [m, rad, rad]).
    fn exact(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<Exact>> {
        let mut out = Vec::new();
        for (key, value) in params.into_iter().flat_map(|d| d.iter()) {
            let name: String = key
                .extract()
                .map_err(|_| type_err(format!("params: the key {key}: expected a name (str)")))?;
            let values = if name == "noise" {
                let v: [f64; 3] = value.extract().map_err(|_| {
                    arg_err(format!("params: {name}: expected three σ [m, rad, rad]"))
                })?;
                v.to_vec()
            } else {
                vec![float_of(&value, &format!("params: {name}"))?]
            };
            out.push(Exact::of(&name, &values).map_err(err)?);
        }
        Ok(out)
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

    /// The actions (N, 2) of either float dtype, as pairs.
    fn actions(&self, actions: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
        let n = self.fleet().len();
        let wrong = |shape: &[usize]| {
            arg_err(format!(
                "actions: shape {shape:?}, expected ({n}, 2) floats in [-1, 1]"
            ))
        };
        if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f32>>() {
            let v = a.as_array();
            if v.shape() != [n, 2] {
                return Err(wrong(v.shape()));
            }
            return Ok((0..n)
                .map(|i| [f64::from(v[[i, 0]]), f64::from(v[[i, 1]])])
                .collect());
        }
        let a: PyReadonlyArray2<'_, f64> = actions.extract().map_err(|_| {
            arg_err(format!(
                "actions: expected a float32 or float64 array of shape ({n}, 2)"
            ))
        })?;
        let v = a.as_array();
        if v.shape() != [n, 2] {
            return Err(wrong(v.shape()));
        }
        Ok((0..n).map(|i| [v[[i, 0]], v[[i, 1]]]).collect())
    }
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
    /// `num_envs` robots of the scenario `source` (a path or `twip.from_toml(text)`, with `[sampling]`).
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
            let fleet = fleet(source, num_envs)?;
            let mut r = Randomize::default();
            for (key, value) in randomize.into_iter().flat_map(|d| d.iter()) {
                let name: String = key.extract().map_err(|_| {
                    type_err(format!("randomize: the key {key}: expected a name (str)"))
                })?;
                let w = float_of(&value, &format!("randomize: {name}"))?;
                r.set(&fleet, &name, w).map_err(err)?;
            }
            let observe = Observe::from_name(observe).map_err(err)?;
            let autoreset = Autoreset::from_name(autoreset).map_err(err)?;
            Ok(Balance {
                task: BalanceTask::new(fleet, r, observe, max_episode_steps, autoreset),
                float32,
                busy: Duration::ZERO,
            })
        })
    }

    /// Seeds robot i's episode generator with `seeds[i]` (whole numbers from 0 to 2^64 − 1).
    fn seed(&mut self, seeds: &Bound<'_, PyAny>) -> PyResult<()> {
        shield(|| {
            let seeds: Vec<Bound<'_, PyAny>> = seeds
                .try_iter()
                .and_then(|it| it.collect::<PyResult<_>>())
                .map_err(|_| type_err("seed: expected a list of whole numbers"))?;
            if seeds.len() != self.fleet().len() {
                return Err(arg_err(format!(
                    "seed: {} seeds for {} envs",
                    seeds.len(),
                    self.fleet().len()
                )));
            }
            let seeds = seeds
                .iter()
                .enumerate()
                .map(|(i, s)| seed_of(s, &format!("seed[{i}]")))
                .collect::<PyResult<Vec<u64>>>()?;
            self.task.seed(&seeds).map_err(err)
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
            let i = count(i, "i", 0, self.fleet().len() as u64 - 1)?;
            let mut obs = vec![0.0; self.width()];
            let exact = Self::exact(params)?;
            let start = self.task.start(i, &exact, &mut obs).map_err(err)?;
            let info = PyDict::new(py);
            info.set_item("factors", PyArray1::from_slice(py, &start.factors))?;
            info.set_item("delay", start.delay as f64 * self.fleet().dt)?;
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
            let (w, n) = (self.width(), self.fleet().len());
            let mut obs = vec![0.0; n * w];
            let (mut factors, mut delay, mut noise) = (Vec::new(), Vec::new(), Vec::new());
            let exact = Self::exact(params)?;
            for i in 0..n {
                let start = self
                    .task
                    .start(i, &exact, &mut obs[i * w..(i + 1) * w])
                    .map_err(err)?;
                factors.extend_from_slice(&start.factors);
                delay.push(start.delay as f64 * self.fleet().dt);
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
            let i = count(i, "i", 0, self.fleet().len() as u64 - 1)?;
            Ok(self.fleet().state(i).into())
        })
    }

    /// The number of robots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.fleet().len()
    }

    /// The env step: the scenario's control period [s].
    #[getter]
    fn period(&self) -> f64 {
        self.fleet().period()
    }

    /// The torque [N·m] that an action of 1 commands: the motors' limit, 10 N·m without one.
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.task.torque_limit()
    }

    /// The scenario's Table 1 parameters, `[(name, value)]` in SI units.
    #[getter]
    fn params(&self) -> Vec<(&'static str, f64)> {
        self.fleet().named_params()
    }

    /// Seconds spent in Rust by `step` since construction, from the actions read to the
    /// results built as numpy arrays (the rest of a step's time is Python's overhead).
    #[getter]
    fn busy(&self) -> f64 {
        self.busy.as_secs_f64()
    }
}

impl Balance {
    fn step_in<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepResult<'py>> {
        let t0 = Instant::now();
        let actions = self.actions(actions)?;
        self.task.take_actions(|i| actions[i]).map_err(err)?;
        let mut out = StepBuffers::default();
        let task = &mut self.task;
        py.detach(|| task.step(&mut out)).map_err(err)?;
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
