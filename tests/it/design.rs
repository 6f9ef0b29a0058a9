//! The linear design: K of docs/reproduction.md §2, eig(A − B·K), the observer (§5) and the ISMC's
//! sliding surface (§4).

use nalgebra::{Complex, Matrix2x6, SVector, Vector2};
use twip::design::{Design, DesignSpec, GainMethod, paper_poles};
use twip::model::State;
use twip::place::pole_mismatch;

const K_PRINTED: [[f64; 6]; 2] = [
    [
        -11.603467, -19.565606, -63.115812, -14.221999, -5.433220, -3.524251,
    ],
    [
        -11.603467, -19.565606, -63.115812, -14.221999, 5.433220, 3.524251,
    ],
];

fn paper() -> Design {
    Design::new(DesignSpec::default()).expect("the paper's design")
}

#[test]
fn decoupled_gain_equals_the_printed_k() {
    let d = paper();
    println!("K = {}", d.feedback.k);
    for (i, row) in K_PRINTED.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            assert!(
                (d.feedback.k[(i, j)] - v).abs() <= 1e-6,
                "K[{i}][{j}] = {} vs {v}",
                d.feedback.k[(i, j)]
            );
        }
    }
}

#[test]
fn closed_loop_poles_are_the_requested_ones() {
    let d = paper();
    let err = pole_mismatch(&paper_poles(), &d.feedback.achieved);
    println!(
        "eig(A − BK) = {:?}; relative mismatch {err:e}",
        d.feedback.achieved
    );
    assert!(err < 1e-9);
}

#[test]
fn other_pole_sets_and_the_printed_b4_sign_are_placed_too() {
    let c = |re, im| Complex::new(re, im);
    let spec = DesignSpec {
        poles: vec![
            c(-2.0, 1.0),
            c(-2.0, -1.0),
            c(-7.0, 0.0),
            c(-5.0, 0.0),
            c(-1.0, 0.0),
            c(-4.0, 0.0),
        ],
        method: GainMethod::Decoupled {
            yaw_poles: [c(-1.0, 0.0), c(-4.0, 0.0)],
        },
        b4_sign: twip::model::B4Sign::AsPrinted,
        ..DesignSpec::default()
    };
    let d = Design::new(spec.clone()).expect("placeable");
    assert!(pole_mismatch(&spec.poles, &d.feedback.achieved) < 1e-9);
}

#[test]
fn unplaceable_designs_are_errors() {
    let c = |re, im| Complex::new(re, im);
    let mut spec = DesignSpec::default();
    spec.poles[2] = c(-3.0, 0.7); // its conjugate is −3 − 0.5i
    let err = Design::new(spec).unwrap_err().to_string();
    assert!(err.contains("conjugate"), "{err}");
    let spec = DesignSpec {
        method: GainMethod::Decoupled {
            yaw_poles: [c(-9.0, 0.0), c(-8.0, 0.0)],
        },
        ..DesignSpec::default()
    };
    let err = Design::new(spec).unwrap_err().to_string();
    assert!(err.contains("not both among the poles"), "{err}");
}

#[test]
fn unstable_requested_poles_are_refused_unless_allowed() {
    let c = |re, im| Complex::new(re, im);
    for (what, edit) in [("poles", 0usize), ("observer_poles", 1usize)] {
        let mut spec = DesignSpec {
            method: GainMethod::Robust,
            ..DesignSpec::default()
        };
        if edit == 0 {
            spec.poles[0] = c(1.0, 0.0);
        } else {
            spec.observer_poles[2] = c(0.0, 0.0);
        }
        let err = Design::new(spec.clone()).expect_err("an unstable pole");
        println!("{what}: {err}");
        let msg = err.to_string();
        assert!(msg.contains(what) && msg.contains("Re ≥ 0"), "{msg}");
        assert!(msg.contains("allow_unstable"), "{msg}");
        spec.allow_unstable = true;
        let d = Design::new(spec).expect("allowed explicitly");
        if edit == 0 {
            assert!(
                d.feedback
                    .achieved
                    .iter()
                    .any(|p| (p.re - 1.0).abs() < 1e-6)
            );
        }
    }
}

#[test]
fn explicit_gains_are_checked_for_stability() {
    let unstable = DesignSpec {
        method: GainMethod::Explicit {
            gain: Matrix2x6::zeros(),
            allow_unstable: false,
        },
        ..DesignSpec::default()
    };
    let err = Design::new(unstable).unwrap_err().to_string();
    assert!(
        err.contains("unstable") && err.contains("allow_unstable"),
        "{err}"
    );
    let allowed = DesignSpec {
        method: GainMethod::Explicit {
            gain: Matrix2x6::zeros(),
            allow_unstable: true,
        },
        ..DesignSpec::default()
    };
    let d = Design::new(allowed).expect("allowed");
    assert!(
        d.feedback
            .achieved
            .iter()
            .any(|p| (p.re - 5.226669).abs() < 1e-6)
    );
    let k = Matrix2x6::from_row_slice(&K_PRINTED.concat());
    let explicit = DesignSpec {
        method: GainMethod::Explicit {
            gain: k,
            allow_unstable: false,
        },
        ..DesignSpec::default()
    };
    let d = Design::new(explicit).expect("stable");
    assert!(pole_mismatch(&paper_poles(), &d.feedback.achieved) < 1e-6);
}

