//! `Robots`, the Python face of the library's [`Fleet`] (the low-level API: states in,
//! torques in, states and readings out), and the fleet the Gymnasium environments step.

use std::f64::consts::FRAC_PI_2;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use twip::model::{Input, Output};
pub use twip::study::fleet::{Fleet, Start};

use crate::{arg_err, count, err, fits, float_of, scenario, seed_of, shield};

/// The fleet of `num_envs` robots of `source` (a path or `twip.from_toml(text)`), which must have
/// `[sampling]`: `num_envs` a whole number from 1 to [`Fleet::MAX_ROBOTS`] whose robots fit in
/// half the memory available, checked before anything is allocated.
pub fn fleet(source: &Bound<'_, PyAny>, num_envs: &Bound<'_, PyAny>) -> PyResult<Fleet> {
    let n = count(num_envs, "num_envs", 1, Fleet::MAX_ROBOTS)?;
    fits("num_envs", n as u128 * Fleet::ROBOT_BYTES as u128)?;
    Fleet::new(scenario(source)?, n).map_err(err)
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
    /// `num_envs` robots of the scenario `source` (a path or `twip.from_toml(text)`), which must have a
    /// `[sampling]` table (its period is the control period); all at rest at the origin until
    /// [`Robots::reset`].
    #[new]
    fn new(source: &Bound<'_, PyAny>, num_envs: &Bound<'_, PyAny>) -> PyResult<Self> {
        shield(|| {
            Ok(Robots {
                fleet: fleet(source, num_envs)?,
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
