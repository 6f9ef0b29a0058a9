//! `twip design`: the linear model and the design, printed.

use std::path::PathBuf;

use twip::Result;
use twip::scenario::Scenario;

use crate::shared::Done;

/// `twip design [FILE] [--json]`.
#[derive(clap::Args)]
pub struct DesignCmd {
    /// A scenario file (default: the paper's design).
    file: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `twip design`.
pub fn run(cmd: &DesignCmd) -> Result<Done> {
    let (file, json) = (cmd.file.as_deref(), cmd.json);
    let design = match file {
        Some(f) => Scenario::load(f)?.design,
        None => twip::design::Design::new(twip::design::DesignSpec::default())?,
    };
    let summary = design.summary()?;
    if json {
        let text = serde_json::to_string_pretty(&summary)?;
        Ok(Done::text(text + "\n"))
    } else {
        Ok(Done::text(summary.to_text()))
    }
}
