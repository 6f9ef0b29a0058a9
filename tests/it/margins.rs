//! `twip margins` against independent evaluations: python-control 0.10's `margin` on the
//! continuous state-feedback loop (as data), and, for the continuous and the sampled loops
//! with the observer fed either torque, the same loop composed here from transfer matrices
//! in complex arithmetic and searched on a dense grid, without the library's loop assembly
//! or margin search.

use nalgebra::{Complex, DMatrix, DVector, SMatrix};

use twip::control::sampled::discretize;
use twip::ismc::ControllerKind;
use twip::lti::margins::{Domain, Margins};
use twip::scenario::Scenario;
use twip::study::margins::{ControllerMargins, Wheel, broken_loop, margins};

use crate::common::{edited, shipped, stderr, stdout, temp_dir, twip};

type C64 = Complex<f64>;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, std::path::Path::new("test.toml")).expect("valid scenario")
}

fn to_complex(m: &DMatrix<f64>) -> DMatrix<C64> {
    m.map(|v| C64::new(v, 0.0))
}

fn dm<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

/// L at one frequency, composed from transfer matrices: the plant P = (pI − Φ)⁻¹Γ, the
/// observer Q = (pI − Aq)⁻¹, the delay p^(−d); unknowns x, q, the command c, for the
/// injected torque v = 1 at wheel j. Continuous: p = jω with (Φ, Γ) = (A, B) and the
/// observer's (Aq, Bq, Lq); sampled: p = e^{jωT} with the ZOH plant and the firmware's Φ, Γ.
struct Composed {
    phi: DMatrix<f64>,
    gam: DMatrix<f64>,
    c_out: DMatrix<f64>,
    aq: DMatrix<f64>,
    bq_obs: DMatrix<f64>,
    lq: DMatrix<f64>,
    fy: DMatrix<f64>,
    f1: DMatrix<f64>,
    k: DMatrix<f64>,
    applied: bool,
    delay: i32,
    period: Option<f64>,
}

impl Composed {
    fn l(&self, w: f64, j: usize) -> C64 {
        let o = 1 - j;
        let p = match self.period {
            None => C64::new(0.0, w),
            Some(t) => C64::from_polar(1.0, w * t),
        };
        let zd = p.powi(-self.delay); // the delay, z^(−d) (1 when continuous)
        // Unknowns [x (6); q (3)]; c = −K·(Fy·C·x + F1·q) is linear in them: c = M·[x; q].
        let mut m = DMatrix::<f64>::zeros(2, 9);
        m.view_mut((0, 0), (2, 6))
            .copy_from(&(-&self.k * &self.fy * &self.c_out));
        m.view_mut((0, 6), (2, 3)).copy_from(&(-&self.k * &self.f1));
        let m = to_complex(&m);
        // p·x = Φ·x + Γ_j·v + Γ_o·z^(−d)·c_o
        // p·q = Aq·q + Bq·u_obs + Lq·C·x, u_obs = c (+ e_j·(v − z^(−d)·c_j) when applied)
        let mut sys = DMatrix::<C64>::zeros(9, 9);
        let mut rhs = DVector::<C64>::zeros(9);
        let phi = to_complex(&self.phi);
        let gam = to_complex(&self.gam);
        for r in 0..6 {
            for col in 0..6 {
                sys[(r, col)] = if r == col { p } else { C64::new(0.0, 0.0) } - phi[(r, col)];
            }
            for col in 0..9 {
                sys[(r, col)] -= gam[(r, o)] * zd * m[(o, col)];
            }
            rhs[r] = gam[(r, j)];
        }
        let aq = to_complex(&self.aq);
        let bq = to_complex(&self.bq_obs);
        let lqc = to_complex(&(&self.lq * &self.c_out));
        for r in 0..3 {
            for col in 0..3 {
                sys[(6 + r, 6 + col)] =
                    if r == col { p } else { C64::new(0.0, 0.0) } - aq[(r, col)];
            }
            for col in 0..6 {
                sys[(6 + r, col)] -= lqc[(r, col)];
            }
            for col in 0..9 {
                let mut obs = bq[(r, 0)] * m[(0, col)] + bq[(r, 1)] * m[(1, col)];
                if self.applied {
                    obs -= bq[(r, j)] * zd * m[(j, col)];
                }
                sys[(6 + r, col)] -= obs;
            }
            if self.applied {
                rhs[6 + r] = bq[(r, j)];
            }
        }
        let xq = sys.lu().solve(&rhs).expect("regular");
        let c_j: C64 = (0..9).map(|col| m[(j, col)] * xq[col]).sum();
        // The command arriving at wheel j, with the minus sign of negative feedback.
        -(c_j * zd)
    }

