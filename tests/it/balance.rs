//! The balancing task's step in lanes (`BalanceTask::step`): the rewards, falls and bounded
//! observations of a batch computed in packs are, robot by robot, what the formulas give, and
//! a robot's episode does not depend on which robots share its batch.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use twip::lti::pack::{Mask, Pack};
use twip::scenario::Scenario;
use twip::study::balance::{
    ACTION_WEIGHT, Autoreset, BOUND, BalanceTask, Observe, Randomize, StepBuffers, WEIGHTS,
    bounded, reward, rewards,
};
use twip::study::fleet::Fleet;

use crate::common::shipped;

#[test]
fn the_reward_is_its_formula_lane_by_lane() {
    // By hand: a = (1, −0.5) costs 0.001·1.25; x3 = 0.3 costs 0.09/(π/2)².
    let x = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0];
    let expect = 1.0 - (ACTION_WEIGHT * 1.25 + 0.09 / (FRAC_PI_2 * FRAC_PI_2));
    assert!((reward(&x, [1.0, -0.5], false) - expect).abs() < 1e-15);
    assert_eq!(reward(&x, [1.0, -0.5], true), 0.0);
    assert_eq!(
        reward(&[0.0, 0.0, 2.0, 0.0, 0.0, 0.0], [0.0; 2], false),
        0.0
    );
    assert_eq!(reward(&[f64::NAN; 6], [0.0; 2], false), 0.0);
    // Eight different lanes, one of them ended: each lane is the scalar formula of its values.
    let xs = [0, 1, 2, 3, 4, 5].map(|i| Pack::from_fn(|l| (l as f64 - 3.5) * 0.1 * (i + 1) as f64));
    let a = [
        Pack::from_fn(|l| l as f64 / 8.0),
        Pack::from_fn(|l| -(l as f64) / 16.0),
    ];
    let mut ended = Mask::splat(false);
    ended.set(5, true);
    let r = rewards(&xs, &a, ended);
    let mut checked = 0;
    for l in 0..8 {
        let mut cost = ACTION_WEIGHT * (a[0][l] * a[0][l] + a[1][l] * a[1][l]);
        for (xi, w) in xs.iter().zip(WEIGHTS) {
            cost += w * xi[l] * xi[l];
        }
        let want = if l == 5 || cost > 1.0 {
            0.0
        } else {
            1.0 - cost
        };
        assert_eq!(r[l].to_bits(), want.to_bits(), "lane {l}");
        checked += 1;
    }
    assert_eq!(checked, 8);
}

#[test]
fn observations_are_bounded_with_nan_as_the_bound() {
    assert_eq!(bounded(1.5), 1.5);
    assert_eq!(bounded(-0.0).to_bits(), (-0.0f64).to_bits());
    assert_eq!(bounded(f64::INFINITY), BOUND);
    assert_eq!(bounded(f64::NEG_INFINITY), -BOUND);
    assert_eq!(bounded(f64::NAN), BOUND);
    assert_eq!(bounded(1e300), BOUND);
    assert_eq!(bounded(-1e300), -BOUND);
}

fn task(n: usize, autoreset: Autoreset) -> BalanceTask {
    let s = Scenario::from_toml(&shipped("hardware.toml"), Path::new("hardware.toml"));
    let fleet = Fleet::new(s.expect("shipped scenario"), n).expect("fleet");
    let randomize = Randomize {
        spreads: [0.2; 11],
        ..Randomize::default()
    };
    BalanceTask::new(fleet, randomize, Observe::State, Some(60), autoreset)
}

#[test]
fn a_robot_steps_alike_alone_and_in_a_batch_of_eleven() {
    for autoreset in [Autoreset::NextStep, Autoreset::SameStep] {
        // Eleven robots: a full batch of eight and a batch of three.
        let n = 11;
        let mut many = task(n, autoreset);
        let mut alone: Vec<BalanceTask> = (0..n).map(|_| task(1, autoreset)).collect();
        let seeds: Vec<u64> = (0..n as u64).map(|i| 100 + i).collect();
        many.seed(&seeds).expect("seeds");
        let mut obs = vec![0.0; 6];
        for (i, t) in alone.iter_mut().enumerate() {
            t.seed(&[seeds[i]]).expect("seed");
            t.start(0, &[], &mut obs).expect("start");
        }
        for i in 0..n {
            many.start(i, &[], &mut obs).expect("start");
        }
        let (mut out, mut one) = (StepBuffers::default(), StepBuffers::default());
        let (mut compared, mut ends) = (0, 0);
        for k in 0..150 {
            // Pushes large enough that robots fall and are reset within the run.
            let action = |i: usize| {
                let v = ((k * 7 + i * 13) % 11) as f64 / 5.0 - 1.0;
                [v, -0.5 * v]
            };
            many.take_actions(action).expect("actions");
            many.step(&mut out).expect("step");
            for (i, t) in alone.iter_mut().enumerate() {
                t.take_actions(|_| action(i)).expect("action");
                t.step(&mut one).expect("step");
                assert_eq!(
                    &out.obs[6 * i..6 * i + 6],
                    &one.obs[..],
                    "robot {i}, step {k}"
                );
                assert_eq!(
                    out.rewards[i].to_bits(),
                    one.rewards[0].to_bits(),
                    "robot {i}"
                );
                assert_eq!(out.terminated[i], one.terminated[0], "robot {i}, step {k}");
                assert_eq!(out.truncated[i], one.truncated[0], "robot {i}, step {k}");
                ends += usize::from(one.terminated[0] || one.truncated[0]);
                compared += 1;
            }
        }
        assert_eq!(compared, 150 * n);
        assert!(
            ends >= n,
            "{ends} episode ends: the resets were not exercised"
        );
    }
}
