//! The sampled loop's fast paths against its reference: `simulate_sampled` (the built-in law
//! called directly, ticking once) and `simulate_sampled_lanes` (many runs in SIMD lanes) must
//! give, bit for bit, the summary of `simulate_with` running the same law as a user's
//! `Controller` beside a separate observer (the loop as it was first written), whatever the
//! law, precision, discretisation, delay, motors, sensors, disturbance, ramp, outcome and
//! batch mix.

use std::path::Path;

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sim::sampled::simulate_with;
use twip::sim::{RunSummary, SampledLoop, SimConfig, simulate_sampled, simulate_sampled_lanes};
use twip::variation::{PlantSchedule, Variation};

use crate::common::{bits, edited, factors, shipped};

const LAWS: [ControllerKind; 6] = [
    ControllerKind::Ismc,
    ControllerKind::IsmcAntiwindup,
    ControllerKind::Smc,
    ControllerKind::SuperTwisting,
    ControllerKind::StateFeedback,
    ControllerKind::Lqr,
];

/// configs/hardware.toml with `edits` made and `tables` appended.
fn hardware(edits: &[(&str, &str)], tables: &str) -> Scenario {
    let mut text = shipped("hardware.toml");
    for (from, to) in edits {
        text = edited(&text, from, to);
    }
    text.push_str(tables);
    Scenario::from_toml(&text, Path::new("lanes.toml")).expect("valid scenario")
}

/// The sampled loop of `kind` in `s`, its plant's parameters scaled by `factors` (as a
/// Monte-Carlo sample does), from t = 0 or over a ramp.
fn sampled(s: &Scenario, kind: ControllerKind, f: [f64; 11], ramp: Option<f64>) -> SampledLoop {
    let plant = PlantSchedule::new(
        s.design.spec.params,
        s.design.spec.b4_sign,
        Variation { factors: f, ramp },
    )
    .expect("valid variation");
    SampledLoop::from_design(
        &s.design,
        kind,
        plant,
        s.disturbance.clone(),
        s.observer_input,
        &s.hardware_or_ideal(),
        s.sim.dt,
    )
    .expect("valid loop")
}

struct Case {
    name: String,
    sl: SampledLoop,
    config: SimConfig,
    stream: u64,
}

fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let mut add = |name: String, sl: SampledLoop, config: SimConfig, stream: u64| {
        cases.push(Case {
            name,
            sl,
            config,
            stream,
        });
    };
    let short = |s: &Scenario, t_end: f64| SimConfig::new(s.sim.dt, t_end, s.sim.x0).expect("ok");
    // The shipped hardware, every law, Monte-Carlo samples of ±10 % with their own streams.
    let hw = hardware(&[], "");
    for (i, kind) in LAWS.into_iter().enumerate() {
        for sample in 0..2u64 {
            let seed = 10 * i as u64 + sample;
            add(
                format!("hardware, {}, sample {sample}", kind.name()),
                sampled(&hw, kind, factors(seed, 0.1), None),
                short(&hw, 5.0),
                seed,
            );
        }
    }
    // Every switching function with every sliding law: the lanes tick the boundary layer and
    // sign in packs and send any other φ to the scalar law; both must give the same bits.
    for switching in twip::ismc::Switching::ALL {
        let s = hardware(
            &[],
            &format!("\n[design]\nswitching = \"{}\"\n", switching.name()),
        );
        for kind in LAWS.into_iter().filter(|k| k.is_sliding()) {
            add(
                format!("{} switching, {}", switching.name(), kind.name()),
                sampled(&s, kind, factors(31, 0.1), None),
                short(&s, 2.0),
                6,
            );
        }
    }
    // 4 N·m motors: the paper's ISMC falls; so does the plant ×3 with state feedback.
    let weak = hardware(&[("torque_limit = 10.0", "torque_limit = 4.0")], "");
    for kind in [ControllerKind::Ismc, ControllerKind::IsmcAntiwindup] {
        add(
            format!("4 N·m motors, {}", kind.name()),
            sampled(&weak, kind, [1.0; 11], None),
            short(&weak, 6.0),
            3,
        );
    }
    add(
        "plant ×3, state feedback".into(),
        sampled(&hw, ControllerKind::StateFeedback, [3.0; 11], None),
        short(&hw, 6.0),
        4,
    );
    // f32 law, forward Euler, half a period of delay.
    let f32_euler = hardware(
        &[
            (
                "discretization = \"zoh\"",
                "discretization = \"euler\"\nprecision = \"f32\"",
            ),
            ("delay = 0.004 ", "delay = 0.002 "),
        ],
        "",
    );
    for kind in [
        ControllerKind::Ismc,
        ControllerKind::IsmcAntiwindup,
        ControllerKind::SuperTwisting,
        ControllerKind::Lqr,
    ] {
        add(
            format!("f32, euler, 2 ms delay, {}", kind.name()),
            sampled(&f32_euler, kind, factors(77, 0.1), None),
            short(&f32_euler, 4.0),
            5,
        );
    }
    // No delay, a 2 ms period, dt = 2 ms too: a run of another length and step in the batch.
    let fast = hardware(
        &[
            ("period = 0.004 ", "period = 0.002 "),
            ("delay = 0.004 ", "delay = 0.0 "),
        ],
        "",
    );
    add(
        "2 ms period, no delay, ismc".into(),
        sampled(&fast, ControllerKind::Ismc, [1.0; 11], None),
        short(&fast, 3.0),
        6,
    );
    let coarse = hardware(
        &[
            ("dt = 0.001 ", "dt = 0.002 "),
            ("period = 0.004 ", "period = 0.01 "),
            ("delay = 0.004 ", "delay = 0.006 "),
        ],
        "",
    );
    add(
        "dt = 2 ms, 10 ms period, 6 ms delay, state feedback".into(),
        sampled(&coarse, ControllerKind::StateFeedback, [1.0; 11], None),
        short(&coarse, 5.0),
        7,
    );
    // Delays of several periods (up to the cap of ten), whole and fractional: every lane keeps
    // its own queue of commands in flight.
    for (delay, seed, kind) in [
        ("0.008", 10, ControllerKind::Ismc),
        ("0.01", 11, ControllerKind::StateFeedback),
        ("0.04", 12, ControllerKind::IsmcAntiwindup),
    ] {
        let late = hardware(&[("delay = 0.004 ", &format!("delay = {delay} "))], "");
        add(
            format!("{delay} s delay (several periods), {}", kind.name()),
            sampled(&late, kind, [1.0; 11], None),
            short(&late, 3.0),
            seed,
        );
    }
    // The observer fed the applied torque under a constant and a sine disturbance, the
    // plant's parameters ramping for 2 s.
    let disturbed = hardware(
        &[(
            "observer_input = \"commanded\"",
            "observer_input = \"applied\"",
        )],
        "\n[[disturbance.left]]\nkind = \"constant\"\namplitude = 0.3\nstart = 1.0\nstop = 3.0\n\
         \n[[disturbance.right]]\nkind = \"sine\"\namplitude = 0.2\nfrequency = 2.0\nphase = 0.1\n",
    );
    for kind in [
        ControllerKind::Ismc,
        ControllerKind::IsmcAntiwindup,
        ControllerKind::StateFeedback,
    ] {
        add(
            format!("applied, disturbed, ramped, {}", kind.name()),
            sampled(&disturbed, kind, factors(5, 0.3), Some(2.0)),
            short(&disturbed, 5.0),
            8,
        );
    }
    let disturbed_f32 = hardware(
        &[
            (
                "observer_input = \"commanded\"",
                "observer_input = \"applied\"",
            ),
            ("discretization = \"zoh\"", "precision = \"f32\""),
        ],
        "\n[[disturbance.left]]\nkind = \"sine\"\namplitude = 0.4\nfrequency = 3.0\nphase = 0.0\n",
    );
    add(
        "applied, disturbed, f32, ismc".into(),
        sampled(&disturbed_f32, ControllerKind::Ismc, [1.0; 11], None),
        short(&disturbed_f32, 4.0),
        9,
    );
    // Ideal motors and sensors: no envelope, no limit, no noise.
    let ideal = hardware(
        &[
            ("torque_limit = 10.0 ", "# "),
            ("stall_torque = 12.0 ", "# "),
            ("free_speed = 40.0 ", "# "),
            ("noise = [0.0, 0.001, 0.0005]", "noise = [0.0, 0.0, 0.0]"),
        ],
        "",
    );
    add(
        "ideal motors and sensors, smc".into(),
        sampled(&ideal, ControllerKind::Smc, [1.0; 11], None),
        short(&ideal, 4.0),
        0,
    );
    // The actuator kinds (docs/actuators.md): a 30:1 DC gearmotor with a rotor, the three
    // frictions and a supply the law reaches, the velocity preset's speed loop at its torque
    // limit, and the NXTway-GS; in one batch with the torque kinds, so that packs mix them.
    let dc = hardware(
        &[
            ("torque_limit = 10.0 ", "# "),
            ("stall_torque = 12.0 ", "# "),
            ("free_speed = 40.0 ", "# "),
            (
                "[actuator]",
                "[actuator]\nkind = \"dc_motor\"\nsupply = 5.0\nback_emf = 0.05\n\
                 resistance = 0.5\ngear = 30.0\nrotor_inertia = 2e-5\nviscous_friction = 0.1\n\
                 floor_friction = 0.05\ncoulomb_friction = 0.3",
            ),
        ],
        "",
    );
    for kind in [
        ControllerKind::Ismc,
        ControllerKind::IsmcAntiwindup,
        ControllerKind::StateFeedback,
    ] {
        add(
            format!("dc_motor 30:1, {}", kind.name()),
            sampled(&dc, kind, factors(12, 0.1), None),
            short(&dc, 3.0),
            5,
        );
    }
    add(
        "dc_motor 30:1, ramped, ismc".into(),
        sampled(&dc, ControllerKind::Ismc, factors(13, 0.2), Some(1.0)),
        short(&dc, 2.0),
        6,
    );
    for (file, kind) in [
        ("velocity.toml", ControllerKind::Ismc),
        ("velocity.toml", ControllerKind::Smc),
        ("nxtway_gs.toml", ControllerKind::Ismc),
        ("nxtway_gs.toml", ControllerKind::StateFeedback),
    ] {
        let s = Scenario::from_toml(&shipped(file), Path::new(file)).expect("preset");
        add(
            format!("{file}, {}", kind.name()),
            sampled(&s, kind, factors(14, 0.1), None),
            short(&s, 2.0),
            7,
        );
    }
    // Far from upright (sin and cos reduced by π/2), and a start that overflows at once.
    let from = |x0: [f64; 6], t_end: f64| {
        SimConfig::new(1e-3, t_end, twip::model::State::from(x0)).expect("valid")
    };
    add(
        "pitch 1.3 rad".into(),
        sampled(&ideal, ControllerKind::Lqr, [1.0; 11], None),
        from([0.0, 0.0, 1.3, 1.0, 0.0, 0.0], 3.0),
        1,
    );
    add(
        "x1(0) = 1e306: the state overflows".into(),
        sampled(&ideal, ControllerKind::Ismc, [1.0; 11], None),
        from([1e306, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0),
        2,
    );
    cases
}

