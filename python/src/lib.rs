//! `twip._twip`: the Python binding layer of `twip`, thin over the library's public API.
//!
//! - [`run_scenario`]: a scenario (file or TOML text) run for each controller, as `twip run`
//!   runs it, with its indices and its trace as numpy arrays;
//! - [`design`]: the design's matrices (A, B, K, L1, G, …) as numpy arrays;
//! - [`Robots`]: N robots with their hardware (sampled command, delay, motors, sensors),
//!   stepped together in Rust with the torques an agent chose: the core of the Gymnasium
//!   environment and its vector form (`twip/envs.py`).
//!
//! Errors raise `twip.Error` (a `ValueError`) with the library's message. The GIL is released
//! while Rust simulates.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use twip::ismc::ControllerKind;
use twip::model::{Input, Output, State};
use twip::scenario::Scenario;
use twip::sim::{Recorder, Sample, TickInfo};

create_exception!(
    _twip,
    Error,
    pyo3::exceptions::PyValueError,
    "An error of twip: bad input (which file, key or parameter, and why), as the CLI prints it."
);

fn err(e: twip::Error) -> PyErr {
    Error::new_err(e.to_string())
}

/// The scenario of `source`: a path to a TOML file, or the TOML text itself.
fn scenario(source: &str) -> PyResult<Scenario> {
    let path = Path::new(source);
    if !source.contains('\n') && path.is_file() {
        return Scenario::load(path).map_err(err);
    }
    if source.contains('\n') || source.contains('=') {
        return Scenario::from_toml(source, Path::new("<text>")).map_err(err);
    }
    Err(Error::new_err(format!(
        "{source}: no such scenario file (nor TOML text)"
    )))
}

/// The controllers named, or the scenario's.
fn controllers(s: &Scenario, names: Option<Vec<String>>) -> PyResult<Vec<ControllerKind>> {
    match names {
        None => Ok(s.controllers.clone()),
        Some(names) => names
            .iter()
            .map(|n| ControllerKind::from_name(n).map_err(err))
            .collect(),
    }
}

/// Keeps every `every`-th trace row (none when `every` is `None`), in the columns of the CLI's
/// trace files.
struct Rows {
    every: Option<usize>,
    count: usize,
    data: Vec<f64>,
}

impl Rows {
    fn keep(&mut self) -> bool {
        let keep = self.every.is_some_and(|e| self.count.is_multiple_of(e));
        self.count += 1;
        keep
    }
}

impl Recorder for Rows {
    fn record(&mut self, sample: &Sample) -> twip::Result<()> {
        if self.keep() {
            self.data
                .extend_from_slice(&twip::io::trace::trace_row(sample));
        }
        Ok(())
    }

    fn record_tick(&mut self, sample: &Sample, tick: &TickInfo) -> twip::Result<()> {
        if self.keep() {
            self.data
                .extend_from_slice(&twip::io::trace::trace_row(sample));
            self.data.extend_from_slice(&[
                tick.y[0],
                tick.y[1],
                tick.y[2],
                tick.cmd[0],
                tick.cmd[1],
            ]);
        }
        Ok(())
    }
}

/// One controller's run of a scenario: its outcome, indices and trace.
#[pyclass(frozen, module = "twip")]
struct Run {
    /// The controller's name.
    #[pyo3(get)]
    controller: String,
    /// How the run ended, as `indices.csv` writes it (`completed`, `fell at t = …`, …).
    #[pyo3(get)]
    outcome: String,
    /// Whether the run completed (upright and finite to the end).
    #[pyo3(get)]
    completed: bool,
    /// ∫ t·e² dt, ∫ t·|e| dt, ∫ e² dt, ∫ |e| dt of x1, x3, x5 (shape (3,)).
    #[pyo3(get)]
    itse: Py<PyArray1<f64>>,
    #[pyo3(get)]
    itae: Py<PyArray1<f64>>,
    #[pyo3(get)]
    ise: Py<PyArray1<f64>>,
    #[pyo3(get)]
    iae: Py<PyArray1<f64>>,
    /// The 2 % settling time of x1, x3, x5 [s], `None` where not settled.
    #[pyo3(get)]
    settling_time: Vec<Option<f64>>,
    /// Peak |u| [N·m], ∫ |u|² dt, total variation of u per second [N·m/s], and the share of
    /// u's power above 10 Hz (`None` for a run too short to tell).
    #[pyo3(get)]
    peak_torque: f64,
    #[pyo3(get)]
    effort: f64,
    #[pyo3(get)]
    chattering: f64,
    #[pyo3(get)]
    hf_share: Option<f64>,
    /// The reaching time of the sliding variable [s], if it reached its band.
    #[pyo3(get)]
    reaching_time: Option<f64>,
    /// The time of the last sample [s].
    #[pyo3(get)]
    t_last: f64,
    /// The trace: one numpy array per column of the CLI's trace file (`t`, `x1`, …, and for a
    /// sampled run `y1`, …, `cmd_r`); empty when run with `trace=False`.
    #[pyo3(get)]
    trace: Py<PyDict>,
}

