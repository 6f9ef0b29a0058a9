//! Scenario files: one TOML file describes one simulation scenario (docs/reproduction.md §6–7).
//!
//! Every table and key is documented in `configs/README.md`; every level denies unknown keys,
//! and every number is checked to be finite (TOML accepts `nan` and `inf`). Omitted keys take
//! the paper's values. [`mod@file`] holds the file as written, `build` validates it.

mod build;
pub mod file;
pub mod overrides;
pub mod written;

use std::path::{Path, PathBuf};

pub use file::{
    DesignFile, DisturbanceFile, LqrFile, PlacementKind, PoleSpec, SamplingFile, ScenarioFile,
    SensorFile, SimulationFile, TermFile, VariationFile, WeightSpec,
};
pub use overrides::{override_text, with_overrides};

use crate::control::controller::Controller;
use crate::control::design::Design;
use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::actuator::ActuatorSpec;
use crate::plant::disturbance::Disturbance;
use crate::plant::sensor::SensorSpec;
use crate::plant::variation::PlantSchedule;
use crate::sim::closed_loop::{ClosedLoop, ObserverInput};
use crate::sim::run::{Recorder, RunSummary, SimConfig, simulate};
use crate::sim::sampled::{Hardware, SampledLoop, SamplingSpec, simulate_sampled, simulate_with};

/// A validated scenario, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The name (output folder).
    pub name: String,
    /// A line describing it.
    pub description: String,
    /// Where it came from (a path, or `<embedded:NAME>`).
    pub origin: PathBuf,
    /// The TOML text it was built from (sweeps rebuild it with keys overridden).
    pub source: String,
    /// The controllers to run.
    pub controllers: Vec<ControllerKind>,
    /// The computed design.
    pub design: Design,
    /// The plant over time.
    pub plant: PlantSchedule,
    /// The disturbance.
    pub disturbance: Disturbance,
    /// Step, length and x0.
    pub sim: SimConfig,
    /// The observer input.
    pub observer_input: ObserverInput,
    /// The hardware layer (sampled controller, delay, motors, sensors); `None` for the
    /// paper's continuous controller.
    pub hardware: Option<Hardware>,
}

impl Scenario {
    /// Parses and validates scenario text; `origin` names it in errors, and its file stem is
    /// the default name.
    ///
    /// # Errors
    /// [`Error::Scenario`] with the origin and a message naming the key (or line and column).
    pub fn from_toml(text: &str, origin: &Path) -> Result<Self> {
        let file = ScenarioFile::parse(text).map_err(|e| e.in_file(origin))?;
        let mut scenario = Self::from_file(&file, origin)?;
        scenario.source = text.to_string();
        Ok(scenario)
    }

    /// Validates an already parsed file; `origin` names it in errors, and its file stem is
    /// the default name.
    ///
    /// # Errors
    /// [`Error::Scenario`] with the origin and a message naming the key.
    pub fn from_file(file: &ScenarioFile, origin: &Path) -> Result<Self> {
        let stem = origin
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scenario")
            // `<embedded:NAME>` (a built-in scenario) and `<text>` (Python's `from_toml`)
            // name no file: the name is what the brackets hold.
            .trim_start_matches('<')
            .trim_start_matches("embedded:")
            .trim_end_matches('>');
        file.build(stem, origin)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; otherwise as [`Scenario::from_toml`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::input::read_text(path)?;
        Self::from_toml(&text, path)
    }

    /// The closed loop for one controller.
    ///
    /// # Errors
    /// As [`ClosedLoop::from_design`] (not for a scenario that validated: an `lqr` controller
    /// always has weights).
    pub fn closed_loop(&self, kind: ControllerKind) -> Result<ClosedLoop> {
        ClosedLoop::from_design(
            &self.design,
            kind,
            self.plant,
            self.disturbance.clone(),
            self.observer_input,
        )
    }

    /// The hardware the sampled loop runs with: the scenario's, or, without a hardware layer,
    /// a tick every step, no delay, ideal motors and sensors.
    #[must_use]
    pub fn hardware_or_ideal(&self) -> Hardware {
        self.hardware.unwrap_or(Hardware {
            excitation: None,
            sampling: SamplingSpec::every_step(self.sim.dt),
            actuator: ActuatorSpec::default(),
            sensor: SensorSpec::default(),
        })
    }

    /// The unit the traces' command columns say, `Some("V")` or `Some("rad/s")` for a DC
    /// motor or a speed loop; `None` for a torque (the columns stay `cmd_l, cmd_r`).
    #[must_use]
    pub fn command_unit_suffix(&self) -> Option<&'static str> {
        let kind = self.hardware.map(|h| h.actuator.kind).unwrap_or_default();
        (kind != crate::plant::actuator::ActuatorKind::Torque).then(|| kind.command_unit_ascii())
    }

