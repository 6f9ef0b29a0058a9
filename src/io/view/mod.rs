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
//! ticks whole up to [`data::MAX_TICKS`] a run. The script draws on canvases by hand (no plotting library, nothing to vendor
//! or license) and writes the time it shows and each robot's drawn pitch into the page's
//! attributes (`data-time`, `data-pitch`), which the browser test reads. A sweep's holding
//! share over its key ([`SweepView`]) is drawn below, where the folder has one; finding the
//! folders and summarising the sweep is the study layer's (its `view` module).

pub mod data;

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::io::read::{Trace, read_scenario};
use crate::plant::params::Params;

pub use data::{RunView, ScenarioView, SweepView};

/// The page's name in a folder when no other is given.
pub const PAGE: &str = "view.html";

const TEMPLATE: &str = include_str!("page.html");
const STYLE: &str = include_str!("page.css");
const SCRIPT: &str = include_str!("page.js");

/// Reads a scenario folder's traces and outcomes for the page. `robot` gives the drawing its
/// wheel radius, body length and track; without it the paper's (Table 1) are drawn, and the
/// page says so.
///
/// # Errors
/// As [`read_scenario`]; [`Error::InvalidInput`] naming the file for a trace without rows or
/// without x1, x3 or x5.
pub fn read_view(dir: &Path, robot: Option<&Params>) -> Result<ScenarioView> {
    let traces = read_scenario(dir)?;
    ScenarioView::new(&folder_name(dir), dir, &traces, robot)
}

/// A folder's name as the page shows it (the scenario's): its last component.
#[must_use]
pub fn folder_name(dir: &Path) -> String {
    dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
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
