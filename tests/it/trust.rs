//! Trust under bad input and faults: each case a hostile test once found, as a user meets it
//! through the binary (or the library where the binary cannot reach it). Every test here
//! failed before the fix it checks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{LimitFinding, LimitSpec, LimitStop, find_limit};

use crate::common::edited;
use crate::common::{shipped, stderr, stdout, twip};

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

/// `dir/name` holding `text`.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

/// The regulation scenario shortened to `t_end` seconds, named `s`.
fn short_regulation(t_end: f64) -> String {
    let text = edited(
        &shipped("regulation.toml"),
        "t_end = 50.0",
        &format!("t_end = {t_end:?}"),
    );
    edited(&text, "name = \"regulation\"", "name = \"s\"")
}

/// A folder's entries, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

// 2. Requested poles with Re ≥ 0.

#[test]
fn an_unstable_requested_pole_is_refused_with_its_key() {
    let dir = temp_dir("poles");
    for (key, from, to) in [
        (
            "design.poles",
            "poles = [-6.0, -4.5,",
            "poles = [1.0, -4.5,",
        ),
        (
            "design.observer_poles",
            "observer_poles = [-20.0, -18.0, -16.0]",
            "observer_poles = [-20.0, -18.0, 2.0]",
        ),
    ] {
        let text = edited(
            &short_regulation(1.0),
            "placement = \"decoupled\"",
            "placement = \"robust\"",
        );
        let text = edited(&text, from, to);
        let _ = std::fs::remove_dir_all(dir.join("o"));
        write(&dir, "p.toml", &text);
        let o = twip(&["run", "p.toml", "--out", "o"], &dir);
        println!("{key}: exit {} — {}", code(&o), stderr(&o).trim());
        assert_eq!(code(&o), 65, "{}", stderr(&o));
        assert!(
            stderr(&o).contains(key) && stderr(&o).contains("Re ≥ 0"),
            "{}",
            stderr(&o)
        );
        assert!(
            !dir.join("o").exists(),
            "nothing is written for a refused scenario"
        );
        // Explicitly allowed, it runs (and the state-feedback loop falls or diverges).
        let allowed = edited(&text, "[design]", "[design]\nallow_unstable = true");
        write(&dir, "p.toml", &allowed);
        let o = twip(&["run", "p.toml", "--out", "o"], &dir);
        assert!([0, 3].contains(&code(&o)), "{}", stderr(&o));
    }
}

// 3. --find-limit terminates, says why it stopped, and ignores the thread count.

#[test]
fn find_limit_refuses_a_tolerance_below_float_resolution() {
    let dir = temp_dir("tolerance");
    let start = Instant::now();
    let o = twip(
        &[
            "sweep",
            &format!("{}/configs/parameter.toml", env!("CARGO_MANIFEST_DIR")),
            "--find-limit",
            "variation.scale",
            "--tolerance",
            "1e-20",
        ],
        &dir,
    );
    println!(
        "exit {} in {:?}: {}",
        code(&o),
        start.elapsed(),
        stderr(&o).trim()
    );
    assert_eq!(code(&o), 65);
    assert!(stderr(&o).contains("--tolerance") && stderr(&o).contains("floating point"));
    assert!(start.elapsed() < Duration::from_secs(20));
}

#[test]
fn find_limit_at_float_resolution_terminates_and_says_so() {
    let base = Scenario::from_toml(
        &edited(&shipped("parameter.toml"), "t_end = 50.0", "t_end = 6.0"),
        Path::new("parameter.toml"),
    )
    .expect("valid");
    // The tightest tolerance accepted: twice the spacing of floats near 2.
    let tol = 2.0 * (2f64.next_up() - 2.0);
    let l = find_limit(
        &base,
        &LimitSpec::new(ControllerKind::Ismc, "variation.scale", (1.0, 2.0), tol),
    )
    .expect("terminates");
    println!(
        "{l}; {} rounds, {} runs, stop {:?}",
        l.rounds, l.evaluations, l.stop
    );
    match l.finding {
        LimitFinding::Edge { holds, fails } => {
            assert!(holds < fails && fails - holds <= tol, "{holds} {fails}");
        }
        other => panic!("expected an edge in [1, 2], got {other:?}"),
    }
    assert!(matches!(
        l.stop,
        LimitStop::Converged | LimitStop::FloatResolution
    ));
    assert!(l.rounds < twip::sweep::MAX_ROUNDS);
}

