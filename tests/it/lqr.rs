//! The LQR baseline on the TWIP: the Riccati solution checked against its residual, against an
//! independent Newton–Kleinman iteration, and for optimality against the placed gain.

use nalgebra::DMatrix;
use twip::design::{Design, DesignSpec};
use twip::lqr::lqr;

fn lyapunov(ak: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
    // Akᵀ·X + X·Ak = −C by vectorisation.
    let n = ak.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let op = eye.kronecker(&ak.transpose()) + ak.transpose().kronecker(&eye);
    let x = op
        .lu()
        .solve(&DMatrix::from_column_slice(n * n, 1, (-c).as_slice()))
        .expect("solvable");
    DMatrix::from_column_slice(n, n, x.as_slice())
}

#[test]
fn twip_lqr_is_the_riccati_solution_and_optimal() {
    let design = Design::new(DesignSpec::default()).expect("paper design");
    let (a, b) = (design.linear.a_dyn(), design.linear.b_dyn());
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        100.0, 1.0, 100.0, 1.0, 100.0, 1.0,
    ]));
    let r = DMatrix::<f64>::identity(2, 2);
    let sol = lqr(&a, &b, &q, &r).expect("solvable");
    println!(
        "K_lqr = {}residual {:.1e}, {} sign iterations, {} Newton steps",
        sol.k, sol.residual, sol.sign_iterations, sol.newton_steps
    );
    assert!(sol.residual < 1e-12);
    assert!((&sol.p - sol.p.transpose()).amax() < 1e-9);
    assert!(sol.closed_loop_poles.iter().all(|p| p.re < 0.0));

    // Independent: Newton–Kleinman from the (stabilising) paper gain, to convergence.
    let mut k = DMatrix::from_column_slice(2, 6, design.feedback.k.as_slice());
    let mut p = DMatrix::zeros(6, 6);
    for _ in 0..30 {
        let ak = &a - &b * &k;
        p = lyapunov(&ak, &(&q + k.transpose() * &r * &k));
        k = r.clone().try_inverse().expect("R invertible") * b.transpose() * &p;
    }
    let diff = (&p - &sol.p).amax() / p.amax();
    println!("sign function vs Newton–Kleinman from K_paper: relative difference {diff:.1e}");
    assert!(diff < 1e-9);

    // Optimality: the LQR cost x0ᵀ·P·x0 is below that of the placed gain K.
    let kp = DMatrix::from_column_slice(2, 6, design.feedback.k.as_slice());
    let p_placed = lyapunov(&(&a - &b * &kp), &(&q + kp.transpose() * &r * &kp));
    let x0 = nalgebra::DVector::from_vec(vec![0.1, 0.0, 0.2, 0.0, 0.3, 0.0]);
    let (j_lqr, j_placed) = (
        (x0.transpose() * &sol.p * &x0)[0],
        (x0.transpose() * &p_placed * &x0)[0],
    );
    println!("cost from the paper's x0: LQR {j_lqr:.4}, placed K {j_placed:.4}");
    assert!(j_lqr < j_placed);
}

#[test]
fn lqr_controller_runs_in_a_scenario() {
    let text = twip::paper::EMBEDDED_DECOUPLED[1].1.replace(
        "controllers = [\"ismc\", \"state_feedback\"]",
        "controllers = [\"ismc\", \"lqr\"]",
    );
    let s =
        twip::scenario::Scenario::from_toml(&text, std::path::Path::new("c.toml")).expect("valid");
    let lqr = s
        .design
        .lqr
        .as_ref()
        .expect("weights default to the identity");
    assert!(lqr.residual < 1e-12);
    let run = s
        .run(twip::ismc::ControllerKind::Lqr, &mut ())
        .expect("runs");
    println!(
        "continuous disturbance, LQR with Q = I, R = I: {} ITSE x1 {:.4}",
        run.outcome, run.outputs[0].itse
    );
    assert!(run.outcome.completed());
    // Bad weights are scenario errors naming the key.
    let bad = text.clone() + "\n[lqr]\nq = [1.0, 1.0]\n";
    let err = twip::scenario::Scenario::from_toml(&bad, std::path::Path::new("c.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("lqr.q"), "{err}");
    let neg = text + "\n[lqr]\nr = [1.0, -1.0]\n";
    let err = twip::scenario::Scenario::from_toml(&neg, std::path::Path::new("c.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("positive definite"), "{err}");
}
