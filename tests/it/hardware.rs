//! The hardware layer (docs/reproduction.md §11): a sampled controller, delay, torque limits,
//! sensor noise, bias and quantisation, checked against the continuous loop, an independent
//! integration, and the figures of an independent implementation of the same conventions.

use std::path::Path;
use std::process::Command;

use nalgebra::{SMatrix, SVector};
use twip::control::sampled::{Discretization, discretize};
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sim::Sample;

use crate::common::edited;
use crate::common::shipped;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, Path::new("hw.toml")).expect("valid scenario")
}

/// The regulation scenario, `t_end` seconds, with extra tables appended.
fn regulation(t_end: f64, tables: &str) -> String {
    let text = edited(
        &shipped("regulation.toml"),
        "t_end = 50.0",
        &format!("t_end = {t_end:?}"),
    );
    format!("{text}\n{tables}\n")
}

fn trace(s: &Scenario, kind: ControllerKind) -> (Vec<Sample>, twip::sim::RunSummary) {
    let mut samples = Vec::new();
    let run = s.run(kind, &mut samples).expect("runs");
    (samples, run)
}

#[test]
fn sampled_at_every_step_agrees_with_the_continuous_loop_to_first_order() {
    // With period = dt, no delay, no limit and perfect sensors the sampled loop differs from
    // the paper's continuous one only in holding u over each step, where the continuous loop
    // re-evaluates it at the RK4 stages: a local error of O(dt²), a global one of O(dt). So
    // the gap is small and halves with dt.
    let gap = |dt: f64| {
        let base = edited(&regulation(5.0, ""), "dt = 0.001", &format!("dt = {dt:?}"));
        let cont = scenario(&base);
        let sampled = scenario(&format!("{base}[sampling]\nperiod = {dt:?}\n"));
        let (a, _) = trace(&cont, ControllerKind::Ismc);
        let (b, _) = trace(&sampled, ControllerKind::Ismc);
        assert_eq!(a.len(), b.len());
        let gap = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p.x - q.x).amax())
            .fold(0.0f64, f64::max);
        // The fastest any state moves, from the continuous trace.
        let speed = a
            .windows(2)
            .map(|w| (w[1].x - w[0].x).amax() / dt)
            .fold(0.0f64, f64::max);
        (gap, speed)
    };
    let ((g1, v1), (g2, _)) = (gap(1e-3), gap(5e-4));
    println!(
        "max |x_sampled − x_continuous| over 5 s: {g1:.3e} at dt = 1 ms, {g2:.3e} at 0.5 ms, \
         ratio {:.2}; (dt/2)·max|ẋ| = {:.3e}",
        g1 / g2,
        0.5e-3 * v1
    );
    // Holding u over a step acts like a delay of about dt/2 in the control, which shifts the
    // response by at most (dt/2)·max|ẋ| (we measure half of that).
    assert!(g1 < 0.5e-3 * v1, "{g1}");
    assert!((1.7..2.3).contains(&(g1 / g2)), "first order: {}", g1 / g2);
}

#[test]
fn u_is_held_on_the_sampling_grid_shifted_by_the_delay_and_never_beyond_the_limit() {
    let s = scenario(&regulation(
        3.0,
        "[sampling]\nperiod = 0.005\ndelay = 0.002\n[actuator]\ntorque_limit = 8.0",
    ));
    for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
        let (samples, _) = trace(&s, kind);
        let (n, m) = (5, 2);
        let mut changes = 0;
        for (j, w) in samples.windows(2).enumerate() {
            let j = j + 1;
            if w[1].u != w[0].u {
                changes += 1;
                assert_eq!((j + n - m) % n, 0, "{kind:?}: u changed at step {j}");
            }
        }
        // Before the first command arrives the torque is zero.
        assert!(
            samples[..m]
                .iter()
                .all(|s| s.u == nalgebra::Vector2::zeros())
        );
        assert_ne!(samples[m].u, nalgebra::Vector2::zeros());
        let peak = samples.iter().map(|s| s.u.amax()).fold(0.0f64, f64::max);
        println!(
            "{kind:?}: {changes} changes of u, all on steps ≡ {m} (mod {n}); peak |u| = {peak}"
        );
        assert!(changes > 100);
        assert!(
            peak <= 8.0 && peak > 7.99,
            "the limit is reached and never passed: {peak}"
        );
    }
}

