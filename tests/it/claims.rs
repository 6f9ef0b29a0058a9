//! Results a user can stake a claim on: a merge that verifies what it merges, no run counted
//! twice, statistical statements only where they hold, sizes refused before anything is
//! allocated, errors that blame what the user wrote, divergence kept apart from a fall, flags
//! that would be ignored refused, and limits that say when holding is not monotone. Each
//! case, tried on an earlier `main`, exited 0 or said something false; each is checked through
//! the binary and, where the library can be reached, through the library too.

use std::path::{Path, PathBuf};
use std::process::Output;

use sha2::{Digest, Sha256};
use twip::Error;
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{
    Axis, Criterion, LimitSpec, Shard, Spread, SweepSpec, Verify, find_limit, merge,
    merge_verified, run_points, run_sweep,
};

use crate::common::{edited, shipped, stderr, stdout, twip};

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("claims", name)
}

/// The parameter scenario cut to 3 s (so a sweep of it takes milliseconds), as `p.toml`.
fn short_parameter(dir: &Path) -> PathBuf {
    let text = edited(&shipped("parameter.toml"), "t_end = 50.0", "t_end = 3.0");
    let p = dir.join("p.toml");
    std::fs::write(&p, text).expect("write");
    p
}

const SWEEP: [&str; 7] = [
    "--monte-carlo",
    "12",
    "--spread",
    "uniform:0.3",
    "--seed",
    "42",
    "--controllers=ismc,state_feedback",
];

/// Runs the 12-sample sweep in 3 shards under `dir/s/tK` and whole under `dir/u`.
fn shards(dir: &Path) {
    short_parameter(dir);
    for k in 0..3 {
        let shard = format!("{k}/3");
        let out = format!("s/t{k}");
        let mut args = vec!["sweep", "p.toml"];
        args.extend(SWEEP);
        args.extend(["--shard", &shard, "--out", &out]);
        let o = twip(&args, dir);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    let mut args = vec!["sweep", "p.toml"];
    args.extend(SWEEP);
    args.extend(["--out", "u"]);
    let o = twip(&args, dir);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

fn shard_dirs(dir: &Path) -> Vec<PathBuf> {
    (0..3)
        .map(|k| dir.join(format!("s/t{k}/parameter")))
        .collect()
}

fn merge_cli(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep", "merge"];
    let names: Vec<String> = (0..3).map(|k| format!("s/t{k}/parameter")).collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", "m"]);
    args.extend(extra);
    twip(&args, dir)
}

fn rows_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("s/t{k}/parameter/sweep_shard{k}of3.csv"))
}

fn manifest_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("s/t{k}/parameter/sweep_shard{k}of3.json"))
}

/// Edits shard `k`'s rows with `f` (on its lines).
fn edit_rows(dir: &Path, k: usize, f: impl FnOnce(&mut Vec<String>)) {
    let p = rows_path(dir, k);
    let mut lines: Vec<String> = std::fs::read_to_string(&p)
        .expect("rows")
        .lines()
        .map(String::from)
        .collect();
    f(&mut lines);
    std::fs::write(&p, lines.join("\n") + "\n").expect("write");
}

/// Rewrites shard `k`'s manifest with `f`.
fn edit_manifest(dir: &Path, k: usize, f: impl FnOnce(&mut serde_json::Value)) {
    let p = manifest_path(dir, k);
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).expect("manifest")).expect("json");
    f(&mut m);
    std::fs::write(&p, serde_json::to_string_pretty(&m).expect("json")).expect("write");
}

/// Makes shard `k`'s manifest agree with its (edited) rows: what an adversary who knows the
/// format would do.
fn rehash(dir: &Path, k: usize) {
    let bytes = std::fs::read(rows_path(dir, k)).expect("rows");
    let digest: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let count = bytes.iter().filter(|&&b| b == b'\n').count() - 1;
    edit_manifest(dir, k, |m| {
        m["rows_sha256"] = digest.into();
        m["rows_count"] = count.into();
    });
}

/// The first row of shard `k` with a fall, edited to a completed run that holds.
fn fell_to_completed(lines: &mut [String]) {
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    let (o, h) = (col("outcome"), col("holds"));
    let row = lines
        .iter_mut()
        .skip(1)
        .find(|l| l.contains("fell at"))
        .expect("a row that fell");
    let mut cells: Vec<String> = row.split(',').map(String::from).collect();
    cells[o] = "completed".into();
    cells[h] = "true".into();
    *row = cells.join(",");
}

