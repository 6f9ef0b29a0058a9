//! The paper's Tables 2–3 under K_paper, the gain recovered from the paper's own numbers
//! (docs/reproduction.md §2b), shipped as `configs/recovered/*.toml`.
//!
//! `k_paper_cells_do_not_drift` is a regression test: its values are this crate's own output
//! when K_paper was added, pinned so that a change anywhere in the chain shows.

use twip::ismc::ControllerKind;
use twip::paper::{ClaimId, PaperDesign, PaperReport};

use crate::common::paper_report;

fn report() -> &'static PaperReport {
    paper_report(PaperDesign::Recovered)
}

#[test]
fn k_paper_has_the_papers_poles() {
    let scenarios = PaperDesign::Recovered.scenarios().expect("parse");
    let achieved = &scenarios[0].design.feedback.achieved;
    let err = twip::place::pole_mismatch(&twip::design::paper_poles(), achieved);
    println!("eig(A − B·K_paper) = {achieved:?}, relative mismatch {err:.1e}");
    // K_paper is printed to six decimals, so its poles match to about 1e-5.
    assert!(err < 2e-5);
}

#[test]
fn k_paper_reaches_what_reproduction_md_says() {
    let r = report();
    for c in r.comparisons.iter().filter(|c| c.cell.table <= 3) {
        let ratio = c.ratio.expect("Tables 2–3 complete");
        // §2b: every cell of Tables 2 and 3 within a factor 1.7 of the paper ...
        assert!(
            (1.0 / 1.7..=1.7).contains(&ratio),
            "{:?}: ×{ratio:.2}",
            c.cell
        );
        // ... and Table 2's "LQR" row within 6 %.
        if c.cell.table == 2 && c.cell.controller == ControllerKind::StateFeedback {
            assert!((ratio - 1.0).abs() <= 0.06, "{:?}: ×{ratio:.3}", c.cell);
        }
    }
    // §2b: under +45 % parameters both controllers fall with it.
    for c in r.comparisons.iter().filter(|c| c.cell.table == 4) {
        assert!(c.ours.is_none(), "{:?} should have fallen", c.cell);
    }
    // With K_paper the "LQR" steady errors of the text (0.02, 0.01) are held.
    let c = r.claim(ClaimId::LqrSteadyErrors).expect("judged");
    println!("\"LQR\" steady errors with K_paper: {}", c.ours);
    assert!(c.held, "{c:?}");
}

/// The 24 cells of Tables 2–3 under K_paper as measured when K_paper was added (dt = 1 ms,
/// trapezoidal indices): a change of the model, design, observer, ISMC or indices moves them.
const MEASURED: [(&str, &str, &str, &str, f64); 24] = [
    ("continuous", "itse", "ismc", "x1", 0.06168720906971333),
    ("continuous", "itse", "ismc", "x3", 0.005200008649160792),
    ("continuous", "itse", "ismc", "x5", 0.019410092055574032),
    (
        "continuous",
        "itse",
        "state_feedback",
        "x1",
        0.2291286025746392,
    ),
    (
        "continuous",
        "itse",
        "state_feedback",
        "x3",
        0.01607745499778729,
    ),
    (
        "continuous",
        "itse",
        "state_feedback",
        "x5",
        0.6876215722711218,
    ),
    ("continuous", "itae", "ismc", "x1", 1.1228513532164128),
    ("continuous", "itae", "ismc", "x3", 0.2998358639985967),
    ("continuous", "itae", "ismc", "x5", 1.6978207111808992),
    (
        "continuous",
        "itae",
        "state_feedback",
        "x1",
        13.404931724152652,
    ),
    (
        "continuous",
        "itae",
        "state_feedback",
        "x3",
        3.4483569206514573,
    ),
    (
        "continuous",
        "itae",
        "state_feedback",
        "x5",
        26.215964977532188,
    ),
    ("constant", "itse", "ismc", "x1", 0.06143194719473126),
    ("constant", "itse", "ismc", "x3", 0.00514740025153766),
    ("constant", "itse", "ismc", "x5", 0.01830581458264044),
    (
        "constant",
        "itse",
        "state_feedback",
        "x1",
        0.20726173314943402,
    ),
    (
        "constant",
        "itse",
        "state_feedback",
        "x3",
        0.005644433463760613,
    ),
    (
        "constant",
        "itse",
        "state_feedback",
        "x5",
        0.05903685749921137,
    ),
    ("constant", "itae", "ismc", "x1", 0.5359321815816841),
    ("constant", "itae", "ismc", "x3", 0.1665966447133447),
    ("constant", "itae", "ismc", "x5", 0.43616246404679027),
    (
        "constant",
        "itae",
        "state_feedback",
        "x1",
        8.624455822823133,
    ),
    (
        "constant",
        "itae",
        "state_feedback",
        "x3",
        0.3767977297417325,
    ),
    (
        "constant",
        "itae",
        "state_feedback",
        "x5",
        4.813238739836619,
    ),
];

#[test]
fn regression_k_paper_cells_do_not_drift() {
    let rows = report().table_rows();
    for (scenario, index, controller, output, measured) in MEASURED {
        let row = rows
            .iter()
            .find(|r| {
                r.scenario == scenario
                    && r.index == index
                    && r.controller == controller
                    && r.output == output
            })
            .expect("cell");
        let ours: f64 = row.ours.parse().expect("a number");
        // 1e-6 relative: rounding across platforms and compilers, nothing more.
        assert!(
            (ours / measured - 1.0).abs() < 1e-6,
            "{scenario} {index} {controller} {output}: {ours} vs {measured}"
        );
    }
}
