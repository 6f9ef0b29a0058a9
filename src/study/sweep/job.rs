//! A whole `twip sweep` request: a limit search, or a set of runs written with their summary
//! and a manifest. The CLI turns its flags into a [`SweepJob`] and calls [`run_job`]; a
//! library user can do the same. Shards written this way are put back together by
//! [`crate::study::sweep::merge()`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::io::csv::RecordWriter;
pub use crate::io::digest::{sha256_file, sha256_hex};
use crate::study::scenario::Scenario;
use crate::study::sweep::confidence::{check_confidence, chernoff_samples};
use crate::study::sweep::draw::Spread;
use crate::study::sweep::limit::{Limit, LimitSpec, find_limit};
use crate::study::sweep::rows::Criterion;
use crate::study::sweep::runner::{point_count, run_sweep_each};
use crate::study::sweep::spec::SweepSpec;
use crate::study::sweep::summary::{SummaryAcc, SweepSummary};
use crate::study::sweep::table::{csv_header, csv_record, write_summary_csv};

/// What `twip sweep` is asked to do.
#[derive(Debug, Clone)]
pub enum SweepJob {
    /// Bisect `key` over `range` for each controller's edge of holding.
    Limit {
        /// The key path.
        key: String,
        /// (from, to): from is expected to hold, to to fail.
        range: (f64, f64),
        /// The bisection's tolerance on the key.
        tolerance: f64,
        /// The controllers; `None` for the scenario's own.
        controllers: Option<Vec<ControllerKind>>,
        /// What "holds" means.
        criterion: Criterion,
    },
    /// Run the points of a grid and/or Monte-Carlo sweep and write `sweep.csv`,
    /// `sweep_summary.csv` and the manifest `sweep.json` (or their `_shardKofN` versions).
    Runs {
        /// What to run.
        spec: SweepSpec,
        /// The confidence of the summary's intervals.
        confidence: f64,
        /// (ε, δ) when the sample count was chosen by the Chernoff–Hoeffding bound.
        certify: Option<(f64, f64)>,
    },
}

impl SweepJob {
    /// A Monte-Carlo job whose sample count is the Chernoff–Hoeffding bound's for (ε, δ):
    /// `spec`'s Monte-Carlo sample count is replaced by it.
    ///
    /// # Errors
    /// As [`chernoff_samples`]; [`Error::InvalidInput`] (`--certify`) for a spec without
    /// Monte-Carlo sampling or with grid axes (the statement is about one distribution).
    pub fn certified(
        mut spec: SweepSpec,
        epsilon: f64,
        delta: f64,
        confidence: f64,
    ) -> Result<Self> {
        let n = chernoff_samples(epsilon, delta)?;
        let Some(mc) = &mut spec.monte_carlo else {
            return Err(Error::input(
                "certify",
                "needs Monte-Carlo sampling (`spread`, `seed`)",
            ));
        };
        if !spec.axes.is_empty() {
            return Err(Error::input(
                "certify",
                "speaks of one distribution of samples: use it without a grid (`set`)",
            ));
        }
        mc.samples = n;
        Ok(SweepJob::Runs {
            spec,
            confidence,
            certify: Some((epsilon, delta)),
        })
    }
}

/// What a job found, and the files it wrote.
#[derive(Debug, Clone, Default)]
pub struct SweepReport {
    /// The limits found (a limit job).
    pub limits: Vec<Limit>,
    /// The number of points of the whole sweep (all shards; a runs job).
    pub points: usize,
    /// The runs made by this process.
    pub runs: usize,
    /// The number of controllers.
    pub controllers: usize,
    /// The per-controller summaries (a runs job).
    pub summaries: Vec<SweepSummary>,
    /// The Monte-Carlo sample count, if sampling.
    pub samples: Option<usize>,
    /// (ε, δ) of a certified job.
    pub certify: Option<(f64, f64)>,
    /// The files written.
    pub written: Vec<PathBuf>,
    /// (K, N) of the shard this process ran; (0, 1) for a whole (or merged) sweep.
    pub shard: (usize, usize),
    /// What `twip sweep merge --verify` reran: the seed and the points.
    pub verified: Option<(u64, Vec<usize>)>,
}

