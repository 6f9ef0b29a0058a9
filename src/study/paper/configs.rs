//! The paper's four scenarios: their identities, the shipped files embedded in the binary, and
//! loading a folder of edited copies.

use std::path::Path;

use crate::error::{Error, Result};
use crate::study::scenario::Scenario;

/// One of the paper's four scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PaperScenario {
    /// No disturbance, no variation (Fig. 5–6).
    Regulation,
    /// d_L = 0.3 sin t, d_R = 0.3 cos t (Fig. 7, Table 2).
    Continuous,
    /// d_L = 0.3 N·m for 10 s ≤ t < 30 s (Fig. 8, Table 3).
    Constant,
    /// The plant's parameters at 1.45 × the design's (Fig. 9, Table 4).
    Parameter,
}

impl PaperScenario {
    /// The four, in the paper's order.
    pub const ALL: [PaperScenario; 4] = [
        PaperScenario::Regulation,
        PaperScenario::Continuous,
        PaperScenario::Constant,
        PaperScenario::Parameter,
    ];

    /// The scenario's name: its file stem and output folder.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PaperScenario::Regulation => "regulation",
            PaperScenario::Continuous => "continuous",
            PaperScenario::Constant => "constant",
            PaperScenario::Parameter => "parameter",
        }
    }

    /// The scenario called `name`, if it is one of the four.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The paper's table of this scenario's indices (2, 3, 4; none for regulation).
    #[must_use]
    pub fn table(self) -> Option<u8> {
        match self {
            PaperScenario::Regulation => None,
            PaperScenario::Continuous => Some(2),
            PaperScenario::Constant => Some(3),
            PaperScenario::Parameter => Some(4),
        }
    }

    /// This scenario among `scenarios` (found by name).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when it is not there.
    pub fn find(self, scenarios: &[Scenario]) -> Result<&Scenario> {
        scenarios
            .iter()
            .find(|s| s.name == self.name())
            .ok_or_else(|| {
                Error::input(
                    "scenarios",
                    format!("the paper scenario `{}` is missing", self.name()),
                )
            })
    }
}

/// The shipped scenario files (`configs/*.toml`), embedded in the binary.
pub const EMBEDDED_DECOUPLED: [(PaperScenario, &str); 4] = [
    (
        PaperScenario::Regulation,
        include_str!("../../../configs/regulation.toml"),
    ),
    (
        PaperScenario::Continuous,
        include_str!("../../../configs/continuous.toml"),
    ),
    (
        PaperScenario::Constant,
        include_str!("../../../configs/constant.toml"),
    ),
    (
        PaperScenario::Parameter,
        include_str!("../../../configs/parameter.toml"),
    ),
];

/// The same four scenarios with the paper's own gain K_paper recovered from its published
/// numbers (docs/reproduction.md, "The paper's own gain"; `configs/recovered/*.toml`).
pub const EMBEDDED_RECOVERED: [(PaperScenario, &str); 4] = [
    (
        PaperScenario::Regulation,
        include_str!("../../../configs/recovered/regulation.toml"),
    ),
    (
        PaperScenario::Continuous,
        include_str!("../../../configs/recovered/continuous.toml"),
    ),
    (
        PaperScenario::Constant,
        include_str!("../../../configs/recovered/constant.toml"),
    ),
    (
        PaperScenario::Parameter,
        include_str!("../../../configs/recovered/parameter.toml"),
    ),
];

/// The two gains the embedded paper scenarios come with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperDesign {
    /// The decoupled K derived from the paper's poles (docs/reproduction.md), the default.
    Decoupled,
    /// K_paper, recovered from the paper's published numbers (docs/reproduction.md).
    Recovered,
}

impl PaperDesign {
    /// The embedded files of this design.
    #[must_use]
    pub fn files(self) -> &'static [(PaperScenario, &'static str); 4] {
        match self {
            PaperDesign::Decoupled => &EMBEDDED_DECOUPLED,
            PaperDesign::Recovered => &EMBEDDED_RECOVERED,
        }
    }

    /// The embedded text of one scenario with this design.
    #[must_use]
    pub fn text(self, scenario: PaperScenario) -> &'static str {
        self.files()
            .iter()
            .find(|(s, _)| *s == scenario)
            .map_or("", |(_, text)| text)
    }

    /// One embedded scenario with this design, parsed.
    ///
    /// # Errors
    /// [`Error::Scenario`] (a bug in a shipped file, caught by the tests).
    pub fn scenario(self, scenario: PaperScenario) -> Result<Scenario> {
        Scenario::from_toml(
            self.text(scenario),
            Path::new(&format!("<embedded:{}>", scenario.name())),
        )
    }

    /// The four embedded scenarios with this design.
    ///
    /// # Errors
    /// [`Error::Scenario`] (a bug in a shipped file, caught by the tests).
    pub fn scenarios(self) -> Result<Vec<Scenario>> {
        PaperScenario::ALL
            .iter()
            .map(|&s| self.scenario(s))
            .collect()
    }

    /// A heading for reports.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            PaperDesign::Decoupled => {
                "decoupled K from the paper's poles (docs/reproduction.md §2), embedded configs"
            }
            PaperDesign::Recovered => {
                "K_paper recovered from the paper's numbers (docs/reproduction.md §2b), embedded configs"
            }
        }
    }
}

/// Loads the four paper scenarios from `dir/<name>.toml`.
///
/// # Errors
/// As [`Scenario::load`], and [`Error::Scenario`] when a file's `name` is not its stem.
pub fn load_dir(dir: &Path) -> Result<Vec<Scenario>> {
    PaperScenario::ALL
        .iter()
        .map(|s| {
            let name = s.name();
            let path = dir.join(format!("{name}.toml"));
            let loaded = Scenario::load(&path)?;
            if loaded.name != name {
                return Err(Error::Scenario {
                    path,
                    message: format!(
                        "name = {:?}: the paper's tables need it to be {name:?}",
                        loaded.name
                    ),
                });
            }
            Ok(loaded)
        })
        .collect()
}