#[test]
fn bias_and_quantisation_act_on_the_measurement_only() {
    // A yaw bias: the ISMC drives the *measured* yaw to zero (its integral removes the
    // steady error), so the true yaw settles at −bias; a coarse quantum on x1 does not make
    // the true x1 lie on the quantum's grid.
    let (bias, q) = (0.02, 0.01);
    let s = scenario(&regulation(
        20.0,
        &format!("[sensor]\nbias = [0.0, 0.0, {bias:?}]\nquantum = [{q:?}, 0.0, 0.0]"),
    ));
    let (samples, run) = trace(&s, ControllerKind::Ismc);
    assert!(run.outcome.completed(), "{}", run.outcome);
    let last = samples.last().expect("samples");
    println!(
        "final yaw {:.6} (bias {bias}), final x1 {:.6}",
        last.x[4], last.x[0]
    );
    assert!(
        (last.x[4] + bias).abs() < 1e-3,
        "true yaw at −bias: {}",
        last.x[4]
    );
    let off_grid = samples
        .iter()
        .filter(|s| ((s.x[0] / q) - (s.x[0] / q).round()).abs() > 1e-6)
        .count();
    assert!(off_grid > samples.len() / 2, "the true x1 is not quantised");
    // The same scenario without sensor effects ends at zero yaw.
    let ideal = scenario(&regulation(20.0, "[sensor]\nseed = 1"));
    let (ideal_samples, _) = trace(&ideal, ControllerKind::Ismc);
    assert!(ideal_samples.last().expect("samples").x[4].abs() < 1e-4);
}

/// Runs `twip run` on `file` in `dir` with `threads` threads, returning the trace bytes.
fn cli_trace(dir: &Path, file: &str, threads: &str) -> Vec<u8> {
    let out = format!("o{threads}");
    let o = Command::new(env!("CARGO_BIN_EXE_twip"))
        .args(["run", file, "--out", &out])
        .env("RAYON_NUM_THREADS", threads)
        .current_dir(dir)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(dir.join(&out).join("hw").join("trace_ismc.csv")).expect("trace")
}

#[test]
fn seeded_noise_is_byte_identical_across_reruns_and_threads_and_differs_across_seeds() {
    let dir = crate::common::temp_dir("hw", "noise");
    let text = edited(
        &edited(
            &shipped("hardware.toml"),
            "name = \"hardware\"",
            "name = \"hw\"",
        ),
        "t_end = 50.0",
        "t_end = 3.0",
    );
    std::fs::write(dir.join("a.toml"), &text).expect("write");
    std::fs::write(dir.join("b.toml"), edited(&text, "seed = 1", "seed = 2")).expect("write");
    let a1 = cli_trace(&dir, "a.toml", "1");
    let a2 = cli_trace(&dir, "a.toml", "2");
    let a2again = cli_trace(&dir, "a.toml", "2");
    let b = cli_trace(&dir, "b.toml", "2");
    println!(
        "trace: {} bytes; seed 1 on 1 and 2 threads equal: {}; seed 2 differs: {}",
        a1.len(),
        a1 == a2,
        a1 != b
    );
    assert_eq!(a1, a2);
    assert_eq!(a2, a2again);
    assert_ne!(a1, b);
}