#[pymethods]
impl Run {
    fn __repr__(&self) -> String {
        format!(
            "Run(controller={:?}, outcome={:?})",
            self.controller, self.outcome
        )
    }
}

fn array(py: Python<'_>, v: Vec<f64>) -> Py<PyArray1<f64>> {
    PyArray1::from_vec(py, v).unbind()
}

/// Runs the scenario `source` (a TOML file's path or TOML text) for each controller (the
/// scenario's own list by default), as `twip run` does: the same numbers, bit for bit.
/// Returns `{controller name: Run}`. `trace=False` keeps no trace; `every=N` keeps every N-th
/// row.
#[pyfunction]
#[pyo3(signature = (source, controllers=None, trace=true, every=1))]
fn run_scenario<'py>(
    py: Python<'py>,
    source: &str,
    controllers: Option<Vec<String>>,
    trace: bool,
    every: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if every == 0 {
        return Err(Error::new_err("every: must be at least 1"));
    }
    let s = scenario(source)?;
    let kinds = self::controllers(&s, controllers)?;
    let results = py.detach(|| {
        kinds
            .iter()
            .map(|&kind| {
                let mut rows = Rows {
                    every: trace.then_some(every),
                    count: 0,
                    data: Vec::new(),
                };
                let summary = s.run(kind, &mut rows)?;
                let width = if s.runs_continuous(kind) {
                    twip::io::trace::TRACE_WIDTH
                } else {
                    twip::io::trace::TRACE_WIDTH + twip::io::trace::TICK_COLUMNS.len()
                };
                Ok((kind, summary, rows.data, width))
            })
            .collect::<twip::Result<Vec<_>>>()
    });
    let out = PyDict::new(py);
    for (kind, summary, data, width) in results.map_err(err)? {
        let columns = twip::io::trace::TRACE_COLUMNS
            .iter()
            .chain(twip::io::trace::TICK_COLUMNS.iter())
            .take(width);
        let table = PyDict::new(py);
        let n = data.len() / width;
        for (c, name) in columns.enumerate() {
            let col: Vec<f64> = (0..n).map(|r| data[r * width + c]).collect();
            table.set_item(*name, array(py, col))?;
        }
        let pick = |f: fn(&twip::indices::ErrorIndices) -> f64| {
            array(py, summary.outputs.iter().map(f).collect())
        };
        let run = Run {
            controller: kind.name().to_string(),
            outcome: summary.outcome.to_string(),
            completed: summary.outcome.completed(),
            itse: pick(|e| e.itse),
            itae: pick(|e| e.itae),
            ise: pick(|e| e.ise),
            iae: pick(|e| e.iae),
            settling_time: summary.outputs.iter().map(|e| e.settling_time).collect(),
            peak_torque: summary.control.peak_torque,
            effort: summary.control.effort,
            chattering: summary.control.chattering,
            hf_share: summary.control.hf_share,
            reaching_time: summary.reaching_time,
            t_last: summary.t_last,
            trace: table.unbind(),
        };
        out.set_item(kind.name(), Py::new(py, run)?)?;
    }
    Ok(out)
}

/// A matrix as a 2-D numpy array.
fn matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<f64> = (0..R)
        .flat_map(|i| (0..C).map(move |j| m[(i, j)]))
        .collect();
    PyArray1::from_vec(py, rows).reshape([R, C])
}

