//! `twip._twip`: the Python binding layer of `twip`, thin over the library's public API.
//!
//! - `runs`: `runs::run_scenario` (a scenario run for each controller, as `twip run` runs
//!   it, with its indices and its trace as numpy arrays), `runs::design` (the design's
//!   matrices) and `runs::sweep` (a sweep's rows as numpy columns);
//! - `fleet`: `fleet::Robots`, N robots with their hardware (sampled command, delay,
//!   motors, sensors) stepped together in Rust with the torques you give them;
//! - `balance`: `balance::Balance`, the Gymnasium environments' core (`twip/envs.py`): a
//!   whole env step of N robots — actions, physics, observations, rewards, ends, autoresets —
//!   in one call;
//! - `identify`: `identify::identify`, `twip identify` on a log file or numpy columns.
//! - `tune`: `tune::tune`, `twip tune` with its result (design, held-out table, front) as
//!   numpy arrays.
//!
//! Errors raise the classes of `twip.errors` (all `twip.Error`), chosen by the library
//! error's kind, with the library's message; arguments are checked here, naming them, before
//! anything is allocated. Every entry point runs under [`shield`], so that no Rust panic
//! reaches Python as a `PanicException`. The GIL is released while Rust simulates.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyString, PyType};

use twip::scenario::Scenario;

mod balance;
mod fleet;
mod identify;
mod runs;
mod tune;

/// The classes of `twip.errors` that the binding raises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Class {
    /// `twip.Error`: anything else (a figure, JSON, an internal error).
    Base,
    /// `twip.ScenarioError` (a `ValueError`): a scenario that is not valid.
    Scenario,
    /// `twip.ArgumentError` (a `ValueError`): an argument's value.
    Argument,
    /// `twip.ArgumentTypeError` (an `ArgumentError` and a `TypeError`): an argument's type.
    ArgumentType,
    /// `twip.NumericalError` (an `ArithmeticError`).
    Numerical,
    /// `twip.FileError` (an `OSError`): a file that cannot be read or written.
    File,
    /// `twip.MissingFileError` (a `FileError` and a `FileNotFoundError`).
    MissingFile,
    /// `twip.OutputError` (a `FileError`): an output path refused before any work.
    Output,
    /// `twip.LogError` (a `ValueError`): a robot's log that cannot be right.
    Log,
}

impl Class {
    fn name(self) -> &'static str {
        match self {
            Class::Base => "Error",
            Class::Scenario => "ScenarioError",
            Class::Argument => "ArgumentError",
            Class::ArgumentType => "ArgumentTypeError",
            Class::Numerical => "NumericalError",
            Class::File => "FileError",
            Class::MissingFile => "MissingFileError",
            Class::Log => "LogError",
            Class::Output => "OutputError",
        }
    }

    /// The class of a library error.
    fn of(e: &twip::Error) -> Self {
        use twip::Error as E;
        let io = |source: &std::io::Error| match source.kind() {
            std::io::ErrorKind::NotFound => Class::MissingFile,
            _ => Class::File,
        };
        match e {
            E::InvalidParameters { .. }
            | E::Scenario { .. }
            | E::ScenarioKey { .. }
            | E::Override { .. }
            | E::Placement(_) => Class::Scenario,
            E::InvalidInput { .. } => Class::Argument,
            E::Shape(_) | E::Numerical(_) => Class::Numerical,
            E::Read { source, .. } => io(source),
            E::MissingInput { .. } => Class::MissingFile,
            E::Output { .. } => Class::Output,
            E::Log { .. } => Class::Log,
            E::Create { .. } | E::Io { .. } | E::Csv { .. } => Class::File,
            _ => Class::Base,
        }
    }
}

/// A `twip.errors` exception of `class` with `message`.
pub(crate) fn raise(class: Class, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let cls = py
            .import("twip.errors")
            .and_then(|m| m.getattr(class.name()))
            .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
        match cls {
            Ok(cls) => PyErr::from_type(cls, message),
            Err(e) => e,
        }
    })
}

/// A bad argument's value: `twip.ArgumentError`.
pub(crate) fn arg_err(message: impl Into<String>) -> PyErr {
    raise(Class::Argument, message)
}

/// An argument of the wrong type: `twip.ArgumentTypeError`.
pub(crate) fn type_err(message: impl Into<String>) -> PyErr {
    raise(Class::ArgumentType, message)
}

/// The library's error as the `twip.errors` class of its kind.
pub(crate) fn err(e: twip::Error) -> PyErr {
    raise(Class::of(&e), e.to_string())
}

/// Runs `f`, turning a Rust panic into a `twip.Error` that says it is a bug, so that a panic
/// never reaches Python as a `PanicException` (a `BaseException`, which `except Exception`
/// does not catch).
pub(crate) fn shield<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            Err(raise(
                Class::Base,
                format!("internal error in twip (a bug; please report it): {what}"),
            ))
        }
    }
}

/// `repr(ob)`, for messages (`?` where it cannot be had).
pub(crate) fn repr(ob: &Bound<'_, PyAny>) -> String {
    ob.repr().map_or_else(|_| "?".into(), |r| r.to_string())
}

