//! `twip view DIR`: the page of an output folder. Each scenario folder's runs are animated
//! ([`crate::io::view`]); a folder with a sweep (`sweep.csv`) also gets the share of runs that
//! held per controller, with its Clopper–Pearson interval, over the first swept key (one panel
//! per value of the other keys). A sweep keeps no traces, so its samples cannot be animated.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::atomic::check_output;
use crate::io::read::trace_controller;
use crate::io::view::data::{LineStyle, SweepCurve, SweepPanel, SweepView};
use crate::io::view::{PAGE, ScenarioView, folder_name, read_view, write_page};
use crate::plant::params::Params;
use crate::study::sweep::clopper_pearson;
use crate::study::sweep::{SweepColumn, SweepHeader};

/// The sweep of `dir` (its `sweep.csv`, and `sweep.json` for the confidence), if it has one.
///
/// # Errors
/// [`Error::Csv`] for a file that cannot be read; [`Error::InvalidInput`] naming the file for
/// one without `controller` and `holds` columns or with a value that is not a number.
pub fn read_sweep(dir: &Path) -> Result<Option<SweepView>> {
    let path = dir.join("sweep.csv");
    if !path.is_file() {
        return Ok(None);
    }
    let csv_err = |source| Error::Csv {
        path: path.clone(),
        source,
    };
    let confidence = crate::io::input::read_text(&dir.join("sweep.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| j["spec"]["confidence"].as_f64())
        .unwrap_or(0.95);
    let mut r = csv::Reader::from_reader(crate::io::input::open(&path)?);
    let names: Vec<String> = r
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(String::from)
        .collect();
    let header = SweepHeader::of(names);
    let controller = header.need(SweepColumn::Controller, &path)?;
    let holds = header.need(SweepColumn::Holds, &path)?;
    let names = &header.names;
    // The swept keys: the columns after `point` and before the samples and the controller.
    let first = header.prefix("point").map_or(0, |p| p + 1);
    let last = header
        .prefix("sample")
        .unwrap_or(controller)
        .min(controller);
    let axes: Vec<usize> = (first..last)
        .filter(|&i| !names[i].starts_with("factor_"))
        .collect();
    // (controller, the other keys' values, the first key's value) → (runs, held).
    let mut counts: BTreeMap<(String, Vec<u64>, u64), (usize, usize)> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    for (line, rec) in r.records().enumerate() {
        let rec = rec.map_err(csv_err)?;
        let value = |i: usize| -> Result<u64> {
            let cell = rec.get(i).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| {
                Error::input(
                    format!("{} line {}", path.display(), line + 2),
                    format!("`{cell}` in column {} is not a number", names[i]),
                )
            })?;
            Ok(v.to_bits())
        };
        let c = rec.get(controller).unwrap_or("").to_string();
        if !order.contains(&c) {
            order.push(c.clone());
        }
        let x = axes.first().map(|&i| value(i)).transpose()?.unwrap_or(0);
        let rest = axes
            .iter()
            .skip(1)
            .map(|&i| value(i))
            .collect::<Result<Vec<_>>>()?;
        let e = counts.entry((c, rest, x)).or_insert((0, 0));
        e.0 += 1;
        e.1 += usize::from(rec.get(holds) == Some("true"));
    }
    let mut panels: BTreeMap<Vec<u64>, BTreeMap<String, SweepCurve>> = BTreeMap::new();
    for ((c, rest, x), (runs, held)) in counts {
        let (lo, hi) = clopper_pearson(held, runs, confidence)?;
        let curve = panels
            .entry(rest)
            .or_default()
            .entry(c.clone())
            .or_insert_with(|| SweepCurve {
                style: LineStyle::of(&c),
                x: Vec::new(),
                runs: Vec::new(),
                held: Vec::new(),
                lo: Vec::new(),
                hi: Vec::new(),
            });
        curve.x.push(f64::from_bits(x));
        curve.runs.push(runs);
        curve.held.push(held);
        curve.lo.push(lo);
        curve.hi.push(hi);
    }
    let others: Vec<&str> = axes.iter().skip(1).map(|&i| names[i].as_str()).collect();
    let panels = panels
        .into_iter()
        .map(|(rest, mut curves)| SweepPanel {
            title: others
                .iter()
                .zip(&rest)
                .map(|(k, v)| format!("{k} = {}", f64::from_bits(*v)))
                .collect::<Vec<_>>()
                .join(", "),
            curves: order.iter().filter_map(|c| curves.remove(c)).collect(),
        })
        .collect();
    Ok(Some(SweepView {
        key: axes.first().map(|&i| names[i].clone()),
        confidence,
        panels,
    }))
}

/// The folders at or under `dir` that hold traces or a sweep, by name.
fn folders(dir: &Path) -> Result<Vec<PathBuf>> {
    let io = |source| Error::Read {
        path: dir.to_path_buf(),
        source,
    };
    let holds = |d: &Path| -> Result<bool> {
        Ok(std::fs::read_dir(d).map_err(io)?.flatten().any(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n == "sweep.csv" || trace_controller(&n).is_some()
        }))
    };
    if holds(dir)? {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)?.flatten() {
        let p = e.path();
        if p.is_dir() && holds(&p)? {
            found.push(p);
        }
    }
    found.sort();
    if found.is_empty() {
        return Err(Error::input(
            format!("folder {}", dir.display()),
            "holds no trace_<controller>.csv or sweep.csv, nor a scenario folder that does \
             (run `twip run`, `twip paper` or `twip sweep` first)",
        ));
    }
    Ok(found)
}

