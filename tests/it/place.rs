//! Robust MIMO pole placement against the textbook cases and random systems.

use nalgebra::{Complex, DMatrix};
use proptest::prelude::*;
use twip::place::{PlaceMethod, PlaceOptions, Placement, place, place_with};

fn c(re: f64, im: f64) -> Complex<f64> {
    Complex::new(re, im)
}

/// KNV (1985) §4 example 1, also the example of SciPy's `place_poles` documentation.
fn knv_example() -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            1.380, -0.2077, 6.715, -5.676, -0.5814, -4.290, 0.0, 0.6750, 1.067, 4.273, -6.654,
            5.893, 0.0480, 4.273, 1.343, -2.104,
        ],
    );
    let b = DMatrix::from_row_slice(4, 2, &[0.0, 5.679, 1.136, 1.136, 0.0, 0.0, -3.146, 0.0]);
    (a, b)
}

fn cond(m: &DMatrix<f64>) -> f64 {
    let sv = m.clone().singular_values();
    sv.max() / sv.min()
}

fn report(name: &str, p: &Placement) {
    println!(
        "{name}: pole error {:.1e}, cond(X) {:.4}, |det X| {:.4}, {} sweeps, converged {}",
        p.pole_error, p.cond_x, p.det_x, p.iterations, p.converged
    );
}

#[test]
fn knv_example_real_poles() {
    let (a, b) = knv_example();
    let poles = [-0.2, -0.5, -5.0566, -8.6659].map(|p| c(p, 0.0));
    // SciPy's YT after 100 forced iterations (its documentation prints X):
    let scipy_x = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.52072442,
            -0.08409372,
            -0.56847937,
            0.74823657,
            -0.04977751,
            -0.80872954,
            0.13566234,
            -0.29322906,
            -0.82266932,
            -0.19168026,
            -0.56348322,
            -0.43815060,
            0.22267347,
            0.54967577,
            -0.58387806,
            -0.40271926,
        ],
    );
    let reference_cond = cond(&scipy_x);
    let reference_det = scipy_x.clone().determinant().abs();
    for method in [PlaceMethod::TitsYang, PlaceMethod::Knv0] {
        let opts = PlaceOptions {
            method,
            ..PlaceOptions::default()
        };
        let p = place_with(&a, &b, &poles, &opts).expect("placeable");
        report(&format!("{method:?}"), &p);
        println!(
            "  SciPy YT (100 sweeps): cond(X) {reference_cond:.4}, |det X| {reference_det:.4}"
        );
        assert!(p.pole_error < 1e-8);
        // Tits–Yang converges in a few sweeps; KNV0 creeps (SciPy's default rtol is 1e-3).
        assert!(p.converged || method == PlaceMethod::Knv0);
        assert!(
            p.cond_x <= reference_cond * 1.001,
            "{} vs {reference_cond}",
            p.cond_x
        );
    }
    // SciPy's KNV0 gain (documentation) places the same poles; ours is at least as robust.
    let scipy_knv0 = DMatrix::from_row_slice(
        2,
        4,
        &[
            0.20071427,
            -0.96665799,
            0.24066128,
            -0.10279785,
            0.50587268,
            0.57779091,
            0.51795763,
            -0.41991442,
        ],
    );
    let eig = twip::lti::eigenvalues(&(&a - &b * &scipy_knv0)).expect("eig");
    assert!(twip::place::pole_mismatch(&poles, &eig) < 1e-6);
}

#[test]
fn knv_example_complex_poles() {
    // python-control's test of `place`.
    let (a, b) = knv_example();
    let poles = [
        c(-0.5, 1.0),
        c(-0.5, -1.0),
        c(-5.0566, 0.0),
        c(-8.6659, 0.0),
    ];
    let p = place(&a, &b, &poles).expect("placeable");
    report("complex", &p);
    assert!(p.pole_error < 1e-8);
}