#[test]
fn zoh_is_the_exact_solution_of_the_controller_equations_over_a_period() {
    // An independent check of Φ and Γ: a fine RK4 of c' = Ac·c + Bc·w with w held, Ac and Bc
    // written out here from the observer and the law (not taken from the discretisation).
    let s = scenario(&regulation(1.0, ""));
    let d = &s.design;
    let law = d.controller(ControllerKind::Ismc).expect("law");
    let o = d.observer;
    let ga = law.ga();
    let gb = law.gb();
    let deriv = |c: &SVector<f64, 5>, w: &SVector<f64, 7>| {
        let q = c.fixed_rows::<3>(0).into_owned();
        let y = w.fixed_rows::<3>(0).into_owned();
        let u = w.fixed_rows::<2>(3).into_owned();
        let uc = w.fixed_rows::<2>(5).into_owned();
        let xhat = o.fy * y + o.f1 * q;
        let qd = o.aq * q + o.bq * u + o.lq * y;
        let zd = -(ga * xhat + gb * uc);
        SVector::<f64, 5>::from_column_slice(&[qd[0], qd[1], qd[2], zd[0], zd[1]])
    };
    for period in [0.001, 0.005, 0.02, 0.1] {
        let (phi, gamma): (SMatrix<f64, 5, 5>, SMatrix<f64, 5, 7>) =
            discretize(&law, &o, period, Discretization::Zoh).expect("finite");
        let c0 = SVector::<f64, 5>::from_column_slice(&[0.3, -0.2, 0.1, 0.05, -0.04]);
        let w = SVector::<f64, 7>::from_column_slice(&[0.1, 0.2, 0.3, 1.5, -2.0, 0.7, -0.4]);
        let steps = 20_000;
        let h = period / steps as f64;
        let mut c = c0;
        for _ in 0..steps {
            let k1 = deriv(&c, &w);
            let k2 = deriv(&(c + k1 * (h / 2.0)), &w);
            let k3 = deriv(&(c + k2 * (h / 2.0)), &w);
            let k4 = deriv(&(c + k3 * h), &w);
            c += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        }
        let zoh = phi * c0 + gamma * w;
        let rel = (zoh - c).amax() / c.amax();
        println!("Tc = {period}: |ZOH − fine RK4| / |c| = {rel:.2e}");
        assert!(rel < 1e-11, "{period}: {rel}");
        // Euler is the first-order approximation of the same: its error grows with Tc.
        let (pe, ge) = discretize(&law, &o, period, Discretization::Euler).expect("finite");
        let euler = pe * c0 + ge * w;
        assert!((euler - c).amax() > (zoh - c).amax());
    }
}

/// The §11 figures of an independent implementation of these conventions, within 1 % (they
/// are printed to three significant digits).
fn near(ours: f64, theirs: f64) -> bool {
    (ours / theirs - 1.0).abs() < 0.01
}

#[test]
fn the_figures_of_an_independent_implementation() {
    // Regulation with Tc = 5 ms: ISMC ITSE ≈ (0.0653, 0.0043, 0.0114).
    let s = scenario(&regulation(50.0, "[sampling]\nperiod = 0.005"));
    let run = s.run(ControllerKind::Ismc, &mut ()).expect("runs");
    let itse: Vec<f64> = run.outputs.iter().map(|e| e.itse).collect();
    println!("Tc = 5 ms, ISMC ITSE = {itse:.5?} (≈ 0.0653, 0.0043, 0.0114)");
    assert!(run.outcome.completed());
    for (o, t) in itse.iter().zip([0.0653, 0.0043, 0.0114]) {
        assert!(near(*o, t), "{o} vs {t}");
    }
    // With a 5 N·m limit the ISMC falls at ≈ 1.35 s; state feedback holds with ITSE ≈
    // (0.134, 0.0113, 0.026).
    let s = scenario(&regulation(
        50.0,
        "[sampling]\nperiod = 0.005\n[actuator]\ntorque_limit = 5.0",
    ));
    let ismc = s.run(ControllerKind::Ismc, &mut ()).expect("runs");
    let sf = s.run(ControllerKind::StateFeedback, &mut ()).expect("runs");
    println!(
        "5 N·m: ISMC {}; state feedback {}, ITSE {:.4?}",
        ismc.outcome,
        sf.outcome,
        sf.outputs.map(|e| e.itse)
    );
    match ismc.outcome {
        twip::sim::Outcome::Fell { t, .. } => assert!((t - 1.35).abs() < 0.02, "{t}"),
        other => panic!("the ISMC should fall under a 5 N·m limit, got {other}"),
    }
    assert!(sf.outcome.completed());
    for (o, t) in sf.outputs.iter().zip([0.134, 0.0113, 0.026]) {
        assert!(near(o.itse, t), "{} vs {t}", o.itse);
    }
    // The ISMC stays upright up to Tc ≈ 0.1 s, chattering there.
    let at = |tc: f64| {
        let s = scenario(&regulation(50.0, &format!("[sampling]\nperiod = {tc:?}")));
        s.run(ControllerKind::Ismc, &mut ()).expect("runs")
    };
    let (edge, past) = (at(0.1), at(0.11));
    let nominal = at(0.005);
    println!(
        "Tc = 0.1 s: {} (peak {:.1} N·m, {:.0} N·m/s of variation, {:.2} of the power above 10 Hz); 0.11 s: {}",
        edge.outcome,
        edge.control.peak_torque,
        edge.control.chattering,
        edge.control.hf_share.unwrap_or(f64::NAN),
        past.outcome
    );
    assert!(edge.outcome.completed() && !past.outcome.completed());
    assert!(edge.control.chattering > 20.0 * nominal.control.chattering);
    assert!(edge.control.hf_share > nominal.control.hf_share);
}

