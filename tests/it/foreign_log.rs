//! `twip identify` on logs it did not write: a voltage-driven, geared robot simulated apart
//! from the crate (the `Replay` of tests/it/actuators.rs, at a quarter of the model's step),
//! balanced in closed loop with an excitation, logged in a lab robot's format (blanks, a `%`
//! header, columns by number, wheel speeds in m/s relative to the body, a wrapped heading, a
//! biased tilt, the battery), fitted on two logs and validated on a third.

use std::fmt::Write as _;
use std::path::Path;

use crate::actuators::Replay;
use crate::common::{stderr, temp_dir, twip};

/// The true robot: Table 1 with l and i2 changed, on 30:1 DC gearmotors with Coulomb
/// friction (k_e = k_t = 0.05 V·s/rad, R = 0.5 Ω).
const TRUTH: [(&str, f64); 6] = [
    ("plant.l", 0.15),
    ("plant.i2", 1.9),
    ("actuator.back_emf", 0.05),
    ("actuator.resistance", 0.5),
    ("actuator.coulomb_friction", 0.3),
    ("sensor.bias[1]", 0.01),
];

/// The scenario the builder starts from: every free value off the truth.
const GUESS: &str = r#"name = "lab"
controllers = ["state_feedback"]
[simulation]
dt = 0.001
t_end = 10.0
x0 = [0.0, 0.0, 0.02, 0.0, 0.0, 0.0]
[plant]
l = 0.12
i2 = 2.3
[sampling]
period = 0.004
[actuator]
kind = "dc_motor"
supply = 12.0
back_emf = 0.04
resistance = 0.6
gear = 30.0
rotor_inertia = 2e-5
viscous_friction = 0.1
floor_friction = 0.05
coulomb_friction = 0.2
[sensor]
noise = [0.0, 0.001, 0.0005]
"#;

/// The true robot as the independent simulator runs it.
fn truth() -> Replay {
    let (ke, res, n) = (0.05, 0.5, 30.0);
    Replay {
        m_b: 45.0,
        m_w: 2.0,
        l: 0.15,
        r: 0.2032,
        d: 0.6,
        i1: 1.9,
        i2: 1.9,
        i3: 1.6,
        j: 0.02,
        j_v: 0.04,
        g: 9.81,
        n,
        jm: 2e-5,
        bm: 0.1,
        bw: 0.05,
        cf: 0.3,
        wc: 0.5,
        tau: Box::new(move |c: f64, w: f64| n * ke * (c - n * ke * w) / res),
    }
}

/// A xorshift generator: uniform in (−0.5, 0.5).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// About N(0, σ²): the sum of twelve uniforms.
    fn normal(&mut self, sigma: f64) -> f64 {
        sigma * (0..12).map(|_| self.next()).sum::<f64>()
    }
}

