//! A controller of your own through the crate's loop: a cascade PID for pitch and position
//! (and a PD on yaw), written against the public API only, run on the paper's continuous
//! disturbance beside the paper's ISMC, with the same observer, disturbance, indices and
//! outcome. It asserts its own outcome.
//!
//! `cargo run --release --example cascade_pid`

use twip::control::{Controller, Reading};
use twip::ismc::ControllerKind;
use twip::model::Input;
use twip::paper::{PaperDesign, PaperScenario};

/// Outer loop: a PID on the position x1 gives the pitch reference; inner loop: a PD on pitch
/// gives the common torque; a PD on yaw gives the difference. Gains [N·m per unit].
struct CascadePid {
    /// Position PID → pitch reference [rad per m, rad per m·s, rad per m/s].
    kp_x: f64,
    ki_x: f64,
    kd_x: f64,
    /// Pitch PD → common torque [N·m per rad, N·m per rad/s].
    kp_pitch: f64,
    kd_pitch: f64,
    /// Yaw PD → differential torque.
    kp_yaw: f64,
    kd_yaw: f64,
    /// The position error's integral [m·s] (the controller's own state).
    integral: f64,
}

impl Controller for CascadePid {
    fn update(&mut self, r: &Reading) -> Input {
        let x = &r.xhat; // the observer's estimate (x1, x2, x3, x4, x5, x6)
        self.integral += x[0] * r.period;
        // Leaning forward drives the base forward: to come back to x1 = 0 the body must lean
        // back first, so the reference pitch has the sign of the position error.
        let pitch_ref = -(self.kp_x * x[0] + self.ki_x * self.integral + self.kd_x * x[1]);
        let common = self.kp_pitch * (x[2] - pitch_ref) + self.kd_pitch * x[3];
        let turn = self.kp_yaw * x[4] + self.kd_yaw * x[5];
        Input::new(common + turn, common - turn)
    }
}

fn main() -> twip::Result<()> {
    let scenario = PaperDesign::Decoupled.scenario(PaperScenario::Continuous)?;
    let mut pid = CascadePid {
        kp_x: 0.184,
        ki_x: 0.02,
        kd_x: 0.31,
        kp_pitch: 63.1,
        kd_pitch: 14.2,
        kp_yaw: 5.43,
        kd_yaw: 3.52,
        integral: 0.0,
    };
    // A user's law runs in the sampled loop; without a [sampling] table it ticks every step.
    let mut trace = Vec::new();
    let pid_run = scenario.run_controller(&mut pid, &mut trace, 0)?;
    let ismc_run = scenario.run(ControllerKind::Ismc, &mut ())?;
    println!("continuous disturbance d_L = 0.3 sin t, d_R = 0.3 cos t, 50 s:");
    println!("             ITSE x1   ITSE x3   ITSE x5   peak |u|  outcome");
    for (name, run) in [("cascade PID", &pid_run), ("ISMC", &ismc_run)] {
        println!(
            "{name:<12} {:>8.4} {:>9.5} {:>9.4} {:>9.3}  {}",
            run.outputs[0].itse,
            run.outputs[1].itse,
            run.outputs[2].itse,
            run.control.peak_torque,
            run.outcome
        );
    }
    // The PID balances the robot: it completes, pitch stays within 0.25 rad and settles.
    assert!(pid_run.outcome.completed(), "{}", pid_run.outcome);
    let max_pitch = trace.iter().map(|s| s.x[2].abs()).fold(0.0f64, f64::max);
    println!("cascade PID: max |pitch| {max_pitch:.3} rad");
    assert!(max_pitch < 0.25);
    assert!(pid_run.outputs[1].itse < 0.02);
    // The paper's ISMC rejects the disturbance better on yaw, as its integral is meant to.
    assert!(ismc_run.outputs[2].itae < pid_run.outputs[2].itae);
    Ok(())
}
