//! Indices of e(t) = e^(−2t) on [0, 5] against their closed forms.

use twip::indices::{IndexAccumulator, error_indices};

#[test]
fn indices_of_a_decaying_exponential() {
    let dt = 1e-3;
    let t: Vec<f64> = (0..=5000).map(|k| k as f64 * dt).collect();
    let e: Vec<f64> = t.iter().map(|t| (-2.0 * t).exp()).collect();
    let got = error_indices(&t, &e);
    let (e10, e20) = ((-10f64).exp(), (-20f64).exp());
    // ∫ t e^(−4t) = (1 − 21 e^(−20))/16, ∫ t e^(−2t) = (1 − 11 e^(−10))/4,
    // ∫ e^(−4t) = (1 − e^(−20))/4, ∫ e^(−2t) = (1 − e^(−10))/2.
    // The trapezoidal rule's leading error is h²/12·(f'(5) − f'(0)) (Euler–Maclaurin); with it
    // removed, what is left is O(h⁴).
    let closed = [
        (
            "itse",
            got.itse,
            (1.0 - 21.0 * e20) / 16.0,
            -19.0 * e20 - 1.0,
        ),
        ("itae", got.itae, (1.0 - 11.0 * e10) / 4.0, -9.0 * e10 - 1.0),
        ("ise", got.ise, (1.0 - e20) / 4.0, -4.0 * e20 + 4.0),
        ("iae", got.iae, (1.0 - e10) / 2.0, -2.0 * e10 + 2.0),
    ];
    for (name, ours, exact, dfdt) in closed {
        let leading = dt * dt / 12.0 * dfdt;
        let rel = (ours - exact).abs() / exact;
        let rel_corrected = (ours - leading - exact).abs() / exact;
        println!(
            "{name}: {ours:.10} vs closed form {exact:.10} (rel. error {rel:.1e}, {rel_corrected:.1e} after the h² term)"
        );
        assert!(rel < 2e-6 && rel_corrected < 1e-10, "{name}");
    }
    // |e| falls below 2 % of its peak 1 at t = ln(50)/2; linear interpolation between samples.
    let st = got.settling_time.expect("settles");
    println!(
        "settling time {st:.6} vs ln(50)/2 = {:.6}",
        50f64.ln() / 2.0
    );
    assert!((st - 50f64.ln() / 2.0).abs() < 1e-6);
    // Negative errors give the same indices.
    let neg: Vec<f64> = e.iter().map(|v| -v).collect();
    assert_eq!(error_indices(&t, &neg), got);
}

#[test]
fn accumulator_matches_the_batch_function() {
    let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
    let mut acc = IndexAccumulator::<2>::new();
    for &ti in &t {
        acc.push(ti, &[ti.sin(), (-ti).exp()], &[0.0, 0.0]);
    }
    let (both, _) = acc.finish();
    let e0: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    assert_eq!(both[0], error_indices(&t, &e0));
    assert!(both[0].settling_time.is_none(), "a sine never settles");
}
