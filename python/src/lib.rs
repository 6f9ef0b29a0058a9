//! `twip._twip`: the Python binding of `twip`, conversions over the library: `runs`
//! (`run_scenario`, `design`, `sweep`), `fleet` (`Robots`), `balance` (`Balance`, the
//! Gymnasium environments' core), `identify` and `tune`. Errors raise the classes of
//! `twip.errors` (all `twip.Error`), chosen by the library error's [`twip::ErrorKind`], with the
//! library's message; arguments are checked here, naming them, before anything is allocated. Every entry point runs under [`shield`], so that no Rust panic
//! reaches Python as a `PanicException`. The GIL is released while Rust simulates.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyString, PyType};

use twip::scenario::Scenario;

mod balance;
mod fleet;
mod identify;
mod runs;
mod tune;

/// The `twip.errors` class of a library error, by its kind (their bases, and so what catches
/// them, are in `twip/errors.py`).
fn class_of(e: &twip::Error) -> &'static str {
    use twip::ErrorKind as K;
    match e.kind() {
        K::Scenario => "ScenarioError",
        K::Argument => "ArgumentError",
        K::Numerical => "NumericalError",
        K::Log => "LogError",
        K::Missing => "MissingFileError",
        K::Unreadable | K::Create | K::Write => "FileError",
        K::Output => "OutputError",
        K::Internal | K::Interrupted => "Error",
    }
}

/// A `twip.errors` exception of class `name` with `message`.
pub(crate) fn raise(name: &str, message: impl Into<String>) -> PyErr {
    Python::attach(|py| {
        let cls = py.import("twip.errors").and_then(|m| m.getattr(name));
        match cls.and_then(|c| Ok(c.cast_into::<PyType>()?)) {
            Ok(cls) => PyErr::from_type(cls, message.into()),
            Err(e) => e,
        }
    })
}

/// A bad argument's value: `twip.ArgumentError`.
pub(crate) fn arg_err(message: impl Into<String>) -> PyErr {
    raise("ArgumentError", message)
}

/// An argument of the wrong type: `twip.ArgumentTypeError`.
pub(crate) fn type_err(message: impl Into<String>) -> PyErr {
    raise("ArgumentTypeError", message)
}

/// The library's error as the `twip.errors` class of its kind.
pub(crate) fn err(e: twip::Error) -> PyErr {
    raise(class_of(&e), e.to_string())
}

/// Runs `f`, turning a Rust panic into a `twip.Error` that says it is a bug (a
/// `PanicException` is a `BaseException`, which `except Exception` does not catch).
pub(crate) fn shield<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let what = (payload.downcast_ref::<&str>().map(|s| (*s).to_string()))
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        let message = format!("internal error in twip (a bug; please report it): {what}");
        Err(raise("Error", message))
    })
}

/// The library's `work`, the GIL released, with Python's signals looked at every 50 ms
/// (`twip::study::interrupt::watched`): a Ctrl-C stops the study and raises its
/// `KeyboardInterrupt` within a block of runs.
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> twip::Result<T> + Send,
) -> PyResult<T> {
    let mut caught = None;
    let mut signalled = || Python::attach(|py| py.check_signals().map_err(|e| caught = Some(e)));
    let done = py.detach(|| twip::study::interrupt::watched(work, || signalled().is_err()));
    caught.map_or_else(|| done.map_err(err), Err)
}

/// `repr(ob)`, for messages (`?` where it cannot be had).
pub(crate) fn repr(ob: &Bound<'_, PyAny>) -> String {
    ob.repr().map_or_else(|_| "?".into(), |r| r.to_string())
}

/// An optional argument that was given (not omitted, not `None`).
pub(crate) fn given<'a, 'py>(ob: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    ob.filter(|o| !o.is_none())
}

/// A whole number for argument `what`, from `min` to `max`: a Python int or anything with
/// `__index__` (numpy's integers), not a bool or a float. Negative, fractional and too large
/// values raise `twip.ArgumentError` / `twip.ArgumentTypeError` naming the argument.
pub(crate) fn whole(ob: &Bound<'_, PyAny>, what: &str, min: u64, max: u64) -> PyResult<u64> {
    let wrong = || {
        let kind = ob.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string());
        type_err(format!("{what}: expected a whole number, got {kind} {}", repr(ob)))
    };
    if ob.is_instance_of::<PyBool>() {
        return Err(wrong());
    }
    let index = ob.call_method0("__index__").map_err(|_| wrong())?;
    match index.extract::<u64>() {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        _ if index.lt(0).unwrap_or(false) => {
            Err(arg_err(format!("{what}: {index} is negative; expected {min} to {max}")))
        }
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
    let number = !ob.is_instance_of::<PyString>() && !ob.is_instance_of::<PyBool>();
    (number.then(|| ob.extract::<f64>().ok()).flatten())
        .ok_or_else(|| type_err(format!("{what}: expected a number, got {}", repr(ob))))
}

