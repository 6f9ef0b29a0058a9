//! Running a sweep's points in parallel, and summarising the rows per controller.

use rayon::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::params::PARAM_COUNT;
use crate::plant::variation::PlantSchedule;
use crate::sim::closed_loop::ClosedLoop;
use crate::sim::lanes::{LANE_WIDTH, SampledRun, simulate_lanes, simulate_sampled_lanes};
use crate::sim::run::{RunSummary, SimConfig};
use crate::sim::sampled::SampledLoop;
use crate::study::scenario::Scenario;
use crate::study::scenario::overrides::number_at;
use crate::study::scenario::with_overrides;
use crate::study::sweep::rows::SweepRow;
use crate::study::sweep::spec::{MAX_RUNS, SweepSpec, grid_values};

/// Points run together and written out before the next block (rows stream to the file).
const BLOCK: usize = 4096;

/// Runs handed to one thread's lane engine at a time: a few batches of
/// [`LANE_WIDTH`], so lanes freed by early falls refill, and threads share the work evenly.
const LANE_CHUNK: usize = 4 * LANE_WIDTH;

/// The number of points of a sweep (all shards), or `None` when it overflows.
#[must_use]
pub fn checked_point_count(spec: &SweepSpec) -> Option<u128> {
    spec.axes
        .iter()
        .try_fold(1u128, |n, a| n.checked_mul(a.values.len() as u128))?
        .checked_mul(spec.monte_carlo.map_or(1, |m| m.samples) as u128)
}

/// The number of points of a sweep (all shards); saturates at `usize::MAX`.
#[must_use]
pub fn point_count(spec: &SweepSpec) -> usize {
    checked_point_count(spec).map_or(usize::MAX, |n| usize::try_from(n).unwrap_or(usize::MAX))
}

/// The scenario at the grid values `values`.
fn grid_scenario(base: &Scenario, spec: &SweepSpec, values: &[f64]) -> Result<Scenario> {
    if spec.axes.is_empty() {
        return Ok(base.clone());
    }
    with_overrides(base, &axis_overrides(spec, values))
        .map_err(|e| e.with_flag(|_| Some("set".into())))
}

/// (key, value) of each axis at the grid values `values`.
fn axis_overrides(spec: &SweepSpec, values: &[f64]) -> Vec<(String, f64)> {
    spec.axes
        .iter()
        .zip(values)
        .map(|(a, v)| (a.key.clone(), *v))
        .collect()
}

