//! Sweeps: many runs of one scenario over a grid of values and/or Monte-Carlo samples of the
//! plant parameters, in parallel on all cores, and the bisection for the value at which a
//! controller stops holding.
//!
//! A point overrides scenario keys by their dotted path (`variation.scale`, `design.delta`,
//! `plant.m_b`, …) in the scenario's TOML, so every value passes the same validation as a file.
//! A Monte-Carlo sample multiplies each chosen plant parameter (of the simulated plant only:
//! the design stays nominal) by 1 + spread·U(−1, 1) or 1 + spread·N(0, 1), with a generator
//! seeded from (seed, sample index): any sample can be rerun alone. A run *holds* when it
//! completes and every output settles (2 % band) within the horizon.

use std::path::Path;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal, Uniform};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::ismc::ControllerKind;
use crate::params::PARAM_NAMES;
use crate::scenario::{Scenario, ScenarioFile};
use crate::simulate::{Outcome, RunSummary};
use crate::variation::PlantSchedule;

/// One swept key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted key path, e.g. `variation.scale`.
    pub key: String,
    /// The values, in order.
    pub values: Vec<f64>,
}

impl Axis {
    /// Parses `KEY=START:STOP:N` (N values from START to STOP, both included) or
    /// `KEY=V1,V2,…`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the malformed part.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| Error::input(format!("--set {spec}"), why.to_string());
        let (key, rest) = spec
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=START:STOP:N or KEY=V1,V2,…"))?;
        let key = key.trim().to_string();
        if key.is_empty() {
            return Err(bad("the key is empty"));
        }
        let num = |s: &str| -> Result<f64> {
            let v: f64 = s
                .trim()
                .parse()
                .map_err(|_| bad(&format!("`{s}` is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad(&format!("`{s}` is not finite")))
            }
        };
        let values = if rest.contains(':') {
            let parts: Vec<&str> = rest.split(':').collect();
            let [a, b, n] = parts[..] else {
                return Err(bad("a range is START:STOP:N"));
            };
            let (a, b) = (num(a)?, num(b)?);
            let n: usize = n
                .trim()
                .parse()
                .map_err(|_| bad("N must be a whole number"))?;
            match n {
                0 => return Err(bad("N must be at least 1")),
                1 => vec![a],
                _ => (0..n)
                    .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                    .collect(),
            }
        } else {
            rest.split(',').map(num).collect::<Result<Vec<_>>>()?
        };
        Ok(Axis { key, values })
    }
}

/// The distribution of a Monte-Carlo factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spread {
    /// factor = 1 + w·U(−1, 1), 0 < w < 1.
    Uniform(f64),
    /// factor = 1 + σ·N(0, 1), 0 < σ ≤ 0.3, redrawn while the factor is below 0.05.
    Normal(f64),
}

impl Spread {
    /// Parses `uniform:W` or `normal:SIGMA`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for another form or a width out of range.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| Error::input(format!("--spread {spec}"), why.to_string());
        let (kind, w) = spec
            .split_once(':')
            .ok_or_else(|| bad("expected uniform:W or normal:SIGMA"))?;
        let w: f64 = w
            .trim()
            .parse()
            .map_err(|_| bad("the width is not a number"))?;
        match kind.trim() {
            "uniform" if w > 0.0 && w < 1.0 => Ok(Spread::Uniform(w)),
            "normal" if w > 0.0 && w <= 0.3 => Ok(Spread::Normal(w)),
            "uniform" => Err(bad("W must lie in (0, 1)")),
            "normal" => Err(bad("SIGMA must lie in (0, 0.3]")),
            _ => Err(bad("the distribution is uniform or normal")),
        }
    }
}

/// Monte-Carlo sampling of the plant parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarlo {
    /// The number of samples.
    pub samples: usize,
    /// The factor distribution.
    pub spread: Spread,
    /// The base seed.
    pub seed: u64,
    /// Which parameters are perturbed (order of [`PARAM_NAMES`]); default all but g.
    pub parameters: [bool; 11],
}

