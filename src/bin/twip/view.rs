//! `twip view`: a run's traces as one self-contained HTML page that animates each robot beside
//! its plots (docs/view.md).

use std::path::PathBuf;

use twip::Result;
use twip::io::atomic::{check_output, protect_input};
use twip::io::view::{PAGE, view_dir};

use crate::shared::Done;

/// `twip view DIR [--out FILE.html]`.
#[derive(clap::Args)]
pub struct ViewCmd {
    /// A scenario folder that `twip run` or `twip paper` wrote (trace_<controller>.csv), or
    /// the output folder above several: one page holds them all, with a scenario menu.
    dir: PathBuf,
    /// The page to write [default: DIR/view.html].
    #[arg(long, value_name = "FILE.html")]
    out: Option<PathBuf>,
}

/// Runs `twip view`.
pub fn run(cmd: &ViewCmd) -> Result<Done> {
    let out = cmd.out.clone().unwrap_or_else(|| cmd.dir.join(PAGE));
    let traces: Vec<PathBuf> = std::fs::read_dir(&cmd.dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    for t in &traces {
        protect_input(t);
    }
    let inputs: Vec<&std::path::Path> = traces.iter().map(PathBuf::as_path).collect();
    check_output(&out, "--out", &inputs)?;
    let written = view_dir(&cmd.dir, Some(&out), None)?;
    Ok(Done::text(format!("wrote {}\n", written.display())))
}
