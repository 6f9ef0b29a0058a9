//! The margins against hand-computed loops.

use super::*;

/// L(s) = k/(s + 1)³ in state space (three first-order lags in series).
fn cubic(k: f64) -> Loop {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0, -1.0]);
    Loop {
        a,
        b: DVector::from_column_slice(&[k, 0.0, 0.0]),
        c: RowDVector::from_row_slice(&[0.0, 0.0, 1.0]),
        d: 0.0,
        domain: Domain::Continuous,
    }
}

#[test]
fn a_cubic_lag_has_its_closed_form_margins() {
    // Phase crossover at ω = √3 where |L| = k/8: the gain margin is 8/k. The gain
    // crossover is at ω = √(k^(2/3) − 1), phase margin 180° − 3·atan(ω).
    let k = 4.0;
    let m = cubic(k).margins().unwrap();
    let wc = (k.powf(2.0 / 3.0) - 1.0).sqrt();
    let pm = 180.0 - 3.0 * wc.atan().to_degrees();
    println!("k/(s+1)^3, k = 4: {m:?}; closed form GM 2, PM {pm:.6}° at {wc:.6} rad/s");
    assert!((m.gain_high.unwrap() - 2.0).abs() < 1e-9);
    assert!((m.phase_crossover.unwrap() - 3f64.sqrt()).abs() < 1e-9);
    assert_eq!(
        m.gain_low, 0.0,
        "a stable lag stays stable as the gain falls"
    );
    assert!((m.phase_deg.unwrap() - pm).abs() < 1e-8);
    assert!((m.crossover.unwrap() - wc).abs() < 1e-9);
    assert!((m.delay.unwrap() - pm.to_radians() / wc).abs() < 1e-9);
    // The disk margin lies within the classical ones: its gain range inside [0, 2].
    let upper = (2.0 + m.disk) / (2.0 - m.disk);
    assert!(m.disk > 0.0 && upper < 2.0, "{}", m.disk);
}

#[test]
fn a_sampled_integrator_has_its_closed_form_margins() {
    // L(z) = K·T/(z − 1): the closed-loop pole 1 − K·T is inside the circle for
    // 0 < K·T < 2, so the gain margin is 2/(K·T), at the Nyquist frequency. |L| = 1 at
    // θ = ωT = 2·asin(K·T/2), where the phase margin is 90° − θ/2.
    let (kt, period) = (0.5, 0.01);
    let l = Loop {
        a: DMatrix::from_element(1, 1, 1.0),
        b: DVector::from_element(1, kt),
        c: RowDVector::from_element(1, 1.0),
        d: 0.0,
        domain: Domain::Sampled { period },
    };
    let m = l.margins().unwrap();
    let theta = 2.0 * (kt / 2.0f64).asin();
    println!("KT/(z−1), KT = 0.5: {m:?}");
    assert!((m.gain_high.unwrap() - 2.0 / kt).abs() < 1e-9);
    assert!((m.phase_deg.unwrap() - (90.0 - theta.to_degrees() / 2.0)).abs() < 1e-8);
    assert!((m.crossover.unwrap() - theta / period).abs() < 1e-8);
}

#[test]
fn an_unstable_plant_has_a_lower_gain_margin() {
    // L(s) = k/(s − 1) is stable closed for k > 1: the lower margin is 1/k, the upper
    // infinite; the crossover at ω = √(k² − 1), phase margin atan(ω) (the phase of
    // −1/(jω − 1) … measured from −180°).
    let k = 2.0;
    let l = Loop {
        a: DMatrix::from_element(1, 1, 1.0),
        b: DVector::from_element(1, k),
        c: RowDVector::from_element(1, 1.0),
        d: 0.0,
        domain: Domain::Continuous,
    };
    let m = l.margins().unwrap();
    let wc = (k * k - 1.0f64).sqrt();
    println!("k/(s−1), k = 2: {m:?}");
    assert!((m.gain_low - 1.0 / k).abs() < 1e-9, "{}", m.gain_low);
    assert_eq!(m.gain_high, None);
    assert!((m.crossover.unwrap() - wc).abs() < 1e-9);
    assert!((m.phase_deg.unwrap() - wc.atan().to_degrees()).abs() < 1e-8);
    assert!(
        Loop {
            b: DVector::from_element(1, 0.5),
            ..l
        }
        .margins()
        .is_err()
    );
}
