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
fn accumulator_against_closed_forms_on_two_channels() {
    // Channel 0: e = sin t on [0, 10]; channel 1: e = e^(−t). Both against their integrals
    // worked by hand, not against another path through the same code.
    let h = 0.01;
    let t: Vec<f64> = (0..=1000).map(|k| k as f64 * h).collect();
    let mut acc = IndexAccumulator::<2>::new();
    for &ti in &t {
        acc.push(ti, &[ti.sin(), (-ti).exp()], &[0.0, 0.0]);
    }
    let (both, _) = acc.finish();
    let (s10, c10, e10) = (10f64.sin(), 10f64.cos(), (-10f64).exp());
    let (s20, c20, e20) = (20f64.sin(), 20f64.cos(), (-20f64).exp());
    let pi = std::f64::consts::PI;
    // ∫ t·sin²t = t²/4 − t·sin 2t/4 − cos 2t/8; ∫ sin²t = t/2 − sin 2t/4.
    // |sin t| over [kπ, (k+1)π]: ∫ |sin| = 2, ∫ t·|sin| = (2k + 1)π; on [3π, 10] sin < 0:
    // ∫ −sin = cos 10 + 1, ∫ −t·sin = 10·cos 10 − sin 10 + 3π.
    let closed = [
        (
            "sin itse",
            both[0].itse,
            25.0 - 10.0 * s20 / 4.0 - c20 / 8.0 + 1.0 / 8.0,
        ),
        ("sin ise", both[0].ise, 5.0 - s20 / 4.0),
        ("sin iae", both[0].iae, 6.0 + c10 + 1.0),
        (
            "sin itae",
            both[0].itae,
            9.0 * pi + 10.0 * c10 - s10 + 3.0 * pi,
        ),
        ("exp itse", both[1].itse, (1.0 - 21.0 * e20) / 4.0),
        ("exp ise", both[1].ise, (1.0 - e20) / 2.0),
        ("exp iae", both[1].iae, 1.0 - e10),
        ("exp itae", both[1].itae, 1.0 - 11.0 * e10),
    ];
    for (name, ours, exact) in closed {
        let rel = (ours - exact).abs() / exact;
        println!("{name}: {ours:.8} vs closed form {exact:.8} (rel. error {rel:.1e})");
        // Trapezoidal rule at h = 0.01: O(h²) ≈ 1e-5 relative, kinks of |sin| included.
        assert!(rel < 1e-4, "{name}");
    }
    assert!(both[0].settling_time.is_none(), "a sine never settles");
    // e^(−t) falls below 2 % of its peak at t = ln 50.
    let st = both[1].settling_time.expect("settles");
    assert!((st - 50f64.ln()).abs() < 1e-4, "{st}");
    // The batch function agrees with the accumulator on the same samples.
    let e0: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    assert_eq!(both[0], error_indices(&t, &e0));
}

/// A run's summary against the scalar accumulator fed the run's own samples: the run tallies
/// its six error channels as the lanes of one pack (`sim::run::Tally`), and each must be the
/// bits of `IndexAccumulator` on that channel alone, the control indices those of the
/// outputs' accumulator; over a whole run of the continuous scenario (settling, peaks, the
/// high-pass filter) and over a run that falls.
#[test]
fn a_runs_indices_are_the_scalar_accumulators_bit_for_bit() {
    use std::path::Path;
    use twip::ismc::ControllerKind;
    use twip::scenario::Scenario;
    use twip::sim::{Sample, SimConfig, simulate};
    let text = twip::paper::EMBEDDED_DECOUPLED[1].1;
    // Table 4's plant at 1.8 × its parameters: the state feedback lets it fall.
    let fall = twip::paper::EMBEDDED_DECOUPLED[3]
        .1
        .replace("scale = 1.45", "scale = 1.8");
    let mut fell = 0;
    for (text, kind) in [
        (text, ControllerKind::Ismc),
        (text, ControllerKind::StateFeedback),
        (fall.as_str(), ControllerKind::StateFeedback),
    ] {
        let s = Scenario::from_toml(text, Path::new("indices.toml")).expect("scenario");
        let cl = s.closed_loop(kind).expect("loop");
        let config = SimConfig::new(s.sim.dt, 20.0, s.sim.x0).expect("config");
        let mut samples: Vec<Sample> = Vec::new();
        let summary = simulate(&cl, &config, &mut samples).expect("run");
        fell += usize::from(matches!(summary.outcome, twip::sim::Outcome::Fell { .. }));
        let (mut outputs, mut estimation) =
            (IndexAccumulator::<3>::new(), IndexAccumulator::<3>::new());
        for p in &samples {
            let (x, xhat) = (p.x, p.xhat);
            outputs.push(p.t, &[-x[0], -x[2], -x[4]], &[p.u[0], p.u[1]]);
            estimation.push(
                p.t,
                &[x[1] - xhat[1], x[3] - xhat[3], x[5] - xhat[5]],
                &[0.0, 0.0],
            );
        }
        let (want, control) = outputs.finish();
        let bits = |e: &twip::indices::ErrorIndices| {
            [
                e.itse,
                e.itae,
                e.ise,
                e.iae,
                e.peak,
                e.settling_time.unwrap_or(-1.0),
            ]
            .map(f64::to_bits)
        };
        for i in 0..3 {
            assert_eq!(
                bits(&summary.outputs[i]),
                bits(&want[i]),
                "{kind:?} output {i}"
            );
            let est = summary.estimation.expect("estimation indices");
            assert_eq!(
                bits(&est[i]),
                bits(&estimation.finish().0[i]),
                "{kind:?} estimate {i}"
            );
        }
        let c = |c: &twip::indices::ControlIndices| {
            [
                c.peak_torque,
                c.effort,
                c.chattering,
                c.hf_share.unwrap_or(-1.0),
            ]
            .map(f64::to_bits)
        };
        assert_eq!(c(&summary.control), c(&control), "{kind:?} control");
        assert!(samples.len() > 100);
    }
    assert_eq!(fell, 1, "the third run falls");
}