/// Runs the sweep's points of this shard for each controller, in parallel, calling
/// `progress(done, total)` as runs finish. Rows come in point order, controllers as listed.
///
/// # Errors
/// As [`run_sweep_each`].
pub fn run_sweep(
    base: &Scenario,
    spec: &SweepSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<SweepRow>> {
    let mut rows = Vec::new();
    run_sweep_each(base, spec, progress, &mut |r| {
        rows.push(r);
        Ok(())
    })?;
    Ok(rows)
}

/// The size of a sweep that is refused, as a readable product.
fn describe_size(spec: &SweepSpec, controllers: usize, runs: Option<u128>) -> String {
    let size = spec
        .axes
        .iter()
        .map(|a| a.values.len().to_string())
        .chain(spec.monte_carlo.map(|m| format!("{} samples", m.samples)))
        .collect::<Vec<_>>()
        .join(" × ");
    let runs = runs.map_or("more than 2^128".to_string(), |r| {
        format!("{:.3e}", r as f64)
    });
    format!(
        "{size} × {controllers} controller(s) is {runs} runs, more than the {MAX_RUNS} one \
         sweep may make; split it into smaller sweeps or use fewer values"
    )
}

/// [`run_sweep`], handing the rows to `sink` in point order as each block of points finishes,
/// so that memory does not grow with the sweep. Returns the number of rows.
///
/// The sweep's size is checked before anything is built: more than [`MAX_RUNS`] runs is
/// refused. The first and last grid points are built (and so validated) before anything runs;
/// each block's points are built as the block starts.
///
/// # Errors
/// [`Error::InvalidInput`] for an empty or too large sweep or a controller the scenario
/// cannot run; [`Error::ScenarioKey`] / [`Error::Scenario`] for an override that is not a valid
/// scenario; what `sink` returns.
pub fn run_sweep_each(
    base: &Scenario,
    spec: &SweepSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
    sink: &mut dyn FnMut(SweepRow) -> Result<()>,
) -> Result<usize> {
    spec.check()?;
    let samples = spec.monte_carlo.map_or(1, |m| m.samples);
    if samples == 0 || spec.axes.iter().any(|a| a.values.is_empty()) {
        return Err(Error::input("sweep", "has no points"));
    }
    let controllers = controllers_of(base, spec);
    let points = checked_point_count(spec);
    let runs = points.and_then(|p| p.checked_mul(controllers.len() as u128));
    if runs.is_none_or(|r| r > MAX_RUNS) {
        return Err(Error::input(
            "sweep",
            describe_size(spec, controllers.len(), runs),
        ));
    }
    let points = usize::try_from(points.unwrap_or(0))
        .map_err(|_| Error::input("sweep", "has more points than this machine can index"))?;
    let grid_len = points / samples;
    // The nominal value of each perturbed key (an axis value where the key is also swept).
    let key_values = key_values_of(base, spec)?;
    // Validate the ends of the grid (and every controller on them) before running anything.
    for g in [0, grid_len.saturating_sub(1)] {
        let s = grid_scenario(base, spec, &grid_values(spec, g))?;
        for &k in &controllers {
            s.check_controller(k)?;
        }
    }
    let mine = (spec.shard.index..points).step_by(spec.shard.count).count();
    let mut list = (spec.shard.index..points).step_by(spec.shard.count);
    Setup::new(base, spec, &controllers, &key_values).run(
        &mut list,
        mine * controllers.len(),
        progress,
        sink,
    )
}

/// Runs the given points of `spec` (indices into the whole sweep, each below its point count)
/// for each controller, as [`run_sweep`] runs a shard's: the rows of one point are those the
/// whole sweep has for it, bit for bit (`twip sweep merge --verify` reruns points this way).
///
/// # Errors
/// As [`run_sweep_each`]; [`Error::InvalidInput`] for a point past the sweep's end.
pub fn run_points(base: &Scenario, spec: &SweepSpec, points: &[usize]) -> Result<Vec<SweepRow>> {
    spec.check()?;
    let total_points = point_count(spec);
    if let Some(p) = points.iter().find(|&&p| p >= total_points) {
        return Err(Error::input(
            "point",
            format!("{p} is past the sweep's {total_points} points"),
        ));
    }
    let controllers = controllers_of(base, spec);
    let key_values = key_values_of(base, spec)?;
    let mut rows = Vec::new();
    Setup::new(base, spec, &controllers, &key_values).run(
        &mut points.iter().copied(),
        points.len() * controllers.len(),
        &|_, _| {},
        &mut |r| {
            rows.push(r);
            Ok(())
        },
    )?;
    Ok(rows)
}

/// The controllers a sweep runs at every point: its own list (or the scenario's), then the
/// user's laws.
fn controllers_of(base: &Scenario, spec: &SweepSpec) -> Vec<ControllerKind> {
    let mut controllers = spec
        .controllers
        .clone()
        .unwrap_or_else(|| base.controllers.clone());
    controllers.extend(spec.custom.iter().map(|c| ControllerKind::Custom(c.name)));
    controllers
}

/// The nominal value of each perturbed key, from the scenario's text.
fn key_values_of(base: &Scenario, spec: &SweepSpec) -> Result<Vec<f64>> {
    spec.perturb_keys
        .iter()
        .map(|k| number_at(&base.source, &base.origin, k))
        .collect()
}

/// What every block of a sweep's points shares.
struct Setup<'a> {
    base: &'a Scenario,
    spec: &'a SweepSpec,
    controllers: &'a [ControllerKind],
    samples: usize,
    /// The nominal value of each perturbed key.
    key_values: &'a [f64],
}

impl<'a> Setup<'a> {
    fn new(
        base: &'a Scenario,
        spec: &'a SweepSpec,
        controllers: &'a [ControllerKind],
        key_values: &'a [f64],
    ) -> Self {
        Setup {
            base,
            spec,
            controllers,
            samples: spec.monte_carlo.map_or(1, |m| m.samples),
            key_values,
        }
    }

