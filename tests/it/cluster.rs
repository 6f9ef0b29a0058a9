//! Sweeps that answer robustness questions: key paths with list entries, Monte-Carlo
//! probabilities with their confidence, certified sample counts, and sweeps spread over a
//! batch system's array jobs and merged back byte for byte (docs/cluster.md runs the same
//! commands).

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

use twip::sweep::{Shard, chernoff_samples, clopper_pearson};

use crate::common::edited;
use crate::common::{shipped, stderr, stdout};

fn twip_env(args: &[&str], dir: &Path, env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_twip"));
    c.args(args).current_dir(dir);
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_STEP",
        "JOB_COMPLETION_INDEX",
        "TWIP_SHARD_COUNT",
        "AWS_BATCH_JOB_ARRAY_INDEX",
        "AWS_BATCH_JOB_ARRAY_SIZE",
    ] {
        c.env_remove(var);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the binary runs")
}

fn twip(args: &[&str], dir: &Path) -> Output {
    twip_env(args, dir, &[])
}

// Confidence.

/// P(X ≥ k) and P(X ≤ k) for X ~ Binomial(n, p), summed term by term in logs: an
/// independent computation of the tails the interval is defined by.
fn tails(n: u64, k: u64, p: f64) -> (f64, f64) {
    let ln_choose = |n: u64, j: u64| -> f64 {
        (1..=j)
            .map(|i| ((n - j + i) as f64).ln() - (i as f64).ln())
            .sum()
    };
    let term = |j: u64| {
        if p == 0.0 {
            return if j == 0 { 1.0 } else { 0.0 };
        }
        if p == 1.0 {
            return if j == n { 1.0 } else { 0.0 };
        }
        (ln_choose(n, j) + j as f64 * p.ln() + (n - j) as f64 * (1.0 - p).ln()).exp()
    };
    let upper: f64 = (k..=n).map(term).sum();
    let lower: f64 = (0..=k).map(term).sum();
    (upper, lower)
}

#[test]
fn clopper_pearson_meets_the_exact_binomial_tails() {
    let mut worst = 0.0f64;
    for conf in [0.90, 0.95, 0.99] {
        let half = (1.0 - conf) / 2.0;
        for n in 1..=25u64 {
            for k in 0..=n {
                let (lo, hi) = clopper_pearson(k as usize, n as usize, conf).expect("interval");
                assert!(lo <= k as f64 / n as f64 && k as f64 / n as f64 <= hi);
                if k > 0 {
                    let (at_least_k, _) = tails(n, k, lo);
                    worst = worst.max((at_least_k - half).abs());
                    assert!(
                        (at_least_k - half).abs() < 1e-9,
                        "n {n} k {k}: {at_least_k}"
                    );
                } else {
                    assert_eq!(lo, 0.0);
                }
                if k < n {
                    let (_, at_most_k) = tails(n, k, hi);
                    worst = worst.max((at_most_k - half).abs());
                    assert!((at_most_k - half).abs() < 1e-9, "n {n} k {k}: {at_most_k}");
                } else {
                    assert_eq!(hi, 1.0);
                }
            }
        }
    }
    println!("largest tail error over n ≤ 25, three confidences: {worst:.1e}");
}

#[test]
fn clopper_pearson_matches_published_values() {
    // 95 % intervals as tabulated (e.g. Brown, Cai and DasGupta, Statistical Science 16, 2001;
    // and any exact-binomial table), to the six digits printed there.
    let table = [
        (0, 10, 0.0, 0.308_497),
        (1, 10, 0.002_529, 0.445_016),
        (5, 10, 0.187_086, 0.812_914),
        (10, 10, 0.691_503, 1.0),
        (50, 100, 0.398_321, 0.601_679),
    ];
    for (k, n, lo, hi) in table {
        let (a, b) = clopper_pearson(k, n, 0.95).expect("interval");
        println!("{k}/{n}: [{a:.6}, {b:.6}] (table [{lo}, {hi}])");
        assert!((a - lo).abs() < 1e-6 && (b - hi).abs() < 1e-6, "{k}/{n}");
    }
}

#[test]
fn the_certified_sample_count_is_the_least_that_meets_the_bound() {
    for (eps, delta) in [(0.05, 0.01), (0.1, 0.05), (0.01, 0.001), (0.02, 0.1)] {
        let n = chernoff_samples(eps, delta).expect("count");
        let need = (2.0f64 / delta).ln() / (2.0 * eps * eps);
        println!("ε = {eps}, δ = {delta}: N = {n} (ln(2/δ)/(2ε²) = {need:.2})");
        assert!(n as f64 >= need && ((n - 1) as f64) < need);
    }
}

