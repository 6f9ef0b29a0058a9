//! `twip tune`: reproducible for a seed at any thread count, its file re-runs to the numbers it
//! reports, and a scenario no design can balance is refused.

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::study::tune::{Objective, TuneSpec, held_out_seed, tune};

use crate::common::{edited, shipped};

/// configs/hardware.toml at 5 N·m, over 3 s (a cheap objective for the tests).
fn short_hardware(limit: &str) -> Scenario {
    let text = edited(
        &edited(
            &shipped("hardware.toml"),
            "torque_limit = 10.0",
            &format!("torque_limit = {limit}"),
        ),
        "t_end = 50.0",
        "t_end = 3.0",
    );
    Scenario::from_toml(&text, std::path::Path::new("configs/hardware.toml")).unwrap()
}

fn spec(controller: ControllerKind) -> TuneSpec {
    TuneSpec {
        controller,
        objective: Objective::Itse,
        samples: 6,
        spread: 0.1,
        train_spread: None,
        seed: 5,
        budget: 60,
        particles: 10,
        held_out: 8,
        goals: twip::study::tune::Goals::default(),
    }
}

#[test]
fn the_same_seed_gives_the_same_design_on_one_thread_and_on_two() {
    let s = short_hardware("5.0");
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| tune(&s, &spec(ControllerKind::IsmcAntiwindup), &|_| {}).unwrap())
    };
    let (one, two) = (run(1), run(2));
    println!(
        "{}",
        one.text.lines().take(6).collect::<Vec<_>>().join("\n")
    );
    assert_eq!(one.text, two.text);
    assert_eq!(one.evaluations, 60);
    // Another seed searches elsewhere.
    let other = tune(
        &s,
        &TuneSpec {
            seed: 6,
            ..spec(ControllerKind::IsmcAntiwindup)
        },
        &|_| {},
    )
    .unwrap();
    assert_ne!(other.unit, one.unit);
}

#[test]
fn the_written_scenario_reruns_to_what_the_tuner_reports() {
    let s = short_hardware("5.0");
    for kind in [ControllerKind::StateFeedback, ControllerKind::Lqr] {
        let t = tune(&s, &spec(kind), &|_| {}).unwrap();
        assert!(
            t.text.starts_with("# Tuned by `twip tune"),
            "{}",
            &t.text[..80]
        );
        let tuned = Scenario::from_toml(&t.text, std::path::Path::new("tuned.toml")).unwrap();
        assert_eq!(tuned.controllers, vec![kind]);
        // The same samples of the file give the numbers of the report, bit for bit: trained
        // on 1.5 × the judged spread of 0.1.
        let sweep = twip::sweep::SweepSpec {
            axes: Vec::new(),
            monte_carlo: Some(twip::sweep::MonteCarlo {
                samples: 6,
                spread: twip::sweep::Spread::Uniform(twip::study::tune::TRAIN_WIDER * 0.1),
                seed: 5,
                parameters: twip::params::ParamMask::all_but_g(),
            }),
            shard: twip::sweep::Shard::all(),
            controllers: None,
            perturb_keys: Vec::new(),
            custom: Vec::new(),
        };
        let rows = twip::sweep::run_sweep(&tuned, &sweep, &|_, _| {}).unwrap();
        let upright = rows
            .iter()
            .filter(|r| r.summary.outcome.completed())
            .count();
        let pitch: f64 = rows.iter().map(|r| r.summary.outputs[1].itse / 6.0).sum();
        println!(
            "{}: upright {upright}/6, mean pitch ITSE {pitch} (reported {:?})",
            kind.name(),
            t.best
        );
        assert_eq!(upright, t.best.upright);
        assert_eq!(pitch, t.best.itse[1]);
        assert_eq!(upright, 6, "the tuned design stays upright in its samples");
    }
}

#[test]
fn a_robot_no_design_can_balance_is_refused_with_the_best_found() {
    let s = short_hardware("0.3");
    let e = tune(&s, &spec(ControllerKind::StateFeedback), &|_| {}).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(
        msg.contains("no design tried stays upright") && msg.contains("the best holds"),
        "{msg}"
    );
    assert!(
        tune(&s, &spec(ControllerKind::SuperTwisting), &|_| {})
            .unwrap_err()
            .to_string()
            .contains("--controller")
    );
}