#[test]
fn find_limit_is_the_same_on_one_thread_and_on_two() {
    let base = Scenario::from_toml(
        &edited(&shipped("parameter.toml"), "t_end = 50.0", "t_end = 8.0"),
        Path::new("parameter.toml"),
    )
    .expect("valid");
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| {
                find_limit(
                    &base,
                    &LimitSpec::new(ControllerKind::Ismc, "variation.scale", (1.0, 2.0), 1e-3),
                )
                .expect("runs")
            })
    };
    let (one, two) = (on(1), on(2));
    println!("1 thread: {one}\n2 threads: {two}");
    assert_eq!(one, two);
}

// 4. Runaway and meaningless runs.

#[test]
fn runaway_and_meaningless_horizons_are_refused_at_once() {
    let dir = temp_dir("steps");
    let regulation = shipped("regulation.toml");
    let cases = [
        ("t_end = 50.0", "t_end = 1e9", "cap"),
        ("dt = 0.001", "dt = 1e-12", "cap"),
        ("dt = 0.001", "dt = 1e10", "longer than t_end"),
    ];
    for (from, to, needle) in cases {
        write(&dir, "s.toml", &edited(&regulation, from, to));
        let start = Instant::now();
        let o = twip(&["run", "s.toml", "--out", "o"], &dir);
        let msg = stderr(&o);
        println!(
            "{to}: exit {} in {:?}: {}",
            code(&o),
            start.elapsed(),
            msg.trim()
        );
        assert_eq!(code(&o), 65);
        assert!(msg.contains(needle), "{msg}");
        assert!(!msg.contains("whole number"), "{msg}");
        assert!(start.elapsed() < Duration::from_secs(10));
    }
    // The cap's message names the trace size and how to lift it.
    write(
        &dir,
        "s.toml",
        &edited(&regulation, "t_end = 50.0", "t_end = 1e9"),
    );
    let msg = stderr(&twip(&["run", "s.toml"], &dir));
    assert!(
        msg.contains("TB") && msg.contains("simulation.max_steps"),
        "{msg}"
    );
    // A sweep that sets such a horizon is refused, not run.
    let start = Instant::now();
    let o = twip(
        &[
            "sweep",
            "s.toml",
            "--set",
            "simulation.t_end=1e9",
            "--max-steps",
            "1000",
        ],
        &dir,
    );
    // (--max-steps 1000 is below even the file's own 50 s: the base is refused too.)
    assert_eq!(code(&o), 65, "{}", stderr(&o));
    write(&dir, "s.toml", &regulation);
    let o = twip(&["sweep", "s.toml", "--set", "simulation.t_end=1e9"], &dir);
    println!(
        "sweep with t_end = 1e9: exit {} in {:?}",
        code(&o),
        start.elapsed()
    );
    assert_eq!(code(&o), 65, "{}", stderr(&o));
    assert!(stderr(&o).contains("cap"), "{}", stderr(&o));
    assert!(start.elapsed() < Duration::from_secs(20));
    // Lifted explicitly, a long horizon runs.
    write(
        &dir,
        "l.toml",
        &edited(
            &short_regulation(2.0),
            "dt = 0.001",
            "dt = 0.001\nmax_steps = 1000",
        ),
    );
    let o = twip(&["run", "l.toml", "--out", "o"], &dir);
    assert_eq!(
        code(&o),
        65,
        "2000 steps > max_steps = 1000: {}",
        stderr(&o)
    );
    let o = twip(
        &["run", "l.toml", "--out", "o", "--max-steps", "5000"],
        &dir,
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

#[test]
fn a_huge_grid_is_refused_before_anything_is_allocated() {
    let dir = temp_dir("grid");
    write(&dir, "s.toml", &short_regulation(1.0));
    let start = Instant::now();
    let o = twip(
        &[
            "sweep",
            "s.toml",
            "--set",
            "design.mu=1:3:100000",
            "--set",
            "design.k=1:3:1000000",
        ],
        &dir,
    );
    println!(
        "1e11 points: exit {} in {:?}: {}",
        code(&o),
        start.elapsed(),
        stderr(&o).trim()
    );
    assert_eq!(code(&o), 65, "{}", stderr(&o));
    assert!(stderr(&o).contains("runs, more than"), "{}", stderr(&o));
    assert!(start.elapsed() < Duration::from_secs(10));
}

// 6. A diverged run.

#[test]
fn a_diverged_run_is_reported_as_such_and_exits_3() {
    let dir = temp_dir("diverged");
    let text = edited(
        &short_regulation(1.0),
        "x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]",
        "x0 = [0.0, 0.0, 0.0, 0.0, 0.0, 1e300]",
    );
    write(&dir, "d.toml", &text);
    let o = twip(&["run", "d.toml", "--out", "o"], &dir);
    let out = stdout(&o);
    println!("exit {}\n{out}{}", code(&o), stderr(&o));
    assert_eq!(code(&o), 3);
    assert!(
        out.contains("diverged (") && out.contains("not finite) at t ="),
        "{out}"
    );
    assert!(
        !out.contains("0.00000"),
        "no index of a diverged run is printed as a number"
    );
    let indices = std::fs::read_to_string(dir.join("o/s/indices.csv")).expect("indices");
    let mut lines = indices.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let itse = header
        .iter()
        .position(|h| *h == "itse")
        .expect("itse column");
    for line in lines {
        // The outcome cell has no comma; the numeric cells after it are empty.
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[itse], "", "{line}");
        assert!(line.contains("diverged"), "{line}");
    }
}

#[test]
fn tables_say_diverged_for_a_diverged_run() {
    use twip::paper::{Comparison, IndexKind, PaperCell, PaperScenario};
    let outcome = twip::sim::Outcome::NonFinite {
        t: 0.001,
        variable: "x6",
    };
    assert_eq!(outcome.short_name(), "diverged");
    assert_eq!(
        outcome.to_string(),
        "diverged (x6 not finite) at t = 0.001 s"
    );
    let c = Comparison {
        cell: PaperCell {
            table: 2,
            scenario: PaperScenario::Continuous,
            index: IndexKind::Itse,
            controller: ControllerKind::Ismc,
            output: 0,
            paper: 0.06,
        },
        ours: None,
        ratio: None,
        outcome,
    };
    let report = twip::paper::PaperReport {
        comparisons: vec![c],
        edge: None,
        claims: vec![],
        runs: vec![],
        design_label: "test".into(),
    };
    let rows = report.table_rows();
    assert_eq!(rows[0].ours, "diverged");
    assert!(
        report.to_markdown().contains("| diverged |"),
        "{}",
        report.to_markdown()
    );
}

// 7. Outputs are never a mixed set.

/// Runs `twip run` on `file` into `out` under a file-size limit of `blocks` × 512 bytes, with
/// SIGXFSZ ignored (so the write fails with EFBIG, as on a full disk) or not (so the process
/// is killed mid-write).
fn run_limited(dir: &Path, file: &str, out: &str, blocks: u64, ignore_signal: bool) -> Output {
    let trap = if ignore_signal { "trap '' XFSZ; " } else { "" };
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "{trap}ulimit -f {blocks}; exec \"$0\" run {file} --out {out}"
        ))
        .arg(env!("CARGO_BIN_EXE_twip"))
        .current_dir(dir)
        .output()
        .expect("sh runs")
}

