//! `Robots`, the Python face of the library's [`Fleet`] (the low-level API: states in,
//! torques in, states and readings out), and the fleet the Gymnasium environments step.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

pub use twip::study::fleet::Fleet;

use crate::{count, err, fits, float_of, scenario, seed_of, shield};

/// The fleet of `num_envs` robots of `source` (a path or `twip.from_toml(text)`), which must
/// have `[sampling]`: `num_envs` a whole number from 1 to [`Fleet::MAX_ROBOTS`] whose robots
/// fit in half the memory available, checked before anything is allocated.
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

/// N robots with their hardware, stepped together in Rust with the torques you give them.
#[pyclass(module = "twip")]
pub struct Robots {
    fleet: Fleet,
    #[pyo3(get)]
    num_envs: usize,
    #[pyo3(get)]
    period: f64,
    #[pyo3(get)]
    dt: f64,
    #[pyo3(get)]
    noise: [f64; 3],
    #[pyo3(get)]
    torque_limit: Option<f64>,
    #[pyo3(get)]
    command_limit: Option<f64>,
    #[pyo3(get)]
    command_unit: &'static str,
    #[pyo3(get)]
    params: Vec<(&'static str, f64)>,
}

#[pymethods]
impl Robots {
    /// `num_envs` robots of the scenario `source`, which must have `[sampling]`.
    #[new]
    fn new(source: &Bound<'_, PyAny>, num_envs: &Bound<'_, PyAny>) -> PyResult<Self> {
        shield(|| {
            let fleet = fleet(source, num_envs)?;
            Ok(Robots {
                num_envs: fleet.len(),
                period: fleet.period(),
                dt: fleet.dt,
                noise: fleet.noise(),
                torque_limit: fleet.torque_limit(),
                command_limit: fleet.command_limit(),
                command_unit: fleet.actuator_kind().command_unit(),
                params: fleet.named_params(),
                fleet,
            })
        })
    }

    /// Puts robot `i` at state `x0`; returns the sensors' first reading y.
    #[pyo3(signature = (i, x0, factors=None, stream=None, delay=None, noise=None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
        x0: &Bound<'py, PyAny>,
        factors: Option<&Bound<'py, PyAny>>,
        stream: Option<&Bound<'py, PyAny>>,
        delay: Option<&Bound<'py, PyAny>>,
        noise: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        shield(|| {
            let i = count(i, "i", 0, self.fleet.len() as u64 - 1)?;
            let stream = stream.map(|s| seed_of(s, "stream")).transpose()?;
            let delay = delay.map(|d| float_of(d, "delay")).transpose()?;
            let x0 = crate::floats(x0, "x0", &[6])?;
            let factors = factors.map(|f| crate::floats(f, "factors", &[11])).transpose()?;
            let start = self
                .fleet
                .start_of(&x0, factors.as_deref(), stream.unwrap_or(0), delay, noise)
                .map_err(err)?;
            let y = self.fleet.reset(i, &start).map_err(err)?;
            Ok(PyArray1::from_slice(py, y.as_slice()))
        })
    }

    /// One control period of every robot: `(x, y, fallen, finite)`.
    #[pyo3(signature = (torques, read=true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        torques: &Bound<'py, PyAny>,
        read: bool,
    ) -> PyResult<Stepped<'py>> {
        shield(|| {
            let n = self.fleet.len();
            let torques = crate::floats(torques, "torques", &[n, 2])?;
            let fleet = &mut self.fleet;
            let s = py.detach(|| fleet.step(&torques, read)).map_err(err)?;
            Ok((
                PyArray1::from_vec(py, s.x).reshape([n, 6])?,
                PyArray1::from_vec(py, s.y).reshape([n, 3])?,
                PyArray1::from_vec(py, s.fallen),
                PyArray1::from_vec(py, s.finite),
            ))
        })
    }
}
