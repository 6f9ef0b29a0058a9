//! `twip plot`: every figure of an output folder. The four generic figures of each scenario
//! folder (outputs, torques, sliding variables, estimation errors) and, where the paper's
//! scenarios are there, its Fig. 5–9.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::figure::{
    Figure, Layout, estimation_figure, outputs_figure, sliding_figure, t_end, torques_figure,
    write_figure,
};
use crate::io::read::{Trace, read_scenario};
use crate::study::paper::PaperFigure;

/// The window drawn beside a long horizon's panels \[s\]: the first seconds, where the
/// regulation, the reaching phase and a fall happen.
pub const ZOOM: (f64, f64) = (0.0, 5.0);

/// A figure written, with its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    /// The SVG file.
    pub path: PathBuf,
    /// Where its panels lie.
    pub layout: Layout,
}

/// Draws the four generic figures of every scenario folder under `dir` (those holding
/// `trace_*.csv`) and, where the paper's scenarios are there, its Fig. 5–9. Returns the files
/// written.
///
/// # Errors
/// [`Error::InvalidInput`] when `dir` holds no traces; I/O and CSV errors.
pub fn plot_dir(dir: &Path) -> Result<Vec<Drawn>> {
    let _inputs = crate::io::atomic::InputScope::open();
    let mut scenarios: BTreeMap<String, BTreeMap<String, Trace>> = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        if e.path().is_dir() {
            let traces = read_scenario(&e.path())?;
            if !traces.is_empty() {
                scenarios.insert(e.file_name().to_string_lossy().into_owned(), traces);
            }
        }
    }
    if scenarios.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "holds no <scenario>/trace_<controller>.csv to plot (run `twip run` or `twip paper` first)",
        ));
    }
    // Every figure is made, and every path checked against the traces read, before the
    // first is written: an SVG that is a link to a trace is refused with nothing written.
    let mut figures: Vec<(PathBuf, Figure)> = Vec::new();
    let mut draw = |path: PathBuf, fig: Figure| -> Result<()> {
        figures.push((path, fig));
        Ok(())
    };
    for (name, traces) in &scenarios {
        let d = dir.join(name);
        let end = t_end(traces).max(1e-9);
        let full = (0.0, end);
        // Where the horizon is long, the first seconds are drawn again beside it.
        let zoom = |f: Figure| {
            if end > 2.0 * ZOOM.1 {
                f.zoomed(ZOOM)
            } else {
                f
            }
        };
        draw(
            d.join("outputs.svg"),
            zoom(outputs_figure(&format!("{name}: outputs"), traces, full)?),
        )?;
        draw(
            d.join("torques.svg"),
            zoom(torques_figure(
                &format!("{name}: wheel torques"),
                traces,
                full,
            )?),
        )?;
        draw(
            d.join("sliding.svg"),
            zoom(sliding_figure(
                &format!("{name}: sliding variables"),
                traces,
                full,
            )?),
        )?;
        draw(
            d.join("estimation.svg"),
            zoom(estimation_figure(
                &format!("{name}: estimation errors"),
                traces,
                full,
            )?),
        )?;
    }
    for fig in PaperFigure::ALL {
        let Some(traces) = scenarios.get(fig.scenario().name()) else {
            continue;
        };
        if let Some(f) = fig.draw(traces)? {
            draw(dir.join(fig.file()), f)?;
        }
    }
    for (path, _) in &figures {
        crate::io::atomic::refuse_input(path, "figure")?;
    }
    let mut drawn = Vec::new();
    for (path, fig) in figures {
        let layout = write_figure(&path, &fig)?;
        drawn.push(Drawn { path, layout });
    }
    Ok(drawn)
}
