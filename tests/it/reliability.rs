//! Regression tests of issue 31's hostile cases for the CLI and the library: outputs that
//! would have destroyed an input or a special file, counts that aborted on allocation, f32
//! constants that made NaN commands, and messages that said something untrue. Each test is
//! named `regression_…` and fails on the code before the fix.

use std::path::Path;

use crate::common::{edited, shipped, stderr, temp_dir, twip};

/// `configs/hardware.toml` cut to `t_end` seconds, written to `dir/name`.
fn short_hardware(dir: &Path, name: &str, t_end: &str) -> std::path::PathBuf {
    let text = edited(
        &shipped("hardware.toml"),
        "t_end = 50.0",
        &format!("t_end = {t_end}"),
    );
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path
}

/// `twip export in.toml --controller ismc --out OUT` in `dir`.
fn export(dir: &Path, out: &str) -> std::process::Output {
    twip(
        &["export", "in.toml", "--controller", "ismc", "--out", out],
        dir,
    )
}

fn status(o: &std::process::Output) -> i32 {
    o.status.code().expect("exited")
}

#[test]
fn regression_an_output_that_is_an_input_is_refused_before_any_work() {
    let dir = temp_dir("reliability", "same");
    let input = short_hardware(&dir, "in.toml", "1.0");
    let before = std::fs::read(&input).expect("read");
    std::fs::hard_link(&input, dir.join("hard.toml")).expect("hard link");
    std::os::unix::fs::symlink("in.toml", dir.join("soft.toml")).expect("symlink");
    let cases: [&[&str]; 6] = [
        &[
            "tune",
            "in.toml",
            "--controller",
            "ismc_antiwindup",
            "--out",
            "in.toml",
        ],
        &[
            "export",
            "in.toml",
            "--controller",
            "ismc",
            "--out",
            "in.toml",
        ],
        &["margins", "in.toml", "--plot", "in.toml"],
        // Another spelling, a hard link and a symbolic link are the same file.
        &[
            "export",
            "in.toml",
            "--controller",
            "ismc",
            "--out",
            "./in.toml",
        ],
        &[
            "export",
            "soft.toml",
            "--controller",
            "ismc",
            "--out",
            "hard.toml",
        ],
        &["margins", "hard.toml", "--plot", "soft.toml"],
    ];
    for args in cases {
        let t0 = std::time::Instant::now();
        let o = twip(args, &dir);
        assert_eq!(status(&o), 73, "{args:?}: {}", stderr(&o));
        let msg = stderr(&o);
        assert!(msg.contains("is the input"), "{args:?}: {msg}");
        // Refused before the search (tune's default budget takes minutes).
        assert!(
            t0.elapsed().as_secs() < 20,
            "{args:?} took {:?}",
            t0.elapsed()
        );
        assert_eq!(std::fs::read(&input).expect("read"), before, "{args:?}");
    }
    assert!(
        std::fs::symlink_metadata(dir.join("soft.toml"))
            .expect("link")
            .file_type()
            .is_symlink()
    );
}

#[test]
fn regression_special_files_are_written_through_and_links_followed_never_replaced() {
    let dir = temp_dir("reliability", "special");
    short_hardware(&dir, "in.toml", "1.0");
    // A FIFO: written through to its reader, still a FIFO afterwards.
    let fifo = dir.join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).expect("read fifo"))
    };
    let o = export(&dir, "pipe");
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let text = reader.join().expect("reader");
    assert!(text.contains("twip_firmware::Constants"), "{text}");
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .expect("fifo")
            .file_type()
            .is_fifo()
    );
    // /dev/null stays the device it is.
    let o = export(&dir, "/dev/null");
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .expect("null")
            .file_type()
            .is_char_device()
    );
    // /dev/full is written through, and its failure is an I/O error (74), not a new file.
    let o = export(&dir, "/dev/full");
    assert_eq!(status(&o), 74, "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata("/dev/full")
            .expect("full")
            .file_type()
            .is_char_device()
    );
    // A symbolic link to a file: the file is replaced, the link stays a link.
    std::fs::write(dir.join("target.rs"), "old").expect("write");
    std::os::unix::fs::symlink("target.rs", dir.join("link.rs")).expect("symlink");
    let o = export(&dir, "link.rs");
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(dir.join("link.rs"))
            .expect("link")
            .file_type()
            .is_symlink()
    );
    let written = std::fs::read_to_string(dir.join("target.rs")).expect("read");
    assert!(written.contains("Constants"), "{written}");
    // A link that leads nowhere is refused, not replaced by a file.
    std::os::unix::fs::symlink("nowhere/x.rs", dir.join("dangling.rs")).expect("symlink");
    let o = export(&dir, "dangling.rs");
    assert_eq!(status(&o), 73, "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(dir.join("dangling.rs"))
            .expect("link")
            .file_type()
            .is_symlink()
    );
}

