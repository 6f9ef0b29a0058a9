//! The actuator kinds (docs/actuators.md): the NXTway-GS design against Yamamoto's published
//! linear model, the presets balancing, and the bad tables refused naming their key.

use nalgebra::{Matrix2, Matrix4};

use crate::common::{shipped, stderr, temp_dir, twip};

/// Yamamoto's NXTway-GS linear model (NXTway-GS Model-Based Design, 2008, §3.2), from his
/// equations, not from twip's: E·q̈ + F·q̇ + G·q = H·v for q = (θ, ψ) (the wheels' mean angle
/// and the pitch), v = (v_l, v_r), and I·φ̈ + J·φ̇ = K·(v_r − v_l) for the yaw φ. Returns the
/// 4×4 A and 4×1 B (per volt on both wheels) on (θ, ψ, θ̇, ψ̇), and the yaw's (−J/I, K/I).
fn yamamoto() -> (Matrix4<f64>, [f64; 4], (f64, f64)) {
    let (g, m, r, jw, big_m, w, d, h) = (
        9.81,
        0.03,
        0.04,
        0.03 * 0.04 * 0.04 / 2.0,
        0.6,
        0.14,
        0.04,
        0.144,
    );
    let l = h / 2.0;
    let j_psi = big_m * l * l / 3.0;
    let j_phi = big_m * (w * w + d * d) / 12.0;
    let (jm, rm, kb, kt, n, fm, fw) = (1e-5, 6.69, 0.468, 0.317, 1.0, 0.0022, 0.0);
    let alpha = n * kt / rm;
    let beta = n * kt * kb / rm + fm;
    let e = Matrix2::new(
        (2.0 * m + big_m) * r * r + 2.0 * jw + 2.0 * n * n * jm,
        big_m * l * r - 2.0 * n * n * jm,
        big_m * l * r - 2.0 * n * n * jm,
        big_m * l * l + j_psi + 2.0 * n * n * jm,
    );
    let f = Matrix2::new(2.0 * (beta + fw), -2.0 * beta, -2.0 * beta, 2.0 * beta);
    let gm = Matrix2::new(0.0, 0.0, 0.0, -big_m * g * l);
    let e_inv = e.try_inverse().expect("invertible");
    let (ag, af) = (-(e_inv * gm), -(e_inv * f));
    let hv = e_inv * nalgebra::Vector2::new(alpha, -alpha);
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = ag[(i, j)];
            a[(2 + i, 2 + j)] = af[(i, j)];
        }
    }
    let i_yaw = 0.5 * m * w * w + j_phi + w * w / (2.0 * r * r) * (jw + n * n * jm);
    let j_yaw = w * w / (2.0 * r * r) * (beta + fw);
    let k_yaw = w / (2.0 * r) * alpha;
    (a, [0.0, 0.0, hv[0], hv[1]], (-j_yaw / i_yaw, k_yaw / i_yaw))
}

