//! What a robot's log may measure, and what each reading is of the state: the one place the
//! fit's measurement models live (docs/identify.md, "Your robot's own log").
//!
//! Every reading is linear in the state x = (x1, ẋ1, θ, θ̇, ψ, ψ̇) of Eqs. (1)–(6): y = h·x + b,
//! h a row of six numbers that may depend on the wheel radius r and half the track d (both
//! possibly free), b the reading's bias key where it has one. A wheel's spin is
//! φ̇ = (ẋ1 ∓ d·ψ̇)/r (left −, right +); an encoder on the motor shaft reads it relative to the
//! body, φ̇ − θ̇, which is the default; `ground` reads φ̇ itself. A wheel speed in m/s is r times
//! the speed in rad/s.

use crate::error::{Error, Result};

/// The left or the right wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The left wheel (its spin (ẋ1 − d·ψ̇)/r).
    Left,
    /// The right wheel (its spin (ẋ1 + d·ψ̇)/r).
    Right,
}

impl Side {
    /// −1 for the left wheel, +1 for the right (the sign of d·ψ in its spin).
    fn sign(self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }

    /// `l` or `r`, as the quantities' names end.
    fn letter(self) -> &'static str {
        match self {
            Side::Left => "l",
            Side::Right => "r",
        }
    }
}

/// A quantity a log's column may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// The base's position x1 \[m\] (y1 of a `twip` trace).
    Position,
    /// A wheel's angle \[rad\], relative to the body unless `ground`.
    WheelAngle {
        /// Which wheel.
        side: Side,
        /// Measured against the floor, not the body.
        ground: bool,
    },
    /// A wheel's speed, relative to the body unless `ground`: \[rad/s\], or \[m/s\] when
    /// `linear` (r times it).
    WheelSpeed {
        /// Which wheel.
        side: Side,
        /// Measured against the floor, not the body.
        ground: bool,
        /// In m/s at the tyre, not rad/s.
        linear: bool,
    },
    /// The pitch θ \[rad\] (y2 of a trace), with the bias `sensor.bias[1]`.
    Pitch,
    /// The pitch rate θ̇ \[rad/s\], a gyro, with the bias `sensor.pitch_rate_bias`.
    PitchRate,
    /// The heading ψ \[rad\] (y3 of a trace), with the bias `sensor.bias[2]`; a wrapped heading
    /// is unwrapped as it is read.
    Heading,
    /// The yaw rate ψ̇ \[rad/s\].
    YawRate,
}

/// The readings' names as `--columns` and `--noise` take them, the wheel's letter last.
pub const READING_NAMES: [&str; 9] = [
    "position",
    "wheel_angle_l",
    "wheel_angle_r",
    "wheel_speed_l",
    "wheel_speed_r",
    "pitch",
    "pitch_rate",
    "heading",
    "yaw_rate",
];

impl Quantity {
    /// The quantity named `name` (one of [`READING_NAMES`]), relative to the body and in rad/s.
    #[must_use]
    pub fn of_name(name: &str) -> Option<Quantity> {
        let wheel = |n: &str| match n {
            "l" => Some(Side::Left),
            "r" => Some(Side::Right),
            _ => None,
        };
        Some(match name {
            "position" => Quantity::Position,
            "pitch" => Quantity::Pitch,
            "pitch_rate" => Quantity::PitchRate,
            "heading" => Quantity::Heading,
            "yaw_rate" => Quantity::YawRate,
            _ => {
                if let Some(s) = name.strip_prefix("wheel_angle_").and_then(wheel) {
                    Quantity::WheelAngle {
                        side: s,
                        ground: false,
                    }
                } else if let Some(s) = name.strip_prefix("wheel_speed_").and_then(wheel) {
                    Quantity::WheelSpeed {
                        side: s,
                        ground: false,
                        linear: false,
                    }
                } else {
                    return None;
                }
            }
        })
    }

    /// Its name, one of [`READING_NAMES`].
    #[must_use]
    pub fn name(self) -> String {
        match self {
            Quantity::Position => "position".into(),
            Quantity::WheelAngle { side, .. } => format!("wheel_angle_{}", side.letter()),
            Quantity::WheelSpeed { side, .. } => format!("wheel_speed_{}", side.letter()),
            Quantity::Pitch => "pitch".into(),
            Quantity::PitchRate => "pitch_rate".into(),
            Quantity::Heading => "heading".into(),
            Quantity::YawRate => "yaw_rate".into(),
        }
    }

