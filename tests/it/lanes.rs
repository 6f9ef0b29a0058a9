//! The lane engine (`simulate_lanes`, several runs stepped together in SIMD lanes) against
//! the scalar engine (`simulate`): every summary must be the same, bit for bit, whatever the
//! mix of runs in a batch, their order, and how many lanes refill as runs end.

use std::path::Path;

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sim::{ClosedLoop, RunSummary, SimConfig, simulate, simulate_lanes};
use twip::variation::{PlantSchedule, Variation};

use crate::common::{bits, edited, factors};

fn scenario(index: usize, edits: &[(&str, &str)]) -> Scenario {
    let mut text = twip::paper::EMBEDDED_DECOUPLED[index].1.to_string();
    for (from, to) in edits {
        text = edited(&text, from, to);
    }
    Scenario::from_toml(&text, Path::new("lanes.toml")).expect("valid scenario")
}

/// `cl` with its plant's parameters scaled by `factors` (as a Monte-Carlo sample does), from
/// t = 0 or over a ramp.
fn perturbed(s: &Scenario, cl: &ClosedLoop, factors: [f64; 11], ramp: Option<f64>) -> ClosedLoop {
    let plant = PlantSchedule::new(
        s.design.spec.params,
        s.design.spec.b4_sign,
        Variation { factors, ramp },
    )
    .expect("valid variation");
    ClosedLoop::new(
        plant,
        *cl.observer(),
        *cl.controller(),
        cl.disturbance().clone(),
        cl.observer_input(),
    )
}

