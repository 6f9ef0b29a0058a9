//! Scenarios from Python: [`run_scenario`] (as `twip run`), [`design`] (the design's
//! matrices) and [`sweep`] (as `twip sweep`, the rows as numpy columns).

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use twip::io::trace::TraceTable;
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{Shard, SweepFlags, SweepSpec, csv_header, csv_record, run_sweep};

use crate::{arg_err, count, err, fits, scenario, seed_of, shield};

/// A list of names for argument `what`: one `str`, or a sequence of them.
pub(crate) fn names(ob: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<Vec<String>>> {
    let Some(ob) = ob.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(one) = ob.extract::<String>() {
        return Ok(Some(vec![one]));
    }
    ob.extract::<Vec<String>>().map(Some).map_err(|_| {
        crate::type_err(format!(
            "{what}: expected a name or a list of names, got {}",
            crate::repr(ob)
        ))
    })
}

/// The controllers named, or the scenario's.
fn controllers(s: &Scenario, names: Option<Vec<String>>) -> PyResult<Vec<ControllerKind>> {
    match names {
        None => Ok(s.controllers.clone()),
        Some(names) => names
            .iter()
            .map(|n| ControllerKind::from_name(n).map_err(|e| arg_err(format!("controllers: {e}"))))
            .collect(),
    }
}

/// One controller's run of a scenario: its outcome, indices and trace.
#[pyclass(frozen, module = "twip")]
pub struct Run {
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

pub(crate) fn array(py: Python<'_>, v: Vec<f64>) -> Py<PyArray1<f64>> {
    PyArray1::from_vec(py, v).unbind()
}

/// The bytes of a trace kept in memory per row and column: the row in Rust, then its column
/// as a numpy array.
const TRACE_CELL_BYTES: u128 = 2 * 8;

/// Runs the scenario `source` (a path, `str` or `os.PathLike`, or `twip.from_toml(text)`) for each
/// controller (the scenario's own list by default), as `twip run` does: the same numbers,
/// bit for bit. Returns `{controller name: Run}`. `trace=False` keeps no trace; `every=N`
/// keeps every N-th row (default 1). A trace that would take more than half the memory
/// available is refused before the run (keep fewer rows with `every`, or none).
#[pyfunction]
#[pyo3(signature = (source, controllers=None, trace=true, every=None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    controllers: Option<&Bound<'py, PyAny>>,
    trace: bool,
    every: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| run_scenario_in(py, source, names(controllers, "controllers")?, trace, every))
}

fn run_scenario_in<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    controllers: Option<Vec<String>>,
    trace: bool,
    every: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let every = match every {
        None => 1,
        Some(e) => count(e, "every", 1, u64::MAX)?,
    };
    let s = scenario(source)?;
    let kinds = self::controllers(&s, controllers)?;
    if trace {
        let rows = (s.sim.steps / every + 1) as u128;
        let width = (twip::io::trace::TRACE_WIDTH + twip::io::trace::TICK_COLUMNS.len()) as u128;
        fits(
            "trace",
            rows * width * TRACE_CELL_BYTES * kinds.len() as u128,
        )?;
    }
    let results = py.detach(|| {
        kinds
            .iter()
            .map(|&kind| {
                // Reserved once (the memory check above counted it), never doubled as it grows.
                let kept = if trace { s.sim.steps / every + 1 } else { 0 };
                let mut table = TraceTable::new(if trace { every } else { 0 }, kept);
                let summary = s.run(kind, &mut table)?;
                Ok((kind, summary, table))
            })
            .collect::<twip::Result<Vec<_>>>()
    });
    let out = PyDict::new(py);
    for (kind, summary, rows) in results.map_err(err)? {
        let table = PyDict::new(py);
        for (name, col) in rows.columns() {
            table.set_item(name, array(py, col))?;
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

/// The design of the scenario `source` (a path or `twip.from_toml(text)`; the paper's without one): numpy
/// arrays `A`, `B`, `C` (the linearised plant), `K` (u = −K·x), `L1`, `Aq`, `Bq`, `Lq`, `Fy`,
/// `F1` (the reduced-order observer, Eq. 65), `G` and `GB_inv` (the sliding surface),
/// `K_lqr` when the scenario has LQR weights, and the poles `poles` (eig(A − B·K)),
/// `observer_poles` (eig(Aq)) as complex arrays.
#[pyfunction]
#[pyo3(signature = (source=None))]
pub fn design<'py>(
    py: Python<'py>,
    source: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| design_in(py, source))
}

fn design_in<'py>(
    py: Python<'py>,
    source: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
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

/// The columns of `sweep.csv` that hold whole numbers, text and booleans (the rest are
/// floats, empty cells NaN).
const INTEGER_COLUMNS: [&str; 2] = ["point", "sample"];
const TEXT_COLUMNS: [&str; 2] = ["controller", "outcome"];