/// The design of the scenario `source` (path or TOML text; the paper's without one): numpy
/// arrays `A`, `B`, `C` (the linearised plant), `K` (u = −K·x), `L1`, `Aq`, `Bq`, `Lq`, `Fy`,
/// `F1` (the reduced-order observer, Eq. 65), `G` and `GB_inv` (the sliding surface),
/// `K_lqr` when the scenario has LQR weights, and the poles `poles` (eig(A − B·K)),
/// `observer_poles` (eig(Aq)) as complex arrays.
#[pyfunction]
#[pyo3(signature = (source=None))]
fn design<'py>(py: Python<'py>, source: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
    let d = match source {
        Some(src) => scenario(src)?.design,
        None => twip::design::Design::new(twip::design::DesignSpec::default()).map_err(err)?,
    };
    let summary = d.summary().map_err(err)?;
    let out = PyDict::new(py);
    let o = &d.observer;
    out.set_item("A", matrix(py, &d.linear.a)?)?;
    out.set_item("B", matrix(py, &d.linear.b)?)?;
    out.set_item("C", matrix(py, &d.linear.c)?)?;
    out.set_item("K", matrix(py, d.ismc.k_gain())?)?;
    out.set_item("L1", matrix(py, &o.l1)?)?;
    out.set_item("Aq", matrix(py, &o.aq)?)?;
    out.set_item("Bq", matrix(py, &o.bq)?)?;
    out.set_item("Lq", matrix(py, &o.lq)?)?;
    out.set_item("Fy", matrix(py, &o.fy)?)?;
    out.set_item("F1", matrix(py, &o.f1)?)?;
    out.set_item("G", matrix(py, d.ismc.g())?)?;
    out.set_item("GB_inv", matrix(py, d.ismc.gb_inv())?)?;
    if let Some(l) = &d.lqr {
        let k = &l.k;
        let rows: Vec<f64> = (0..k.nrows())
            .flat_map(|i| (0..k.ncols()).map(move |j| k[(i, j)]))
            .collect();
        out.set_item(
            "K_lqr",
            PyArray1::from_vec(py, rows).reshape([k.nrows(), k.ncols()])?,
        )?;
    }
    let complex = |poles: &[[f64; 2]]| -> PyResult<Py<PyAny>> {
        let numpy = py.import("numpy")?;
        let re: Vec<f64> = poles.iter().map(|p| p[0]).collect();
        let im: Vec<f64> = poles.iter().map(|p| p[1]).collect();
        let j = numpy.getattr("complex128")?.call1((0.0, 1.0))?;
        let z = PyArray1::from_vec(py, re)
            .into_any()
            .add(PyArray1::from_vec(py, im).into_any().mul(j)?)?;
        Ok(z.unbind())
    };
    out.set_item("poles", complex(&summary.placed_poles)?)?;
    out.set_item("observer_poles", complex(&summary.observer_poles)?)?;
    Ok(out)
}

/// One robot's hardware between actions: the sensors, the commands on their way, the command
/// at the motors, its step count.
#[derive(Clone)]
struct Station {
    sensor: twip::plant::sensor::Sensor,
    /// Commands on their way to the motors.
    in_flight: twip::sim::InFlight,
    command: Input,
    k: usize,
    /// This robot's delay, in steps of dt.
    delay: usize,
}

/// N robots with their hardware, stepped together: each `step` holds each robot's action (the
/// two wheel torques it commands, clipped to the motors' limit) over one control period, with
/// the scenario's delay, motor envelope, disturbance and sensors, the plant integrated by RK4
/// at the scenario's dt, eight robots at a time in SIMD lanes (`twip::sim::HeldPlant`). The
/// conventions are the sampled loop's (docs/reproduction.md §11), with the agent as the law.
#[pyclass(module = "twip")]
struct Robots {
    base: Scenario,
    plants: Vec<twip::sim::HeldPlant>,
    stations: Vec<Station>,
    period_steps: usize,
    delay_steps: usize,
    dt: f64,
}

#[pymethods]
impl Robots {
    /// `num_envs` robots of the scenario `source` (path or TOML text), which must have a
    /// `[sampling]` table (its period is the control period); all at rest at the origin until
    /// [`Robots::reset`].
    #[new]
    fn new(source: &str, num_envs: usize) -> PyResult<Self> {
        let base = scenario(source)?;
        let hw = base.hardware.ok_or_else(|| {
            Error::new_err(
                "the scenario has no [sampling] table: the environment needs a control period",
            )
        })?;
        let (period_steps, delay_steps) = hw.sampling.steps(base.sim.dt).map_err(err)?;
        if num_envs == 0 {
            return Err(Error::new_err("num_envs: must be at least 1"));
        }
        let chunks = num_envs.div_ceil(twip::sim::LANE_WIDTH);
        let station = Station {
            sensor: hw.sensor.sensor(0),
            in_flight: twip::sim::InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay: delay_steps,
        };
        Ok(Robots {
            plants: vec![twip::sim::HeldPlant::new(); chunks],
            stations: vec![station; num_envs],
            period_steps,
            delay_steps,
            dt: base.sim.dt,
            base,
        })
    }

