//! Validating a parsed scenario file and computing its design: one function per table, each
//! naming the key path of what it refuses ([`Error::ScenarioKey`]).

use std::path::Path;

use nalgebra::{Complex, Matrix2x6, SMatrix};

use crate::control::design::{Design, DesignSpec, GainMethod};
use crate::control::ismc::{ControllerKind, IsmcTuning};
use crate::error::{Error, Result};
use crate::plant::disturbance::{Disturbance, Term, Waveform};
use crate::plant::drive::Drive;
use crate::plant::model::State;
use crate::plant::model::Twip;
use crate::plant::params::{ParamMask, Params};
use crate::plant::sensor::SensorSpec;
use crate::plant::variation::{PlantSchedule, Variation};
use crate::sim::run::{DEFAULT_MAX_STEPS, SimConfig};
use crate::sim::sampled::{Hardware, SamplingSpec};

use super::Scenario;
use super::file::{
    DesignFile, DisturbanceFile, PlacementKind, PoleSpec, ScenarioFile, SimulationFile, TermFile,
    VariationFile, WeightSpec,
};

/// `v`, or an error naming `key` when it is NaN or infinite (TOML accepts both).
pub(crate) fn finite(key: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::key(key, format!("{v:?} is not a finite number")))
    }
}

/// A crate error from a lower layer, re-addressed to the table `table` of the file: an
/// [`Error::InvalidInput`] naming a field becomes that field's key path.
fn under(table: &str, e: Error) -> Error {
    match e {
        Error::InvalidInput { what, why } => Error::key(format!("{table}.{what}"), why),
        Error::InvalidParameters { problems } => Error::key(table, problems.join("; ")),
        other => Error::key(table, other.to_string()),
    }
}

fn poles(key: &str, specs: &[PoleSpec]) -> Result<Vec<Complex<f64>>> {
    specs
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let c = p.to_complex();
            finite(&format!("{key}[{i}]"), c.re)?;
            finite(&format!("{key}[{i}]"), c.im)?;
            Ok(c)
        })
        .collect()
}

fn pole_count(key: &str, poles: Vec<Complex<f64>>, n: usize) -> Result<Vec<Complex<f64>>> {
    if poles.len() == n {
        Ok(poles)
    } else {
        Err(Error::key(
            key,
            format!("{n} poles needed, {} given", poles.len()),
        ))
    }
}

impl WeightSpec {
    /// The N×N weight matrix, checked for shape and finiteness.
    fn matrix<const N: usize>(&self, key: &str) -> Result<SMatrix<f64, N, N>> {
        let mut m = SMatrix::<f64, N, N>::zeros();
        match self {
            WeightSpec::Diagonal(d) => {
                if d.len() != N {
                    return Err(Error::key(
                        key,
                        format!("{N} diagonal entries needed, {} given", d.len()),
                    ));
                }
                for (i, &v) in d.iter().enumerate() {
                    m[(i, i)] = finite(&format!("{key}[{i}]"), v)?;
                }
            }
            WeightSpec::Full(rows) => {
                if rows.len() != N || rows.iter().any(|r| r.len() != N) {
                    return Err(Error::key(key, format!("{N} rows of {N} numbers needed")));
                }
                for (i, row) in rows.iter().enumerate() {
                    for (j, &v) in row.iter().enumerate() {
                        m[(i, j)] = finite(&format!("{key}[{i}][{j}]"), v)?;
                    }
                }
            }
        }
        Ok(m)
    }
}

/// `controllers`: at least one, none twice.
fn controllers(list: &[ControllerKind]) -> Result<Vec<ControllerKind>> {
    if list.is_empty() {
        return Err(Error::key(
            "controllers",
            "at least one controller is needed",
        ));
    }
    for (i, c) in list.iter().enumerate() {
        if list[..i].contains(c) {
            return Err(Error::key(
                "controllers",
                format!("`{}` is listed twice", c.name()),
            ));
        }
    }
    Ok(list.to_vec())
}

/// `name`: it names a folder.
fn name(name: &str) -> Result<String> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
        || name.starts_with('.')
    {
        return Err(Error::key(
            "name",
            format!("{name:?}: use letters, digits, '_', '-' or '.' (it names a folder)"),
        ));
    }
    Ok(name.to_string())
}

