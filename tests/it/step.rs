//! The hot path (`Run::step`, which steps the loop in the coordinates (x, q̂, s)) against
//! the definition of the loop (`ClosedLoop::deriv` in (x, q̂, z)) under the generic RK4 step.
//! RK4 commutes with linear changes of variables, so the two must agree to rounding; a wrong
//! entry in the hot path's matrices would show at 1e-4 or more within a second.

use std::path::Path;

use twip::ismc::ControllerKind;
use twip::rk4::rk4_step;
use twip::scenario::Scenario;
use twip::sim::{LoopState, Run};

fn scenario(index: usize, edits: &[(&str, &str)]) -> Scenario {
    let mut text = twip::paper::EMBEDDED_DECOUPLED[index].1.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    Scenario::from_toml(&text, Path::new("step.toml")).expect("valid scenario")
}

/// Largest |difference| over 3 s at dt = 1 ms, relative to the largest |state|.
fn hot_path_vs_definition(s: &Scenario, kind: ControllerKind) -> f64 {
    let cl = s.closed_loop(kind).expect("loop");
    let dt = 1e-3;
    let mut run = Run::new(&cl, dt, &s.sim.x0).expect("run");
    let mut x: LoopState = cl.initial_state(&s.sim.x0);
    let mut f = |t: f64, x: &LoopState| cl.deriv(t, x);
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for k in 0..3000 {
        let sample = run.step();
        assert_eq!(sample.t, k as f64 * dt);
        x = rk4_step(&mut f, k as f64 * dt, &x, dt);
        worst = worst.max((run.state() - x).amax());
        scale = scale.max(x.amax());
    }
    worst / scale
}

#[test]
fn hot_path_matches_the_loop_definition_for_every_law_and_option() {
    let cases: Vec<(&str, Scenario, ControllerKind)> = vec![
        ("regulation, ISMC", scenario(0, &[]), ControllerKind::Ismc),
        (
            "regulation, state feedback",
            scenario(0, &[]),
            ControllerKind::StateFeedback,
        ),
        (
            "continuous disturbance, ISMC",
            scenario(1, &[]),
            ControllerKind::Ismc,
        ),
        (
            "continuous disturbance, observer fed the commanded torque",
            scenario(
                1,
                &[(
                    "observer_input = \"applied\"",
                    "observer_input = \"commanded\"",
                )],
            ),
            ControllerKind::Ismc,
        ),
        (
            "continuous disturbance, tanh switching",
            scenario(
                1,
                &[("switching = \"boundary_layer\"", "switching = \"tanh\"")],
            ),
            ControllerKind::Ismc,
        ),
        (
            "parameter variation ramped over 2 s",
            scenario(3, &[("# ramp = 10.0", "ramp = 2.0")]),
            ControllerKind::Ismc,
        ),
    ];
    for (name, s, kind) in &cases {
        let rel = hot_path_vs_definition(s, *kind);
        println!("{name}: max |hot path − definition| / max |state| = {rel:.2e}");
        assert!(rel < 1e-10, "{name}: {rel:e}");
    }
}

#[test]
fn run_reports_time_steps_and_state() {
    let s = scenario(0, &[]);
    let cl = s.closed_loop(ControllerKind::Ismc).expect("loop");
    let mut run = Run::new(&cl, 0.01, &s.sim.x0).expect("run");
    assert!((run.state() - cl.initial_state(&s.sim.x0)).amax() < 1e-15);
    let first = run.step();
    assert_eq!((first.t, first.x), (0.0, s.sim.x0));
    for _ in 0..9 {
        run.step();
    }
    assert_eq!(run.steps_taken(), 10);
    assert!((run.t() - 0.1).abs() < 1e-15 && run.is_finite());
    assert!(Run::new(&cl, 0.0, &s.sim.x0).is_err());
    assert!(Run::new(&cl, -1e-3, &s.sim.x0).is_err());
}
