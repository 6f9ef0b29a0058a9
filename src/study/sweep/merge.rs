//! `twip sweep merge`: the shards of a sweep put back together, and checked on the way.
//!
//! The manifests must agree (the same scenario text, by SHA-256, and the same sweep) and
//! cover every point exactly once. Each shard's rows must be the bytes its manifest recorded
//! (count and SHA-256), and each row must be one the sweep can have made: its point and
//! controller in the shard's order, its grid values and Monte-Carlo factors those of its point
//! under the recorded seed, and its outcome, fall time and `holds` consistent with each
//! other. The rows are merged in point order and the summary recomputed from them, never
//! averaged from the shards' summaries; the result is byte for byte what the unsharded run
//! writes. With `verify`, points drawn at random are rerun from the recorded scenario and
//! must give the merged rows bit for bit: that catches a set whose files were all edited
//! consistently, since every point is reproducible alone.

use std::path::{Path, PathBuf};

use rand::SeedableRng;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::io::csv::RecordWriter;
use crate::io::digest::{sha256_file, sha256_hex};
use crate::plant::params::ParamMask;
use crate::study::scenario::Scenario;
use crate::study::sweep::draw::{MonteCarlo, Spread};
use crate::study::sweep::job::{
    MANIFEST_FORMAT, Manifest, PointSet, SpecRecord, SweepReport, shard_files,
};
use crate::study::sweep::runner::run_points;
use crate::study::sweep::shard::Shard;
use crate::study::sweep::spec::{Axis, SweepSpec};
use crate::study::sweep::summary::{RowFacts, SummaryAcc};
use crate::study::sweep::table::{csv_header, csv_record, write_summary_csv};
use crate::study::sweep::verify::{Columns, expected_prefix, row_fault};

/// Points drawn at random from a merged sweep and rerun: how many, and the seed of the draw
/// (printed, so the same check can be repeated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verify {
    /// How many points (all of them when the sweep has fewer).
    pub points: usize,
    /// The seed of the draw.
    pub seed: u64,
}

impl Verify {
    /// `points` points drawn with a seed taken from the clock and the process id (an
    /// adversary cannot know which points will be rerun).
    #[must_use]
    pub fn fresh(points: usize) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Verify {
            points,
            seed: nanos ^ u64::from(std::process::id()).rotate_left(32),
        }
    }

    /// The points drawn from a sweep of `total` points, in increasing order.
    #[must_use]
    pub fn choose(self, total: usize) -> Vec<usize> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let mut v = rand::seq::index::sample(&mut rng, total, self.points.min(total)).into_vec();
        v.sort_unstable();
        v
    }
}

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
            let text = crate::io::input::read_text(&path)?;
            let value: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| Error::Scenario {
                    path: path.clone(),
                    message: format!("not a sweep manifest: {e}"),
                })?;
            let format = value.get("format").and_then(serde_json::Value::as_u64);
            if format != Some(u64::from(MANIFEST_FORMAT)) {
                return Err(Error::Scenario {
                    path: path.clone(),
                    message: format!(
                        "a sweep manifest of format {}, not {MANIFEST_FORMAT}: rerun its shard \
                         with this twip (format 2 records the rows' digest that a merge checks)",
                        format.map_or("unknown".into(), |f| f.to_string())
                    ),
                });
            }
            let m: Manifest = serde_json::from_value(value).map_err(|e| Error::Scenario {
                path: path.clone(),
                message: format!("not a sweep manifest: {e}"),
            })?;
            found.push((path, m));
        }
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(found)
}

/// The sweep a manifest records, rebuilt (without a shard: the whole sweep).
///
/// # Errors
/// [`Error::Scenario`] naming `path` when a controller, spread or parameter name is not one
/// this twip knows.
pub fn spec_of(record: &SpecRecord, path: &Path) -> Result<SweepSpec> {
    let bad = |e: Error| Error::Scenario {
        path: path.to_path_buf(),
        message: format!("its sweep cannot be rebuilt: {e}"),
    };
    let controllers = record
        .controllers
        .iter()
        .map(|n| ControllerKind::from_name(n))
        .collect::<Result<Vec<_>>>()
        .map_err(bad)?;
    let monte_carlo = match &record.monte_carlo {
        None => None,
        Some((samples, spread, seed, names)) => Some(MonteCarlo {
            samples: *samples,
            spread: Spread::parse(spread).map_err(bad)?,
            seed: *seed,
            parameters: if names.is_empty() {
                ParamMask::NONE
            } else {
                ParamMask::from_names(names).map_err(bad)?
            },
        }),
    };
    Ok(SweepSpec {
        axes: record
            .axes
            .iter()
            .map(|(key, values)| Axis {
                key: key.clone(),
                values: values.clone(),
            })
            .collect(),
        monte_carlo,
        shard: Shard::all(),
        controllers: Some(controllers),
        perturb_keys: record.perturb_keys.clone(),
        custom: Vec::new(),
    })
}