/// The run's old result set, to compare with after a failed run.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    entries(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).expect("read");
            (n, bytes)
        })
        .collect()
}

#[test]
fn a_full_disk_leaves_the_old_results_whole() {
    let dir = temp_dir("full");
    write(&dir, "s.toml", &short_regulation(2.0));
    let o = twip(&["run", "s.toml", "--out", "o"], &dir);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = snapshot(&dir.join("o/s"));
    // A longer run whose traces do not fit in 200 blocks (100 kB).
    write(&dir, "s.toml", &short_regulation(20.0));
    let o = run_limited(&dir, "s.toml", "o", 200, true);
    println!("full disk: exit {} — {}", code(&o), stderr(&o).trim());
    assert_eq!(code(&o), 74, "a write error is EX_IOERR: {}", stderr(&o));
    assert!(stderr(&o).contains("File too large") || stderr(&o).contains("too large"));
    assert_eq!(
        snapshot(&dir.join("o/s")),
        before,
        "the old set is untouched"
    );
    assert_eq!(
        entries(&dir.join("o")),
        ["s"],
        "no temporary folder is left"
    );
}

#[test]
fn a_killed_run_leaves_the_old_results_and_the_next_run_cleans_up() {
    let dir = temp_dir("killed");
    write(&dir, "s.toml", &short_regulation(2.0));
    assert_eq!(code(&twip(&["run", "s.toml", "--out", "o"], &dir)), 0);
    let before = snapshot(&dir.join("o/s"));
    // Killed by SIGXFSZ in the middle of writing a trace: no handler runs.
    write(&dir, "s.toml", &short_regulation(20.0));
    let o = run_limited(&dir, "s.toml", "o", 200, false);
    println!("killed: status {:?}", o.status);
    assert!(o.status.code().is_none(), "killed by a signal");
    assert_eq!(
        snapshot(&dir.join("o/s")),
        before,
        "the old set is untouched"
    );
    let left: Vec<String> = entries(&dir.join("o"));
    println!("left beside it: {left:?}");
    assert!(left.iter().any(|n| n.starts_with(".twip-s.")), "{left:?}");
    // The next run replaces the set and removes what the killed one left.
    write(&dir, "s.toml", &short_regulation(3.0));
    assert_eq!(code(&twip(&["run", "s.toml", "--out", "o"], &dir)), 0);
    assert_eq!(entries(&dir.join("o")), ["s"]);
    assert_ne!(snapshot(&dir.join("o/s")), before);
}

