//! The claims of the paper's text (Fig. 5–9), each checked against our runs.

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::model::{X1, X5};
use crate::sim::indices::ErrorIndices;
use crate::sim::outcome::Outcome;
use crate::study::batch::{RunResult, find};
use crate::study::paper::configs::PaperScenario;
use crate::study::paper::edge::EdgeTable;
use crate::study::paper::published::PAPER_STEADY_ERRORS;

/// The time just before the constant disturbance is removed, where the steady-state errors are
/// read \[s\].
pub const STEADY_PROBE: f64 = 30.0;

/// Which claim of the text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ClaimId {
    /// Regulation: the estimation errors of x2, x4, x6 reach zero in < 2 s (Fig. 5).
    ObserverConverges,
    /// Regulation: the outputs settle within 5 s (Fig. 6a).
    OutputsSettle,
    /// Constant disturbance: the ISMC has zero steady-state error (Fig. 8).
    IsmcRejectsConstant,
    /// Constant disturbance: "LQR" keeps steady errors 0.02 (x1) and 0.01 (x5).
    LqrSteadyErrors,
    /// Parameter variation: the ISMC settles five times faster than "LQR" (Fig. 9).
    ParameterFiveTimesFaster,
    /// The same at the state-feedback loop's stability edge (only when the edge was found).
    EdgeFiveTimesFaster,
}

/// A claim of the paper's text, with our figure and whether it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Which claim.
    pub id: ClaimId,
    /// What the paper says.
    pub text: String,
    /// Our figure.
    pub ours: String,
    /// Whether our run bears the claim out.
    pub held: bool,
}

/// The slowest settling time of a set of errors; `None` when one did not settle.
#[must_use]
pub fn max_settling(errors: &[ErrorIndices; 3]) -> Option<f64> {
    errors
        .iter()
        .map(|e| e.settling_time)
        .try_fold(0.0f64, |m, s| s.map(|s| m.max(s)))
}

fn fmt_small(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}

fn fmt_time(t: Option<f64>) -> String {
    t.map_or("not settled".into(), |t| format!("{t:.2} s"))
}

/// The run of `scenario` with `kind`, or an error saying it was not run.
pub(crate) fn get(
    runs: &[RunResult],
    scenario: PaperScenario,
    kind: ControllerKind,
) -> Result<&RunResult> {
    find(runs, scenario.name(), kind)
        .ok_or_else(|| Error::input("scenarios", format!("{} was not run", scenario.name())))
}

