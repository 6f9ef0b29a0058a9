//! Scenarios from Python: [`run_scenario`] (as `twip run`), [`design`] (the design's
//! matrices), [`sweep`] (as `twip sweep`, the rows as numpy columns) and [`view`].

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use twip::io::trace::TraceTable;
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{
    CellKind, Shard, SweepColumn, SweepFlags, SweepSpec, csv_header, csv_record, run_sweep,
};

use crate::{arg_err, count, err, fits, fspath, given, repr, scenario, seed_of, shield, type_err};

/// A list of names for argument `what`: one `str`, or a sequence of them.
pub(crate) fn names(ob: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<Vec<String>>> {
    let Some(ob) = given(ob) else { return Ok(None) };
    let list = ob.extract::<String>().map(|one| vec![one]).or_else(|_| ob.extract());
    let wrong =
        |_| type_err(format!("{what}: expected a name or a list of names, got {}", repr(ob)));
    list.map(Some).map_err(wrong)
}

/// The controllers named, or the scenario's.
fn controllers(s: &Scenario, names: Option<Vec<String>>) -> PyResult<Vec<ControllerKind>> {
    let Some(names) = names else {
        return Ok(s.controllers.clone());
    };
    let kind =
        |n: &String| ControllerKind::from_name(n).map_err(|e| arg_err(format!("controllers: {e}")));
    names.iter().map(kind).collect()
}

/// One controller's run of a scenario (its attributes are documented in `twip/_twip.pyi`).
#[pyclass(frozen, get_all, module = "twip")]
pub struct Run {
    controller: String,
    outcome: String,
    completed: bool,
    itse: Py<PyArray1<f64>>,
    itae: Py<PyArray1<f64>>,
    ise: Py<PyArray1<f64>>,
    iae: Py<PyArray1<f64>>,
    settling_time: Vec<Option<f64>>,
    peak_torque: f64,
    effort: f64,
    chattering: f64,
    hf_share: Option<f64>,
    reaching_time: Option<f64>,
    t_last: f64,
    trace: Py<PyDict>,
}

#[pymethods]
impl Run {
    fn __repr__(&self) -> String {
        let (c, o) = (&self.controller, &self.outcome);
        format!("Run(controller={c:?}, outcome={o:?})")
    }

    /// The run's animated page (`twip view`), shown inline by Jupyter: a `twip.Page`.
    fn view<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        shield(|| {
            let mut columns = std::collections::BTreeMap::new();
            for (name, v) in self.trace.bind(py) {
                let v: numpy::PyReadonlyArray1<'_, f64> = v.extract()?;
                columns.insert(name.extract()?, v.as_slice()?.to_vec());
            }
            let outcome = Some(self.outcome.clone());
            let runs = [(self.controller.clone(), twip::io::read::Trace { columns, outcome })];
            let html = twip::io::view::traces_page(&self.controller, &runs.into(), None);
            py.import("twip.page")?.getattr("Page")?.call1((html.map_err(err)?,))
        })
    }
}

pub(crate) fn array(py: Python<'_>, v: Vec<f64>) -> Py<PyArray1<f64>> {
    PyArray1::from_vec(py, v).unbind()
}

/// The bytes of a trace kept in memory per row and column: the row in Rust, then its column
/// as a numpy array.
const TRACE_CELL_BYTES: u128 = 2 * 8;

/// Runs the scenario `source` for each controller, as `twip run` does: `{name: Run}`.
#[pyfunction]
#[pyo3(signature = (source, controllers=None, trace=true, every=None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    controllers: Option<&Bound<'py, PyAny>>,
    trace: bool,
    every: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| {
        let names = names(controllers, "controllers")?;
        let every = every.map_or(Ok(1), |e| count(e, "every", 1, u64::MAX))?;
        let s = scenario(source)?;
        let kinds = self::controllers(&s, names)?;
        // Reserved once (the memory check counts it), never doubled as it grows.
        let (every, kept) = if trace { (every, s.sim.steps / every + 1) } else { (0, 0) };
        let width = twip::io::trace::TRACE_WIDTH + twip::io::trace::TICK_COLUMNS.len();
        let cells = kept as u128 * (width * kinds.len()) as u128;
        fits("trace", cells * TRACE_CELL_BYTES)?;
        let results = py.detach(|| {
            let run = |&kind: &ControllerKind| {
                let mut table = TraceTable::new(every, kept);
                Ok((kind, s.run(kind, &mut table)?, table))
            };
            kinds.iter().map(run).collect::<twip::Result<Vec<_>>>()
        });
        let out = PyDict::new(py);
        for (kind, summary, rows) in results.map_err(err)? {
            let trace = PyDict::new(py);
            for (name, col) in rows.columns() {
                trace.set_item(name, array(py, col))?;
            }
            let (o, c) = (&summary.outputs, &summary.control);
            let pick =
                |f: fn(&twip::indices::ErrorIndices) -> f64| array(py, o.iter().map(f).collect());
            let run = Run {
                controller: kind.name().to_string(),
                outcome: summary.outcome.to_string(),
                completed: summary.outcome.completed(),
                itse: pick(|e| e.itse),
                itae: pick(|e| e.itae),
                ise: pick(|e| e.ise),
                iae: pick(|e| e.iae),
                settling_time: o.iter().map(|e| e.settling_time).collect(),
                peak_torque: c.peak_torque,
                effort: c.effort,
                chattering: c.chattering,
                hf_share: c.hf_share,
                reaching_time: summary.reaching_time,
                t_last: summary.t_last,
                trace: trace.unbind(),
            };
            out.set_item(kind.name(), Py::new(py, run)?)?;
        }
        Ok(out)
    })
}