#[test]
fn regression_run_refuses_a_file_where_its_folder_goes() {
    let dir = temp_dir("reliability", "runfile");
    short_hardware(&dir, "hardware.toml", "1.0");
    std::fs::create_dir(dir.join("out")).expect("dir");
    std::fs::write(dir.join("out/hardware"), "the user's notes").expect("write");
    for _ in 0..2 {
        let o = twip(&["run", "hardware.toml", "--out", "out"], &dir);
        assert_eq!(status(&o), 73, "{}", stderr(&o));
        assert!(
            stderr(&o).contains("is a file, not a folder"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("out/hardware")).expect("kept"),
        "the user's notes"
    );
    let names: Vec<String> = std::fs::read_dir(dir.join("out"))
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["hardware"], "nothing hidden beside it");
    // The --out itself being a file is refused the same way.
    let o = twip(&["run", "hardware.toml", "--out", "hardware.toml"], &dir);
    assert_eq!(status(&o), 73, "{}", stderr(&o));
}

#[test]
fn regression_a_run_keeps_an_earlier_sweeps_files() {
    let dir = temp_dir("reliability", "keepsweep");
    short_hardware(&dir, "hardware.toml", "0.5");
    let o = twip(
        &[
            "sweep",
            "hardware.toml",
            "--monte-carlo",
            "3",
            "--out",
            "out",
        ],
        &dir,
    );
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let sweep_csv = std::fs::read(dir.join("out/hardware/sweep.csv")).expect("sweep.csv");
    let o = twip(&["run", "hardware.toml", "--out", "out"], &dir);
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    for f in [
        "sweep.csv",
        "sweep_summary.csv",
        "sweep.json",
        "indices.csv",
    ] {
        assert!(dir.join("out/hardware").join(f).exists(), "{f}");
    }
    assert_eq!(
        std::fs::read(dir.join("out/hardware/sweep.csv")).expect("read"),
        sweep_csv
    );
}