    /// The number of robots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.stations.len()
    }

    /// The control period [s] and the plant's step dt [s].
    #[getter]
    fn period(&self) -> f64 {
        self.period_steps as f64 * self.dt
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// The scenario's sensor noise σ [m, rad, rad].
    #[getter]
    fn noise(&self) -> [f64; 3] {
        self.base.hardware.map_or([0.0; 3], |h| h.sensor.noise)
    }

    /// The motors' torque limit [N·m], `None` for none.
    #[getter]
    fn torque_limit(&self) -> Option<f64> {
        self.base.hardware.and_then(|h| h.actuator.torque_limit)
    }

    /// Puts robot `i` at state `x0` (6 values) with its Table 1 parameters scaled by `factors`
    /// (11 values in the order d, m_b, m_w, l, r, i1, i2, i3, j, j_v, g; all ones by default)
    /// and its sensor noise drawn from stream `stream` of the scenario's sensor seed.
    /// `delay` [s] replaces the scenario's delay for this robot (a whole number of dt, at most
    /// the period) and `noise` [m, rad, rad] its sensors' standard deviations. Returns the
    /// sensors' first reading y (3 values).
    #[pyo3(signature = (i, x0, factors=None, stream=0, delay=None, noise=None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        x0: PyReadonlyArray1<'py, f64>,
        factors: Option<PyReadonlyArray1<'py, f64>>,
        stream: u64,
        delay: Option<f64>,
        noise: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if i >= self.stations.len() {
            return Err(Error::new_err(format!(
                "i: {i} is not below num_envs = {}",
                self.stations.len()
            )));
        }
        let x0 = x0.as_slice()?;
        let x0: [f64; 6] = x0
            .try_into()
            .map_err(|_| Error::new_err(format!("x0: needs 6 values, got {}", x0.len())))?;
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(Error::new_err(format!("x0: {x0:?} must be finite")));
        }
        let spec = &self.base.design.spec;
        let mut variation = *self.base.plant.variation();
        if let Some(f) = factors {
            let f = f.as_slice()?;
            let f: [f64; 11] = f.try_into().map_err(|_| {
                Error::new_err(format!("factors: needs 11 values, got {}", f.len()))
            })?;
            for (v, fi) in variation.factors.iter_mut().zip(f) {
                *v *= fi;
            }
        }
        let plant = twip::variation::PlantSchedule::new(spec.params, spec.b4_sign, variation)
            .map_err(err)?;
        let hw = self.base.hardware.expect("checked at construction");
        let delay = match delay {
            None => self.delay_steps,
            Some(d) => {
                let sampling = twip::sim::SamplingSpec {
                    delay: d,
                    ..hw.sampling
                };
                sampling.steps(self.dt).map_err(err)?.1
            }
        };
        let mut spec = hw.sensor;
        if let Some(sigma) = noise {
            spec.noise = sigma;
            spec.validate().map_err(err)?;
        }
        let lanes = twip::sim::LANE_WIDTH;
        self.plants[i / lanes].load(i % lanes, &plant, &self.base.disturbance, &State::from(x0));
        let mut sensor = spec.sensor(stream);
        let y = sensor.read(&State::from(x0));
        self.stations[i] = Station {
            sensor,
            in_flight: twip::sim::InFlight::default(),
            command: Input::zeros(),
            k: 0,
            delay,
        };
        Ok(PyArray1::from_vec(py, y.iter().copied().collect()))
    }

    /// The scenario's Table 1 parameters, `{name: value}` in SI units (d, m_b, m_w, l, r, i1,
    /// i2, i3, j, j_v, g): what `reset`'s factors scale.
    #[getter]
    fn params(&self) -> Vec<(&'static str, f64)> {
        let p = &self.base.design.spec.params;
        vec![
            ("d", p.d),
            ("m_b", p.m_b),
            ("m_w", p.m_w),
            ("l", p.l),
            ("r", p.r),
            ("i1", p.i1),
            ("i2", p.i2),
            ("i3", p.i3),
            ("j", p.j),
            ("j_v", p.j_v),
            ("g", p.g),
        ]
    }

    /// One control period of every robot, robot i commanding `torques[i]` = (T_L, T_R) [N·m]
    /// (clipped to the limit). Returns `(x, y, fallen, finite)`: the states after the period
    /// (shape (N, 6)), the sensors' readings of them (N, 3; zeros with `read=False`, which
    /// draws no noise), whether |pitch| ≥ π/2 and whether the state is finite.
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (torques, read=true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        torques: PyReadonlyArray2<'py, f64>,
        read: bool,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let n = self.stations.len();
        let shape = torques.as_array().shape().to_vec();
        if shape != [n, 2] {
            return Err(Error::new_err(format!(
                "torques: shape {shape:?}, expected ({n}, 2)"
            )));
        }
        let torques: Vec<f64> = torques.as_array().iter().copied().collect();
        let (x, y, fallen, finite) = py.detach(|| self.advance(&torques, read));
        Ok((
            PyArray1::from_vec(py, x).reshape([n, 6])?,
            PyArray1::from_vec(py, y).reshape([n, 3])?,
            PyArray1::from_vec(py, fallen),
            PyArray1::from_vec(py, finite),
        ))
    }
}

