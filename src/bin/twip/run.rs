//! `twip run`: scenario files run for each of their controllers; traces and indices written,
//! the indices printed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use twip::Result;
use twip::batch::{run_all_with_progress, scenario_files};
use twip::io::atomic::check_output_dir;
use twip::study::compare::index_table;
use twip::study::view::write_scenario_page;

use crate::shared::{Done, load_all, options, progress_printer};

/// `twip run FILES… [--out DIR] [--every N] [--max-steps N] [--view]`.
#[derive(clap::Args)]
pub struct RunCmd {
    /// Scenario files (TOML); see configs/README.md.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Keep every N-th sample in the traces.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// Allow up to N steps per run (overrides simulation.max_steps; default 10^8; above
    /// 2^53, 2^53).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    max_steps: Option<u64>,
    /// Also write each scenario's animated page, DIR/<scenario>/view.html (`twip view`),
    /// drawn with the scenario's robot.
    #[arg(long)]
    view: bool,
}

/// Runs `twip run`.
pub fn run(cmd: &RunCmd) -> Result<Done> {
    let (files, out) = (&cmd.files, cmd.out.as_path());
    let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    check_output_dir(out, "--out", &inputs)?;
    let scenarios = load_all(files, cmd.max_steps)?;
    let results = run_all_with_progress(
        &scenarios,
        &options(out, cmd.every),
        &[],
        &progress_printer(),
    )?;
    let mut text = index_table(&results);
    text.push('\n');
    for s in &scenarios {
        for p in scenario_files(out, s) {
            let _ = writeln!(text, "wrote {}", p.display());
        }
        if cmd.view {
            let robot = s.plant.at(0.0);
            let page = write_scenario_page(&out.join(&s.name), Some(robot.params()))?;
            let _ = writeln!(text, "wrote {}", page.display());
        }
    }
    Ok(Done::from_runs(text, &results))
}