fn design_json(file: &str) -> serde_json::Value {
    let dir = temp_dir("actuators", "design");
    std::fs::write(dir.join("s.toml"), shipped(file)).expect("write");
    let o = twip(&["design", "s.toml", "--json"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("json")
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

fn close(a: f64, b: f64, rtol: f64, what: &str) {
    assert!(
        (a - b).abs() <= rtol * a.abs().max(b.abs()).max(1e-9),
        "{what}: twip {a} vs Yamamoto {b}"
    );
}

#[test]
fn the_nxtway_gs_design_is_yamamotos_linear_model_in_volts() {
    let j = design_json("nxtway_gs.toml");
    let (a, b) = (matrix(&j["a"]), matrix(&j["b"]));
    let (ay, by, (yaw_a, yaw_b)) = yamamoto();
    // Ours is (x, ẋ, θ, θ̇, ψ, ψ̇) with x = R·θ_Y: row and column i of Yamamoto's
    // (θ, ψ, θ̇, ψ̇) is ours [0, 2, 1, 3][i], scaled by R on the wheel's rows and columns.
    let r = 0.04;
    let ours = [0, 2, 1, 3];
    let scale = [r, 1.0, r, 1.0];
    let mut compared = 0;
    for i in 0..4 {
        for k in 0..4 {
            let want = ay[(i, k)] * scale[i] / scale[k];
            close(a[ours[i]][ours[k]], want, 1e-6, &format!("A[{i}][{k}]"));
            compared += 1;
        }
        for (wheel, v) in b[ours[i]].iter().enumerate() {
            close(*v, by[i] * scale[i], 1e-6, &format!("B[{i}][{wheel}]"));
        }
    }
    close(a[5][5], yaw_a, 1e-6, "yaw A");
    close(b[5][1], yaw_b, 1e-6, "yaw B (right wheel)");
    close(b[5][0], -yaw_b, 1e-6, "yaw B (left wheel)");
    assert_eq!(compared, 16);
    // The eigenvalues: 0 (position), 0 (yaw angle), −J/I (yaw rate) and eig(A_Y).
    let mut want: Vec<f64> = nalgebra::DMatrix::from_iterator(4, 4, ay.iter().copied())
        .complex_eigenvalues()
        .iter()
        .map(|c| c.re)
        .chain([0.0, yaw_a])
        .collect();
    let mut got: Vec<f64> = j["eigenvalues"]
        .as_array()
        .expect("eigenvalues")
        .iter()
        .map(|p| p[0].as_f64().expect("re"))
        .collect();
    want.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (g - w).abs() <= 1e-4 * w.abs().max(1e-3),
            "eig {got:?} vs {want:?}"
        );
    }
    // One unstable pole (the pendulum), the back-EMF's fast one near −241 1/s.
    assert!(
        want.iter().filter(|l| **l > 1.0).count() == 1 && want[0] < -200.0,
        "{want:?}"
    );
}

/// The trace's last row, by column name.
fn last_row(path: &std::path::Path) -> std::collections::HashMap<String, f64> {
    let text = std::fs::read_to_string(path).expect("trace");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let last = lines.last().expect("rows");
    header
        .iter()
        .zip(last.split(','))
        // `cmd_l[V]` is `cmd_l`.
        .map(|(h, v)| {
            (
                h.split('[').next().unwrap_or(h).to_string(),
                v.parse().expect("number"),
            )
        })
        .collect()
}

#[test]
fn each_actuator_preset_balances() {
    for (file, name, unit) in [
        ("nxtway_gs.toml", "nxtway_gs", 8.0),
        ("velocity.toml", "velocity", 30.0),
    ] {
        let dir = temp_dir("actuators", name);
        std::fs::write(dir.join("s.toml"), shipped(file)).expect("write");
        let o = twip(&["run", "s.toml", "--out", "out"], &dir);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        for law in ["ismc", "state_feedback"] {
            let header = std::fs::read_to_string(dir.join(format!("out/{name}/trace_{law}.csv")))
                .expect("trace");
            let column = if name == "velocity" {
                "cmd_l[rad/s]"
            } else {
                "cmd_l[V]"
            };
            assert!(
                header.lines().next().is_some_and(|h| h.contains(column)),
                "{file}: the header says {column}"
            );
            let row = last_row(&dir.join(format!("out/{name}/trace_{law}.csv")));
            assert!(
                row["x3"].abs() < 5e-3 && row["x4"].abs() < 0.05,
                "{file} {law}: {row:?}"
            );
            assert!(
                row["cmd_l"].abs() <= unit && row["cmd_r"].abs() <= unit,
                "{row:?}"
            );
        }
        let indices =
            std::fs::read_to_string(dir.join(format!("out/{name}/indices.csv"))).expect("indices");
        // Three outputs a law, two laws.
        assert_eq!(
            indices.matches(",completed,").count(),
            6,
            "{file}: {indices}"
        );
    }
}

#[test]
fn bad_actuator_tables_are_refused_naming_the_key_and_nothing_is_written() {
    let base = shipped("nxtway_gs.toml");
    let cases = [
        ("kind = \"dc_motor\"", "kind = \"stepper\"", "stepper"),
        ("resistance = 6.69 ", "# ", "actuator.resistance"),
        ("supply = 8.0 ", "supply = 0.0 ", "actuator.supply"),
        ("gear = 1.0 ", "gear = -1.0 ", "actuator.gear"),
        (
            "supply = 8.0 ",
            "speed_gain = 1.0\nsupply = 8.0 ",
            "actuator.speed_gain",
        ),
        ("coulomb_speed", "coulomb_speed", "coulomb_speed"),
    ];
    let mut refused = 0;
    for (from, to, key) in cases {
        let text = if from == "coulomb_speed" {
            format!("{base}coulomb_friction = 0.1\ncoulomb_speed = 0.0005\n")
        } else {
            crate::common::edited(&base, from, to)
        };
        let dir = temp_dir("actuators", "bad");
        std::fs::write(dir.join("s.toml"), &text).expect("write");
        let o = twip(&["run", "s.toml", "--out", "out"], &dir);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(65), "{key}: {err}");
        assert!(err.contains(key), "{key}: {err}");
        assert!(!dir.join("out").exists(), "{key}: something was written");
        refused += 1;
    }
    assert_eq!(refused, 6);
}

