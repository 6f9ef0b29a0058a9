//! `twip identify` on logs of robots whose parameters differ from Table 1, written by `twip run`
//! with `[excitation]` (examples/identify/robot.toml, the docs' chain): the fitted values near
//! the truth, the truth inside the 95 % intervals, the parameters a balancing log cannot see
//! reported so, and every bad log refused with exit 65 and nothing written.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use twip::scenario::Scenario;
use twip::study::identify::{FreeKey, IdentifySpec, Log, identify};

use crate::common::{Scratch, stderr, stdout, temp_dir, twip};

/// The truth of examples/identify/robot.toml.
const TRUTH: [(&str, f64); 5] = [
    ("plant.l", 0.16),
    ("plant.i2", 2.5),
    ("plant.j", 0.026),
    ("plant.i3", 1.35),
    ("sensor.bias[1]", 0.0065),
];

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/identify")
        .join(name)
}

/// A folder holding the 60 s experiment's trace (`o/robot/trace_ismc.csv`) and the same log
/// as a plain one-row-per-tick CSV (`log.csv`), made once.
fn experiment() -> &'static Path {
    static DIR: OnceLock<Scratch> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("identify", "experiment");
        let robot = example("robot.toml");
        let o = twip(&["run", robot.to_str().expect("utf-8"), "--out", "o"], &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        let trace = std::fs::read_to_string(dir.join("o/robot/trace_ismc.csv")).expect("trace");
        let mut lines = trace.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let cols: Vec<usize> = ["t", "y1", "y2", "y3", "cmd_l", "cmd_r"]
            .iter()
            .map(|n| header.iter().position(|h| h == n).expect(n))
            .collect();
        let mut log = String::from("t,y1,y2,y3,cmd_l,cmd_r\n");
        // Four steps of dt per tick at 250 Hz.
        for line in lines.step_by(4) {
            let cells: Vec<&str> = line.split(',').collect();
            let row: Vec<&str> = cols.iter().map(|&c| cells[c]).collect();
            log.push_str(&row.join(","));
            log.push('\n');
        }
        std::fs::write(dir.join("log.csv"), log).expect("log");
        dir
    })
}

/// `twip identify LOG --scenario guess.toml --free FREE --out robot.toml --json` in `dir`.
fn identify_json(dir: &Path, log: &Path, free: &str) -> Value {
    let guess = example("guess.toml");
    let o = twip(
        &[
            "identify",
            log.to_str().expect("utf-8"),
            "--scenario",
            guess.to_str().expect("utf-8"),
            "--free",
            free,
            "--out",
            "robot.toml",
            "--json",
        ],
        dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).expect("JSON")
}