impl SweepReport {
    /// The report as the lines `twip sweep` prints.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut text = String::new();
        for l in &self.limits {
            let _ = writeln!(text, "{l} ({} runs)", l.evaluations);
        }
        let (k, n) = self.shard;
        if self.limits.is_empty() && n > 1 && self.runs == 0 {
            let _ = writeln!(
                text,
                "shard {k} of {n} is empty: the sweep has {} points, so shards {} and up run \
                 none (its files are written, empty, for the merge)",
                self.points, self.points
            );
        } else if self.limits.is_empty() && n > 1 {
            let _ = writeln!(
                text,
                "shard {k} of {n}: {} of the sweep's {} points × {} controller(s): {} runs",
                self.runs / self.controllers.max(1),
                self.points,
                self.controllers,
                self.runs
            );
        } else if self.limits.is_empty() {
            let _ = writeln!(
                text,
                "{} points × {} controller(s): {} runs",
                self.points, self.controllers, self.runs
            );
        }
        for s in &self.summaries {
            let (lo, hi) = s.interval;
            let _ = writeln!(
                text,
                "{:<15} holds in {}/{} runs ({:.1} %, {:.0} % interval {:.1}–{:.1} %), fell in {}{}{}{}",
                s.controller.name(),
                s.held,
                s.runs,
                100.0 * s.share_held,
                100.0 * s.confidence,
                100.0 * lo,
                100.0 * hi,
                s.fell,
                if s.diverged > 0 {
                    format!(", diverged in {}", s.diverged)
                } else {
                    String::new()
                },
                s.worst.map_or(String::new(), |(p, v)| match self.samples {
                    Some(n) => format!("; worst ITAE sum {v:.4} at point {p} (sample {})", p % n),
                    None => format!("; worst ITAE sum {v:.4} at point {p}"),
                }),
                s.earliest_fall.map_or(String::new(), |(p, t)| format!(
                    "; earliest fall t = {t:.3} s at point {p}"
                )),
            );
            if let Some((eps, delta)) = self.certify {
                let needed = chernoff_samples(eps, delta).unwrap_or(usize::MAX);
                if n > 1 || s.runs < needed {
                    // The bound speaks of the whole set: a shard's own N is too small.
                    let _ = writeln!(
                        text,
                        "{:<15} the Chernoff–Hoeffding statement (ε = {eps}, δ = {delta}) needs \
                         all N = {needed} samples; this shard ran {} of them: merge the \
                         shards (twip sweep merge) for it",
                        "", s.runs
                    );
                    continue;
                }
                let _ = writeln!(
                    text,
                    "{:<15} with confidence {:.4} (1 − δ), its probability of holding is within \
                     ε = {eps} of {:.4} (Chernoff–Hoeffding, N = {} ≥ ln(2/δ)/(2ε²))",
                    "",
                    1.0 - delta,
                    s.share_held,
                    s.runs
                );
            }
        }
        if let Some((seed, points)) = &self.verified {
            let list: Vec<String> = points.iter().map(usize::to_string).collect();
            let _ = writeln!(
                text,
                "verified: reran {} point(s) chosen with --verify-seed {seed} ({}): every row \
                 equal to the merged one, bit for bit",
                points.len(),
                list.join(", ")
            );
        }
        if !self.written.is_empty() {
            let names: Vec<String> = self
                .written
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            let _ = writeln!(text, "wrote {}", names.join(", "));
        }
        text
    }
}

/// The sweep spec as a manifest records it: two shards belong together when theirs are
/// equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecRecord {
    /// (key, values) of each grid axis.
    pub axes: Vec<(String, Vec<f64>)>,
    /// The Monte-Carlo sampling, if any: samples, spread (`uniform:W` / `normal:S`), seed and
    /// the perturbed parameters.
    pub monte_carlo: Option<(usize, String, u64, Vec<String>)>,
    /// The controllers, in order.
    pub controllers: Vec<String>,
    /// The scenario keys each sample perturbs.
    pub perturb_keys: Vec<String>,
    /// The confidence of the summary's intervals.
    pub confidence: f64,
    /// (ε, δ) of a certified sweep (`--certify`), whose sample count the bound chose.
    pub certify: Option<(f64, f64)>,
}

/// Which points a shard ran: `first`, `first + stride`, … (`count` of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointSet {
    /// The first point.
    pub first: usize,
    /// The step between points (the shard count).
    pub stride: usize,
    /// How many.
    pub count: usize,
}

/// What a shard (or a whole sweep) wrote: `sweep.json` or `sweep_shardKofN.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The manifest's format ([`MANIFEST_FORMAT`]).
    pub format: u32,
    /// The scenario's name.
    pub scenario: String,
    /// SHA-256 of the scenario's TOML text, hex.
    pub scenario_sha256: String,
    /// The scenario's file, as given (for messages).
    pub scenario_origin: String,
    /// The scenario's TOML text, so that a merge can rerun any point (`--verify`).
    pub scenario_source: String,
    /// The sweep.
    pub spec: SpecRecord,
    /// K of K/N.
    pub shard_index: usize,
    /// N of K/N.
    pub shard_count: usize,
    /// The points of the whole sweep.
    pub total_points: usize,
    /// The points this shard ran.
    pub points: PointSet,
    /// The rows' file, beside the manifest.
    pub rows: String,
    /// The number of rows in it (the header aside).
    pub rows_count: usize,
    /// SHA-256 of its bytes, hex.
    pub rows_sha256: String,
}

/// The manifest format this version writes and reads: 2 added the rows' count and digest,
/// the scenario's text and the certified (ε, δ).
pub const MANIFEST_FORMAT: u32 = 2;

pub(crate) fn spread_text(s: Spread) -> String {
    match s {
        Spread::Uniform(w) => format!("uniform:{w}"),
        Spread::Normal(w) => format!("normal:{w}"),
    }
}

/// What a manifest says of its rows' file: its name, its number of rows and its SHA-256.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RowsFile {
    /// The file's name, beside the manifest.
    pub name: String,
    /// Its rows (the header aside).
    pub count: usize,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
}

