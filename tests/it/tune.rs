//! `twip tune`: reproducible for a seed at any thread count, its file re-runs to the numbers it
//! reports, and a scenario no design can balance is refused.

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::study::tune::{Objective, TORQUE_GOAL_SHARE, TuneSpec, held_out_seed, tune};

use crate::common::{edited, shipped};

/// configs/hardware.toml at 5 N·m, over 3 s (a cheap objective for the tests).
/// configs/hardware.toml at a torque limit of `limit` N·m over 3 s: a cheap search's file.
fn short_hardware_text(limit: &str) -> String {
    edited(
        &edited(
            &shipped("hardware.toml"),
            "torque_limit = 10.0",
            &format!("torque_limit = {limit}"),
        ),
        "t_end = 50.0",
        "t_end = 3.0",
    )
}

fn short_hardware(limit: &str) -> Scenario {
    let text = short_hardware_text(limit);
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
        // on TRAIN_WIDER × the judged spread of 0.1.
        let sweep = twip::sweep::SweepSpec::monte_carlo(
            6,
            twip::sweep::Spread::Uniform(twip::study::tune::TRAIN_WIDER * 0.1),
            5,
        );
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
fn a_robot_no_design_can_balance_is_infeasible_with_the_best_found() {
    let s = short_hardware("0.3");
    let t = tune(&s, &spec(ControllerKind::StateFeedback), &|_| {}).expect("a result");
    assert_eq!(t.stop, twip::study::stop::Stop::Infeasible);
    assert!(t.text.is_empty(), "nothing to write");
    let msg = t.infeasible.clone().expect("why");
    println!("{msg}");
    assert!(
        msg.contains("no design tried stays upright") && msg.contains("the best holds"),
        "{msg}"
    );
    assert!(t.best.upright < t.best.samples, "{:?}", t.best);
    let e = tune(&s, &spec(ControllerKind::SuperTwisting), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller") && !e.contains("--"), "{e}");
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
        if objective == Objective::Torque {
            // The limit is an edge, not a bound that holds by construction: the written
            // design holds every training sample at it, and some sample falls at 0.97 × it.
            let falls_at = |limit: f64| {
                let text = edited(
                    &t.text,
                    "torque_limit = 5.0",
                    &format!("torque_limit = {limit}"),
                );
                let at = Scenario::from_toml(&text, std::path::Path::new("t.toml")).unwrap();
                let sweep =
                    twip::sweep::SweepSpec::monte_carlo(6, twip::sweep::Spread::Uniform(0.1), 5);
                let rows = twip::sweep::run_sweep(&at, &sweep, &|_, _| {}).unwrap();
                rows.iter()
                    .filter(|r| !r.summary.outcome.completed())
                    .count()
            };
            assert_eq!(falls_at(tuned), 0, "at the reported limit {tuned}");
            let below = falls_at(0.97 * tuned);
            println!("at 0.97 × {tuned}: {below} of 6 samples fall");
            assert!(below > 0, "nothing falls at 0.97 × {tuned}");
        }
    }
}

#[test]
fn the_held_out_check_runs_both_designs_on_samples_the_search_never_saw() {
    let s = short_hardware("5.0");
    let t = tune(&s, &spec(ControllerKind::StateFeedback), &|_| {}).unwrap();
    let tuned = Scenario::from_toml(&t.text, std::path::Path::new("tuned.toml")).unwrap();
    let seed = held_out_seed(5);
    assert_ne!(seed, 5);
    let sweep = |seed: u64| {
        twip::sweep::SweepSpec::monte_carlo(8, twip::sweep::Spread::Uniform(0.1), seed)
            .with_controllers(vec![ControllerKind::StateFeedback])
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
    assert!(
        e.to_string().contains("held_out: must be at least 1"),
        "{e}"
    );
}

#[test]
fn the_default_objective_meets_its_hard_goals_and_moves_off_the_start() {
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
    // The search moved: it writes a design of its own, strictly better on the objective
    // than the start (`kept` would hold the untuned one, equal by construction).
    assert!(!t.kept && !t.values.is_empty(), "the search kept the start");
    assert!(
        t.best.cost < t.untuned.cost,
        "{:?} vs {:?}",
        t.best,
        t.untuned
    );
    // The torque goals default to 0.95 × the untuned design's own numbers over the samples
    // where it stays up (it falls in some of these).
    let (variation, hf) = t
        .untuned
        .upright_torque
        .expect("the untuned design stays up in some");
    assert!(t.untuned.upright * 2 >= t.untuned.samples);
    assert!(
        t.best.variation <= TORQUE_GOAL_SHARE * variation,
        "{:?}",
        t.best
    );
    assert!(t.best.hf_share <= TORQUE_GOAL_SHARE * hf, "{:?}", t.best);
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
fn goals_no_design_can_meet_or_that_make_no_sense_are_refused_naming_the_field() {
    let s = short_hardware("5.0");
    // A spec that makes no sense is an error; goals no design meets are a result that says
    // so (stop: infeasible), with nothing to write.
    let with = |goals: twip::study::tune::Goals, objective: Objective| match tune(
        &s,
        &TuneSpec {
            goals,
            objective,
            budget: 20,
            ..spec(ControllerKind::StateFeedback)
        },
        &|_| {},
    ) {
        Err(e) => e.to_string(),
        Ok(t) => {
            assert_eq!(t.stop, twip::study::stop::Stop::Infeasible);
            assert!(
                t.text.is_empty(),
                "an infeasible result has nothing to write"
            );
            t.infeasible.expect("the reason")
        }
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
        // A spec refused by TuneSpec::validate names its field, and a search's verdict (no
        // design meets the goals) the goal's field in backticks; never the CLI's flag.
        let name = flag.trim_start_matches("--").replace('-', "_");
        let named = if m.starts_with("invalid tune spec") {
            m.contains(&format!("{name}:"))
        } else {
            m.contains(&format!("`{name}`"))
        } && !m.contains("--");
        assert!(named && m.contains(why), "{name} {m}");
    }
}

/// The training samples of `spec` as a sweep (the tuner's own, built here independently).
fn training_sweep(spec: &TuneSpec) -> twip::sweep::SweepSpec {
    twip::sweep::SweepSpec::monte_carlo(
        spec.samples,
        twip::sweep::Spread::Uniform(spec.training_spread()),
        spec.seed,
    )
}

#[test]
fn the_front_is_non_dominated_true_to_its_designs_and_each_row_can_be_written() {
    use twip::study::tune::front::read_row;
    let s = short_hardware("5.0");
    let spec = TuneSpec {
        budget: 80,
        ..spec(ControllerKind::IsmcAntiwindup)
    };
    let t = tune(&s, &spec, &|_| {}).unwrap();
    let rows = &t.front.rows;
    println!("{} rows, kept {}", rows.len(), t.kept);
    assert!(rows.len() >= 3, "a front of {} designs", rows.len());
    // No row (but the written one, which may be dominated) is beaten on all four measures.
    let m = |p: &twip::study::tune::front::Point| {
        [
            p.eval.itse[1],
            p.eval.variation,
            p.fell(),
            -p.margins.map_or(0.0, |m| m.0),
        ]
    };
    let mut pairs = 0;
    for a in rows {
        for b in rows.iter().filter(|b| !b.written) {
            let (ma, mb) = (m(a), m(b));
            let dominates = ma.iter().zip(&mb).all(|(x, y)| x <= y) && ma != mb;
            assert!(!dominates, "{ma:?} dominates {mb:?}");
            pairs += 1;
        }
    }
    assert!(pairs >= 6, "{pairs} pairs compared");
    // Sorted by pitch ITSE; the written design is marked, with its values.
    assert!(
        rows.windows(2)
            .all(|w| w[0].eval.itse[1] <= w[1].eval.itse[1])
    );
    let written: Vec<_> = rows.iter().filter(|p| p.written).collect();
    assert_eq!(written.len(), usize::from(!t.kept));
    if let Some(w) = written.first() {
        assert_eq!(w.values, t.values);
        assert_eq!(w.eval.itse, t.best.itse);
    }

    let dir = crate::common::temp_dir("tune", "front");
    let csv = dir.join("front.csv");
    t.front.write_csv(&csv).unwrap();
    let table = twip::study::tune::design::Family::columns(ControllerKind::IsmcAntiwindup);
    for (k, row) in rows.iter().enumerate() {
        // The CSV gives the row's values back, bit for bit.
        let read = read_row(&csv, k + 1).unwrap();
        assert_eq!(read.kind, ControllerKind::IsmcAntiwindup);
        assert_eq!(read.values, row.values, "row {}", k + 1);
        assert_eq!(read.values.len(), table.len());
    }
    // Every row's measures are its design's: the written scenario rerun on the search's
    // samples gives the row's upright count and pitch ITSE; its margins are `twip margins`'.
    for k in [0, rows.len() / 2, rows.len() - 1] {
        let read = read_row(&csv, k + 1).unwrap();
        let written = twip::study::tune::from_front(&s, &read, &csv, k + 1, &spec).unwrap();
        assert!(
            written
                .text
                .starts_with(&format!("# Row {} of the front", k + 1))
        );
        let scenario =
            Scenario::from_toml(&written.text, std::path::Path::new("row.toml")).unwrap();
        let swept = twip::sweep::run_sweep(&scenario, &training_sweep(&spec), &|_, _| {}).unwrap();
        let upright = swept
            .iter()
            .filter(|r| r.summary.outcome.completed())
            .count();
        let n = swept.len() as f64;
        let pitch: f64 = swept.iter().map(|r| r.summary.outputs[1].itse / n).sum();
        assert_eq!(upright, rows[k].eval.upright, "row {}", k + 1);
        assert_eq!(pitch, rows[k].eval.itse[1], "row {}", k + 1);
        let report = twip::study::margins::margins(&scenario).unwrap();
        let disk = report.controllers.iter().find_map(|(_, m)| match m {
            twip::study::margins::ControllerMargins::Loops { wheels, .. } => Some(
                wheels
                    .iter()
                    .map(|w| w.2.disk)
                    .fold(f64::INFINITY, f64::min),
            ),
            _ => None,
        });
        assert_eq!(disk, rows[k].margins.map(|m| m.0), "row {}", k + 1);
    }
    // A row the front does not have is refused naming the field `row`; another controller
    // names `controller`.
    let e = read_row(&csv, rows.len() + 1).unwrap_err().to_string();
    assert!(
        e.contains("invalid row") && e.contains("no such row"),
        "{e}"
    );
    let read = read_row(&csv, 1).unwrap();
    let other = TuneSpec {
        controller: ControllerKind::Ismc,
        ..spec.clone()
    };
    let e = twip::study::tune::from_front(&s, &read, &csv, 1, &other)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("invalid controller") && e.contains("ismc_antiwindup"),
        "{e}"
    );
}

#[test]
fn the_observer_poles_stay_below_the_bound_the_sensors_give() {
    use twip::study::tune::design::{Family, observer_bounds};
    let s = short_hardware("5.0");
    // The untuned (paper's) velocity gains 19.57, 14.22 and 3.524 N·m·s; the readings'
    // noise 3.117e-4/√12 m, 1 mrad and 0.5 mrad; 10 % of 5 N·m.
    let by_hand = [
        0.5 / (19.565_606 * 3.117e-4 / 12f64.sqrt()),
        0.5 / (14.221_999 * 1e-3),
        0.5 / (3.524_251 * 5e-4),
    ]
    .map(|b: f64| b.min(60.0));
    let bounds = observer_bounds(&s, ControllerKind::IsmcAntiwindup);
    for (b, h) in bounds.iter().zip(by_hand) {
        assert!((b - h).abs() < 1e-4 * h, "{bounds:?} against {by_hand:?}");
    }
    assert!(bounds[1] < 36.0 && bounds[1] > 35.0, "{bounds:?}");
    // Every design of the box has its pitch observer pole within the bound.
    let family = Family::new(&s, ControllerKind::IsmcAntiwindup);
    let pitch_pole = Family::columns(ControllerKind::IsmcAntiwindup)
        .iter()
        .position(|c| *c == "observer2")
        .expect("the pitch observer's column");
    let (mut fastest, mut slowest) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..=20 {
        let u = vec![f64::from(i) / 20.0; family.dimension()];
        let v = family.values(&u);
        let pole = v[pitch_pole];
        assert!(pole >= -bounds[1] - 1e-9 && pole <= -3.0 + 1e-9, "{v:?}");
        (fastest, slowest) = (fastest.min(pole), slowest.max(pole));
    }
    // The box's corners reach both ends of the range: the bound is the search's, not a
    // range the box never leaves.
    assert!(
        (fastest + bounds[1]).abs() < 1e-6 && (slowest + 3.0).abs() < 1e-6,
        "{fastest} {slowest}"
    );
    // Ideal sensors bound nothing.
    let ideal = Scenario::from_toml(
        &edited(
            &edited(
                &shipped("hardware.toml"),
                "noise = [0.0, 0.001, 0.0005]",
                "noise = [0.0, 0.0, 0.0]",
            ),
            "quantum = [3.117e-4, 0.0, 0.0]",
            "quantum = [0.0, 0.0, 0.0]",
        ),
        std::path::Path::new("ideal.toml"),
    )
    .unwrap();
    assert_eq!(
        observer_bounds(&ideal, ControllerKind::IsmcAntiwindup),
        [60.0; 3]
    );
}

#[test]
fn the_cli_writes_the_front_and_a_row_of_it_and_refuses_bad_outputs_before_the_search() {
    use crate::common::{stderr, stdout, temp_dir, twip};
    let dir = temp_dir("tune", "cli_front");
    std::fs::write(dir.join("h5.toml"), short_hardware_text("5.0")).unwrap();
    let small = [
        "--samples",
        "4",
        "--budget",
        "40",
        "--particles",
        "8",
        "--held-out",
        "4",
    ];
    let tune_args = |extra: &[&str]| -> Vec<String> {
        ["tune", "h5.toml", "--controller", "state_feedback"]
            .iter()
            .chain(&small)
            .chain(extra)
            .map(|s| (*s).to_string())
            .collect()
    };
    let run = |args: Vec<String>| {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        twip(&a, &dir)
    };
    // Refused before any search, nothing written: a missing folder, --front on --out, the
    // input as --front.
    for (extra, flag, why) in [
        (
            vec!["--out", "t.toml", "--front", "no/such/f.csv"],
            "--front",
            "does not exist",
        ),
        (
            vec!["--out", "t.toml", "--front", "t.toml"],
            "--front",
            "is the --out file",
        ),
        (
            vec!["--out", "t.toml", "--front", "h5.toml"],
            "--front",
            "is the input",
        ),
    ] {
        let started = std::time::Instant::now();
        let o = run(tune_args(&extra));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(73), "{e}");
        assert!(e.contains(flag) && e.contains(why), "{e}");
        assert!(!dir.join("t.toml").exists());
        assert!(
            started.elapsed().as_secs() < 20,
            "refused only after the search"
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("h5.toml")).unwrap(),
        short_hardware_text("5.0")
    );

    let o = run(tune_args(&[
        "--out",
        "t.toml",
        "--front",
        "f.csv",
        "--front-plot",
        "f.svg",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("wrote f.csv (") && out.contains("wrote f.svg"),
        "{out}"
    );
    let csv = std::fs::read_to_string(dir.join("f.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with(
        "row,controller,written,pitch_itse,position_itse,yaw_itse,torque_variation,hf_share,\
         fell_share,disk_margin,delay_margin,cost,pole1_re"
    ));
    let svg = std::fs::read_to_string(dir.join("f.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("untuned"),
        "{}",
        &svg[..200]
    );
    // Row 1 written as a scenario, which runs; a row it does not have is refused.
    let o = twip(
        &[
            "tune",
            "h5.toml",
            "--from-front",
            "f.csv",
            "--row",
            "1",
            "--out",
            "r.toml",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = std::fs::read_to_string(dir.join("r.toml")).unwrap();
    assert!(r.starts_with("# Row 1 of the front f.csv"), "{}", &r[..100]);
    // Row 1's first observer pole, found by its column's name.
    let at = header
        .split(',')
        .position(|c| c == "observer1")
        .expect("an observer1 column");
    let first = csv.lines().nth(1).unwrap();
    let observer1 = first.split(',').nth(at).unwrap();
    assert!(
        observer1.parse::<f64>().is_ok_and(|v| v < 0.0),
        "{observer1}"
    );
    assert!(
        r.contains(observer1),
        "row 1's observer pole {observer1} in\n{r}"
    );
    let o = twip(&["run", "r.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twip(
        &[
            "tune",
            "h5.toml",
            "--from-front",
            "f.csv",
            "--row",
            "999",
            "--out",
            "r2.toml",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("--row") && e.contains("999"),
        "{e}"
    );
    assert!(!dir.join("r2.toml").exists());
    // Issue 51: a cell with a newline (a spreadsheet's Alt+Enter note) and a front whose file
    // name holds one cannot put live keys into the written scenario: the robot written is
    // the base's, not one of 90 kg.
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    cells[3] = format!("\"{}\n[plant]\nm_b = 90.0\"", cells[3]);
    lines[1] = cells.join(",");
    let sneaky = "f\nm_b = 90.0\n.csv";
    std::fs::write(dir.join(sneaky), lines.join("\n") + "\n").unwrap();
    let base = twip::scenario::Scenario::load(&dir.join("h5.toml")).unwrap();
    let o = twip(
        &[
            "tune",
            "h5.toml",
            "--from-front",
            sneaky,
            "--row",
            "1",
            "--out",
            "r3.toml",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r3 = std::fs::read_to_string(dir.join("r3.toml")).unwrap();
    assert!(
        r3.lines().all(|l| !l.trim_start().starts_with("m_b")),
        "a key escaped the comment block:\n{r3}"
    );
    let written = twip::scenario::Scenario::load(&dir.join("r3.toml")).unwrap();
    assert_eq!(
        written.plant.at(0.0).params().m_b,
        base.plant.at(0.0).params().m_b
    );
    // The spread a search refuses, a row refuses too, naming the flag, writing nothing.
    let o = twip(
        &[
            "tune",
            "h5.toml",
            "--from-front",
            "f.csv",
            "--row",
            "1",
            "--spread=-1",
            "--out",
            "r4.toml",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(65), "{e}");
    assert!(e.contains("--spread") && e.contains("(0, 1)"), "{e}");
    assert!(!dir.join("r4.toml").exists());
}

#[test]
fn a_tune_judges_the_scenarios_own_precision_and_says_so() {
    // With `precision = "f32"` every sample runs the f32 law: the untuned design's mean ITSE
    // is not the f64 law's to the bit, and the written scenario and the summary say which.
    let f64_text = edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 3.0");
    let f32_text = edited(&f64_text, "[sampling]", "[sampling]\nprecision = \"f32\"");
    let origin = std::path::Path::new("configs/hardware.toml");
    let (s64, s32) = (
        Scenario::from_toml(&f64_text, origin).unwrap(),
        Scenario::from_toml(&f32_text, origin).unwrap(),
    );
    let spec = TuneSpec {
        budget: 20,
        ..spec(ControllerKind::IsmcAntiwindup)
    };
    let (a, b) = (
        tune(&s64, &spec, &|_| {}).unwrap(),
        tune(&s32, &spec, &|_| {}).unwrap(),
    );
    assert_ne!(
        a.untuned.itse.map(f64::to_bits),
        b.untuned.itse.map(f64::to_bits),
        "the f32 samples ran the f64 law"
    );
    // Close, as the f32 law is to the f64 one in closed loop.
    for (x, y) in a.untuned.itse.iter().zip(&b.untuned.itse) {
        assert!((x - y).abs() <= 1e-3 * x.abs().max(1e-6), "{x} {y}");
    }
    assert!(
        b.text.contains("every sample runs the f32 law"),
        "{}",
        &b.text[..600]
    );
    assert!(
        a.text.contains("every sample runs the f64 law"),
        "{}",
        &a.text[..600]
    );
}

#[test]
fn the_cli_reports_why_the_search_stopped_in_its_json_and_exit_status() {
    use crate::common::{stderr, temp_dir, twip};
    let dir = temp_dir("tune", "stop");
    std::fs::write(dir.join("h5.toml"), short_hardware_text("5.0")).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "tune",
            "h5.toml",
            "--controller",
            "state_feedback",
            "--samples",
            "4",
            "--particles",
            "8",
            "--held-out",
            "4",
            "--json",
        ];
        args.extend_from_slice(extra);
        let o = twip(&args, &dir);
        let json: serde_json::Value =
            serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("no JSON: {}", stderr(&o)));
        (o.status.code(), json)
    };
    // The smallest budget the swarm takes, two rounds: too few to judge convergence by.
    let (code, json) = run(&["--budget", "16", "--out", "small.toml"]);
    assert_eq!(code, Some(0));
    assert_eq!(json["stop"], "budget", "{json}");
    assert_eq!(json["written"], true);
    assert!(dir.join("small.toml").exists());
    assert!(json["best"]["upright"].as_u64().is_some(), "{json}");
    // A disk margin no design reaches: infeasible, its best reported, nothing written.
    let (code, json) = run(&["--budget", "16", "--min-disk", "1.99", "--out", "none.toml"]);
    assert_eq!(code, Some(6));
    assert_eq!(json["stop"], "infeasible", "{json}");
    let why = json["infeasible"].as_str().expect("the reason");
    assert!(
        why.contains("`min_disk`") || why.contains("`--min-disk`"),
        "{why}"
    );
    assert_eq!(json["written"], false);
    assert!(json["best"]["itse"][1].as_f64().is_some(), "{json}");
    assert!(!dir.join("none.toml").exists());
}