/// `[plant]`: every Table 1 parameter finite and physical (all problems at once).
fn plant(params: &Params) -> Result<()> {
    params.validate().map_err(|e| match e {
        Error::InvalidParameters { problems } => Error::key(
            "plant",
            problems
                .iter()
                .map(|p| format!("plant.{p}"))
                .collect::<Vec<_>>()
                .join("; "),
        ),
        other => under("plant", other),
    })
}

/// `design.placement` and its keys: how K is obtained.
fn gain_method(d: &DesignFile) -> Result<GainMethod> {
    let no_gain = || {
        if d.gain.is_some() {
            Err(Error::key(
                "design.gain",
                "is only read with placement = \"explicit\"",
            ))
        } else {
            Ok(())
        }
    };
    match d.placement {
        PlacementKind::Decoupled => {
            no_gain()?;
            let yaw = pole_count(
                "design.yaw_poles",
                poles("design.yaw_poles", &d.yaw_poles)?,
                2,
            )?;
            Ok(GainMethod::Decoupled {
                yaw_poles: [yaw[0], yaw[1]],
            })
        }
        PlacementKind::Robust => {
            no_gain()?;
            Ok(GainMethod::Robust)
        }
        PlacementKind::Explicit => {
            let rows = d.gain.as_ref().ok_or_else(|| {
                Error::key("design.gain", "is required with placement = \"explicit\"")
            })?;
            if rows.len() != 2 || rows.iter().any(|r| r.len() != 6) {
                return Err(Error::key(
                    "design.gain",
                    format!(
                        "must be 2 rows of 6 numbers, got {} row(s) of {:?}",
                        rows.len(),
                        rows.iter().map(Vec::len).collect::<Vec<_>>()
                    ),
                ));
            }
            let mut gain = Matrix2x6::zeros();
            for (i, row) in rows.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    gain[(i, j)] = finite(&format!("design.gain[{i}][{j}]"), v)?;
                }
            }
            Ok(GainMethod::Explicit {
                gain,
                allow_unstable: d.allow_unstable,
            })
        }
    }
}

/// `[design]` (and `[lqr]`): the design spec, computed.
fn design(file: &ScenarioFile, drive: Drive) -> Result<Design> {
    let d = &file.design;
    let pole_set = pole_count("design.poles", poles("design.poles", &d.poles)?, 6)?;
    let observer_poles = pole_count(
        "design.observer_poles",
        poles("design.observer_poles", &d.observer_poles)?,
        3,
    )?;
    let method = gain_method(d)?;
    let tuning = IsmcTuning {
        mu: finite("design.mu", d.mu)?,
        k: finite("design.k", d.k)?,
        delta: finite("design.delta", d.delta)?,
        switching: d.switching,
        st_k1: finite("design.st_k1", d.st_k1)?,
        st_k2: finite("design.st_k2", d.st_k2)?,
    };
    tuning.validate().map_err(|e| under("design", e))?;
    let lqr = match (&file.lqr, file.controllers.contains(&ControllerKind::Lqr)) {
        (None, false) => None,
        (table, _) => {
            let t = table.clone().unwrap_or_default();
            Some((t.q.matrix::<6>("lqr.q")?, t.r.matrix::<2>("lqr.r")?))
        }
    };
    let spec = DesignSpec {
        params: file.plant,
        b4_sign: d.b4_sign,
        poles: pole_set,
        method,
        observer_poles,
        observer_gain: d.observer_placement,
        tuning,
        lqr,
        allow_unstable: d.allow_unstable,
        drive,
    };
    Design::new(spec).map_err(|e| under("design", e))
}

/// `[simulation]`: step, horizon and x(0).
fn simulation(s: &SimulationFile) -> Result<SimConfig> {
    let x0: [f64; 6] = s.x0.clone().try_into().map_err(|v: Vec<f64>| {
        Error::key(
            "simulation.x0",
            format!("6 numbers needed, {} given", v.len()),
        )
    })?;
    let dt = finite("simulation.dt", s.dt)?;
    let t_end = finite("simulation.t_end", s.t_end)?;
    let max_steps = match s.max_steps {
        Some(0) => return Err(Error::key("simulation.max_steps", "0 must be at least 1")),
        Some(n) => n,
        None => DEFAULT_MAX_STEPS,
    };
    SimConfig::with_max_steps(dt, t_end, State::from(x0), max_steps)
        .map_err(|e| under("simulation", e))
}

