//! The paper's Tables 2–4 reproduced under docs/reproduction.md, and its check values.
//!
//! Run with `cargo test --test it paper:: -- --nocapture` to see the side-by-side tables.

use std::path::Path;

use twip::ismc::ControllerKind;
use twip::paper::{
    ClaimId, EMBEDDED_DECOUPLED, IndexKind, PaperDesign, PaperReport, PaperScenario,
};
use twip::scenario::Scenario;

use crate::common::{edited, paper_report};

fn report() -> &'static PaperReport {
    paper_report(PaperDesign::Decoupled)
}

/// Cells this reading of the paper cannot bring within a factor 2, with the ratio measured
/// when they were named, and why.
const UNREACHED: [(u8, IndexKind, ControllerKind, usize, f64, &str); 2] = [
    (
        3,
        IndexKind::Itse,
        ControllerKind::StateFeedback,
        2,
        6.36,
        "decoupled K: its yaw channel leaves x5 a steady error of 0.028 under the left-wheel step, \
      where the paper's (coupled) K leaves 0.01 (docs/reproduction.md §2b)",
    ),
    (
        3,
        IndexKind::Itae,
        ControllerKind::StateFeedback,
        2,
        2.87,
        "the same steady yaw error, integrated with weight t over 10–30 s",
    ),
];

fn label(c: &twip::paper::Comparison) -> String {
    format!(
        "Table {} {} {} x{}",
        c.cell.table,
        c.cell.index.name(),
        c.cell.controller.name(),
        [1, 3, 5][c.cell.output]
    )
}

fn unreached(
    c: &twip::paper::Comparison,
) -> Option<&'static (u8, IndexKind, ControllerKind, usize, f64, &'static str)> {
    UNREACHED.iter().find(|u| {
        (u.0, u.1, u.2, u.3) == (c.cell.table, c.cell.index, c.cell.controller, c.cell.output)
    })
}

#[test]
fn tables_2_and_3_reproduced() {
    // Every cell of Tables 2–3 within a factor 2 of the paper's printed value, except the two
    // named in UNREACHED.
    let r = report();
    let mut checked = 0;
    for c in r.comparisons.iter().filter(|c| c.cell.table <= 3) {
        let ours = c.ours.expect("every run of Tables 2–3 completes");
        let ratio = c.ratio.expect("ratio");
        if let Some(u) = unreached(c) {
            println!(
                "{}: ours {ours:.4} vs paper {} (×{ratio:.2}) — not reached: {}",
                label(c),
                c.cell.paper,
                u.5
            );
            continue;
        }
        println!(
            "{}: ours {ours:.4} vs paper {} (×{ratio:.2})",
            label(c),
            c.cell.paper
        );
        assert!(
            (0.5..=2.0).contains(&ratio),
            "{}: ours {ours} vs paper {} (×{ratio:.2})",
            label(c),
            c.cell.paper
        );
        checked += 1;
    }
    assert_eq!(checked, 24 - UNREACHED.len());
}

#[test]
fn regression_unreached_cells_keep_their_ratios() {
    // The two cells this reading cannot bring within ×2 keep the ratio measured when they were
    // named (to 5 %): a pin on our own output, so that a change that moves them shows.
    let r = report();
    let mut seen = 0;
    for c in r.comparisons.iter().filter(|c| c.cell.table <= 3) {
        if let Some(&(.., measured, _)) = unreached(c) {
            let ratio = c.ratio.expect("ratio");
            println!("{}: ×{ratio:.3}, pinned at ×{measured}", label(c));
            assert!(
                (ratio / measured - 1.0).abs() < 0.05,
                "{}: ratio {ratio} drifted from {measured}",
                label(c)
            );
            seen += 1;
        }
    }
    assert_eq!(seen, UNREACHED.len());
}

#[test]
fn ismc_beats_state_feedback_in_every_cell_of_tables_2_and_3() {
    let r = report();
    for c in r
        .comparisons
        .iter()
        .filter(|c| c.cell.table <= 3 && c.cell.controller == ControllerKind::Ismc)
    {
        let lqr = r
            .comparisons
            .iter()
            .find(|o| {
                o.cell.table == c.cell.table
                    && o.cell.index == c.cell.index
                    && o.cell.output == c.cell.output
                    && o.cell.controller == ControllerKind::StateFeedback
            })
            .expect("LQR cell");
        let (a, b) = (c.ours.expect("ran"), lqr.ours.expect("ran"));
        println!(
            "Table {} {} x{}: ISMC {a:.4} < LQR {b:.4}",
            c.cell.table,
            c.cell.index.name(),
            [1, 3, 5][c.cell.output]
        );
        assert!(a < b);
    }
}