    /// Its SI unit as the model reads it.
    #[must_use]
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Position => "m",
            Quantity::WheelSpeed { linear: true, .. } => "m/s",
            Quantity::WheelAngle { .. } | Quantity::Pitch | Quantity::Heading => "rad",
            Quantity::WheelSpeed { .. } | Quantity::PitchRate | Quantity::YawRate => "rad/s",
        }
    }

    /// The index of its entry in `[sensor]`'s noise, bias and quantum (y1, y2, y3), for the
    /// readings a `twip` sensor makes.
    #[must_use]
    pub fn sensor_index(self) -> Option<usize> {
        match self {
            Quantity::Position => Some(0),
            Quantity::Pitch => Some(1),
            Quantity::Heading => Some(2),
            _ => None,
        }
    }

    /// The state it is a plain copy of (x1, θ or ψ), for the filter's first estimate.
    #[must_use]
    pub fn copies(self) -> Option<usize> {
        match self {
            Quantity::Position => Some(0),
            Quantity::Pitch => Some(2),
            Quantity::Heading => Some(4),
            _ => None,
        }
    }

    /// h, the reading's row: y = h·x + bias, for wheels of radius r and half the track d.
    /// Each plain copy of a state has the exact coefficient 1.
    #[must_use]
    pub fn row(self, d: f64, r: f64) -> [f64; 6] {
        match self {
            Quantity::Position => [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            Quantity::Pitch => [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            Quantity::PitchRate => [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            Quantity::Heading => [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            Quantity::YawRate => [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            Quantity::WheelAngle { side, ground } => {
                let body = if ground { 0.0 } else { -1.0 };
                [1.0 / r, 0.0, body, 0.0, side.sign() * d / r, 0.0]
            }
            Quantity::WheelSpeed {
                side,
                ground,
                linear,
            } => {
                let body = if ground { 0.0 } else { -1.0 };
                let spin = [0.0, 1.0 / r, 0.0, body, 0.0, side.sign() * d / r];
                if linear { spin.map(|v| v * r) } else { spin }
            }
        }
    }
}

/// A unit a column may be written in, as the factor to the model's unit (and whether it is a
/// count, a duty or a speed at the tyre, which need more than a factor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// value × factor is in the model's unit.
    Scale(f64),
    /// Encoder counts: needs `--counts-per-rev`.
    Counts,
    /// A speed at the tyre [m/s] (the model multiplies its spin by r).
    Linear,
    /// A PWM duty, −1..1 (`duty`) or −100..100 (`duty%`): times the battery column.
    Duty(f64),
}

/// The quantities a table row is for, their unit when none is named, and the units they may
/// be written in, by name.
type QuantityUnits = (
    &'static [&'static str],
    Unit,
    &'static [(&'static str, Unit)],
);

