//! The paper's four scenarios, its Tables 2–4 and the claims of its text, beside ours.
//!
//! - [`configs`]: the scenarios' identities and the embedded files;
//! - [`published`]: the numbers the paper prints;
//! - [`claims`]: the claims of the text, judged on our runs;
//! - [`edge`]: Table 4 at the state-feedback loop's stability edge;
//! - [`tables`]: the tables beside ours, as a report and as CSV;
//! - [`figures`]: the paper's Fig. 5–9.

pub mod claims;
pub mod configs;
pub mod edge;
pub mod figures;
pub mod published;
pub mod tables;

pub use claims::{Claim, ClaimId, STEADY_PROBE};
pub use configs::{EMBEDDED_DECOUPLED, EMBEDDED_RECOVERED, PaperDesign, PaperScenario, load_dir};
pub use edge::{EDGE_TOLERANCE, EdgeTable};
pub use figures::PaperFigure;
pub use published::{IndexKind, PAPER_STEADY_ERRORS, PaperCell, paper_cells};
pub use tables::{EdgeRow, PaperTableRow};

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::sim::outcome::Outcome;
use crate::study::batch::{OutputOptions, RunResult, run_all_with_progress};
use crate::study::scenario::Scenario;

/// A paper cell beside our value.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The printed cell.
    pub cell: PaperCell,
    /// Our value; `None` when our run fell or diverged.
    pub ours: Option<f64>,
    /// ours / paper.
    pub ratio: Option<f64>,
    /// How our run ended.
    pub outcome: Outcome,
}

/// Everything `twip paper` reports.
#[derive(Debug, Clone)]
pub struct PaperReport {
    /// Every cell of Tables 2–4 beside ours.
    pub comparisons: Vec<Comparison>,
    /// Table 4 at the state-feedback loop's edge, when the literal run is past it.
    pub edge: Option<EdgeTable>,
    /// The claims of the text.
    pub claims: Vec<Claim>,
    /// The runs behind them.
    pub runs: Vec<RunResult>,
    /// Which design the scenarios use (a label for the headings).
    pub design_label: String,
}

impl PaperReport {
    /// The claim `id`, if it was judged (the edge claim only is when the edge was found).
    #[must_use]
    pub fn claim(&self, id: ClaimId) -> Option<&Claim> {
        self.claims.iter().find(|c| c.id == id)
    }

    /// The comparison of one printed cell.
    #[must_use]
    pub fn cell(
        &self,
        scenario: PaperScenario,
        index: IndexKind,
        controller: ControllerKind,
        output: usize,
    ) -> Option<&Comparison> {
        self.comparisons.iter().find(|c| {
            c.cell.scenario == scenario
                && c.cell.index == index
                && c.cell.controller == controller
                && c.cell.output == output
        })
    }
}

fn value(run: &RunResult, index: IndexKind, output: usize) -> Option<f64> {
    if !run.summary.outcome.completed() {
        return None;
    }
    let e = &run.summary.outputs[output];
    Some(match index {
        IndexKind::Itse => e.itse,
        IndexKind::Itae => e.itae,
    })
}

/// Each printed cell beside our value from the run of its scenario and controller.
pub(crate) fn compare(cells: &[PaperCell], runs: &[RunResult]) -> Result<Vec<Comparison>> {
    cells
        .iter()
        .map(|&cell| {
            let run = claims::get(runs, cell.scenario, cell.controller)?;
            let ours = value(run, cell.index, cell.output);
            Ok(Comparison {
                cell,
                ours,
                ratio: ours.map(|v| v / cell.paper),
                outcome: run.summary.outcome,
            })
        })
        .collect()
}

/// Runs the four paper scenarios (named as [`PaperScenario::name`]) with ISMC and state
/// feedback and compares with the paper. Writes traces and indices under `out.dir` when set.
///
/// # Errors
/// [`Error::InvalidInput`] when a scenario is missing or lacks a controller; output errors.
pub fn run_paper(
    scenarios: &[Scenario],
    out: &OutputOptions,
    design_label: &str,
) -> Result<PaperReport> {
    run_paper_with_progress(scenarios, out, design_label, &|_, _, _| {})
}

/// [`run_paper`] with a progress callback (see [`run_all_with_progress`]).
///
/// # Errors
/// As [`run_paper`].
pub fn run_paper_with_progress(
    scenarios: &[Scenario],
    out: &OutputOptions,
    design_label: &str,
    progress: &(dyn Fn(usize, usize, &RunResult) + Sync),
) -> Result<PaperReport> {
    for p in PaperScenario::ALL {
        let s = p.find(scenarios)?;
        for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
            if !s.controllers.contains(&kind) {
                return Err(Error::Scenario {
                    path: s.origin.clone(),
                    message: format!("controllers: the paper's tables need `{}`", kind.name()),
                });
            }
        }
    }
    let parameter = PaperScenario::Parameter.find(scenarios)?;
    let (runs, edge) = rayon::join(
        || run_all_with_progress(scenarios, out, &[STEADY_PROBE], progress),
        || edge::edge_table(parameter),
    );
    let (runs, edge) = (runs?, edge?);
    let comparisons = compare(&paper_cells(), &runs)?;
    let claims = claims::judge(&runs, edge.as_ref())?;
    Ok(PaperReport {
        comparisons,
        edge,
        claims,
        runs,
        design_label: design_label.to_string(),
    })
}
