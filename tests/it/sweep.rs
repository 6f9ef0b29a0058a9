//! Sweeps: grids, Monte-Carlo samples that can be rerun alone, shards that add up to the whole,
//! and the bisection for the edge of holding.

use std::path::Path;

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{
    Axis, LimitFinding, LimitSpec, MonteCarlo, Shard, Spread, SweepSpec, find_limit, run_sweep,
    with_overrides,
};

fn parameter() -> Scenario {
    Scenario::from_toml(
        twip::paper::EMBEDDED_DECOUPLED[3].1,
        Path::new("parameter.toml"),
    )
    .expect("config")
}

fn short(s: &Scenario, t_end: f64) -> Scenario {
    with_overrides(s, &[("simulation.t_end".into(), t_end)]).expect("valid")
}

#[test]
fn axes_spreads_and_shards_parse_or_refuse() {
    let a = Axis::parse("variation.scale=1.0:1.8:5").expect("range");
    assert_eq!(a.values.len(), 5);
    assert_eq!((a.values[0], a.values[4]), (1.0, 1.8));
    assert!((a.values[2] - 1.4).abs() < 1e-15 && a.values.len() == 5);
    assert_eq!(
        Axis::parse("design.delta=0.05,0.1").expect("list").values,
        vec![0.05, 0.1]
    );
    for bad in ["nokey", "=1,2", "k=1:2", "k=1:2:0", "k=a,b", "k=nan"] {
        assert!(Axis::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(
        Spread::parse("normal:0.05").expect("ok"),
        Spread::Normal(0.05)
    );
    for bad in ["uniform:1.5", "normal:0.5", "gamma:0.1", "uniform"] {
        assert!(Spread::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(
        Shard::parse("2/5").expect("ok"),
        Shard { index: 2, count: 5 }
    );
    for bad in ["5/5", "1/0", "x/2", "3"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn overrides_are_validated_like_a_file() {
    let p = parameter();
    let s = with_overrides(
        &p,
        &[("design.delta".into(), 0.2), ("plant.m_b".into(), 50.0)],
    )
    .expect("valid");
    assert_eq!(s.design.spec.tuning.delta, 0.2);
    assert_eq!(s.design.spec.params.m_b, 50.0);
    let err = with_overrides(&p, &[("design.deltaa".into(), 0.2)])
        .unwrap_err()
        .to_string();
    assert!(err.contains("deltaa"), "{err}");
    let err = with_overrides(&p, &[("design.delta".into(), -1.0)])
        .unwrap_err()
        .to_string();
    assert!(err.contains("design.delta"), "{err}");
    let err = with_overrides(&p, &[("design.poles".into(), 1.0)])
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a number"), "{err}");
}

#[test]
fn a_grid_runs_each_point_for_each_controller() {
    let base = short(&parameter(), 10.0);
    let spec =
        SweepSpec::default().with_axes(vec![Axis::parse("variation.scale=1.0,1.6").expect("axis")]);
    let rows = run_sweep(&base, &spec, &|_, _| {}).expect("runs");
    assert_eq!(rows.len(), 4);
    // At nominal parameters both hold; at +60 % both fall.
    assert!(rows[0].holds() && rows[1].holds());
    assert!(!rows[2].summary.outcome.completed() && !rows[3].summary.outcome.completed());
    // A point's run equals a plain run of the overridden scenario, but for the estimation
    // indices, which a sweep does not tally.
    let direct = with_overrides(&base, &[("variation.scale".into(), 1.6)]).expect("valid");
    let run = direct.run(ControllerKind::Ismc, &mut ()).expect("runs");
    assert!(run.estimation.is_some());
    assert_eq!(
        twip::sim::RunSummary {
            estimation: None,
            ..run
        },
        rows[2].summary
    );
}

#[test]
fn monte_carlo_samples_rerun_alone_and_shards_add_up() {
    let base = short(&parameter(), 8.0);
    let base = with_overrides(&base, &[("variation.scale".into(), 1.0)]).expect("valid");
    let mc = MonteCarlo {
        samples: 12,
        spread: Spread::Uniform(0.3),
        seed: 99,
        parameters: twip::params::ParamMask::all_but_g(),
    };
    let spec = |shard| {
        SweepSpec::default()
            .with_monte_carlo(mc)
            .with_shard(shard)
            .with_controllers(vec![ControllerKind::StateFeedback])
    };
    let all = run_sweep(&base, &spec(Shard::all()), &|_, _| {}).expect("runs");
    let mut parts = Vec::new();
    for k in 0..3 {
        parts.extend(
            run_sweep(&base, &spec(Shard { index: k, count: 3 }), &|_, _| {}).expect("runs"),
        );
    }
    parts.sort_by_key(|r| r.point);
    assert_eq!(parts, all, "the shards' rows are the whole sweep's");
    // Sample 7's factors depend on (seed, 7) only, and lie in the spread.
    let f = mc.draw(7, 0).expect("factors").0;
    assert_eq!(
        f,
        MonteCarlo {
            samples: 1000,
            ..mc
        }
        .draw(7, 0)
        .expect("factors")
        .0
    );
    assert_ne!(f, mc.draw(8, 0).expect("factors").0);
    assert!(f[..10].iter().all(|v| (0.7..=1.3).contains(v)) && f[10] == 1.0);
    assert_eq!(all[7].sample.expect("sampled").1, f);
    // Different samples give different runs.
    assert_ne!(all[0].summary, all[1].summary);
}

#[test]
fn monte_carlo_rows_from_the_lane_engine_are_the_scalar_runs() {
    // The sweep steps continuous loops in SIMD lanes; each row must be what the scalar engine
    // gives for the same sample, bit for bit, for every controller (falls are covered in
    // `lanes`).
    let base = short(&parameter(), 6.0);
    let base = with_overrides(&base, &[("variation.scale".into(), 1.0)]).expect("valid");
    let mc = MonteCarlo {
        samples: 19,
        spread: Spread::Uniform(0.45),
        seed: 5,
        parameters: twip::params::ParamMask::all_but_g(),
    };
    let spec = SweepSpec::default()
        .with_monte_carlo(mc)
        .with_controllers(vec![ControllerKind::Ismc, ControllerKind::StateFeedback]);
    let rows = run_sweep(&base, &spec, &|_, _| {}).expect("runs");
    assert_eq!(rows.len(), 2 * 19);
    let mut fell = 0;
    for r in &rows {
        let (i, f) = r.sample.expect("sampled");
        let mut v = *base.plant.variation();
        for (vi, fi) in v.factors.iter_mut().zip(f) {
            *vi *= fi;
        }
        let mut s = base.clone();
        s.plant =
            twip::variation::PlantSchedule::new(s.design.spec.params, s.design.spec.b4_sign, v)
                .expect("valid");
        // A sweep's runs leave out the estimation indices (its rows do not report them).
        let sim = s.sim.without_estimation_indices();
        let scalar =
            twip::sim::simulate(&s.closed_loop(r.controller).expect("loop"), &sim, &mut ())
                .expect("runs");
        assert_eq!(r.summary, scalar, "sample {i}, {}", r.controller.name());
        assert_eq!(r.summary.estimation, None);
        fell += usize::from(!r.summary.outcome.completed());
    }
    println!(
        "{} rows equal to the scalar runs, {fell} of them fell",
        rows.len()
    );
}

#[test]
fn the_state_feedback_edge_is_found_and_bracketed() {
    let base = parameter();
    let limit = find_limit(
        &base,
        &LimitSpec::new(
            ControllerKind::StateFeedback,
            "variation.scale",
            (1.0, 1.45),
            0.002,
        ),
    )
    .expect("runs");
    println!("{limit} ({} runs)", limit.evaluations);
    let LimitFinding::Edge { holds, fails } = limit.finding else {
        panic!("state feedback falls at 1.45 and holds at 1.0: {limit}");
    };
    assert!(fails > holds && fails - holds <= 0.002);
    // docs/reproduction.md §7: the state-feedback loop holds to about +30 %.
    assert!((1.25..1.40).contains(&holds), "{holds}");
    let at = |v: f64| {
        let s = with_overrides(&base, &[("variation.scale".into(), v)]).expect("valid");
        twip::sweep::holds(&s.run(ControllerKind::StateFeedback, &mut ()).expect("runs"))
    };
    assert!(at(holds) && !at(fails));
    // The ISMC holds over the same range.
    let ismc = find_limit(
        &base,
        &LimitSpec::new(ControllerKind::Ismc, "variation.scale", (1.0, 1.45), 0.002),
    )
    .expect("runs");
    assert_eq!(ismc.finding, LimitFinding::HoldsThroughout, "{ismc}");
}