    /// Margins by a dense grid: the phase margin at |L| = 1 (linear interpolation between
    /// neighbours), the gain margins −1/Re L at the sign changes of Im L nearest to 1.
    fn grid_margins(&self, j: usize, w_hi: f64) -> (f64, Option<f64>, f64, f64, f64) {
        let n = 200_000;
        let (lo, hi) = (1e-3f64, w_hi);
        let ws: Vec<f64> = (0..=n)
            .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
            .collect();
        let ls: Vec<C64> = ws.iter().map(|&w| self.l(w, j)).collect();
        let (mut pm, mut wc) = (f64::INFINITY, f64::NAN);
        let (mut low, mut high) = (0.0f64, None::<f64>);
        for i in 0..n {
            let (a, b) = (ls[i].norm() - 1.0, ls[i + 1].norm() - 1.0);
            if a.signum() != b.signum() {
                let f = a / (a - b);
                let w = ws[i] + f * (ws[i + 1] - ws[i]);
                let l = ls[i] + (ls[i + 1] - ls[i]) * f;
                let m = (180.0 + l.arg().to_degrees() + 540.0).rem_euclid(360.0) - 180.0;
                if m.abs() < pm.abs() {
                    (pm, wc) = (m, w);
                }
            }
            if ls[i].im.signum() != ls[i + 1].im.signum() {
                let f = ls[i].im / (ls[i].im - ls[i + 1].im);
                let g = -1.0 / (ls[i].re + f * (ls[i + 1].re - ls[i].re));
                if g > 1.0 {
                    high = Some(high.map_or(g, |h: f64| h.min(g)));
                } else if g > 0.0 {
                    low = low.max(g);
                }
            }
        }
        // The balanced disk margin, 2 / max |S − T| = 2 / max |1 − L| / |1 + L|.
        let peak = ls
            .iter()
            .map(|l| (C64::new(1.0, 0.0) - l).norm() / (l + 1.0).norm())
            .fold(0.0, f64::max);
        if self.period.is_some() {
            // L is real at the Nyquist frequency.
            let g = -1.0 / self.l(w_hi, j).re;
            if g > 1.0 {
                high = Some(high.map_or(g, |h: f64| h.min(g)));
            } else if g > 0.0 {
                low = low.max(g);
            }
        }
        (low, high, pm, wc, 2.0 / peak)
    }
}

