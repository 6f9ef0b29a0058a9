//! What the verbs share: [`Done`] (what a command printed, and its status), the progress line
//! of a batch, and the scenario files read and checked before anything runs.

use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};

use twip::Result;
use twip::batch::{OutputOptions, RunResult};
use twip::scenario::Scenario;
use twip::sweep::SweepReport;

use crate::exit;

/// What a command printed, and its exit status.
pub struct Done {
    /// What goes to standard output.
    pub text: String,
    /// [`exit::OK`], [`exit::DIVERGED`] or [`exit::NON_MONOTONE`].
    pub status: u8,
}

impl Done {
    /// Text, status OK.
    pub fn text(text: String) -> Self {
        Done {
            text,
            status: exit::OK,
        }
    }

    /// Text; status DIVERGED when a run diverged.
    pub fn from_runs(text: String, runs: &[RunResult]) -> Self {
        let diverged = runs
            .iter()
            .any(|r| matches!(r.summary.outcome, twip::sim::Outcome::NonFinite { .. }));
        Done {
            text,
            status: if diverged { exit::DIVERGED } else { exit::OK },
        }
    }

    /// A sweep's report: status 3 when a run diverged, 4 when a limit's checks found holding
    /// not monotone (unless that is allowed).
    pub fn from_report(report: &SweepReport, allow_non_monotone: bool) -> Self {
        let status = if report.summaries.iter().any(|s| s.diverged > 0) {
            exit::DIVERGED
        } else if !allow_non_monotone && report.limits.iter().any(|l| !l.is_monotone()) {
            exit::NON_MONOTONE
        } else {
            exit::OK
        };
        Done {
            text: report.to_text(),
            status,
        }
    }
}

/// The progress line of a batch on a terminal's stderr (nothing when it is not one).
pub fn progress_printer() -> impl Fn(usize, usize, &RunResult) + Sync {
    let show = std::io::stderr().is_terminal();
    move |done, total, r| {
        if show {
            eprint!(
                "\r\x1b[2K[{done}/{total}] {}/{}: {}",
                r.scenario,
                r.controller.name(),
                r.summary.outcome
            );
            if done == total {
                eprintln!();
            }
        }
    }
}

/// Writes `msg` and a newline to stderr in one write, so that the messages of processes
/// sharing a terminal or a log (a sweep's shards, a cluster's job array) never interleave
/// inside a line, as `eprintln!`'s piece-by-piece writes of unbuffered stderr can.
pub fn say(msg: std::fmt::Arguments) {
    let mut line = msg.to_string();
    line.push('\n');
    let _ = std::io::stderr().write_all(line.as_bytes());
}

/// The output options of `--out` and `--every`.
pub fn options(out: &Path, every: u64) -> OutputOptions {
    OutputOptions {
        dir: Some(out.to_path_buf()),
        every: usize::try_from(every).unwrap_or(usize::MAX),
    }
}

/// The scenario files, each read and validated before anything runs; a note on stderr for a
/// file whose `name` sends its outputs to a folder not named after it.
pub fn load_all(files: &[PathBuf], max_steps: Option<u64>) -> Result<Vec<Scenario>> {
    for f in files {
        twip::io::atomic::protect_input(f);
    }
    // A count above 2^53 is past what an f64 (and a TOML integer) holds exactly, and past
    // any run's length: it counts as 2^53.
    let overrides: Vec<(String, f64)> = max_steps
        .map(|n| ("simulation.max_steps".to_string(), n.min(1 << 53) as f64))
        .into_iter()
        .collect();
    let scenarios: Vec<Scenario> = files
        .iter()
        .map(|f| {
            Scenario::load_with(f, &overrides)
                .map_err(|e| e.with_flag(|_| Some("--max-steps".into())))
        })
        .collect::<Result<_>>()?;
    for (f, s) in files.iter().zip(&scenarios) {
        let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        if stem != s.name {
            say(format_args!(
                "twip: note: {} has name = {:?}: its outputs go to <out>/{}/, not <out>/{stem}/",
                f.display(),
                s.name,
                s.name
            ));
        }
    }
    Ok(scenarios)
}
