//! `twip._twip`: the Python binding layer of `twip`, thin over the library's public API.
//!
//! - `runs`: `runs::run_scenario` (a scenario run for each controller, as `twip run` runs
//!   it, with its indices and its trace as numpy arrays), `runs::design` (the design's
//!   matrices) and `runs::sweep` (a sweep's rows as numpy columns);
//! - `fleet`: `fleet::Robots`, N robots with their hardware (sampled command, delay,
//!   motors, sensors) stepped together in Rust with the torques you give them;
//! - `balance`: `balance::Balance`, the Gymnasium environments' core (`twip/envs.py`): a
//!   whole env step of N robots — actions, physics, observations, rewards, ends, autoresets —
//!   in one call.
//!
//! Errors raise `twip.Error` (a `ValueError`) with the library's message. The GIL is released
//! while Rust simulates.

use std::path::Path;

use pyo3::create_exception;
use pyo3::prelude::*;

use twip::scenario::Scenario;

mod balance;
mod fleet;
mod runs;

create_exception!(
    _twip,
    Error,
    pyo3::exceptions::PyValueError,
    "An error of twip: bad input (which file, key or parameter, and why), as the CLI prints it."
);

/// The library's error as a `twip.Error`.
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

/// The module `twip._twip`.
#[pymodule]
fn _twip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_function(wrap_pyfunction!(runs::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(runs::design, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep, m)?)?;
    m.add_class::<runs::Run>()?;
    m.add_class::<fleet::Robots>()?;
    m.add_class::<balance::Balance>()?;
    Ok(())
}