/// The manifest of `spec`'s shard of a sweep of `base` whose rows are `rows`; `certify` is
/// the (ε, δ) of a certified sweep.
#[must_use]
pub fn manifest(
    base: &Scenario,
    spec: &SweepSpec,
    confidence: f64,
    certify: Option<(f64, f64)>,
    rows: RowsFile,
) -> Manifest {
    let controllers = spec
        .controllers
        .clone()
        .unwrap_or_else(|| base.controllers.clone());
    let total = point_count(spec);
    let first = spec.shard.index;
    let count = (first..total).step_by(spec.shard.count).count();
    Manifest {
        format: MANIFEST_FORMAT,
        scenario: base.name.clone(),
        scenario_sha256: sha256_hex(&base.source),
        scenario_origin: base.origin.display().to_string(),
        scenario_source: base.source.clone(),
        spec: SpecRecord {
            axes: spec
                .axes
                .iter()
                .map(|a| (a.key.clone(), a.values.clone()))
                .collect(),
            monte_carlo: spec.monte_carlo.map(|m| {
                (
                    m.samples,
                    spread_text(m.spread),
                    m.seed,
                    m.parameters.names().into_iter().map(String::from).collect(),
                )
            }),
            controllers: controllers.iter().map(|k| k.name().to_string()).collect(),
            perturb_keys: spec.perturb_keys.clone(),
            confidence,
            certify,
        },
        shard_index: spec.shard.index,
        shard_count: spec.shard.count,
        total_points: total,
        points: PointSet {
            first,
            stride: spec.shard.count,
            count,
        },
        rows: rows.name,
        rows_count: rows.count,
        rows_sha256: rows.sha256,
    }
}

/// The file names of a shard: (rows, summary, manifest).
#[must_use]
pub fn shard_files(index: usize, count: usize) -> (String, String, String) {
    if count > 1 {
        (
            format!("sweep_shard{index}of{count}.csv"),
            format!("sweep_summary_shard{index}of{count}.csv"),
            format!("sweep_shard{index}of{count}.json"),
        )
    } else {
        (
            "sweep.csv".into(),
            "sweep_summary.csv".into(),
            "sweep.json".into(),
        )
    }
}

/// Runs `job` on `base`, writing a runs job's files under `out/<scenario name>/`: the rows
/// (streamed as blocks of points finish), the per-controller summary with its intervals, and
/// the manifest. `progress` gets (done, total) as runs finish.
///
/// # Errors
/// As [`find_limit`] and [`run_sweep_each`]; [`Error::Create`] / [`Error::Io`] /
/// [`Error::Csv`] for the outputs.
pub fn run_job(
    base: &Scenario,
    job: &SweepJob,
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepReport> {
    match job {
        SweepJob::Limit {
            key,
            range,
            tolerance,
            controllers,
            criterion,
        } => {
            let kinds = controllers
                .clone()
                .unwrap_or_else(|| base.controllers.clone());
            let limits = kinds
                .iter()
                .map(|&k| {
                    let spec =
                        LimitSpec::new(k, key, *range, *tolerance).with_criterion(*criterion);
                    find_limit(base, &spec)
                })
                .collect::<Result<Vec<_>>>()?;
            Ok(SweepReport {
                controllers: kinds.len(),
                limits,
                ..SweepReport::default()
            })
        }
        SweepJob::Runs {
            spec,
            confidence,
            certify,
        } => {
            // The summary's confidence and the spec are checked before anything is written.
            check_confidence(*confidence)?;
            spec.check()?;
            let dir = out.join(&base.name);
            // Removed again, if still empty, when the sweep fails from here on.
            let _made = crate::io::atomic::NewDir::create(&dir)?;
            let (rows_name, summary_name, manifest_name) =
                shard_files(spec.shard.index, spec.shard.count);
            let path = dir.join(&rows_name);
            let mut file = RecordWriter::create(&path, &csv_header(spec))?;
            let mut acc = SummaryAcc::default();
            let runs = run_sweep_each(base, spec, progress, &mut |row| {
                acc.push(&row);
                file.write(csv_record(spec, &row))
            })?;
            let sha256 = file.finish()?;
            let summaries = acc.finish(*confidence)?;
            let samples = spec.monte_carlo.map(|m| m.samples);
            let summary_path = dir.join(summary_name);
            write_summary_csv(&summary_path, &summaries, samples)?;
            let manifest_path = dir.join(manifest_name);
            let rows = RowsFile {
                sha256,
                name: rows_name,
                count: runs,
            };
            let m = manifest(base, spec, *confidence, *certify, rows);
            write_text(&manifest_path, &(serde_json::to_string_pretty(&m)? + "\n"))?;
            Ok(SweepReport {
                limits: Vec::new(),
                points: point_count(spec),
                runs,
                controllers: summaries.len(),
                summaries,
                samples,
                certify: *certify,
                written: vec![path, summary_path, manifest_path],
                shard: (spec.shard.index, spec.shard.count),
                verified: None,
            })
        }
    }
}
