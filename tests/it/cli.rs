//! The `twip` binary, run as a user runs it.

use std::path::{Path, PathBuf};

use crate::common::{stderr, stdout, twip};

#[test]
fn paper_prints_the_tables_and_writes_them() {
    let dir = temp_dir("paper");
    let o = twip(&["paper", "--out", "res"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "Table 2",
        "Table 3",
        "Table 4",
        "| ITSE | ISMC | 0.060 |",
        "Claims",
        "fell at t =",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let csv = std::fs::read_to_string(dir.join("res/paper_tables.csv")).expect("csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("table,scenario,index,controller,output,paper,ours,ratio")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 36);
    assert!(
        rows.iter()
            .any(|r| r.starts_with("4,parameter,itse,state_feedback,x1,0.64,fell,"))
    );
    assert!(
        rows.iter()
            .any(|r| r.starts_with("2,continuous,itae,ismc,x1,1.3,1.0"))
    );
    assert!(dir.join("res/paper_tables.md").exists());
    assert!(dir.join("res/continuous/trace_ismc.csv").exists());
    // Nothing temporary is left behind.
    let leftovers: Vec<_> = walk(&dir.join("res"))
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn run_writes_traces_that_read_back_exactly() {
    let dir = temp_dir("run");
    let short = config("constant.toml").replace("t_end = 50.0", "t_end = 12.0");
    std::fs::write(dir.join("short.toml"), short).expect("write");
    let o = twip(&["run", "short.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("constant") && stdout(&o).contains("completed"));
    let trace = std::fs::read_to_string(dir.join("o/constant/trace_ismc.csv")).expect("trace");
    let mut lines = trace.lines();
    assert_eq!(
        lines.next(),
        Some("t,x1,x2,x3,x4,x5,x6,xhat1,xhat2,xhat3,xhat4,xhat5,xhat6,u_l,u_r,d_l,d_r,s1,s2")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 12_001, "every step from 0 to 12 s");
    // The first row is the initial state, time is k·dt, the disturbance switches on at 10 s.
    assert_eq!(&rows[0][..7], &[0.0, 0.1, 0.0, 0.2, 0.0, 0.3, 0.0]);
    assert_eq!(rows[10_000][0], 10.0);
    assert_eq!((rows[9_999][15], rows[10_000][15]), (0.0, 0.3));
    // Floats read back to the values the library computes.
    let scenario = twip::scenario::Scenario::load(&dir.join("short.toml")).expect("valid");
    let mut samples = Vec::new();
    scenario
        .run(twip::ismc::ControllerKind::Ismc, &mut samples)
        .expect("runs");
    let row = twip::io::trace::trace_row(&samples[7_777]);
    assert_eq!(rows[7_777], row.to_vec());
    let indices = std::fs::read_to_string(dir.join("o/constant/indices.csv")).expect("indices");
    assert!(indices.starts_with("scenario,controller,output,outcome,itse,itae,ise,iae,settling_time,peak_torque,effort,chattering,hf_share\n"));
    assert_eq!(indices.lines().count(), 7);

    // --every 10 keeps every tenth sample.
    let o = twip(
        &["run", "short.toml", "--out", "o10", "--every", "10"],
        &dir,
    );
    assert!(o.status.success());
    let n = std::fs::read_to_string(dir.join("o10/constant/trace_state_feedback.csv"))
        .expect("trace")
        .lines()
        .count();
    assert_eq!(n, 1 + 1_201);
}

#[test]
fn design_prints_text_and_json() {
    let dir = temp_dir("design");
    let o = twip(&["design"], &dir);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(
        text.contains("-63.115812") && text.contains("controllability rank = 6"),
        "{text}"
    );
    let o = twip(&["design", "--json"], &dir);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    for key in [
        "a",
        "b",
        "k",
        "l1",
        "aq",
        "g",
        "eigenvalues",
        "placed_poles",
        "ctrb_rank",
        "obsv_rank",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert_eq!(v["ctrb_rank"], 6);
    let k00 = v["k"][0][0].as_f64().expect("number");
    assert!((k00 - -11.603467).abs() < 1e-6);
    assert_eq!(v["placed_poles"].as_array().expect("list").len(), 6);
}

/// Runs a bad scenario into a folder holding an earlier result; the command must fail with one
/// message naming the file and `needle`, and leave the folder exactly as it was.
fn refused(name: &str, text: &str, needles: &[&str]) {
    let dir = temp_dir(name);
    std::fs::create_dir_all(dir.join("o/constant")).expect("dir");
    std::fs::write(dir.join("o/constant/indices.csv"), "earlier").expect("write");
    std::fs::write(dir.join("good.toml"), config("constant.toml")).expect("write");
    std::fs::write(dir.join("bad.toml"), text).expect("write");
    let o = twip(&["run", "good.toml", "bad.toml", "--out", "o"], &dir);
    let err = stderr(&o);
    println!("{name}: {err}");
    assert!(!o.status.success());
    assert!(err.starts_with("twip: error: bad.toml"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{name}: missing {n:?} in {err}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("o/constant/indices.csv")).expect("kept"),
        "earlier"
    );
    assert_eq!(walk(&dir.join("o")).len(), 1, "nothing else written");
}

#[test]
fn bad_input_is_one_clear_message_and_writes_nothing() {
    let good = config("constant.toml");
    refused(
        "syntax",
        &good.replace("mu = 2.0", "mu = = 2.0"),
        &["line", "column"],
    );
    refused(
        "unknown",
        &good.replace("mu = 2.0", "mu = 2.0\nmuu = 1.0"),
        &["muu", "delta"],
    );
    refused(
        "nan",
        &good.replace("delta = 0.1 ", "delta = nan "),
        &["design.delta"],
    );
    refused(
        "mass",
        &good.replace("m_b = 45.0", "m_b = -45.0"),
        &["plant.m_b"],
    );
    refused(
        "poles",
        &good.replace("[-3.0, -0.5], [-1.5", "[-3.0, -0.7], [-1.5"),
        &["design", "conjugate"],
    );
    refused(
        "x0",
        &good.replace("x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]", "x0 = [0.1, 0.0]"),
        &["simulation.x0"],
    );
    refused(
        "term",
        &good.replace("amplitude = 0.3        # [N m]", "amplitude = inf"),
        &["disturbance.left[0].amplitude"],
    );
    refused(
        "dt",
        &good.replace("dt = 0.001", "dt = 0.0007"),
        &["simulation.t_end", "whole number"],
    );
    let dir = temp_dir("missing");
    let o = twip(&["run", "nope.toml"], &dir);
    assert!(!o.status.success());
    assert!(
        stderr(&o).starts_with("twip: error: nope.toml"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("out").exists());
}

#[test]
fn a_falling_run_is_a_result() {
    let dir = temp_dir("fall");
    let text = config("parameter.toml").replace("scale = 1.45", "scale = 1.8");
    std::fs::write(dir.join("p.toml"), text).expect("write");
    let o = twip(&["run", "p.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("fell at t ="), "{}", stdout(&o));
    let trace =
        std::fs::read_to_string(dir.join("o/parameter/trace_state_feedback.csv")).expect("trace");
    assert!(!trace.contains("NaN") && !trace.contains("inf"));
    let last: Vec<f64> = trace
        .lines()
        .last()
        .expect("row")
        .split(',')
        .map(|v| v.parse().expect("num"))
        .collect();
    assert!(
        last[3].abs() >= std::f64::consts::FRAC_PI_2,
        "drawn up to the fall"
    );
}

#[test]
fn help_on_every_command() {
    let dir = temp_dir("help");
    for cmd in [
        &["--help"][..],
        &["run", "--help"],
        &["paper", "--help"],
        &["design", "--help"],
    ] {
        let o = twip(cmd, &dir);
        assert!(
            o.status.success() && stdout(&o).contains("Usage"),
            "{cmd:?}"
        );
    }
}

#[test]
fn paper_with_plots_writes_figures_and_a_report() {
    let dir = temp_dir("plots");
    let o = twip(&["paper", "--plots", "--every", "10", "--out", "p"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig5_estimation_errors.svg",
        "fig7_continuous.svg",
        "fig9_parameter.svg",
        "report.md",
        "paper_table4_edge.csv",
    ] {
        assert!(dir.join("p").join(f).exists(), "{f}");
    }
    // Each scenario's animated page, linked from the report.
    let report = std::fs::read_to_string(dir.join("p/report.md")).expect("report");
    for s in ["regulation", "continuous", "constant", "parameter"] {
        let page = format!("{s}/view.html");
        assert!(dir.join("p").join(&page).is_file(), "{page}");
        assert!(report.contains(&format!("- [{page}]({page})")), "{report}");
    }
    let o = twip(&["plot", "nothing-here"], &dir);
    assert!(!o.status.success());
    assert!(
        stderr(&o).starts_with("twip: error: nothing-here"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn sweep_shards_add_up_to_the_whole_sweep() {
    let dir = temp_dir("sweep");
    let text = config("parameter.toml").replace("t_end = 50.0", "t_end = 6.0");
    std::fs::write(dir.join("p.toml"), text).expect("write");
    let base = [
        "sweep",
        "p.toml",
        "--monte-carlo",
        "9",
        "--spread",
        "uniform:0.2",
        "--seed",
        "5",
        "--out",
    ];
    let o = twip(&[&base[..], &["all"]].concat(), &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("holds in"), "{}", stdout(&o));
    let whole = std::fs::read_to_string(dir.join("all/parameter/sweep.csv")).expect("csv");
    let summary =
        std::fs::read_to_string(dir.join("all/parameter/sweep_summary.csv")).expect("summary");
    assert!(
        summary.starts_with("controller,runs,held,share_held,ci_low,ci_high,confidence,fell,"),
        "{summary}"
    );
    assert_eq!(summary.lines().count(), 3);
    let mut rows: Vec<String> = Vec::new();
    for k in 0..3 {
        let shard = format!("{k}/3");
        let o = twip(&[&base[..], &["parts", "--shard", &shard]].concat(), &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        let part =
            std::fs::read_to_string(dir.join(format!("parts/parameter/sweep_shard{k}of3.csv")))
                .expect("csv");
        assert_eq!(part.lines().next(), whole.lines().next(), "same header");
        rows.extend(part.lines().skip(1).map(str::to_string));
    }
    let key = |r: &String| {
        r.split(',')
            .next()
            .and_then(|v| v.parse::<usize>().ok())
            .expect("point")
    };
    rows.sort_by_key(key);
    let mut sorted_whole: Vec<String> = whole.lines().skip(1).map(str::to_string).collect();
    sorted_whole.sort_by_key(key);
    assert_eq!(rows, sorted_whole);
    assert_eq!(rows.len(), 18);
    // Bad sweep input is one clear message.
    let o = twip(&["sweep", "p.toml", "--set", "design.mu=1:2"], &dir);
    assert!(
        !o.status.success() && stderr(&o).contains("START:STOP:N"),
        "{}",
        stderr(&o)
    );
    let o = twip(
        &[
            "sweep",
            "p.toml",
            "--find-limit",
            "variation.scale",
            "--from",
            "1.0",
            "--to",
            "1.45",
            "--controllers",
            "state_feedback",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // With a 6 s horizon "holds" means settled within 6 s, so the edge is lower than at 50 s.
    assert!(
        stdout(&o).contains("state_feedback holds to variation.scale = 1.2"),
        "{}",
        stdout(&o)
    );
}

/// A fresh temporary folder for one test of this module.
fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("cli", name)
}

/// A shipped scenario file's text.
fn config(name: &str) -> String {
    crate::common::shipped(name)
}
