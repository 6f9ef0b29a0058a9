//! `twip view`: what the page holds against the traces it was written from (its drawing is
//! checked in headless Chromium by tests/browser/view_check.py, run in CI by .ci/view.sh), and
//! its refusals.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twip::io::read::Trace;
use twip::io::view::data::{STATE_TOLERANCE, Slices, keyframes};

use crate::common::{edited, stderr, temp_dir, twip};

/// v at x, linear between the samples at times t.
fn interpolate(t: &[f64], v: &[f64], x: f64) -> f64 {
    let i = t.partition_point(|&s| s <= x).clamp(1, t.len() - 1) - 1;
    let f = (x - t[i]) / (t[i + 1] - t[i]);
    v[i] + f * (v[i + 1] - v[i])
}

#[test]
fn keyframes_replace_no_sample_by_more_than_the_tolerance_and_drop_most_of_a_smooth_signal() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    let mut dropped = 0;
    for case in 0..200 {
        let n = rng.random_range(3..3000);
        let dt = 1e-3;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let (f, a, noise, step) = (
            rng.random_range(0.1..20.0),
            rng.random_range(0.0..2.0),
            if case % 3 == 0 {
                rng.random_range(0.0..1e-3)
            } else {
                0.0
            },
            rng.random_range(0.0..0.5),
        );
        let cols: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                t.iter()
                    .map(|&s| {
                        let jump = if s > 0.5 * n as f64 * dt { step } else { 0.0 };
                        a * (f * s + c as f64).sin() + jump + noise * rng.random_range(-1.0..1.0)
                    })
                    .collect()
            })
            .collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let tol = [1e-4, 1e-3, 1e-5];
        let keep = keyframes(&t, &refs, &tol);
        assert_eq!(keep[0], 0);
        assert_eq!(*keep.last().expect("kept"), n - 1);
        assert!(keep.windows(2).all(|w| w[0] < w[1]), "in order");
        let kt: Vec<f64> = keep.iter().map(|&i| t[i]).collect();
        for (c, col) in cols.iter().enumerate() {
            let kv: Vec<f64> = keep.iter().map(|&i| col[i]).collect();
            for i in 0..n {
                let e = (interpolate(&kt, &kv, t[i]) - col[i]).abs();
                assert!(
                    e <= tol[c] * (1.0 + 1e-9),
                    "case {case} column {c} sample {i}: {e}"
                );
            }
        }
        checked += 1;
        dropped += n - keep.len();
    }
    assert_eq!(checked, 200);
    // A smooth signal keeps a few samples in a hundred.
    let t: Vec<f64> = (0..50_001).map(|i| i as f64 * 1e-3).collect();
    let v: Vec<f64> = t
        .iter()
        .map(|s| 0.2 * (-s).exp() * (3.0 * s).cos())
        .collect();
    let keep = keyframes(&t, &[&v], &[STATE_TOLERANCE]);
    println!(
        "200 random cases, every sample within its tolerance; {dropped} samples dropped; a \
         decaying cosine keeps {} of 50,001",
        keep.len()
    );
    assert!(keep.len() < 1000, "{}", keep.len());
}

#[test]
fn slices_hold_each_slice_range_and_mean() {
    let t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.9];
    let v = [1.0, -1.0, 2.0, 4.0, 3.0, 5.0];
    // Three slices of 0.3 s: [0, 0.3), [0.3, 0.6), [0.6, 0.9]; the middle one gets 0.3, 0.4.
    let s = Slices::new(&t, &v, 0.0, 0.3, 3);
    assert_eq!(s.lo, [-1.0, 3.0, 5.0]);
    assert_eq!(s.hi, [2.0, 4.0, 5.0]);
    assert_eq!(
        s.mean,
        [2.0 / 3.0 * 1e6_f64, 3.5e6, 5e6].map(|m| m.round() / 1e6)
    );
    // An empty slice repeats the one before it.
    let s = Slices::new(&[0.0, 0.95], &[1.0, 2.0], 0.0, 0.25, 4);
    assert_eq!(s.lo, [1.0, 1.0, 1.0, 2.0]);
}