/// The floats of argument `what` in `shape`, row-major: a float64 array as it is, anything
/// else through `numpy.asarray`. A complex array, something numpy cannot make floats of, or
/// another shape raise `twip.ArgumentTypeError` / `twip.ArgumentError` naming the argument.
pub(crate) fn floats(ob: &Bound<'_, PyAny>, what: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    // A shape as numpy prints it: (3, 2), (6,).
    let tuple = |s: &[usize]| match s {
        [n] => format!("({n},)"),
        _ => format!("({})", s.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    };
    let wrong =
        || type_err(format!("{what}: expected floats of shape {}, got {}", tuple(shape), repr(ob)));
    let a: numpy::PyReadonlyArrayDyn<'_, f64> = match ob.extract() {
        Ok(a) => a,
        Err(_) => {
            let np = ob.py().import("numpy")?;
            if np.call_method1("iscomplexobj", (ob,))?.is_truthy()? {
                return Err(type_err(format!("{what}: complex numbers; expected real floats")));
            }
            let a = np.call_method1("asarray", (ob, "float64")).map_err(|_| wrong())?;
            a.extract().map_err(|_| wrong())?
        }
    };
    let a = a.as_array();
    if a.shape() != shape {
        let (got, want) = (tuple(a.shape()), tuple(shape));
        return Err(arg_err(format!("{what}: shape {got}, expected {want}")));
    }
    Ok(a.iter().copied().collect())
}

/// The path of `ob` through `os.fspath` (an `os.PathLike`, or `str`); a `TypeError` that
/// says what `what` expected otherwise.
pub(crate) fn fspath(ob: &Bound<'_, PyAny>, what: &str, expected: &str) -> PyResult<PathBuf> {
    (ob.py().import("os")?.call_method1("fspath", (ob,)).and_then(|p| p.extract()))
        .map_err(|_| type_err(format!("{what}: expected {expected}, got {}", repr(ob))))
}

/// Refuses `bytes` more than half the memory available (the library's check), naming `what`.
pub(crate) fn fits(what: &str, bytes: u128) -> PyResult<()> {
    twip::io::memory::check_fits(what, bytes).map_err(err)
}

/// A scenario parsed from TOML text by [`from_toml`], accepted wherever a scenario's path is:
/// its `name` and the `toml` text it was parsed from.
#[pyclass(frozen, module = "twip")]
pub struct ScenarioText {
    scenario: Scenario,
    #[pyo3(get)]
    name: String,
    #[pyo3(get)]
    toml: String,
}

#[pymethods]
impl ScenarioText {
    fn __repr__(&self) -> String {
        format!("twip.from_toml(...)  # scenario {:?}", self.name)
    }
}

/// The scenario of TOML `text` (as a scenario file holds it), checked as a file would be;
/// `name` is what error messages call it. Pass the result wherever a scenario's path goes.
#[pyfunction]
#[pyo3(signature = (text, name="<text>"))]
fn from_toml(text: &str, name: &str) -> PyResult<ScenarioText> {
    shield(|| {
        let scenario = Scenario::from_toml(text, std::path::Path::new(name)).map_err(err)?;
        let (name, toml) = (scenario.name.clone(), scenario.source.clone());
        Ok(ScenarioText { scenario, name, toml })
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
        let message = format!("{}: no such scenario file", path.display());
        return Err(raise("MissingFileError", message));
    }
    Scenario::load(&path).map_err(err)
}

/// The module `twip._twip`.
#[pymodule]
fn _twip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // numpy's C API loaded at import, not by a first call a Ctrl-C can turn into a panic.
    let _ = numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    m.add_function(wrap_pyfunction!(runs::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(runs::design, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(runs::view, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(tune::tune, m)?)?;
    m.add_function(wrap_pyfunction!(from_toml, m)?)?;
    m.add("DEFAULT_ROBOT", twip::study::balance::DEFAULT_ROBOT)?;
    m.add("LANE_ISA", twip::lti::pack::lane_isa())?;
    m.add_class::<ScenarioText>()?;
    m.add_class::<runs::Run>()?;
    m.add_class::<fleet::Robots>()?;
    m.add_class::<balance::Balance>()?;
    Ok(())
}