#[test]
fn parameter_case_outcome_as_measured() {
    // docs/reproduction.md §7: at +45 % the state-feedback loop falls, the ISMC holds.
    let r = report();
    let parameter = PaperScenario::Parameter.name();
    let ismc = twip::batch::find(&r.runs, parameter, ControllerKind::Ismc).expect("run");
    let sf = twip::batch::find(&r.runs, parameter, ControllerKind::StateFeedback).expect("run");
    println!(
        "parameter: ISMC {}, state feedback {}",
        ismc.summary.outcome, sf.summary.outcome
    );
    assert!(ismc.summary.outcome.completed());
    match sf.summary.outcome {
        twip::sim::Outcome::Fell { t, pitch } => {
            assert!((3.0..6.0).contains(&t), "fell at {t}");
            assert!(pitch.abs() >= std::f64::consts::FRAC_PI_2);
        }
        other => panic!("state feedback should fall at +45 %, got {other}"),
    }
    // The paper's claims: observer and output settling hold, the five-fold claim does not at
    // +45 % (the "LQR" loop falls) but does just inside the "LQR" loop's edge.
    let expected = [
        (ClaimId::ObserverConverges, true),
        (ClaimId::OutputsSettle, true),
        (ClaimId::IsmcRejectsConstant, true),
        (ClaimId::LqrSteadyErrors, false),
        (ClaimId::ParameterFiveTimesFaster, false),
        (ClaimId::EdgeFiveTimesFaster, true),
    ];
    for (id, held) in expected {
        let c = r.claim(id).expect("judged");
        println!(
            "claim {id:?}: {} — {}",
            c.ours,
            if c.held { "held" } else { "not held" }
        );
        assert_eq!(c.held, held, "{id:?}: {c:?}");
    }
    assert_eq!(r.claims.len(), expected.len());
    // docs/reproduction.md §7: the state-feedback loop holds to about +30 %; Table 4 is taken there.
    let edge = r.edge.as_ref().expect("the literal run is past the edge");
    println!("edge: {} → Table 4 at scale {:.4}", edge.limit, edge.scale);
    assert!((1.25..1.40).contains(&edge.scale));
    assert!(edge.runs.iter().all(|run| twip::sweep::holds(&run.summary)));
    // There the ISMC's ITSE row is within a factor 2 of Table 4's.
    for c in edge
        .comparisons
        .iter()
        .filter(|c| c.cell.controller == ControllerKind::Ismc && c.cell.index == IndexKind::Itse)
    {
        let ratio = c.ratio.expect("completed");
        println!("edge ISMC ITSE x{}: ×{ratio:.2}", [1, 3, 5][c.cell.output]);
        assert!((0.5..=2.0).contains(&ratio));
    }
}

fn regulation_with(edit: &str) -> Scenario {
    let text = EMBEDDED_DECOUPLED[0].1.to_string() + edit;
    Scenario::from_toml(&text, Path::new("regulation.toml")).expect("valid edit")
}

fn itse_x(s: &Scenario, out: usize) -> f64 {
    s.run(ControllerKind::Ismc, &mut ()).expect("runs").outputs[out].itse
}

/// docs/reproduction.md gives these as "≈" values of two significant digits; each must hold to 5 %.
fn near(ours: f64, check: f64) -> bool {
    (ours / check - 1.0).abs() <= 0.05
}

#[test]
fn reproduction_md_check_values() {
    let base = regulation_with("");
    let (x1, x3) = (itse_x(&base, 0), itse_x(&base, 1));
    println!("regulation ITSE x1 = {x1:.5} (≈ 0.063), x3 = {x3:.6} (≈ 0.0043)");
    assert!(near(x1, 0.063) && near(x3, 0.0043));

    // With b4 as printed, ITSE(x3) ≈ 0.0024 (docs/reproduction.md §1).
    let text = edited(
        EMBEDDED_DECOUPLED[0].1,
        "b4_sign = \"physical\"",
        "b4_sign = \"as_printed\"",
    );
    let printed = Scenario::from_toml(&text, Path::new("r.toml")).expect("valid");
    let x3p = itse_x(&printed, 1);
    println!("b4 as printed: ITSE x3 = {x3p:.6} (≈ 0.0024)");
    assert!(near(x3p, 0.0024));

    // Continuous disturbance: δ = 0.01 gives ITAE(x1) ≈ 0.59 (§4); the commanded observer input
    // gives ≈ 8.9 (§5).
    let cont = EMBEDDED_DECOUPLED[1].1;
    let itae = |text: &str| {
        let s = Scenario::from_toml(text, Path::new("c.toml")).expect("valid");
        s.run(ControllerKind::Ismc, &mut ()).expect("runs").outputs[0].itae
    };
    let d01 = itae(&edited(cont, "delta = 0.1 ", "delta = 0.01"));
    let cmd = itae(&edited(
        cont,
        "observer_input = \"applied\"",
        "observer_input = \"commanded\"",
    ));
    println!(
        "continuous ITAE x1: δ = 0.01 → {d01:.3} (≈ 0.59); commanded input → {cmd:.3} (≈ 8.9)"
    );
    assert!(near(d01, 0.59) && near(cmd, 8.9));

    // Robust (Tits–Yang) placement of all six poles mixes yaw with pitch: ITSE(x5) ≈ 0.098 in
    // regulation (§2).
    let robust = edited(
        EMBEDDED_DECOUPLED[0].1,
        "placement = \"decoupled\"",
        "placement = \"robust\"",
    );
    let robust = Scenario::from_toml(&robust, Path::new("r.toml")).expect("valid");
    let x5 = itse_x(&robust, 2);
    println!("robust placement: regulation ITSE x5 = {x5:.4} (≈ 0.098)");
    assert!(near(x5, 0.098));
}