/// A whole number for argument `what`, from `min` to `max`: a Python int or anything with
/// `__index__` (numpy's integers), not a bool or a float. Negative, fractional and too large
/// values raise `twip.ArgumentError` / `twip.ArgumentTypeError` naming the argument.
pub(crate) fn whole(ob: &Bound<'_, PyAny>, what: &str, min: u64, max: u64) -> PyResult<u64> {
    let wrong = || {
        type_err(format!(
            "{what}: expected a whole number, got {} {}",
            ob.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string()),
            repr(ob)
        ))
    };
    if ob.is_instance_of::<pyo3::types::PyBool>() {
        return Err(wrong());
    }
    let index = ob.call_method0("__index__").map_err(|_| wrong())?;
    let negative = index.lt(0).unwrap_or(false);
    let value: Option<u64> = index.extract().ok();
    match value {
        Some(v) if (min..=max).contains(&v) => Ok(v),
        _ if negative => Err(arg_err(format!(
            "{what}: {index} is negative; expected {min} to {max}"
        ))),
        _ => Err(arg_err(format!("{what}: {index} is not in {min} to {max}"))),
    }
}

/// [`whole`] as a `usize`.
pub(crate) fn count(ob: &Bound<'_, PyAny>, what: &str, min: u64, max: u64) -> PyResult<usize> {
    let v = whole(ob, what, min, max)?;
    usize::try_from(v).map_err(|_| arg_err(format!("{what}: {v} is too large here")))
}

/// A seed: a whole number from 0 to 2^64 − 1.
pub(crate) fn seed_of(ob: &Bound<'_, PyAny>, what: &str) -> PyResult<u64> {
    whole(ob, what, 0, u64::MAX)
}

/// A float for argument `what` (a Python float or int, or numpy's); a string or another type
/// raises `twip.ArgumentTypeError` naming the argument.
pub(crate) fn float_of(ob: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    let number = !ob.is_instance_of::<PyString>() && !ob.is_instance_of::<pyo3::types::PyBool>();
    number
        .then(|| ob.extract::<f64>().ok())
        .flatten()
        .ok_or_else(|| type_err(format!("{what}: expected a number, got {}", repr(ob))))
}

/// The path of `ob` through `os.fspath` (an `os.PathLike`, or `str`); a `TypeError` that
/// says what `what` expected otherwise.
pub(crate) fn fspath(ob: &Bound<'_, PyAny>, what: &str, expected: &str) -> PyResult<PathBuf> {
    ob.py()
        .import("os")
        .and_then(|os| os.call_method1("fspath", (ob,)))
        .and_then(|p| p.extract())
        .map_err(|_| type_err(format!("{what}: expected {expected}, got {}", repr(ob))))
}

/// A scenario parsed from TOML text by [`from_toml`], accepted wherever a scenario's path is.
#[pyclass(frozen, module = "twip")]
pub struct ScenarioText {
    scenario: Scenario,
}

#[pymethods]
impl ScenarioText {
    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> String {
        self.scenario.name.clone()
    }

    /// The TOML text it was parsed from.
    #[getter]
    fn toml(&self) -> String {
        self.scenario.source.clone()
    }

    fn __repr__(&self) -> String {
        format!("twip.from_toml(...)  # scenario {:?}", self.scenario.name)
    }
}

/// The scenario of TOML `text` (as a scenario file holds it), checked as a file would be;
/// `name` is what error messages call it. Pass the result wherever a scenario's path goes.
#[pyfunction]
#[pyo3(signature = (text, name="<text>"))]
fn from_toml(text: &str, name: &str) -> PyResult<ScenarioText> {
    shield(|| {
        let scenario = Scenario::from_toml(text, std::path::Path::new(name)).map_err(err)?;
        Ok(ScenarioText { scenario })
    })
}

/// The scenario of `source`: a [`from_toml`] scenario, or a path (`str` or `os.PathLike`);
/// a path that names no file raises `twip.MissingFileError` (a `FileNotFoundError`).
pub(crate) fn scenario(source: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(text) = source.cast::<ScenarioText>() {
        return Ok(text.get().scenario.clone());
    }
    let path = fspath(source, "source", "a path or twip.from_toml(text)")?;
    if !path.exists() {
        return Err(raise(
            Class::MissingFile,
            format!("{}: no such scenario file", path.display()),
        ));
    }
    Scenario::load(&path).map_err(err)
}

/// Whether `bytes` more can be held: at most half the memory the system has available (from
/// `/proc/meminfo`; where that cannot be read, 2^40 bytes). `what` names the argument.
pub(crate) fn fits(what: &str, bytes: u128) -> PyResult<()> {
    let available = twip::io::memory::available_bytes().unwrap_or(1 << 41);
    if bytes <= u128::from(available / 2) {
        return Ok(());
    }
    Err(arg_err(format!(
        "{what}: would need about {} of memory, more than half of the {} available",
        twip::io::memory::human(bytes),
        twip::io::memory::human(u128::from(available))
    )))
}

/// The module `twip._twip`.
#[pymodule]
fn _twip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(runs::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(runs::design, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(tune::tune, m)?)?;
    m.add_function(wrap_pyfunction!(from_toml, m)?)?;
    m.add_class::<ScenarioText>()?;
    m.add_class::<runs::Run>()?;
    m.add_class::<fleet::Robots>()?;
    m.add_class::<balance::Balance>()?;
    Ok(())
}