#[test]
fn identify_recovers_the_robot_from_its_log_within_its_intervals() {
    let dir = temp_dir("identify", "recovers");
    let log = experiment().join("o/robot/trace_ismc.csv");
    let report = identify_json(&dir, &log, "l,i2,j,i3,sensor.bias[1]");
    let mut inside = 0;
    for (key, truth) in TRUTH {
        let p = &report["parameters"][key];
        let (value, low, high) = (
            p["value"].as_f64().expect("value"),
            p["low"].as_f64().expect("low"),
            p["high"].as_f64().expect("high"),
        );
        assert_eq!(p["identifiable"], Value::Bool(true), "{key}: {p}");
        let error = value - truth;
        let allowed = match key {
            "plant.j" => 0.10 * truth,
            "sensor.bias[1]" => 0.002,
            _ => 0.03 * truth,
        };
        println!("{key}: {value:.6} ({low:.6} … {high:.6}), truth {truth}");
        assert!(error.abs() <= allowed, "{key}: {value} against {truth}");
        assert!(low < value && value < high, "{key}: {p}");
        inside += usize::from(low <= truth && truth <= high);
    }
    assert!(inside >= 4, "the truth in {inside} of 5 intervals");
    for y in ["y1", "y2", "y3"] {
        let fit = report["fit"][y].as_f64().expect("fit");
        assert!(fit > 80.0 && fit <= 100.0, "{y}: fit {fit} %");
    }
    // The written robot runs, and carries the fitted values and the comment block.
    let text = std::fs::read_to_string(dir.join("robot.toml")).expect("robot");
    assert!(
        text.starts_with("# Identified by `twip identify`"),
        "{text}"
    );
    let robot = Scenario::from_toml(&text, Path::new("robot.toml")).expect("a scenario");
    let l = robot.plant.at(0.0).params().l;
    assert!(
        (l - report["parameters"]["plant.l"]["value"]
            .as_f64()
            .expect("l"))
        .abs()
            < 1e-5
    );
    let o = twip(&["run", "robot.toml", "--out", "run"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("completed"), "{}", stdout(&o));
}

#[test]
fn parameters_a_balancing_log_cannot_see_are_reported_not_identifiable() {
    let dir = temp_dir("identify", "unseen");
    let log = experiment().join("log.csv");
    let report = identify_json(&dir, &log, "l,i2,j,i3,sensor.bias[1],i1,j_v");
    let p = &report["parameters"];
    for key in ["plant.i1", "plant.j_v"] {
        assert_eq!(
            p[key]["identifiable"],
            Value::Bool(false),
            "{key}: {}",
            p[key]
        );
    }
    for (key, truth) in [("plant.l", 0.16), ("plant.i2", 2.5)] {
        let v = p[key]["value"].as_f64().expect("value");
        assert!((v - truth).abs() <= 0.05 * truth, "{key}: {v}");
    }
    // The yaw inertia at upright is what the log sees: I3 + 2·J_v (truth 1.35 + 0.08).
    let c = &p["plant.j_v"]["determined"];
    assert_eq!(c["combination"], "i3 + 2.000·j_v", "{c}");
    let (low, high) = (
        c["low"].as_f64().expect("low"),
        c["high"].as_f64().expect("high"),
    );
    assert!(low <= 1.43 && 1.43 <= high, "{c}");
    assert!(
        p["plant.i1"].get("determined").is_none(),
        "{}",
        p["plant.i1"]
    );
}

#[test]
fn the_delay_is_found_over_whole_steps_of_dt() {
    let dir = temp_dir("identify", "delay");
    // The robot's command takes three periods; the guess says one.
    let text = crate::common::edited(
        &std::fs::read_to_string(example("robot.toml")).expect("robot"),
        "delay = 0.004",
        "delay = 0.012",
    );
    let text = crate::common::edited(&text, "t_end = 60.0", "t_end = 20.0");
    std::fs::write(dir.join("slow.toml"), text).expect("write");
    let o = twip(&["run", "slow.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = identify_json(
        &dir,
        &dir.join("o/robot/trace_ismc.csv"),
        "l,i2,sampling.delay",
    );
    let d = &report["parameters"]["sampling.delay"];
    assert_eq!(d["value"].as_f64(), Some(0.012), "{d}");
    assert_eq!(d["initial"].as_f64(), Some(0.004), "{d}");
    let robot = std::fs::read_to_string(dir.join("robot.toml")).expect("robot");
    assert!(robot.contains("delay = 0.012"), "{robot}");
}

#[test]
fn bad_logs_and_keys_exit_65_name_the_line_and_write_nothing() {
    let dir = temp_dir("identify", "bad");
    let good = std::fs::read_to_string(experiment().join("log.csv")).expect("log");
    let lines: Vec<&str> = good.lines().collect();
    let with_line = |i: usize, text: &str| {
        let mut l = lines.clone();
        l[i] = text;
        l.join("\n") + "\n"
    };
    let short = lines[..200].join("\n") + "\n";
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "nan.csv",
            with_line(5, "0.016,0.0,nan,0.0,1.0,1.0"),
            "l",
            "line 6: y2 = NaN",
        ),
        (
            "text.csv",
            with_line(5, "0.016,0.0,abc,0.0,1.0,1.0"),
            "l",
            "line 6: y2 = `abc`",
        ),
        (
            "column.csv",
            good.replacen("cmd_r", "cmd_x", 1),
            "l",
            "no column `cmd_r`",
        ),
        (
            "back.csv",
            with_line(5, "0.008,0.0,0.0,0.0,1.0,1.0"),
            "l",
            "line 2: the segment from here has 4 rows",
        ),
        ("empty.csv", String::new(), "l", "empty"),
        (
            "header.csv",
            "t,y1,y2,y3,cmd_l,cmd_r\n".into(),
            "l",
            "no rows",
        ),
        ("short.csv", short, "l,i2", "too short to fit 2 key(s)"),
        ("key.csv", good.clone(), "l,height", "`height` is not a key"),
        (
            "twice.csv",
            good.clone(),
            "l,plant.l",
            "plant.l is named twice",
        ),
    ];
    for (name, text, free, expected) in cases {
        std::fs::write(dir.join(name), &text).expect("write");
        let guess = example("guess.toml");
        let o = twip(
            &[
                "identify",
                name,
                "--scenario",
                guess.to_str().expect("utf-8"),
                "--free",
                free,
                "--out",
                "robot.toml",
                "--plot",
                "fit.svg",
            ],
            &dir,
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(65), "{name}: {err}");
        assert!(err.contains(expected), "{name}: `{expected}` not in {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
        assert!(!dir.join("robot.toml").exists() && !dir.join("fit.svg").exists());
    }
}

#[test]
fn a_fit_out_of_budget_stops_with_budget_and_its_best() {
    use twip::study::stop::Stop;
    let log = Log::read(&experiment().join("log.csv"), 0.004).expect("log");
    let base = Scenario::load(&example("guess.toml")).expect("guess");
    let mut spec = IdentifySpec::new(FreeKey::parse_all(&["l", "i2", "j"]).expect("keys"));
    spec.max_evaluations = 1;
    let found = identify(&base, std::slice::from_ref(&log), &spec, &|_| {}).expect("a result");
    assert_eq!(found.stop, Stop::Budget);
    // The best so far moved off the guess, and the report says it is not an optimum.
    let l = found
        .estimates
        .iter()
        .find(|e| e.key == "plant.l")
        .expect("l");
    assert!(l.value.is_finite() && l.value != l.initial, "{l:?}");
    assert!(
        found.warnings.iter().any(|w| w.contains("stop: budget")),
        "{:?}",
        found.warnings
    );
    // Enough evaluations converge.
    spec.max_evaluations = 200;
    let found = identify(&base, std::slice::from_ref(&log), &spec, &|_| {}).expect("a fit");
    assert_eq!(found.stop, Stop::Converged);
    // The CLI: the JSON's `stop`, exit 5, the best written.
    let dir = temp_dir("identify", "budget");
    let guess = example("guess.toml");
    let log = experiment().join("log.csv");
    let o = twip(
        &[
            "identify",
            log.to_str().expect("utf-8"),
            "--scenario",
            guess.to_str().expect("utf-8"),
            "--free",
            "l,i2,j",
            "--out",
            "robot.toml",
            "--max-evaluations",
            "1",
            "--json",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    let report: Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(report["stop"], "budget");
    assert!(report["parameters"]["plant.l"]["value"].as_f64().is_some());
    assert!(stderr(&o).contains("stop: budget"), "{}", stderr(&o));
    assert!(dir.join("robot.toml").exists());
}

#[test]
fn an_output_that_is_an_input_is_refused_before_the_fit() {
    let dir = temp_dir("identify", "output");
    std::fs::copy(experiment().join("log.csv"), dir.join("log.csv")).expect("copy");
    let before = std::fs::read(dir.join("log.csv")).expect("read");
    let guess = example("guess.toml");
    let o = twip(
        &[
            "identify",
            "log.csv",
            "--scenario",
            guess.to_str().expect("utf-8"),
            "--free",
            "l",
            "--out",
            "./log.csv",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(73), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("log.csv")).expect("read"), before);
}

/// The README's chain, "From your robot's log to a flashed law", on the robot of
/// examples/identify: the experiment's log → `identify` from the guess → `tune` of the
/// identified robot (a small budget) → `export --format c`; then the tuned design, which was
/// tuned on the identified robot only, balances the true one. (The replay on the emulated
/// Cortex-M4F, the chain's last step, is examples/identify/chain.sh in .ci/firmware.sh.)
#[test]
fn the_docs_chain_runs_from_the_experiment_to_the_exported_law() {
    let dir = temp_dir("identify", "chain");
    let log = experiment().join("o/robot/trace_ismc.csv");
    let guess = example("guess.toml");
    let o = twip(
        &[
            "identify",
            log.to_str().expect("utf-8"),
            "--scenario",
            guess.to_str().expect("utf-8"),
            "--free",
            "l,i2,j,i3,sensor.bias[1]",
            "--out",
            "identified.toml",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twip(
        &[
            "tune",
            "identified.toml",
            "--controller",
            "ismc_antiwindup",
            "--budget",
            "100",
            "--samples",
            "5",
            "--out",
            "tuned.toml",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twip(
        &[
            "export",
            "tuned.toml",
            "--controller",
            "ismc_antiwindup",
            "--format",
            "c",
            "--out",
            "law.h",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let header = std::fs::read_to_string(dir.join("law.h")).expect("law.h");
    assert!(header.contains("twip_controller_update"), "{header}");

    // The tuned file is the identified robot with a tuned design.
    let table = |name: &str| -> toml::Table {
        toml::from_str(&std::fs::read_to_string(dir.join(name)).expect(name)).expect("TOML")
    };
    let identified = table("identified.toml");
    let mut tuned = table("tuned.toml");
    assert_eq!(tuned["plant"], identified["plant"]);
    assert!(tuned.contains_key("design"), "{tuned:?}");
    // The true robot (robot.toml's plant, bias and timing), balanced by the tuned design.
    let truth: toml::Table =
        toml::from_str(&std::fs::read_to_string(example("robot.toml")).expect("robot"))
            .expect("TOML");
    for key in ["plant", "sensor", "sampling", "actuator"] {
        tuned.insert(key.into(), truth[key].clone());
    }
    std::fs::write(
        dir.join("true.toml"),
        toml::to_string(&tuned).expect("TOML"),
    )
    .expect("write");
    let o = twip(&["run", "true.toml", "--out", "true"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(
        table.contains("ismc_antiwindup") && table.contains("completed"),
        "{table}"
    );
}

#[test]
fn a_held_out_tail_is_validated_on_and_not_fitted() {
    let dir = temp_dir("identify", "hold-out");
    let log = experiment().join("log.csv");
    let guess = example("guess.toml");
    let run = |extra: &[&str]| -> Value {
        let mut args = vec![
            "identify",
            log.to_str().expect("utf-8"),
            "--scenario",
            guess.to_str().expect("utf-8"),
            "--free",
            "l,i2",
            "--out",
            "robot.toml",
            "--json",
        ];
        args.extend_from_slice(extra);
        let o = twip(&args, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str(&stdout(&o)).expect("JSON")
    };
    let all = run(&[]);
    let held = run(&["--hold-out", "0.25"]);
    let rows = |r: &Value| r["ticks"].as_u64().expect("ticks");
    // The fit sees three quarters of the rows, and is validated on the rest, out of sample.
    assert_eq!(rows(&held), (rows(&all) as f64 * 0.75).round() as u64);
    assert_eq!(held["validation_in_sample"], Value::Bool(false));
    let on = held["validation_logs"][0].as_str().unwrap_or("");
    assert!(on.ends_with("(its last 25 %)"), "{on}");
    assert_ne!(held["parameters"], all["parameters"]);
    let o = twip(
        &[
            "identify",
            "x.csv",
            "--scenario",
            "g.toml",
            "--free",
            "l",
            "--out",
            "r.toml",
            "--hold-out",
            "0.2",
            "--validate",
            "y.csv",
        ],
        &dir,
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "clap refuses both: {}",
        stderr(&o)
    );
}