/// The data the page embeds, parsed back.
fn page_data(page: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(page).expect("page");
    let start = text.find("id=\"twip-data\">").expect("data") + "id=\"twip-data\">".len();
    let end = start + text[start..].find("</script>").expect("end");
    serde_json::from_str(&text[start..end]).expect("JSON")
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn run_view_writes_a_page_whose_states_are_the_traces_to_the_tolerance_and_whose_ticks_are_the_controllers()
 {
    let dir = temp_dir("view", "run");
    let text = std::fs::read_to_string("configs/hardware.toml").expect("shipped");
    let text = edited(&text, "t_end = 50.0", "t_end = 3.0");
    std::fs::write(dir.join("hw.toml"), text).expect("write");
    let o = twip(&["run", "hw.toml", "--out", "o", "--view"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = dir.join("o/hardware/view.html");
    let html = std::fs::read_to_string(&page).expect("page");
    assert!(String::from_utf8_lossy(&o.stdout).contains("o/hardware/view.html"));
    assert!(!html.contains("http"), "no address");
    assert!(html.len() < 5 << 20);
    let d = page_data(&page);
    let sc = &d["scenarios"][0];
    assert_eq!(sc["name"], "hardware");
    assert_eq!(sc["robot_known"], true);
    // The scenario's own robot (Table 1's r, l, d).
    assert_eq!(numbers(&sc["robot"]), [0.2032, 0.135, 0.6]);
    let runs = sc["runs"].as_array().expect("runs");
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["controller"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["ismc", "lqr", "state_feedback"]);
    for r in runs {
        let c = r["controller"].as_str().expect("name");
        let trace = Trace::read(&dir.join(format!("o/hardware/trace_{c}.csv"))).expect("trace");
        let t = trace.column("t").expect("t");
        let kt = numbers(&r["t"]);
        assert!(
            kt.len() * 10 < t.len(),
            "{c}: {} of {} kept",
            kt.len(),
            t.len()
        );
        for x in ["x1", "x3", "x5"] {
            let kv = numbers(&r["states"][x]);
            let v = trace.column(x).expect("state");
            let worst = t
                .iter()
                .zip(v)
                .map(|(&s, &y)| (interpolate(&kt, &kv, s) - y).abs())
                .fold(0.0, f64::max);
            assert!(worst <= STATE_TOLERANCE + 1e-6, "{c} {x}: {worst}");
        }
        // 250 Hz for 3 s: 751 ticks, 4 ms apart, and the commands the trace holds at them.
        let ticks = numbers(&r["ticks"]);
        assert_eq!(ticks.len(), 751, "{c}");
        assert!(
            ticks
                .windows(2)
                .all(|w| ((w[1] - w[0]) - 0.004).abs() < 1e-9)
        );
        let cmd = numbers(&r["at_ticks"]["cmd_l"]);
        let full = trace.column("cmd_l").expect("cmd");
        let row = (ticks[100] / 1e-3).round() as usize;
        assert!((cmd[100] - full[row]).abs() < 1e-6);
        assert_eq!(r["outcome"], "completed");
        assert!(r["fell_at"].is_null());
        let u = &r["torques"]["u_l"];
        assert_eq!(numbers(&u["mean"]).len(), 1500);
        let hi = numbers(&u["hi"]).into_iter().fold(f64::MIN, f64::max);
        let peak = trace
            .column("u_l")
            .expect("u")
            .iter()
            .fold(f64::MIN, |m, &x| m.max(x));
        assert!((hi - peak).abs() < 1e-6, "{c}: {hi} against {peak}");
    }
    println!(
        "twip run --view: {} bytes for 3 controllers × 3 s",
        html.len()
    );
}

/// A hand-written scenario folder: `rows` of (t, x1, x3, x5) and an `indices.csv` outcome.
fn folder(dir: &Path, name: &str, header: &str, rows: &[&str], outcome: &str) {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).expect("dir");
    let mut text = format!("{header}\n");
    for r in rows {
        text.push_str(r);
        text.push('\n');
    }
    std::fs::write(d.join("trace_ismc.csv"), text).expect("trace");
    std::fs::write(
        d.join("indices.csv"),
        format!("scenario,controller,output,outcome\n{name},ismc,x3,{outcome}\n"),
    )
    .expect("indices");
}

#[test]
fn a_fall_and_a_divergence_are_marked_where_they_happened() {
    let dir = temp_dir("view", "fall");
    folder(
        &dir,
        "falls",
        "t,x1,x3,x5,u_l,u_r",
        &["0,0,0.1,0,1,1", "0.5,0.1,0.8,0,2,2", "1,0.3,1.6,0,3,3"],
        "fell at t = 1.000 s (pitch 1.600 rad)",
    );
    folder(
        &dir,
        "diverges",
        "t,x1,x3,x5",
        &["0,0,0.1,0", "0.5,0.1,0.3,0", "1,NaN,NaN,NaN"],
        "diverged (x1 not finite) at t = 1.000 s",
    );
    let o = twip(&["view", "."], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = page_data(&dir.join("view.html"));
    let by_name = |n: &str| {
        d["scenarios"]
            .as_array()
            .expect("scenarios")
            .iter()
            .find(|s| s["name"] == n)
            .expect("scenario")
            .clone()
    };
    let falls = by_name("falls");
    assert_eq!(falls["runs"][0]["fell_at"], 1.0);
    assert!(
        falls["runs"][0]["outcome"]
            .as_str()
            .expect("o")
            .starts_with("fell at")
    );
    assert_eq!(falls["robot_known"], false);
    let div = by_name("diverges");
    // Drawn to the last finite row, and said so.
    assert_eq!(div["runs"][0]["fell_at"], 0.5);
    assert_eq!(numbers(&div["runs"][0]["t"]), [0.0, 0.5]);
    let notes = div["runs"][0]["notes"].to_string();
    assert!(notes.contains("not finite after t = 0.5"), "{notes}");
    assert!(notes.contains("no column `u_l`"), "{notes}");
}

#[test]
fn bad_folders_and_outputs_are_refused_with_one_message_and_nothing_written() {
    let dir = temp_dir("view", "bad");
    std::fs::create_dir_all(dir.join("empty")).expect("dir");
    let o = twip(&["view", "empty"], &dir);
    // Exit 65, bad data (docs/cli.md).
    assert_eq!(o.status.code(), Some(65), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds no trace_<controller>.csv"),
        "{}",
        stderr(&o)
    );
    assert_eq!(stderr(&o).lines().count(), 1);
    assert!(!dir.join("empty/view.html").exists());

    folder(&dir, "nox3", "t,x1,x5", &["0,0,0", "1,0,0"], "completed");
    let o = twip(&["view", "nox3"], &dir);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("trace_ismc.csv") && stderr(&o).contains("`x3`"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("nox3/view.html").exists());

    folder(
        &dir,
        "ok",
        "t,x1,x3,x5",
        &["0,0,0.1,0", "1,0,0,0"],
        "completed",
    );
    let trace = dir.join("ok/trace_ismc.csv");
    let before = std::fs::read(&trace).expect("trace");
    let o = twip(&["view", "ok", "--out", "ok/trace_ismc.csv"], &dir);
    assert!(!o.status.success(), "an input is never replaced");
    assert_eq!(std::fs::read(&trace).expect("trace"), before);
    let o = twip(&["view", "ok", "--out", "missing/v.html"], &dir);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    // A page written whole, over an old one, with no temporary left beside it.
    std::fs::write(dir.join("ok/view.html"), "old").expect("old");
    let o = twip(&["view", "ok"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(dir.join("ok/view.html")).expect("page");
    assert!(page.starts_with("<!DOCTYPE html>") && page.trim_end().ends_with("</html>"));
    let names: Vec<String> = std::fs::read_dir(dir.join("ok"))
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[test]
fn a_controller_name_cannot_end_the_script_element() {
    let dir = temp_dir("view", "escape");
    let d = dir.join("s");
    std::fs::create_dir_all(&d).expect("dir");
    std::fs::write(
        d.join("trace_a<!--<script>b.csv"),
        "t,x1,x3,x5\n0,0,0,0\n1,0,0,0\n",
    )
    .expect("trace");
    let o = twip(&["view", "s"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(d.join("view.html")).expect("page");
    let data = &html[html.find("id=\"twip-data\">").expect("data")..];
    let data = &data[..data.find("</script>").expect("end")];
    assert!(!data[1..].contains('<'), "no `<` inside the data");
    assert_eq!(
        page_data(&d.join("view.html"))["scenarios"][0]["runs"][0]["controller"],
        "a<!--<script>b"
    );
}

#[test]
fn a_sweep_folder_gets_each_controllers_share_held_over_its_key_with_clopper_pearson_intervals() {
    let dir = temp_dir("view", "sweep");
    let d = dir.join("hw");
    std::fs::create_dir_all(&d).expect("dir");
    // Two keys: the torque limit (the x axis) and the period (one panel per value); two
    // controllers, three samples a point.
    let mut csv = String::from(
        "point,actuator.torque_limit,sampling.period,sample,factor_l,controller,outcome,holds\n",
    );
    let mut point = 0;
    for period in [0.004, 0.008] {
        for limit in [2.0, 6.0, 10.0] {
            for sample in 0..3 {
                for c in ["ismc", "lqr"] {
                    // ismc holds in `sample < limit / 4` of its runs; lqr in none at 2 N·m.
                    let holds = if c == "ismc" {
                        (sample as f64) < limit / 4.0
                    } else {
                        limit > 2.0 && sample == 0
                    };
                    csv.push_str(&format!(
                        "{point},{limit},{period},{sample},1.0,{c},x,{holds}\n"
                    ));
                }
            }
            point += 1;
        }
    }
    std::fs::write(d.join("sweep.csv"), csv).expect("csv");
    std::fs::write(d.join("sweep.json"), r#"{"spec": {"confidence": 0.9}}"#).expect("json");
    let o = twip(&["view", "hw"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let data = page_data(&d.join("view.html"));
    let sc = &data["scenarios"][0];
    assert_eq!(sc["runs"].as_array().expect("runs").len(), 0);
    let sweep = &sc["sweep"];
    assert_eq!(sweep["key"], "actuator.torque_limit");
    assert_eq!(sweep["confidence"], 0.9);
    let panels = sweep["panels"].as_array().expect("panels");
    assert_eq!(panels.len(), 2);
    assert_eq!(panels[0]["title"], "sampling.period = 0.004");
    let ismc = &panels[0]["curves"][0];
    assert_eq!(ismc["controller"], "ismc");
    assert_eq!(numbers(&ismc["x"]), [2.0, 6.0, 10.0]);
    // held: samples 0..3 below 0.5, 1.5, 2.5 → 1, 2, 3 of 3.
    assert_eq!(numbers(&ismc["held"]), [1.0, 2.0, 3.0]);
    assert_eq!(numbers(&ismc["runs"]), [3.0, 3.0, 3.0]);
    let lqr = &panels[1]["curves"][1];
    assert_eq!(numbers(&lqr["held"]), [0.0, 1.0, 1.0]);
    // The intervals are Clopper–Pearson's at 90 %, which have closed forms here: 1 of 3 has
    // the lower end p with 1 − (1 − p)³ = 0.05, 2 of 3 the upper end p with 1 − p³ = 0.05, and
    // 3 of 3 the lower end p with p³ = 0.05.
    let (lo, hi) = (numbers(&ismc["lo"]), numbers(&ismc["hi"]));
    assert!(
        (lo[0] - (1.0 - 0.95_f64.powf(1.0 / 3.0))).abs() < 1e-9,
        "{lo:?}"
    );
    assert!((hi[1] - 0.95_f64.powf(1.0 / 3.0)).abs() < 1e-9, "{hi:?}");
    assert!((lo[2] - 0.05_f64.powf(1.0 / 3.0)).abs() < 1e-9, "{lo:?}");
    // 0 of 3 and 3 of 3 reach the ends.
    assert_eq!(numbers(&lqr["lo"])[0], 0.0);
    assert_eq!(numbers(&ismc["hi"])[2], 1.0);
    // A bad cell is refused, naming the file and the line.
    let bad = std::fs::read_to_string(d.join("sweep.csv"))
        .expect("csv")
        .replacen(",2,0.004,", ",two,0.004,", 1);
    std::fs::write(d.join("sweep.csv"), bad).expect("csv");
    let o = twip(&["view", "hw"], &dir);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("sweep.csv line 2") && stderr(&o).contains("`two`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_long_sampled_run_keeps_its_first_ticks_and_says_so() {
    use twip::io::view::data::MAX_TICKS;
    let dir = temp_dir("view", "ticks");
    let n = MAX_TICKS + 10;
    let rows: Vec<String> = (0..n)
        .map(|i| format!("{},0,0,0,{}", i as f64 * 0.004, i % 7))
        .collect();
    let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
    folder(&dir, "long", "t,x1,x3,x5,cmd_l", &refs, "completed");
    let o = twip(&["view", "long"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = &page_data(&dir.join("long/view.html"))["scenarios"][0]["runs"][0];
    assert_eq!(numbers(&run["ticks"]).len(), MAX_TICKS);
    assert_eq!(numbers(&run["at_ticks"]["cmd_l"]).len(), MAX_TICKS);
    let notes = run["notes"].to_string();
    assert!(
        notes.contains(&format!("first {MAX_TICKS} of {n} ticks")),
        "{notes}"
    );
    // The states are still the whole run's.
    assert_eq!(
        *numbers(&run["t"]).last().expect("t"),
        (n - 1) as f64 * 0.004
    );
}
