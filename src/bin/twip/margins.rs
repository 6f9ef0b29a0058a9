//! `twip margins`: the stability margins of each linear loop at the plant input.

use std::path::PathBuf;

use twip::Result;
use twip::io::atomic::check_output;
use twip::scenario::Scenario;

use crate::shared::Done;

/// `twip margins FILE [--json] [--plot FILE]`.
#[derive(clap::Args)]
pub struct MarginsCmd {
    /// The scenario file.
    file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the Bode diagram, the margins marked, to FILE (SVG).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

/// Runs `twip margins`.
pub fn run(cmd: &MarginsCmd) -> Result<Done> {
    let (file, json, plot) = (cmd.file.as_path(), cmd.json, cmd.plot.as_deref());
    if let Some(path) = plot {
        check_output(path, "--plot", &[file])?;
    }
    twip::io::atomic::protect_input(file);
    let report = twip::study::margins::margins(&Scenario::load(file)?)?;
    if let Some(path) = plot {
        report.plot(path)?;
    }
    if json {
        Ok(Done::text(
            serde_json::to_string_pretty(&report.to_json())? + "\n",
        ))
    } else {
        Ok(Done::text(report.to_text()))
    }
}