// 1. Merge verifies what it merges.

#[test]
fn merge_refuses_edited_rows_naming_the_file_at_fault() {
    let dir = temp_dir("edited");
    shards(&dir);
    let pristine: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(rows_path(&dir, k)).expect("rows"))
        .collect();
    let restore = |dir: &Path| {
        for (k, b) in pristine.iter().enumerate() {
            std::fs::write(rows_path(dir, k), b).expect("restore");
        }
    };
    type Edit = fn(&mut Vec<String>);
    let edits: [(&str, usize, Edit); 3] = [
        ("a row deleted", 1, |l| {
            l.remove(3);
        }),
        ("fell edited to completed,true", 0, |l| fell_to_completed(l)),
        ("relabelled as lqr", 2, |l| {
            for r in l.iter_mut().skip(1) {
                *r = r.replace(",ismc,", ",lqr,");
            }
        }),
    ];
    for rehashed in [false, true] {
        for (what, k, f) in &edits {
            restore(&dir);
            let before = std::fs::read(manifest_path(&dir, *k)).expect("manifest");
            edit_rows(&dir, *k, f);
            if rehashed {
                rehash(&dir, *k);
            }
            let o = merge_cli(&dir, &[]);
            let bad = format!("sweep_shard{k}of3.csv");
            println!(
                "{what} (manifest rehashed: {rehashed}): exit {} — {}",
                code(&o),
                stderr(&o).trim()
            );
            assert_eq!(code(&o), 65, "{what}: {}", stderr(&o));
            assert!(stderr(&o).contains(&bad), "{what}: {}", stderr(&o));
            for other in (0..3).filter(|j| j != k) {
                assert!(!stderr(&o).contains(&format!("sweep_shard{other}of3.csv")));
            }
            let lib = merge(&shard_dirs(&dir), &dir.join("lib"));
            assert!(
                matches!(&lib, Err(e) if e.to_string().contains(&bad)),
                "{lib:?}"
            );
            assert!(!dir.join("m").join("parameter").join("sweep.csv").exists());
            std::fs::write(manifest_path(&dir, *k), before).expect("restore manifest");
        }
    }
    restore(&dir);
    let o = merge_cli(&dir, &[]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

#[test]
fn merge_refuses_a_seed_edited_in_every_manifest() {
    let dir = temp_dir("seed");
    shards(&dir);
    for k in 0..3 {
        edit_manifest(&dir, k, |m| m["spec"]["monte_carlo"][2] = 99.into());
    }
    let o = merge_cli(&dir, &[]);
    println!("seed 42 -> 99 in every manifest: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(
        stderr(&o).contains("under the manifest's seed"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn verify_reruns_points_and_catches_a_consistently_edited_set() {
    let dir = temp_dir("verify");
    shards(&dir);
    // A clean set verifies, and the merged files are the unsharded run's, byte for byte.
    let o = merge_cli(&dir, &["--verify", "5", "--verify-seed", "3"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let chosen = Verify { points: 5, seed: 3 }.choose(12);
    let listed: Vec<String> = chosen.iter().map(usize::to_string).collect();
    assert!(
        stdout(&o).contains(&format!("--verify-seed 3 ({})", listed.join(", "))),
        "{}",
        stdout(&o)
    );
    for f in ["sweep.csv", "sweep_summary.csv", "sweep.json"] {
        let merged = std::fs::read(dir.join("m/parameter").join(f)).expect("merged");
        let whole = std::fs::read(dir.join("u/parameter").join(f)).expect("whole");
        assert!(merged == whole, "{f} differs from the unsharded run");
    }
    // A result cell edited and the manifest made to agree: the row is self-consistent, so
    // only a rerun can tell.
    std::fs::remove_dir_all(dir.join("m")).expect("clean");
    edit_rows(&dir, 1, |l| {
        let header: Vec<&str> = l[0].split(',').collect();
        let c = header.iter().position(|h| *h == "itse_x1").expect("column");
        let mut cells: Vec<String> = l[1].split(',').map(String::from).collect();
        cells[c] = "0.000123".into();
        l[1] = cells.join(",");
    });
    rehash(&dir, 1);
    let plain = merge_cli(&dir, &[]);
    assert_eq!(code(&plain), 0, "a merge alone cannot see it");
    std::fs::remove_dir_all(dir.join("m")).expect("clean");
    let o = merge_cli(&dir, &["--verify", "12", "--verify-seed", "1"]);
    println!("edited itse_x1 of point 1: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(
        stderr(&o).contains("point 1 (ismc)")
            && stderr(&o).contains("itse_x1")
            && stderr(&o).contains("sweep_shard1of3.csv"),
        "{}",
        stderr(&o)
    );
    assert!(
        !dir.join("m/parameter/sweep.csv").exists(),
        "a set that fails its verification is not put in place"
    );
    // The library: the same refusal.
    let lib = merge_verified(
        &shard_dirs(&dir),
        &dir.join("lib"),
        Some(Verify {
            points: 12,
            seed: 1,
        }),
    );
    assert!(matches!(lib, Err(Error::InvalidInput { ref what, .. }) if what == "verify"));
}

#[test]
fn merge_into_an_input_folder_and_missing_shard_files_are_refused() {
    let dir = temp_dir("inputs");
    shards(&dir);
    let names: Vec<String> = (0..3).map(|k| format!("s/t{k}/parameter")).collect();
    let mut args = vec!["sweep", "merge"];
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", "s/t0"]);
    let o = twip(&args, &dir);
    println!("into an input folder: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("is the input folder"), "{}", stderr(&o));
    assert!(!dir.join("s/t0/parameter/sweep.csv").exists());
    // A shard's rows file gone: exit 66, naming it.
    let rows = rows_path(&dir, 2);
    let kept = std::fs::read(&rows).expect("rows");
    std::fs::remove_file(&rows).expect("remove");
    let o = merge_cli(&dir, &[]);
    println!(
        "rows file missing: exit {} — {}",
        code(&o),
        stderr(&o).trim()
    );
    assert_eq!(code(&o), 66);
    assert!(stderr(&o).contains("sweep_shard2of3.csv"));
    std::fs::write(&rows, kept).expect("restore");
    // A whole shard not given: exit 66, naming it.
    let o = twip(
        &[
            "sweep",
            "merge",
            "s/t0/parameter",
            "s/t1/parameter",
            "--out",
            "m",
        ],
        &dir,
    );
    assert_eq!(code(&o), 66, "{}", stderr(&o));
    assert!(stderr(&o).contains("shard(s) 2 of 3"), "{}", stderr(&o));
    let lib = merge(&shard_dirs(&dir)[..2], &dir.join("lib"));
    assert!(matches!(lib, Err(Error::MissingInput { .. })), "{lib:?}");
}

// 2. No double counting.

#[test]
fn a_controller_or_a_key_given_twice_is_refused() {
    let dir = temp_dir("twice");
    short_parameter(&dir);
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--monte-carlo",
            "4",
            "--controllers",
            "ismc,ismc",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("ismc,ismc: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("--controllers") && stderr(&o).contains("`ismc` is listed twice"));
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--set",
            "variation.scale=1.0",
            "--set",
            "variation.scale=1.2",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("--set twice: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("`variation.scale` is given twice"));
    assert!(!dir.join("o").exists(), "nothing was written");
    // The library refuses both too.
    let base = Scenario::load(&dir.join("p.toml")).expect("scenario");
    let mut spec =
        SweepSpec::default().with_controllers(vec![ControllerKind::Ismc, ControllerKind::Ismc]);
    assert!(run_sweep(&base, &spec, &|_, _| {}).is_err());
    spec.controllers = None;
    spec.axes = vec![
        Axis::parse("variation.scale=1.0").expect("axis"),
        Axis::parse("variation.scale=1.2").expect("axis"),
    ];
    assert!(run_sweep(&base, &spec, &|_, _| {}).is_err());
}

// 3. Statistical statements only where they hold.

#[test]
fn a_shard_never_states_the_bound_for_its_own_n_and_the_merge_does() {
    let dir = temp_dir("certify");
    short_parameter(&dir);
    for k in 0..2 {
        let (shard, out) = (format!("{k}/2"), format!("c/t{k}"));
        let o = twip(
            &[
                "sweep",
                "p.toml",
                "--certify",
                "0.2,0.1",
                "--controllers",
                "ismc",
                "--shard",
                &shard,
                "--out",
                &out,
            ],
            &dir,
        );
        println!("shard {k}/2:\n{}", stdout(&o));
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        assert!(!stdout(&o).contains("Chernoff–Hoeffding, N ="));
        assert!(
            stdout(&o).contains("needs all N = 38 samples; this shard ran 19"),
            "{}",
            stdout(&o)
        );
    }
    let o = twip(
        &[
            "sweep",
            "merge",
            "c/t0/parameter",
            "c/t1/parameter",
            "--out",
            "c/m",
        ],
        &dir,
    );
    println!("merged:\n{}", stdout(&o));
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // ln(2/0.1)/(2·0.2²) = 37.4: N = 38, the whole set.
    assert!(
        stdout(&o).contains("(Chernoff–Hoeffding, N = 38 ≥ ln(2/δ)/(2ε²))"),
        "{}",
        stdout(&o)
    );
}

// 4. Sizes refused before anything is allocated.

#[test]
fn huge_or_malformed_axis_counts_are_refused_before_allocating() {
    let dir = temp_dir("sizes");
    short_parameter(&dir);
    for n in ["100000000000", "1e11", "-3", "0", "2.5"] {
        let set = format!("variation.scale=1:2:{n}");
        let o = twip(&["sweep", "p.toml", "--set", &set, "--out", "o"], &dir);
        println!("{set}: exit {} — {}", code(&o), stderr(&o).trim());
        assert_eq!(code(&o), 65, "{}", stderr(&o));
        assert!(
            stderr(&o).contains("N must be a positive integer at most 100000000"),
            "{}",
            stderr(&o)
        );
    }
    // Two axes each under the cap whose grid is not: refused with the count and the cap,
    // before either list is built.
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--set",
            "variation.scale=1:2:90000000",
            "--set",
            "plant.m_b=1:2:90000000",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("grid: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(
        stderr(&o).contains("90000000 × 90000000 values")
            && stderr(&o).contains("cap of 100000000"),
        "{}",
        stderr(&o)
    );
    let lib = Axis::parse_all(
        &[
            "variation.scale=1:2:90000000".to_string(),
            "plant.m_b=1:2:90000000".to_string(),
        ],
        1,
        1,
    );
    assert!(lib.is_err());
}

// 5. Errors blame what the user wrote.

#[test]
fn an_override_error_names_the_flag_and_the_key_not_a_rewritten_line() {
    let dir = temp_dir("blame");
    let hw = shipped("hardware.toml");
    std::fs::write(dir.join("h.toml"), &hw).expect("write");
    for (flag, args) in [
        ("--set", vec!["--set", "simulation.max_steps=1.5"]),
        ("--set", vec!["--set", "plant.m_b=-1"]),
        ("--max-steps", vec!["--max-steps", "1"]),
        (
            "--find-limit",
            vec![
                "--find-limit",
                "simulation.dt",
                "--from",
                "0.001",
                "--to=-1",
            ],
        ),
    ] {
        let mut all = vec!["sweep", "h.toml"];
        all.extend(&args);
        all.extend(["--out", "o"]);
        let o = twip(&all, &dir);
        let e = stderr(&o);
        println!("{args:?}: exit {} — {}", code(&o), e.trim());
        if flag == "--max-steps" {
            // One step is a valid value: nothing to blame.
            continue;
        }
        assert_eq!(code(&o), 65, "{e}");
        assert!(e.contains(flag), "{e}");
        assert!(
            !e.contains(" | ") && !e.contains("line "),
            "quotes a line the user never wrote: {e}"
        );
    }
    // A key that cannot be perturbed is refused before anything runs, saying so.
    let o = twip(
        &[
            "sweep",
            "h.toml",
            "--monte-carlo",
            "3",
            "--perturb",
            "sampling.period",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("--perturb sampling.period: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("cannot be perturbed"), "{}", stderr(&o));
    // A perturbed value the scenario refuses: the perturbation is blamed, with its sample.
    let text = edited(&shipped("constant.toml"), "t_end = 50.0", "t_end = 1.0");
    std::fs::write(dir.join("c.toml"), text).expect("write");
    let o = twip(
        &[
            "sweep",
            "c.toml",
            "--monte-carlo",
            "40",
            "--spread",
            "uniform:0.9",
            "--perturb",
            "disturbance.left[0].stop",
            "--out",
            "o",
        ],
        &dir,
    );
    let e = stderr(&o);
    println!("perturbed stop below start: {}", e.trim());
    assert_eq!(code(&o), 65, "{e}");
    assert!(
        e.contains("--perturb disturbance.left[0].stop")
            && e.contains("the perturbation produced this value (sample"),
        "{e}"
    );
}

// 6. Diverged is not fell.

#[test]
fn a_diverged_sweep_counts_divergence_apart_and_exits_3() {
    let dir = temp_dir("diverged");
    short_parameter(&dir);
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--set",
            "simulation.x0[0]=0.1,1e306",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("{}", stdout(&o));
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    let summary = std::fs::read_to_string(dir.join("o/parameter/sweep_summary.csv")).expect("csv");
    let mut lines = summary.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c[col("diverged")], "1", "{l}");
        assert_eq!(c[col("fell")], "0", "{l}");
    }
    let rows = std::fs::read_to_string(dir.join("o/parameter/sweep.csv")).expect("csv");
    let mut lines = rows.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    let mut seen = 0;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        if c[col("outcome")].starts_with("diverged") {
            assert_eq!(c[col("t_end")], c[col("fall_t")], "{l}");
            seen += 1;
        }
    }
    assert_eq!(seen, 2);
    // The library's summary.
    let base = Scenario::load(&dir.join("p.toml")).expect("scenario");
    let spec =
        SweepSpec::default().with_axes(vec![Axis::parse("simulation.x0[0]=1e306").expect("axis")]);
    let rows = run_sweep(&base, &spec, &|_, _| {}).expect("runs");
    let s = twip::sweep::summarize(&rows);
    assert!(s.iter().all(|s| s.diverged == 1 && s.fell == 0), "{s:?}");
}

// 7. Flags that would be ignored are refused or explained.

#[test]
fn flags_that_would_be_ignored_are_refused_or_explained() {
    let dir = temp_dir("flags");
    short_parameter(&dir);
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--find-limit",
            "variation.scale",
            "--shard",
            "0/2",
            "--out",
            "o",
        ],
        &dir,
    );
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let o = twip(&["sweep", "p.toml", "--perturb", "m_b", "--out", "o"], &dir);
    println!("--perturb alone: {}", stderr(&o).trim());
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("--monte-carlo"));
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--set",
            "variation.scale=1:1.1:8",
            "--shard",
            "9/10",
            "--out",
            "o",
        ],
        &dir,
    );
    println!("9/10 of 8: {}", stdout(&o).trim());
    assert_eq!(code(&o), 0);
    assert!(stdout(&o).contains("shard 9 of 10 is empty: the sweep has 8 points"));
    assert!(!stdout(&o).contains("0 controller(s)"));
    // Slurm variables that disagree.
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |name: &str| {
            pairs
                .iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    };
    let cases: [(&[(&str, &str)], &str); 3] = [
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "16"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
            ],
            "SLURM_ARRAY_TASK_COUNT = 16 disagrees",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_STEP", "0"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
            ],
            "SLURM_ARRAY_TASK_STEP = 0",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "9"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
            ],
            "SLURM_ARRAY_TASK_ID = 9 is above SLURM_ARRAY_TASK_MAX = 7",
        ),
    ];
    for (vars, says) in cases {
        let e = Shard::from_env(&env(vars), None).expect_err("refused");
        println!("{vars:?}: {e}");
        assert!(e.to_string().contains(says), "{e}");
    }
    let ok = Shard::from_env(
        &env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]),
        None,
    )
    .expect("a consistent array");
    assert_eq!(ok.0, Shard { index: 2, count: 4 });
}