/// A mix of the seed and the sample index (SplitMix64), so each sample has its own stream.
fn sample_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl MonteCarlo {
    /// The factors of sample `index` (1 for parameters not perturbed).
    ///
    /// # Errors
    /// [`Error::Numerical`] if the distribution cannot be built (not for parsed spreads).
    pub fn factors(&self, index: usize) -> Result<[f64; 11]> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sample_seed(self.seed, index));
        let mut f = [1.0; 11];
        match self.spread {
            Spread::Uniform(w) => {
                let d = Uniform::new_inclusive(-1.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("uniform distribution: {e}")))?;
                for (fi, &on) in f.iter_mut().zip(&self.parameters) {
                    if on {
                        *fi = 1.0 + w * d.sample(&mut rng);
                    }
                }
            }
            Spread::Normal(s) => {
                let d = Normal::new(0.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("normal distribution: {e}")))?;
                for (fi, &on) in f.iter_mut().zip(&self.parameters) {
                    if on {
                        *fi = loop {
                            let v = 1.0 + s * d.sample(&mut rng);
                            if v >= 0.05 {
                                break v;
                            }
                        };
                    }
                }
            }
        }
        Ok(f)
    }
}

/// Which points of the sweep this process runs: every `count`-th from `index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K of K/N, 0 ≤ K < N.
    pub index: usize,
    /// N of K/N.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    #[must_use]
    pub fn all() -> Self {
        Shard { index: 0, count: 1 }
    }

    /// Parses `K/N`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless 0 ≤ K < N.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = || Error::input(format!("--shard {spec}"), "expected K/N with 0 <= K < N");
        let (k, n) = spec.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// Rebuilds a scenario with keys overridden by dotted path.
///
/// # Errors
/// [`Error::Scenario`] naming the key when it does not exist, is not a number, or makes the
/// scenario invalid.
pub fn with_overrides(base: &Scenario, overrides: &[(String, f64)]) -> Result<Scenario> {
    let wrap = |message: String| Error::Scenario {
        path: base.origin.clone(),
        message,
    };
    if base.source.trim().is_empty() {
        return Err(wrap(
            "the scenario has no TOML source to override (build it with Scenario::from_toml or load)"
                .into(),
        ));
    }
    let mut table: toml::Table = base
        .source
        .parse()
        .map_err(|e: toml::de::Error| wrap(e.message().to_string()))?;
    for (key, value) in overrides {
        let parts: Vec<&str> = key.split('.').collect();
        let (last, tables) = parts
            .split_last()
            .ok_or_else(|| wrap(format!("empty key `{key}`")))?;
        let mut node = &mut table;
        for part in tables {
            let entry = node
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            node = entry
                .as_table_mut()
                .ok_or_else(|| wrap(format!("{key}: `{part}` is not a table")))?;
        }
        if let Some(old) = node.get(*last)
            && !(old.is_float() || old.is_integer())
        {
            return Err(wrap(format!("{key} is not a number in the scenario")));
        }
        node.insert(last.to_string(), toml::Value::Float(*value));
    }
    let file: ScenarioFile = table.try_into().map_err(|e: toml::de::Error| {
        wrap(format!("with {}: {}", describe(overrides), e.message()))
    })?;
    let mut s = Scenario::from_file(&file, &base.origin).map_err(|e| match e {
        Error::Scenario { path, message } => Error::Scenario {
            path,
            message: format!("with {}: {message}", describe(overrides)),
        },
        other => other,
    })?;
    s.source = base.source.clone();
    Ok(s)
}

