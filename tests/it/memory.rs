//! Memory is bounded by the scenario, not by its length: a one-hour run at dt = 1 ms streams its
//! trace to disk and stays under 50 MB resident.

use std::process::Command;

/// Runs the binary and returns (success, peak resident set size in KiB).
///
/// The peak is the child's own `VmHWM` from `/proc/<pid>/status`, read every 5 ms while it
/// runs (the last reading before exit). wait4's `ru_maxrss` cannot be used here: Linux
/// carries the parent's high-water mark into a child spawned with a shared address space, and
/// this test binary is large while the other tests run.
fn run_measured(args: &[&str], dir: &std::path::Path) -> (bool, i64) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_twip"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak_kib = 0;
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            return (status.success(), peak_kib);
        }
        if let Ok(text) = std::fs::read_to_string(&status_file)
            && let Some(kib) = text
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<i64>().ok())
        {
            peak_kib = peak_kib.max(kib);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[test]
fn a_one_hour_run_stays_under_50_mb() {
    let dir = crate::common::temp_dir("memory", "hour");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/continuous.toml"
    ))
    .expect("config")
    .replace("t_end = 50.0 ", "t_end = 3600.0")
    .replace(
        "controllers = [\"ismc\", \"state_feedback\"]",
        "controllers = [\"ismc\"]",
    );
    assert!(text.contains("t_end = 3600.0"));
    std::fs::write(dir.join("hour.toml"), text).expect("write");
    let (ok, rss_kib) = run_measured(&["run", "hour.toml", "--out", "o", "--every", "100"], &dir);
    let rows = std::fs::read_to_string(dir.join("o/continuous/trace_ismc.csv"))
        .expect("trace")
        .lines()
        .count();
    println!(
        "one hour at dt = 1 ms: peak RSS {:.1} MB, {rows} trace rows",
        rss_kib as f64 / 1024.0
    );
    assert!(ok);
    assert!(rss_kib > 0, "the child's VmHWM was never read");
    assert_eq!(rows, 1 + 36_001, "3.6 million steps, every 100th written");
    assert!(rss_kib < 50 * 1024, "{rss_kib} KiB");
}
