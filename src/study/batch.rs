//! Running scenarios: each listed controller, in parallel over the machine's cores, with traces
//! streamed to `DIR/<scenario>/trace_<controller>.csv` and indices to `DIR/<scenario>/indices.csv`.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::StagedDir;
use crate::io::csv::{IndexRow, index_rows, write_csv};
use crate::io::trace::TraceWriter;
use crate::sim::{Recorder, RunSummary, Sample, TickInfo};
use crate::study::scenario::Scenario;

/// One finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The scenario's name.
    pub scenario: String,
    /// The controller.
    pub controller: ControllerKind,
    /// Outcome and indices.
    pub summary: RunSummary,
    /// The samples picked by the probe times given to [`run_all`], in order (`None` where the
    /// run ended before the time).
    pub probes: Vec<Option<Sample>>,
}

/// Keeps the last sample strictly before each of a list of times.
#[derive(Debug, Clone)]
struct Probe {
    times: Vec<f64>,
    picked: Vec<Option<Sample>>,
}

impl Recorder for Probe {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        for (t, slot) in self.times.iter().zip(self.picked.iter_mut()) {
            if sample.t < *t {
                *slot = Some(*sample);
            }
        }
        Ok(())
    }
}

/// Sends each sample to two recorders.
struct Tee<'a, A: ?Sized, B: ?Sized>(&'a mut A, &'a mut B);

impl<A: Recorder + ?Sized, B: Recorder + ?Sized> Recorder for Tee<'_, A, B> {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        self.0.record(sample)?;
        self.1.record(sample)
    }

    fn record_tick(&mut self, sample: &Sample, tick: &TickInfo) -> Result<()> {
        self.0.record_tick(sample, tick)?;
        self.1.record_tick(sample, tick)
    }
}

/// Where and how to write the outputs of a batch.
#[derive(Debug, Clone)]
pub struct OutputOptions {
    /// The output folder; `None` writes nothing.
    pub dir: Option<PathBuf>,
    /// Keep every N-th trace sample (1 = all).
    pub every: usize,
}

/// The file name of a controller's trace in a scenario folder.
#[must_use]
pub fn trace_file(kind: ControllerKind) -> String {
    format!("trace_{}.csv", kind.name())
}

/// The files a batch writes for one scenario under the output folder `dir`: each controller's
/// trace, then `indices.csv`.
#[must_use]
pub fn scenario_files(dir: &Path, scenario: &Scenario) -> Vec<PathBuf> {
    let folder = dir.join(&scenario.name);
    scenario
        .controllers
        .iter()
        .map(|&k| folder.join(trace_file(k)))
        .chain(std::iter::once(folder.join("indices.csv")))
        .collect()
}

fn run_one(
    scenario: &Scenario,
    kind: ControllerKind,
    folder: Option<&Path>,
    every: usize,
    probe_times: &[f64],
) -> Result<RunResult> {
    let mut probe = Probe {
        times: probe_times.to_vec(),
        picked: vec![None; probe_times.len()],
    };
    let summary = match folder {
        Some(folder) => {
            let path = folder.join(trace_file(kind));
            // A sampled run's trace adds the readings and commands of its ticks.
            let mut trace = if scenario.runs_continuous(kind) {
                TraceWriter::create(&path, every)?
            } else {
                TraceWriter::create_sampled_in(&path, every, scenario.command_unit_suffix())?
            };
            let summary = scenario.run(kind, &mut Tee(&mut trace, &mut probe))?;
            trace.finish()?;
            summary
        }
        None => scenario.run(kind, &mut probe)?,
    };
    Ok(RunResult {
        scenario: scenario.name.clone(),
        controller: kind,
        summary,
        probes: probe.picked,
    })
}

/// Runs every scenario with each of its controllers, in parallel, writing traces and
/// `indices.csv` per scenario when `out.dir` is set, and returns the results in order
/// (scenario by scenario, controllers as listed).
///
/// `probe_times` picks, from every run, the last sample before each time (used for steady-state
/// readings).
///
/// Each scenario's folder `DIR/<name>/` is written as a whole: its traces and `indices.csv`
/// go into a temporary folder beside it, which replaces the old folder only once the whole
/// set is written ([`StagedDir`]). A failed, interrupted or killed batch leaves every old
/// folder as it was; two batches into the same folder leave one complete set, never a mix.
///
/// # Errors
/// [`Error::Create`] / [`Error::Io`] / [`Error::Csv`] for output failures,
/// [`Error::InvalidInput`] for two scenarios with the same name.
pub fn run_all(
    scenarios: &[Scenario],
    out: &OutputOptions,
    probe_times: &[f64],
) -> Result<Vec<RunResult>> {
    run_all_with_progress(scenarios, out, probe_times, &|_, _, _| {})
}

/// [`run_all`], calling `progress(done, total, &result)` as each run finishes (from the
/// worker threads).
///
/// # Errors
/// As [`run_all`].
pub fn run_all_with_progress(
    scenarios: &[Scenario],
    out: &OutputOptions,
    probe_times: &[f64],
    progress: &(dyn Fn(usize, usize, &RunResult) + Sync),
) -> Result<Vec<RunResult>> {
    for (i, s) in scenarios.iter().enumerate() {
        if scenarios[..i].iter().any(|o| o.name == s.name) {
            return Err(Error::input(
                "scenarios",
                format!(
                    "two scenarios are named `{}` ({} and {})",
                    s.name,
                    scenarios[..i]
                        .iter()
                        .find(|o| o.name == s.name)
                        .map_or(String::new(), |o| o.origin.display().to_string()),
                    s.origin.display()
                ),
            ));
        }
    }
    let staged: Vec<StagedDir> = match &out.dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|source| Error::Create {
                path: dir.clone(),
                source,
            })?;
            scenarios
                .iter()
                .map(|s| StagedDir::create(&dir.join(&s.name)))
                .collect::<Result<_>>()?
        }
        None => Vec::new(),
    };
    let jobs: Vec<(usize, &Scenario, ControllerKind)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.controllers.iter().map(move |&k| (i, s, k)))
        .collect();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let job = |&(i, s, k): &(usize, &Scenario, ControllerKind)| {
        let folder = staged.get(i).map(StagedDir::path);
        let r = run_one(s, k, folder, out.every, probe_times)?;
        let n = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        progress(n + 1, jobs.len(), &r);
        Ok(r)
    };
    // A single run stays on this thread: starting rayon's pool for it (two threads, and the
    // hand-over to one of them) costs more than nothing can gain.
    let results: Vec<RunResult> = if jobs.len() == 1 {
        jobs.iter().map(job).collect::<Result<_>>()?
    } else {
        jobs.par_iter().map(job).collect::<Result<_>>()?
    };
    for (s, folder) in scenarios.iter().zip(&staged) {
        let rows: Vec<IndexRow> = results
            .iter()
            .filter(|r| r.scenario == s.name)
            .flat_map(|r| index_rows(&s.name, r.controller, &r.summary))
            .collect();
        write_csv(&folder.path().join("indices.csv"), &rows)?;
    }
    // Every set is complete: put each folder in place.
    for folder in staged {
        folder.commit()?;
    }
    Ok(results)
}

/// The results of `scenario` with `kind`, if it was run.
#[must_use]
pub fn find<'a>(
    results: &'a [RunResult],
    scenario: &str,
    kind: ControllerKind,
) -> Option<&'a RunResult> {
    results
        .iter()
        .find(|r| r.scenario == scenario && r.controller == kind)
}
