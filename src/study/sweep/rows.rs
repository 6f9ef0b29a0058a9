//! A sweep's rows: one run each ([`SweepRow`]), and what holding means ([`Criterion`],
//! [`holds`]).

use crate::control::ismc::ControllerKind;
use crate::plant::params::PARAM_COUNT;

use crate::sim::run::RunSummary;

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// The point's index in the whole sweep (shards keep it).
    pub point: usize,
    /// The values of the axes at this point.
    pub values: Vec<f64>,
    /// The Monte-Carlo sample index and its factors, if sampling.
    pub sample: Option<(usize, [f64; PARAM_COUNT])>,
    /// The factors of the perturbed keys (`SweepSpec::perturb_keys`), in order.
    pub key_factors: Vec<f64>,
    /// The controller.
    pub controller: ControllerKind,
    /// The run's result, made without estimation indices (`estimation` is `None`: a row does
    /// not report them; [`crate::sim::SimConfig::without_estimation_indices`]).
    pub summary: RunSummary,
}

impl SweepRow {
    /// Completed, and every output settled within the horizon.
    #[must_use]
    pub fn holds(&self) -> bool {
        holds(&self.summary)
    }
}

/// What "holds" means for a limit search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Criterion {
    /// The run completes and every output settles (2 % band) within the horizon
    /// ([`holds`]). The default.
    #[default]
    Settles,
    /// The run completes: the pendulum stays upright and the state finite, settled or not
    /// (a loop that chatters at the edge of a long sample period still counts).
    Upright,
}

crate::names::closed_set!(Criterion, "criterion");

impl Criterion {
    /// Every criterion.
    pub const ALL: [Criterion; 2] = [Criterion::Settles, Criterion::Upright];

    /// Whether `run` holds by this criterion.
    #[must_use]
    pub fn holds(self, run: &RunSummary) -> bool {
        match self {
            Criterion::Settles => holds(run),
            Criterion::Upright => run.outcome.completed(),
        }
    }

    /// `settles` / `upright`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Settles => "settles",
            Criterion::Upright => "upright",
        }
    }
}

/// Completed, and every output settled (2 % band) within the horizon.
#[must_use]
pub fn holds(run: &RunSummary) -> bool {
    run.outcome.completed() && run.outputs.iter().all(|e| e.settling_time.is_some())
}