// Shards from the environment.

fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
    let map: HashMap<String, String> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    move |k| map.get(k).cloned()
}

#[test]
fn each_schedulers_array_index_is_read_and_made_zero_based() {
    type Case<'a> = (
        &'a [(&'a str, &'a str)],
        Option<usize>,
        (usize, usize),
        &'a str,
    );
    let cases: [Case<'_>; 6] = [
        // Slurm --array=1-8: IDs 1..8.
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "8"),
            ],
            None,
            (2, 8),
            "Slurm",
        ),
        // Slurm with COUNT given.
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "0"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            None,
            (0, 4),
            "Slurm",
        ),
        // Slurm --array=10-20:5: IDs 10, 15, 20.
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "20"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_MAX", "20"),
                ("SLURM_ARRAY_TASK_STEP", "5"),
            ],
            None,
            (2, 3),
            "Slurm",
        ),
        // Kubernetes: the count from the flag, or from the variable.
        (
            &[("JOB_COMPLETION_INDEX", "5")],
            Some(6),
            (5, 6),
            "Kubernetes",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "0"), ("TWIP_SHARD_COUNT", "2")],
            None,
            (0, 2),
            "Kubernetes",
        ),
        // AWS Batch.
        (
            &[
                ("AWS_BATCH_JOB_ARRAY_INDEX", "7"),
                ("AWS_BATCH_JOB_ARRAY_SIZE", "10"),
            ],
            None,
            (7, 10),
            "AWS Batch",
        ),
    ];
    for (vars, count, (k, n), source) in cases {
        let (shard, from) = Shard::from_env(&env_of(vars), count).expect("a shard");
        println!(
            "{vars:?} → shard {} of {} ({from})",
            shard.index, shard.count
        );
        assert_eq!((shard.index, shard.count, from), (k, n, source));
    }
    let refused: [(&[(&str, &str)], &str); 5] = [
        (&[], "no array-job index"),
        (&[("JOB_COMPLETION_INDEX", "1")], "`shard_count`"),
        (&[("SLURM_ARRAY_TASK_ID", "4")], "SLURM_ARRAY_TASK_COUNT"),
        (
            &[
                ("AWS_BATCH_JOB_ARRAY_INDEX", "3"),
                ("AWS_BATCH_JOB_ARRAY_SIZE", "3"),
            ],
            "below",
        ),
        (&[("AWS_BATCH_JOB_ARRAY_INDEX", "x")], "not a whole number"),
    ];
    for (vars, needle) in refused {
        let err = Shard::from_env(&env_of(vars), None)
            .expect_err("refused")
            .to_string();
        println!("{vars:?} → {err}");
        assert!(err.contains(needle), "{err}");
    }
}

// Sharded, merged, and equal to the whole.

/// A Monte-Carlo sweep of the parameter scenario at +30 %, 12 samples, 6 s.
fn mc_scenario(dir: &Path) {
    let text = edited(&shipped("parameter.toml"), "t_end = 50.0", "t_end = 6.0");
    let text = edited(&text, "scale = 1.45", "scale = 1.3");
    std::fs::write(dir.join("p.toml"), text).expect("write");
}

const MC: [&str; 8] = [
    "--monte-carlo",
    "12",
    "--spread",
    "uniform:0.15",
    "--seed",
    "7",
    "--perturb",
    "m_b,l,i2",
];

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"))
}

