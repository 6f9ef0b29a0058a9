//! `identify`: `twip identify` from Python, on a log file or on columns in memory.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyMapping;

use twip::study::identify::{
    ColumnMap, FreeKey, IdentifySpec, LOG_COLUMNS, Log, LogOptions, identify as fit,
};

use crate::runs::names;
use crate::{arg_err, err, float_of, fspath, given, shield, type_err};

/// The log of `ob`: a path (`str` or `os.PathLike`), or a mapping of the columns `t, y1, y2,
/// y3, cmd_l, cmd_r` to 1-D arrays (numpy, or anything `numpy.asarray` takes).
fn log_of(ob: &Bound<'_, PyAny>, what: &str, period: f64, options: &LogOptions) -> PyResult<Log> {
    if let Ok(mapping) = ob.cast::<PyMapping>() {
        let numpy = ob.py().import("numpy")?;
        let mut columns: Vec<(&str, Vec<f64>)> = Vec::new();
        for name in LOG_COLUMNS {
            let Ok(column) = mapping.get_item(name) else {
                continue;
            };
            let array = (numpy.call_method1("asarray", (column, "float64")))
                .and_then(|a| Ok(a.call_method0("ravel")?.cast_into::<PyArray1<f64>>()?))
                .map_err(|_| type_err(format!("{what}[{name:?}]: expected numbers")))?;
            columns.push((name, array.to_vec()?));
        }
        let borrowed: Vec<(&str, &[f64])> =
            columns.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        return Log::from_columns(&borrowed, period).map_err(err);
    }
    let path = fspath(ob, what, "a path or a mapping of columns")?;
    Log::read_with(&path, period, options).map_err(err)
}

/// The logs of `ob`: one log (a path or a mapping), or a list or tuple of them.
fn logs_of(
    ob: &Bound<'_, PyAny>,
    what: &str,
    period: f64,
    options: &LogOptions,
) -> PyResult<Vec<Log>> {
    let many =
        ob.is_instance_of::<pyo3::types::PyList>() || ob.is_instance_of::<pyo3::types::PyTuple>();
    if !many {
        return Ok(vec![log_of(ob, what, period, options)?]);
    }
    ob.try_iter()?
        .enumerate()
        .map(|(i, item)| log_of(&item?, &format!("{what}[{i}]"), period, options))
        .collect()
}

/// Fits the robot's own parameters to its log, as `twip identify --json` does.
#[pyfunction]
#[pyo3(signature = (log, scenario, free, validate=None, horizon=None, process_noise=None,
    columns=None, counts_per_rev=None, noise=None, bounds=None, horizons=None, hold_out=None,
    max_evaluations=None))]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    scenario: &Bound<'py, PyAny>,
    free: &Bound<'py, PyAny>,
    validate: Option<&Bound<'py, PyAny>>,
    horizon: Option<&Bound<'py, PyAny>>,
    process_noise: Option<&Bound<'py, PyAny>>,
    columns: Option<&str>,
    counts_per_rev: Option<f64>,
    noise: Option<std::collections::BTreeMap<String, f64>>,
    bounds: Option<&str>,
    horizons: Option<Vec<f64>>,
    hold_out: Option<f64>,
    max_evaluations: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    shield(|| {
        let keys = names(Some(free), "free")?.unwrap_or_default();
        let free = FreeKey::parse_all(&keys).map_err(|e| arg_err(format!("free: {e}")))?;
        let base = crate::scenario(scenario)?;
        let period = base.hardware.map(|h| h.sampling.period).ok_or_else(|| {
            arg_err("scenario: has no [sampling]: identify needs the robot's period")
        })?;
        let columns = columns.map(|c| ColumnMap::parse(c, counts_per_rev)).transpose();
        let options = LogOptions {
            columns: columns.map_err(|e| arg_err(format!("columns: {e}")))?.unwrap_or_default(),
            max_gap: None,
        };
        let logs = logs_of(log, "log", period, &options)?;
        let mut spec = IdentifySpec::new(free.clone());
        if let Some(b) = bounds {
            spec.bounds =
                FreeKey::parse_bounds(b, &free).map_err(|e| arg_err(format!("bounds: {e}")))?;
        }
        spec.noise = noise.unwrap_or_default().into_iter().collect();
        if let Some(h) = horizons {
            spec.horizons = h;
        }
        spec.hold_out = hold_out;
        if let Some(n) = max_evaluations {
            spec.max_evaluations = n;
        }
        if let Some(h) = given(horizon) {
            spec.horizon = float_of(h, "horizon")?;
        }
        if let Some(q) = given(process_noise) {
            spec.process_noise = float_of(q, "process_noise")?;
        }
        spec.validate = match given(validate) {
            Some(v) => logs_of(v, "validate", period, &options)?,
            None => Vec::new(),
        };
        let found = crate::interruptible(py, || fit(&base, &logs, &spec, &|_| {}))?;
        let mut report = found.to_json();
        report["robot"] = found.robot_toml(&base).map_err(err)?.into();
        py.import("json")?.call_method1("loads", (report.to_string(),))
    })
}