/// Merges the shards found in `dirs` (each a `<out>/<scenario>/` folder of `twip sweep
/// --shard`) into `out/<scenario>/sweep.csv`, `sweep_summary.csv` and `sweep.json`.
///
/// # Errors
/// What differs between the sweeps of two manifests, key by key (`monte_carlo: [20, 1, …]
/// vs [50, 1, …]`), for the message that refuses to merge them.
fn spec_difference(a: &Manifest, b: &Manifest) -> String {
    let value = |m: &Manifest| serde_json::to_value(&m.spec).unwrap_or_default();
    let (va, vb) = (value(a), value(b));
    let mut diffs = Vec::new();
    if a.total_points != b.total_points {
        diffs.push(format!(
            "total_points: {} vs {}",
            a.total_points, b.total_points
        ));
    }
    if let (Some(oa), Some(ob)) = (va.as_object(), vb.as_object()) {
        for (k, x) in oa {
            let y = ob.get(k).unwrap_or(&serde_json::Value::Null);
            if x != y {
                diffs.push(format!("{k}: {x} vs {y}"));
            }
        }
        for (k, y) in ob {
            if !oa.contains_key(k) {
                diffs.push(format!("{k}: null vs {y}"));
            }
        }
    }
    if diffs.is_empty() {
        "their specs differ".into()
    } else {
        diffs.join("; ")
    }
}

/// As [`merge_verified`] without a verification.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepReport> {
    merge_verified(dirs, out, None)
}