fn composed(s: &Scenario, kind: ControllerKind) -> Composed {
    let d = &s.design;
    let lin = twip::linearize::LinearTwip::at_upright(s.plant.final_plant());
    let law = d.controller(kind).unwrap();
    let o = &d.observer;
    let applied = s.observer_input == twip::sim::ObserverInput::Applied;
    let k = dm(law.k_gain());
    match s.hardware {
        None => Composed {
            phi: dm(&lin.a),
            gam: dm(&lin.b),
            c_out: dm(&lin.c),
            aq: dm(&o.aq),
            bq_obs: dm(&o.bq),
            lq: dm(&o.lq),
            fy: dm(&o.fy),
            f1: dm(&o.f1),
            k,
            applied,
            delay: 0,
            period: None,
        },
        Some(hw) => {
            let t = hw.sampling.period;
            let (phi_c, gam_c) = discretize(&law, o, t, hw.sampling.discretization).unwrap();
            // The plant's ZOH by the series of exp([[A, B], [0, 0]]·T), summed here.
            let mut m = DMatrix::<f64>::zeros(8, 8);
            m.view_mut((0, 0), (6, 6)).copy_from(&(dm(&lin.a) * t));
            m.view_mut((0, 6), (6, 2)).copy_from(&(dm(&lin.b) * t));
            let (mut e, mut term) = (
                DMatrix::<f64>::identity(8, 8),
                DMatrix::<f64>::identity(8, 8),
            );
            for i in 1..40 {
                term = &term * &m / i as f64;
                e += &term;
            }
            let gc = dm(&gam_c);
            Composed {
                phi: e.view((0, 0), (6, 6)).into_owned(),
                gam: e.view((0, 6), (6, 2)).into_owned(),
                c_out: dm(&lin.c),
                aq: dm(&phi_c).view((0, 0), (3, 3)).into_owned(),
                bq_obs: gc.view((0, 3), (3, 2)).into_owned(),
                lq: gc.view((0, 0), (3, 3)).into_owned(),
                fy: dm(&o.fy),
                f1: dm(&o.f1),
                k,
                applied,
                delay: (hw.sampling.delay / t).round() as i32,
                period: Some(t),
            }
        }
    }
}

fn within(ours: f64, theirs: f64, rel: f64) -> bool {
    (ours - theirs).abs() <= rel * theirs.abs()
}

fn of(s: &Scenario, kind: ControllerKind, wheel: Wheel) -> Margins {
    broken_loop(s, kind, wheel).unwrap().margins().unwrap()
}

/// regulation.toml with the observer fed `input`.
fn regulation(input: &str) -> Scenario {
    scenario(&shipped("regulation.toml")).clone_with_input(input)
}

trait WithInput {
    fn clone_with_input(self, input: &str) -> Scenario;
}

impl WithInput for Scenario {
    /// The scenario with its observer fed `input` ("applied" or "commanded").
    fn clone_with_input(mut self, input: &str) -> Scenario {
        self.observer_input = match input {
            "applied" => twip::sim::ObserverInput::Applied,
            _ => twip::sim::ObserverInput::Commanded,
        };
        self
    }
}

#[test]
fn continuous_state_feedback_matches_python_control() {
    // python-control 0.10.2, `control.margin(L)` on the loop broken at the left wheel with
    // the right closed, built in Python from `twip.design("configs/regulation.toml")`:
    // full-state feedback (observer fed the applied torque) and the 9-state loop with the
    // observer fed the commanded torque. (gm, pm [deg], wcp [rad/s]); gm is below 1: the
    // plant is unstable, the loop holds down to that factor.
    let python_control = [
        (
            "applied",
            0.262_269_261_422_459_54,
            68.789_177_304_363_48,
            9.580_215_502_641_078,
        ),
        (
            "commanded",
            0.387_648_248_543_144_34,
            46.508_869_869_001_416,
            7.220_471_535_513_858,
        ),
    ];
    for (input, gm, pm, wcp) in python_control {
        let s = regulation(input);
        for wheel in Wheel::BOTH {
            let m = of(&s, ControllerKind::StateFeedback, wheel);
            println!(
                "{input} {}: gain low {:.9} (python-control {gm:.9}), PM {:.6}° ({pm:.6}°), \
                 crossover {:.6} ({wcp:.6}) rad/s",
                wheel.name(),
                m.gain_low,
                m.phase_deg.unwrap(),
                m.crossover.unwrap()
            );
            assert!(
                within(m.gain_low, gm, 1e-6),
                "{input}: {} vs {gm}",
                m.gain_low
            );
            assert!(within(m.phase_deg.unwrap(), pm, 1e-6));
            assert!(within(m.crossover.unwrap(), wcp, 1e-6));
            assert_eq!(m.gain_high, None, "no upper limit on the continuous loop");
        }
    }
}

