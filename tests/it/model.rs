//! Model checks of docs/reproduction.md §1: the linearisation's check values, the numeric Jacobian,
//! energy conservation and RK4's order, and the yaw symmetries.

use nalgebra::DMatrix;
use twip::linearize::{LinearTwip, numeric_linearisation};
use twip::lti::{controllability_rank, eigenvalues, observability_rank};
use twip::model::{B4Sign, Input, Plant, State, Twip, X1, X2, X3, X4, X5, X6};
use twip::params::Params;
use twip::rk4::rk4_step;

fn twip() -> Twip {
    Twip::new(Params::default(), B4Sign::Physical).expect("Table 1 is valid")
}

#[test]
fn linearisation_matches_the_check_values() {
    let lin = LinearTwip::at_upright(&twip());
    let a = &lin.a;
    let b = &lin.b;
    println!(
        "A[x2][x3] = {:.6} (check −3.321221), A[x4][x3] = {:.6} (check 27.318065)",
        a[(X2, X3)],
        a[(X4, X3)]
    );
    assert!((a[(X2, X3)] - -3.321221).abs() < 5e-7);
    assert!((a[(X4, X3)] - 27.318065).abs() < 5e-7);
    for (i, j) in [(X1, X2), (X3, X4), (X5, X6)] {
        assert_eq!(a[(i, j)], 1.0);
    }
    let nonzero = a.iter().filter(|v| **v != 0.0).count();
    assert_eq!(nonzero, 5, "A has exactly five non-zero entries");
    println!(
        "B[x2] = {:.6}, B[x4] = {:.6}, B[x6] = {:.6}",
        b[(X2, 0)],
        b[(X4, 0)],
        b[(X6, 0)]
    );
    for col in 0..2 {
        assert!((b[(X2, col)] - 0.187559).abs() < 5e-7);
        assert!((b[(X4, col)] - -0.732647).abs() < 5e-7);
    }
    assert!((b[(X6, 0)] - -0.851245).abs() < 5e-7);
    assert!((b[(X6, 1)] - 0.851245).abs() < 5e-7);
    for r in [X1, X3, X5] {
        assert_eq!(b.row(r).amax(), 0.0);
    }
}

#[test]
fn eigenvalues_are_plus_minus_5_2267_and_four_zeros() {
    let lin = LinearTwip::at_upright(&twip());
    let eig = eigenvalues(&lin.a_dyn()).expect("eig");
    println!("eig(A) = {eig:?} (paper: ±5.2267 and four zeros)");
    assert!((eig[0].re - -5.226669).abs() < 5e-7 && eig[0].im == 0.0);
    assert!((eig[5].re - 5.226669).abs() < 5e-7 && eig[5].im == 0.0);
    for e in &eig[1..5] {
        assert!(e.norm() < 1e-6, "{e}");
    }
}

