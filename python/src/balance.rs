//! [`Balance`]: the Gymnasium environment's core, the library's [`BalanceTask`] with numpy
//! around it: an env step of N robots in one call.

use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use twip::study::balance::{Autoreset, BalanceTask, Exact, Observe, Randomize, StepBuffers};
use twip::study::fleet::Start;

use crate::fleet::{Fleet, fleet};
use crate::{arg_err, count, err, float_of, seed_of, shield, type_err};

/// N robots' episodes: the environments' core (see the module docs).
#[pyclass(module = "twip")]
pub struct Balance {
    task: BalanceTask,
    float32: bool,
    /// Time spent inside Rust stepping.
    busy: Duration,
    #[pyo3(get)]
    num_envs: usize,
    #[pyo3(get)]
    period: f64,
    #[pyo3(get)]
    command_limit: f64,
    #[pyo3(get)]
    command_unit: &'static str,
    #[pyo3(get)]
    action_bound: f64,
    #[pyo3(get)]
    params: Vec<(&'static str, f64)>,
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
        let one = |(key, value): (Bound<'_, PyAny>, Bound<'_, PyAny>)| {
            let name: String = key
                .extract()
                .map_err(|_| type_err(format!("params: the key {key}: expected a name (str)")))?;
            let values = match name.as_str() {
                "noise" => value.extract::<[f64; 3]>().map(|v| v.to_vec()).map_err(|_| {
                    arg_err(format!("params: {name}: expected three σ [m, rad, rad]"))
                })?,
                _ => vec![float_of(&value, &format!("params: {name}"))?],
            };
            Exact::of(&name, &values).map_err(err)
        };
        params.into_iter().flat_map(|d| d.iter()).map(one).collect()
    }

    /// Starts a new episode of each robot of `robots` with the exact values of `params`:
    /// their first observations (rows of [`Balance::width`]) and their starts.
    fn start(
        &mut self,
        robots: std::ops::Range<usize>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(Vec<f64>, Vec<Start>)> {
        let (w, exact) = (self.width(), Self::exact(params)?);
        let mut obs = vec![0.0; robots.len() * w];
        let rows = obs.chunks_mut(w).zip(robots);
        let starts = rows.map(|(row, i)| self.task.start(i, &exact, row).map_err(err));
        let starts = starts.collect::<PyResult<_>>()?;
        Ok((obs, starts))
    }

    /// Observations as numpy (rows of [`Balance::width`]), in the env's dtype.
    fn observations<'py>(&self, py: Python<'py>, obs: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let shape = [obs.len() / self.width(), self.width()];
        if self.float32 {
            let v = obs.iter().map(|&v| v as f32);
            return Ok(PyArray1::from_iter(py, v).reshape(shape)?.into_any());
        }
        Ok(PyArray1::from_vec(py, obs).reshape(shape)?.into_any())
    }

    /// The actions (N, 2), of either float dtype (float32 read as is), as pairs.
    fn actions(&self, actions: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
        let v = crate::floats(actions, "actions", &[self.fleet().len(), 2])?;
        Ok(v.chunks_exact(2).map(|a| [a[0], a[1]]).collect())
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
    /// `num_envs` robots' episodes of the scenario `source`.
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
            let (num_envs, period, params) = (fleet.len(), fleet.period(), fleet.named_params());
            let task = BalanceTask::new(fleet, r, observe, max_episode_steps, autoreset);
            let (command_limit, command_unit, action_bound) =
                (task.command_limit(), task.command_unit(), task.action_bound());
            Ok(Balance {
                task,
                float32,
                busy: Duration::ZERO,
                num_envs,
                period,
                command_limit,
                command_unit,
                action_bound,
                params,
            })
        })
    }

    /// Seeds robot i's episode generator with `seeds[i]` (whole numbers from 0 to 2^64 − 1).
    fn seed(&mut self, seeds: &Bound<'_, PyAny>) -> PyResult<()> {
        shield(|| {
            let seeds: Vec<Bound<'_, PyAny>> =
                seeds.extract().map_err(|_| type_err("seed: expected a list of whole numbers"))?;
            let n = self.fleet().len();
            if seeds.len() != n {
                return Err(arg_err(format!("seed: {} seeds for {n} envs", seeds.len())));
            }
            let each = seeds.iter().enumerate();
            let seeds: Vec<u64> =
                each.map(|(i, s)| seed_of(s, &format!("seed[{i}]"))).collect::<PyResult<_>>()?;
            self.task.seed(&seeds).map_err(err)
        })
    }

    /// Starts a new episode of robot `i`: its first observation and its info.
    #[pyo3(signature = (i, params=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
        params: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet().len() as u64 - 1)?;
            let (obs, starts) = self.start(i..i + 1, params)?;
            let info = PyDict::new(py);
            info.set_item("factors", PyArray1::from_slice(py, &starts[0].factors))?;
            info.set_item("delay", starts[0].delay as f64 * self.fleet().dt)?;
            info.set_item("noise", starts[0].noise.to_vec())?;
            let obs = self.observations(py, obs)?;
            Ok((obs.call_method1("reshape", (self.width(),))?, info))
        })
    }

    /// Starts a new episode of every robot: the observations and the info.
    #[pyo3(signature = (params=None))]
    fn reset_all<'py>(
        &mut self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        shield(|| {
            let (n, dt) = (self.fleet().len(), self.fleet().dt);
            let (obs, starts) = self.start(0..n, params)?;
            let each = |f: fn(&Start) -> &[f64]| starts.iter().flat_map(f).copied();
            let info = PyDict::new(py);
            let factors = PyArray1::from_iter(py, each(|s| &s.factors));
            info.set_item("factors", factors.reshape([n, 11])?)?;
            let delay = starts.iter().map(|s| s.delay as f64 * dt);
            info.set_item("delay", PyArray1::from_iter(py, delay))?;
            let noise = PyArray1::from_iter(py, each(|s| &s.noise));
            info.set_item("noise", noise.reshape([n, 3])?)?;
            for key in ["_factors", "_delay", "_noise"] {
                info.set_item(key, PyArray1::from_vec(py, vec![true; n]))?;
            }
            Ok((self.observations(py, obs)?, info))
        })
    }

    /// One env step of every robot: `(obs, reward, terminated, truncated, final)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepResult<'py>> {
        shield(|| {
            let t0 = Instant::now();
            let actions = self.actions(actions)?;
            self.task.take_actions(|i| actions[i]).map_err(err)?;
            let mut out = StepBuffers::default();
            let task = &mut self.task;
            py.detach(|| task.step(&mut out)).map_err(err)?;
            let finals = match out.finals {
                None => None,
                Some((o, m)) => Some((self.observations(py, o)?, PyArray1::from_vec(py, m))),
            };
            let result = (
                self.observations(py, out.obs)?,
                PyArray1::from_vec(py, out.rewards),
                PyArray1::from_vec(py, out.terminated),
                PyArray1::from_vec(py, out.truncated),
                finals,
            );
            self.busy += t0.elapsed();
            Ok(result)
        })
    }

    /// Robot i's state x1..x6 (for drawing it).
    fn state(&self, i: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet().len() as u64 - 1)?;
            Ok(self.fleet().state(i).into())
        })
    }

    /// Seconds spent in Rust by `step` since construction.
    #[getter]
    fn busy(&self) -> f64 {
        self.busy.as_secs_f64()
    }
}
