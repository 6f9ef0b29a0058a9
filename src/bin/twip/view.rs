//! `twip view`: a run's traces as one self-contained HTML page that animates each robot beside
//! its plots (docs/view.md).

use std::path::PathBuf;

use twip::Result;
use twip::study::view::view_dir;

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
    let written = view_dir(&cmd.dir, cmd.out.as_deref(), None)?;
    Ok(Done::text(format!("wrote {}\n", written.display())))
}