#[test]
fn a_speed_loop_too_stiff_for_dt_is_refused_with_the_dt_that_works() {
    let text = crate::common::edited(
        &crate::common::edited(
            &shipped("velocity.toml"),
            "speed_gain = 3.0 ",
            "speed_gain = 400.0 ",
        ),
        "rotor_inertia = 0.002 ",
        "rotor_inertia = 0.0 ",
    );
    let dir = temp_dir("actuators", "stiff");
    std::fs::write(dir.join("s.toml"), &text).expect("write");
    let o = twip(&["run", "s.toml", "--out", "out"], &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(65), "{err}");
    assert!(
        err.contains("actuator.speed_gain") && err.contains("simulation.dt <="),
        "{err}"
    );
    // The dt it suggests runs.
    let dt: f64 = err
        .split("simulation.dt <= ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .expect("a dt in the message");
    let period = 0.004;
    let steps = (period / dt).ceil();
    let fine = crate::common::edited(
        &text,
        "dt = 0.001\n",
        &format!("dt = {:?}\n", period / steps),
    );
    let fine = crate::common::edited(&fine, "t_end = 20.0", "t_end = 0.5");
    std::fs::write(dir.join("s.toml"), &fine).expect("write");
    let o = twip(&["run", "s.toml", "--out", "out"], &dir);
    assert!(
        o.status.success(),
        "dt = {}: {}",
        period / steps,
        stderr(&o)
    );
}

/// A 30:1 DC gearmotor on the paper's robot: the truth that runs the experiment.
const DC_TRUTH: &str = r#"name = "dc_truth"
controllers = ["ismc"]
[simulation]
dt = 0.001
t_end = 30.0
x0 = [0.0, 0.0, 0.02, 0.0, 0.0, 0.0]
observer_input = "commanded"
[sampling]
period = 0.004
delay = 0.004
[actuator]
kind = "dc_motor"
supply = 12.0
back_emf = 0.05
resistance = 0.5
gear = 30.0
rotor_inertia = 2e-5
viscous_friction = 0.1
floor_friction = 0.05
[sensor]
noise = [0.0, 0.001, 0.0005]
quantum = [3.117e-4, 0.0, 0.0]
seed = 3
[excitation]
sum = 1.0
difference = 0.5
hold = 0.1
seed = 5
"#;

#[test]
fn identify_fits_a_dc_motors_back_emf_and_friction_from_its_log() {
    let dir = temp_dir("actuators", "identify");
    std::fs::write(dir.join("truth.toml"), DC_TRUTH).expect("write");
    let guess = DC_TRUTH
        .replace("back_emf = 0.05", "back_emf = 0.04")
        .replace("viscous_friction = 0.1", "viscous_friction = 0.15");
    let guess = guess
        .split("[excitation]")
        .next()
        .expect("head")
        .to_string();
    std::fs::write(dir.join("guess.toml"), &guess).expect("write");
    let o = twip(&["run", "truth.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twip(
        &[
            "identify",
            "o/dc_truth/trace_ismc.csv",
            "--scenario",
            "guess.toml",
            "--free",
            "actuator.back_emf,actuator.viscous_friction",
            "--out",
            "fitted.toml",
            "--json",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    for (key, truth, within) in [
        ("actuator.back_emf", 0.05, 0.01),
        ("actuator.viscous_friction", 0.1, 0.1),
    ] {
        let p = &report["parameters"][key];
        let value = p["value"].as_f64().expect("value");
        assert!((value - truth).abs() <= within * truth, "{key}: {p}");
        assert_eq!(
            p["identifiable"],
            serde_json::Value::Bool(true),
            "{key}: {p}"
        );
    }
    // The written robot carries them in its [actuator] table, and runs.
    let text = std::fs::read_to_string(dir.join("fitted.toml")).expect("fitted");
    let table: toml::Table = text.parse().expect("toml");
    let fitted = table["actuator"]["back_emf"].as_float().expect("back_emf");
    assert!((fitted - 0.05).abs() < 5e-4, "{fitted}");
    assert_eq!(table["actuator"]["kind"].as_str(), Some("dc_motor"));
    let o = twip(&["run", "fitted.toml", "--out", "run"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn identify_refuses_an_actuator_key_without_a_guess() {
    let dir = temp_dir("actuators", "no-guess");
    std::fs::write(
        dir.join("truth.toml"),
        DC_TRUTH.replace("t_end = 30.0", "t_end = 12.0"),
    )
    .expect("write");
    let o = twip(&["run", "truth.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = twip(
        &[
            "identify",
            "o/dc_truth/trace_ismc.csv",
            "--scenario",
            "truth.toml",
            "--free",
            "actuator.coulomb_friction",
            "--out",
            "f.toml",
        ],
        &dir,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(65), "{err}");
    assert!(
        err.contains("actuator.coulomb_friction") && err.contains("guess"),
        "{err}"
    );
    assert!(!dir.join("f.toml").exists());
}

/// The driven TWIP of docs/actuators.md written again from that page, apart from the crate's
/// code: the mass matrix solved by nalgebra, ẋ for the command c held on each wheel.
pub(crate) struct Replay {
    pub(crate) m_b: f64,
    pub(crate) m_w: f64,
    pub(crate) l: f64,
    pub(crate) r: f64,
    pub(crate) d: f64,
    pub(crate) i1: f64,
    pub(crate) i2: f64,
    pub(crate) i3: f64,
    pub(crate) j: f64,
    pub(crate) j_v: f64,
    pub(crate) g: f64,
    /// n, J_m, b_m, b_w, c_f, ω_c.
    pub(crate) n: f64,
    pub(crate) jm: f64,
    pub(crate) bm: f64,
    pub(crate) bw: f64,
    pub(crate) cf: f64,
    pub(crate) wc: f64,
    /// The motor's torque from (c, ω).
    pub(crate) tau: Box<dyn Fn(f64, f64) -> f64>,
}

impl Replay {
    fn deriv(&self, x: &[f64; 6], c: [f64; 2]) -> [f64; 6] {
        let (th, v, w, psi_dot) = (x[2], x[1], x[3], x[5]);
        let (s, co) = th.sin_cos();
        let jr = self.jm * self.n * self.n;
        let spin = [
            (v - self.d * psi_dot) / self.r,
            (v + self.d * psi_dot) / self.r,
        ];
        let mut t = [0.0; 2];
        let mut f = [0.0; 2];
        for i in 0..2 {
            let om = spin[i] - w;
            t[i] = (self.tau)(c[i], om) - self.bm * om - self.cf * (om / self.wc).tanh();
            f[i] = -self.bw * spin[i];
        }
        let qx = (t[0] + t[1] + f[0] + f[1]) / self.r;
        let qth = -(t[0] + t[1]);
        let qpsi = self.d * (t[1] - t[0] + f[1] - f[0]) / self.r;
        let mass = self.m_b + 2.0 * self.m_w + 2.0 * self.j / (self.r * self.r);
        let m = Matrix2::new(
            mass + 2.0 * jr / (self.r * self.r),
            self.m_b * self.l * co - 2.0 * jr / self.r,
            self.m_b * self.l * co - 2.0 * jr / self.r,
            self.i2 + self.m_b * self.l * self.l + 2.0 * jr,
        );
        let p4 = self.i1 + self.m_b * self.l * self.l - self.i3;
        let rhs = nalgebra::Vector2::new(
            qx + self.m_b * self.l * s * (w * w + psi_dot * psi_dot),
            qth + self.m_b * self.g * self.l * s + p4 * s * co * psi_dot * psi_dot,
        );
        let acc = m.lu().solve(&rhs).expect("regular");
        let eta2 = self.i3
            + 2.0 * self.j_v
            + 2.0 * (self.m_w + self.j / (self.r * self.r)) * self.d * self.d
            + 2.0 * jr * self.d * self.d / (self.r * self.r)
            + p4 * s * s;
        let psi_dd =
            (qpsi - 2.0 * p4 * s * co * w * psi_dot - self.m_b * self.l * s * v * psi_dot) / eta2;
        [v, acc[0], w, acc[1], psi_dot, psi_dd]
    }

    pub(crate) fn rk4(&self, x: &[f64; 6], c: [f64; 2], h: f64) -> [f64; 6] {
        let add = |a: &[f64; 6], k: &[f64; 6], s: f64| std::array::from_fn(|i| a[i] + s * k[i]);
        let k1 = self.deriv(x, c);
        let k2 = self.deriv(&add(x, &k1, h / 2.0), c);
        let k3 = self.deriv(&add(x, &k2, h / 2.0), c);
        let k4 = self.deriv(&add(x, &k3, h), c);
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }
}

/// The paper's robot (Table 1) behind `kind`'s motors, geared 30:1 with a rotor and every
/// friction, its limit reached in the first second.
fn geared(kind_table: &str) -> String {
    format!(
        "name = \"geared\"\ncontrollers = [\"ismc\"]\n[simulation]\ndt = 0.001\nt_end = 3.0\n\
         x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]\nobserver_input = \"commanded\"\n[sampling]\n\
         period = 0.004\n[actuator]\n{kind_table}gear = 30.0\nrotor_inertia = 2e-5\n\
         viscous_friction = 0.1\nfloor_friction = 0.05\ncoulomb_friction = 0.3\n"
    )
}

/// A drive's torque at the wheel from the command and the shaft's speed, by hand.
pub(crate) type Torque = Box<dyn Fn(f64, f64) -> f64>;

#[test]
fn an_independent_simulator_replays_the_commands_of_dc_motor_and_speed_loop_traces() {
    let (ke, res, n, supply) = (0.05, 0.5, 30.0, 5.0);
    let (kv, limit) = (3.0, 12.0);
    let cases: [(&str, String, Torque, &str); 2] = [
        (
            "dc_motor",
            geared(&format!(
                "kind = \"dc_motor\"\nsupply = {supply:?}\nback_emf = {ke:?}\nresistance = {res:?}\n"
            )),
            Box::new(move |c: f64, w: f64| n * ke * (c - n * ke * w) / res),
            "cmd_l[V]",
        ),
        (
            "velocity",
            geared(&format!(
                "kind = \"velocity\"\nspeed_gain = {kv:?}\ntorque_limit = {limit:?}\nspeed_limit = 20.0\n"
            )),
            Box::new(move |c: f64, w: f64| (kv * (c - w)).clamp(-limit, limit)),
            "cmd_l[rad/s]",
        ),
    ];
    let p = twip::params::Params::default();
    for (name, text, tau, column) in cases {
        let dir = temp_dir("actuators", name);
        std::fs::write(dir.join("s.toml"), &text).expect("write");
        let o = twip(&["run", "s.toml", "--out", "o"], &dir);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let trace = std::fs::read_to_string(dir.join("o/geared/trace_ismc.csv")).expect("trace");
        let mut lines = trace.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let at = |h: &str| {
            header
                .iter()
                .position(|c| *c == h)
                .unwrap_or_else(|| panic!("{h} in {header:?}"))
        };
        let (cl, cr) = (at(column), at(&column.replace("cmd_l", "cmd_r")));
        let xs: Vec<usize> = ["x1", "x2", "x3", "x4", "x5", "x6"]
            .iter()
            .map(|h| at(h))
            .collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
            .collect();
        let sim = Replay {
            m_b: p.m_b,
            m_w: p.m_w,
            l: p.l,
            r: p.r,
            d: p.d,
            i1: p.i1,
            i2: p.i2,
            i3: p.i3,
            j: p.j,
            j_v: p.j_v,
            g: p.g,
            n,
            jm: 2e-5,
            bm: 0.1,
            bw: 0.05,
            cf: 0.3,
            wc: 0.5,
            tau,
        };
        // The limit is reached: the commands touch the supply or the torque the speed loop gives.
        let peak = rows.iter().map(|r| r[cl].abs()).fold(0.0, f64::max);
        if name == "dc_motor" {
            assert_eq!(peak, supply, "the supply is reached");
        } else {
            let u_peak = rows.iter().map(|r| r[at("u_l")].abs()).fold(0.0, f64::max);
            assert_eq!(u_peak, limit, "the speed loop's torque limit is reached");
        }
        let mut windows = 0;
        for start in (0..rows.len() - 500).step_by(500) {
            let mut x: [f64; 6] = std::array::from_fn(|i| rows[start][xs[i]]);
            for row in &rows[start..start + 500] {
                x = sim.rk4(&x, [row[cl], row[cr]], 1e-3);
            }
            let want = &rows[start + 500];
            for (i, &c) in xs.iter().enumerate() {
                let scale = want[c].abs().max(1e-3);
                assert!(
                    (x[i] - want[c]).abs() <= 1e-8 * scale,
                    "{name}: window at row {start}, x{} = {} vs the trace's {}",
                    i + 1,
                    x[i],
                    want[c]
                );
            }
            windows += 1;
        }
        assert_eq!(windows, 6, "{name}");
    }
}

#[test]
fn margins_break_the_loop_at_the_motors_command() {
    // The plant the margins see is the driven one: on the paper's torque model the NXTway-GS
    // law in volts would be unstable (no margins at all).
    for file in ["nxtway_gs.toml", "velocity.toml"] {
        let dir = temp_dir("actuators", "margins");
        std::fs::write(dir.join("s.toml"), shipped(file)).expect("write");
        let o = twip(&["margins", "s.toml"], &dir);
        let out = crate::common::stdout(&o);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        assert!(!out.contains("unstable"), "{file}: {out}");
        let disk_rows = out
            .lines()
            .filter(|l| l.starts_with("state_feedback"))
            .count();
        assert_eq!(disk_rows, 2, "{file}: {out}");
    }
}

#[test]
fn a_monte_carlo_sample_of_a_perturbed_motor_runs_the_nominal_law_on_that_motor() {
    use twip::ismc::ControllerKind;
    use twip::scenario::Scenario;
    use twip::sim::{SampledLoop, simulate_sampled};
    use twip::sweep::{MonteCarlo, Spread, SweepSpec, run_sweep};
    let s = Scenario::from_toml(&shipped("nxtway_gs.toml"), std::path::Path::new("n.toml"))
        .expect("preset");
    let spec = SweepSpec::default()
        .with_monte_carlo(MonteCarlo {
            samples: 4,
            spread: Spread::Uniform(0.3),
            seed: 4,
            parameters: twip::params::ParamMask::NONE,
        })
        .with_perturb_keys(vec!["actuator.back_emf".into()])
        .with_controllers(vec![ControllerKind::Ismc]);
    let rows = run_sweep(&s, &spec, &|_, _| {}).expect("sweep");
    assert_eq!(rows.len(), 4);
    let hw = s.hardware.expect("hardware");
    let mut moved = 0;
    for row in &rows {
        let f = row.key_factors[0];
        moved += usize::from((f - 1.0).abs() > 0.01);
        // The robot's motor has k_e × f; its law is the one designed for k_e.
        let motor = hw.actuator.with("back_emf", 0.468 * f);
        let robot = twip::sim::Hardware {
            actuator: motor,
            ..hw
        };
        let plant =
            twip::variation::PlantSchedule::fixed(s.design.spec.params, s.design.spec.b4_sign)
                .expect("plant");
        let sl = SampledLoop::from_design(
            &s.design,
            ControllerKind::Ismc,
            plant,
            s.disturbance.clone(),
            s.observer_input,
            &robot,
            s.sim.dt,
        )
        .expect("loop");
        let stream = row.sample.map_or(0, |(i, _)| i as u64);
        let want = simulate_sampled(&sl, &s.sim.without_estimation_indices(), &mut (), stream)
            .expect("runs");
        assert_eq!(
            crate::common::bits(&row.summary),
            crate::common::bits(&want),
            "factor {f}"
        );
    }
    assert!(moved >= 3, "the samples move k_e");
}