#[test]
fn every_loop_matches_its_composition_on_a_dense_grid() {
    let hardware = shipped("hardware.toml");
    let no_delay = edited(&hardware, "delay = 0.004", "delay = 0.0");
    let cases: Vec<(&str, Scenario)> = vec![
        ("continuous, applied", regulation("applied")),
        ("continuous, commanded", regulation("commanded")),
        ("4 ms, 1 period, commanded", scenario(&hardware)),
        (
            "4 ms, 1 period, applied",
            scenario(&hardware).clone_with_input("applied"),
        ),
        ("4 ms, no delay, commanded", scenario(&no_delay)),
        (
            "4 ms, no delay, applied",
            scenario(&no_delay).clone_with_input("applied"),
        ),
        (
            "20 ms, 1 period, commanded",
            scenario(&edited(
                &edited(&hardware, "period = 0.004", "period = 0.02"),
                "delay = 0.004",
                "delay = 0.02",
            )),
        ),
        // Delays of several periods (a bus, a driver's loop): z^-2 on the command.
        (
            "10 ms, 2 periods (20 ms), commanded",
            scenario(&edited(
                &edited(&hardware, "period = 0.004", "period = 0.01"),
                "delay = 0.004",
                "delay = 0.02",
            )),
        ),
        (
            "20 ms, 2 periods (40 ms), commanded",
            scenario(&edited(
                &edited(&hardware, "period = 0.004", "period = 0.02"),
                "delay = 0.004",
                "delay = 0.04",
            )),
        ),
    ];
    for (name, s) in &cases {
        for kind in [ControllerKind::StateFeedback, ControllerKind::Lqr] {
            if kind == ControllerKind::Lqr && s.design.lqr.is_none() {
                continue;
            }
            let c = composed(s, kind);
            let w_hi = c.period.map_or(1e4, |t| std::f64::consts::PI / t);
            let (low, high, pm, wc, disk) = c.grid_margins(0, w_hi);
            let m = of(s, kind, Wheel::Left);
            println!(
                "{name}, {}: ours gain {:.5}..{:?} PM {:.4}° at {:.4}; grid {low:.5}..{high:?} \
                 PM {pm:.4}° at {wc:.4}; disk {:.4} / grid {disk:.4}",
                kind.name(),
                m.gain_low,
                m.gain_high,
                m.phase_deg.unwrap(),
                m.crossover.unwrap(),
                m.disk
            );
            assert!(
                within(m.disk, disk, 0.01),
                "{name}: disk {} vs {disk}",
                m.disk
            );
            assert!(
                within(m.gain_low, low, 0.01),
                "{name}: low {} vs {low}",
                m.gain_low
            );
            match (m.gain_high, high) {
                (Some(a), Some(b)) => assert!(within(a, b, 0.01), "{name}: high {a} vs {b}"),
                (None, None) => {}
                other => panic!("{name}: upper gain margins {other:?}"),
            }
            assert!(within(m.phase_deg.unwrap(), pm, 0.01), "{name}: PM");
            assert!(within(m.crossover.unwrap(), wc, 0.01), "{name}: crossover");
            // The right wheel's loop mirrors the left's.
            let r = of(s, kind, Wheel::Right);
            assert!(within(r.phase_deg.unwrap(), m.phase_deg.unwrap(), 1e-6));
        }
    }
}