#[test]
fn the_other_objectives_measure_what_they_say() {
    let s = short_hardware("5.0");
    for objective in [Objective::Torque, Objective::Period, Objective::Disk] {
        let t = tune(
            &s,
            &TuneSpec {
                objective,
                budget: 30,
                // Trained on the judged spread: at ±15 % the untuned state feedback of this
                // 3 s scenario falls in 2 of the 6 samples, so it has no measure to compare.
                train_spread: Some(0.1),
                ..spec(ControllerKind::StateFeedback)
            },
            &|_| {},
        )
        .unwrap();
        let (tuned, untuned) = (t.best.measure.unwrap(), t.untuned.measure.unwrap());
        println!("{objective:?}: tuned {tuned}, untuned {untuned}");
        match objective {
            // The least torque limit that keeps every sample up: no more than the untuned
            // design's, and below the scenario's 5 N·m.
            Objective::Torque => assert!(tuned <= untuned && tuned < 5.0),
            // The longest period: a whole number of dt, no shorter than the untuned one's.
            Objective::Period => {
                assert!(tuned >= untuned && ((tuned / 0.001).round() - tuned / 0.001).abs() < 1e-9)
            }
            Objective::Disk => assert!(tuned >= untuned && tuned > 0.0),
            Objective::Itse => unreachable!(),
        }
        assert_eq!(
            t.best.cost,
            if objective == Objective::Torque {
                tuned
            } else {
                -tuned
            }
        );
    }
}

#[test]
fn the_held_out_check_runs_both_designs_on_samples_the_search_never_saw() {
    let s = short_hardware("5.0");
    let t = tune(&s, &spec(ControllerKind::StateFeedback), &|_| {}).unwrap();
    let tuned = Scenario::from_toml(&t.text, std::path::Path::new("tuned.toml")).unwrap();
    let seed = held_out_seed(5);
    assert_ne!(seed, 5);
    let sweep = |seed: u64| twip::sweep::SweepSpec {
        axes: Vec::new(),
        monte_carlo: Some(twip::sweep::MonteCarlo {
            samples: 8,
            spread: twip::sweep::Spread::Uniform(0.1),
            seed,
            parameters: twip::params::ParamMask::all_but_g(),
        }),
        shard: twip::sweep::Shard::all(),
        controllers: Some(vec![ControllerKind::StateFeedback]),
        perturb_keys: Vec::new(),
        custom: Vec::new(),
    };
    // The held-out samples are not the search's: no factor vector in common.
    let factors = |seed: u64| -> Vec<[f64; 11]> {
        twip::sweep::run_sweep(&tuned, &sweep(seed), &|_, _| {})
            .unwrap()
            .iter()
            .map(|r| r.sample.expect("a sample").1)
            .collect()
    };
    let (search, held) = (factors(5), factors(seed));
    assert!(held.iter().all(|f| !search.contains(f)));
    let mut checked = 0;
    for (scenario, judged) in [(&tuned, &t.held_tuned), (&s, &t.held_untuned)] {
        let rows = twip::sweep::run_sweep(scenario, &sweep(seed), &|_, _| {}).unwrap();
        assert_eq!(judged.samples, 8);
        let upright = rows
            .iter()
            .filter(|r| r.summary.outcome.completed())
            .count();
        assert_eq!(judged.upright, upright);
        let mean = |f: &dyn Fn(&twip::sweep::SweepRow) -> f64| {
            rows.iter().map(|r| f(r) / 8.0).sum::<f64>()
        };
        assert_eq!(judged.itse[1], mean(&|r| r.summary.outputs[1].itse));
        assert_eq!(judged.itse[0], mean(&|r| r.summary.outputs[0].itse));
        assert_eq!(judged.variation, mean(&|r| r.summary.control.chattering));
        let shares: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.summary.control.hf_share)
            .collect();
        assert_eq!(
            judged.hf_share,
            shares.iter().sum::<f64>() / shares.len() as f64
        );
        assert!(judged.hf_share > 0.0 && judged.hf_share < 1.0);
        // The nominal loop's margins, the least over the two wheels.
        let report = twip::study::margins::margins(scenario).unwrap();
        let Some((_, twip::study::margins::ControllerMargins::Loops { wheels, .. })) = report
            .controllers
            .iter()
            .find(|(k, _)| *k == ControllerKind::StateFeedback)
        else {
            panic!("state feedback has loops");
        };
        let disk = wheels
            .iter()
            .map(|w| w.2.disk)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(judged.disk, Some(disk));
        assert!(disk > 0.0 && judged.delay_margin.expect("a delay margin") > 0.0);
        checked += 1;
    }
    assert_eq!(checked, 2);
    // Both are in the file's comment block.
    assert!(t.text.contains("# held out: 8 samples"), "{}", t.text);
    assert!(t.text.contains(&t.held_tuned.line("tuned")));
    assert!(t.text.contains(&t.held_untuned.line("untuned")));
    // A law the scenario does not list (hardware.toml lists no anti-windup ISMC) has its
    // untuned margins too: those of its linearised loop, the plain ISMC's.
    let t = tune(&s, &spec(ControllerKind::IsmcAntiwindup), &|_| {}).unwrap();
    let ismc = twip::study::margins::margins(&s).unwrap();
    let Some((_, twip::study::margins::ControllerMargins::Loops { wheels, .. })) = ismc
        .controllers
        .iter()
        .find(|(k, _)| *k == ControllerKind::Ismc)
    else {
        panic!("the ISMC has loops");
    };
    assert_eq!(
        t.held_untuned.disk,
        Some(wheels[0].2.disk.min(wheels[1].2.disk))
    );
    // A held-out count of zero is refused before the search.
    let e = tune(
        &s,
        &TuneSpec {
            held_out: 0,
            ..spec(ControllerKind::StateFeedback)
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("--held-out"), "{e}");
}

