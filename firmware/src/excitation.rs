//! The excitation of an identification experiment: a pseudo-random binary sequence (PRBS) on
//! the sum channel (the same torque on both wheels: it moves pitch and position) and one on the
//! difference channel (opposite torques: it moves yaw), each sign held for a whole number of
//! ticks. A robot adds [`Excitation::tick`] to its law's command before the torque limit, so a
//! log of a balancing robot carries information about the parameters that balancing alone
//! hides; the simulator's experiment and the robot's are then the same sequence, bit for bit.
//!
//! The signs come from xorshift64 (Marsaglia, 2003) seeded through splitmix64, integers only, so
//! the sequence is the same in f32 and f64 and on every target. At each new hold the generator
//! gives one 64-bit word: its top bit is the sum channel's sign, the next bit the difference
//! channel's. The torques are [s + d, s − d] with s = ±`sum`, d = ±`difference`.

use crate::float::Float;

/// What to excite: the amplitudes [N·m] of the two channels, the hold in ticks and the seed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationSpec<T> {
    /// The sum channel's amplitude (both wheels, same sign) [N·m].
    pub sum: T,
    /// The difference channel's amplitude (the wheels in opposite signs) [N·m].
    pub difference: T,
    /// Ticks each sign is held (at least 1).
    pub hold_ticks: u32,
    /// The seed of the sequence.
    pub seed: u64,
}

impl<T: Float> ExcitationSpec<T> {
    /// Whether the spec can run: amplitudes finite and ≥ 0, a hold of at least one tick.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        let ok = |a: T| a.to_f64().is_finite() && a >= T::ZERO;
        ok(self.sum) && ok(self.difference) && self.hold_ticks >= 1
    }
}

impl ExcitationSpec<f64> {
    /// The spec in another precision (the amplitudes rounded once).
    #[must_use]
    pub fn to<T: Float>(&self) -> ExcitationSpec<T> {
        ExcitationSpec {
            sum: T::from_f64(self.sum),
            difference: T::from_f64(self.difference),
            hold_ticks: self.hold_ticks,
            seed: self.seed,
        }
    }
}

/// The sequence's generator: call [`Excitation::tick`] once per tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation<T> {
    // (The fields are the crate's, for the C API's layout table: `capi::STRUCTS`.)
    /// [`crate::READY`] once made by [`Excitation::new`] (the C API checks it first).
    pub(crate) ready: u32,
    pub(crate) spec: ExcitationSpec<T>,
    /// The xorshift64 state (never zero).
    pub(crate) state: u64,
    /// Ticks left of the current hold.
    pub(crate) left: u32,
    /// The torques of the current hold [T_L, T_R].
    pub(crate) value: [T; 2],
}

/// splitmix64's output for `x`: a seed spread over all 64 bits.
const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl<T: Float> Excitation<T> {
    /// The generator of `spec`, before its first tick. A `hold_ticks` of 0 is taken as 1.
    #[must_use]
    pub fn new(spec: ExcitationSpec<T>) -> Self {
        let s = splitmix64(spec.seed);
        Excitation {
            ready: crate::READY,
            spec: ExcitationSpec {
                hold_ticks: spec.hold_ticks.max(1),
                ..spec
            },
            // xorshift64 must not start at zero.
            state: if s == 0 { 0x9E37_79B9_7F4A_7C15 } else { s },
            left: 0,
            value: [T::ZERO; 2],
        }
    }

    /// The next word of xorshift64.
    fn word(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.state = x;
        x
    }

    /// Back to the start of the sequence of its spec (as made by [`Excitation::new`]).
    pub fn reset(&mut self) {
        *self = Excitation::new(self.spec);
    }

    /// This tick's torques [T_L, T_R] to add to the law's command.
    pub fn tick(&mut self) -> [T; 2] {
        if self.left == 0 {
            let w = self.word();
            let sign = |bit: u64, a: T| if bit == 1 { a } else { -a };
            let s = sign(w >> 63, self.spec.sum);
            let d = sign((w >> 62) & 1, self.spec.difference);
            self.value = [s + d, s - d];
            self.left = self.spec.hold_ticks;
        }
        self.left -= 1;
        self.value
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    fn spec(hold_ticks: u32, seed: u64) -> ExcitationSpec<f64> {
        ExcitationSpec {
            sum: 1.0,
            difference: 0.5,
            hold_ticks,
            seed,
        }
    }

    #[test]
    fn each_sign_is_held_and_the_torques_are_sum_and_difference() {
        let mut e = Excitation::new(spec(25, 7));
        let ticks: Vec<[f64; 2]> = (0..25 * 400).map(|_| e.tick()).collect();
        for hold in ticks.chunks(25) {
            assert!(hold.iter().all(|u| *u == hold[0]));
            let (s, d) = (
                (hold[0][0] + hold[0][1]) / 2.0,
                (hold[0][0] - hold[0][1]) / 2.0,
            );
            assert_eq!(s.abs(), 1.0);
            assert_eq!(d.abs(), 0.5);
        }
        // Both signs about as often on each channel, and the channels unrelated.
        let holds: Vec<(f64, f64)> = ticks
            .chunks(25)
            .map(|h| ((h[0][0] + h[0][1]) / 2.0, (h[0][0] - h[0][1]) / 2.0))
            .collect();
        let n = holds.len() as f64;
        let mean_s = holds.iter().map(|h| h.0).sum::<f64>() / n;
        let mean_d = holds.iter().map(|h| h.1.signum()).sum::<f64>() / n;
        let cross = holds.iter().map(|h| h.0 * h.1.signum()).sum::<f64>() / n;
        assert!(
            mean_s.abs() < 0.15 && mean_d.abs() < 0.15,
            "{mean_s} {mean_d}"
        );
        assert!(cross.abs() < 0.15, "{cross}");
        // The sign changes: it is not stuck.
        assert!(holds.windows(2).any(|w| w[0].0 != w[1].0));
    }

    #[test]
    fn the_sequence_is_the_seeds_and_the_same_in_f32() {
        let mut a = Excitation::new(spec(3, 1));
        let mut b = Excitation::new(spec(3, 1));
        let mut c = Excitation::new(spec(3, 2));
        let mut f = Excitation::new(spec(3, 1).to::<f32>());
        let (mut same, mut other) = (0, 0);
        for _ in 0..600 {
            let (u, v, w, x) = (a.tick(), b.tick(), c.tick(), f.tick());
            assert_eq!(u, v);
            assert_eq!([f64::from(x[0]), f64::from(x[1])], u);
            same += usize::from(u == w);
            other += usize::from(u != w);
        }
        assert!(other > 100 && same > 50, "{same} {other}");
    }

    #[test]
    fn a_hold_of_zero_ticks_is_one() {
        let mut z = Excitation::new(spec(0, 9));
        let mut one = Excitation::new(spec(1, 9));
        for _ in 0..50 {
            assert_eq!(z.tick(), one.tick());
        }
    }
}