fn reference(c: &Case, config: &SimConfig) -> RunSummary {
    let mut law = *c.sl.controller();
    simulate_with(&c.sl, &mut law, config, &mut (), c.stream).expect("runs")
}

#[test]
fn the_fast_scalar_loop_and_every_lane_give_the_reference_summary_bit_for_bit() {
    let cases = cases();
    let runs: Vec<_> = cases.iter().map(|c| (&c.sl, &c.config, c.stream)).collect();
    let lanes = simulate_sampled_lanes(&runs).expect("runs");
    let (mut fell, mut non_finite) = (0, 0);
    for (c, lane) in cases.iter().zip(&lanes) {
        let want = reference(c, &c.config);
        let scalar = simulate_sampled(&c.sl, &c.config, &mut (), c.stream).expect("runs");
        println!(
            "{}: {:?} at {:.3} s, pitch ITSE {:.6e} (reference {:.6e})",
            c.name, lane.outcome, lane.t_last, lane.outputs[1].itse, want.outputs[1].itse
        );
        assert_eq!(bits(&scalar), bits(&want), "scalar: {}", c.name);
        assert_eq!(bits(lane), bits(&want), "lanes: {}", c.name);
        assert!(want.estimation.is_some(), "{}", c.name);
        fell += usize::from(matches!(want.outcome, twip::sim::Outcome::Fell { .. }));
        non_finite += usize::from(matches!(want.outcome, twip::sim::Outcome::NonFinite { .. }));
    }
    // The mix must hold lanes that end early, by a fall and by overflow, and are refilled.
    assert!(
        fell >= 2 && non_finite == 1,
        "{fell} fell, {non_finite} overflowed"
    );
    assert!(cases.len() > 3 * twip::sim::LANE_WIDTH);
}

