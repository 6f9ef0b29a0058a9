//! The firmware law on a Cortex-M4F, fed the readings of twip runs: one line per tick,
//! `f64 K CMD_L CMD_R` from the f64 law fed the f64 run's readings, then `f32 K CMD_L CMD_R`
//! from the f32 law fed the f32 run's readings (rounded to f32, as the simulator's f32 loop
//! rounds them), over semihosting; with the scenario's excitation added through the law
//! (`Controller::tick_with`) where it has one. `replay_data.rs` (written by replay.sh) holds
//! the constants (`twip export --format rust`), the excitation and the readings.

#![no_std]
#![no_main]

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use twip_firmware::{Controller, Excitation};

/// SysTick counts down from this, 24 bits.
const RELOAD: u32 = 0x00ff_ffff;

/// SysTick counts elapsed since `before` (it counts down and wraps at 24 bits).
fn since(before: u32) -> u32 {
    before.wrapping_sub(SYST::get_current()) & RELOAD
}

include!(concat!(env!("OUT_DIR"), "/replay_data.rs"));

#[entry]
fn main() -> ! {
    // SysTick on the core clock times each update (under QEMU's -icount, a count is a fixed
    // number of instructions); the printing is left out.
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        debug::exit(debug::EXIT_FAILURE);
        loop {}
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(RELOAD);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    let (mut counts64, mut counts32) = (0u64, 0u64);
    let mut law = Controller::new(CONSTANTS);
    let mut excitation = EXCITATION.map(Excitation::new);
    // (The first update starts each law on its reading.)
    for (k, y) in READINGS.iter().enumerate() {
        let t0 = SYST::get_current();
        if !law.is_started() {
            law.start(*y);
        }
        let e = excitation.as_mut().map(Excitation::tick);
        let u = law.tick_with(*y, SEEN[k], e).u;
        counts64 += u64::from(since(t0));
        hprintln!("f64 {} {:?} {:?}", k, u[0], u[1]);
    }
    let mut law = Controller::<f32>::new(CONSTANTS.to());
    let mut excitation = EXCITATION.map(|s| Excitation::new(s.to::<f32>()));
    for (k, y) in READINGS_F32.iter().enumerate() {
        let y = [y[0] as f32, y[1] as f32, y[2] as f32];
        let seen = [SEEN_F32[k][0] as f32, SEEN_F32[k][1] as f32];
        let t0 = SYST::get_current();
        if !law.is_started() {
            law.start(y);
        }
        let e = excitation.as_mut().map(Excitation::tick);
        let u = law.tick_with(y, seen, e).u;
        counts32 += u64::from(since(t0));
        hprintln!("f32 {} {:?} {:?}", k, u[0], u[1]);
    }
    hprintln!("# systick f64 {} f32 {} ticks {}", counts64, counts32, READINGS.len());
    // (Both runs have a tick each period: the counts are per update of each law.)
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
