//! Scenario files: one TOML file describes one simulation scenario (REPRODUCTION.md §6–7).
//!
//! Every table and key is documented in `configs/README.md`; every level denies unknown keys,
//! and every number is checked to be finite (TOML accepts `nan` and `inf`). Omitted keys take
//! the paper's values.

use std::path::{Path, PathBuf};

use nalgebra::{Complex, Matrix2x6};
use serde::{Deserialize, Serialize};

use crate::design::{
    Design, DesignSpec, GainMethod, paper_observer_poles, paper_poles, paper_yaw_poles,
};
use crate::disturbance::{Disturbance, Term, Waveform};
use crate::error::{Error, Result};
use crate::ismc::{ControllerKind, IsmcTuning, Switching};
use crate::model::{B4Sign, State};
use crate::observer::ObserverGain;
use crate::params::{PARAM_NAMES, Params};
use crate::simulate::{ClosedLoop, ObserverInput, Recorder, RunSummary, SimConfig, simulate};
use crate::variation::{PlantSchedule, Variation};

/// A pole in a scenario file: a real number, or `[re, im]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a pole: a real number or a pair [re, im]")]
pub enum PoleSpec {
    /// A real pole.
    Real(f64),
    /// A complex pole `[re, im]`; its conjugate must be listed too.
    Complex([f64; 2]),
}

impl PoleSpec {
    fn to_complex(self) -> Complex<f64> {
        match self {
            PoleSpec::Real(re) => Complex::new(re, 0.0),
            PoleSpec::Complex([re, im]) => Complex::new(re, im),
        }
    }

    fn from_complex(p: Complex<f64>) -> Self {
        if p.im == 0.0 {
            PoleSpec::Real(p.re)
        } else {
            PoleSpec::Complex([p.re, p.im])
        }
    }
}

/// How the scenario's gain K is obtained (`design.placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlacementKind {
    /// Decoupled sum/yaw placement (REPRODUCTION.md §2), with `yaw_poles`.
    #[default]
    Decoupled,
    /// Robust MIMO placement of all six poles (Tits–Yang).
    Robust,
    /// An explicit `gain`.
    Explicit,
}

/// The `[design]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DesignFile {
    /// Closed-loop poles of A − B·K (six).
    pub poles: Vec<PoleSpec>,
    /// `decoupled` or `explicit`.
    pub placement: PlacementKind,
    /// The two poles of the yaw channel (decoupled placement).
    pub yaw_poles: Vec<PoleSpec>,
    /// The explicit gain K, two rows of six (explicit placement).
    pub gain: Option<Vec<Vec<f64>>>,
    /// Accept an explicit gain whose closed loop is unstable.
    pub allow_unstable: bool,
    /// The three observer poles.
    pub observer_poles: Vec<PoleSpec>,
    /// How L1 is computed: `auto` or `robust_dual`.
    pub observer_placement: ObserverGain,
    /// μ of Eq. (52).
    pub mu: f64,
    /// k of Eq. (52).
    pub k: f64,
    /// δ of Eq. (52).
    pub delta: f64,
    /// The switching function: `boundary_layer`, `sign` or `tanh`.
    pub switching: Switching,
    /// The sign of b4 in Eq. (11): `physical` or `as_printed`.
    pub b4_sign: B4Sign,
}

impl Default for DesignFile {
    fn default() -> Self {
        let t = IsmcTuning::default();
        DesignFile {
            poles: paper_poles()
                .into_iter()
                .map(PoleSpec::from_complex)
                .collect(),
            placement: PlacementKind::Decoupled,
            yaw_poles: paper_yaw_poles()
                .into_iter()
                .map(PoleSpec::from_complex)
                .collect(),
            gain: None,
            allow_unstable: false,
            observer_poles: paper_observer_poles()
                .into_iter()
                .map(PoleSpec::from_complex)
                .collect(),
            observer_placement: ObserverGain::Auto,
            mu: t.mu,
            k: t.k,
            delta: t.delta,
            switching: t.switching,
            b4_sign: B4Sign::Physical,
        }
    }
}

/// The `[simulation]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationFile {
    /// Fixed RK4 step \[s\].
    pub dt: f64,
    /// End time \[s\] (a whole number of steps).
    pub t_end: f64,
    /// Initial plant state [m, m/s, rad, rad/s, rad, rad/s].
    pub x0: Vec<f64>,
    /// `applied` (u + d) or `commanded` (u).
    pub observer_input: ObserverInput,
}

