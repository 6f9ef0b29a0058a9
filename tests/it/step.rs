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

#[test]
fn a_loop_at_rest_never_holds_a_value_below_the_flush_threshold() {
    // Over 800 s of regulation the state decays by some 98 orders of magnitude. Every value
    // below 1e-100 is set to exactly zero after each step, so no subnormal number (below
    // 2.2e-308, where arithmetic gets some 30 times dearer) ever appears: each state is 0 or
    // at least 1e-100 in size. (What remains at the end depends on rounding: the states may
    // all be zero, or a velocity of ~3e-98 may stay, its increment dt·x2 lost below the
    // threshold each step. Either is 98 orders below anything that matters.)
    let text = twip::paper::EMBEDDED_DECOUPLED[0].1;
    let s = Scenario::from_toml(text, Path::new("r.toml")).expect("valid");
    let cl = s.closed_loop(ControllerKind::Ismc).expect("loop");
    let mut run = twip::sim::Run::new(&cl, 1e-3, &s.sim.x0).expect("run");
    let mut smallest = f64::INFINITY;
    let mut zeros = 0usize;
    for _ in 0..800_000 {
        // The states the step computes on: x, q̂ and s (z = s − G·x̂ is derived from them).
        let q = run.state().fixed_rows::<3>(6).into_owned();
        let sample = run.step();
        for v in sample.x.iter().chain(q.iter()).chain(sample.s.iter()) {
            if *v == 0.0 {
                zeros += 1;
            } else {
                smallest = smallest.min(v.abs());
            }
        }
    }
    let end = run.state();
    println!(
        "smallest nonzero |x|, |q̂|, |s| {smallest:.2e}; {zeros} zero values on the way; final max |(x, q̂, z)| {:.1e}",
        end.amax()
    );
    assert!(
        smallest >= 1e-100,
        "a value below the threshold survived: {smallest:e}"
    );
    assert!(zeros > 0, "nothing was ever flushed");
    assert!(end.amax() < 1e-95, "{end}");
}

#[test]
fn the_samples_estimate_is_the_observers_estimate_bit_for_bit() {
    // The hot path computes x̂ = Fy·y + F1·q̂ (Eq. 65) from its own copy of the observer's
    // matrices; it must give the very bits of `TwipObserver::estimate` on the same (y, q̂).
    let s = scenario(1, &[]);
    let cl = s.closed_loop(ControllerKind::Ismc).expect("loop");
    let mut run = Run::new(&cl, 1e-3, &s.sim.x0).expect("run");
    for k in 0..2000 {
        let state = run.state();
        let q = state.fixed_rows::<3>(6).into_owned();
        let sample = run.step();
        let expected = cl.observer().estimate(&q, &twip::sim::measure(&sample.x));
        assert_eq!(sample.xhat, expected, "step {k}");
    }
}

#[test]
fn the_samples_disturbance_is_the_disturbance_bit_for_bit() {
    // `Run` evaluates the disturbance ahead, eight stage times at once in lanes; each value
    // must be the bits of `Disturbance::at` at its time: the continuous scenario's 0.3 sin t
    // and 0.3 cos t (past 9π/4, where the lanes take over from libm, and on to 60 s), with a
    // windowed constant added on the left wheel that switches on and off mid-block.
    let s = scenario(
        1,
        &[(
            "[[disturbance.right]]",
            "[[disturbance.left]]\nkind = \"constant\"\namplitude = -0.1\nstart = 12.0005\nstop = 41.0\n\n[[disturbance.right]]",
        )],
    );
    let cl = s.closed_loop(ControllerKind::Ismc).expect("loop");
    let mut run = Run::new(&cl, 1e-3, &s.sim.x0).expect("run");
    let mut windowed = 0;
    for k in 0..60_000 {
        let sample = run.step();
        let expected = cl.disturbance().at(sample.t);
        assert_eq!(
            (sample.d[0].to_bits(), sample.d[1].to_bits()),
            (expected[0].to_bits(), expected[1].to_bits()),
            "step {k}, t = {}",
            sample.t
        );
        windowed += usize::from((12.0005..41.0).contains(&sample.t));
    }
    assert_eq!(windowed, 28_999);
}
