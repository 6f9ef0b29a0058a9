//! Issue 51's hostile campaign: outputs that destroyed their inputs (`paper --configs` inside a
//! scenario's output folder, `plot` through links onto the traces it read), logs without
//! information that `identify` fitted with confidence, endless inputs that aborted, and the
//! property that no verb that writes ever changes a file it read, whichever way an output
//! path leads to it. Each `regression_…` test fails on the code before the fix.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::{edited, shipped, stderr, temp_dir, twip};

/// Every file under `dir` with its bytes (links followed), to compare before and after.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("dir").flatten() {
            let p = e.path();
            let meta = std::fs::symlink_metadata(&p).expect("meta");
            if meta.is_dir() {
                stack.push(p);
            } else if std::fs::metadata(&p).is_ok_and(|m| m.is_file()) {
                out.insert(p.clone(), std::fs::read(&p).expect("read"));
            }
        }
    }
    out
}

/// The four paper scenarios cut to 0.5 s, in `dir`.
fn short_configs(dir: &Path) {
    std::fs::create_dir_all(dir).expect("dir");
    for name in ["regulation", "continuous", "constant", "parameter"] {
        let text = shipped(&format!("{name}.toml"));
        let cut: String = text
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("t_end") {
                    "t_end = 0.5".to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        std::fs::write(dir.join(format!("{name}.toml")), cut + "\n").expect("write");
    }
}

#[test]
fn regression_paper_never_replaces_the_folder_it_reads_its_configs_from() {
    let dir = temp_dir("hostile", "paper-configs");
    let out = dir.join("OUT");
    short_configs(&out.join("regulation"));
    std::fs::write(out.join("regulation/notes.txt"), "mine").expect("write");
    // The folder itself, a link to it, and a folder inside it.
    std::os::unix::fs::symlink("OUT/regulation", dir.join("linked")).expect("symlink");
    short_configs(&out.join("constant/deeper"));
    let before = snapshot(&dir);
    for configs in ["OUT/regulation", "linked", "OUT/constant/deeper"] {
        let o = twip(&["paper", "--configs", configs, "--out", "OUT"], &dir);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(73), "--configs {configs}: {e}");
        assert!(e.contains("holds the input"), "{e}");
        assert_eq!(snapshot(&dir), before, "--configs {configs} changed a file");
    }
}

#[test]
fn regression_plot_never_writes_a_figure_through_a_link_onto_a_trace() {
    let dir = temp_dir("hostile", "plot-links");
    short_configs(&dir.join("c"));
    let o = twip(&["run", "c/regulation.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = dir.join("o/regulation");
    // One figure is a link to a trace, another a hard link to the index table.
    std::os::unix::fs::symlink("trace_ismc.csv", s.join("outputs.svg")).expect("symlink");
    std::fs::hard_link(s.join("indices.csv"), s.join("torques.svg")).expect("hard link");
    let before = snapshot(&dir);
    let o = twip(&["plot", "o"], &dir);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(73), "{e}");
    assert!(e.contains("is the input"), "{e}");
    // Nothing was written: no other figure either.
    assert_eq!(snapshot(&dir), before);
    assert!(!s.join("sliding.svg").exists());
}

#[test]
fn regression_endless_and_special_inputs_are_refused_not_read() {
    let dir = temp_dir("hostile", "special");
    let scenario = dir.join("h.toml");
    std::fs::write(&scenario, shipped("hardware.toml")).expect("write");
    let o = twip(
        &[
            "identify",
            "/dev/zero",
            "--scenario",
            "h.toml",
            "--free",
            "l",
            "--out",
            "f.toml",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(66), "{e}");
    assert!(e.contains("/dev/zero") && e.contains("not a file"), "{e}");
    // A trace that is a link to /dev/zero, in a folder `view` reads.
    std::fs::create_dir(dir.join("v")).expect("dir");
    std::os::unix::fs::symlink("/dev/zero", dir.join("v/trace_ismc.csv")).expect("symlink");
    let o = twip(&["view", "v"], &dir);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(66), "{e}");
    assert!(e.contains("not a file"), "{e}");
    assert!(!dir.join("v/view.html").exists());
}

#[test]
fn regression_a_ragged_trace_is_bad_data_not_a_write_failure() {
    let dir = temp_dir("hostile", "ragged");
    std::fs::create_dir(dir.join("v")).expect("dir");
    std::fs::write(dir.join("v/trace_ismc.csv"), "t,x1\n0,1\n0.1,2,3\n").expect("write");
    let o = twip(&["view", "v"], &dir);
    assert_eq!(o.status.code(), Some(65), "{}", stderr(&o));
}

/// A log of `n` ticks every `period`, each row `row(k)`.
fn log(path: &Path, n: usize, period: f64, row: impl Fn(usize) -> [f64; 5]) {
    let mut text = String::from("t,y1,y2,y3,cmd_l,cmd_r\n");
    for k in 0..n {
        let r = row(k);
        text.push_str(&format!(
            "{},{},{},{},{},{}\n",
            k as f64 * period,
            r[0],
            r[1],
            r[2],
            r[3],
            r[4]
        ));
    }
    std::fs::write(path, text).expect("write");
}

/// `twip identify LOG --scenario h.toml --free FREE --out f.toml` in `dir` is refused as bad
/// data (65), its message holding each of `needles`, and nothing is written.
fn identify_refused(dir: &Path, log: &str, free: &str, needles: &[&str]) {
    let args = [
        "identify",
        log,
        "--scenario",
        "h.toml",
        "--free",
        free,
        "--out",
        "f.toml",
    ];
    let o = twip(&args, dir);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(65), "{e}");
    for n in needles {
        assert!(e.contains(n), "no `{n}` in: {e}");
    }
    assert!(!dir.join("f.toml").exists());
}