/// Runs a sweep of the scenario `source` as `twip sweep` does, without writing files, and
/// returns its rows as `{column: numpy array}` in the columns of `sweep.csv` (the same
/// numbers, bit for bit): `point` and `sample` as int64, `controller` and `outcome` as str,
/// `holds` as bool, the rest float64 (NaN where the CSV cell is empty: no fall, not settled).
/// `set`: axes `"KEY=START:STOP:N"` or `"KEY=V1,V2,…"`; `monte_carlo`: samples per point;
/// `spread`: `"uniform:W"` or `"normal:SIGMA"`; `seed`: the samples' base seed; `perturb`:
/// Table 1 names or key paths; `controllers`: names (the scenario's by default). The rows
/// are kept in memory: a sweep whose rows would take more than half the memory available is
/// refused before it runs (the CLI's `twip sweep` streams them to a file instead).
#[pyfunction]
#[pyo3(signature = (source, set=None, monte_carlo=None, spread="uniform:0.1", seed=None,
    perturb=None, controllers=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    set: Option<&Bound<'py, PyAny>>,
    monte_carlo: Option<&Bound<'py, PyAny>>,
    spread: &str,
    seed: Option<&Bound<'py, PyAny>>,
    perturb: Option<&Bound<'py, PyAny>>,
    controllers: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| {
        let flags = Flags {
            set: names(set, "set")?,
            monte_carlo: monte_carlo
                .map(|m| count(m, "monte_carlo", 1, u64::MAX))
                .transpose()?,
            spread: spread.to_string(),
            seed: seed.map(|s| seed_of(s, "seed")).transpose()?.unwrap_or(1),
            perturb: names(perturb, "perturb")?,
            controllers: names(controllers, "controllers")?,
        };
        sweep_in(py, source, flags)
    })
}

/// `sweep`'s arguments, checked.
struct Flags {
    set: Option<Vec<String>>,
    monte_carlo: Option<usize>,
    spread: String,
    seed: u64,
    perturb: Option<Vec<String>>,
    controllers: Option<Vec<String>>,
}

/// The bytes a sweep row takes in memory beyond the row itself, per column: its text cell
/// and its numpy cell.
const SWEEP_CELL_BYTES: u128 = 64;

fn sweep_in<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    f: Flags,
) -> PyResult<Bound<'py, PyDict>> {
    let Flags {
        set,
        monte_carlo,
        spread,
        seed,
        perturb,
        controllers,
    } = f;
    let base = scenario(source)?;
    let kinds = controllers
        .map(|names| self::controllers(&base, Some(names)))
        .transpose()?;
    let flags = SweepFlags {
        axes: set.unwrap_or_default(),
        samples: monte_carlo,
        spread: Some(spread),
        seed,
        perturb,
        controllers: kinds,
        shard: Shard::all(),
    };
    let spec = SweepSpec::from_flags(&flags, base.controllers.len()).map_err(err)?;
    spec.check().map_err(err)?;
    let runs = twip::sweep::checked_point_count(&spec).unwrap_or(u128::MAX)
        * spec
            .controllers
            .as_ref()
            .map_or(base.controllers.len(), Vec::len) as u128;
    let row_bytes = std::mem::size_of::<twip::sweep::SweepRow>() as u128
        + csv_header(&spec).len() as u128 * SWEEP_CELL_BYTES;
    fits("monte_carlo", runs.saturating_mul(row_bytes))?;
    let rows = py
        .detach(|| run_sweep(&base, &spec, &|_, _| {}))
        .map_err(err)?;
    let header = csv_header(&spec);
    let records: Vec<Vec<String>> = rows.iter().map(|r| csv_record(&spec, r)).collect();
    let out = PyDict::new(py);
    let numpy = py.import("numpy")?;
    for (c, name) in header.iter().enumerate() {
        let cells = records.iter().map(|r| r[c].as_str());
        let column: Bound<'py, PyAny> = if INTEGER_COLUMNS.contains(&name.as_str()) {
            let v: Vec<i64> = cells
                .map(|s| s.parse().map_err(|_| arg_err(format!("{name}: {s:?}"))))
                .collect::<PyResult<_>>()?;
            PyArray1::from_vec(py, v).into_any()
        } else if TEXT_COLUMNS.contains(&name.as_str()) {
            numpy.call_method1("array", (cells.collect::<Vec<&str>>(),))?
        } else if name == "holds" {
            PyArray1::from_vec(py, cells.map(|s| s == "true").collect::<Vec<bool>>()).into_any()
        } else {
            let v: Vec<f64> = cells
                .map(|s| {
                    if s.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        s.parse().map_err(|_| arg_err(format!("{name}: {s:?}")))
                    }
                })
                .collect::<PyResult<_>>()?;
            PyArray1::from_vec(py, v).into_any()
        };
        out.set_item(name, column)?;
    }
    Ok(out)
}
