//! Regulate the TWIP from the paper's initial state with the library alone (no CLI, no files):
//! design K, the observer and the ISMC, simulate 10 s, and check that it settled.
//!
//! Run with `cargo run --release --example regulate`.

use twip::design::{Design, DesignSpec};
use twip::disturbance::Disturbance;
use twip::ismc::ControllerKind;
use twip::model::State;
use twip::sim::{ClosedLoop, ObserverInput, SimConfig, simulate};
use twip::variation::PlantSchedule;

fn main() -> twip::Result<()> {
    // The paper's design: Table 1, poles (−6, −4.5, −3 ± 0.5i, −1.5 ± 0.25i), observer poles
    // (−20, −18, −16), μ = 2, k = 3, δ = 0.1.
    let design = Design::new(DesignSpec::default())?;
    println!("K = {}", design.feedback.k);

    let plant = PlantSchedule::fixed(design.spec.params, design.spec.b4_sign)?;
    let closed_loop = ClosedLoop::from_design(
        &design,
        ControllerKind::Ismc,
        plant,
        Disturbance::none(),
        ObserverInput::Applied,
    )?;
    let x0 = State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0);
    let config = SimConfig::new(1e-3, 10.0, x0)?;
    let mut trace = Vec::new();
    let run = simulate(&closed_loop, &config, &mut trace)?;

    let last = trace.last().expect("a run has samples");
    println!("outcome: {}", run.outcome);
    for (name, e) in ["x1", "x3", "x5"].iter().zip(&run.outputs) {
        println!(
            "{name}: ITSE {:.4}, ITAE {:.4}, settled by {:.2} s",
            e.itse,
            e.itae,
            e.settling_time.unwrap_or(f64::INFINITY)
        );
    }
    println!("x(10 s) = {:.2e}", last.x.transpose());

    assert!(run.outcome.completed(), "the pendulum must not fall");
    assert!(
        last.x.amax() < 1e-3,
        "the state must be regulated to the origin"
    );
    assert!(
        run.outputs
            .iter()
            .all(|e| e.settling_time.is_some_and(|t| t < 6.0)),
        "every output must settle within 6 s"
    );
    Ok(())
}
