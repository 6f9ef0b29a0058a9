//! The library's fleet as the Python binding drives it (`Fleet::start_of`, `Fleet::step`), a
//! design's named matrices, the error kinds and the memory check.

use std::path::Path;

use twip::io::memory::check_fits;
use twip::model::Input;
use twip::scenario::Scenario;
use twip::study::fleet::Fleet;
use twip::{Error, ErrorKind};

use crate::common::shipped;

fn fleet(n: usize) -> Fleet {
    let s = Scenario::from_toml(&shipped("hardware.toml"), Path::new("hardware.toml"));
    Fleet::new(s.expect("shipped scenario"), n).expect("fleet")
}

fn kind(e: Error) -> ErrorKind {
    e.kind()
}

#[test]
fn start_of_checks_what_a_caller_passes_and_fills_the_scenarios_defaults() {
    let f = fleet(2);
    let x0 = [0.0, 0.0, 0.05, 0.0, 0.0, 0.0];
    let s = f.start_of(&x0, None, 7, None, None).expect("start");
    assert_eq!(s.factors, [1.0; 11]);
    assert_eq!((s.stream, s.delay, s.noise), (7, f.delay_steps, f.noise()));
    let e = f.start_of(&x0[..5], None, 0, None, None).unwrap_err();
    assert!(
        e.to_string().contains("x0") && e.to_string().contains("got 5"),
        "{e}"
    );
    let e = f.start_of(&[f64::NAN; 6], None, 0, None, None).unwrap_err();
    assert!(e.to_string().contains("finite"), "{e}");
    let e = f
        .start_of(&x0, Some(&[1.0; 10]), 0, None, None)
        .unwrap_err();
    assert!(e.to_string().contains("factors"), "{e}");
    assert_eq!(kind(e), ErrorKind::Argument);
    // A delay of two plant steps is two steps; one that is not whole steps of dt is refused.
    let two = f
        .start_of(&x0, None, 0, Some(2.0 * f.dt), None)
        .expect("delay");
    assert_eq!(two.delay, 2);
    assert!(f.start_of(&x0, None, 0, Some(0.5 * f.dt), None).is_err());
}

#[test]
fn step_is_advance_then_the_readings_and_refuses_a_bad_torque_before_moving() {
    let (mut a, mut b) = (fleet(3), fleet(3));
    for i in 0..3 {
        let x0 = [0.0, 0.0, 0.02 * (i as f64 + 1.0), 0.0, 0.0, 0.0];
        let s = a.start_of(&x0, None, i as u64, None, None).expect("start");
        a.reset(i, &s).expect("reset");
        b.reset(i, &s).expect("reset");
    }
    let torques = [0.5, -0.25, 1.0, 1.0, -2.0, 0.0];
    let snap = a.step(&torques, true).expect("step");
    b.advance(|i| Input::new(torques[2 * i], torques[2 * i + 1]));
    for i in 0..3 {
        let x = b.state(i);
        assert_eq!(&snap.x[6 * i..6 * i + 6], x.as_slice(), "robot {i}");
        assert_eq!(
            &snap.y[3 * i..3 * i + 3],
            b.read(i).as_slice(),
            "robot {i}'s reading"
        );
        assert_eq!(snap.fallen[i], x[2].abs() >= std::f64::consts::FRAC_PI_2);
        assert!(snap.finite[i]);
    }
    let before: Vec<f64> = (0..3)
        .flat_map(|i| a.state(i).iter().copied().collect::<Vec<_>>())
        .collect();
    let mut bad = torques;
    bad[3] = f64::NAN;
    let e = a.step(&bad, true).unwrap_err();
    assert!(e.to_string().contains("torques[1]"), "{e}");
    assert!(a.step(&torques[..4], true).is_err());
    let after: Vec<f64> = (0..3)
        .flat_map(|i| a.state(i).iter().copied().collect::<Vec<_>>())
        .collect();
    assert_eq!(before, after, "a refused step moved a robot");
    let quiet = a.step(&torques, false).expect("step");
    assert!(quiet.y.iter().all(|&y| y == 0.0));
}

#[test]
fn the_designs_matrices_are_named_as_the_binding_returns_them() {
    let s = Scenario::from_toml(&shipped("hardware.toml"), Path::new("hardware.toml"));
    let d = s.expect("scenario").design;
    let m = d.matrices();
    let names: Vec<&str> = m.iter().map(|(n, _)| *n).collect();
    let want = [
        "A", "B", "C", "K", "L1", "Aq", "Bq", "Lq", "Fy", "F1", "G", "GB_inv",
    ];
    assert_eq!(&names[..12], &want);
    let shape = |name: &str| {
        let rows = &m.iter().find(|(n, _)| *n == name).expect(name).1;
        (rows.len(), rows[0].len())
    };
    assert_eq!(
        (shape("A"), shape("B"), shape("C")),
        ((6, 6), (6, 2), (3, 6))
    );
    assert_eq!(
        (shape("K"), shape("Aq"), shape("Fy")),
        ((2, 6), (3, 3), (6, 3))
    );
    let a = &m[0].1;
    assert_eq!(a[1][2], d.linear.a[(1, 2)]);
    assert_eq!(names.len(), 12 + usize::from(d.lqr.is_some()));
}

#[test]
fn error_kinds_follow_the_io_error_and_the_memory_check_names_its_argument() {
    let missing = Error::Read {
        path: "gone.toml".into(),
        source: std::io::Error::from(std::io::ErrorKind::NotFound),
    };
    let denied = Error::Read {
        path: "locked.toml".into(),
        source: std::io::Error::from(std::io::ErrorKind::PermissionDenied),
    };
    assert_eq!(kind(missing), ErrorKind::Missing);
    assert_eq!(kind(denied), ErrorKind::Unreadable);
    assert_eq!(kind(Error::Numerical("x".into())), ErrorKind::Numerical);
    assert_eq!(
        kind(Error::output("--out", Path::new("a"), "b")),
        ErrorKind::Output
    );
    assert!(check_fits("num_envs", 1024).is_ok());
    let e = check_fits("num_envs", u128::MAX).unwrap_err();
    assert!(
        e.to_string().contains("num_envs") && e.to_string().contains("memory"),
        "{e}"
    );
    assert_eq!(kind(e), ErrorKind::Argument);
}