/// One disturbance term at key path `key`.
fn term(key: &str, t: &TermFile) -> Result<Term> {
    let wave = matches!(t.kind, Waveform::Sine | Waveform::Cosine);
    if !wave && (t.frequency.is_some() || t.phase.is_some()) {
        return Err(Error::key(
            key,
            "a constant term takes no frequency or phase",
        ));
    }
    if wave && t.frequency.is_none() {
        return Err(Error::key(format!("{key}.frequency"), "is missing (rad/s)"));
    }
    let term = Term {
        waveform: t.kind,
        amplitude: finite(&format!("{key}.amplitude"), t.amplitude)?,
        frequency: finite(&format!("{key}.frequency"), t.frequency.unwrap_or(0.0))?,
        phase: finite(&format!("{key}.phase"), t.phase.unwrap_or(0.0))?,
        start: finite(&format!("{key}.start"), t.start.unwrap_or(0.0))?,
        stop: match t.stop {
            Some(s) => finite(&format!("{key}.stop"), s)?,
            None => f64::INFINITY,
        },
    };
    term.validate().map_err(|e| under(key, e))?;
    Ok(term)
}

/// `[disturbance]`: the terms of both wheels.
fn disturbance(file: &DisturbanceFile) -> Result<Disturbance> {
    let mut disturbance = Disturbance::none();
    for (wheel, terms, out) in [
        ("left", &file.left, &mut disturbance.left),
        ("right", &file.right, &mut disturbance.right),
    ] {
        for (i, t) in terms.iter().enumerate() {
            out.push(term(&format!("disturbance.{wheel}[{i}]"), t)?);
        }
    }
    Ok(disturbance)
}

/// `[variation]`: the change of the plant from the design's parameters.
fn variation(v: Option<&VariationFile>) -> Result<Variation> {
    let Some(v) = v else {
        return Ok(Variation::none());
    };
    let selected = ParamMask::from_names(&v.parameters).map_err(|e| under("variation", e))?;
    let scale = finite("variation.scale", v.scale)?;
    if scale <= 0.0 {
        return Err(Error::key(
            "variation.scale",
            format!("{scale:?} must be > 0"),
        ));
    }
    let mut variation = Variation::scaled(scale, selected);
    variation.ramp = match v.ramp {
        Some(r) => Some(finite("variation.ramp", r)?),
        None => None,
    };
    variation.validate().map_err(|e| under("variation", e))?;
    Ok(variation)
}

/// Three finite numbers at `key`.
fn three(key: &str, v: &[f64]) -> Result<[f64; 3]> {
    let a: [f64; 3] = v.try_into().map_err(|_| {
        Error::key(
            key,
            format!("3 numbers needed (x1, x3, x5), {} given", v.len()),
        )
    })?;
    for (i, x) in a.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *x)?;
    }
    Ok(a)
}

/// `[actuator]`, checked: its keys, and a drive RK4 can integrate at `dt`; the drive the
/// design linearises and the plant carries.
fn actuator(file: &ScenarioFile, dt: f64) -> Result<Drive> {
    let a = file.actuator.unwrap_or_default();
    a.validate().map_err(|e| under("actuator", e))?;
    let drive = a.drive();
    if !drive.is_plain() {
        let twip = Twip::new(file.plant, file.design.b4_sign)?.with_drive(drive)?;
        a.check_step(&twip, dt).map_err(|e| under("actuator", e))?;
    }
    Ok(drive)
}

