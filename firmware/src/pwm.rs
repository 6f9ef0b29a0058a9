//! A DC motor's command as its bridge takes it: the law of a `dc_motor` actuator computes a
//! voltage per wheel; an H-bridge applies the battery's voltage for a share of each PWM period
//! (the duty), so the voltage a wheel gets is duty × battery. The battery sags as it empties
//! and under load, so the duty is worked out from the voltage measured now, not the supply
//! the design assumed.

use crate::{Float, Invalid};

/// The PWM duty in [−1, 1] (the sign is the direction) that gives each wheel the voltage
/// `volts` [V] from a battery measured at `battery` [V]: volts / battery, clipped to ±1 (a
/// voltage beyond the battery's is the battery's, as the simulation's `supply` clips it).
///
/// # Errors
/// [`Invalid::Value`] for a battery voltage that is not finite and > 0, or a voltage that
/// is not finite: no duty is worth sending then (keep the last, or stop the motors).
pub fn duty_for_voltage<T: Float>(volts: [T; 2], battery: T) -> Result<[T; 2], Invalid> {
    let b = battery.to_f64();
    if !(b.is_finite() && b > 0.0 && volts.iter().all(|v| v.to_f64().is_finite())) {
        return Err(Invalid::Value);
    }
    Ok(volts.map(|v| {
        let d = v / battery;
        if d > T::ONE {
            T::ONE
        } else if d < -T::ONE {
            -T::ONE
        } else {
            d
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_voltage_is_its_share_of_the_battery_clipped() {
        assert_eq!(duty_for_voltage([4.0, -2.0], 8.0), Ok([0.5, -0.25]));
        // A sagging battery needs more duty for the same volts.
        assert_eq!(duty_for_voltage([4.0f32, 0.0], 7.0), Ok([4.0 / 7.0, 0.0]));
        assert_eq!(duty_for_voltage([12.0, -9.0], 8.0), Ok([1.0, -1.0]));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(duty_for_voltage([1.0, 1.0], bad), Err(Invalid::Value));
        }
        assert_eq!(duty_for_voltage([f64::NAN, 1.0], 8.0), Err(Invalid::Value));
    }
}
