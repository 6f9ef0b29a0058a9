//! The library never panics on user input: random scenario text, random values for every key,
//! random matrices and poles, and wild initial states all give a value (a result or an error).

use std::path::Path;

use nalgebra::{Complex, DMatrix};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use crate::common::edited;
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;

const KEYS: [&str; 14] = [
    "m_b = 45.0",
    "r = 0.2032",
    "g = 9.81",
    "mu = 2.0",
    "k = 3.0",
    "delta = 0.1 ",
    "dt = 0.001",
    "t_end = 50.0",
    "observer_poles = [-20.0, -18.0, -16.0]",
    "x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]",
    "amplitude = 0.3",
    "frequency = 1.0",
    "phase = 0.0",
    "poles = [-6.0, -4.5, [-3.0, 0.5], [-3.0, -0.5], [-1.5, 0.25], [-1.5, -0.25]]",
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => Just("nan".to_string()),
        1 => Just("inf".to_string()),
        1 => Just("-inf".to_string()),
        1 => Just("0.0".to_string()),
        1 => Just("\"text\"".to_string()),
        1 => Just("[]".to_string()),
        1 => Just("[1.0, [2.0, 3.0]]".to_string()),
        1 => (-1e6f64..1e6).prop_map(|v| format!("{v:?}")),
        // The key's own value scaled by a factor: mostly valid, so that the run is reached.
        4 => (0.5f64..2.0).prop_map(|f| format!("scale:{f}")),
    ]
}

/// `text` with every number in it multiplied by `factor` (the brackets and commas kept).
fn scaled(text: &str, factor: f64) -> String {
    let mut out = String::new();
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        if !number.is_empty() {
            match number.parse::<f64>() {
                Ok(v) => out.push_str(&format!("{:?}", v * factor)),
                Err(_) => out.push_str(number),
            }
            number.clear();
        }
    };
    for c in text.chars() {
        if c.is_ascii_digit() || matches!(c, '-' | '.' | 'e') {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
}

/// Runs `property` on `cases` values of `strategy` (a fixed seed) and returns how many of
/// them reached its assertion (`Ok(true)`), so that a test can require a share: a property
/// whose every case is refused before its assertion proves nothing.
fn reached<S: Strategy>(
    cases: u32,
    strategy: S,
    property: impl Fn(S::Value) -> Result<bool, TestCaseError>,
) -> usize {
    let config = ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(7),
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    let count = std::sync::atomic::AtomicUsize::new(0);
    proptest::test_runner::TestRunner::new(config)
        .run(&strategy, |v| {
            if property(v)? {
                count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    count.into_inner()
}

#[test]
fn any_value_for_any_key_is_an_answer() {
    let n = reached(200, (0..KEYS.len(), value()), |(key, v)| {
        let base = twip::paper::EMBEDDED_DECOUPLED[1].1;
        let (name, own) = KEYS[key].split_once('=').unwrap_or((KEYS[key], ""));
        let name = name.trim().to_string();
        let v = match v.strip_prefix("scale:") {
            Some(f) => scaled(own.trim(), f.parse().unwrap_or(1.0)),
            None => v,
        };
        let text = edited(base, KEYS[key].trim(), &format!("{name} = {v}"));
        // Short runs, unless the horizon is the key under test.
        let text = if name == "t_end" {
            text
        } else {
            edited(&text, "t_end = 50.0", "t_end = 0.5")
        };
        // A scenario that validates runs to an outcome with finite samples.
        match Scenario::from_toml(&text, Path::new("p.toml")) {
            Ok(s) if s.sim.steps <= 2_000 => {
                let mut trace = Vec::new();
                let run = s
                    .run(ControllerKind::Ismc, &mut trace)
                    .expect("no recorder error");
                prop_assert!(
                    trace.iter().all(|x| x.x.iter().all(|v| v.is_finite())),
                    "{}",
                    run.outcome
                );
                Ok(true)
            }
            _ => Ok(false),
        }
    });
    println!("{n} of 200 random key values validated and ran to an outcome");
    assert!(n >= 40, "only {n} of 200 cases reached the run");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn random_text_is_an_answer(text in "[\\[\\]a-z_=.0-9 \"\n#-]{0,200}") {
        let _ = Scenario::from_toml(&text, Path::new("r.toml"));
    }

    #[test]
    fn wild_initial_states_end_in_an_outcome(x in proptest::collection::vec(-50.0f64..50.0, 6)) {
        let text = edited(twip::paper::EMBEDDED_DECOUPLED[0].1, "t_end = 50.0", "t_end = 2.0");
        let text = edited(&text, "x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]", &format!("x0 = {x:?}"));
        let s = Scenario::from_toml(&text, Path::new("w.toml")).expect("finite x0 is valid");
        let mut trace = Vec::new();
        let _ = s.run(ControllerKind::StateFeedback, &mut trace).expect("runs");
        prop_assert!(trace.iter().all(|x| x.x.iter().chain(x.u.iter()).all(|v| v.is_finite())));
    }
}

#[test]
fn single_input_placement_answers_or_refuses() {
    let strategy = (
        1usize..6,
        proptest::collection::vec(-10.0f64..10.0, 42),
        proptest::collection::vec(-8.0f64..-0.1, 6),
    );
    let n = reached(200, strategy, |(n, entries, poles)| {
        let a = DMatrix::from_iterator(n, n, entries.iter().copied().take(n * n));
        let b = DMatrix::from_iterator(n, 1, entries.iter().copied().skip(36).take(n));
        let p: Vec<Complex<f64>> = poles
            .iter()
            .take(n)
            .map(|&re| Complex::new(re, 0.0))
            .collect();
        match twip::place::place_single_input(&a, &b, &p) {
            Ok(k) => {
                let eig = twip::lti::eigenvalues(&(&a - &b * k)).expect("eig");
                prop_assert!(twip::place::pole_mismatch(&p, &eig) <= twip::place::PLACEMENT_RTOL);
                Ok(true)
            }
            Err(_) => Ok(false),
        }
    });
    println!("{n} of 200 random single-input systems were placed and checked");
    assert!(n >= 100, "only {n} of 200 placements reached the check");
}

#[test]
fn degenerate_sizes_are_errors() {
    let empty = DMatrix::<f64>::zeros(0, 0);
    assert!(twip::place::place_single_input(&empty, &DMatrix::zeros(0, 1), &[]).is_err());
    let a = DMatrix::<f64>::identity(3, 3);
    let c = DMatrix::<f64>::zeros(0, 3);
    let c1 = DMatrix::<f64>::identity(3, 3);
    let p = [Complex::new(-1.0, 0.0); 3];
    // No outputs: nothing to observe with, and C1·A·F1 = I has its eigenvalues at +1, which
    // no gain can move. The design must refuse rather than return an observer.
    let no_outputs =
        twip::observer::ReducedOrderObserver::design(&a, &DMatrix::zeros(3, 1), &c, &c1, &p);
    println!("observer with no outputs: {:?}", no_outputs.as_ref().err());
    assert!(no_outputs.is_err());
    assert!(twip::lti::eigenvalues(&DMatrix::zeros(2, 3)).is_err());
}