#[test]
fn regression_identify_refuses_a_log_without_information() {
    let dir = temp_dir("hostile", "no-info");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let period = 0.004;
    log(&dir.join("zeros.csv"), 3000, period, |_| [0.0; 5]);
    identify_refused(&dir, "zeros.csv", "l,i2", &["zeros.csv", "no excitation"]);
    // A command no robot was sent (1e308 N·m against hardware.toml's limit).
    log(&dir.join("huge.csv"), 3000, period, |k| {
        let c = if k == 7 {
            1e308
        } else {
            0.01 * (k as f64 * 0.1).sin()
        };
        [0.0, 0.0, 0.0, c, c]
    });
    identify_refused(&dir, "huge.csv", "l", &["tick 7", "torque limit"]);
}

#[test]
fn regression_from_toml_reports_a_texts_own_error_before_its_default_name() {
    // A text without `name =`, named `<text>` as Python's from_toml names it, builds.
    let text = shipped("regulation.toml");
    let unnamed: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("name"))
        .collect::<Vec<_>>()
        .join("\n");
    let s = twip::scenario::Scenario::from_toml(&unnamed, Path::new("<text>")).expect("builds");
    assert_eq!(s.name, "text");
    // A text with an error of its own is refused for that error, not for its name.
    let bad = edited(&unnamed, "dt = 0.001", "dt = -1.0");
    let e = twip::scenario::Scenario::from_toml(&bad, Path::new("<bad name>"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("simulation.dt") && !e.contains("names a folder"),
        "{e}"
    );
}

/// The verbs that write, each with the inputs it reads and the output flags it takes.
fn writing_verbs() -> Vec<(Vec<&'static str>, &'static str)> {
    vec![
        (vec!["export", "in.toml", "--controller", "ismc"], "--out"),
        (vec!["margins", "in.toml"], "--plot"),
        (
            vec![
                "identify",
                "log.csv",
                "--scenario",
                "in.toml",
                "--free",
                "l",
            ],
            "--out",
        ),
        (
            vec![
                "identify",
                "log.csv",
                "--scenario",
                "in.toml",
                "--free",
                "l",
                "--out",
                "new.toml",
            ],
            "--plot",
        ),
        (vec!["view", "o/hardware"], "--out"),
    ]
}