#[test]
fn the_applied_torque_gives_full_state_feedback_margins_and_commanded_less() {
    // Fed the applied torque, the observer's error is not reached from the input: the loop's
    // margins are full-state feedback's (its L composed with u = −K·x here).
    let s = regulation("applied");
    let d = &s.design;
    let lin = twip::linearize::LinearTwip::at_upright(s.plant.final_plant());
    let k = d.ismc.k_gain();
    let fsf = |w: f64| -> C64 {
        let a = dm(&lin.a) - dm(&lin.b).column(1) * dm(k).row(1);
        let m = DMatrix::<C64>::identity(6, 6) * C64::new(0.0, w) - to_complex(&a);
        let x = m
            .lu()
            .solve(&to_complex(&DMatrix::from_column_slice(
                6,
                1,
                dm(&lin.b).column(0).as_slice(),
            )))
            .unwrap();
        (0..6).map(|i| x[i] * k[(0, i)]).sum()
    };
    let l = broken_loop(&s, ControllerKind::StateFeedback, Wheel::Left).unwrap();
    for w in [0.1, 1.0, 9.58, 30.0, 300.0] {
        let (ours, theirs) = (l.response(w).unwrap(), fsf(w));
        assert!(
            (ours - theirs).norm() <= 1e-9 * theirs.norm(),
            "{w}: {ours} vs {theirs}"
        );
    }
    let (a, c) = (
        of(&s, ControllerKind::StateFeedback, Wheel::Left),
        of(
            &regulation("commanded"),
            ControllerKind::StateFeedback,
            Wheel::Left,
        ),
    );
    println!("applied {a:?}\ncommanded {c:?}");
    assert!(c.phase_deg.unwrap() < a.phase_deg.unwrap() && c.disk < a.disk);
    assert!(c.delay.unwrap() < a.delay.unwrap() && c.gain_low > a.gain_low);
}

#[test]
fn the_cli_prints_json_and_a_bode_figure_and_refuses_a_fractional_delay() {
    let dir = temp_dir("margins", "cli");
    let svg = dir.join("bode.svg");
    let o = twip(
        &[
            "margins",
            "configs/hardware.toml",
            "--json",
            "--plot",
            svg.to_str().unwrap(),
        ],
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let sf = &v["controllers"]["state_feedback"]["left"];
    for key in [
        "gain_margin_low",
        "gain_margin_high",
        "phase_margin_deg",
        "crossover_rad_s",
        "delay_margin_s",
        "disk_margin",
    ] {
        assert!(sf[key].is_number(), "{key}: {sf}");
    }
    let s = scenario(&shipped("hardware.toml"));
    let m = of(&s, ControllerKind::StateFeedback, Wheel::Left);
    assert_eq!(sf["phase_margin_deg"].as_f64(), m.phase_deg);
    assert!(v["controllers"]["ismc"]["linearised"].as_bool().unwrap());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("PM ") && text.contains("GM "));
    // A delay of half a period is refused, naming the key.
    let half = dir.join("half.toml");
    std::fs::write(
        &half,
        edited(&shipped("hardware.toml"), "delay = 0.004", "delay = 0.002"),
    )
    .unwrap();
    let o = twip(&["margins", half.to_str().unwrap()], &dir);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("sampling.delay") && err.contains("whole number of periods"),
        "{err}"
    );
    // Sign switching and the super-twisting law have no margins, and say why.
    let r = margins(&scenario(&edited(
        &shipped("hardware.toml"),
        "controllers = [\"ismc\", \"state_feedback\", \"lqr\"]",
        "controllers = [\"super_twisting\", \"state_feedback\"]",
    )))
    .unwrap();
    assert!(
        matches!(&r.controllers[0].1, ControllerMargins::NotApplicable(w) if w.contains("super-twisting"))
    );
    assert!(matches!(r.domain, Domain::Sampled { period } if period == 0.004));
    // The ISMC with sign switching: not applicable, saying why; the state feedback beside it
    // still has its margins.
    let mut text = edited(
        &shipped("hardware.toml"),
        "controllers = [\"ismc\", \"state_feedback\", \"lqr\"]",
        "controllers = [\"ismc\", \"state_feedback\"]",
    );
    text.push_str("\n[design]\nswitching = \"sign\"\n");
    let r = margins(&scenario(&text)).unwrap();
    assert!(
        matches!(&r.controllers[0].1, ControllerMargins::NotApplicable(w) if w.contains("sign switching")),
        "{:?}",
        r.controllers[0]
    );
    assert!(!matches!(
        &r.controllers[1].1,
        ControllerMargins::NotApplicable(_)
    ));
}