impl Default for SimulationFile {
    fn default() -> Self {
        SimulationFile {
            dt: 1e-3,
            t_end: 50.0,
            x0: vec![0.1, 0.0, 0.2, 0.0, 0.3, 0.0],
            observer_input: ObserverInput::Applied,
        }
    }
}

/// One disturbance term in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TermFile {
    /// `constant`, `sine` or `cosine`.
    pub kind: Waveform,
    /// The value (constant) or amplitude (sine, cosine) [N·m].
    pub amplitude: f64,
    /// Angular frequency [rad/s] (sine, cosine only).
    pub frequency: Option<f64>,
    /// Phase \[rad\] (sine, cosine only).
    pub phase: Option<f64>,
    /// Switch-on time \[s\]; default 0.
    pub start: Option<f64>,
    /// Switch-off time \[s\]; default never.
    pub stop: Option<f64>,
}

/// The `[disturbance]` table: lists of terms per wheel.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceFile {
    /// Terms of d_L.
    pub left: Vec<TermFile>,
    /// Terms of d_R.
    pub right: Vec<TermFile>,
}

/// A weight matrix in the file: its diagonal as a list, or the full matrix as a list of rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a list of numbers (the diagonal) or a list of rows"
)]
pub enum WeightSpec {
    /// The diagonal.
    Diagonal(Vec<f64>),
    /// The full matrix, row by row.
    Full(Vec<Vec<f64>>),
}

impl WeightSpec {
    fn matrix<const N: usize>(
        &self,
        key: &str,
    ) -> std::result::Result<nalgebra::SMatrix<f64, N, N>, String> {
        let mut m = nalgebra::SMatrix::<f64, N, N>::zeros();
        match self {
            WeightSpec::Diagonal(d) => {
                if d.len() != N {
                    return Err(format!(
                        "{key}: {N} diagonal entries needed, {} given",
                        d.len()
                    ));
                }
                for (i, &v) in d.iter().enumerate() {
                    m[(i, i)] = finite(&format!("{key}[{i}]"), v)?;
                }
            }
            WeightSpec::Full(rows) => {
                if rows.len() != N || rows.iter().any(|r| r.len() != N) {
                    return Err(format!("{key}: {N} rows of {N} numbers needed"));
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

/// The `[lqr]` table: the weights of the `lqr` controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrFile {
    /// Q (6×6, symmetric ≥ 0): state weights; default the identity.
    pub q: WeightSpec,
    /// R (2×2, symmetric > 0): torque weights; default the identity.
    pub r: WeightSpec,
}

impl Default for LqrFile {
    fn default() -> Self {
        LqrFile {
            q: WeightSpec::Diagonal(vec![1.0; 6]),
            r: WeightSpec::Diagonal(vec![1.0; 2]),
        }
    }
}

/// The `[variation]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariationFile {
    /// Factor applied to the listed parameters (1.45 = +45 %).
    pub scale: f64,
    /// The parameters scaled; default every Table 1 parameter except g.
    #[serde(default = "default_varied")]
    pub parameters: Vec<String>,
    /// Ramp time \[s\] over which the change is applied; default: at t = 0.
    pub ramp: Option<f64>,
}

fn default_varied() -> Vec<String> {
    PARAM_NAMES
        .iter()
        .filter(|n| **n != "g")
        .map(|n| n.to_string())
        .collect()
}

fn default_controllers() -> Vec<ControllerKind> {
    vec![ControllerKind::Ismc, ControllerKind::StateFeedback]
}

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name (output folder); default: the file's stem.
    pub name: Option<String>,
    /// A line describing the scenario.
    pub description: Option<String>,
    /// Controllers to run: `ismc`, `state_feedback`.
    #[serde(default = "default_controllers")]
    pub controllers: Vec<ControllerKind>,
    /// Nominal plant parameters (Table 1 names; omitted fields take Table 1).
    #[serde(default)]
    pub plant: Params,
    /// The controller and observer design.
    #[serde(default)]
    pub design: DesignFile,
    /// Step, horizon, initial state, observer input.
    #[serde(default)]
    pub simulation: SimulationFile,
    /// Disturbance torques.
    #[serde(default)]
    pub disturbance: DisturbanceFile,
    /// Change of the plant's parameters from the design's.
    pub variation: Option<VariationFile>,
    /// Weights of the `lqr` controller.
    pub lqr: Option<LqrFile>,
}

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
}

fn finite(key: &str, v: f64) -> std::result::Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{key} = {v} is not a finite number"))
    }
}