fn describe(overrides: &[(String, f64)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The grid axes (their Cartesian product); empty for one grid point.
    pub axes: Vec<Axis>,
    /// Monte-Carlo samples at each grid point.
    pub monte_carlo: Option<MonteCarlo>,
    /// The part of the sweep to run.
    pub shard: Shard,
    /// The controllers to run; `None` for the scenario's own list.
    pub controllers: Option<Vec<ControllerKind>>,
}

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

/// The header of the sweep CSV for a spec.
#[must_use]
pub fn csv_header(spec: &SweepSpec) -> Vec<String> {
    let mut h = vec!["point".to_string()];
    h.extend(spec.axes.iter().map(|a| a.key.clone()));
    if let Some(mc) = &spec.monte_carlo {
        h.push("sample".into());
        h.extend(
            PARAM_NAMES
                .iter()
                .zip(mc.parameters)
                .filter(|(_, on)| *on)
                .map(|(n, _)| format!("factor_{n}")),
        );
    }
    for c in [
        "controller",
        "outcome",
        "holds",
        "t_end",
        "itse_x1",
        "itse_x3",
        "itse_x5",
        "itae_x1",
        "itae_x3",
        "itae_x5",
        "settling_time",
        "peak_torque",
        "effort",
        "chattering",
    ] {
        h.push(c.to_string());
    }
    h
}

/// One CSV record for a row (numbers in shortest round-trip form).
#[must_use]
pub fn csv_record(spec: &SweepSpec, row: &SweepRow) -> Vec<String> {
    let mut r = vec![row.point.to_string()];
    r.extend(row.values.iter().map(|v| v.to_string()));
    if let (Some(mc), Some((sample, f))) = (&spec.monte_carlo, &row.sample) {
        r.push(sample.to_string());
        r.extend(
            f.iter()
                .zip(mc.parameters)
                .filter(|(_, on)| *on)
                .map(|(v, _)| v.to_string()),
        );
    }
    let s = &row.summary;
    let settle = s
        .outputs
        .iter()
        .map(|e| e.settling_time)
        .try_fold(0.0f64, |m, t| t.map(|t| m.max(t)));
    r.push(row.controller.name().into());
    r.push(s.outcome.to_string());
    r.push(row.holds().to_string());
    r.push(s.t_last.to_string());
    r.extend(s.outputs.iter().map(|e| e.itse.to_string()));
    r.extend(s.outputs.iter().map(|e| e.itae.to_string()));
    r.push(settle.map_or(String::new(), |t| t.to_string()));
    r.push(s.control.peak_torque.to_string());
    r.push(s.control.effort.to_string());
    r.push(s.control.chattering.to_string());
    r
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
                    Outcome::Fell { t, .. } | Outcome::NonFinite { t } => Some((r.point, t)),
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

/// The result of a bisection for the edge of holding.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// The controller.
    pub controller: ControllerKind,
    /// The key bisected.
    pub key: String,
    /// What was found.
    pub finding: LimitFinding,
    /// Runs spent.
    pub evaluations: usize,
}

/// Where a controller stops holding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitFinding {
    /// Holds at `holds`, fails at `fails`, |fails − holds| ≤ the tolerance.
    Edge {
        /// The last value found to hold.
        holds: f64,
        /// The first value found to fail.
        fails: f64,
    },
    /// Holds over the whole range.
    HoldsThroughout,
    /// Fails already at the start of the range.
    FailsAtStart,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.controller.name();
        match self.finding {
            LimitFinding::Edge { holds, fails } => write!(
                f,
                "{name} holds to {} = {holds:.4} and fails from {fails:.4}",
                self.key
            ),
            LimitFinding::HoldsThroughout => {
                write!(f, "{name} holds over the whole range of {}", self.key)
            }
            LimitFinding::FailsAtStart => write!(
                f,
                "{name} fails already at the start of the range of {}",
                self.key
            ),
        }
    }
}

/// Bisects `key` over [from, to] for the value at which `kind` stops holding (completed with
/// every output settled), to `tolerance`. Each round evaluates as many interior points as the
/// machine has cores, so the bracket shrinks by (cores + 1) per round.
///
/// # Errors
/// As [`with_overrides`] and [`Scenario::run`]; [`Error::InvalidInput`] for a non-positive
/// tolerance.
pub fn find_limit(
    base: &Scenario,
    kind: ControllerKind,
    key: &str,
    from: f64,
    to: f64,
    tolerance: f64,
) -> Result<Limit> {
    find_limit_with(base, kind, key, (from, to), tolerance, 0)
}