/// The claims, judged on the paper runs (which must hold the ISMC and state feedback of every
/// paper scenario) and the edge table, if there is one. The probe at [`STEADY_PROBE`] must be
/// the runs' first.
///
/// # Errors
/// [`Error::InvalidInput`] when a run is missing.
pub fn judge(runs: &[RunResult], edge: Option<&EdgeTable>) -> Result<Vec<Claim>> {
    use ControllerKind::{Ismc, StateFeedback};
    let mut claims = Vec::new();
    let reg = get(runs, PaperScenario::Regulation, Ismc)?;
    let estimation = reg.summary.estimation.ok_or_else(|| {
        Error::input(
            "scenarios",
            "the regulation run was made without estimation indices",
        )
    })?;
    let est = max_settling(&estimation);
    claims.push(Claim {
        id: ClaimId::ObserverConverges,
        text: "regulation: the observer's estimation errors of x2, x4, x6 reach zero in < 2 s (Fig. 5)".into(),
        ours: format!("settled (2 % band) by {}", fmt_time(est)),
        held: est.is_some_and(|t| t < 2.0),
    });
    let out_settle = max_settling(&reg.summary.outputs);
    claims.push(Claim {
        id: ClaimId::OutputsSettle,
        text: "regulation: the outputs x1, x3, x5 settle within 5 s (Fig. 6a)".into(),
        ours: format!(
            "slowest output settled (2 % band) by {}",
            fmt_time(out_settle)
        ),
        held: out_settle.is_some_and(|t| t <= 5.0),
    });
    let steady = |kind| -> Result<Option<[f64; 2]>> {
        let run = get(runs, PaperScenario::Constant, kind)?;
        Ok(run
            .probes
            .first()
            .copied()
            .flatten()
            .filter(|_| run.summary.outcome.completed())
            .map(|s| [s.x[X1].abs(), s.x[X5].abs()]))
    };
    let ismc_ss = steady(Ismc)?;
    let sf_ss = steady(StateFeedback)?;
    let fmt_ss = |v: Option<[f64; 2]>| {
        v.map_or("run fell".into(), |[a, b]| {
            format!("x1 = {}, x5 = {} (absolute)", fmt_small(a), fmt_small(b))
        })
    };
    claims.push(Claim {
        id: ClaimId::IsmcRejectsConstant,
        text: "constant disturbance: ISMC has zero steady-state error (Fig. 8)".into(),
        ours: format!("at t = {STEADY_PROBE} s: {}", fmt_ss(ismc_ss)),
        held: ismc_ss.is_some_and(|[a, b]| a < 1e-3 && b < 1e-3),
    });
    claims.push(Claim {
        id: ClaimId::LqrSteadyErrors,
        text: "constant disturbance: \"LQR\" keeps steady-state errors 0.02 (x1) and 0.01 (x5)"
            .into(),
        ours: format!("at t = {STEADY_PROBE} s: {}", fmt_ss(sf_ss)),
        held: sf_ss.is_some_and(|v| {
            v.iter()
                .zip(PAPER_STEADY_ERRORS)
                .all(|(o, p)| (0.5..=2.0).contains(&(o / p)))
        }),
    });
    let pi = get(runs, PaperScenario::Parameter, Ismc)?;
    let ps = get(runs, PaperScenario::Parameter, StateFeedback)?;
    let (ours, held) = five_times_faster(pi, ps);
    claims.push(Claim {
        id: ClaimId::ParameterFiveTimesFaster,
        text: "parameter variation: ISMC settles five times faster than \"LQR\", which oscillates until 30 s (Fig. 9)".into(),
        ours,
        held,
    });
    if let Some(e) = edge {
        let (ours, held) = match (e.runs.first(), e.runs.get(1)) {
            (Some(i), Some(s)) => five_times_faster(i, s),
            _ => ("the edge runs are missing".into(), false),
        };
        claims.push(Claim {
            id: ClaimId::EdgeFiveTimesFaster,
            text: "parameter variation at the \"LQR\" loop's edge: ISMC settles five times faster"
                .into(),
            ours: format!("at scale {:.3}: {ours}", e.scale),
            held,
        });
    }
    Ok(claims)
}

/// Our figure for "the ISMC settles five times faster than state feedback", and whether it
/// holds.
fn five_times_faster(ismc: &RunResult, sf: &RunResult) -> (String, bool) {
    let (oi, os) = (&ismc.summary.outcome, &sf.summary.outcome);
    let ti = max_settling(&ismc.summary.outputs).filter(|_| oi.completed());
    let ts = max_settling(&sf.summary.outputs).filter(|_| os.completed());
    if !oi.completed() || !os.completed() {
        let describe = |o: &Outcome, t: Option<f64>| {
            if o.completed() {
                format!("settled by {}", fmt_time(t))
            } else {
                o.to_string()
            }
        };
        return (
            format!("ISMC {}; \"LQR\" {}", describe(oi, ti), describe(os, ts)),
            false,
        );
    }
    match (ti, ts) {
        (Some(a), Some(b)) => (
            format!(
                "ISMC settled by {a:.2} s, \"LQR\" by {b:.2} s: ×{:.1}",
                b / a
            ),
            b / a >= 5.0,
        ),
        _ => (
            format!(
                "ISMC settled by {}, \"LQR\" by {}",
                fmt_time(ti),
                fmt_time(ts)
            ),
            false,
        ),
    }
}
