//! `twip sweep merge`: the shards of a sweep put back together. Their manifests must agree
//! (the same scenario text, by SHA-256, and the same sweep) and cover every point exactly once;
//! the rows are merged in point order and the summary recomputed from them, never averaged
//! from the shards' summaries. The result is byte for byte what the unsharded run writes.

use std::path::{Path, PathBuf};

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::io::csv::RecordWriter;
use crate::study::sweep::job::{Manifest, PointSet, SweepReport, shard_files};
use crate::study::sweep::runner::{RowFacts, SummaryAcc};
use crate::study::sweep::table::write_summary_csv;

/// The manifests in `dir` (`sweep*.json`), with their paths.
fn manifests_in(dir: &Path) -> Result<Vec<(PathBuf, Manifest)>> {
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Read {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut found = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("sweep") && name.ends_with(".json") {
            let path = e.path();
            let text = std::fs::read_to_string(&path).map_err(|source| Error::Read {
                path: path.clone(),
                source,
            })?;
            let m: Manifest = serde_json::from_str(&text).map_err(|e| Error::Scenario {
                path: path.clone(),
                message: format!("not a sweep manifest: {e}"),
            })?;
            found.push((path, m));
        }
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(found)
}

/// A shard's rows, read one point at a time.
struct ShardRows {
    reader: csv::StringRecordsIntoIter<std::fs::File>,
    path: PathBuf,
    next: Option<csv::StringRecord>,
}

impl ShardRows {
    fn advance(&mut self) -> Result<()> {
        self.next = match self.reader.next() {
            None => None,
            Some(r) => Some(r.map_err(|source| Error::Csv {
                path: self.path.clone(),
                source,
            })?),
        };
        Ok(())
    }
}

/// The column `name` of `header`.
fn column(header: &csv::StringRecord, name: &str, path: &Path) -> Result<usize> {
    header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| Error::Scenario {
            path: path.to_path_buf(),
            message: format!("has no `{name}` column"),
        })
}