fn poles(key: &str, specs: &[PoleSpec]) -> std::result::Result<Vec<Complex<f64>>, String> {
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

fn term(key: &str, t: &TermFile) -> std::result::Result<Term, String> {
    let wave = matches!(t.kind, Waveform::Sine | Waveform::Cosine);
    if !wave && (t.frequency.is_some() || t.phase.is_some()) {
        return Err(format!(
            "{key}: a constant term takes no frequency or phase"
        ));
    }
    if wave && t.frequency.is_none() {
        return Err(format!("{key}.frequency is missing (rad/s)"));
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
    term.validate().map_err(|e| format!("{key}: {e}"))?;
    Ok(term)
}

/// "line L, column C (in [table])" for a byte offset into TOML text.
fn locate(text: &str, offset: usize) -> String {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    let table = before
        .lines()
        .rev()
        .skip(1)
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .and_then(|l| l.split('#').next())
        .map(str::trim);
    match table {
        Some(t) => format!("line {line}, column {column} (in {t})"),
        None => format!("line {line}, column {column}"),
    }
}

impl ScenarioFile {
    /// Parses TOML text.
    ///
    /// # Errors
    /// The parser's message (with line and column, and for an unknown key its name and the
    /// allowed ones) as a `String`.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let message = e.message().trim_end();
            match e.span() {
                Some(span) => format!("{}: {message}", locate(text, span.start)),
                None => message.to_string(),
            }
        })
    }

    /// Validates the file and computes the design.
    ///
    /// # Errors
    /// A message naming the key path of the first problem.
    pub fn build(
        &self,
        default_name: &str,
        origin: &Path,
    ) -> std::result::Result<Scenario, String> {
        if self.controllers.is_empty() {
            return Err("controllers: at least one controller is needed".into());
        }
        for (i, c) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(c) {
                return Err(format!("controllers: `{}` is listed twice", c.name()));
            }
        }
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
            || name.starts_with('.')
        {
            return Err(format!(
                "name = {name:?}: use letters, digits, '_', '-' or '.' (it names a folder)"
            ));
        }
        self.plant.validate().map_err(|e| match e {
            Error::InvalidParameters { problems } => problems
                .iter()
                .map(|p| format!("plant.{p}"))
                .collect::<Vec<_>>()
                .join("; "),
            other => format!("plant: {other}"),
        })?;
        let d = &self.design;
        let pole_set = poles("design.poles", &d.poles)?;
        if pole_set.len() != 6 {
            return Err(format!(
                "design.poles: 6 poles needed, {} given",
                pole_set.len()
            ));
        }
        let observer_poles = poles("design.observer_poles", &d.observer_poles)?;
        if observer_poles.len() != 3 {
            return Err(format!(
                "design.observer_poles: 3 poles needed, {} given",
                observer_poles.len()
            ));
        }
        let method = match d.placement {
            PlacementKind::Decoupled => {
                if d.gain.is_some() {
                    return Err("design.gain is only read with placement = \"explicit\"".into());
                }
                let yaw = poles("design.yaw_poles", &d.yaw_poles)?;
                let yaw_poles: [Complex<f64>; 2] = yaw.try_into().map_err(|v: Vec<_>| {
                    format!("design.yaw_poles: 2 poles needed, {} given", v.len())
                })?;
                GainMethod::Decoupled { yaw_poles }
            }
            PlacementKind::Robust => {
                if d.gain.is_some() {
                    return Err("design.gain is only read with placement = \"explicit\"".into());
                }
                GainMethod::Robust
            }
            PlacementKind::Explicit => {
                let rows = d
                    .gain
                    .as_ref()
                    .ok_or("design.gain is required with placement = \"explicit\"")?;
                if rows.len() != 2 || rows.iter().any(|r| r.len() != 6) {
                    return Err(format!(
                        "design.gain must be 2 rows of 6 numbers, got {} row(s) of {:?}",
                        rows.len(),
                        rows.iter().map(Vec::len).collect::<Vec<_>>()
                    ));
                }
                let mut gain = Matrix2x6::zeros();
                for (i, row) in rows.iter().enumerate() {
                    for (j, &v) in row.iter().enumerate() {
                        gain[(i, j)] = finite(&format!("design.gain[{i}][{j}]"), v)?;
                    }
                }
                GainMethod::Explicit {
                    gain,
                    allow_unstable: d.allow_unstable,
                }
            }
        };
        let tuning = IsmcTuning {
            mu: finite("design.mu", d.mu)?,
            k: finite("design.k", d.k)?,
            delta: finite("design.delta", d.delta)?,
            switching: d.switching,
        };
        tuning.validate().map_err(|e| match e {
            Error::InvalidInput { what, why } => format!("design.{what} = {why}"),
            other => format!("design: {other}"),
        })?;
        let lqr = match (&self.lqr, self.controllers.contains(&ControllerKind::Lqr)) {
            (None, false) => None,
            (table, _) => {
                let t = table.clone().unwrap_or_default();
                Some((t.q.matrix::<6>("lqr.q")?, t.r.matrix::<2>("lqr.r")?))
            }
        };
        let spec = DesignSpec {
            params: self.plant,
            b4_sign: d.b4_sign,
            poles: pole_set,
            method,
            observer_poles,
            observer_gain: d.observer_placement,
            tuning,
            lqr,
        };
        let design = Design::new(spec).map_err(|e| format!("design: {e}"))?;

        let s = &self.simulation;
        let x0: [f64; 6] =
            s.x0.clone().try_into().map_err(|v: Vec<f64>| {
                format!("simulation.x0: 6 numbers needed, {} given", v.len())
            })?;
        let dt = finite("simulation.dt", s.dt)?;
        let t_end = finite("simulation.t_end", s.t_end)?;
        let sim = SimConfig::new(dt, t_end, State::from(x0)).map_err(|e| match e {
            Error::InvalidInput { what, why } => format!("{what} = {why}"),
            other => other.to_string(),
        })?;

        let mut disturbance = Disturbance::none();
        for (wheel, terms, out) in [
            ("left", &self.disturbance.left, &mut disturbance.left),
            ("right", &self.disturbance.right, &mut disturbance.right),
        ] {
            for (i, t) in terms.iter().enumerate() {
                out.push(term(&format!("disturbance.{wheel}[{i}]"), t)?);
            }
        }

        let variation = match &self.variation {
            None => Variation::none(),
            Some(v) => {
                let selected = Variation::select(&v.parameters).map_err(|e| e.to_string())?;
                let scale = finite("variation.scale", v.scale)?;
                if scale <= 0.0 {
                    return Err(format!("variation.scale = {scale} must be > 0"));
                }
                let mut variation = Variation::scaled(scale, &selected);
                variation.ramp = match v.ramp {
                    Some(r) => Some(finite("variation.ramp", r)?),
                    None => None,
                };
                variation.validate().map_err(|e| e.to_string())?;
                variation
            }
        };
        let plant = PlantSchedule::new(self.plant, d.b4_sign, variation)
            .map_err(|e| format!("variation: the varied plant is invalid: {e}"))?;
        Ok(Scenario {
            name,
            description: self.description.clone().unwrap_or_default(),
            origin: origin.to_path_buf(),
            source: String::new(),
            controllers: self.controllers.clone(),
            design,
            plant,
            disturbance,
            sim,
            observer_input: s.observer_input,
        })
    }
}

