//! Memory is bounded by the scenario, not by its length: a one-hour run at dt = 1 ms streams its
//! trace to disk and stays under 50 MB resident.

use std::process::Command;

/// Runs the binary and returns (success, peak resident set size in KiB) from wait4's rusage.
// The child is reaped by wait4 itself (std's `wait` has no rusage), hence the allow.
#[allow(clippy::zombie_processes)]
fn run_measured(args: &[&str], dir: &std::path::Path) -> (bool, i64) {
    let child = Command::new(env!("CARGO_BIN_EXE_twip"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: an all-zero rusage is a valid value of this plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: pid is our own child, not yet waited for; status and usage are valid pointers.
    let rc = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(rc, pid, "wait4");
    (
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        usage.ru_maxrss,
    )
}

#[test]
fn a_one_hour_run_stays_under_50_mb() {
    let dir = std::env::temp_dir().join(format!("twip-memory-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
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
    assert_eq!(rows, 1 + 36_001, "3.6 million steps, every 100th written");
    assert!(rss_kib < 50 * 1024, "{rss_kib} KiB");
    let _ = std::fs::remove_dir_all(&dir);
}
