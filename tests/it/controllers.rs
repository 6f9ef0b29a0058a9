//! Bring your own controller, and the sliding-mode family beside the ISMC: the `Controller`
//! trait reproduces a built-in law exactly, the conventional SMC has its reaching phase and
//! the ISMC none, super-twisting is continuous and chatters less, anti-windup survives the
//! limit at which the paper's ISMC falls and is the ISMC when the limit is never reached.

use std::path::Path;
use std::sync::Arc;

use nalgebra::Matrix2x6;
use twip::control::{Controller, Reading};
use twip::ismc::ControllerKind;
use twip::model::Input;
use twip::scenario::Scenario;
use twip::sim::Sample;
use twip::sweep::{CustomLaw, SweepSpec, run_sweep};

use crate::common::edited;

fn regulation(t_end: f64, tables: &str) -> Scenario {
    let text = edited(
        twip::paper::EMBEDDED_DECOUPLED[0].1,
        "t_end = 50.0",
        &format!("t_end = {t_end:?}"),
    );
    Scenario::from_toml(&format!("{text}\n{tables}\n"), Path::new("c.toml")).expect("valid")
}

/// u = −K·x̂ from the reading: the paper's "LQR", written by a user.
struct UserStateFeedback {
    k: Matrix2x6<f64>,
}

impl Controller for UserStateFeedback {
    fn update(&mut self, r: &Reading) -> Input {
        -(self.k * r.xhat)
    }
}

fn trace_of(s: &Scenario, kind: ControllerKind) -> Vec<Sample> {
    let mut v = Vec::new();
    s.run(kind, &mut v).expect("runs");
    v
}

#[test]
fn a_users_state_feedback_reproduces_the_built_in_one_exactly() {
    for tables in [
        "[sampling]\nperiod = 0.004\ndelay = 0.002\n[actuator]\ntorque_limit = 9.0",
        "[sampling]\nperiod = 0.001",
        "[sensor]\nnoise = [0.0, 0.001, 0.0]\nquantum = [3e-4, 0.0, 0.0]",
    ] {
        let s = regulation(5.0, tables);
        let builtin = trace_of(&s, ControllerKind::StateFeedback);
        let mut user = UserStateFeedback {
            k: s.design.feedback.k,
        };
        let mut mine = Vec::new();
        s.run_controller(&mut user, &mut mine, 0).expect("runs");
        let same = builtin
            .iter()
            .zip(&mine)
            .all(|(a, b)| a.x == b.x && a.u == b.u);
        println!("{tables:?}: {} samples, identical: {same}", mine.len());
        assert_eq!(builtin.len(), mine.len());
        assert!(same, "{tables}");
    }
}

#[test]
fn the_conventional_smc_has_a_reaching_phase_and_the_ismc_none() {
    let s = regulation(10.0, "");
    let smc = trace_of(&s, ControllerKind::Smc);
    let ismc = trace_of(&s, ControllerKind::Ismc);
    let smc_run = s.run(ControllerKind::Smc, &mut ()).expect("runs");
    let ismc_run = s.run(ControllerKind::Ismc, &mut ()).expect("runs");
    println!(
        "s(0): SMC {:?}, ISMC {:?}; reaching time SMC {:?}, ISMC {:?}",
        smc[0].s.as_slice(),
        ismc[0].s.as_slice(),
        smc_run.reaching_time,
        ismc_run.reaching_time
    );
    assert!(smc[0].s.amax() > 1e-3, "σ(0) = S·x̂(0) ≠ 0");
    assert!(ismc[0].s.amax() < 1e-15, "s(0) = 0");
    assert!(smc_run.reaching_time.is_some_and(|t| t > 0.0));
    assert_eq!(ismc_run.reaching_time, Some(0.0));
    assert!(smc_run.outcome.completed() && ismc_run.outcome.completed());
}

/// The largest step of u between consecutive samples, and the total variation per second.
fn jumps(t: &[Sample]) -> (f64, f64) {
    let max = t
        .windows(2)
        .map(|w| (w[1].u - w[0].u).amax())
        .fold(0.0f64, f64::max);
    let tv: f64 = t
        .windows(2)
        .map(|w| (w[1].u - w[0].u).abs().sum())
        .sum::<f64>()
        / t.last().map_or(1.0, |s| s.t);
    (max, tv)
}