#[test]
fn the_firmware_loop_gives_the_simulators_numbers() {
    // A user's own loop over the public API (the way firmware would run the controller):
    // read y, tick, hold the command for N steps of the plant. Same numbers as the library's
    // sampled loop, to the last bit.
    let s = scenario(&regulation(2.0, "[sampling]\nperiod = 0.004"));
    let (samples, _) = trace(&s, ControllerKind::StateFeedback);
    let sl = s
        .sampled_loop(ControllerKind::StateFeedback)
        .expect("valid")
        .expect("sampled");
    let mut ctrl = *sl.controller();
    let plant = s.plant.final_plant();
    let mut x = s.sim.x0;
    let dt = s.sim.dt;
    let mut u = nalgebra::Vector2::zeros();
    for (j, sample) in samples.iter().enumerate() {
        assert_eq!(sample.x, x, "step {j}");
        if j % 4 == 0 {
            let y = twip::sim::measure(&x);
            if j == 0 {
                ctrl.start(&y);
            }
            u = ctrl.tick(&y, &nalgebra::Vector2::zeros()).u;
        }
        assert_eq!(sample.u, u, "step {j}");
        let mut f = |_t: f64, x: &twip::model::State| twip::model::Plant::deriv(plant, x, &u);
        x = twip::rk4::rk4_step(&mut f, j as f64 * dt, &x, dt);
    }
}

#[test]
fn every_new_key_is_validated_with_its_name() {
    let cases = [
        ("[sampling]\nperiod = 0.0045", "sampling.period"),
        ("[sampling]\nperiod = 0.0", "sampling.period"),
        (
            "[sampling]\nperiod = 0.004\ndelay = 0.044",
            "sampling.delay",
        ),
        (
            "[sampling]\nperiod = 0.004\ndelay = 0.0015",
            "sampling.delay",
        ),
        (
            "[sampling]\nperiod = 0.004\ndiscretization = \"tustin\"",
            "discretization",
        ),
        ("[actuator]\ntorque_limit = -1.0", "actuator.torque_limit"),
        ("[actuator]\ntorque_limit = 0.0", "actuator.torque_limit"),
        ("[actuator]\nstall_torque = 5.0", "actuator.free_speed"),
        ("[sensor]\nnoise = [0.0, -0.1, 0.0]", "sensor.noise[1]"),
        ("[sensor]\nquantum = [-1e-3, 0.0, 0.0]", "sensor.quantum[0]"),
        ("[sensor]\nbias = [0.0, 0.0]", "sensor.bias"),
        ("[sensor]\nnoise = [nan, 0.0, 0.0]", "sensor.noise[0]"),
        ("[sensor]\nseed = -1", "seed"),
    ];
    for (table, key) in cases {
        let text = regulation(1.0, table);
        let err = Scenario::from_toml(&text, Path::new("hw.toml"))
            .expect_err(table)
            .to_string();
        println!("{table:?} → {err}");
        assert!(err.contains(key), "{table:?}: {err}");
    }
}

#[test]
fn the_period_limit_is_found_on_the_dt_grid() {
    let s = scenario(&regulation(20.0, "[sampling]\nperiod = 0.005"));
    let l = twip::sweep::find_limit(
        &s,
        &twip::sweep::LimitSpec::new(ControllerKind::Ismc, "sampling.period", (0.001, 0.3), 1e-6)
            .with_criterion(twip::sweep::Criterion::Upright),
    )
    .expect("runs");
    println!("{l} ({} runs, stop {:?})", l.evaluations, l.stop);
    let twip::sweep::LimitFinding::Edge { holds, fails } = l.finding else {
        panic!("an edge: {l}");
    };
    let dt = s.sim.dt;
    for v in [holds, fails] {
        assert!(
            ((v / dt) - (v / dt).round()).abs() < 1e-9,
            "{v} is not a multiple of dt"
        );
    }
    assert!(
        ((fails - holds) / dt - 1.0).abs() < 1e-9,
        "adjacent grid points"
    );
    assert!((0.09..0.12).contains(&holds), "{holds}");
}

