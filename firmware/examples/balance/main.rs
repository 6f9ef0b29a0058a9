//! The law on a robot: a 250 Hz timer interrupt reads the IMU and the wheel encoders, runs the
//! anti-windup ISMC of `configs/hardware.toml` in f32 (a Cortex-M4F's FPU), and commands the
//! motors. The sensors and motors are traits, so the same code runs on any board; the
//! constants are `twip export configs/hardware.toml --controller ismc_antiwindup --format
//! rust` (`hardware_constants.rs` beside this file), rounded to f32 once at start.
//!
//! It builds as a static library (`cargo build --example balance --target
//! thumbv7em-none-eabihf`, see firmware/README.md): the board's C (or Rust) start-up code calls
//! `balance_init` once and `balance_on_timer` from its 250 Hz timer interrupt, and provides the
//! `board_*` functions that read the sensors and drive the motors.

#![cfg_attr(target_os = "none", no_std)]

use twip_firmware::{Constants, Controller};

include!("hardware_constants.rs");

/// The pitch and yaw from the IMU's fusion filter [rad].
pub trait Imu {
    /// (pitch, yaw) now.
    fn angles(&mut self) -> (f32, f32);
}

/// The straight-line position from the two wheel encoders [m].
pub trait Encoders {
    /// The mean of the two wheels' travel.
    fn position(&mut self) -> f32;
}

/// The wheel motors.
pub trait Motors {
    /// Sends [T_L, T_R] [N·m] to the drivers.
    fn set_torques(&mut self, torques: [f32; 2]);
}

/// The balance loop: the law and the board it runs on.
pub struct Balancer<B> {
    law: Controller<f32>,
    board: B,
}

impl<B: Imu + Encoders + Motors> Balancer<B> {
    /// The loop with the law of `constants`, rounded to f32.
    pub fn new(constants: &Constants<f64>, board: B) -> Self {
        Balancer {
            law: Controller::new(constants.to()),
            board,
        }
    }

    /// One tick, from the timer interrupt: read y = (x1, x3, x5), run the law, send the
    /// command. The law clips it to the torque limit itself and its observer sees what was
    /// sent. The observer is told of no disturbance: a robot cannot measure it.
    pub fn on_timer(&mut self) {
        let (pitch, yaw) = self.board.angles();
        let y = [self.board.position(), pitch, yaw];
        // (The first update starts the law on its reading.)
        let u = self.law.update(y, [0.0, 0.0]);
        self.board.set_torques(u);
    }
}

/// The board, through functions its start-up code provides (C or Rust).
pub struct Board;

extern "C" {
    fn board_pitch_yaw(pitch: *mut f32, yaw: *mut f32);
    fn board_position() -> f32;
    fn board_set_torques(left: f32, right: f32);
}

impl Imu for Board {
    fn angles(&mut self) -> (f32, f32) {
        let (mut p, mut y) = (0.0, 0.0);
        // SAFETY: the board's function writes the two floats it is given.
        unsafe { board_pitch_yaw(&mut p, &mut y) };
        (p, y)
    }
}

impl Encoders for Board {
    fn position(&mut self) -> f32 {
        // SAFETY: a plain read of the board's encoder counts.
        unsafe { board_position() }
    }
}

impl Motors for Board {
    fn set_torques(&mut self, t: [f32; 2]) {
        // SAFETY: a plain write to the motor drivers.
        unsafe { board_set_torques(t[0], t[1]) }
    }
}

/// The one balancer, touched only by `balance_init` (before the timer starts) and by the
/// timer interrupt: never from two contexts at once.
static mut BALANCER: Option<Balancer<Board>> = None;

/// Sets the balancer up; call it once, before starting the 250 Hz timer.
#[no_mangle]
pub extern "C" fn balance_init() {
    // SAFETY: called once before the interrupt that uses it is enabled.
    unsafe { *core::ptr::addr_of_mut!(BALANCER) = Some(Balancer::new(&CONSTANTS, Board)) };
}

/// The 250 Hz timer interrupt's body.
#[no_mangle]
pub extern "C" fn balance_on_timer() {
    // SAFETY: only this interrupt touches the balancer once it is set up.
    if let Some(b) = unsafe { (*core::ptr::addr_of_mut!(BALANCER)).as_mut() } {
        b.on_timer();
    }
}

/// On a bare-metal target the library brings its own panic handler (the law does not panic on
/// finite input); stop the motors there in a real robot.
#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