#[test]
fn sigterm_removes_the_unfinished_outputs() {
    let dir = temp_dir("sigterm");
    write(&dir, "s.toml", &short_regulation(2.0));
    assert_eq!(code(&twip(&["run", "s.toml", "--out", "o"], &dir)), 0);
    let before = snapshot(&dir.join("o/s"));
    write(&dir, "long.toml", &short_regulation(2000.0));
    let mut child = Command::new(env!("CARGO_BIN_EXE_twip"))
        .args(["run", "long.toml", "--out", "o"])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Wait until its staging folder exists, then terminate it.
    let start = Instant::now();
    while !entries(&dir.join("o")).iter().any(|n| n.ends_with(".tmp")) {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no staging folder appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let status = child.wait().expect("wait");
    println!("terminated: {status:?}");
    assert_eq!(status.code(), Some(130));
    assert_eq!(
        entries(&dir.join("o")),
        ["s"],
        "the staging folder is removed"
    );
    assert_eq!(snapshot(&dir.join("o/s")), before);
}

#[test]
fn concurrent_runs_into_one_folder_leave_one_whole_set() {
    let dir = temp_dir("concurrent");
    // Two different horizons: every file of a set tells which run wrote it.
    write(&dir, "a.toml", &short_regulation(3.0));
    write(&dir, "b.toml", &short_regulation(4.0));
    for _ in 0..3 {
        let spawn = |f: &str| {
            Command::new(env!("CARGO_BIN_EXE_twip"))
                .args(["run", f, "--out", "o"])
                .current_dir(&dir)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("spawn")
        };
        let (mut a, mut b) = (spawn("a.toml"), spawn("b.toml"));
        assert!(a.wait().expect("a").success() && b.wait().expect("b").success());
        let s = dir.join("o/s");
        let rows = |f: &str| {
            std::fs::read_to_string(s.join(f))
                .expect("trace")
                .lines()
                .count()
        };
        let (ismc, sf) = (rows("trace_ismc.csv"), rows("trace_state_feedback.csv"));
        let indices = std::fs::read_to_string(s.join("indices.csv")).expect("indices");
        println!("set: {ismc} and {sf} trace rows");
        assert_eq!(ismc, sf, "both traces come from the same run");
        assert!(ismc == 3002 || ismc == 4002, "{ismc}");
        // indices.csv of the 3 s run and of the 4 s run differ; it must be the traces' run's.
        let t_end = if ismc == 3002 { 3.0 } else { 4.0 };
        let cl_run = Scenario::from_toml(&short_regulation(t_end), Path::new("x.toml"))
            .expect("valid")
            .run(ControllerKind::Ismc, &mut ())
            .expect("runs");
        let itse = cl_run.outputs[0].itse.to_string();
        assert!(
            indices.contains(&itse),
            "indices.csv belongs to the {t_end} s run"
        );
        assert_eq!(entries(&dir.join("o")), ["s"]);
    }
}

// 8. Exit statuses.

#[test]
fn each_kind_of_failure_has_its_exit_status() {
    let dir = temp_dir("exits");
    write(&dir, "ok.toml", &short_regulation(1.0));
    write(&dir, "bad.toml", "[design]\nmuu = 2.0\n");
    std::fs::write(dir.join("a_file"), "").expect("write");
    let cases: [(&str, Vec<&str>, i32); 5] = [
        ("usage", vec!["run", "--every", "0", "ok.toml"], 2),
        ("missing input", vec!["run", "nope.toml"], 66),
        ("invalid scenario", vec!["run", "bad.toml"], 65),
        (
            "cannot create",
            vec!["run", "ok.toml", "--out", "a_file/o"],
            73,
        ),
        ("success", vec!["run", "ok.toml", "--out", "o"], 0),
    ];
    for (what, args, expected) in cases {
        let o = twip(&args, &dir);
        println!(
            "{what}: exit {} — {}",
            code(&o),
            stderr(&o).lines().next().unwrap_or("")
        );
        assert_eq!(code(&o), expected, "{what}: {}", stderr(&o));
    }
    // 74 (a write error) and 3 (a diverged run) are checked above with their causes.
}

// 9. Messages.

#[test]
fn messages_point_at_the_place_and_show_the_value() {
    let dir = temp_dir("messages");
    let cases: [(&str, &[&str]); 4] = [
        // The parser's caret under the offending key, and the table it is in.
        (
            "[design]\nmuu = 2.0\n",
            &["line 2, column 1 (in [design])", "| ^^^", "muu"],
        ),
        // An unknown table is blamed on itself, not on the table before it.
        (
            "[simulation]\ndt = 0.001\n[motors]\nlimit = 5.0\n",
            &["(the table header [motors])", "unknown field `motors`"],
        ),
        // The value is shown, and shown short.
        (
            "[simulation]\nx0 = [nan, 0, 0, 0, 0, 0]\n",
            &["simulation.x0[0]: NaN is not finite"],
        ),
        ("[plant]\nm_b = -1e308\n", &["m_b = -1e308"]),
    ];
    for (text, needles) in cases {
        write(&dir, "m.toml", text);
        let msg = stderr(&twip(&["run", "m.toml"], &dir));
        println!("{msg}");
        for n in needles {
            assert!(msg.contains(n), "missing {n:?} in {msg}");
        }
        assert!(msg.len() < 600, "short: {msg}");
    }
}

#[test]
fn run_names_the_files_it_wrote_and_warns_of_a_borrowed_name() {
    let dir = temp_dir("wrote");
    write(
        &dir,
        "my_copy.toml",
        &edited(
            &short_regulation(1.0),
            "name = \"s\"",
            "name = \"constant\"",
        ),
    );
    let o = twip(&["run", "my_copy.toml", "--out", "o"], &dir);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    println!("{out}{}", stderr(&o));
    for f in [
        "o/constant/trace_ismc.csv",
        "o/constant/trace_state_feedback.csv",
        "o/constant/indices.csv",
    ] {
        assert!(out.contains(&format!("wrote {f}")), "{out}");
        assert!(dir.join(f).exists(), "{f}");
    }
    assert!(!out.contains('<'), "no placeholder: {out}");
    assert!(
        stderr(&o).contains("my_copy.toml has name = \"constant\""),
        "{}",
        stderr(&o)
    );
}

/// A fresh temporary folder for one test of this module.
fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("trust", name)
}