/// The page of one folder: its runs (if it has traces) and its sweep (if it has one).
///
/// # Errors
/// As [`read_view`] and [`read_sweep`].
pub fn folder_view(dir: &Path, robot: Option<&Params>) -> Result<ScenarioView> {
    let sweep = read_sweep(dir)?;
    let has_traces = std::fs::read_dir(dir).is_ok_and(|d| {
        d.flatten()
            .any(|e| trace_controller(&e.file_name().to_string_lossy()).is_some())
    });
    let mut view = if has_traces || sweep.is_none() {
        read_view(dir, robot)?
    } else {
        ScenarioView::empty(&folder_name(dir))
    };
    view.sweep = sweep;
    Ok(view)
}

/// Writes `dir/view.html`, the page of the scenario folder `dir` (its runs, and its sweep if
/// it has one), drawn with `robot`, as `twip run --view` and `twip paper --plots` do with the
/// scenario's plant. Returns its path.
///
/// # Errors
/// As [`folder_view`] and [`write_page`].
pub fn write_scenario_page(dir: &Path, robot: Option<&Params>) -> Result<PathBuf> {
    let _inputs = crate::io::atomic::InputScope::open();
    let view = folder_view(dir, robot)?;
    let path = dir.join(PAGE);
    write_page(
        &path,
        &format!("twip view: {}", view.name),
        std::slice::from_ref(&view),
    )?;
    Ok(path)
}

/// `twip view DIR`: the page of every folder at or under `dir` with traces or a sweep,
/// written to `out` (default `dir/view.html`), which may not be one of the files read.
/// Returns the path written.
///
/// # Errors
/// As [`folder_view`] and [`write_page`]; [`Error::InvalidInput`] when no folder holds traces
/// or a sweep; [`Error::Output`] (`--out`) for an output that is an input or whose folder does
/// not exist.
pub fn view_dir(dir: &Path, out: Option<&Path>, robot: Option<&Params>) -> Result<PathBuf> {
    let _inputs = crate::io::atomic::InputScope::open();
    let dirs = folders(dir)?;
    let path = out.map_or_else(|| dir.join(PAGE), Path::to_path_buf);
    let mut inputs = Vec::new();
    for d in &dirs {
        let entries = std::fs::read_dir(d).map_err(|source| Error::Read {
            path: d.clone(),
            source,
        })?;
        inputs.extend(
            entries
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "csv" || x == "json")),
        );
    }
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    check_output(&path, "out", &inputs)?;
    let views = dirs
        .iter()
        .map(|d| folder_view(d, robot))
        .collect::<Result<Vec<_>>>()?;
    let title = views
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    write_page(&path, &format!("twip view: {title}"), &views)?;
    Ok(path)
}