// 8. A limit that is not monotone says so.

#[test]
fn a_limit_whose_holding_is_not_monotone_says_so() {
    let dir = temp_dir("monotone");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let args = [
        "sweep",
        "h.toml",
        "--find-limit",
        "sampling.period",
        "--from",
        "0.004",
        "--to",
        "0.2",
        "--criterion",
        "upright",
        "--controllers",
        "state_feedback",
        "--out",
        "o",
    ];
    let o = twip(&args, &dir);
    println!("{}", stdout(&o));
    assert_eq!(code(&o), 4, "{}", stderr(&o));
    assert!(stdout(&o).contains("NOT MONOTONE"), "{}", stdout(&o));
    let mut allowed = args.to_vec();
    allowed.push("--allow-non-monotone");
    assert_eq!(code(&twip(&allowed, &dir)), 0);
    // The library: the contradicting points are real (rerun alone, each does the opposite
    // of what the limit says), and the checks are the same at one thread and at four.
    let base = Scenario::load(&dir.join("h.toml")).expect("scenario");
    let find = || {
        find_limit(
            &base,
            &LimitSpec::new(
                ControllerKind::StateFeedback,
                "sampling.period",
                (0.004, 0.2),
                1e-3,
            )
            .with_criterion(Criterion::Upright),
        )
        .expect("limit")
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(find);
    let four = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .expect("pool")
        .install(find);
    assert_eq!(one, four);
    assert!(!one.is_monotone());
    let twip::sweep::LimitFinding::Edge { holds, .. } = one.finding else {
        panic!("an edge: {one}");
    };
    for &(v, held) in &one.contradictions {
        let s = twip::sweep::with_overrides(&base, &[("sampling.period".into(), v)]).expect("s");
        let run = s.run(ControllerKind::StateFeedback, &mut ()).expect("run");
        assert_eq!(run.outcome.completed(), held, "at {v}");
        assert_eq!(
            held,
            v > holds,
            "a contradiction is on the wrong side at {v}"
        );
    }
    // A monotone edge has no contradictions.
    let reg = Scenario::from_toml(
        &edited(&shipped("regulation.toml"), "t_end = 50.0", "t_end = 20.0"),
        Path::new("r.toml"),
    )
    .expect("scenario");
    let limit = find_limit(
        &reg,
        &LimitSpec::new(
            ControllerKind::StateFeedback,
            "variation.scale",
            (1.0, 2.0),
            1e-2,
        ),
    )
    .expect("limit");
    println!("{limit}: {} checks", limit.checks.len());
    assert!(limit.is_monotone() && limit.checks.len() >= 8, "{limit}");
}

// Rerunning points alone gives the sweep's own rows (what --verify relies on).

#[test]
fn any_point_rerun_alone_gives_the_sweeps_row() {
    let dir = temp_dir("points");
    let base = Scenario::load(&short_parameter(&dir)).expect("scenario");
    let spec = SweepSpec::monte_carlo(5, Spread::Uniform(0.3), 42)
        .with_axes(vec![Axis::parse("variation.scale=1.0,1.3").expect("axis")])
        .with_controllers(vec![ControllerKind::Ismc, ControllerKind::StateFeedback]);
    let all = run_sweep(&base, &spec, &|_, _| {}).expect("sweep");
    let picked = run_points(&base, &spec, &[7, 2]).expect("points");
    assert_eq!(picked.len(), 4);
    for r in &picked {
        let whole = all
            .iter()
            .find(|w| w.point == r.point && w.controller == r.controller)
            .expect("row");
        assert_eq!(whole, r);
    }
    assert!(run_points(&base, &spec, &[10]).is_err(), "past the end");
}

#[test]
fn axis_values_read_back_from_the_manifests_bit_for_bit() {
    // 0.9305308958112057 is one the JSON parser misread by one ulp without exact float
    // parsing: the merge then refused the set's own rows, and --verify reran another value.
    let dir = temp_dir("roundtrip");
    short_parameter(&dir);
    let set = "variation.scale=0.9305308958112057,1.1500000000000001";
    for k in 0..2 {
        let (shard, out) = (format!("{k}/2"), format!("s/t{k}"));
        let o = twip(
            &[
                "sweep", "p.toml", "--set", set, "--shard", &shard, "--out", &out,
            ],
            &dir,
        );
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    let o = twip(&["sweep", "p.toml", "--set", set, "--out", "u"], &dir);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = twip(
        &[
            "sweep",
            "merge",
            "s/t0/parameter",
            "s/t1/parameter",
            "--out",
            "m",
            "--verify",
            "2",
        ],
        &dir,
    );
    println!("{}{}", stdout(&o), stderr(&o));
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for f in ["sweep.csv", "sweep_summary.csv", "sweep.json"] {
        let merged = std::fs::read(dir.join("m/parameter").join(f)).expect("merged");
        let whole = std::fs::read(dir.join("u/parameter").join(f)).expect("whole");
        assert!(merged == whole, "{f} differs from the unsharded run");
    }
}