#[test]
fn super_twisting_is_continuous_and_chatters_less_than_the_sign_switching_ismc() {
    // Both in the sampled loop at every step (the super-twisting law is discrete-time), with
    // the ISMC's discontinuous sign(s): after the first second (the common initial transient)
    // the ISMC's torque jumps by its full switching gain, the super-twisting's does not.
    let sign = regulation(10.0, "[sampling]\nperiod = 0.001");
    let text = edited(
        twip::paper::EMBEDDED_DECOUPLED[0].1,
        "switching = \"boundary_layer\"",
        "switching = \"sign\"",
    );
    let text = edited(&text, "t_end = 50.0", "t_end = 10.0");
    let sign_ismc = Scenario::from_toml(
        &format!("{text}\n[sampling]\nperiod = 0.001\n"),
        Path::new("s.toml"),
    )
    .expect("valid");
    let st = trace_of(&sign, ControllerKind::SuperTwisting);
    let ismc = trace_of(&sign_ismc, ControllerKind::IsmcAntiwindup);
    let settled = |t: &[Sample]| t[1000..].to_vec();
    let (st_jump, st_tv) = jumps(&settled(&st));
    let (is_jump, is_tv) = jumps(&settled(&ismc));
    let st_run = sign
        .run(ControllerKind::SuperTwisting, &mut ())
        .expect("runs");
    let is_run = sign_ismc
        .run(ControllerKind::IsmcAntiwindup, &mut ())
        .expect("runs");
    println!(
        "after 1 s: super-twisting max |Δu| {st_jump:.4} N·m, TV {st_tv:.2} N·m/s; sign ISMC {is_jump:.4}, {is_tv:.1}; \
         chattering index {:.2} vs {:.1}",
        st_run.control.chattering, is_run.control.chattering
    );
    assert!(st_run.outcome.completed());
    assert!(
        st_jump < 0.1 * is_jump,
        "continuous: no jump of the switching gain's size"
    );
    assert!(st_run.control.chattering < is_run.control.chattering / 10.0);
    assert!(st_run.control.hf_share < is_run.control.hf_share);
}

#[test]
fn anti_windup_survives_the_limit_that_fells_the_ismc_and_is_the_ismc_below_it() {
    let tight = regulation(
        20.0,
        "[sampling]\nperiod = 0.005\n[actuator]\ntorque_limit = 5.0",
    );
    let plain = tight.run(ControllerKind::Ismc, &mut ()).expect("runs");
    let aw = tight
        .run(ControllerKind::IsmcAntiwindup, &mut ())
        .expect("runs");
    println!(
        "5 N·m: ISMC {}; ISMC + anti-windup {} (ITSE {:.4?})",
        plain.outcome,
        aw.outcome,
        aw.outputs.map(|e| e.itse)
    );
    assert!(!plain.outcome.completed());
    assert!(aw.outcome.completed() && aw.outputs.iter().all(|e| e.settling_time.is_some()));
    // A limit never reached: the two laws are one, bit for bit.
    let loose = regulation(
        5.0,
        "[sampling]\nperiod = 0.005\n[actuator]\ntorque_limit = 100.0",
    );
    let (a, b) = (
        trace_of(&loose, ControllerKind::Ismc),
        trace_of(&loose, ControllerKind::IsmcAntiwindup),
    );
    assert!(a.iter().map(|s| s.u.amax()).fold(0.0f64, f64::max) < 100.0);
    assert_eq!(a, b);
}

#[test]
fn a_users_law_runs_in_sweeps_and_monte_carlo_from_rust() {
    let base = regulation(4.0, "");
    let k = base.design.feedback.k;
    let spec = SweepSpec::monte_carlo(4, twip::sweep::Spread::Uniform(0.1), 3)
        .with_axes(vec![
            twip::sweep::Axis::parse("design.mu=2.0").expect("axis"),
        ])
        .with_controllers(vec![ControllerKind::StateFeedback])
        .with_custom(vec![CustomLaw {
            name: "user_sf",
            make: Arc::new(move || Box::new(UserStateFeedback { k }) as Box<dyn Controller>),
        }]);
    let rows = run_sweep(&base, &spec, &|_, _| {}).expect("runs");
    let names: Vec<&str> = rows.iter().map(|r| r.controller.name()).collect();
    println!("{names:?}");
    assert_eq!(rows.len(), 8);
    assert_eq!(names.iter().filter(|n| **n == "user_sf").count(), 4);
    // Each sample's user run is the sampled twin of that sample's built-in state feedback:
    // close (O(dt)) but its own run.
    for pair in rows.chunks(2) {
        let (b, u) = (&pair[0].summary, &pair[1].summary);
        assert!(
            (b.outputs[1].itse / u.outputs[1].itse - 1.0).abs() < 0.05,
            "{b:?} {u:?}"
        );
    }
}

#[test]
fn the_family_runs_by_name_in_scenario_files() {
    let text = edited(
        twip::paper::EMBEDDED_DECOUPLED[1].1,
        "controllers = [\"ismc\", \"state_feedback\"]",
        "controllers = [\"ismc\", \"smc\", \"super_twisting\", \"ismc_antiwindup\", \"state_feedback\", \"lqr\"]",
    );
    let text = edited(&text, "t_end = 50.0", "t_end = 5.0");
    let s = Scenario::from_toml(&text, Path::new("c.toml")).expect("valid");
    let results = twip::batch::run_all(
        std::slice::from_ref(&s),
        &twip::batch::OutputOptions {
            dir: None,
            every: 1,
        },
        &[],
    )
    .expect("runs");
    let table = twip::study::compare::index_table(&results);
    println!("{table}");
    for name in [
        "ismc",
        "smc",
        "super_twisting",
        "ismc_antiwindup",
        "state_feedback",
        "lqr",
    ] {
        assert!(table.contains(name), "{name}");
    }
    assert!(results.iter().all(|r| r.summary.outcome.completed()));
    let err = Scenario::from_toml(
        &edited(&text, "\"lqr\"]", "\"lqr\", \"pid\"]"),
        Path::new("c.toml"),
    )
    .expect_err("unknown");
    assert!(
        err.to_string().contains("unknown controller `pid`"),
        "{err}"
    );
}
