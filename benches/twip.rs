//! Criterion benchmarks on fixed inputs: the plant, the closed-loop step, the lane engine and a
//! 1,000-sample Monte-Carlo sweep, a whole scenario,
//! `twip paper` end to end, `twip identify`'s 60 s fit, robust pole placement and the Riccati
//! solve.
//!
//! `cargo bench` (release build); medians are in README.md with the machine.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Complex, DMatrix};
use twip::batch::OutputOptions;
use twip::ismc::ControllerKind;
use twip::lti::pack::Pack;
use twip::model::{Input, Plant, State};
use twip::rk4::rk4_step;
use twip::scenario::Scenario;
use twip::sim::sampled::plant_step;
use twip::sim::{
    ClosedLoop, HeldPlant, LoopState, Run, SampledLoop, SimConfig, simulate, simulate_lanes,
    simulate_sampled, simulate_sampled_lanes,
};
use twip::study::balance::{
    Autoreset, BalanceTask, DEFAULT_ROBOT, Observe, Randomize, StepBuffers,
};
use twip::study::fleet::Fleet;
use twip::sweep::{Spread, SweepSpec, run_sweep};
use twip::variation::{PlantSchedule, Variation};

/// The repository's root (this package is its `benches/` folder).
fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The `twip` binary of the same build, beside this benchmark's folder (`target/release/`).
/// The benchmarks that run the CLI need it built first: `cargo build --release`.
fn twip_bin() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("the benchmark's path");
    let bin = exe
        .parent()
        .and_then(Path::parent)
        .map(|d| d.join(format!("twip{}", std::env::consts::EXE_SUFFIX)))
        .expect("target/release/");
    assert!(
        bin.is_file(),
        "{} is missing: run `cargo build --release` before the benches that run the CLI",
        bin.display()
    );
    bin
}

/// A Monte-Carlo sweep of `samples` samples (±10 %, seed 1) of the ISMC alone.
fn monte_carlo(samples: usize) -> SweepSpec {
    SweepSpec::monte_carlo(samples, Spread::Uniform(0.1), 1)
        .with_controllers(vec![ControllerKind::Ismc])
}

fn continuous() -> Scenario {
    Scenario::from_toml(
        twip::paper::EMBEDDED_DECOUPLED[1].1,
        Path::new("continuous.toml"),
    )
    .expect("shipped config")
}

