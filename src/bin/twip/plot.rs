//! `twip plot`: the SVG figures of the traces an earlier `run` or `paper` wrote.

use std::fmt::Write as _;
use std::path::PathBuf;

use twip::Result;
use twip::study::figures::plot_dir;

use crate::shared::Done;

/// `twip plot [DIR]`.
#[derive(clap::Args)]
pub struct PlotCmd {
    /// The output folder of an earlier run.
    #[arg(default_value = "out")]
    dir: PathBuf,
}

/// Runs `twip plot`.
pub fn run(cmd: &PlotCmd) -> Result<Done> {
    let dir = cmd.dir.as_path();
    let drawn = plot_dir(dir)?;
    let mut text = String::new();
    for d in drawn {
        let _ = writeln!(text, "wrote {}", d.path.display());
    }
    Ok(Done::text(text))
}