/// `[sampling]`, `[actuator]`, `[sensor]`: the hardware layer, when any of them is given (a
/// missing `[sampling]` means the controller ticks every step, without delay).
fn hardware(file: &ScenarioFile, dt: f64) -> Result<Option<Hardware>> {
    if file.excitation.is_some() && file.sampling.is_none() {
        return Err(Error::key(
            "excitation",
            "needs a [sampling] table: the excitation is added to the command at each tick",
        ));
    }
    if file.sampling.is_none() && file.actuator.is_none() && file.sensor.is_none() {
        return Ok(None);
    }
    let sampling = match &file.sampling {
        None => SamplingSpec::every_step(dt),
        Some(s) => SamplingSpec {
            period: finite("sampling.period", s.period)?,
            delay: finite("sampling.delay", s.delay)?,
            discretization: s.discretization,
            precision: s.precision,
        },
    };
    sampling.steps(dt).map_err(|e| under("sampling", e))?;
    let actuator = file.actuator.unwrap_or_default();
    actuator.validate().map_err(|e| under("actuator", e))?;
    let s = file.sensor.clone().unwrap_or_default();
    let sensor = SensorSpec {
        noise: three("sensor.noise", &s.noise)?,
        bias: three("sensor.bias", &s.bias)?,
        quantum: three("sensor.quantum", &s.quantum)?,
        seed: s.seed,
    };
    sensor.validate().map_err(|e| under("sensor", e))?;
    Ok(Some(Hardware {
        sampling,
        actuator,
        sensor,
        excitation: excitation(file, &sampling)?,
    }))
}

/// The `[excitation]` table, checked: amplitudes finite and ≥ 0, the hold a whole number of
/// periods (at least one), and a `[sampling]` table to tick with.
fn excitation(
    file: &ScenarioFile,
    sampling: &SamplingSpec,
) -> Result<Option<twip_firmware::ExcitationSpec<f64>>> {
    let Some(e) = &file.excitation else {
        return Ok(None);
    };
    for (key, v) in [
        ("excitation.sum", e.sum),
        ("excitation.difference", e.difference),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::key(
                key,
                format!("{v:?} must be a finite amplitude >= 0 [N·m]"),
            ));
        }
    }
    let period = sampling.period;
    let hold = e.hold.unwrap_or(period);
    let ticks = crate::sim::sampled::whole_multiple("hold", hold, period, "periods")
        .map_err(|e| under("excitation", e))?;
    if ticks == 0 {
        return Err(Error::key(
            "excitation.hold",
            format!("{hold:?} s must be at least one period ({period:?} s)"),
        ));
    }
    let hold_ticks = u32::try_from(ticks)
        .map_err(|_| Error::key("excitation.hold", format!("{hold:?} s is too many periods")))?;
    Ok(Some(twip_firmware::ExcitationSpec {
        sum: e.sum,
        difference: e.difference,
        hold_ticks,
        seed: e.seed,
    }))
}

impl ScenarioFile {
    /// Validates the file and computes the design; `default_name` is the name when the file
    /// gives none.
    ///
    /// # Errors
    /// [`Error::ScenarioKey`] naming the key path of the first problem, with `origin` as the
    /// file.
    pub fn build(&self, default_name: &str, origin: &Path) -> Result<Scenario> {
        self.build_unnamed(default_name, origin)
            .map_err(|e| e.in_file(origin))
    }

    fn build_unnamed(&self, default_name: &str, origin: &Path) -> Result<Scenario> {
        let controllers = controllers(&self.controllers)?;
        plant(&self.plant)?;
        let sim = simulation(&self.simulation)?;
        let drive = actuator(self, sim.dt)?;
        let design = design(self, drive)?;
        let disturbance = disturbance(&self.disturbance)?;
        let variation = variation(self.variation.as_ref())?;
        let plant = PlantSchedule::new(self.plant, self.design.b4_sign, variation)
            .map_err(|e| Error::key("variation", format!("the varied plant is invalid: {e}")))?
            .with_drive(drive)?;
        let hardware = hardware(self, sim.dt)?;
        // The name last: a text's own errors come before a name it was only given by default.
        let name = name(self.name.as_deref().unwrap_or(default_name))?;
        let scenario = Scenario {
            name,
            description: self.description.clone().unwrap_or_default(),
            origin: origin.to_path_buf(),
            source: String::new(),
            controllers,
            design,
            plant,
            disturbance,
            sim,
            observer_input: self.simulation.observer_input,
            hardware,
        };
        // A single-precision law is checked now, naming the key whose constant f32 cannot
        // hold, rather than computing NaN in the run.
        if hardware.is_some_and(|h| h.sampling.precision == crate::control::sampled::Precision::F32)
        {
            for &kind in &scenario.controllers {
                if !matches!(kind, ControllerKind::Custom(_)) {
                    scenario.sampled_loop_of(kind)?;
                }
            }
        }
        Ok(scenario)
    }
}