fn model(c: &mut Criterion) {
    let s = continuous();
    let plant = s.design.twip;
    let x = State::new(0.1, -0.2, 0.2, 0.3, 0.3, -0.1);
    let u = Input::new(1.5, -0.7);
    c.bench_function("plant derivative", |b| {
        b.iter(|| plant.deriv(black_box(&x), black_box(&u)))
    });
    // The physics of one RK4 step: four plant calls, each on the state the previous one gave.
    let mut open_loop = |_t: f64, x: &State| plant.deriv(x, &u);
    c.bench_function("open-loop RK4 step (6 states: the plant alone)", |b| {
        b.iter(|| rk4_step(&mut open_loop, 1.234, black_box(&x), 1e-3))
    });
    let cl = s.closed_loop(ControllerKind::Ismc).expect("loop");
    let reg = Scenario::from_toml(twip::paper::EMBEDDED_DECOUPLED[0].1, Path::new("r.toml"))
        .expect("config");
    let cl_reg = reg.closed_loop(ControllerKind::Ismc).expect("loop");
    // Each iteration steps a copy of the same run from x0 (the paper's initial state).
    for (name, l) in [("regulation", &cl_reg), ("continuous disturbance", &cl)] {
        let run = Run::new(l, 1e-3, &s.sim.x0).expect("valid");
        c.bench_function(&format!("closed-loop RK4 step, Run::step ({name})"), |b| {
            b.iter(|| black_box(run).step())
        });
    }
    // The C anchor's `seg` mode: 10 s (10 000 steps) from x0, so the state never decays into
    // subnormal numbers; the time per step is the median / 10 000.
    let mut g = c.benchmark_group("Run::step, 10 s segment");
    for (name, l) in [("regulation", &cl_reg), ("continuous disturbance", &cl)] {
        g.bench_function(format!("{name}, 10 000 steps"), |b| {
            b.iter(|| {
                let mut run = Run::new(l, 1e-3, &s.sim.x0).expect("valid");
                for _ in 0..10_000 {
                    black_box(run.step());
                }
                run.plant_state()
            })
        });
    }
    g.finish();
    // The lane engine: 64 runs of that segment, 8 at a time in SIMD lanes, each with its own
    // plant (Monte-Carlo-like factors); the time per sample-step is the median / 640 000.
    let mut g = c.benchmark_group("lanes");
    g.sample_size(20);
    let seg = SimConfig::new(1e-3, 10.0, s.sim.x0).expect("valid");
    let loops: Vec<ClosedLoop> = (0..64)
        .map(|i| {
            let mut v = Variation::none();
            for (j, f) in v.factors.iter_mut().enumerate().take(10) {
                *f = 1.0 + 0.1 * (((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0);
            }
            let plant = PlantSchedule::new(reg.design.spec.params, reg.design.spec.b4_sign, v)
                .expect("valid");
            ClosedLoop::new(
                plant,
                *cl_reg.observer(),
                *cl_reg.controller(),
                cl_reg.disturbance().clone(),
                cl_reg.observer_input(),
            )
        })
        .collect();
    let runs: Vec<(&ClosedLoop, &SimConfig)> = loops.iter().map(|l| (l, &seg)).collect();
    g.bench_function(
        "simulate_lanes, 64 runs × 10 000 steps (regulation)",
        |b| b.iter(|| simulate_lanes(black_box(&runs))),
    );
    let quiet = seg.without_estimation_indices();
    let quiet_runs: Vec<(&ClosedLoop, &SimConfig)> = loops.iter().map(|l| (l, &quiet)).collect();
    g.bench_function(
        "simulate_lanes, the same without estimation indices (as a sweep runs them)",
        |b| b.iter(|| simulate_lanes(black_box(&quiet_runs))),
    );
    g.bench_function("simulate, the same 64 runs one by one", |b| {
        b.iter(|| {
            runs.iter()
                .map(|(l, c)| simulate(l, c, &mut ()).expect("runs"))
                .collect::<Vec<_>>()
        })
    });
    g.finish();
    // A 1,000-sample Monte-Carlo sweep of the regulation scenario (10 s) through the public
    // sweep API, on one thread: the time per sample-step is the median / 10 000 000.
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    let reg10 =
        twip::sweep::with_overrides(&reg, &[("simulation.t_end".into(), 10.0)]).expect("valid");
    let spec = monte_carlo(1000);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    g.bench_function(
        "run_sweep, 1,000 Monte-Carlo samples × 10 s, one thread",
        |b| b.iter(|| one.install(|| run_sweep(&reg10, &spec, &|_, _| {}).expect("runs"))),
    );
    g.finish();
    let x0: LoopState = cl.initial_state(&s.sim.x0);
    c.bench_function(
        "closed-loop RK4 step, ClosedLoop::advance (in and out of (x, q̂, z))",
        |b| b.iter(|| cl.advance(black_box(0.0), black_box(&x0), 1e-3)),
    );
    let mut f = |t: f64, x: &LoopState| cl.deriv(t, x);
    c.bench_function(
        "closed-loop RK4 step, generic rk4_step on ClosedLoop::deriv (the definition)",
        |b| b.iter(|| rk4_step(&mut f, black_box(0.0), black_box(&x0), 1e-3)),
    );
    let mut g = c.benchmark_group("scenario");
    g.sample_size(20);
    for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
        let cl = s.closed_loop(kind).expect("loop");
        g.bench_function(
            format!("50 s continuous, dt = 1 ms, {}", kind.name()),
            |b| b.iter(|| simulate(&cl, &s.sim, &mut ()).expect("runs")),
        );
    }
    g.finish();
    // No slowdown at rest: the cost per step must not grow with the horizon once the state has
    // decayed (subnormal numbers would make the second 400 s some 25 times dearer).
    let mut g = c.benchmark_group("at rest");
    g.sample_size(10);
    let reg = Scenario::from_toml(twip::paper::EMBEDDED_DECOUPLED[0].1, Path::new("r.toml"))
        .expect("config");
    let cl = reg.closed_loop(ControllerKind::Ismc).expect("loop");
    for t_end in [400.0, 800.0] {
        let config = twip::sim::SimConfig::new(1e-3, t_end, reg.sim.x0).expect("valid");
        g.bench_function(format!("regulation, {t_end} s, ismc"), |b| {
            b.iter(|| simulate(&cl, &config, &mut ()).expect("runs"))
        });
    }
    g.finish();
}

/// Factors of ±10 % for run i (a fixed pattern, Monte-Carlo-like).
fn spread(i: usize) -> Variation {
    let mut v = Variation::none();
    for (j, f) in v.factors.iter_mut().enumerate().take(10) {
        *f = 1.0 + 0.1 * (((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0);
    }
    v
}

/// configs/hardware.toml with its motors swapped for 30:1 DC gearmotors on 24 V (the same
/// sampling, delay and sensors; the design in volts).
fn dc_motor(root: &Path) -> Scenario {
    let mut text = std::fs::read_to_string(root.join("configs/hardware.toml")).expect("config");
    for key in [
        "torque_limit = 10.0",
        "stall_torque = 12.0",
        "free_speed = 40.0",
    ] {
        assert!(text.contains(key), "hardware.toml changed: {key}");
        text = text.replacen(key, &format!("# {key}"), 1);
    }
    let motor = "[actuator]\nkind = \"dc_motor\"\nsupply = 24.0\nback_emf = 0.05\n\
                 resistance = 0.5\ngear = 30.0\nrotor_inertia = 2e-5\nviscous_friction = 0.1\n\
                 floor_friction = 0.05\n";
    let text = text.replacen("[actuator]\n", motor, 1);
    Scenario::from_toml(&text, Path::new("hardware_dc.toml")).expect("the DC-motor hardware")
}

/// The hardware loop (configs/hardware.toml: 250 Hz, one period of delay, motors, sensors),
/// scalar and in lanes, beside the continuous lanes in the same sitting; the Monte-Carlo
/// sweeps of both through `run_sweep` and the CLI; and the plant alone with the torque held,
/// as an environment steps it (one robot, and 1,024 in lanes).
fn hardware(c: &mut Criterion) {
    let root = repo();
    let read = |name: &str| {
        let path = root.join("configs").join(name);
        Scenario::load(&path).expect("shipped config")
    };
    let (hw, reg) = (read("hardware.toml"), read("regulation.toml"));
    let seg = SimConfig::new(1e-3, 10.0, hw.sim.x0)
        .expect("valid")
        .without_estimation_indices();
    let sampled: Vec<SampledLoop> = (0..64)
        .map(|i| {
            let plant =
                PlantSchedule::new(hw.design.spec.params, hw.design.spec.b4_sign, spread(i))
                    .expect("valid");
            SampledLoop::from_design(
                &hw.design,
                ControllerKind::Ismc,
                plant,
                hw.disturbance.clone(),
                hw.observer_input,
                &hw.hardware_or_ideal(),
                hw.sim.dt,
            )
            .expect("loop")
        })
        .collect();
    let cl_reg = reg.closed_loop(ControllerKind::Ismc).expect("loop");
    let continuous: Vec<ClosedLoop> = (0..64)
        .map(|i| {
            let plant =
                PlantSchedule::new(reg.design.spec.params, reg.design.spec.b4_sign, spread(i))
                    .expect("valid");
            ClosedLoop::new(
                plant,
                *cl_reg.observer(),
                *cl_reg.controller(),
                cl_reg.disturbance().clone(),
                cl_reg.observer_input(),
            )
        })
        .collect();
    // 64 runs × 10 001 samples each: the time per sample-step is the median / 640 064.
    let mut g = c.benchmark_group("hardware");
    g.sample_size(20);
    let runs: Vec<_> = sampled
        .iter()
        .enumerate()
        .map(|(i, l)| (l, &seg, i as u64))
        .collect();
    g.bench_function(
        "simulate_sampled_lanes, 64 runs × 10 s (hardware, ismc)",
        |b| b.iter(|| simulate_sampled_lanes(black_box(&runs)).expect("runs")),
    );
    let cruns: Vec<(&ClosedLoop, &SimConfig)> = continuous.iter().map(|l| (l, &seg)).collect();
    g.bench_function("simulate_lanes, 64 runs × 10 s (regulation, ismc)", |b| {
        b.iter(|| simulate_lanes(black_box(&cruns)))
    });
    g.bench_function(
        "simulate_sampled, the same 64 hardware runs one by one",
        |b| {
            b.iter(|| {
                runs.iter()
                    .map(|&(l, c, s)| simulate_sampled(l, c, &mut (), s).expect("runs"))
                    .collect::<Vec<_>>()
            })
        },
    );
    g.finish();
    // 200 Monte-Carlo samples × 50 s on one thread, through the library and the CLI: the
    // time per sample-step is the median / 10 000 200.
    let mut g = c.benchmark_group("hardware Monte-Carlo");
    g.sample_size(10);
    let spec = monte_carlo(200);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    // The same hardware on 30:1 DC gearmotors in volts (rotor, viscous and floor friction):
    // the driven plant's cost per sample-step against the torque kind's (goal ≤ 1.1 ×).
    let dc = dc_motor(root);
    for (name, s) in [
        ("hardware", &hw),
        ("regulation", &reg),
        ("hardware dc_motor", &dc),
    ] {
        g.bench_function(
            format!("run_sweep, {name}, 200 samples × 50 s, one thread"),
            |b| b.iter(|| one.install(|| run_sweep(s, &spec, &|_, _| {}).expect("runs"))),
        );
    }
    let out = std::env::temp_dir().join(format!("twip-bench-mc-{}", std::process::id()));
    for name in ["hardware", "regulation"] {
        let file = root.join("configs").join(format!("{name}.toml"));
        g.bench_function(
            format!("twip sweep {name}.toml --monte-carlo 200, one thread"),
            |b| {
                b.iter(|| {
                    let status = std::process::Command::new(twip_bin())
                        .args([
                            "sweep",
                            "--monte-carlo",
                            "200",
                            "--controllers",
                            "ismc",
                            "--out",
                        ])
                        .arg(&out)
                        .arg(&file)
                        .env("RAYON_NUM_THREADS", "1")
                        .stdout(std::process::Stdio::null())
                        .stderr(std::process::Stdio::null())
                        .status()
                        .expect("twip runs");
                    // A run that falls is a result: the sweep exits 0 (3 would be a run that
                    // diverged; docs/cli.md, "Exit status").
                    assert!(status.success(), "{status}");
                })
            },
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    g.finish();
    // The plant alone, the torque held over a 5 ms action (5 RK4 steps of 1 ms): the floor of
    // an environment's step. Per env-step: the median (one env), the median / 1 024.
    let mut g = c.benchmark_group("env step (plant only)");
    g.sample_size(20);
    let plant = hw.plant;
    let none = twip::disturbance::Disturbance::default();
    let x0 = hw.sim.x0;
    let torque = Input::new(1.5, -0.7);
    g.bench_function("one env: 5 × plant_step", |b| {
        b.iter(|| {
            let mut x = black_box(x0);
            for k in 0..5 {
                x = plant_step(&plant, &none, k as f64 * 1e-3, &x, &torque, 1e-3);
            }
            x
        })
    });
    let mut envs: Vec<HeldPlant> = (0..1024 / 8)
        .map(|chunk| {
            let mut p = HeldPlant::new();
            for l in 0..8 {
                let schedule = PlantSchedule::new(
                    hw.design.spec.params,
                    hw.design.spec.b4_sign,
                    spread(chunk * 8 + l),
                )
                .expect("valid");
                p.load(l, &schedule, &none, &x0);
            }
            p
        })
        .collect();
    let torques = [Pack::splat(1.5), Pack::splat(-0.7)];
    // From x0 every pitch stays below π/4, where sin and cos need no reduction; an agent's
    // robots lean further before they fall, and a pack with one such lane takes the reduced
    // path: the same robots from a pitch of 1 rad.
    let mut leaning = x0;
    leaning[2] = 1.0;
    for (name, start) in [("", x0), (", pitch 1 rad", leaning)] {
        g.bench_function(
            format!("1,024 envs in lanes: HeldPlant::steps × 128, 5 steps each{name}"),
            |b| {
                b.iter(|| {
                    for p in &mut envs {
                        for l in 0..8 {
                            p.set_state(l, &start);
                        }
                        black_box(p.steps(Pack::splat(0.0), Pack::splat(1e-3), &torques, 5));
                    }
                })
            },
        );
    }
    g.finish();
    // The whole env step in Rust, without Python: the default robot of `twip/Balance-v0`
    // (Table 1, 200 Hz, no delay, 10 N·m), 1,024 robots, the state observed, fixed actions.
    // Per env-step: the median / 1 024 (`python/bench/bench_env.py` adds the binding).
    let robot =
        Scenario::from_toml(DEFAULT_ROBOT, Path::new("balance.toml")).expect("the default robot");
    let fleet = Fleet::new(robot, 1024).expect("fleet");
    let mut task = BalanceTask::new(
        fleet,
        Randomize::default(),
        Observe::State,
        Some(1000),
        Autoreset::NextStep,
    );
    let mut obs = [0.0; 6];
    for i in 0..1024 {
        task.start(i, &[], &mut obs).expect("start");
    }
    let mut out = StepBuffers::default();
    let mut g = c.benchmark_group("env step (task)");
    g.sample_size(20);
    g.bench_function("1,024 envs: BalanceTask::step (the env's Rust core)", |b| {
        b.iter(|| {
            task.take_actions(|i| [((i % 7) as f64 - 3.0) * 0.01, 0.02])
                .expect("actions");
            task.step(&mut out).expect("step");
            black_box(out.rewards[0])
        })
    });
    g.finish();
}

fn paper(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("twip-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scenarios = twip::paper::PaperDesign::Decoupled
        .scenarios()
        .expect("configs");
    let mut g = c.benchmark_group("paper");
    g.sample_size(10);
    g.bench_function("twip paper, 8 runs, traces and tables written", |b| {
        b.iter(|| {
            let out = OutputOptions {
                dir: Some(dir.clone()),
                every: 1,
            };
            let r = twip::paper::run_paper(&scenarios, &out, "bench").expect("runs");
            r.write(&dir).expect("write");
        })
    });
    g.bench_function("twip paper, 8 runs, no output", |b| {
        b.iter(|| {
            let out = OutputOptions {
                dir: None,
                every: 1,
            };
            twip::paper::run_paper(&scenarios, &out, "bench").expect("runs")
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `twip identify`'s 60 s fit: examples/identify's log (written once by the CLI), five keys
/// freed from the guess, the delay fixed.
fn identify(c: &mut Criterion) {
    use twip::study::identify::{FreeKey, IdentifySpec, Log, identify};
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("60 s log at 250 Hz, l, i2, j, i3, sensor.bias[1]", |b| {
        // The log is written once, when this benchmark is selected.
        let root = repo().join("examples/identify");
        let dir = std::env::temp_dir().join(format!("twip-bench-identify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let o = std::process::Command::new(twip_bin())
            .arg("run")
            .arg(root.join("robot.toml"))
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("twip runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let log = Log::read(&dir.join("robot/trace_ismc.csv"), 0.004).expect("log");
        let base = Scenario::load(&root.join("guess.toml")).expect("guess");
        let free = FreeKey::parse_all(&["l", "i2", "j", "i3", "sensor.bias[1]"]).expect("keys");
        let spec = IdentifySpec::new(free);
        b.iter(|| identify(&base, std::slice::from_ref(&log), &spec, &|_| {}).expect("fit"));
        let _ = std::fs::remove_dir_all(&dir);
    });
    g.finish();
}

fn design(c: &mut Criterion) {
    let s = continuous();
    let (a, b) = (s.design.linear.a_dyn(), s.design.linear.b_dyn());
    let poles = twip::design::paper_poles();
    c.bench_function("place: TWIP 6×2, Tits–Yang", |bch| {
        bch.iter(|| twip::place::place(black_box(&a), black_box(&b), &poles).expect("placed"))
    });
    // A fixed 12-state, 4-input system (entries from a simple deterministic sequence).
    let n = 12;
    // A fixed pseudo-random sequence in [−1, 1) (SplitMix64), controllable in practice.
    let seq = |k: usize| {
        let mut z = (k as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let a12 = DMatrix::from_fn(n, n, |i, j| seq(i * n + j));
    let b12 = DMatrix::from_fn(n, 4, |i, j| seq(1000 + i * 4 + j));
    let p12: Vec<Complex<f64>> = (0..n)
        .map(|k| Complex::new(-1.0 - 0.5 * k as f64, 0.0))
        .collect();
    c.bench_function("place: random 12×4, Tits–Yang", |bch| {
        bch.iter(|| twip::place::place(black_box(&a12), black_box(&b12), &p12).expect("placed"))
    });
    let q = DMatrix::<f64>::identity(6, 6);
    let r = DMatrix::<f64>::identity(2, 2);
    c.bench_function("lqr: TWIP Riccati solve", |bch| {
        bch.iter(|| twip::lqr::lqr(black_box(&a), black_box(&b), &q, &r).expect("solved"))
    });
}

criterion_group!(benches, model, hardware, paper, identify, design);
criterion_main!(benches);