    /// Runs `points` block by block, handing the rows to `sink` in order; `total` is the
    /// number of runs, for the progress.
    fn run(
        &self,
        points: &mut dyn Iterator<Item = usize>,
        total: usize,
        progress: &(dyn Fn(usize, usize) + Sync),
        sink: &mut dyn FnMut(SweepRow) -> Result<()>,
    ) -> Result<usize> {
        let Setup {
            base,
            spec,
            controllers,
            samples,
            key_values,
        } = *self;
        let done = std::sync::atomic::AtomicUsize::new(0);
        let mut written = 0;
        loop {
            crate::study::interrupt::check("the sweep")?;
            let block: Vec<usize> = (&mut *points).take(BLOCK).collect();
            if block.is_empty() {
                break;
            }
            // The grid points of the block, each built once (a block's points come in order, so
            // the samples of one grid point are consecutive), and each job's entry among them.
            let mut grid: Vec<(usize, Vec<f64>, Scenario)> = Vec::new();
            let mut jobs: Vec<(usize, usize, ControllerKind)> = Vec::new();
            for &p in &block {
                let g = p / samples;
                if grid.last().is_none_or(|(last, _, _)| *last != g) {
                    let values = grid_values(spec, g);
                    let s = grid_scenario(base, spec, &values)?;
                    for &k in controllers {
                        s.check_controller(k)?;
                    }
                    grid.push((g, values, s));
                }
                let gi = grid.len() - 1;
                jobs.extend(controllers.iter().map(|&k| (p, gi, k)));
            }
            // Each job's scenario is built (and a user's law run at once); the continuous and
            // the sampled loops are then run LANE_WIDTH at a time in SIMD lanes (`sim::lanes`),
            // which gives each the summary the scalar engine would, bit for bit.
            let prepared: Vec<Prepared> = jobs
                .par_iter()
                .map(|&(point, gi, kind)| {
                    let (_, values, scenario) = &grid[gi];
                    let sample = point % samples;
                    let (s, sample, key_factors) = match &spec.monte_carlo {
                        None => (None, None, Vec::new()),
                        Some(mc) => {
                            let (f, kf) = mc.draw(sample, spec.perturb_keys.len())?;
                            // The robot's own parameters (a perturbed `plant.…` key among them).
                            let mut robot = scenario.design.spec.params;
                            let mut s = if kf.is_empty() {
                                scenario.clone()
                            } else {
                                let mut overrides = axis_overrides(spec, values);
                                for ((k, nominal), fk) in
                                    spec.perturb_keys.iter().zip(key_values).zip(&kf)
                                {
                                    let at = overrides
                                        .iter()
                                        .find(|(a, _)| a == k)
                                        .map_or(*nominal, |(_, v)| *v);
                                    overrides.push((k.clone(), at * fk));
                                }
                                let mut s = with_overrides(base, &overrides)
                                    .map_err(|e| blame_perturbation(e, spec, sample, &kf))?;
                                // A perturbed robot runs the point's law: its design stays
                                // the nominal one (an actuator key enters the design's
                                // model), unless a design key is what is perturbed.
                                robot = s.design.spec.params;
                                if !spec.perturb_keys.iter().any(|k| is_design_key(k)) {
                                    s.design = scenario.design.clone();
                                }
                                s
                            };
                            let mut v = *s.plant.variation();
                            for (vi, fi) in v.factors.iter_mut().zip(f) {
                                *vi *= fi;
                            }
                            s.plant = PlantSchedule::new(robot, s.design.spec.b4_sign, v)?
                                .with_drive(*s.plant.drive())?;
                            (Some(s), Some((sample, f)), kf)
                        }
                    };
                    let s = s.as_ref().unwrap_or(scenario);
                    let stream = sample.map_or(0, |(i, _)| i as u64);
                    let row = RowOf {
                        point,
                        values: values.clone(),
                        sample,
                        key_factors,
                        controller: kind,
                    };
                    // A row reports no estimation indices, so no run tallies them.
                    let sim = s.sim.without_estimation_indices();
                    if s.runs_continuous(kind) {
                        let cl = s.closed_loop(kind)?;
                        return Ok(Prepared::Lanes(Box::new((row, cl, sim))));
                    }
                    let ControllerKind::Custom(name) = kind else {
                        let sl = s.sampled_loop_of(kind)?;
                        return Ok(Prepared::SampledLanes(Box::new((row, sl, sim, stream))));
                    };
                    let s = Scenario { sim, ..s.clone() };
                    let law = spec.custom.iter().find(|c| c.name == name).ok_or_else(|| {
                        Error::input("controller", format!("no custom law `{name}`"))
                    })?;
                    let summary = s.run_controller(&mut *(law.make)(), &mut (), stream)?;
                    let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    progress(n, total);
                    Ok(Prepared::Done(Box::new(row.with(summary))))
                })
                .collect::<Result<_>>()?;
            let continuous: Vec<(&ClosedLoop, &SimConfig)> = prepared
                .iter()
                .filter_map(|p| match p {
                    Prepared::Lanes(b) => Some((&b.1, &b.2)),
                    _ => None,
                })
                .collect();
            let sampled: Vec<SampledRun<'_>> = prepared
                .iter()
                .filter_map(|p| match p {
                    Prepared::SampledLanes(b) => Some((&b.1, &b.2, b.3)),
                    _ => None,
                })
                .collect();
            let report = |n: usize| {
                let before = done.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
                progress(before + n, total);
            };
            // A stop request is seen before each chunk of lanes, a fraction of a second apart.
            let summaries: Vec<RunSummary> = continuous
                .par_chunks(LANE_CHUNK)
                .map(|chunk| {
                    crate::study::interrupt::check("the sweep")?;
                    let out = simulate_lanes(chunk);
                    report(out.len());
                    Ok(out)
                })
                .collect::<Result<Vec<_>>>()?
                .into_iter()
                .flatten()
                .collect();
            let sampled_summaries: Vec<RunSummary> = sampled
                .par_chunks(LANE_CHUNK)
                .map(|chunk| {
                    crate::study::interrupt::check("the sweep")?;
                    let out = simulate_sampled_lanes(chunk)?;
                    report(out.len());
                    Ok(out)
                })
                .collect::<Result<Vec<_>>>()?
                .into_iter()
                .flatten()
                .collect();
            let (mut summaries, mut sampled_summaries) =
                (summaries.into_iter(), sampled_summaries.into_iter());
            let rows: Vec<SweepRow> = prepared
                .into_iter()
                .map(|p| match p {
                    Prepared::Done(row) => *row,
                    Prepared::Lanes(b) => b.0.with(summaries.next().expect("one summary a run")),
                    Prepared::SampledLanes(b) => {
                        b.0.with(sampled_summaries.next().expect("one summary a run"))
                    }
                })
                .collect();
            for r in rows {
                sink(r)?;
                written += 1;
            }
        }
        Ok(written)
    }
}

