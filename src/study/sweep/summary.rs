//! A sweep's summary per controller: held, fell and diverged counts, the Clopper–Pearson
//! interval, the worst point and the earliest fall, accumulated row by row (from runs, or
//! from the rows of `sweep.csv` when shards are merged).

use crate::control::ismc::ControllerKind;
use crate::error::Result;
use crate::sim::outcome::Outcome;
use crate::study::sweep::confidence::clopper_pearson;
use crate::study::sweep::rows::SweepRow;

/// What the summary needs of one row: enough to recompute it from `sweep.csv` alone (which
/// is how shards are merged).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowFacts {
    /// The point's index in the whole sweep.
    pub point: usize,
    /// The controller.
    pub controller: ControllerKind,
    /// Completed with every output settled.
    pub holds: bool,
    /// Completed (not fallen, not diverged).
    pub completed: bool,
    /// Diverged: the state became non-finite (neither completed nor fallen).
    pub diverged: bool,
    /// ITAE summed over the outputs, in the order x1, x3, x5.
    pub itae_sum: f64,
    /// When the run fell or diverged \[s\].
    pub fall_t: Option<f64>,
}

impl RowFacts {
    /// The facts of a row.
    #[must_use]
    pub fn of(r: &SweepRow) -> Self {
        RowFacts {
            point: r.point,
            controller: r.controller,
            holds: r.holds(),
            completed: r.summary.outcome.completed(),
            diverged: matches!(r.summary.outcome, Outcome::NonFinite { .. }),
            itae_sum: r.summary.outputs.iter().map(|e| e.itae).sum(),
            fall_t: match r.summary.outcome {
                Outcome::Completed => None,
                Outcome::Fell { t, .. } | Outcome::NonFinite { t, .. } => Some(t),
            },
        }
    }
}

/// The default confidence of the intervals in a summary.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// The summary of one controller over a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    /// The controller.
    pub controller: ControllerKind,
    /// Runs.
    pub runs: usize,
    /// Runs that hold.
    pub held: usize,
    /// held / runs.
    pub share_held: f64,
    /// The two-sided Clopper–Pearson interval of the probability of holding.
    pub interval: (f64, f64),
    /// Its confidence (0.95 by default).
    pub confidence: f64,
    /// Runs that fell.
    pub fell: usize,
    /// Runs that diverged (a non-finite state): neither held nor fell.
    pub diverged: usize,
    /// The point with the largest ITAE summed over the outputs among completed runs, and that
    /// sum.
    pub worst: Option<(usize, f64)>,
    /// The point that fell (or diverged) earliest, and when.
    pub earliest_fall: Option<(usize, f64)>,
}

/// Running counts of one controller.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Counts {
    controller: ControllerKind,
    runs: usize,
    held: usize,
    fell: usize,
    diverged: usize,
    worst: Option<(usize, f64)>,
    earliest_fall: Option<(usize, f64)>,
}

/// The per-controller summaries of a sweep, accumulated row by row (so a streamed sweep needs
/// no rows in memory). Gives the same result as [`summarize`] on the rows in the same order.
#[derive(Debug, Clone, Default)]
pub struct SummaryAcc {
    counts: Vec<Counts>,
}

impl SummaryAcc {
    /// Takes one row.
    pub fn push(&mut self, r: &SweepRow) {
        self.push_facts(&RowFacts::of(r));
    }

    /// Takes one row's facts.
    pub fn push_facts(&mut self, r: &RowFacts) {
        let i = match self
            .counts
            .iter()
            .position(|s| s.controller == r.controller)
        {
            Some(i) => i,
            None => {
                self.counts.push(Counts {
                    controller: r.controller,
                    runs: 0,
                    held: 0,
                    fell: 0,
                    diverged: 0,
                    worst: None,
                    earliest_fall: None,
                });
                self.counts.len() - 1
            }
        };
        let s = &mut self.counts[i];
        s.runs += 1;
        if r.holds {
            s.held += 1;
        }
        if r.completed {
            // The last of equal maxima, as `Iterator::max_by` keeps.
            if s.worst
                .is_none_or(|(_, w)| r.itae_sum.total_cmp(&w).is_ge())
            {
                s.worst = Some((r.point, r.itae_sum));
            }
        } else {
            if r.diverged {
                s.diverged += 1;
            } else {
                s.fell += 1;
            }
            let t = r.fall_t.unwrap_or(f64::INFINITY);
            // The first of equal minima, as `Iterator::min_by` keeps.
            if s.earliest_fall.is_none_or(|(_, e)| t.total_cmp(&e).is_lt()) {
                s.earliest_fall = Some((r.point, t));
            }
        }
    }

    /// The summaries at confidence `confidence`, in the order the controllers first appeared.
    ///
    /// # Errors
    /// As [`clopper_pearson`] (a confidence outside (0, 1)).
    pub fn finish(self, confidence: f64) -> Result<Vec<SweepSummary>> {
        self.counts
            .into_iter()
            .map(|c| {
                Ok(SweepSummary {
                    controller: c.controller,
                    runs: c.runs,
                    held: c.held,
                    share_held: c.held as f64 / c.runs.max(1) as f64,
                    interval: clopper_pearson(c.held, c.runs, confidence)?,
                    confidence,
                    fell: c.fell,
                    diverged: c.diverged,
                    worst: c.worst,
                    earliest_fall: c.earliest_fall,
                })
            })
            .collect()
    }
}

/// Summaries per controller at [`DEFAULT_CONFIDENCE`], in the order the controllers first
/// appear.
#[must_use]
pub fn summarize(rows: &[SweepRow]) -> Vec<SweepSummary> {
    let mut acc = SummaryAcc::default();
    for r in rows {
        acc.push(r);
    }
    acc.finish(DEFAULT_CONFIDENCE).unwrap_or_default()
}