/// [`find_limit`] with `probes` interior points per round (0: one per core). One probe a round
/// is plain bisection, the fewest runs in all; more probes take fewer rounds, the shortest wall
/// time on an otherwise idle machine.
///
/// # Errors
/// As [`find_limit`].
pub fn find_limit_with(
    base: &Scenario,
    kind: ControllerKind,
    key: &str,
    (from, to): (f64, f64),
    tolerance: f64,
    probes: usize,
) -> Result<Limit> {
    if !(tolerance.is_finite() && tolerance > 0.0 && from.is_finite() && to.is_finite()) {
        return Err(Error::input(
            "--find-limit",
            "needs a finite range and a positive tolerance",
        ));
    }
    let eval = |v: f64| -> Result<bool> {
        let s = with_overrides(base, &[(key.to_string(), v)])?;
        Ok(holds(&s.run(kind, &mut ())?))
    };
    let ends: Vec<bool> = [from, to]
        .par_iter()
        .map(|&v| eval(v))
        .collect::<Result<_>>()?;
    let mut evaluations = 2;
    let finding = match (ends[0], ends[1]) {
        (false, _) => LimitFinding::FailsAtStart,
        (true, true) => LimitFinding::HoldsThroughout,
        (true, false) => {
            let (mut good, mut bad) = (from, to);
            let k = if probes == 0 {
                rayon::current_num_threads().max(1)
            } else {
                probes
            };
            while (bad - good).abs() > tolerance {
                let probes: Vec<f64> = (1..=k)
                    .map(|i| good + (bad - good) * i as f64 / (k + 1) as f64)
                    .collect();
                let results: Vec<bool> =
                    probes.par_iter().map(|&v| eval(v)).collect::<Result<_>>()?;
                evaluations += probes.len();
                // Holding is taken to be monotone in the key: the bracket moves to the first
                // failing probe and the probe before it.
                let mut new_good = good;
                let mut new_bad = bad;
                for (v, r) in probes.iter().zip(results) {
                    if r {
                        new_good = *v;
                    } else {
                        new_bad = *v;
                        break;
                    }
                }
                good = new_good;
                bad = new_bad;
            }
            LimitFinding::Edge {
                holds: good,
                fails: bad,
            }
        }
    };
    Ok(Limit {
        controller: kind,
        key: key.to_string(),
        finding,
        evaluations,
    })
}

/// Writes rows of a sweep to `path` as CSV (atomically).
///
/// # Errors
/// [`Error::Io`] / [`Error::Csv`].
pub fn write_csv(path: &Path, spec: &SweepSpec, rows: &[SweepRow]) -> Result<()> {
    crate::output::write_records(
        path,
        &csv_header(spec),
        rows.iter().map(|r| csv_record(spec, r)),
    )
}

/// Writes the per-controller summaries to `path` as CSV: `controller, runs, held, share_held,
/// fell, worst_point, worst_itae_sum, earliest_fall_point, earliest_fall_t`.
///
/// # Errors
/// [`Error::Io`] / [`Error::Csv`].
pub fn write_summary_csv(path: &Path, summaries: &[SweepSummary]) -> Result<()> {
    let header: Vec<String> = [
        "controller",
        "runs",
        "held",
        "share_held",
        "fell",
        "worst_point",
        "worst_itae_sum",
        "earliest_fall_point",
        "earliest_fall_t",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let opt = |v: Option<String>| v.unwrap_or_default();
    let records = summaries.iter().map(|s| {
        vec![
            s.controller.name().to_string(),
            s.runs.to_string(),
            s.held.to_string(),
            (s.held as f64 / s.runs.max(1) as f64).to_string(),
            s.fell.to_string(),
            opt(s.worst.map(|(p, _)| p.to_string())),
            opt(s.worst.map(|(_, v)| v.to_string())),
            opt(s.earliest_fall.map(|(p, _)| p.to_string())),
            opt(s.earliest_fall.map(|(_, t)| t.to_string())),
        ]
    });
    crate::output::write_records(path, &header, records)
}