#[test]
fn every_stream_has_its_own_noise_and_each_is_reproducible() {
    let s = scenario(&regulation(
        2.0,
        "[sensor]\nnoise = [0.0, 0.002, 0.0]\nseed = 5",
    ));
    let run = |stream| {
        let mut samples = Vec::new();
        s.run_stream(ControllerKind::StateFeedback, &mut samples, stream)
            .expect("runs");
        samples.last().expect("samples").x
    };
    assert_eq!(run(0), run(0));
    assert_ne!(run(0), run(1));
    assert_ne!(run(1), run(2));
}

#[test]
fn a_sampled_run_without_estimation_indices_loses_those_alone() {
    // Sweeps run hardware scenarios without the estimation tally; nothing else may move.
    let full = scenario(&shipped("hardware.toml"));
    let quiet = Scenario {
        sim: full.sim.without_estimation_indices(),
        ..full.clone()
    };
    for kind in [ControllerKind::Ismc, ControllerKind::SuperTwisting] {
        let with = full.run_stream(kind, &mut (), 3).expect("runs");
        let without = quiet.run_stream(kind, &mut (), 3).expect("runs");
        assert!(with.estimation.is_some() && without.estimation.is_none());
        assert_eq!(
            twip::sim::RunSummary {
                estimation: with.estimation,
                ..without
            },
            with,
            "{}",
            kind.name()
        );
    }
}

#[test]
fn delays_of_several_periods_run_and_past_ten_periods_are_refused() {
    let text = |delay: &str| {
        edited(
            &edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 2.0"),
            "delay = 0.004",
            &format!("delay = {delay}"),
        )
    };
    let run = |delay: &str| {
        let s = Scenario::from_toml(&text(delay), Path::new("late.toml")).expect("scenario");
        let mut samples: Vec<Sample> = Vec::new();
        s.run(ControllerKind::StateFeedback, &mut samples)
            .expect("run");
        samples
    };
    // With two periods (8 ms) the first command reaches the wheels at 8 ms, not before.
    let two = run("0.008");
    let first_torque = two
        .iter()
        .position(|x| x.u.iter().any(|v| *v != 0.0))
        .expect("a torque");
    assert_eq!(first_torque, 8, "at step {first_torque}");
    // Ten periods is the cap: 40 ms runs, 44 ms is refused naming the key.
    assert!(run("0.04").len() > 1);
    let err = Scenario::from_toml(&text("0.044"), Path::new("late.toml"))
        .expect_err("refused")
        .to_string();
    assert!(
        err.contains("sampling.delay") && err.contains("10 periods"),
        "{err}"
    );
}

/// The readings and commands at every step (the latest tick's).
#[derive(Default)]
struct Ticks(Vec<twip::sim::TickInfo>);

impl twip::sim::Recorder for Ticks {
    fn record(&mut self, _sample: &Sample) -> twip::Result<()> {
        Ok(())
    }

    fn record_tick(&mut self, _sample: &Sample, tick: &twip::sim::TickInfo) -> twip::Result<()> {
        self.0.push(*tick);
        Ok(())
    }
}

/// hardware.toml for 3 s with `[excitation]` (and `precision`), state feedback alone.
fn excited(extra: &str, precision: &str) -> Scenario {
    let text = edited(
        &edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 3.0"),
        "discretization = \"zoh\"",
        &format!("discretization = \"zoh\"\nprecision = \"{precision}\""),
    );
    Scenario::from_toml(&format!("{text}\n{extra}"), Path::new("excited.toml")).expect("scenario")
}

const EXPERIMENT: &str = "[excitation]\nsum = 1.0\ndifference = 0.5\nhold = 0.1\nseed = 3\n";

