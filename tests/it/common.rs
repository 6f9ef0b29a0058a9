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