/// [`merge`], and with `verify`, `verify.points` points drawn with `verify.seed` rerun from
/// the manifests' scenario text, each of whose rows must equal the merged one bit for bit.
/// Nothing is written unless every check passes.
///
/// # Errors
/// [`Error::InvalidInput`] (`sweep merge`, naming the file at fault) when the manifests
/// disagree, when a shard's rows are not the bytes its manifest recorded or not rows the sweep
/// can have made, or when the output folder is one of the inputs; [`Error::MissingInput`] for
/// a shard that is not there; [`Error::Read`] for a file that cannot be read (a rows file that
/// is gone); [`Error::InvalidInput`] (`--verify`) when a rerun point differs.
pub fn merge_verified(dirs: &[PathBuf], out: &Path, verify: Option<Verify>) -> Result<SweepReport> {
    let _inputs = crate::io::atomic::InputScope::open();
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
        if sha256_hex(&m.scenario_source) != m.scenario_sha256 {
            return Err(bad(format!(
                "{}: its scenario text does not have the SHA-256 it records",
                p.display()
            )));
        }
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
                "{} is of another sweep than {}: {}",
                p.display(),
                first_path.display(),
                spec_difference(m, &first)
            )));
        }
        if m.shard_count != first.shard_count || m.shard_index >= m.shard_count {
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
    let spec = spec_of(&first.spec, &first_path)?;
    // Each controller's name (as the rows write it) and kind, in the sweep's order.
    let controllers: Vec<(&str, ControllerKind)> = first
        .spec
        .controllers
        .iter()
        .map(String::as_str)
        .zip(spec.controllers.iter().flatten().copied())
        .collect();
    if crate::study::sweep::runner::checked_point_count(&spec) != Some(first.total_points as u128) {
        return Err(bad(format!(
            "{}: its sweep has {} points, not the {} it records",
            first_path.display(),
            crate::study::sweep::runner::point_count(&spec),
            first.total_points
        )));
    }
    // Every shard exactly once.
    let n = first.shard_count;
    let mut seen: Vec<Option<usize>> = vec![None; n];
    for (i, (p, m)) in shards.iter().enumerate() {
        if let Some(other) = seen[m.shard_index] {
            return Err(bad(format!(
                "shard {} of {n} is given twice ({} and {})",
                m.shard_index,
                shards[other].0.display(),
                p.display()
            )));
        }
        seen[m.shard_index] = Some(i);
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(i, _)| i.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Error::MissingInput {
            what: format!(
                "sweep merge: shard(s) {} of {n} are missing from {}: their points would be left out",
                missing.join(", "),
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    // The output folder must not be an input: the merged manifest would join the shards.
    let dir = out.join(&first.scenario);
    if let Some(d) = dir.canonicalize().ok().and_then(|target| {
        dirs.iter()
            .find(|d| d.canonicalize().is_ok_and(|c| c == target))
    }) {
        return Err(bad(format!(
            "the output folder {} is the input folder {}: merge into another folder",
            dir.display(),
            d.display()
        )));
    }
    // Each shard's rows are the bytes its manifest recorded.
    let by_index: Vec<&(PathBuf, Manifest)> = seen
        .iter()
        .map(|s| &shards[s.unwrap_or_default()])
        .collect();
    let header = csv_header(&spec);
    let mut readers = Vec::new();
    for (p, m) in &by_index {
        let path = p.with_file_name(&m.rows);
        let digest = sha256_file(&path)?;
        if digest != m.rows_sha256 {
            return Err(bad(format!(
                "{}: its bytes are not those its manifest {} records (SHA-256 {digest}, \
                 recorded {}): the rows were changed after the shard wrote them",
                path.display(),
                p.display(),
                m.rows_sha256
            )));
        }
        let file = crate::io::input::open(&path)?;
        let mut r = csv::Reader::from_reader(file);
        let h = r.headers().map_err(|source| Error::Csv {
            path: path.clone(),
            source,
        })?;
        if h.iter().ne(header.iter().map(String::as_str)) {
            return Err(bad(format!(
                "{}: its columns are not those of the sweep its manifest records",
                path.display()
            )));
        }
        readers.push((path, m.rows_count, r.into_records(), 0usize));
    }
    let cols = Columns::of(&header);
    let chosen = verify.map(|v| v.choose(first.total_points));
    // Removed again, if still empty, when the merge is refused from here on.
    let _made = crate::io::atomic::NewDir::create(&dir)?;
    let (rows_name, summary_name, manifest_name) = shard_files(0, 1);
    let rows_path = dir.join(&rows_name);
    let mut writer = RecordWriter::create(&rows_path, &header)?;
    let mut acc = SummaryAcc::default();
    let mut kept: Vec<(usize, csv::StringRecord)> = Vec::new();
    let mut next_chosen = chosen.as_deref().unwrap_or(&[]).iter().peekable();
    let mut rows = 0usize;
    for point in 0..first.total_points {
        let (path, promised, reader, read) = &mut readers[point % n];
        let prefix = expected_prefix(&spec, point)?;
        let keep = next_chosen.next_if_eq(&&point).is_some();
        for &(name, controller) in &controllers {
            let at = |why: String| bad(format!("{}, row {}: {why}", path.display(), *read + 1));
            let rec = match reader.next() {
                None => {
                    return Err(at(format!(
                        "the rows end, but point {point} ({name}) belongs to this shard (its \
                         manifest promises {promised} rows)"
                    )));
                }
                Some(r) => r.map_err(|source| Error::Csv {
                    path: path.clone(),
                    source,
                })?,
            };
            if let Some(why) = row_fault(&rec, &cols, &prefix, point, name) {
                return Err(at(why));
            }
            *read += 1;
            let cell = |c: usize| rec.get(c).unwrap_or("");
            acc.push_facts(&RowFacts {
                point,
                controller,
                holds: cell(cols.holds) == "true",
                completed: cell(cols.outcome) == "completed",
                diverged: cell(cols.outcome).starts_with("diverged"),
                itae_sum: cols
                    .itae
                    .iter()
                    .map(|&c| cell(c).parse::<f64>().unwrap_or(f64::NAN))
                    .sum(),
                fall_t: cell(cols.fall_t).parse().ok(),
            });
            writer.write(rec.iter())?;
            if keep {
                kept.push((point, rec));
            }
            rows += 1;
        }
    }
    for (path, promised, reader, read) in &mut readers {
        if reader.next().is_some() || *read != *promised {
            return Err(bad(format!(
                "{}: has rows past its shard's points (its manifest promises {promised} rows)",
                path.display()
            )));
        }
    }
    // Rerun the chosen points before anything is put in place.
    if let (Some(v), Some(points)) = (verify, &chosen) {
        check_reruns(&first, &spec, points, &kept, &header, n, &by_index, v)?;
    }
    let rows_sha256 = writer.finish()?;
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
        rows_count: rows,
        rows_sha256,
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
        certify: first.spec.certify,
        written: vec![rows_path, summary_path, manifest_path],
        shard: (0, 1),
        verified: verify.zip(chosen).map(|(v, p)| (v.seed, p)),
        ..SweepReport::default()
    })
}

/// Reruns `points` from the manifest's scenario and compares each row with the merged one.
#[allow(clippy::too_many_arguments)]
fn check_reruns(
    first: &Manifest,
    spec: &SweepSpec,
    points: &[usize],
    kept: &[(usize, csv::StringRecord)],
    header: &[String],
    n: usize,
    shards: &[&(PathBuf, Manifest)],
    v: Verify,
) -> Result<()> {
    let scenario = Scenario::from_toml(&first.scenario_source, Path::new(&first.scenario_origin))?;
    let rerun = run_points(&scenario, spec, points)?;
    for ((point, merged), row) in kept.iter().zip(&rerun) {
        let fresh = csv_record(spec, row);
        if let Some(i) =
            (0..header.len()).find(|&i| merged.get(i) != fresh.get(i).map(String::as_str))
        {
            let (p, m) = shards[point % n];
            return Err(Error::input(
                "verify",
                format!(
                    "point {point} ({}) rerun gives {} = `{}`, but the merged row, from {}, \
                     has `{}`: the set is not what its manifests say was run (draw seed {})",
                    row.controller.name(),
                    header[i],
                    fresh.get(i).map_or("", String::as_str),
                    p.with_file_name(&m.rows).display(),
                    merged.get(i).unwrap_or(""),
                    v.seed
                ),
            ));
        }
    }
    Ok(())
}
