//! The firmware law on a Cortex-M4F, fed the readings of a twip run: one line per tick,
//! `f64 K CMD_L CMD_R` from the f64 law, then `f32 K CMD_L CMD_R` from the f32 law fed the
//! readings rounded to f32, over semihosting. `replay_data.rs` (written by replay.sh) holds
//! the constants (`twip export --format rust`) and the readings.

#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use twip_firmware::Controller;

include!(concat!(env!("OUT_DIR"), "/replay_data.rs"));

#[entry]
fn main() -> ! {
    let mut law = Controller::new(CONSTANTS);
    for (k, y) in READINGS.iter().enumerate() {
        if k == 0 {
            law.start(*y);
        }
        let u = law.update(*y, SEEN[k]);
        hprintln!("f64 {} {:?} {:?}", k, u[0], u[1]);
    }
    let mut law = Controller::<f32>::new(CONSTANTS.to());
    for (k, y) in READINGS.iter().enumerate() {
        let y = [y[0] as f32, y[1] as f32, y[2] as f32];
        if k == 0 {
            law.start(y);
        }
        let u = law.update(y, [SEEN[k][0] as f32, SEEN[k][1] as f32]);
        hprintln!("f32 {} {:?} {:?}", k, u[0], u[1]);
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