#[test]
fn scipy_complex_example() {
    // The complex example of SciPy's documentation.
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0,
            7.0 / 3.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            7.0 / 9.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
    );
    let b = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    let poles = [
        c(-1.0, 0.0),
        c(-1.0 / 3.0, 0.0),
        c(-2.0 / 3.0, -1.0 / 3.0),
        c(-2.0 / 3.0, 1.0 / 3.0),
    ];
    let p = place(&a, &b, &poles).expect("placeable");
    report("scipy complex", &p);
    assert!(p.pole_error < 1e-8);
}

#[test]
fn single_input_gives_the_unique_gain() {
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, -1.0, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let poles = [c(-2.0, 0.0), c(-5.0, 0.0)];
    let p = place(&a, &b, &poles).expect("placeable");
    let k = twip::place::place_single_input(&a, &b, &poles).expect("placeable");
    println!("K = {} (Ackermann {k})", p.gain);
    assert!((&p.gain - k).amax() < 1e-9);
}

#[test]
fn full_rank_b_and_repeated_poles() {
    let (a, _) = knv_example();
    let b = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0, 5.679, 1.0, 2.0, 1.136, 1.136, 3.0, 4.0, 0.0, 0.0, 5.0, 6.0, -3.146, 0.0, 7.0, 8.0,
        ],
    );
    let poles = [c(-0.2, 0.0), c(-0.5, 0.0), c(-1.0, 2.0), c(-1.0, -2.0)];
    let p = place(&a, &b, &poles).expect("placeable");
    report("rank(B) = n", &p);
    assert!(p.pole_error < 1e-8 && (p.cond_x - 1.0).abs() < 1e-9);
    // A pole repeated rank(B) = 2 times.
    let (a, b) = knv_example();
    let rep = [c(-2.0, 0.0), c(-2.0, 0.0), c(-3.0, 0.0), c(-3.0, 0.0)];
    let p = place(&a, &b, &rep).expect("repeats up to rank(B) are placeable");
    report("repeated", &p);
    assert!(p.pole_error < 1e-6, "{}", p.pole_error);
}

#[test]
fn refusals() {
    let (a, b) = knv_example();
    let err = |poles: &[Complex<f64>], a: &DMatrix<f64>, b: &DMatrix<f64>| {
        place(a, b, poles).unwrap_err().to_string()
    };
    let three = [c(-1.0, 0.0); 3];
    assert!(
        err(&[three[0], three[1], three[2], c(-2.0, 0.0)], &a, &b)
            .contains("more than rank(B) = 2")
    );
    assert!(
        err(
            &[c(-1.0, 1.0), c(-2.0, 0.0), c(-3.0, 0.0), c(-4.0, 0.0)],
            &a,
            &b
        )
        .contains("conjugate")
    );
    assert!(err(&three, &a, &b).contains("3 poles"));
    let mut nan = a.clone();
    nan[(0, 0)] = f64::NAN;
    assert!(
        err(
            &[c(-1.0, 0.0), c(-2.0, 0.0), c(-3.0, 0.0), c(-4.0, 0.0)],
            &nan,
            &b
        )
        .contains("non-finite")
    );
    // Uncontrollable: a decoupled mode.
    let a2 = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0]);
    let b2 = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let msg = err(&[c(-1.0, 0.0), c(-2.0, 0.0), c(-3.0, 0.0)], &a2, &b2);
    assert!(msg.contains("controllability rank 2"), "{msg}");
    assert!(place(&a, &DMatrix::zeros(3, 2), &[c(-1.0, 0.0); 4]).is_err());
}

