//! The scenario file as written: serde structs, one per table, every level denying unknown
//! keys. Omitted keys take the paper's values. [`ScenarioFile::build`] validates them.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use crate::control::design::{paper_observer_poles, paper_poles, paper_yaw_poles};
use crate::control::ismc::{ControllerKind, IsmcTuning, Switching};
use crate::control::observer::ObserverGain;
use crate::control::sampled::{Discretization, Precision};
use crate::error::{Error, Result};
use crate::plant::disturbance::Waveform;
use crate::plant::model::B4Sign;
use crate::plant::params::{ParamMask, Params};
use crate::sim::closed_loop::ObserverInput;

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
    /// The pole as a complex number.
    #[must_use]
    pub fn to_complex(self) -> Complex<f64> {
        match self {
            PoleSpec::Real(re) => Complex::new(re, 0.0),
            PoleSpec::Complex([re, im]) => Complex::new(re, im),
        }
    }

    /// The spec of a pole.
    #[must_use]
    pub fn from_complex(p: Complex<f64>) -> Self {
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
    /// Decoupled sum/yaw placement (docs/reproduction.md §2), with `yaw_poles`.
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
    /// k1 of the super-twisting law.
    pub st_k1: f64,
    /// k2 of the super-twisting law.
    pub st_k2: f64,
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
            st_k1: t.st_k1,
            st_k2: t.st_k2,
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
    /// The most steps a run may take (t_end / dt); default 10⁸.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
}

impl Default for SimulationFile {
    fn default() -> Self {
        SimulationFile {
            dt: 1e-3,
            t_end: 50.0,
            x0: vec![0.1, 0.0, 0.2, 0.0, 0.3, 0.0],
            observer_input: ObserverInput::Applied,
            max_steps: None,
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
    ParamMask::all_but_g()
        .names()
        .into_iter()
        .map(String::from)
        .collect()
}

fn default_controllers() -> Vec<ControllerKind> {
    vec![ControllerKind::Ismc, ControllerKind::StateFeedback]
}

/// The `[sampling]` table: the controller as firmware runs it (docs/reproduction.md §11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingFile {
    /// The sample period \[s\], a whole number of `simulation.dt`.
    pub period: f64,
    /// The delay from a tick to its command reaching the wheels \[s\]; default 0.
    #[serde(default)]
    pub delay: f64,
    /// `zoh` or `euler`; default `zoh`.
    #[serde(default)]
    pub discretization: Discretization,
    /// `f64` or `f32`: the precision the law computes in; default `f64`.
    #[serde(default)]
    pub precision: Precision,
}

/// The `[sensor]` table: the sensors of x1, x3, x5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorFile {
    /// Noise standard deviation per tick [m, rad, rad].
    pub noise: Vec<f64>,
    /// Constant offset [m, rad, rad].
    pub bias: Vec<f64>,
    /// Resolution [m, rad, rad]; 0 for none.
    pub quantum: Vec<f64>,
    /// The noise generator's seed.
    pub seed: u64,
}

impl Default for SensorFile {
    fn default() -> Self {
        SensorFile {
            noise: vec![0.0; 3],
            bias: vec![0.0; 3],
            quantum: vec![0.0; 3],
            seed: 1,
        }
    }
}

/// The `[excitation]` table: an identification experiment's PRBS added to the law's command
/// at each tick, before the torque limit (the firmware crate's `Excitation`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExcitationFile {
    /// The sum channel's amplitude: ± this on both wheels (pitch and position) \[N·m\].
    pub sum: f64,
    /// The difference channel's amplitude: ± this on the left wheel, ∓ on the right (yaw)
    /// \[N·m\].
    pub difference: f64,
    /// How long each sign is held \[s\]: a whole number of periods; default one period.
    pub hold: Option<f64>,
    /// The sequence's seed.
    pub seed: u64,
}

impl Default for ExcitationFile {
    fn default() -> Self {
        ExcitationFile {
            sum: 0.0,
            difference: 0.0,
            hold: None,
            seed: 1,
        }
    }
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
    /// The sampled controller (with `[actuator]` and `[sensor]`, the hardware layer).
    pub sampling: Option<SamplingFile>,
    /// The wheel motors (docs/actuators.md).
    pub actuator: Option<crate::plant::actuator::ActuatorSpec>,
    /// The sensors.
    pub sensor: Option<SensorFile>,
    /// An identification experiment's excitation (needs `[sampling]`).
    pub excitation: Option<ExcitationFile>,
}

impl ScenarioFile {
    /// Parses TOML text.
    ///
    /// # Errors
    /// [`Error::Scenario`] with the parser's message, with line and column (and for an
    /// unknown key its name and the allowed ones); the file is named by the caller
    /// when it wraps the error.
    pub fn parse(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let message = e.message().trim_end();
            let mut message = match e.span() {
                Some(span) => format!("{}: {message}", locate(text, span.start)),
                None => message.to_string(),
            };
            // The parser's rendering of the offending line with a caret under it.
            let rendered = e.to_string();
            let snippet: Vec<&str> = rendered
                .lines()
                .filter(|l| {
                    let t = l.trim_start();
                    t.starts_with('|')
                        || t.split_once(" |")
                            .is_some_and(|(n, _)| n.trim().parse::<usize>().is_ok())
                })
                .collect();
            if !snippet.is_empty() {
                message.push('\n');
                message.push_str(&snippet.join("\n"));
            }
            Error::Scenario {
                path: std::path::PathBuf::new(),
                message,
            }
        })
    }
}

/// "line L, column C (in [table])" for a byte offset into TOML text.
fn locate(text: &str, offset: usize) -> String {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    // A key on a table header line ([name]) is the table itself, not a key of the table before.
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let this_line = text[line_start..].lines().next().unwrap_or("").trim();
    if this_line.starts_with('[') {
        let header = this_line.split('#').next().unwrap_or(this_line).trim();
        return format!("line {line}, column {column} (the table header {header})");
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .and_then(|l| l.split('#').next())
        .map(str::trim);
    match table {
        Some(t) => format!("line {line}, column {column} (in {t})"),
        None => format!("line {line}, column {column}"),
    }
}