/// The error of a perturbed scenario, blamed on `--perturb` (with the sample and the factor
/// that produced the refused value) or on `--set`.
fn blame_perturbation(e: Error, spec: &SweepSpec, sample: usize, factors: &[f64]) -> Error {
    match e {
        Error::Override {
            key,
            value,
            why,
            path,
            ..
        } => match spec.perturb_keys.iter().position(|k| *k == key) {
            Some(i) => Error::Override {
                flag: "perturb".into(),
                why: format!(
                    "the perturbation produced this value (sample {sample}, factor {}), and \
                     the scenario refuses it: {why}; `{key}` can be perturbed only by a \
                     spread whose every value is valid",
                    factors[i]
                ),
                key,
                value,
                path,
            },
            None => Error::Override {
                flag: "set".into(),
                key,
                value,
                why,
                path,
            },
        },
        other => other,
    }
}

/// A sweep job once its scenario is built: its row (a user's law, run at once), or its
/// continuous or sampled loop and run, to be stepped in lanes, with the row they make.
enum Prepared {
    Done(Box<SweepRow>),
    Lanes(Box<(RowOf, ClosedLoop, SimConfig)>),
    SampledLanes(Box<(RowOf, SampledLoop, SimConfig, u64)>),
}

/// A row but for its run's summary.
struct RowOf {
    point: usize,
    values: Vec<f64>,
    sample: Option<(usize, [f64; PARAM_COUNT])>,
    key_factors: Vec<f64>,
    controller: ControllerKind,
}

impl RowOf {
    /// The row with its summary.
    fn with(self, summary: RunSummary) -> SweepRow {
        SweepRow {
            point: self.point,
            values: self.values,
            sample: self.sample,
            key_factors: self.key_factors,
            controller: self.controller,
            summary,
        }
    }
}

/// Whether a perturbed key path is the design's (`design.…`, `lqr.…`): perturbing it changes
/// the law; any other key changes the robot and leaves the law as designed.
fn is_design_key(path: &str) -> bool {
    path.starts_with("design.") || path.starts_with("lqr.")
}