#[test]
fn the_default_objective_meets_its_hard_goals_and_is_never_worse_than_the_start() {
    let s = short_hardware("5.0");
    let t = tune(&s, &spec(ControllerKind::IsmcAntiwindup), &|_| {}).unwrap();
    println!(
        "{}",
        t.text
            .lines()
            .take_while(|l| l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    );
    // Never worse than the start on the objective.
    assert!(
        t.best.cost <= t.untuned.cost,
        "{:?} vs {:?}",
        t.best,
        t.untuned
    );
    // The torque goals default to the untuned design's own numbers in the same samples.
    assert!(t.best.variation <= t.untuned.variation);
    assert!(t.best.hf_share <= t.untuned.hf_share);
    assert_eq!(t.best.missed, None);
    assert!(
        t.text.contains("# hard goals: torque variation ≤ "),
        "{}",
        t.text
    );
    // The margins of the written design's loop meet theirs.
    let tuned = Scenario::from_toml(&t.text, std::path::Path::new("tuned.toml")).unwrap();
    let report = twip::study::margins::margins(&tuned).unwrap();
    let Some((_, twip::study::margins::ControllerMargins::Loops { wheels, .. })) =
        report.controllers.first()
    else {
        panic!("the anti-windup ISMC has loops");
    };
    for w in wheels {
        assert!(w.2.disk >= 0.6, "{:?}", w.2);
        assert!(w.2.delay.is_none_or(|d| d >= 0.02), "{:?}", w.2);
    }
}

#[test]
fn goals_no_design_can_meet_or_that_make_no_sense_are_refused_naming_the_flag() {
    let s = short_hardware("5.0");
    let with = |goals: twip::study::tune::Goals, objective: Objective| {
        tune(
            &s,
            &TuneSpec {
                goals,
                objective,
                budget: 20,
                ..spec(ControllerKind::StateFeedback)
            },
            &|_| {},
        )
        .unwrap_err()
        .to_string()
    };
    let g = twip::study::tune::Goals::default();
    let cases = [
        (
            twip::study::tune::Goals {
                max_variation: Some(1e-3),
                ..g
            },
            Objective::Itse,
            "--max-variation",
            "no design tried meets every hard goal",
        ),
        (
            twip::study::tune::Goals { min_disk: 2.5, ..g },
            Objective::Itse,
            "--min-disk",
            "must lie in [0, 2)",
        ),
        (
            twip::study::tune::Goals {
                max_hf: Some(0.0),
                ..g
            },
            Objective::Itse,
            "--max-hf",
            "(0, 1]",
        ),
        (
            twip::study::tune::Goals {
                min_delay: -0.01,
                ..g
            },
            Objective::Itse,
            "--min-delay",
            "non-negative",
        ),
        (
            twip::study::tune::Goals { min_disk: 0.8, ..g },
            Objective::Torque,
            "--objective",
            "the default objective's",
        ),
    ];
    for (goals, objective, flag, why) in cases {
        let m = with(goals, objective);
        println!("{m}");
        assert!(m.contains(flag) && m.contains(why), "{flag}: {m}");
    }
}