#[test]
fn a_monte_carlo_set_one_law_many_plants_gives_the_reference_summaries_bit_for_bit() {
    // A sweep's Monte-Carlo set as the lanes get it: one design (every lane's law has the
    // same constants), many plants and noise streams. Each law that ticks in lanes, 17 plants
    // (two refills of the batch), one of them from a pitch that falls.
    let hw = hardware(&[], "");
    let mut compared = 0;
    for kind in [
        ControllerKind::Ismc,
        ControllerKind::IsmcAntiwindup,
        ControllerKind::Smc,
        ControllerKind::StateFeedback,
    ] {
        let mut tipped = hw.sim.x0;
        tipped[2] = 1.3;
        let cases: Vec<Case> = (0..17u64)
            .map(|i| Case {
                name: format!("{}, plant {i}", kind.name()),
                sl: sampled(&hw, kind, factors(100 + i, 0.15), None),
                config: SimConfig::new(hw.sim.dt, 3.0, if i == 5 { tipped } else { hw.sim.x0 })
                    .expect("ok"),
                stream: 100 + i,
            })
            .collect();
        let runs: Vec<_> = cases.iter().map(|c| (&c.sl, &c.config, c.stream)).collect();
        let lanes = simulate_sampled_lanes(&runs).expect("runs");
        let mut fell = 0;
        for (c, lane) in cases.iter().zip(&lanes) {
            assert_eq!(bits(lane), bits(&reference(c, &c.config)), "{}", c.name);
            fell += usize::from(!lane.outcome.completed());
            compared += 1;
        }
        assert!(
            fell >= 1,
            "{}: no lane ended early and was refilled",
            kind.name()
        );
    }
    assert_eq!(compared, 4 * 17);
}

#[test]
fn lanes_do_not_depend_on_order_batch_or_estimation_indices() {
    let cases = cases();
    let runs: Vec<_> = cases.iter().map(|c| (&c.sl, &c.config, c.stream)).collect();
    let forward = simulate_sampled_lanes(&runs).expect("runs");
    let mut reversed = runs.clone();
    reversed.reverse();
    let mut backward = simulate_sampled_lanes(&reversed).expect("runs");
    backward.reverse();
    assert_eq!(
        forward.iter().map(bits).collect::<Vec<_>>(),
        backward.iter().map(bits).collect::<Vec<_>>()
    );
    for (i, run) in runs.iter().enumerate().step_by(5) {
        let alone = simulate_sampled_lanes(&[*run]).expect("runs");
        assert_eq!(bits(&alone[0]), bits(&forward[i]), "{}", cases[i].name);
    }
    // Every other run without estimation indices, as a sweep makes them: the others keep
    // theirs, and each loses those alone.
    let configs: Vec<SimConfig> = cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            if i % 2 == 0 {
                c.config.without_estimation_indices()
            } else {
                c.config
            }
        })
        .collect();
    let mixed: Vec<_> = cases
        .iter()
        .zip(&configs)
        .map(|(c, config)| (&c.sl, config, c.stream))
        .collect();
    let mixed = simulate_sampled_lanes(&mixed).expect("runs");
    for (i, c) in cases.iter().enumerate() {
        let want = reference(c, &configs[i]);
        assert_eq!(want.estimation.is_none(), i % 2 == 0);
        assert_eq!(bits(&mixed[i]), bits(&want), "{}", c.name);
    }
    assert!(simulate_sampled_lanes(&[]).expect("nothing").is_empty());
}

#[test]
fn a_run_whose_step_is_not_its_loops_is_refused_before_anything_runs() {
    let hw = hardware(&[], "");
    let sl = hw.sampled_loop_of(ControllerKind::Ismc).expect("loop");
    let good = SimConfig::new(1e-3, 1.0, hw.sim.x0).expect("ok");
    let bad = SimConfig::new(5e-4, 1.0, hw.sim.x0).expect("ok");
    let err = simulate_sampled_lanes(&[(&sl, &good, 0), (&sl, &bad, 0)])
        .expect_err("the second run's dt is not the loop's");
    let text = err.to_string();
    assert!(text.contains("dt") && text.contains("0.0005"), "{text}");
}