#[test]
fn the_excitation_is_the_firmwares_sequence_added_before_the_limit_and_replays_bit_for_bit() {
    for precision in ["f64", "f32"] {
        for kind in [ControllerKind::StateFeedback, ControllerKind::Ismc] {
            let s = excited(EXPERIMENT, precision);
            let mut ticks = Ticks::default();
            s.run(kind, &mut ticks).expect("run");
            let (period_steps, _) = s.sampled_loop_of(kind).expect("loop").steps();
            let ticks: Vec<_> = ticks.0.iter().step_by(period_steps).copied().collect();
            assert!(ticks.len() > 700, "{}", ticks.len());
            // The robot's side: the exported constants, the firmware's generator, the readings.
            let sl = s.sampled_loop_of(kind).expect("loop");
            let spec = *sl.controller().excitation().expect("excitation");
            assert_eq!(spec.hold_ticks, 25);
            let c = *sl.controller().constants();
            let mut sent = 0;
            if precision == "f64" {
                let mut law = twip_firmware::Controller::new(c);
                let mut ex = twip_firmware::Excitation::new(spec);
                for (k, t) in ticks.iter().enumerate() {
                    let y = [t.y[0], t.y[1], t.y[2]];
                    if k == 0 {
                        law.start(y);
                    }
                    let u = law.tick_with(y, [0.0; 2], Some(ex.tick())).u;
                    assert_eq!(u, [t.cmd[0], t.cmd[1]], "{precision} {kind:?} tick {k}");
                    sent += 1;
                }
            } else {
                let mut law = twip_firmware::Controller::<f32>::new(c.to());
                let mut ex = twip_firmware::Excitation::new(spec.to::<f32>());
                for (k, t) in ticks.iter().enumerate() {
                    let y = [t.y[0] as f32, t.y[1] as f32, t.y[2] as f32];
                    if k == 0 {
                        law.start(y);
                    }
                    let u = law.tick_with(y, [0.0; 2], Some(ex.tick())).u;
                    assert_eq!(
                        [f64::from(u[0]), f64::from(u[1])],
                        [t.cmd[0], t.cmd[1]],
                        "{precision} {kind:?} tick {k}"
                    );
                    sent += 1;
                }
            }
            assert_eq!(sent, ticks.len());
        }
    }
}

#[test]
fn the_excitation_moves_the_commands_by_its_sequence_and_bad_tables_are_refused() {
    let kind = ControllerKind::StateFeedback;
    // Motors strong enough that the first commands are not clipped.
    let strong = |extra: &str| {
        let text = edited(
            &edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 3.0"),
            "torque_limit = 10.0",
            "torque_limit = 100.0",
        );
        Scenario::from_toml(&format!("{text}\n{extra}"), Path::new("e.toml")).expect("scenario")
    };
    let (plain, with) = (strong(""), strong(EXPERIMENT));
    let mut a = Ticks::default();
    let mut b = Ticks::default();
    plain.run(kind, &mut a).expect("run");
    with.run(kind, &mut b).expect("run");
    // At the first tick the law's own command is the same: the difference is the excitation,
    // ±1 on both wheels and ±0.5 in opposite signs.
    let d = b.0[0].cmd - a.0[0].cmd;
    let (s, diff) = ((d[0] + d[1]) / 2.0, (d[0] - d[1]) / 2.0);
    assert!(
        (s.abs() - 1.0).abs() < 1e-9 && (diff.abs() - 0.5).abs() < 1e-9,
        "{d:?}"
    );
    for (table, key) in [
        ("[excitation]\nsum = -1.0\n", "excitation.sum"),
        ("[excitation]\nsum = 1.0\nhold = 0.005\n", "excitation.hold"),
        ("[excitation]\nsum = 1.0\nhold = 0.0\n", "excitation.hold"),
        ("[excitation]\nsum = 1.0\nsumm = 2.0\n", "summ"),
    ] {
        let text = edited(&shipped("hardware.toml"), "t_end = 50.0", "t_end = 3.0");
        let err = Scenario::from_toml(&format!("{text}\n{table}"), Path::new("e.toml"))
            .expect_err(table)
            .to_string();
        assert!(err.contains(key), "{table}: {err}");
    }
    let err = Scenario::from_toml("[excitation]\nsum = 1.0\n", Path::new("e.toml"))
        .expect_err("no sampling")
        .to_string();
    assert!(err.contains("[sampling]"), "{err}");
}