#[test]
fn no_verb_that_writes_changes_a_file_it_read_whichever_way_the_output_leads_there() {
    let dir = temp_dir("hostile", "property");
    let text = edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 2.0");
    std::fs::write(dir.join("in.toml"), &text).expect("write");
    let o = twip(&["run", "in.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    // The run's own trace is a log `identify` reads.
    std::fs::copy(
        dir.join("o/hardware/trace_ismc_antiwindup.csv"),
        dir.join("log.csv"),
    )
    .or_else(|_| std::fs::copy(dir.join("o/hardware/trace_ismc.csv"), dir.join("log.csv")))
    .expect("a trace");
    std::fs::create_dir(dir.join("linked")).expect("dir");
    let mut reached = 0;
    for (args, flag) in writing_verbs() {
        let inputs: Vec<&str> = match args[0] {
            "view" => vec!["o/hardware/indices.csv"],
            "identify" => vec!["log.csv", "in.toml"],
            _ => vec!["in.toml"],
        };
        for input in inputs {
            // Directly, through a symbolic link, through a hard link, through a linked folder.
            let _ = std::fs::remove_file(dir.join("soft"));
            let _ = std::fs::remove_file(dir.join("hard"));
            let _ = std::fs::remove_file(dir.join("linked/x"));
            std::os::unix::fs::symlink(input, dir.join("soft")).expect("symlink");
            std::fs::hard_link(dir.join(input), dir.join("hard")).expect("hard link");
            let folder = Path::new(input)
                .parent()
                .filter(|p| !p.as_os_str().is_empty());
            let _ = std::fs::remove_file(dir.join("lf"));
            std::os::unix::fs::symlink(dir.join(folder.unwrap_or(Path::new("."))), dir.join("lf"))
                .expect("folder link");
            let via_folder = format!(
                "lf/{}",
                Path::new(input).file_name().unwrap().to_string_lossy()
            );
            for out in [input, "soft", "hard", via_folder.as_str()] {
                let before = snapshot(&dir);
                let mut a = args.clone();
                a.extend([flag, out]);
                let o = twip(&a, &dir);
                // Refused as an output that is an input (73), not for another reason.
                assert_eq!(o.status.code(), Some(73), "{a:?}: {}", stderr(&o));
                assert_eq!(snapshot(&dir), before, "{a:?} changed a file");
                reached += 1;
            }
        }
    }
    assert_eq!(
        reached,
        4 * (1 + 1 + 2 + 2 + 1),
        "cases that reached the assertion"
    );
}

#[test]
fn regression_weak_messages_name_what_is_wrong() {
    let dir = temp_dir("hostile", "messages");
    std::fs::write(dir.join("in.toml"), shipped("hardware.toml")).expect("write");
    std::fs::write(dir.join("file"), "mine").expect("write");
    // An output under a file: the file is named as a file, not as a missing folder.
    let o = twip(
        &[
            "export",
            "in.toml",
            "--controller",
            "ismc",
            "--out",
            "file/x",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(73), "{e}");
    assert!(e.contains("file is a file, not a folder"), "{e}");
    assert_eq!(std::fs::read_to_string(dir.join("file")).unwrap(), "mine");
    // `--particles 0` is a swarm that cannot be, not a budget too small for it.
    let o = twip(
        &[
            "tune",
            "in.toml",
            "--controller",
            "ismc",
            "--particles",
            "0",
            "--out",
            "t.toml",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(65), "{e}");
    assert!(e.contains("--particles") && !e.contains("--budget"), "{e}");
}

#[test]
fn regression_a_log_too_long_to_fit_is_refused_with_its_size_before_the_fit() {
    let dir = temp_dir("hostile", "long-log");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let rows = twip::study::identify::log::MAX_ROWS + 1;
    let mut text = String::with_capacity(14 * rows + 32);
    text.push_str("t,y1,y2,y3,cmd_l,cmd_r\n");
    for _ in 0..rows {
        text.push_str("0,0,0,0,0,0\n");
    }
    std::fs::write(dir.join("long.csv"), text).expect("write");
    identify_refused(
        &dir,
        "long.csv",
        "l",
        &["more than 2000000 rows", "MB on disk"],
    );
}