fn system(n: usize, m: usize, seed: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_fn(n, n, |i, j| {
        seed[(i * n + j) % seed.len()] * if (i + j) % 3 == 0 { 2.0 } else { 1.0 }
    });
    let b = DMatrix::from_fn(n, m, |i, j| seed[(7 * i + 3 * j + 11) % seed.len()]);
    (a, b)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(2026), ..ProptestConfig::default() })]

    #[test]
    fn random_controllable_systems(
        n in 2usize..=12,
        m_frac in 0.0f64..1.0,
        seed in proptest::collection::vec(-2.0f64..2.0, 97),
        poles in proptest::collection::vec((-4.0f64..0.0, 0.1f64..3.0, proptest::bool::ANY), 12),
    ) {
        let m = 1 + ((n - 1) as f64 * m_frac) as usize;
        let (a, b) = system(n, m, &seed);
        prop_assume!(twip::lti::controllability_rank(&a, &b).expect("rank") == n);
        // Real poles, and complex pairs where the flag says so and room remains.
        let mut p = Vec::new();
        for (k, &(jitter, im, pair)) in poles.iter().enumerate() {
            if p.len() == n { break; }
            // Distinct real parts: −0.5 − 0.5·k − jitter/10.
            let re = -0.5 - 0.5 * k as f64 + jitter / 10.0;
            if pair && p.len() + 2 <= n {
                p.push(c(re, im));
                p.push(c(re, -im));
            } else {
                p.push(c(re, 0.0));
            }
        }
        let placed = place(&a, &b, &p).expect("placeable");
        println!("n {n:2} m {m:2}: pole error {:.1e}, cond(X) {:.1e}, sweeps {}", placed.pole_error, placed.cond_x, placed.iterations);
        // With m ≥ 2 the iteration keeps X well conditioned and the poles land to 1e-8. With one
        // input the gain is unique and so is X, however ill-conditioned; there a backward error
        // ε·‖A − BK‖ moves a pole by up to cond(X)·ε·‖A − BK‖ (Bauer–Fike), which is the bound.
        let acl = &a - &b * &placed.gain;
        let bound = if m >= 2 { 1e-8 } else { 1e-8_f64.max(1e3 * f64::EPSILON * placed.cond_x * acl.norm()) };
        prop_assert!(placed.pole_error <= bound, "n {n} m {m}: error {:e} > {bound:e}, cond {:e}", placed.pole_error, placed.cond_x);
    }
}

/// SciPy's large `place_poles` cases (`test_complex`): an 11×11 A of ones off the diagonal
/// with a 6×6 block of large integers, an 11×10 B of ones with a zero diagonal and a 6×5
/// block, and their leading 10×10 / 10×9 parts.
fn scipy_big_system() -> (DMatrix<f64>, DMatrix<f64>) {
    let a6 = [
        -2148.0, -2902.0, -2267.0, -598.0, -1722.0, -1829.0, -165.0, -283.0, -2546.0, -167.0,
        -754.0, -2285.0, -543.0, -1700.0, -584.0, -2978.0, -925.0, -1300.0, -1583.0, -984.0,
        -386.0, -2650.0, -764.0, -897.0, -517.0, -1598.0, 2.0, -1709.0, -291.0, -338.0, -153.0,
        -1804.0, -1106.0, -1168.0, -867.0, -2297.0,
    ];
    let b65 = [
        -108.0, -374.0, -524.0, -1285.0, -1232.0, -161.0, -1204.0, -672.0, -637.0, -15.0, -483.0,
        -23.0, -931.0, -780.0, -1245.0, -1129.0, -1290.0, -1502.0, -952.0, -1374.0, -62.0, -964.0,
        -930.0, -939.0, -792.0, -756.0, -1437.0, -491.0, -1543.0, -686.0,
    ];
    let mut a = DMatrix::from_fn(11, 11, |i, j| if i == j { 0.0 } else { 1.0 });
    let mut b = DMatrix::from_fn(11, 10, |i, j| if i == j { 0.0 } else { 1.0 });
    a.view_mut((0, 0), (6, 6))
        .copy_from(&DMatrix::from_row_slice(6, 6, &a6));
    b.view_mut((0, 0), (6, 5))
        .copy_from(&DMatrix::from_row_slice(6, 5, &b65));
    (a, b)
}