#[test]
fn sharded_by_each_scheduler_and_merged_equals_the_whole_byte_for_byte() {
    let dir = temp_dir("merge");
    mc_scenario(&dir);
    let sweep = |out: &str, extra: &[&str], env: &[(&str, &str)]| {
        let args: Vec<&str> = ["sweep", "p.toml"]
            .iter()
            .copied()
            .chain(MC)
            .chain(extra.iter().copied())
            .chain(["--out", out])
            .collect();
        let o = twip_env(&args, &dir, env);
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    let whole = sweep("whole", &[], &[("RAYON_NUM_THREADS", "2")]);
    println!("{}", stdout(&whole));
    assert!(
        stdout(&whole).contains("95 % interval"),
        "{}",
        stdout(&whole)
    );
    // The same on one thread.
    sweep("one", &[], &[("RAYON_NUM_THREADS", "1")]);
    assert_eq!(
        read(&dir, "whole/parameter/sweep.csv"),
        read(&dir, "one/parameter/sweep.csv")
    );
    // Slurm --array=1-3, Kubernetes completions 3, AWS Batch size 3: each shard from its
    // environment, then merged.
    type Tasks<'a> = Vec<Vec<(&'a str, String)>>;
    let schedulers: [(&str, Tasks<'_>); 3] = [
        (
            "slurm",
            (1..=3)
                .map(|id| {
                    vec![
                        ("SLURM_ARRAY_TASK_ID", id.to_string()),
                        ("SLURM_ARRAY_TASK_MIN", "1".into()),
                        ("SLURM_ARRAY_TASK_MAX", "3".into()),
                    ]
                })
                .collect(),
        ),
        (
            "k8s",
            (0..3)
                .map(|i| {
                    vec![
                        ("JOB_COMPLETION_INDEX", i.to_string()),
                        ("TWIP_SHARD_COUNT", "3".into()),
                    ]
                })
                .collect(),
        ),
        (
            "aws",
            (0..3)
                .map(|i| {
                    vec![
                        ("AWS_BATCH_JOB_ARRAY_INDEX", i.to_string()),
                        ("AWS_BATCH_JOB_ARRAY_SIZE", "3".into()),
                    ]
                })
                .collect(),
        ),
    ];
    for (name, tasks) in schedulers {
        let mut folders = Vec::new();
        for (t, env) in tasks.iter().enumerate() {
            let out = format!("{name}{t}");
            let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (*k, v.as_str())).collect();
            sweep(&out, &["--shard", "auto"], &env);
            folders.push(format!("{out}/parameter"));
        }
        let mut args = vec!["sweep", "merge"];
        args.extend(folders.iter().map(String::as_str));
        let merged = format!("{name}-merged");
        args.extend(["--out", &merged]);
        let o = twip(&args, &dir);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        for f in ["sweep.csv", "sweep_summary.csv"] {
            assert_eq!(
                read(&dir, &format!("{merged}/parameter/{f}")),
                read(&dir, &format!("whole/parameter/{f}")),
                "{name}: the merged {f} is the whole run's"
            );
        }
        println!("{name}: 3 shards merged, sweep.csv and sweep_summary.csv equal the whole run's");
    }
    // A gap, a duplicate and a foreign shard are refused.
    let o = twip(
        &[
            "sweep",
            "merge",
            "aws0/parameter",
            "aws2/parameter",
            "--out",
            "m",
        ],
        &dir,
    );
    assert!(
        !o.status.success() && stderr(&o).contains("missing"),
        "{}",
        stderr(&o)
    );
    let o = twip(
        &[
            "sweep",
            "merge",
            "aws0/parameter",
            "aws1/parameter",
            "aws1/parameter",
            "aws2/parameter",
            "--out",
            "m",
        ],
        &dir,
    );
    assert!(
        !o.status.success() && stderr(&o).contains("twice"),
        "{}",
        stderr(&o)
    );
    std::fs::write(
        dir.join("p.toml"),
        edited(
            &std::fs::read_to_string(dir.join("p.toml")).expect("read"),
            "t_end = 6.0",
            "t_end = 5.0",
        ),
    )
    .expect("write");
    sweep("other", &["--shard", "1/3"], &[]);
    let o = twip(
        &[
            "sweep",
            "merge",
            "aws0/parameter",
            "other/parameter",
            "aws2/parameter",
            "--out",
            "m",
        ],
        &dir,
    );
    assert!(
        !o.status.success() && stderr(&o).contains("another scenario"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn the_summary_carries_intervals_and_the_worst_sample_reruns_alone() {
    let dir = temp_dir("summary");
    mc_scenario(&dir);
    let mut args = vec!["sweep", "p.toml"];
    args.extend(MC);
    args.extend(["--confidence", "0.9", "--out", "s"]);
    let o = twip(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary =
        std::fs::read_to_string(dir.join("s/parameter/sweep_summary.csv")).expect("summary");
    println!("{summary}");
    let mut lines = summary.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let (runs, held): (usize, usize) = (
            cells[col("runs")].parse().expect("runs"),
            cells[col("held")].parse().expect("held"),
        );
        let (lo, hi) = clopper_pearson(held, runs, 0.9).expect("interval");
        assert_eq!(cells[col("ci_low")].parse::<f64>().expect("lo"), lo);
        assert_eq!(cells[col("ci_high")].parse::<f64>().expect("hi"), hi);
        assert_eq!(cells[col("confidence")], "0.9");
        // The worst sample, rerun alone (as shard I of N with N the sample count), gives the
        // same row.
        let sample = cells[col("worst_sample")];
        if sample.is_empty() {
            continue;
        }
        let controller = cells[col("controller")];
        let shard = format!("{sample}/12");
        let mut alone = vec!["sweep", "p.toml"];
        alone.extend(MC);
        alone.extend([
            "--controllers",
            controller,
            "--shard",
            &shard,
            "--out",
            "alone",
        ]);
        let o = twip(&alone, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        let rows = std::fs::read_to_string(
            dir.join(format!("alone/parameter/sweep_shard{sample}of12.csv")),
        )
        .expect("rows");
        let whole = std::fs::read_to_string(dir.join("s/parameter/sweep.csv")).expect("rows");
        let row = rows.lines().nth(1).expect("one row");
        assert!(whole.lines().any(|l| l == row), "{row}");
        println!("{controller}: worst sample {sample} reruns alone to the same row");
    }
}

#[test]
fn certify_draws_the_bounds_count_and_says_what_it_means() {
    let dir = temp_dir("certify");
    mc_scenario(&dir);
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--certify",
            "0.1,0.05",
            "--spread",
            "uniform:0.1",
            "--controllers",
            "state_feedback",
            "--out",
            "c",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    println!("{text}");
    let n = chernoff_samples(0.1, 0.05).expect("count");
    assert_eq!(n, 185);
    assert!(text.contains(&format!("{n} points")), "{text}");
    assert!(
        text.contains("with confidence 0.9500") && text.contains("within ε = 0.1"),
        "{text}"
    );
    let o = twip(&["sweep", "p.toml", "--certify", "0.1", "--out", "c"], &dir);
    assert_eq!(o.status.code(), Some(65), "{}", stderr(&o));
    let o = twip(
        &["sweep", "p.toml", "--certify", "2,0.05", "--out", "c"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(65), "{}", stderr(&o));
}

// Key paths.

#[test]
fn list_entries_are_swept_bisected_and_perturbed_by_path() {
    let dir = temp_dir("paths");
    let text = edited(&shipped("continuous.toml"), "t_end = 50.0", "t_end = 20.0");
    std::fs::write(dir.join("c.toml"), text).expect("write");
    // A grid over a list entry.
    let o = twip(
        &[
            "sweep",
            "c.toml",
            "--set",
            "disturbance.left[0].amplitude=0.3,3.0",
            "--set",
            "simulation.x0[2]=0.1,0.2",
            "--out",
            "g",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("g/continuous/sweep.csv")).expect("csv");
    assert!(
        csv.starts_with("point,disturbance.left[0].amplitude,simulation.x0[2],"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 1 + 4 * 2);
    // The limit of the disturbance amplitude, in one command.
    let o = twip(
        &[
            "sweep",
            "c.toml",
            "--find-limit",
            "disturbance.left[0].amplitude",
            "--from",
            "0.3",
            "--to",
            "30",
            "--tolerance",
            "0.05",
            "--controllers",
            "ismc",
        ],
        &dir,
    );
    println!("{}", stdout(&o));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("ismc holds to disturbance.left[0].amplitude = "),
        "{}",
        stdout(&o)
    );
    // A list entry perturbed by Monte-Carlo samples: its factor is a column, and runs differ.
    let hw = edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 3.0");
    std::fs::write(dir.join("h.toml"), hw).expect("write");
    let o = twip(
        &[
            "sweep",
            "h.toml",
            "--monte-carlo",
            "4",
            "--perturb",
            "sensor.noise[1],actuator.torque_limit",
            "--spread",
            "uniform:0.5",
            "--controllers",
            "state_feedback",
            "--out",
            "mc",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("mc/hardware/sweep.csv")).expect("csv");
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    println!("{}", csv.lines().next().unwrap_or(""));
    assert!(
        header.contains(&"factor_sensor.noise[1]")
            && header.contains(&"factor_actuator.torque_limit")
    );
    assert!(
        !header.contains(&"factor_m_b"),
        "only the keys are perturbed"
    );
    let itse: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(
                    header
                        .iter()
                        .position(|h| *h == "itse_x3")
                        .expect("itse_x3"),
                )
                .unwrap_or("")
        })
        .collect();
    assert!(itse.windows(2).all(|w| w[0] != w[1]), "{itse:?}");
    // A key the file does not write cannot be perturbed, and says so.
    let o = twip(
        &[
            "sweep",
            "h.toml",
            "--monte-carlo",
            "2",
            "--perturb",
            "design.mu",
            "--out",
            "mc",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(65), "{}", stderr(&o));
    assert!(stderr(&o).contains("not written"), "{}", stderr(&o));
}

/// A fresh temporary folder for one test of this module.
fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("cluster", name)
}
