//! A whole `twip sweep` request: either a limit search or a set of runs, run and written. The
//! CLI turns its flags into a [`SweepJob`] and calls [`run_job`]; a library user can do the
//! same.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::csv::RecordWriter;
use crate::study::scenario::Scenario;
use crate::study::sweep::limit::{Limit, find_limit_by};
use crate::study::sweep::runner::{
    Criterion, SummaryAcc, SweepSummary, point_count, run_sweep_each,
};
use crate::study::sweep::spec::SweepSpec;
use crate::study::sweep::table::{csv_header, csv_record, write_summary_csv};

/// What `twip sweep` is asked to do.
#[derive(Debug, Clone)]
pub enum SweepJob {
    /// Bisect `key` over `range` for each controller's edge of holding.
    Limit {
        /// The dotted key.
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
    /// Run the points of a grid and/or Monte-Carlo sweep and write `sweep.csv` and
    /// `sweep_summary.csv`.
    Runs(SweepSpec),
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
    /// The files written.
    pub written: Vec<PathBuf>,
}

impl SweepReport {
    /// The report as the lines `twip sweep` prints.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut text = String::new();
        for l in &self.limits {
            let _ = writeln!(text, "{l} ({} runs)", l.evaluations);
        }
        if self.limits.is_empty() {
            let _ = writeln!(
                text,
                "{} points × {} controller(s): {} runs",
                self.points, self.controllers, self.runs
            );
        }
        for s in &self.summaries {
            let _ = writeln!(
                text,
                "{:<15} holds in {}/{} runs ({:.1} %), fell in {}{}{}",
                s.controller.name(),
                s.held,
                s.runs,
                100.0 * s.held as f64 / s.runs.max(1) as f64,
                s.fell,
                s.worst.map_or(String::new(), |(p, v)| format!(
                    "; worst ITAE sum {v:.4} at point {p}"
                )),
                s.earliest_fall.map_or(String::new(), |(p, t)| format!(
                    "; earliest fall t = {t:.3} s at point {p}"
                )),
            );
        }
        if !self.written.is_empty() {
            let names: Vec<String> = self
                .written
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            let _ = writeln!(text, "wrote {}", names.join(" and "));
        }
        text
    }
}

/// Runs `job` on `base`, writing a runs job's CSV files under `out/<scenario name>/`
/// (`sweep.csv`, or `sweep_shardKofN.csv` for a shard, and the matching summary). `progress`
/// gets (done, total) as runs finish.
///
/// # Errors
/// As [`find_limit_by`] and [`run_sweep_each`]; [`Error::Create`] / [`Error::Io`] /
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
            range: (from, to),
            tolerance,
            controllers,
            criterion,
        } => {
            let kinds = controllers
                .clone()
                .unwrap_or_else(|| base.controllers.clone());
            let limits = kinds
                .iter()
                .map(|&k| find_limit_by(base, k, key, (*from, *to), *tolerance, 0, *criterion))
                .collect::<Result<Vec<_>>>()?;
            Ok(SweepReport {
                controllers: kinds.len(),
                limits,
                ..SweepReport::default()
            })
        }
        SweepJob::Runs(spec) => {
            let dir = out.join(&base.name);
            std::fs::create_dir_all(&dir).map_err(|source| Error::Create {
                path: dir.clone(),
                source,
            })?;
            let name = if spec.shard.count > 1 {
                format!("sweep_shard{}of{}.csv", spec.shard.index, spec.shard.count)
            } else {
                "sweep.csv".to_string()
            };
            let path = dir.join(&name);
            // Rows stream to the file as blocks of points finish; the summary accumulates.
            let mut file = RecordWriter::create(&path, &csv_header(spec))?;
            let mut acc = SummaryAcc::default();
            let runs = run_sweep_each(base, spec, progress, &mut |row| {
                acc.push(&row);
                file.write(csv_record(spec, &row))
            })?;
            file.finish()?;
            let summaries = acc.finish();
            let summary_path = dir.join(name.replace("sweep", "sweep_summary"));
            write_summary_csv(&summary_path, &summaries)?;
            Ok(SweepReport {
                limits: Vec::new(),
                points: point_count(spec),
                runs,
                controllers: summaries.len(),
                summaries,
                written: vec![path, summary_path],
            })
        }
    }
}