#[test]
fn regression_a_missing_folder_is_named_by_its_flag() {
    let dir = temp_dir("reliability", "nofolder");
    short_hardware(&dir, "in.toml", "1.0");
    let o = export(&dir, "no/such/x.h");
    assert_eq!(status(&o), 73);
    let msg = stderr(&o);
    assert!(
        msg.contains("--out no/such/x.h: the folder no/such does not exist"),
        "{msg}"
    );
    assert!(!msg.contains(".tmp"), "{msg}");
    let o = twip(&["margins", "in.toml", "--plot", "gone/bode.svg"], &dir);
    assert_eq!(status(&o), 73);
    assert!(
        stderr(&o).contains("--plot gone/bode.svg"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn regression_tune_refuses_huge_counts_before_allocating() {
    let dir = temp_dir("reliability", "tunecaps");
    short_hardware(&dir, "in.toml", "1.0");
    for (flag, value) in [
        ("--particles", "100000000"),
        ("--budget", "100000000000"),
        ("--samples", "1000000000"),
    ] {
        let o = twip(
            &[
                "tune",
                "in.toml",
                "--controller",
                "ismc",
                "--out",
                "t.toml",
                flag,
                value,
            ],
            &dir,
        );
        assert_eq!(status(&o), 65, "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{flag}: {}", stderr(&o));
        assert!(!dir.join("t.toml").exists());
    }
}

#[test]
fn regression_f32_constants_out_of_range_are_refused_naming_the_key() {
    let dir = temp_dir("reliability", "f32");
    let base = edited(
        &edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 1.0"),
        "discretization = \"zoh\"",
        "discretization = \"zoh\"\nprecision = \"f32\"",
    );
    for (key, line) in [
        ("design.delta", "delta = 1e-46"),
        ("design.mu", "mu = 1e39"),
    ] {
        let path = dir.join("f32.toml");
        std::fs::write(&path, format!("{base}\n[design]\n{line}\n")).expect("write");
        let o = twip(&["run", "f32.toml", "--out", "out"], &dir);
        assert_eq!(status(&o), 65, "{key}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{key}: {}", stderr(&o));
        assert!(!dir.join("out/hardware").exists());
    }
    // The same scenario in range runs, and no NaN reaches the trace.
    std::fs::write(dir.join("ok.toml"), &base).expect("write");
    let o = twip(&["run", "ok.toml", "--out", "out"], &dir);
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let trace = std::fs::read_to_string(dir.join("out/hardware/trace_ismc.csv")).expect("trace");
    assert!(!trace.contains("NaN"));
}

/// A law that computes NaN from its third tick on.
struct Broken(usize);

impl twip::control::controller::Controller for Broken {
    fn update(&mut self, _r: &twip::control::controller::Reading) -> twip::model::Input {
        self.0 += 1;
        if self.0 >= 3 {
            twip::model::Input::new(0.0, f64::NAN)
        } else {
            twip::model::Input::zeros()
        }
    }
}

#[test]
fn regression_a_non_finite_command_is_a_fault_reported_as_an_outcome() {
    let text = edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 1.0");
    let s = twip::scenario::Scenario::from_toml(&text, Path::new("hw.toml")).expect("scenario");
    let sl = s
        .sampled_loop_of(twip::ismc::ControllerKind::StateFeedback)
        .expect("loop");
    let mut samples: Vec<twip::sim::Sample> = Vec::new();
    let summary = twip::sim::sampled::simulate_with(&sl, &mut Broken(0), &s.sim, &mut samples, 0)
        .expect("run");
    // The third tick is at 2 periods (8 ms): the run ends there, the command unsent.
    match summary.outcome {
        twip::sim::Outcome::NonFinite { t, variable } => {
            assert_eq!(variable, "cmd_r");
            assert!((t - 0.008).abs() < 1e-12, "{t}");
        }
        other => panic!("expected a fault, got {other}"),
    }
    assert!(
        samples
            .iter()
            .all(|x| x.u.iter().all(|v| v.is_finite()) && x.x.iter().all(|v| v.is_finite()))
    );
}

#[test]
fn regression_messages_say_what_is_true() {
    let dir = temp_dir("reliability", "messages");
    short_hardware(&dir, "h.toml", "0.5");
    // A fractional step count is reported as such, not as over the step cap.
    std::fs::write(
        dir.join("frac.toml"),
        edited(
            &shipped("hardware.toml"),
            "t_end = 50.0",
            "t_end = 100000.0005",
        ),
    )
    .expect("write");
    let o = twip(&["run", "frac.toml", "--out", "out"], &dir);
    assert_eq!(status(&o), 65);
    assert!(
        stderr(&o).contains("not a whole number of steps"),
        "{}",
        stderr(&o)
    );
    // A factor too small to apply is named as such, not as a parameter of 0.0.
    let o = twip(
        &[
            "sweep",
            "h.toml",
            "--set",
            "variation.scale=1e-300",
            "--out",
            "out",
        ],
        &dir,
    );
    assert_eq!(status(&o), 65);
    assert!(stderr(&o).contains("too small to apply"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("= 0.0"), "{}", stderr(&o));
    // --max-steps at u64's maximum runs.
    let o = twip(
        &[
            "run",
            "h.toml",
            "--max-steps",
            "18446744073709551615",
            "--out",
            "out",
        ],
        &dir,
    );
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    // --verify 0 is refused, not "verified".
    let o = twip(
        &["sweep", "h.toml", "--monte-carlo", "2", "--out", "sw"],
        &dir,
    );
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let o = twip(
        &[
            "sweep",
            "merge",
            "sw/hardware",
            "--out",
            "m",
            "--verify",
            "0",
        ],
        &dir,
    );
    assert_eq!(status(&o), 65);
    assert!(!crate::common::stdout(&o).contains("verified"));
    assert!(stderr(&o).contains("--verify"), "{}", stderr(&o));
    assert!(!dir.join("m").exists());
}

#[test]
fn regression_merges_of_two_sweeps_say_what_differs_and_leave_no_empty_folder() {
    let dir = temp_dir("reliability", "merge");
    short_hardware(&dir, "h.toml", "0.5");
    for (out, n, shard) in [("a", "4", "0/2"), ("b", "5", "1/2"), ("c", "4", "1/2")] {
        let o = twip(
            &[
                "sweep",
                "h.toml",
                "--monte-carlo",
                n,
                "--shard",
                shard,
                "--out",
                out,
            ],
            &dir,
        );
        assert_eq!(status(&o), 0, "{}", stderr(&o));
    }
    let o = twip(
        &["sweep", "merge", "a/hardware", "b/hardware", "--out", "m"],
        &dir,
    );
    assert_eq!(status(&o), 65);
    let msg = stderr(&o);
    assert!(
        msg.contains("is of another sweep") && msg.contains("total_points: 5 vs 4"),
        "{msg}"
    );
    // A shard whose rows are not rows the sweep made, with its manifest's digest made to
    // agree: refused while merging, after the folder was made; no empty folder is left.
    let rows = dir.join("c/hardware/sweep_shard1of2.csv");
    let text = std::fs::read_to_string(&rows).expect("rows");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[1] = lines[1].replacen("1,", "0,", 1);
    std::fs::write(&rows, lines.join("\n") + "\n").expect("write");
    let manifest = dir.join("c/hardware/sweep_shard1of2.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).expect("manifest")).expect("json");
    m["rows_sha256"] = twip::io::digest::sha256_file(&rows).expect("digest").into();
    std::fs::write(&manifest, serde_json::to_string_pretty(&m).expect("json")).expect("write");
    let o = twip(
        &["sweep", "merge", "a/hardware", "c/hardware", "--out", "m2"],
        &dir,
    );
    assert_eq!(status(&o), 65, "{}", stderr(&o));
    // (This check runs after the output folder is made.)
    assert!(
        stderr(&o).contains("where its shard's next row is of point"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("m2/hardware").exists(), "{}", stderr(&o));
    assert!(!dir.join("m2").exists());
}

#[test]
fn regression_an_input_inside_the_folder_a_run_replaces_or_behind_an_outputs_link_is_kept() {
    let dir = temp_dir("reliability", "inside");
    std::fs::create_dir_all(dir.join("out/hardware")).expect("dir");
    let input = short_hardware(&dir.join("out/hardware"), "h.toml", "0.5");
    let before = std::fs::read(&input).expect("read");
    let o = twip(&["run", "out/hardware/h.toml", "--out", "out"], &dir);
    assert_eq!(status(&o), 73, "{}", stderr(&o));
    assert!(stderr(&o).contains("holds the input"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&input).expect("kept"), before);
    // A sweep's rows file that is a link to the scenario being swept.
    let scenario = short_hardware(&dir, "s.toml", "0.5");
    let before = std::fs::read(&scenario).expect("read");
    std::fs::create_dir_all(dir.join("sw/hardware")).expect("dir");
    std::os::unix::fs::symlink("../../s.toml", dir.join("sw/hardware/sweep.csv")).expect("link");
    let o = twip(
        &["sweep", "s.toml", "--monte-carlo", "2", "--out", "sw"],
        &dir,
    );
    assert_eq!(status(&o), 73, "{}", stderr(&o));
    assert!(stderr(&o).contains("is the input"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&scenario).expect("kept"), before);
}
