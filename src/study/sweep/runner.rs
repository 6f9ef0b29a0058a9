//! Running a sweep's points in parallel, and summarising the rows per controller.

use rayon::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::variation::PlantSchedule;
use crate::sim::outcome::Outcome;
use crate::sim::run::RunSummary;
use crate::study::scenario::Scenario;
use crate::study::scenario::with_overrides;
use crate::study::sweep::spec::SweepSpec;

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// The point's index in the whole sweep (shards keep it).
    pub point: usize,
    /// The values of the axes at this point.
    pub values: Vec<f64>,
    /// The Monte-Carlo sample index and its factors, if sampling.
    pub sample: Option<(usize, [f64; 11])>,
    /// The controller.
    pub controller: ControllerKind,
    /// The run's result.
    pub summary: RunSummary,
}

impl SweepRow {
    /// Completed, and every output settled within the horizon.
    #[must_use]
    pub fn holds(&self) -> bool {
        holds(&self.summary)
    }
}

/// Completed, and every output settled (2 % band) within the horizon.
#[must_use]
pub fn holds(run: &RunSummary) -> bool {
    run.outcome.completed() && run.outputs.iter().all(|e| e.settling_time.is_some())
}

/// The number of points of a sweep (all shards).
#[must_use]
pub fn point_count(spec: &SweepSpec) -> usize {
    let grid: usize = spec.axes.iter().map(|a| a.values.len()).product();
    grid * spec.monte_carlo.map_or(1, |m| m.samples)
}

/// Runs the sweep's points of this shard for each controller, in parallel, calling
/// `progress(done, total)` as runs finish. Rows come in point order, controllers as listed.
///
/// Every grid point is built (and so validated) before anything runs.
///
/// # Errors
/// [`Error::Scenario`] for an override that is not a valid scenario; [`Error::InvalidInput`]
/// for an empty sweep or a controller the scenario cannot run.
pub fn run_sweep(
    base: &Scenario,
    spec: &SweepSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<SweepRow>> {
    let samples = spec.monte_carlo.map_or(1, |m| m.samples);
    if samples == 0 || spec.axes.iter().any(|a| a.values.is_empty()) {
        return Err(Error::input("sweep", "has no points"));
    }
    let controllers = spec
        .controllers
        .clone()
        .unwrap_or_else(|| base.controllers.clone());
    // The grid, built and validated up front.
    let mut grid: Vec<(Vec<f64>, Scenario)> = vec![(Vec::new(), base.clone())];
    if !spec.axes.is_empty() {
        grid.clear();
        let sizes: Vec<usize> = spec.axes.iter().map(|a| a.values.len()).collect();
        let total: usize = sizes.iter().product();
        for g in 0..total {
            let mut rem = g;
            let mut values = vec![0.0; sizes.len()];
            for (i, axis) in spec.axes.iter().enumerate().rev() {
                values[i] = axis.values[rem % sizes[i]];
                rem /= sizes[i];
            }
            let overrides: Vec<(String, f64)> = spec
                .axes
                .iter()
                .zip(&values)
                .map(|(a, v)| (a.key.clone(), *v))
                .collect();
            grid.push((values, with_overrides(base, &overrides)?));
        }
    }
    for (_, s) in &grid {
        for &k in &controllers {
            s.closed_loop(k)?;
        }
    }
    let jobs: Vec<(usize, usize, usize, ControllerKind)> = (0..grid.len() * samples)
        .filter(|p| p % spec.shard.count == spec.shard.index)
        .flat_map(|p| {
            controllers
                .iter()
                .map(move |&k| (p, p / samples, p % samples, k))
        })
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    jobs.par_iter()
        .map(|&(point, g, sample, kind)| {
            let (values, scenario) = &grid[g];
            let (summary, sample) = match &spec.monte_carlo {
                None => (scenario.run(kind, &mut ())?, None),
                Some(mc) => {
                    let f = mc.factors(sample)?;
                    let mut s = scenario.clone();
                    let mut v = *s.plant.variation();
                    for (vi, fi) in v.factors.iter_mut().zip(f) {
                        *vi *= fi;
                    }
                    s.plant = PlantSchedule::new(s.design.spec.params, s.design.spec.b4_sign, v)?;
                    (s.run(kind, &mut ())?, Some((sample, f)))
                }
            };
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, jobs.len());
            Ok(SweepRow {
                point,
                values: values.clone(),
                sample,
                controller: kind,
                summary,
            })
        })
        .collect()
}

/// The summary of one controller over a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    /// The controller.
    pub controller: ControllerKind,
    /// Runs.
    pub runs: usize,
    /// Runs that hold.
    pub held: usize,
    /// Runs that fell or diverged.
    pub fell: usize,
    /// The point with the largest ITAE summed over the outputs among completed runs, and that
    /// sum.
    pub worst: Option<(usize, f64)>,
    /// The point that fell earliest, and when.
    pub earliest_fall: Option<(usize, f64)>,
}

/// Summaries per controller, in the order the controllers first appear.
#[must_use]
pub fn summarize(rows: &[SweepRow]) -> Vec<SweepSummary> {
    let mut kinds: Vec<ControllerKind> = Vec::new();
    for r in rows {
        if !kinds.contains(&r.controller) {
            kinds.push(r.controller);
        }
    }
    kinds
        .into_iter()
        .map(|kind| {
            let mine: Vec<&SweepRow> = rows.iter().filter(|r| r.controller == kind).collect();
            let worst = mine
                .iter()
                .filter(|r| r.summary.outcome.completed())
                .map(|r| {
                    (
                        r.point,
                        r.summary.outputs.iter().map(|e| e.itae).sum::<f64>(),
                    )
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let earliest_fall = mine
                .iter()
                .filter_map(|r| match r.summary.outcome {
                    Outcome::Fell { t, .. } | Outcome::NonFinite { t, .. } => Some((r.point, t)),
                    Outcome::Completed => None,
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            SweepSummary {
                controller: kind,
                runs: mine.len(),
                held: mine.iter().filter(|r| r.holds()).count(),
                fell: mine
                    .iter()
                    .filter(|r| !r.summary.outcome.completed())
                    .count(),
                worst,
                earliest_fall,
            }
        })
        .collect()
}
