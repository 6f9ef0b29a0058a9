//! The numbers the paper prints: Tables 2–4 and the steady-state errors of its text.

use serde::Serialize;

use crate::control::ismc::ControllerKind;
use crate::study::paper::configs::PaperScenario;

/// ITSE or ITAE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IndexKind {
    /// ∫ t·e² dt.
    Itse,
    /// ∫ t·|e| dt.
    Itae,
}

impl IndexKind {
    /// `itse` / `itae`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            IndexKind::Itse => "itse",
            IndexKind::Itae => "itae",
        }
    }
}

/// One printed cell of Tables 2–4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCell {
    /// 2, 3 or 4.
    pub table: u8,
    /// The scenario of the table.
    pub scenario: PaperScenario,
    /// ITSE or ITAE.
    pub index: IndexKind,
    /// ISMC or the "LQR" (state feedback) baseline.
    pub controller: ControllerKind,
    /// 0, 1, 2 for x1, x3, x5.
    pub output: usize,
    /// The printed value.
    pub paper: f64,
}

/// Tables 2–4 as printed.
#[must_use]
pub fn paper_cells() -> Vec<PaperCell> {
    use ControllerKind::{Ismc, StateFeedback};
    use IndexKind::{Itae, Itse};
    use PaperScenario::{Constant, Continuous, Parameter};
    let rows: [(PaperScenario, IndexKind, ControllerKind, [f64; 3]); 12] = [
        (Continuous, Itse, Ismc, [0.060, 0.005, 0.018]),
        (Continuous, Itse, StateFeedback, [0.225, 0.017, 0.700]),
        (Continuous, Itae, Ismc, [1.300, 0.350, 1.240]),
        (Continuous, Itae, StateFeedback, [13.00, 3.400, 27.00]),
        (Constant, Itse, Ismc, [0.060, 0.005, 0.018]),
        (Constant, Itse, StateFeedback, [0.130, 0.006, 0.050]),
        (Constant, Itae, Ismc, [0.900, 0.150, 0.280]),
        (Constant, Itae, StateFeedback, [6.200, 0.310, 4.000]),
        (Parameter, Itse, Ismc, [0.055, 0.021, 0.019]),
        (Parameter, Itse, StateFeedback, [0.640, 1.100, 1.100]),
        (Parameter, Itae, Ismc, [0.480, 0.250, 0.240]),
        (Parameter, Itae, StateFeedback, [10.00, 13.00, 14.00]),
    ];
    rows.iter()
        .flat_map(|&(scenario, index, controller, values)| {
            values
                .into_iter()
                .enumerate()
                .map(move |(output, paper)| PaperCell {
                    table: scenario.table().unwrap_or(0),
                    scenario,
                    index,
                    controller,
                    output,
                    paper,
                })
        })
        .collect()
}

/// The "LQR" steady-state errors under the constant disturbance the paper reports (x1, x5).
pub const PAPER_STEADY_ERRORS: [f64; 2] = [0.02, 0.01];