impl Scenario {
    /// Parses and validates scenario text; `origin` names it in errors, and its file stem is
    /// the default name.
    ///
    /// # Errors
    /// [`Error::Scenario`] with the origin and a message naming the key (or line and column).
    pub fn from_toml(text: &str, origin: &Path) -> Result<Self> {
        let wrap = |message: String| Error::Scenario {
            path: origin.to_path_buf(),
            message,
        };
        let file = ScenarioFile::parse(text).map_err(wrap)?;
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
        let wrap = |message: String| Error::Scenario {
            path: origin.to_path_buf(),
            message,
        };
        let stem = origin
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scenario")
            .trim_start_matches("<embedded:")
            .trim_end_matches('>');
        file.build(stem, origin).map_err(wrap)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read; otherwise as [`Scenario::from_toml`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// The closed loop for one controller.
    ///
    /// # Errors
    /// As [`Design::closed_loop`] (not for a scenario that validated: an `lqr` controller
    /// always has weights).
    pub fn closed_loop(&self, kind: ControllerKind) -> Result<ClosedLoop> {
        self.design.closed_loop(
            kind,
            self.plant,
            self.disturbance.clone(),
            self.observer_input,
        )
    }

    /// Runs the scenario with one controller, handing each sample to `recorder`.
    ///
    /// # Errors
    /// Only what the recorder returns.
    pub fn run<R: Recorder + ?Sized>(
        &self,
        kind: ControllerKind,
        recorder: &mut R,
    ) -> Result<RunSummary> {
        simulate(&self.closed_loop(kind)?, &self.sim, recorder)
    }
}