/// Writes the animated page of the runs under `folder` (`twip view`) to `out` (default
/// `folder/view.html`); returns its path.
#[pyfunction]
#[pyo3(signature = (folder, out=None))]
pub fn view(folder: &Bound<'_, PyAny>, out: Option<&Bound<'_, PyAny>>) -> PyResult<PathBuf> {
    shield(|| {
        let out = given(out).map(|o| fspath(o, "out", "a path")).transpose()?;
        let folder = fspath(folder, "folder", "a path")?;
        twip::study::view::view_dir(&folder, out.as_deref(), None).map_err(err)
    })
}

/// The design of the scenario `source` (the paper's without one): its matrices and poles.
#[pyfunction]
#[pyo3(signature = (source=None))]
pub fn design<'py>(
    py: Python<'py>,
    source: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| {
        let d = match source {
            Some(src) => scenario(src)?.design,
            None => twip::design::Design::new(twip::design::DesignSpec::default()).map_err(err)?,
        };
        let out = PyDict::new(py);
        for (name, rows) in d.matrices() {
            out.set_item(name, PyArray2::from_vec2(py, &rows)?)?;
        }
        let (poles, observer) = (&d.feedback.achieved, &d.observer_design.achieved_poles);
        out.set_item("poles", PyArray1::from_slice(py, poles))?;
        out.set_item("observer_poles", PyArray1::from_slice(py, observer))?;
        Ok(out)
    })
}

/// The bytes a sweep row takes in memory beyond the row itself, per column: its text cell
/// and its numpy cell.
const SWEEP_CELL_BYTES: u128 = 64;

/// Runs a sweep of the scenario `source` as `twip sweep` does: `{column: array}`.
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
        let axes = names(set, "set")?.unwrap_or_default();
        let samples = monte_carlo.map(|m| count(m, "monte_carlo", 1, u64::MAX)).transpose()?;
        let seed = seed.map(|s| seed_of(s, "seed")).transpose()?.unwrap_or(1);
        let (perturb, controllers) =
            (names(perturb, "perturb")?, names(controllers, "controllers")?);
        let base = scenario(source)?;
        let controllers = controllers.map(|c| self::controllers(&base, Some(c))).transpose()?;
        let flags = SweepFlags {
            axes,
            samples,
            spread: Some(spread.to_string()),
            seed,
            perturb,
            controllers,
            shard: Shard::all(),
        };
        let spec = SweepSpec::from_flags(&flags, base.controllers.len()).map_err(err)?;
        spec.check().map_err(err)?;
        let kinds = spec.controllers.as_ref().map_or(base.controllers.len(), Vec::len);
        let runs = twip::sweep::checked_point_count(&spec).unwrap_or(u128::MAX) * kinds as u128;
        let header = csv_header(&spec);
        let row_bytes = std::mem::size_of::<twip::sweep::SweepRow>() as u128
            + header.len() as u128 * SWEEP_CELL_BYTES;
        fits("monte_carlo", runs.saturating_mul(row_bytes))?;
        let rows = crate::interruptible(py, || run_sweep(&base, &spec, &|_, _| {}))?;
        let records: Vec<Vec<String>> = rows.iter().map(|r| csv_record(&spec, r)).collect();
        let out = PyDict::new(py);
        let numpy = py.import("numpy")?;
        for (c, name) in header.iter().enumerate() {
            let cells: Vec<&str> = records.iter().map(|r| r[c].as_str()).collect();
            let bad = |s: &str| arg_err(format!("{name}: {s:?}"));
            // The sweep's own columns by their kind (twip::sweep::SweepColumn); the prefix's
            // point and sample are whole numbers, its grid values and factors numbers.
            let kind = SweepColumn::of_name(name).map(SweepColumn::kind);
            let column: Bound<'py, PyAny> = match (name.as_str(), kind) {
                ("point" | "sample", None) => {
                    let v = cells.iter().map(|s| s.parse::<i64>().map_err(|_| bad(s)));
                    PyArray1::from_vec(py, v.collect::<PyResult<_>>()?).into_any()
                }
                (_, Some(CellKind::Text)) => numpy.call_method1("array", (cells,))?,
                (_, Some(CellKind::Flag)) => {
                    PyArray1::from_iter(py, cells.iter().map(|s| *s == "true")).into_any()
                }
                _ => {
                    let v = cells.iter().map(|s| match *s {
                        "" => Ok(f64::NAN),
                        s => s.parse::<f64>().map_err(|_| bad(s)),
                    });
                    PyArray1::from_vec(py, v.collect::<PyResult<_>>()?).into_any()
                }
            };
            out.set_item(name, column)?;
        }
        Ok(out)
    })
}