/// A 30 s log of the true robot under the law u = −K·x (the scenario's pole placement, in
/// volts, on the true state) plus a PRBS of ±1.5 V on the sum and ±0.6 V on the difference
/// held 0.1 s (and 0.3 V of steady turn, so that the heading wraps), every `every`-th tick
/// written in the lab's format. With `lag` = Some(τ), the tilt column is a firmware's
/// filtered tilt: the biased pitch through a first-order lag of time constant τ, integrated
/// exactly at the simulator's step (z ← z + (1 − e^(−h/τ))·(θ + b − z)).
fn write_log(path: &Path, k: &[Vec<f64>], seed: u64, every: usize, lag: Option<f64>) {
    let sim = truth();
    let mut rng = Noise(seed);
    let mut x = [0.0, 0.0, 0.02, 0.0, 3.0, 0.0];
    let mut tilt = x[2] + 0.01;
    let (sum, diff) = (1.5, 0.6);
    let mut exc = [0.0; 2];
    let mut text = String::from(
        "% lab robot log\n% 1 time [s], 2 mission state, 3-4 motor voltage L R [V], 5-6 wheel \
         velocity L R [m/s], 7 heading [rad], 8 tilt [rad], 9 battery [V]\n",
    );
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    for tick in 0..7500 {
        if tick % 25 == 0 {
            exc = [
                if rng.next() > 0.0 { sum } else { -sum },
                if rng.next() > 0.0 { diff } else { -diff },
            ];
        }
        let u: [f64; 2] = std::array::from_fn(|i| {
            // The heading is not held (j = 4 left out): the robot drifts round.
            let fb: f64 = -[0, 1, 2, 3, 5].iter().map(|&j| k[i][j] * x[j]).sum::<f64>();
            let side = if i == 0 { -1.0 } else { 1.0 };
            (fb + exc[0] + side * (exc[1] + 0.3)).clamp(-12.0, 12.0)
        });
        if tick % every == 0 {
            let spin = |s: f64| (x[1] + s * sim.d * x[5]) / sim.r - x[3];
            let _ = writeln!(
                text,
                "{:.4} 2 {:.5} {:.5} {:.6} {:.6} {:.6} {:.6} {:.3}",
                tick as f64 * 0.004,
                u[0],
                u[1],
                sim.r * spin(-1.0) + rng.normal(0.002),
                sim.r * spin(1.0) + rng.normal(0.002),
                wrap(x[4] + rng.normal(0.0005)),
                tilt + rng.normal(0.001),
                11.7 - 0.00001 * tick as f64
            );
        }
        for _ in 0..16 {
            x = sim.rk4(&x, u, 0.25e-3);
            tilt = match lag {
                Some(tau) => tilt + (1.0 - (-0.25e-3 / tau).exp()) * (x[2] + 0.01 - tilt),
                None => x[2] + 0.01,
            };
        }
        assert!(
            x[2].abs() < 0.5,
            "the law lost the true robot at tick {tick}: {x:?}"
        );
    }
    std::fs::write(path, text).expect("write the log");
}

const COLUMNS: &str =
    "t=1,cmd_l=3,cmd_r=4,wheel_speed_l=5:m/s,wheel_speed_r=6:m/s,heading=7,pitch=8";
const FREE: &str =
    "l,i2,actuator.back_emf,actuator.resistance,actuator.coulomb_friction,sensor.bias[1]";

/// Fits logs a and b written every `every` ticks, validates on c, and returns the report.
fn fit(every: usize) -> (serde_json::Value, crate::common::Scratch) {
    fit_with(every, None, FREE, GUESS)
}