/// π/180: a degree in radians.
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Each quantity a column may hold, with the unit it is in when none is named (the model's;
/// the actuator's for a command, which no suffix names) and the units it may be written in.
const UNITS: [QuantityUnits; 8] = [
    (
        &["t"],
        Unit::Scale(1.0),
        &[
            ("s", Unit::Scale(1.0)),
            ("ms", Unit::Scale(1e-3)),
            ("us", Unit::Scale(1e-6)),
            ("µs", Unit::Scale(1e-6)),
        ],
    ),
    (
        &["cmd_l", "cmd_r"],
        Unit::Scale(1.0),
        &[("duty", Unit::Duty(1.0)), ("duty%", Unit::Duty(0.01))],
    ),
    (
        &["battery"],
        Unit::Scale(1.0),
        &[("V", Unit::Scale(1.0)), ("mV", Unit::Scale(1e-3))],
    ),
    (
        &["position"],
        Unit::Scale(1.0),
        &[
            ("m", Unit::Scale(1.0)),
            ("cm", Unit::Scale(1e-2)),
            ("mm", Unit::Scale(1e-3)),
        ],
    ),
    (
        &["pitch", "heading"],
        Unit::Scale(1.0),
        &[("rad", Unit::Scale(1.0)), ("deg", Unit::Scale(DEG))],
    ),
    (
        &["pitch_rate", "yaw_rate"],
        Unit::Scale(1.0),
        &[("rad/s", Unit::Scale(1.0)), ("deg/s", Unit::Scale(DEG))],
    ),
    (
        &["wheel_angle_l", "wheel_angle_r"],
        Unit::Scale(1.0),
        &[
            ("rad", Unit::Scale(1.0)),
            ("deg", Unit::Scale(DEG)),
            ("counts", Unit::Counts),
        ],
    ),
    (
        &["wheel_speed_l", "wheel_speed_r"],
        Unit::Scale(1.0),
        &[
            ("rad/s", Unit::Scale(1.0)),
            ("deg/s", Unit::Scale(DEG)),
            ("rpm", Unit::Scale(std::f64::consts::TAU / 60.0)),
            ("m/s", Unit::Linear),
        ],
    ),
];

/// The unit `text` of the column for `what` (a reading's name, `t`, `cmd_l`/`cmd_r` or
/// `battery`); `None` takes the model's own (the actuator's for a command).
///
/// # Errors
/// [`Error::InvalidInput`] (`--columns`) naming the quantity and the units it takes.
pub fn unit_of(what: &str, text: Option<&str>) -> Result<Unit> {
    let Some((_, default, units)) = UNITS.iter().find(|(names, _, _)| names.contains(&what)) else {
        return Err(Error::input(
            "columns",
            format!(
                "`{what}` is not a quantity a log holds: t, cmd_l, cmd_r, battery, or a \
                 reading ({})",
                READING_NAMES.join(", ")
            ),
        ));
    };
    let Some(text) = text else {
        return Ok(*default);
    };
    units
        .iter()
        .find(|(name, _)| *name == text)
        .map(|(_, unit)| *unit)
        .ok_or_else(|| {
            let mut takes: Vec<&str> = units.iter().map(|(name, _)| *name).collect();
            if what.starts_with("cmd_") {
                takes.insert(0, "none (the actuator's command unit)");
            }
            Error::input(
                "columns",
                format!(
                    "`{text}` is not a unit of {what}: it takes {}",
                    takes.join(", ")
                ),
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows against the wheel kinematics by hand: a base at 1 m/s turning at 2 rad/s and
    /// pitching at 0.5 rad/s, with d = 0.2 m and r = 0.1 m, so the left wheel spins at
    /// (1 − 0.4)/0.1 = 6 rad/s and the right at 14 rad/s against the floor.
    #[test]
    fn the_wheel_readings_are_the_wheels_spins() {
        let x = [0.3, 1.0, 0.05, 0.5, 0.7, 2.0];
        let dot = |h: [f64; 6]| h.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        let speed = |side, ground, linear| {
            dot(Quantity::WheelSpeed {
                side,
                ground,
                linear,
            }
            .row(0.2, 0.1))
        };
        assert!((speed(Side::Left, true, false) - 6.0).abs() < 1e-12);
        assert!((speed(Side::Right, true, false) - 14.0).abs() < 1e-12);
        assert!((speed(Side::Left, false, false) - 5.5).abs() < 1e-12);
        assert!((speed(Side::Right, false, true) - 1.35).abs() < 1e-12);
        // The angles: (0.3 ∓ 0.2·0.7)/0.1 − 0.05.
        let angle = |side| {
            dot(Quantity::WheelAngle {
                side,
                ground: false,
            }
            .row(0.2, 0.1))
        };
        assert!((angle(Side::Left) - 1.55).abs() < 1e-12);
        assert!((angle(Side::Right) - 4.35).abs() < 1e-12);
        for name in READING_NAMES {
            let q = Quantity::of_name(name).expect("a name");
            assert_eq!(q.name(), name);
        }
        assert_eq!(Quantity::Pitch.row(0.2, 0.1)[2].to_bits(), 1f64.to_bits());
    }

    #[test]
    fn units_convert_and_unknown_ones_are_named() {
        assert_eq!(unit_of("t", Some("ms")).expect("ms"), Unit::Scale(1e-3));
        assert_eq!(
            unit_of("wheel_speed_l", Some("m/s")).expect("m/s"),
            Unit::Linear
        );
        let e = unit_of("pitch", Some("furlong")).unwrap_err().to_string();
        assert!(
            e.contains("`furlong` is not a unit of pitch") && e.contains("deg"),
            "{e}"
        );
        let e = unit_of("tilt", None).unwrap_err().to_string();
        assert!(e.contains("`tilt` is not a quantity"), "{e}");
    }
}
