//! The project's C anchor (`benches/c-anchor/loop.c`, the speed yardstick) computes twip's
//! loop: built with gcc against the header `examples/c_anchor.rs` writes, it reaches twip's
//! loop state at t = 10 s to 1e-12 (and to 1e-9 of the decayed state), and a header with one gain moved by 1e-9 does not.

#[allow(dead_code)]
#[path = "../../examples/c_anchor.rs"]
mod writer;

use std::path::Path;
use std::process::Command;

/// Builds loop.c against `header` in `dir` and runs `loop check`: (passed, its line).
fn check(dir: &Path, header: &str) -> (bool, String) {
    std::fs::write(dir.join("twip_loop.h"), header).expect("header");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/c-anchor/loop.c");
    let exe = dir.join("loop");
    let gcc = Command::new("gcc")
        .args(["-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(dir)
        .arg(&src)
        .args(["-lm", "-o"])
        .arg(&exe)
        .output()
        .expect("gcc runs (the C anchor needs it)");
    assert!(
        gcc.status.success(),
        "{}",
        String::from_utf8_lossy(&gcc.stderr)
    );
    let run = Command::new(&exe).arg("check").output().expect("loop runs");
    (
        run.status.success(),
        String::from_utf8_lossy(&run.stdout).trim().to_string(),
    )
}

#[test]
fn the_c_loop_reaches_twips_state_at_10_s() {
    let dir = crate::common::temp_dir("c_anchor", "loop");
    let header = writer::header().expect("header");
    let (ok, line) = check(&dir, &header);
    println!("loop.c: {line}");
    assert!(ok, "{line}");
    let worst: f64 = line
        .split("states = ")
        .nth(1)
        .and_then(|v| v.split(',').next())
        .and_then(|v| v.parse().ok())
        .expect("a number");
    assert!(worst <= 1e-12, "{worst}");
    // One gain of K moved by 1e-9 relative: the check sees it.
    let start = header.find("static const double K[] = { ").expect("K") + 28;
    let end = start + header[start..].find(',').expect("first entry");
    let k0: f64 = header[start..end].parse().expect("K[0]");
    let moved = format!(
        "{}{:e}{}",
        &header[..start],
        k0 * (1.0 + 1e-9),
        &header[end..]
    );
    let (ok, line) = check(&dir, &moved);
    println!("K[0]·(1 + 1e-9): {line}");
    assert!(!ok, "a moved gain passed: {line}");
}