/// [`fit`] of logs whose tilt lags by `lag`, freeing `free`, from the scenario `guess`.
fn fit_with(
    every: usize,
    lag: Option<f64>,
    free: &str,
    guess: &str,
) -> (serde_json::Value, crate::common::Scratch) {
    let name = match (lag, guess == GUESS) {
        (Some(_), _) => format!("every{every}_lagged"),
        (None, true) => format!("every{every}"),
        (None, false) => format!("every{every}_other"),
    };
    let dir = temp_dir("foreign_log", &name);
    std::fs::write(dir.join("guess.toml"), guess).expect("write");
    let o = twip(&["design", "guess.toml", "--json"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let design: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let k: Vec<Vec<f64>> = design["k"]
        .as_array()
        .expect("K")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|v| v.as_f64().expect("number"))
                .collect()
        })
        .collect();
    for (name, seed) in [("a.log", 11), ("b.log", 23), ("c.log", 37)] {
        write_log(&dir.join(name), &k, seed, every, lag);
        // docs/identify.md's worked example: `TWIP_LAB_LOGS=DIR cargo test --test it
        // foreign_log` keeps the logs (the every-3-ticks ones as `lab_3_a.log`, …).
        if let (Ok(keep), true) = (
            std::env::var("TWIP_LAB_LOGS"),
            guess == GUESS && lag.is_none(),
        ) {
            let kept = Path::new(&keep).join(format!("lab_{every}_{name}"));
            std::fs::copy(dir.join(name), kept).expect("keep the log");
            std::fs::write(Path::new(&keep).join("guess.toml"), GUESS).expect("keep the guess");
        }
    }
    let started = std::time::Instant::now();
    let o = twip(
        &[
            "identify",
            "a.log",
            "b.log",
            "--validate",
            "c.log",
            "--columns",
            COLUMNS,
            "--scenario",
            "guess.toml",
            "--free",
            free,
            "--out",
            "fitted.toml",
            "--json",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(started.elapsed().as_secs() < 60, "{:?}", started.elapsed());
    let report = serde_json::from_slice(&o.stdout).expect("json");
    // The written robot runs.
    let o = twip(&["run", "fitted.toml", "--out", "run"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    (report, dir)
}

/// The validation's NRMSE of `reading` at `horizon`.
fn nrmse(v: &serde_json::Value, reading: &str, horizon: &str) -> f64 {
    v[reading][horizon]["nrmse"].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn a_lab_robots_logs_at_every_tick_give_its_motor_and_body_within_a_percent() {
    let (report, _dir) = fit(1);
    let read = report["logs"][0]["read"].as_str().unwrap_or("");
    assert!(
        read.contains("whitespace-separated")
            && read.contains("% comments")
            && read.contains("no header")
            && read.contains("heading unwrapped"),
        "{read}"
    );
    for (key, truth) in TRUTH {
        let p = &report["parameters"][key];
        let (v, lo, hi) = (
            p["value"].as_f64().expect("value"),
            p["low"].as_f64().expect("low"),
            p["high"].as_f64().expect("high"),
        );
        let scale = if key.starts_with("sensor") {
            1.0
        } else {
            truth
        };
        assert!((v - truth).abs() <= 0.01 * scale, "{key}: {p}");
        assert!(
            lo <= truth && truth <= hi,
            "{key}: the truth outside the interval: {p}"
        );
    }
    for wheel in ["wheel_speed_l", "wheel_speed_r"] {
        let after = nrmse(&report["validation"], wheel, "0.3");
        let before = nrmse(&report["validation_prior"], wheel, "0.3");
        assert!(after <= 0.05, "{wheel}: {after}");
        assert!(
            before.is_nan() || after < before,
            "{wheel}: {after} vs {before} before"
        );
    }
    assert_eq!(
        report["validation_in_sample"],
        serde_json::Value::Bool(false)
    );
    assert_eq!(report["noise"]["wheel_speed_l"]["source"], "estimated");
}

#[test]
fn a_lab_robots_logs_every_three_ticks_give_it_within_ten_percent() {
    let (report, _dir) = fit(3);
    let read = report["logs"][0]["read"].as_str().unwrap_or("");
    assert!(read.contains("a row every 3 ticks"), "{read}");
    for (key, truth) in TRUTH {
        let v = report["parameters"][key]["value"].as_f64().expect("value");
        let within = match key {
            "actuator.coulomb_friction" => 0.2 * truth,
            "sensor.bias[1]" => 0.002,
            _ => 0.1 * truth,
        };
        assert!((v - truth).abs() <= within, "{key}: {v} vs {truth}");
    }
    for wheel in ["wheel_speed_l", "wheel_speed_r"] {
        let after = nrmse(&report["validation"], wheel, "0.3");
        let before = nrmse(&report["validation_prior"], wheel, "0.3");
        assert!(
            before.is_nan() || after < before,
            "{wheel}: {after} vs {before} before"
        );
    }
}

#[test]
fn a_firmwares_filtered_tilt_is_fitted_a_lag_and_the_body_stays_within_a_percent() {
    // The tilt column lags the pitch by 50 ms. The model's backward-Euler lag on its 1 ms step
    // has an effective time constant about dt/2 longer than its τ, so τ comes out within 2 %.
    let tau = 0.05;
    let free = format!("{FREE},sensor.pitch_lag");
    let (report, _dir) = fit_with(1, Some(tau), &free, GUESS);
    let lag = &report["parameters"]["sensor.pitch_lag"];
    eprintln!("LAGDBG {lag} {}", report["parameters"]);
    let v = lag["value"].as_f64().expect("value");
    assert!((v - tau).abs() <= 0.02 * tau, "{lag}");
    assert_eq!(lag["identifiable"], serde_json::Value::Bool(true), "{lag}");
    for (key, truth) in TRUTH {
        let v = report["parameters"][key]["value"].as_f64().expect("value");
        let scale = if key.starts_with("sensor") {
            1.0
        } else {
            truth
        };
        assert!((v - truth).abs() <= 0.01 * scale, "{key}: {v} vs {truth}");
    }
    let after = nrmse(&report["validation"], "pitch", "0.3");
    let before = nrmse(&report["validation_prior"], "pitch", "0.3");
    assert!(before.is_nan() || after < before, "{after} vs {before}");
}

#[test]
fn a_friction_the_model_lacks_moves_the_fit_by_a_stated_few_percent_not_more() {
    // The true robot's wheels feel a floor friction of 0.05 N·m·s/rad; the scenario says none,
    // and it is not freed: the fit absorbs it elsewhere. Measured here: every key within
    // 1.2 % of the truth (i2 −0.6 %, R +1.2 %); the test holds the body to 2 % and the motor
    // to 3 %.
    let guess = GUESS.replace("floor_friction = 0.05", "floor_friction = 0.0");
    assert_ne!(guess, GUESS);
    let (report, _dir) = fit_with(1, None, FREE, &guess);
    for (key, truth) in TRUTH {
        let v = report["parameters"][key]["value"].as_f64().expect("value");
        let within = match key {
            "plant.l" | "plant.i2" => 0.02 * truth,
            "sensor.bias[1]" => 0.002,
            _ => 0.03 * truth,
        };
        println!("{key}: {v} (truth {truth})");
        assert!((v - truth).abs() <= within, "{key}: {v} vs {truth}");
    }
    let after = nrmse(&report["validation"], "wheel_speed_l", "0.3");
    let before = nrmse(&report["validation_prior"], "wheel_speed_l", "0.3");
    assert!(before.is_nan() || after < before, "{after} vs {before}");
}

#[test]
fn bad_mappings_and_logs_exit_65_naming_the_log_line_and_column_and_write_nothing() {
    let dir = temp_dir("foreign_log", "bad");
    std::fs::write(dir.join("guess.toml"), GUESS).expect("write");
    let rows: String = (0..400)
        .map(|i| {
            format!(
                "{:.3} 2 {:.3} 0.1 0.01 0.02 0.5 0.01 11.7\n",
                i as f64 * 0.004,
                (i % 7) as f64 * 0.1
            )
        })
        .collect();
    std::fs::write(dir.join("lab.log"), format!("% a lab log\n{rows}")).expect("write");
    let short = format!("% a lab log\n{rows}0.5 2 0.0 0.1 0.01 0.02 0.5 0.01 11.7\n");
    std::fs::write(dir.join("back.log"), short).expect("write");
    let cases: [(&str, &str, &str); 8] = [
        (
            "lab.log",
            "t=1,cmd_l=3,cmd_r=4,pitch=12",
            "line 2: column 12 (pitch) is past the row's end",
        ),
        (
            "lab.log",
            "t=1,cmd_l=3,cmd_r=4,tilt=8",
            "`tilt` is not a quantity",
        ),
        (
            "lab.log",
            "t=1,cmd_l=3,cmd_r=4,pitch=8:grad",
            "`grad` is not a unit of pitch",
        ),
        ("lab.log", "t=1,cmd_l=3,cmd_r=4", "no reading"),
        (
            "lab.log",
            "t=1,cmd_l=3:duty,cmd_r=4:duty,pitch=8",
            "battery",
        ),
        ("lab.log", "t=1,cmd_l=3,pitch=8", "no `cmd_r`"),
        (
            "lab.log",
            "t=1,cmd_l=3,cmd_r=3,pitch=8",
            "column 3 is mapped twice",
        ),
        (
            "back.log",
            "t=1,cmd_l=3,cmd_r=4,pitch=8",
            "shorter than the fit needs",
        ),
    ];
    for (log, columns, needle) in cases {
        let o = twip(
            &[
                "identify",
                log,
                "--columns",
                columns,
                "--scenario",
                "guess.toml",
                "--free",
                "l",
                "--out",
                "out.toml",
                "--plot",
                "fit.svg",
            ],
            &dir,
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(65), "{columns}: {err}");
        assert!(err.contains(needle), "{columns}: `{needle}` not in {err}");
        assert_eq!(err.trim().lines().count(), 1, "{columns}: one line: {err}");
        assert!(!dir.join("out.toml").exists() && !dir.join("fit.svg").exists());
    }
}