/// Merges the shards found in `dirs` (each a `<out>/<scenario>/` folder of `twip sweep
/// --shard`) into `out/<scenario>/sweep.csv`, `sweep_summary.csv` and `sweep.json`.
///
/// # Errors
/// [`Error::InvalidInput`] (`sweep merge`) when the manifests disagree, a point is missing or
/// run twice, or a shard's rows do not match its manifest; read and write errors.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepReport> {
    let bad = |why: String| Error::input("sweep merge", why);
    let mut shards = Vec::new();
    for d in dirs {
        shards.extend(manifests_in(d)?);
    }
    let Some((first_path, first)) = shards.first().cloned() else {
        return Err(bad(format!(
            "no sweep manifests (sweep*.json) in {}",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    // One sweep: the same scenario, spec and partition.
    for (p, m) in &shards {
        if m.scenario_sha256 != first.scenario_sha256 {
            return Err(bad(format!(
                "{} is of another scenario text than {} (SHA-256 {} vs {})",
                p.display(),
                first_path.display(),
                m.scenario_sha256,
                first.scenario_sha256
            )));
        }
        if m.spec != first.spec || m.total_points != first.total_points {
            return Err(bad(format!(
                "{} is of another sweep than {}",
                p.display(),
                first_path.display()
            )));
        }
        if m.shard_count != first.shard_count {
            return Err(bad(format!(
                "{} is shard {} of {}, {} of {}: shards of two partitions",
                p.display(),
                m.shard_index,
                m.shard_count,
                first.shard_index,
                first.shard_count
            )));
        }
        let expected = PointSet {
            first: m.shard_index,
            stride: m.shard_count,
            count: (m.shard_index..m.total_points)
                .step_by(m.shard_count.max(1))
                .count(),
        };
        if m.points != expected {
            return Err(bad(format!(
                "{}: its points are not those of its shard",
                p.display()
            )));
        }
    }
    // Every shard exactly once.
    let n = first.shard_count;
    let mut seen = vec![None::<PathBuf>; n];
    for (p, m) in &shards {
        if let Some(other) = &seen[m.shard_index] {
            return Err(bad(format!(
                "shard {} of {n} is given twice ({} and {})",
                m.shard_index,
                other.display(),
                p.display()
            )));
        }
        seen[m.shard_index] = Some(p.clone());
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(i, _)| i.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(bad(format!(
            "shards {} of {n} are missing: points would be left out",
            missing.join(", ")
        )));
    }
    // Open every shard's rows.
    let mut readers = Vec::new();
    let mut header: Option<csv::StringRecord> = None;
    for (p, m) in &shards {
        let path = p.with_file_name(&m.rows);
        let mut r = csv::Reader::from_path(&path).map_err(|source| Error::Csv {
            path: path.clone(),
            source,
        })?;
        let h = r
            .headers()
            .map_err(|source| Error::Csv {
                path: path.clone(),
                source,
            })?
            .clone();
        if header.as_ref().is_some_and(|first| *first != h) {
            return Err(bad(format!("{} has other columns", path.display())));
        }
        header = Some(h);
        let mut rows = ShardRows {
            reader: r.into_records(),
            path,
            next: None,
        };
        rows.advance()?;
        readers.push(rows);
    }
    let header = header.unwrap_or_default();
    let hp = &readers[0].path.clone();
    let [
        c_point,
        c_ctrl,
        c_holds,
        c_outcome,
        c_fall,
        c_i1,
        c_i3,
        c_i5,
    ] = [
        "point",
        "controller",
        "holds",
        "outcome",
        "fall_t",
        "itae_x1",
        "itae_x3",
        "itae_x5",
    ]
    .map(|name| column(&header, name, hp));
    let (c_point, c_ctrl, c_holds, c_outcome, c_fall) =
        (c_point?, c_ctrl?, c_holds?, c_outcome?, c_fall?);
    let itae = [c_i1?, c_i3?, c_i5?];
    let dir = out.join(&first.scenario);
    std::fs::create_dir_all(&dir).map_err(|source| Error::Create {
        path: dir.clone(),
        source,
    })?;
    let (rows_name, summary_name, manifest_name) = shard_files(0, 1);
    let rows_path = dir.join(&rows_name);
    let header_cells: Vec<String> = header.iter().map(String::from).collect();
    let mut writer = RecordWriter::create(&rows_path, &header_cells)?;
    let mut acc = SummaryAcc::default();
    let point_of = |r: &csv::StringRecord, path: &Path| -> Result<usize> {
        r.get(c_point)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| Error::Scenario {
                path: path.to_path_buf(),
                message: "a row without a point index".into(),
            })
    };
    let mut expect = 0usize;
    let mut rows = 0usize;
    loop {
        // The shard holding the smallest next point.
        let mut best: Option<(usize, usize)> = None;
        for (i, r) in readers.iter().enumerate() {
            if let Some(rec) = &r.next {
                let p = point_of(rec, &r.path)?;
                if best.is_none_or(|(_, bp)| p < bp) {
                    best = Some((i, p));
                }
            }
        }
        let Some((i, p)) = best else {
            break;
        };
        if p != expect {
            return Err(bad(format!(
                "point {expect} is missing from the rows (the next is {p}, in {})",
                readers[i].path.display()
            )));
        }
        // All rows of this point (its controllers), from that shard.
        while let Some(rec) = readers[i].next.take() {
            if point_of(&rec, &readers[i].path)? != p {
                readers[i].next = Some(rec);
                break;
            }
            let cell = |c: usize| rec.get(c).unwrap_or("");
            let controller = ControllerKind::from_name(cell(c_ctrl))?;
            let itae_sum: f64 = itae
                .iter()
                .map(|&c| cell(c).parse::<f64>().unwrap_or(f64::NAN))
                .sum();
            acc.push_facts(&RowFacts {
                point: p,
                controller,
                holds: cell(c_holds) == "true",
                completed: cell(c_outcome) == "completed",
                itae_sum,
                fall_t: cell(c_fall).parse().ok(),
            });
            writer.write(rec.iter())?;
            rows += 1;
            readers[i].advance()?;
        }
        expect = p + 1;
    }
    if expect != first.total_points {
        return Err(bad(format!(
            "the rows end at point {expect} of {}",
            first.total_points
        )));
    }
    writer.finish()?;
    let summaries = acc.finish(first.spec.confidence)?;
    let samples = first.spec.monte_carlo.as_ref().map(|m| m.0);
    let summary_path = dir.join(summary_name);
    write_summary_csv(&summary_path, &summaries, samples)?;
    let merged = Manifest {
        shard_index: 0,
        shard_count: 1,
        points: PointSet {
            first: 0,
            stride: 1,
            count: first.total_points,
        },
        rows: rows_name,
        ..first.clone()
    };
    let manifest_path = dir.join(manifest_name);
    write_text(
        &manifest_path,
        &(serde_json::to_string_pretty(&merged)? + "\n"),
    )?;
    Ok(SweepReport {
        points: first.total_points,
        runs: rows,
        controllers: summaries.len(),
        summaries,
        samples,
        written: vec![rows_path, summary_path, manifest_path],
        ..SweepReport::default()
    })
}
