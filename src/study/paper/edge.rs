//! Table 4 taken at the stability edge of the state-feedback loop: the faithful way to read
//! the paper's parameter-variation case (docs/reproduction.md §7).

use crate::control::ismc::ControllerKind;
use crate::error::Result;
use crate::study::batch::{OutputOptions, RunResult, run_all};
use crate::study::paper::Comparison;
use crate::study::paper::compare;
use crate::study::paper::configs::PaperScenario;
use crate::study::paper::published::paper_cells;
use crate::study::scenario::Scenario;
use crate::study::sweep::{Limit, LimitFinding, LimitSpec, find_limit, with_overrides};

/// The tolerance of the edge search on `variation.scale`.
pub const EDGE_TOLERANCE: f64 = 0.002;

/// Table 4 taken just inside the stability edge of the state-feedback loop: the scale found by
/// bisection, and both controllers run there.
#[derive(Debug, Clone)]
pub struct EdgeTable {
    /// The bisection's result.
    pub limit: Limit,
    /// The `variation.scale` used: the largest value found to hold.
    pub scale: f64,
    /// Table 4's cells beside ours at that scale.
    pub comparisons: Vec<Comparison>,
    /// The runs (ISMC, state feedback).
    pub runs: Vec<RunResult>,
}

/// Bisects `variation.scale` of the parameter scenario between 1 and its own scale for the
/// edge of the state-feedback loop, and runs Table 4 there. `None` when the literal scale
/// already holds or the loop fails even without variation.
///
/// # Errors
/// As [`find_limit`] and [`run_all`].
pub fn edge_table(parameter: &Scenario) -> Result<Option<EdgeTable>> {
    let literal = parameter
        .plant
        .variation()
        .factors
        .iter()
        .copied()
        .fold(1.0f64, f64::max);
    if literal <= 1.0 {
        return Ok(None);
    }
    // Plain bisection: the fewest runs, while the main runs keep the other cores busy.
    let spec = LimitSpec::new(
        ControllerKind::StateFeedback,
        "variation.scale",
        (1.0, literal),
        EDGE_TOLERANCE,
    )
    .with_probes(1);
    let limit = find_limit(parameter, &spec)?;
    let LimitFinding::Edge { holds: scale, .. } = limit.finding else {
        return Ok(None);
    };
    let at_edge = with_overrides(parameter, &[("variation.scale".into(), scale)])?;
    let runs = run_all(
        std::slice::from_ref(&at_edge),
        &OutputOptions {
            dir: None,
            every: 1,
        },
        &[],
    )?;
    let cells: Vec<_> = paper_cells()
        .into_iter()
        .filter(|c| c.scenario == PaperScenario::Parameter)
        .collect();
    let comparisons = compare(&cells, &runs)?;
    let runs = [ControllerKind::Ismc, ControllerKind::StateFeedback]
        .iter()
        .filter_map(|&k| runs.iter().find(|r| r.controller == k).cloned())
        .collect();
    Ok(Some(EdgeTable {
        limit,
        scale,
        comparisons,
        runs,
    }))
}