#[test]
fn observer_matrices_are_as_reproduction_md_says() {
    let d = paper();
    let o = &d.observer_design;
    println!("L1 = {}Aq = {}", o.l1, o.aq);
    // For this plant C1·A·F1 = 0 and C·A·F1 = I, so L1 = diag(20, 18, 16) and Aq = −L1.
    for (i, l) in [20.0, 18.0, 16.0].into_iter().enumerate() {
        for j in 0..3 {
            let expect = if i == j { l } else { 0.0 };
            assert!((o.l1[(i, j)] - expect).abs() < 1e-12);
            assert!((o.aq[(i, j)] + expect).abs() < 1e-12);
        }
    }
    // [F F1] = [C; C1]⁻¹: C·F = I, C1·F1 = I, C·F1 = 0, C1·F = 0 (Eq. 57).
    let c = d.linear.c_dyn();
    let c1 = nalgebra::DMatrix::from_column_slice(3, 6, twip::observer::twip_c1().as_slice());
    let id = nalgebra::DMatrix::<f64>::identity(3, 3);
    assert!((&c * &o.f - &id).amax() < 1e-14 && (&c1 * &o.f1 - &id).amax() < 1e-14);
    assert!((&c * &o.f1).amax() < 1e-14 && (&c1 * &o.f).amax() < 1e-14);
}

/// Linear plant ẋ = A·x + B·u under u = −K·x̂ with the reduced-order observer: the estimation
/// error q − q̂ must decay as exp(Aq·t), i.e. each component at its observer pole's rate.
#[test]
fn observer_error_decays_at_the_observer_poles_rate() {
    type S9 = SVector<f64, 9>;
    let d = paper();
    let (a, b, k, o) = (d.linear.a, d.linear.b, d.feedback.k, d.observer);
    let x0 = State::new(0.1, 0.4, 0.2, -0.3, 0.3, 0.5);
    let y0 = twip::sim::measure(&x0);
    let q0 = o.initial_state(&y0);
    let mut s = S9::zeros();
    s.fixed_rows_mut::<6>(0).copy_from(&x0);
    s.fixed_rows_mut::<3>(6).copy_from(&q0);
    let true_q = |x: &State| {
        // q = y1 − L1·y with y1 = (x2, x4, x6).
        nalgebra::Vector3::new(x[1], x[3], x[5]) - o.l1 * twip::sim::measure(x)
    };
    let e0 = true_q(&x0) - q0;
    let mut f = |_t: f64, s: &S9| {
        let x: State = s.fixed_rows::<6>(0).into_owned();
        let q = s.fixed_rows::<3>(6).into_owned();
        let y = twip::sim::measure(&x);
        let u = -(k * o.estimate(&q, &y));
        let mut ds = S9::zeros();
        ds.fixed_rows_mut::<6>(0).copy_from(&(a * x + b * u));
        ds.fixed_rows_mut::<3>(6).copy_from(&o.deriv(&q, &u, &y));
        ds
    };
    let dt = 1e-3;
    for k in 0..200 {
        s = twip::rk4::rk4_step(&mut f, k as f64 * dt, &s, dt);
    }
    let x: State = s.fixed_rows::<6>(0).into_owned();
    let e = true_q(&x) - s.fixed_rows::<3>(6).into_owned();
    for (i, rate) in [20.0, 18.0, 16.0].into_iter().enumerate() {
        let expect = e0[i] * (-rate * 0.2f64).exp();
        println!(
            "e{i}(0.2 s) = {:e}, e{i}(0)·exp(−{rate}·0.2) = {expect:e}",
            e[i]
        );
        assert!(
            (e[i] - expect).abs() <= 1e-6 * e0[i].abs(),
            "{} vs {expect}",
            e[i]
        );
    }
}

#[test]
fn sliding_variable_starts_at_zero() {
    let d = paper();
    let cl = twip::sim::ClosedLoop::from_design(
        &d,
        twip::ismc::ControllerKind::Ismc,
        twip::variation::PlantSchedule::fixed(d.spec.params, d.spec.b4_sign).expect("valid"),
        twip::disturbance::Disturbance::none(),
        twip::sim::ObserverInput::Applied,
    )
    .expect("no LQR needed");
    let s0 = cl.initial_state(&State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0));
    let (_, sample) = cl.eval(0.0, &s0);
    println!("s(0) = {}", sample.s.transpose());
    assert!(sample.s.amax() < 1e-15);
    // G·B = I for the left pseudo-inverse.
    let gb = d.ismc.g() * d.linear.b;
    assert!((gb - nalgebra::Matrix2::identity()).amax() < 1e-12);
    // And s is not trivially zero: off the initial state it moves.
    let mut s1 = s0;
    s1[0] += 0.05;
    assert!(cl.eval(0.0, &s1).1.s != Vector2::zeros());
}

#[test]
fn observer_placement_by_the_dual_problem_matches_for_the_twip() {
    let text = twip::paper::EMBEDDED_DECOUPLED[0].1;
    let auto =
        twip::scenario::Scenario::from_toml(text, std::path::Path::new("a.toml")).expect("valid");
    let dual_text = text.replace(
        "observer_placement = \"auto\"",
        "observer_placement = \"robust_dual\"",
    );
    assert_ne!(dual_text, text);
    let dual = twip::scenario::Scenario::from_toml(&dual_text, std::path::Path::new("d.toml"))
        .expect("valid");
    let diff = (auto.design.observer.l1 - dual.design.observer.l1).amax();
    println!("L1 direct vs dual placement: max difference {diff:e}");
    assert!(diff < 1e-9);
    let bad = text.replace(
        "observer_placement = \"auto\"",
        "observer_placement = \"magic\"",
    );
    let err = twip::scenario::Scenario::from_toml(&bad, std::path::Path::new("b.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("robust_dual"), "{err}");
}