#[test]
fn controllable_and_observable() {
    let lin = LinearTwip::at_upright(&twip());
    assert_eq!(
        controllability_rank(&lin.a_dyn(), &lin.b_dyn()).expect("rank"),
        6
    );
    assert_eq!(
        observability_rank(&lin.a_dyn(), &lin.c_dyn()).expect("rank"),
        6
    );
    // Measuring only x1 loses yaw: not observable.
    let c = DMatrix::from_row_slice(1, 6, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(observability_rank(&lin.a_dyn(), &c).expect("rank") < 6);
}

#[test]
fn numeric_jacobian_agrees_with_the_analytic_one() {
    for sign in [B4Sign::Physical, B4Sign::AsPrinted] {
        let plant = Twip::new(Params::default(), sign).expect("valid");
        let analytic = LinearTwip::at_upright(&plant);
        let numeric = numeric_linearisation(&plant, 1e-5).expect("equilibrium");
        let scale = analytic.a.amax().max(analytic.b.amax());
        let err = (numeric.a - analytic.a)
            .amax()
            .max((numeric.b - analytic.b).amax())
            / scale;
        println!("{sign:?}: max |J_num − J_analytic| / max|J| = {err:e}");
        assert!(err <= 1e-6, "{err}");
    }
}

#[test]
fn linearising_away_from_an_equilibrium_is_an_error() {
    let plant = twip();
    let x = State::new(0.0, 0.0, 0.3, 0.0, 0.0, 0.0);
    assert!(twip::linearize::numeric_jacobian(&plant, &x, &Input::zeros(), 1e-5).is_err());
}

fn integrate(plant: &Twip, x0: State, u: Input, dt: f64, t_end: f64) -> State {
    let steps = (t_end / dt).round() as usize;
    let mut f = |_t: f64, x: &State| plant.deriv(x, &u);
    let mut x = x0;
    for k in 0..steps {
        x = rk4_step(&mut f, k as f64 * dt, &x, dt);
    }
    x
}

#[test]
fn energy_is_conserved_without_torque() {
    let plant = twip();
    let x0 = State::new(0.0, 0.3, 0.2, 0.2, -0.1, 1.0);
    let e0 = plant.energy(&x0);
    let dt = 1e-3;
    let mut f = |_t: f64, x: &State| plant.deriv(x, &Input::zeros());
    let mut x = x0;
    let mut worst: f64 = 0.0;
    for k in 0..3000 {
        x = rk4_step(&mut f, k as f64 * dt, &x, dt);
        worst = worst.max((plant.energy(&x) - e0).abs());
    }
    println!("max |ΔE| over 3 s at dt = 1 ms: {worst:e} (check: < 1e-8); E0 = {e0}");
    assert!(worst < 1e-8, "{worst}");
    // The energy of a wrong model drifts: with b4 as printed the torque-free dynamics are the
    // same, so instead perturb a coefficient and see conservation fail.
    let q = Params {
        i1: 1.0,
        ..Params::default()
    };
    let other = Twip::new(q, B4Sign::Physical).expect("valid");
    let xe = integrate(&other, x0, Input::zeros(), dt, 3.0);
    assert!(
        (plant.energy(&xe) - e0).abs() > 1e-6,
        "energy must depend on the dynamics"
    );
}

#[test]
fn energy_drift_vanishes_at_least_at_rk4_order() {
    // A model whose energy were not conserved would drift by a fixed amount (ratio ≈ 1 per
    // halving); RK4 makes the drift of a conserved quantity fall at least 16-fold per halving.
    // Measured on this trajectory: ≈ 30–32 (the drift converges at fifth order here).
    let plant = twip();
    let x0 = State::new(0.0, 0.3, 0.2, 0.2, -0.1, 1.0);
    let e0 = plant.energy(&x0);
    let drift =
        |dt: f64| (plant.energy(&integrate(&plant, x0, Input::zeros(), dt, 3.0)) - e0).abs();
    let errs: Vec<f64> = [0.02, 0.01, 0.005].into_iter().map(drift).collect();
    let ratios = [errs[0] / errs[1], errs[1] / errs[2]];
    println!("|ΔE(3 s)| at dt = 20, 10, 5 ms: {errs:?}; ratios {ratios:.2?} (≥ 16 for RK4)");
    for r in ratios {
        assert!(r >= 16.0, "{r}");
    }
}

#[test]
fn rk4_global_error_falls_sixteen_fold_per_halving() {
    // The linearised closed loop ẋ = (A − B·K)·x has the exact solution exp((A − B·K)·t)·x0.
    let spec = twip::design::DesignSpec::default();
    let design = twip::design::Design::new(spec).expect("paper design");
    let acl = design.linear.a - design.linear.b * design.feedback.k;
    let x0 = State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0);
    let exact = (acl * 2.0).exp() * x0;
    let err = |dt: f64| {
        let mut f = |_t: f64, x: &State| acl * x;
        let mut x = x0;
        for k in 0..(2.0 / dt).round() as usize {
            x = rk4_step(&mut f, k as f64 * dt, &x, dt);
        }
        (x - exact).norm()
    };
    let errs: Vec<f64> = [0.04, 0.02, 0.01].into_iter().map(err).collect();
    let ratios = [errs[0] / errs[1], errs[1] / errs[2]];
    println!(
        "RK4 global error at t = 2 s, dt = 40, 20, 10 ms: {errs:?}; ratios {ratios:.2?} (≈ 16)"
    );
    for r in ratios {
        assert!((14.0..18.0).contains(&r), "{r}");
    }
}

#[test]
fn equal_wheel_torques_never_move_yaw() {
    let plant = twip();
    let x0 = State::new(0.1, -0.2, 0.4, 0.3, 0.0, 0.0);
    let x = integrate(&plant, x0, Input::new(1.5, 1.5), 1e-3, 2.0);
    println!(
        "after 2 s with T_L = T_R: x5 = {:e}, x6 = {:e}",
        x[X5], x[X6]
    );
    assert_eq!((x[X5], x[X6]), (0.0, 0.0));
    assert!(x[X1] != x0[X1] && x[X3] != x0[X3]);
}

#[test]
fn swapping_the_torques_mirrors_yaw() {
    let plant = twip();
    let x0 = State::new(0.1, 0.0, 0.2, 0.0, 0.0, 0.0);
    let mirrored0 = State::new(0.1, 0.0, 0.2, 0.0, -0.0, -0.0);
    let a = integrate(&plant, x0, Input::new(0.8, -0.3), 1e-3, 2.0);
    let b = integrate(&plant, mirrored0, Input::new(-0.3, 0.8), 1e-3, 2.0);
    println!("yaw {:.6} vs mirrored {:.6}", a[X5], b[X5]);
    assert!(a[X5].abs() > 1e-3);
    for i in [X1, X2, X3, X4] {
        assert_eq!(a[i], b[i], "state {i}");
    }
    assert_eq!(a[X5], -b[X5]);
    assert_eq!(a[X6], -b[X6]);
}

#[test]
fn pitch_of_zero_is_not_a_special_case() {
    // sin(x3)/x3·x3 is computed as sin(x3): tiny pitches give continuous accelerations.
    let plant = twip();
    let f = |p: f64| plant.deriv(&State::new(0.0, 0.1, p, 0.2, 0.0, 0.3), &Input::zeros());
    let (f0, fe) = (f(0.0), f(1e-12));
    assert!((f0 - fe).amax() < 1e-9 && f0.iter().all(|v| v.is_finite()));
    assert_eq!(f0[X4], 0.0);
}
