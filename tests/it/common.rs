//! Helpers shared by the test modules.

use std::sync::OnceLock;

use twip::batch::OutputOptions;
use twip::paper::{PaperDesign, PaperReport, run_paper};

/// `text` with `from` replaced by `to` once; panics when `from` is not in the text, so a test
/// never runs an unedited scenario while believing it edited it.
pub fn edited(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "the text to edit has no `{from}`; the shipped scenario changed"
    );
    text.replacen(from, to, 1)
}

/// The paper run of one design, made once per test binary and shared by every test.
pub fn paper_report(design: PaperDesign) -> &'static PaperReport {
    static DECOUPLED: OnceLock<PaperReport> = OnceLock::new();
    static RECOVERED: OnceLock<PaperReport> = OnceLock::new();
    let cell = match design {
        PaperDesign::Decoupled => &DECOUPLED,
        PaperDesign::Recovered => &RECOVERED,
    };
    cell.get_or_init(|| {
        let scenarios = design.scenarios().expect("shipped configs parse");
        let out = OutputOptions {
            dir: None,
            every: 1,
        };
        let r = run_paper(&scenarios, &out, design.label()).expect("paper runs");
        println!("{}", r.to_markdown());
        r
    })
}

/// Runs the `twip` binary in `dir`.
pub fn twip(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_twip"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// A fresh temporary folder for test `name` of module `module`, removed when the test is done
/// with it; kept, for a look at what the tool wrote, when the test fails.
pub fn temp_dir(module: &str, name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("twip-{module}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    Scratch(dir)
}

/// A test's temporary folder (see [`temp_dir`]).
pub struct Scratch(std::path::PathBuf);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A process's standard output as text.
pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A process's standard error as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A shipped scenario file's text (`configs/NAME`).
pub fn shipped(name: &str) -> String {
    std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs")
            .join(name),
    )
    .expect("shipped config")
}

/// A spread of factors in [1 − spread, 1 + spread] (a fixed sequence, not the sweep's).
pub fn factors(seed: u64, spread: f64) -> [f64; 11] {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1);
    std::array::from_fn(|_| {
        z ^= z >> 31;
        z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z ^= z >> 29;
        1.0 + spread * (2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0)
    })
}

/// Every bit of a summary, as text to compare (`{:?}` of an f64 round-trips and tells −0
/// from +0, which `==` does not).
pub fn bits(s: &twip::sim::RunSummary) -> String {
    format!("{s:?}")
}
