//! On tiny grid-aligned problems the solver must equal exhaustive search over
//! all control sequences exactly, for every boundary method it supports.

use crate::common::*;
use capsimo_dp::*;
use proptest::prelude::*;

fn check(p: &Lattice, x0: Point, boundaries: &[Boundary]) {
    let brute = p.brute_force(&x0);
    for &b in boundaries {
        let s = solver(b);
        match (s.solve(p, &x0), brute) {
            (Ok((_, tr)), Some(best)) => {
                assert_eq!(tr.total_cost, best, "{b:?}: forward cost");
                if !matches!(b, Boundary::Penalty { .. }) || best < 1e6 {
                    assert_eq!(tr.predicted_cost, best, "{b:?}: V_0(x0)");
                }
                assert!(tr.final_violations.is_empty(), "{b:?}");
                assert!(tr.level_infeasible_stages.is_empty(), "{b:?}");
            }
            (Err(DpError::Infeasible { .. }), None) => {}
            (r, brute) => panic!(
                "{b:?}: solver {:?} vs brute force {brute:?}",
                r.map(|t| t.1.total_cost)
            ),
        }
    }
}

#[test]
fn one_dim_with_window_all_boundaries() {
    for seed in 0..20 {
        let p = Lattice::new(&[7], 1, 5, seed, Some((0, 4.0, 5.0)));
        check(&p, Point::new(vec![1.0], vec![]), &ALL);
    }
}

#[test]
fn two_continuous_one_discrete() {
    for seed in 0..6 {
        let p = Lattice::new(&[4, 3], 2, 4, seed, Some((1, 2.0, 2.0)));
        check(&p, Point::new(vec![1.0, 0.0], vec![1]), &ALL[..2]);
    }
}

#[test]
fn discrete_only_states_are_exact() {
    // No continuous dimension at all: a pure discrete problem.
    struct Graph;
    impl Problem for Graph {
        type StageData = ();
        fn state_space(&self) -> &StateSpace {
            static S: std::sync::OnceLock<StateSpace> = std::sync::OnceLock::new();
            S.get_or_init(|| {
                StateSpace::new(
                    vec![],
                    vec![
                        DiscreteAxis::new("node", 5).unwrap(),
                        DiscreteAxis::new("flag", 2).unwrap(),
                    ],
                )
                .unwrap()
            })
        }
        fn stages(&self) -> usize {
            4
        }
        fn transitions<S: TransitionSink>(&self, k: usize, _: &(), x: &State<'_>, sink: &mut S) {
            let (n, f) = (x.discrete()[0], x.discrete()[1]);
            for to in 0..5u32 {
                for f2 in 0..2u32 {
                    let c = f64::from((n * 7 + to * 3 + f2 * 5 + k as u32 * 11) % 13)
                        + f64::from(f != f2) * 2.5;
                    sink.push(to * 2 + f2, &[], &[to, f2], c);
                }
            }
        }
        fn terminal_cost(&self, x: &State<'_>) -> f64 {
            f64::from(x.discrete()[0]) * 1.5
        }
    }
    fn brute(k: usize, n: u32, f: u32) -> f64 {
        if k == 4 {
            return f64::from(n) * 1.5;
        }
        let mut best = f64::INFINITY;
        for to in 0..5u32 {
            for f2 in 0..2u32 {
                let c = f64::from((n * 7 + to * 3 + f2 * 5 + k as u32 * 11) % 13)
                    + f64::from(f != f2) * 2.5;
                best = best.min(c + brute(k + 1, to, f2));
            }
        }
        best
    }
    for b in &ALL[..2] {
        for n0 in 0..5 {
            let (vf, tr) = solver(*b)
                .solve(&Graph, &Point::new(vec![], vec![n0, 1]))
                .unwrap();
            assert_eq!(tr.total_cost, brute(0, n0, 1));
            assert_eq!(
                vf.cost_to_go(0).unwrap()[(n0 * 2 + 1) as usize],
                brute(0, n0, 1)
            );
        }
    }
}

#[test]
fn unreachable_window_is_reported_for_every_boundary() {
    // From 0, moving at most +1 per stage for 2 stages, [5, 6] is out of reach.
    let p = Lattice::new(&[7], 1, 2, 1, Some((0, 5.0, 6.0)));
    for b in ALL {
        let err = solver(b)
            .solve(&p, &Point::new(vec![0.0], vec![]))
            .unwrap_err();
        match err {
            DpError::Infeasible {
                stage: 0, reason, ..
            } => {
                let expect = if matches!(b, Boundary::Penalty { .. }) {
                    "penalty"
                } else {
                    "x0"
                };
                assert!(reason.contains(expect), "{b:?}: {reason}");
            }
            e => panic!("{b:?}: unexpected {e}"),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn random_lattices_match_brute_force(seed in 0u64..10_000, n in 1usize..5, m in 3usize..7, lo in 0usize..3, x0 in 0usize..3) {
        let hi = (lo + 2).min(m - 1);
        let p = Lattice::new(&[m], 2, n, seed, Some((0, lo as f64, hi as f64)));
        check(&p, Point::new(vec![x0 as f64], vec![0]), &ALL[..2]);
        let p1 = Lattice::new(&[m], 1, n, seed, Some((0, lo as f64, hi as f64)));
        check(&p1, Point::new(vec![x0 as f64], vec![]), &ALL);
    }
}