impl Robots {
    /// [`Robots::step`] without Python: states, readings, fallen, finite.
    fn advance(
        &mut self,
        torques: &[f64],
        read: bool,
    ) -> (Vec<f64>, Vec<f64>, Vec<bool>, Vec<bool>) {
        use twip::lti::pack::Pack;
        let hw = self.base.hardware.expect("checked at construction");
        let lanes = twip::sim::LANE_WIDTH;
        let n = self.stations.len();
        let (nsteps, dt) = (self.period_steps, self.dt);
        let geometry = *self.base.plant.final_plant().params();
        let envelope = hw.actuator.stall_torque.is_some();
        // Each robot's tick: the command sent now, to arrive `delay` steps later.
        for (i, st) in self.stations.iter_mut().enumerate() {
            let u = hw
                .actuator
                .clip_command(&Input::new(torques[2 * i], torques[2 * i + 1]));
            st.in_flight.push(st.k + st.delay, u);
        }
        let mut finite = vec![true; n];
        if !envelope {
            // Every robot ticks at a multiple of the period and its command arrives its delay
            // later: within a period, the torque of a batch of lanes changes only at the lanes'
            // delays, and each span between those is stepped in lanes at once
            // (`HeldPlant::steps`).
            for (c, plant) in self.plants.iter_mut().enumerate() {
                let members = (c * lanes)..(n.min((c + 1) * lanes));
                // (A fixed array: nothing is allocated per step.)
                let mut cuts = [nsteps; twip::sim::LANE_WIDTH + 2];
                cuts[0] = 0;
                for (slot, i) in cuts[2..].iter_mut().zip(members.clone()) {
                    *slot = self.stations[i].delay.min(nsteps);
                }
                cuts.sort_unstable();
                let mut distinct = [0usize; twip::sim::LANE_WIDTH + 2];
                let mut m = 0;
                for &c in &cuts {
                    if m == 0 || distinct[m - 1] != c {
                        distinct[m] = c;
                        m += 1;
                    }
                }
                for span in distinct[..m].windows(2) {
                    let (from, to) = (span[0], span[1]);
                    let mut torque = [Pack::default(); 2];
                    let mut k = Pack::default();
                    for i in members.clone() {
                        let l = i - c * lanes;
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
                        finite[i] &= ok.get(i - c * lanes);
                    }
                }
            }
        } else {
            for (c, plant) in self.plants.iter_mut().enumerate() {
                let members = (c * lanes)..(n.min((c + 1) * lanes));
                for _ in 0..nsteps {
                    let mut torque = [Pack::default(); 2];
                    let mut t = Pack::default();
                    for i in members.clone() {
                        let l = i - c * lanes;
                        let st = &mut self.stations[i];
                        if let Some(u) = st.in_flight.arrived(st.k) {
                            st.command = u;
                        }
                        let u = hw.actuator.deliver(&geometry, &st.command, &plant.state(l));
                        (torque[0][l], torque[1][l]) = (u[0], u[1]);
                        t[l] = st.k as f64 * dt;
                        st.k += 1;
                    }
                    let ok = plant.step(t, Pack::splat(dt), &torque);
                    for i in members.clone() {
                        finite[i] &= ok.get(i - c * lanes);
                    }
                }
            }
        }
        let mut x = Vec::with_capacity(6 * n);
        let mut y = Vec::with_capacity(3 * n);
        let mut fallen = Vec::with_capacity(n);
        for (i, st) in self.stations.iter_mut().enumerate() {
            let xi = self.plants[i / lanes].state(i % lanes);
            x.extend(xi.iter());
            let yi: Output = if read {
                st.sensor.read(&xi)
            } else {
                Output::zeros()
            };
            y.extend(yi.iter());
            fallen.push(xi[2].abs() >= FRAC_PI_2);
        }
        (x, y, fallen, finite)
    }
}

/// The module `twip._twip`.
#[pymodule]
fn _twip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_class::<Run>()?;
    m.add_class::<Robots>()?;
    Ok(())
}