/// The runs of the comparison: loops and configs, with a name each.
fn cases() -> Vec<(String, ClosedLoop, SimConfig)> {
    let mut cases = Vec::new();
    let short = |s: &Scenario, t_end: f64, dt: f64| {
        SimConfig::new(dt, t_end, s.sim.x0).expect("valid config")
    };
    let reg = scenario(0, &[]);
    let reg_ismc = reg.closed_loop(ControllerKind::Ismc).expect("loop");
    // Monte-Carlo samples of the plant, ±30 %: most hold, some may not.
    for seed in 0..11 {
        let cl = perturbed(&reg, &reg_ismc, factors(seed, 0.3), None);
        cases.push((
            format!("regulation, sample {seed}"),
            cl,
            short(&reg, 6.0, 1e-3),
        ));
    }
    // An observer with a complex pair of poles: its Aq is not diagonal, so while it holds a
    // lane its batch computes the observer's rows in full, the other batches without the
    // TWIP's zero terms (`sim::lanes`).
    let complex = scenario(
        0,
        &[(
            "observer_poles = [-20.0, -18.0, -16.0]",
            "observer_poles = [[-18.0, 3.0], [-18.0, -3.0], -16.0]",
        )],
    );
    cases.insert(
        5,
        (
            "regulation, complex observer poles".into(),
            complex.closed_loop(ControllerKind::Ismc).expect("loop"),
            short(&complex, 6.0, 1e-3),
        ),
    );
    // Samples far enough out that the pendulum falls, at different times.
    for seed in 0..3 {
        let f = factors(100 + seed, 0.2).map(|v| v * 3.0);
        let cl = perturbed(&reg, &reg_ismc, f, None);
        cases.push((
            format!("regulation, plant ×3, {seed}"),
            cl,
            short(&reg, 6.0, 1e-3),
        ));
    }
    // A run of t_end seconds at dt = 1 ms from the plant state x0.
    let from = |t_end: f64, x0: [f64; 6]| {
        SimConfig::new(1e-3, t_end, twip::model::State::from(x0)).expect("valid")
    };
    cases.push((
        "pitch 1.3 rad, recovers (sin and cos reduced by π/2)".into(),
        reg_ismc.clone(),
        from(4.0, [0.0, 0.0, 1.3, 2.0, 0.0, 0.0]),
    ));
    // A start so far out that the torque overflows: the run ends with its state no longer
    // finite (not a fall), at the first step.
    cases.push((
        "x1(0) = 1e306: the state overflows".into(),
        reg_ismc.clone(),
        from(1.0, [1e306, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ));
    cases.push((
        "regulation, ramped variation".into(),
        perturbed(&reg, &reg_ismc, factors(7, 0.4), Some(1.5)),
        short(&reg, 4.0, 1e-3),
    ));
    cases.push((
        "regulation, state feedback, dt = 2 ms".into(),
        reg.closed_loop(ControllerKind::StateFeedback)
            .expect("loop"),
        short(&reg, 5.0, 2e-3),
    ));
    let cont = scenario(1, &[]);
    cases.push((
        "continuous disturbance".into(),
        cont.closed_loop(ControllerKind::Ismc).expect("loop"),
        short(&cont, 7.0, 1e-3),
    ));
    // Every switching function (the packs compute the boundary layer and sign; any other φ
    // goes lane by lane through `Switching::apply`).
    for switching in twip::ismc::Switching::ALL {
        let name = switching.name();
        let s = scenario(
            1,
            &[(
                "switching = \"boundary_layer\"",
                &format!("switching = \"{name}\""),
            )],
        );
        cases.push((
            format!("continuous disturbance, {name} switching"),
            s.closed_loop(ControllerKind::Ismc).expect("loop"),
            short(&s, 3.0, 1e-3),
        ));
    }
    let commanded = scenario(
        2,
        &[(
            "observer_input = \"applied\"",
            "observer_input = \"commanded\"",
        )],
    );
    cases.push((
        "constant disturbance, observer fed u".into(),
        commanded.closed_loop(ControllerKind::Ismc).expect("loop"),
        short(&commanded, 8.0, 1e-3),
    ));
    let param = scenario(3, &[]);
    cases.push((
        "parameter variation, lqr-like state feedback".into(),
        param
            .closed_loop(ControllerKind::StateFeedback)
            .expect("loop"),
        short(&param, 5.0, 1e-3),
    ));
    cases
}

fn outcome_name(s: &RunSummary) -> String {
    format!("{:?}", s.outcome)
}

#[test]
fn every_lane_gives_the_scalar_summary_bit_for_bit() {
    let cases = cases();
    let runs: Vec<(&ClosedLoop, &SimConfig)> = cases.iter().map(|(_, cl, c)| (cl, c)).collect();
    let lanes = simulate_lanes(&runs);
    assert_eq!(lanes.len(), cases.len());
    let mut fell = 0;
    for ((name, cl, config), lane) in cases.iter().zip(&lanes) {
        let scalar = simulate(cl, config, &mut ()).expect("runs");
        println!(
            "{name}: {} at {:.3} s, ITAE x3 {:.6e} (scalar {:.6e})",
            outcome_name(lane),
            lane.t_last,
            lane.outputs[1].itae,
            scalar.outputs[1].itae
        );
        assert_eq!(*lane, scalar, "{name}");
        fell += usize::from(!lane.outcome.completed());
    }
    // The mix must exercise lanes that end early and are refilled.
    assert!(fell >= 2, "only {fell} runs ended early");
}

#[test]
fn a_monte_carlo_set_one_design_many_plants_gives_the_scalar_summaries_bit_for_bit() {
    // Runs whose matrices are all the same (one design) share them in the batch, which then
    // multiplies by numbers, not packs: the products must keep their bits.
    let one_design = [
        "regulation, sample",
        "regulation, plant ×3",
        "pitch 1.3 rad",
        "x1(0) = 1e306",
        "regulation, ramped variation",
    ];
    let cases: Vec<_> = cases()
        .into_iter()
        .filter(|(name, ..)| one_design.iter().any(|p| name.starts_with(p)))
        .collect();
    assert_eq!(cases.len(), 11 + 3 + 3);
    let runs: Vec<(&ClosedLoop, &SimConfig)> = cases.iter().map(|(_, cl, c)| (cl, c)).collect();
    let lanes = simulate_lanes(&runs);
    let mut fell = 0;
    for ((name, cl, config), lane) in cases.iter().zip(&lanes) {
        let scalar = simulate(cl, config, &mut ()).expect("runs");
        assert_eq!(bits(lane), bits(&scalar), "{name}");
        fell += usize::from(!lane.outcome.completed());
    }
    assert!(fell >= 1, "no lane ended early and was refilled");
}

#[test]
fn results_do_not_depend_on_order_or_batch() {
    let cases = cases();
    let runs: Vec<(&ClosedLoop, &SimConfig)> = cases.iter().map(|(_, cl, c)| (cl, c)).collect();
    let forward = simulate_lanes(&runs);
    let mut reversed: Vec<_> = runs.clone();
    reversed.reverse();
    let mut backward = simulate_lanes(&reversed);
    backward.reverse();
    assert_eq!(forward, backward);
    // One at a time: a batch with seven idle lanes.
    for (i, run) in runs.iter().enumerate() {
        assert_eq!(simulate_lanes(&[*run])[0], forward[i], "{}", cases[i].0);
    }
    assert!(simulate_lanes(&[]).is_empty());
}

#[test]
fn runs_without_estimation_indices_lose_those_alone() {
    // A sweep turns the estimation tally off (its rows do not report it). Every other field
    // must keep its bits, in the scalar engine and in lanes, also when a batch mixes lanes
    // that tally the estimation errors with lanes that do not.
    let cases = cases();
    let quiet: Vec<SimConfig> = cases
        .iter()
        .map(|(_, _, c)| c.without_estimation_indices())
        .collect();
    let mixed: Vec<SimConfig> = cases
        .iter()
        .zip(&quiet)
        .enumerate()
        .map(|(i, ((_, _, full), quiet))| if i % 2 == 0 { *quiet } else { *full })
        .collect();
    let lanes = |configs: &[SimConfig]| {
        let runs: Vec<(&ClosedLoop, &SimConfig)> = cases
            .iter()
            .zip(configs)
            .map(|((_, cl, _), c)| (cl, c))
            .collect();
        simulate_lanes(&runs)
    };
    let (mixed_lanes, quiet_lanes) = (lanes(&mixed), lanes(&quiet));
    for (i, (name, cl, config)) in cases.iter().enumerate() {
        let full = simulate(cl, config, &mut ()).expect("runs");
        let without = simulate(cl, &quiet[i], &mut ()).expect("runs");
        assert!(full.estimation.is_some(), "{name}");
        assert_eq!(without.estimation, None, "{name}");
        assert_eq!(
            RunSummary {
                estimation: full.estimation,
                ..without
            },
            full,
            "{name}"
        );
        assert_eq!(quiet_lanes[i], without, "{name}");
        assert_eq!(
            mixed_lanes[i],
            if i % 2 == 0 { without } else { full },
            "{name}"
        );
    }
    println!(
        "{} runs without estimation indices: the other fields equal, scalar and lanes, mixed or not",
        cases.len()
    );
}
