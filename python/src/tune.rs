//! `tune`: `twip tune` from Python, its result as a dict of numpy arrays.

use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyString};

use twip::ismc::ControllerKind;
use twip::study::tune::design::Family;
use twip::study::tune::{
    Goals, MAX_BUDGET, MAX_PARTICLES, MAX_SAMPLES, Objective, TuneSpec, tune as search,
};

use crate::runs::array;
use crate::{arg_err, count, err, float_of, given, seed_of, shield, type_err};

/// The options `tune` takes beside the scenario and the controller (the CLI's flags, with
/// `_` for `-`), as its error message lists them.
const OPTIONS: &str = "its options: objective, samples, spread, train_spread, seed, budget, \
    particles, held_out, max_variation, max_hf, min_disk, min_delay";

/// The spec of `options` (unknown keys refused, each value checked by name).
fn spec_of(controller: ControllerKind, options: Option<&Bound<'_, PyDict>>) -> PyResult<TuneSpec> {
    let mut spec = TuneSpec { controller, ..TuneSpec::default() };
    let Some(options) = options else {
        return Ok(spec);
    };
    let mut goals = Goals::default();
    for (key, value) in options.iter() {
        let key: String = key.extract()?;
        if value.is_none() {
            continue;
        }
        let cap = |c: usize| c as u64;
        match key.as_str() {
            "objective" => {
                let name: String =
                    value.extract().map_err(|_| type_err("objective: expected a str"))?;
                spec.objective = Objective::from_name(&name).map_err(err)?;
            }
            "samples" => spec.samples = count(&value, "samples", 1, cap(MAX_SAMPLES))?,
            "held_out" => spec.held_out = count(&value, "held_out", 1, cap(MAX_SAMPLES))?,
            "particles" => spec.particles = count(&value, "particles", 2, cap(MAX_PARTICLES))?,
            "budget" => spec.budget = count(&value, "budget", 4, cap(MAX_BUDGET))?,
            "seed" => spec.seed = seed_of(&value, "seed")?,
            "spread" => spec.spread = float_of(&value, "spread")?,
            "train_spread" => spec.train_spread = Some(float_of(&value, "train_spread")?),
            "max_variation" => goals.max_variation = Some(float_of(&value, "max_variation")?),
            "max_hf" => goals.max_hf = Some(float_of(&value, "max_hf")?),
            "min_disk" => goals.min_disk = float_of(&value, "min_disk")?,
            "min_delay" => goals.min_delay = float_of(&value, "min_delay")?,
            other => {
                return Err(arg_err(format!("{other}: not an option of tune ({OPTIONS})")));
            }
        }
    }
    spec.goals = goals;
    Ok(spec)
}

/// Tunes `controller`'s design for the scenario's hardware, as `twip tune` does.
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, **options))]
pub fn tune<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    controller: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    shield(|| {
        let name: String = match given(controller) {
            None => ControllerKind::IsmcAntiwindup.name().to_string(),
            Some(c) if c.is_instance_of::<PyString>() => c.extract()?,
            Some(_) => return Err(type_err("controller: expected a str")),
        };
        let kind = ControllerKind::from_name(&name).map_err(err)?;
        let spec = spec_of(kind, options)?;
        let base = crate::scenario(scenario)?;
        let tuned = crate::interruptible(py, || search(&base, &spec, &|_| {}))?;
        let column = |(name, c): (&'static str, Vec<f64>)| (name, array(py, c));
        let design = Family::columns(kind).into_iter().zip(tuned.values.iter().copied());
        let (a, b) = (tuned.held_tuned.fields(), tuned.held_untuned.fields());
        let held = a.into_iter().zip(b).map(|((name, t), (_, u))| column((name, vec![t, u])));
        let held = held.into_py_dict(py)?;
        held.set_item("design", vec!["tuned", "untuned"])?;
        let out = PyDict::new(py);
        out.set_item("stop", tuned.stop.name())?;
        out.set_item("infeasible", tuned.infeasible.as_deref())?;
        // Nothing to write when no design meets the hard goals.
        out.set_item("scenario", (!tuned.text.is_empty()).then_some(&tuned.text))?;
        out.set_item("controller", kind.name())?;
        out.set_item("kept", tuned.kept)?;
        out.set_item("evaluations", tuned.evaluations)?;
        out.set_item("design", design.into_py_dict(py)?)?;
        out.set_item("held_out", held)?;
        let front = tuned.front.table().into_iter().map(column);
        out.set_item("front", front.into_py_dict(py)?)?;
        Ok(out)
    })
}