#[test]
fn scipy_big_systems_are_controllable_and_placed() {
    let (a11, b11) = scipy_big_system();
    let a10 = a11.view((0, 0), (10, 10)).into_owned();
    let b10 = b11.view((0, 0), (10, 9)).into_owned();
    let real = |v: &[f64]| v.iter().map(|&re| c(re, 0.0)).collect::<Vec<_>>();
    type Case<'a> = (
        &'a str,
        &'a DMatrix<f64>,
        &'a DMatrix<f64>,
        Vec<Complex<f64>>,
    );
    let cases: [Case<'_>; 3] = [
        (
            "11×11, B 11×10, mixed poles",
            &a11,
            &b11,
            vec![
                c(-10.0, 0.0),
                c(-20.0, 0.0),
                c(-30.0, 0.0),
                c(40.0, 0.0),
                c(50.0, 0.0),
                c(60.0, 0.0),
                c(70.0, 0.0),
                c(-20.0, -5.0),
                c(-20.0, 5.0),
                c(5.0, 3.0),
                c(5.0, -3.0),
            ],
        ),
        (
            "10×10, B 10×9, real poles",
            &a10,
            &b10,
            real(&[
                -10.0, -20.0, -30.0, -40.0, -50.0, -60.0, -70.0, -80.0, -90.0, -100.0,
            ]),
        ),
        (
            "10×10, B 10×9, complex poles",
            &a10,
            &b10,
            (1..=5)
                .flat_map(|k| {
                    let v = -10.0 * k as f64;
                    [c(v, -v), c(v, v)]
                })
                .collect(),
        ),
    ];
    for (name, a, b, poles) in cases {
        let n = a.nrows();
        // The Krylov matrix [B, AB, …] of these pairs has singular values over ~40 decades, so
        // its numerical rank says "uncontrollable"; the staircase reduction does not.
        let krylov = twip::lti::rank(
            &twip::lti::controllability_matrix(a, b).expect("shapes"),
            twip::lti::RANK_RTOL,
        );
        let staircase = twip::lti::controllability_rank(a, b).expect("shapes");
        println!("{name}: Krylov-matrix rank {krylov}, staircase rank {staircase} of {n}");
        assert_eq!(staircase, n, "{name}");
        let placed = place(a, b, &poles).unwrap_or_else(|e| panic!("{name}: {e}"));
        let eig = twip::lti::eigenvalues(&(a - b * &placed.gain)).expect("eig");
        let err = twip::place::pole_mismatch(&poles, &eig);
        println!("{name}: placed, relative pole error {err:.1e}");
        assert!(err < 1e-6, "{name}: {err}");
    }
}

#[test]
fn staircase_finds_an_uncontrollable_mode_and_its_dimension() {
    // Two decoupled chains, the second unreached by B: controllable dimension 3 of 5, whatever
    // orthogonal change of coordinates hides the structure.
    let mut a = DMatrix::<f64>::zeros(5, 5);
    a[(0, 1)] = 1.0;
    a[(1, 2)] = 1.0;
    a[(3, 4)] = 1.0;
    a[(4, 3)] = -2.0;
    let mut b = DMatrix::<f64>::zeros(5, 1);
    b[(2, 0)] = 1.0;
    let q = DMatrix::from_fn(5, 5, |i, j| {
        ((i * 7 + j * 3) % 5) as f64 + 0.5 * (i == j) as u8 as f64
    })
    .qr()
    .q();
    let (ah, bh) = (q.transpose() * &a * &q, q.transpose() * &b);
    for (name, a, b) in [("plain", &a, &b), ("rotated", &ah, &bh)] {
        let r = twip::lti::controllability_rank(a, b).expect("shapes");
        println!("{name}: controllable dimension {r} of 5");
        assert_eq!(r, 3, "{name}");
        // The dual: the pair is observable from C = Bᵀ only in the same three directions.
        let o = twip::lti::observability_rank(&a.transpose(), &b.transpose()).expect("shapes");
        assert_eq!(o, 3, "{name}");
    }
    let poles: Vec<Complex<f64>> = (1..=5).map(|k| c(-(k as f64), 0.0)).collect();
    let err = place(&a, &b, &poles).expect_err("uncontrollable");
    println!("refused: {err}");
    assert!(err.to_string().contains("3 < 5"), "{err}");
}
