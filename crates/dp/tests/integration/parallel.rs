//! Parallel and single-threaded runs give bit-identical results.

use crate::{common, hev4d, model};
use capsimo_dp::*;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn compare<P: Problem>(p: &P, x0: &Point, boundary: Boundary) {
    let runs: Vec<(ValueFunction, Trajectory)> = [
        Solver::builder().parallel(false),
        Solver::builder().threads(1),
        Solver::builder().threads(2),
        Solver::builder().threads(3),
    ]
    .into_iter()
    .map(|b| b.boundary(boundary).build().unwrap().solve(p, x0).unwrap())
    .collect();
    let (v0, t0) = &runs[0];
    for (v, t) in &runs[1..] {
        for k in 0..=p.stages() {
            assert_eq!(
                bits(v.cost_to_go(k).unwrap()),
                bits(v0.cost_to_go(k).unwrap()),
                "stage {k}"
            );
            if let Some(l) = v.level_set(k) {
                assert_eq!(bits(l), bits(v0.level_set(k).unwrap()));
            }
        }
        let s = p.state_space().num_states().unwrap();
        for k in 0..p.stages() {
            for i in 0..s {
                assert_eq!(v.policy(k, i), v0.policy(k, i));
            }
        }
        assert_eq!(t, t0);
        assert_eq!(v.stats().evaluations, v0.stats().evaluations);
    }
}

#[test]
fn dpm_benchmark_is_bit_identical() {
    let cycle = model::Cycle::parse(model::CYCLE_CSV).unwrap();
    let p = model::DpmHev::new(cycle, 61, 21).unwrap();
    let x0 = Point::new(vec![0.55], vec![]);
    for b in [
        Boundary::Penalty { big: 1000.0 },
        Boundary::LevelSet,
        Boundary::Line,
    ] {
        compare(&p, &x0, b);
    }
}

#[test]
fn synthetic_4d_is_bit_identical() {
    let p = hev4d::Hev4d::new(4, 9, 4, 3, 6).unwrap();
    compare(&p, &p.initial(), Boundary::LevelSet);
    compare(&p, &p.initial(), Boundary::Penalty { big: 1e3 });
}

#[test]
fn synthetic_4d_has_about_5000_controls_per_state() {
    let p = hev4d::Hev4d::new(8, 41, 28, 36, 1).unwrap();
    let vf = Solver::builder().build().unwrap().backward(&p).unwrap();
    let per_state = vf.stats().evaluations as f64 / p.state_space().num_states().unwrap() as f64;
    assert!(
        (4000.0..6000.0).contains(&per_state),
        "{per_state} controls per state"
    );
}

/// Without a stored policy the solve is the same, the memory estimate is
/// smaller by the policy's bytes, `policy()` says it has none, and the
/// stored-policy forward pass is refused.
#[test]
fn leaving_the_policy_out_changes_nothing_but_memory() {
    let p = common::Lq::new(201, 11, 50);
    let with = Solver::builder().build().unwrap();
    let without = Solver::builder().store_policy(false).build().unwrap();
    let (a, b) = (with.backward(&p).unwrap(), without.backward(&p).unwrap());
    for k in 0..=p.stages() {
        assert_eq!(a.cost_to_go(k), b.cost_to_go(k), "stage {k}");
    }
    let x0 = Point::new(vec![0.3], vec![]);
    assert_eq!(a.forward(&p, &x0).unwrap(), b.forward(&p, &x0).unwrap());
    assert!(a.policy(0, 0).is_some());
    assert_eq!(b.policy(0, 0), None);
    let (ea, eb) = (
        with.estimate_memory(&p).bytes,
        without.estimate_memory(&p).bytes,
    );
    // The estimate counts 51 stage tables; Lq declares no control-id bound,
    // so its policy would be u32.
    assert_eq!(ea - eb, 201 * 51 * 4, "u32 policy of 201 states");
    assert!(matches!(
        Solver::builder()
            .forward(ForwardMode::Policy)
            .store_policy(false)
            .build(),
        Err(DpError::InvalidSettings {
            setting: "store_policy",
            ..
        })
    ));
}