    /// The sampled loop of `kind` with this scenario's hardware (ideal and every step without a
    /// hardware layer).
    ///
    /// # Errors
    /// As [`SampledLoop::from_design`].
    pub fn sampled_loop_of(&self, kind: ControllerKind) -> Result<SampledLoop> {
        let design_kind = match kind {
            // A user's law needs the loop's observer and hardware, not a built-in law.
            ControllerKind::Custom(_) => ControllerKind::StateFeedback,
            k => k,
        };
        SampledLoop::from_design(
            &self.design,
            design_kind,
            self.plant,
            self.disturbance.clone(),
            self.observer_input,
            &self.hardware_or_ideal(),
            self.sim.dt,
        )
    }

    /// The sampled loop for one controller, when it runs in one: the scenario has a hardware
    /// layer, or the law exists only in discrete time.
    ///
    /// # Errors
    /// As [`SampledLoop::from_design`].
    pub fn sampled_loop(&self, kind: ControllerKind) -> Result<Option<SampledLoop>> {
        if self.runs_continuous(kind) {
            Ok(None)
        } else {
            self.sampled_loop_of(kind).map(Some)
        }
    }

    /// Whether `kind` runs in the continuous loop ([`ClosedLoop`], stepped by
    /// [`crate::sim::simulate`]) here: a built-in continuous-time law (a user's law counts as
    /// discrete-time) and no hardware. Otherwise it runs in [`Scenario::sampled_loop`].
    #[must_use]
    pub fn runs_continuous(&self, kind: ControllerKind) -> bool {
        self.hardware.is_none() && !kind.is_discrete_only()
    }

    /// Checks that `kind` can run here (an `lqr` needs weights; a custom law needs its
    /// controller, see [`Scenario::run_controller`]), building the loop it would run in.
    ///
    /// # Errors
    /// As [`Scenario::closed_loop`] and [`Scenario::sampled_loop`].
    pub fn check_controller(&self, kind: ControllerKind) -> Result<()> {
        match self.sampled_loop(kind)? {
            Some(_) => Ok(()),
            None => self.closed_loop(kind).map(|_| ()),
        }
    }

    /// Runs the scenario with a controller of your own ([`Controller`]), in the sampled loop
    /// with this scenario's hardware (every step, ideal, without a hardware layer), handing
    /// each sample to `recorder`; the sensor noise from stream `stream`.
    ///
    /// # Errors
    /// As [`SampledLoop::from_design`]; what the recorder returns.
    pub fn run_controller<R: Recorder + ?Sized>(
        &self,
        controller: &mut dyn Controller,
        recorder: &mut R,
        stream: u64,
    ) -> Result<RunSummary> {
        let sl = self.sampled_loop_of(ControllerKind::Custom("custom"))?;
        simulate_with(&sl, controller, &self.sim, recorder, stream)
    }

    /// Runs the scenario with one controller, handing each sample to `recorder` (the sensor
    /// noise, if any, from stream 0).
    ///
    /// # Errors
    /// Only what the recorder returns.
    pub fn run<R: Recorder + ?Sized>(
        &self,
        kind: ControllerKind,
        recorder: &mut R,
    ) -> Result<RunSummary> {
        self.run_stream(kind, recorder, 0)
    }

    /// [`Scenario::run`] with the sensor noise from stream `stream` (a Monte-Carlo sample's
    /// own; the continuous loop has no noise and ignores it).
    ///
    /// # Errors
    /// Only what the recorder returns.
    pub fn run_stream<R: Recorder + ?Sized>(
        &self,
        kind: ControllerKind,
        recorder: &mut R,
        stream: u64,
    ) -> Result<RunSummary> {
        if let ControllerKind::Custom(name) = kind {
            return Err(Error::input(
                "controller",
                format!("`{name}` is a user's law: run it with Scenario::run_controller"),
            ));
        }
        match self.sampled_loop(kind)? {
            Some(sl) => simulate_sampled(&sl, &self.sim, recorder, stream),
            None => simulate(&self.closed_loop(kind)?, &self.sim, recorder),
        }
    }
}
