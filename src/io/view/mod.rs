//! `twip view`: the traces of a scenario folder drawn as one self-contained HTML page that
//! animates each controller's robot (a side view rolling along x1 at pitch x3, a top view at
//! heading x5, the wheel torques as bars) beside plots of x1, x3, x5 and the torques whose
//! cursor follows the animation; for a sampled run, the controller's ticks, its readings
//! y1..y3 and its commands on the same time axis.
//!
//! The page holds its data, script and style inline and names no address, so it opens from a
//! disk without a network. The traces are reduced to what a screen shows ([`data`]): the
//! states kept where a straight line between kept samples leaves them by more than a
//! tolerance (1e-4), the torques as their range and mean over 1,500 slices of the run, the
//! ticks whole. The script draws on canvases by hand (no plotting library, nothing to vendor
//! or license) and writes the time it shows and each robot's drawn pitch into the page's
//! attributes (`data-time`, `data-pitch`), which the browser test reads.

pub mod data;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::atomic::{check_output, write_text};
use crate::io::read::{Trace, read_scenario};
use crate::plant::params::Params;

pub use data::{RunView, ScenarioView};

/// The page's name in a folder when no other is given.
pub const PAGE: &str = "view.html";

const TEMPLATE: &str = include_str!("page.html");
const STYLE: &str = include_str!("page.css");
const SCRIPT: &str = include_str!("page.js");

/// The scenario folders under `dir`: `dir` itself when it holds `trace_*.csv`, else its
/// subfolders that do (as `twip run` and `twip paper` write them), by name.
///
/// # Errors
/// [`Error::Read`] when `dir` cannot be read; [`Error::InvalidInput`] when no folder holds a
/// trace.
pub fn scenario_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    // A folder that cannot be read is an input missing or unreadable, not a failed write.
    let io = |source| Error::Read {
        path: dir.to_path_buf(),
        source,
    };
    let holds_traces = |d: &Path| -> Result<bool> {
        Ok(std::fs::read_dir(d)
            .map_err(io)?
            .flatten()
            .any(|e| is_trace(&e.file_name().to_string_lossy())))
    };
    if holds_traces(dir)? {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)?.flatten() {
        let p = e.path();
        if p.is_dir() && holds_traces(&p)? {
            found.push(p);
        }
    }
    found.sort();
    if found.is_empty() {
        return Err(Error::input(
            format!("folder {}", dir.display()),
            "holds no trace_<controller>.csv, nor a scenario folder that does (run `twip run` \
             or `twip paper` first; a sweep keeps no traces)",
        ));
    }
    Ok(found)
}

fn is_trace(name: &str) -> bool {
    name.starts_with("trace_") && name.ends_with(".csv")
}

/// Reads a scenario folder's traces and outcomes for the page. `robot` gives the drawing its
/// wheel radius, body length and track; without it the paper's (Table 1) are drawn, and the
/// page says so.
///
/// # Errors
/// As [`read_scenario`]; [`Error::InvalidInput`] naming the file for a trace without rows or
/// without x1, x3 or x5.
pub fn read_view(dir: &Path, robot: Option<&Params>) -> Result<ScenarioView> {
    let name = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let traces = read_scenario(dir)?;
    ScenarioView::new(&name, dir, &traces, robot)
}

/// The page of `scenarios`, as text: the template with the style, the script and the data
/// (JSON, each `<` written `\u003c` so that no name can end or open an element) filled in.
///
/// # Errors
/// [`Error::InvalidInput`] when there is no scenario.
pub fn page(title: &str, scenarios: &[ScenarioView]) -> Result<String> {
    if scenarios.is_empty() {
        return Err(Error::input("twip view", "no scenario to draw"));
    }
    let json = data::page_json(title, scenarios).replace('<', "\\u003c");
    let title = html_escape(title);
    // One pass over the template: a filled-in text is never searched for a placeholder.
    let mut out = String::with_capacity(TEMPLATE.len() + json.len() + SCRIPT.len());
    let mut rest = TEMPLATE;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let Some(j) = after.find("}}") else {
            rest = &rest[i..];
            break;
        };
        out.push_str(match &after[..j] {
            "title" => &title,
            "style" => STYLE,
            "data" => &json,
            "script" => SCRIPT,
            other => other,
        });
        rest = &after[j + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Writes the page of `scenarios` to `path`, atomically (never half-written).
///
/// # Errors
/// As [`page`]; [`Error::Io`].
pub fn write_page(path: &Path, title: &str, scenarios: &[ScenarioView]) -> Result<()> {
    write_text(path, &page(title, scenarios)?)
}

/// The page of runs held in memory (`traces`, by controller) of scenario `name`, as text:
/// what Python's `Run.view()` shows.
///
/// # Errors
/// As [`ScenarioView::new`].
pub fn traces_page(
    name: &str,
    traces: &std::collections::BTreeMap<String, Trace>,
    robot: Option<&Params>,
) -> Result<String> {
    let view = ScenarioView::new(name, Path::new(name), traces, robot)?;
    page(&format!("twip view: {name}"), std::slice::from_ref(&view))
}

/// Writes `dir/view.html`, the page of the scenario folder `dir`, drawn with `robot` (as
/// `twip run --view` and `twip paper --plots` do with the scenario's plant). Returns its path.
///
/// # Errors
/// As [`read_view`] and [`write_page`].
pub fn write_scenario_page(dir: &Path, robot: Option<&Params>) -> Result<PathBuf> {
    let view = read_view(dir, robot)?;
    let path = dir.join(PAGE);
    write_page(
        &path,
        &format!("twip view: {}", view.name),
        std::slice::from_ref(&view),
    )?;
    Ok(path)
}

/// `twip view DIR`: the page of every scenario folder at or under `dir`, written to `out`
/// (default `dir/view.html`), which may not be one of the traces read. Returns the path written.
///
/// # Errors
/// As [`scenario_dirs`], [`read_view`] and [`write_page`]; [`Error::Output`] (`--out`) for an
/// output that is a trace or whose folder does not exist.
pub fn view_dir(dir: &Path, out: Option<&Path>, robot: Option<&Params>) -> Result<PathBuf> {
    let dirs = scenario_dirs(dir)?;
    let path = out.map_or_else(|| dir.join(PAGE), Path::to_path_buf);
    let mut traces = Vec::new();
    for d in &dirs {
        for e in std::fs::read_dir(d)
            .map_err(|source| Error::Io {
                path: d.clone(),
                source,
            })?
            .flatten()
        {
            if is_trace(&e.file_name().to_string_lossy()) || e.file_name() == "indices.csv" {
                traces.push(e.path());
            }
        }
    }
    let inputs: Vec<&Path> = traces.iter().map(PathBuf::as_path).collect();
    check_output(&path, "--out", &inputs)?;
    let scenarios = dirs
        .iter()
        .map(|d| read_view(d, robot))
        .collect::<Result<Vec<_>>>()?;
    let title = scenarios
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    write_page(&path, &format!("twip view: {title}"), &scenarios)?;
    Ok(path)
}

/// `text` safe inside HTML text and attributes.
fn html_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}
