//! The row fast path (`Problem::row_transitions`) gives exactly the results
//! of the point-by-point path (`PointByPoint`): cost-to-go, level set and
//! policy bit for bit, the same trajectory and evaluation count, for every
//! head shape the solver distinguishes (one dim; two dims off and on a node
//! of the first; three dims; one dim with a discrete one) and every
//! boundary method.

use crate::{hev4d, model};
use capsimo_dp::*;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Solves `p` with its rows and point by point, serially and on 2 threads,
/// and asserts identical results.
fn rows_equal_points<P: Problem>(p: &P, x0: &Point, boundary: Boundary) {
    for threads in [None, Some(2)] {
        let build = || {
            let b = Solver::builder().boundary(boundary);
            match threads {
                None => b.parallel(false),
                Some(n) => b.threads(n),
            }
            .build()
            .unwrap()
        };
        let (vr, tr) = build().solve(p, x0).unwrap();
        let (vp, tp) = build().solve(&PointByPoint(p), x0).unwrap();
        for k in 0..=p.stages() {
            assert_eq!(
                bits(vr.cost_to_go(k).unwrap()),
                bits(vp.cost_to_go(k).unwrap()),
                "cost-to-go, stage {k}, {boundary:?}"
            );
            if let Some(l) = vr.level_set(k) {
                assert_eq!(
                    bits(l),
                    bits(vp.level_set(k).unwrap()),
                    "level set, stage {k}"
                );
            }
        }
        let s = p.state_space().num_states().unwrap();
        for k in 0..p.stages() {
            for i in 0..s {
                assert_eq!(
                    vr.policy(k, i),
                    vp.policy(k, i),
                    "policy, stage {k}, point {i}"
                );
            }
        }
        assert_eq!(tr, tp);
        assert_eq!(vr.stats().evaluations, vp.stats().evaluations);
    }
}

#[test]
fn the_dpm_benchmark_by_rows_equals_point_by_point() {
    let cycle = model::Cycle::parse(model::CYCLE_CSV).unwrap();
    let p = model::DpmHev::new(cycle, 61, 21).unwrap();
    let x0 = Point::new(vec![model::DpmHev::SOC0], vec![]);
    for b in [
        Boundary::Penalty { big: 1000.0 },
        Boundary::LevelSet,
        Boundary::Line,
    ] {
        rows_equal_points(&p, &x0, b);
    }
}

#[test]
fn the_synthetic_hev_by_rows_equals_point_by_point() {
    // Next temperatures both off the grid and on its top node (100 °C).
    let p = hev4d::Hev4d::new(6, 21, 5, 7, 12).unwrap();
    for b in [Boundary::LevelSet, Boundary::Penalty { big: 10.0 }] {
        rows_equal_points(&p, &p.initial(), b);
    }
}

/// A made-up problem with `dims` continuous states on [0, 1] (the last
/// with 11 nodes, the others 4) and a discrete mode {0, 1}: the next head
/// depends on the head and the control, the last dim's next value and the
/// cost on every state; some controls are inadmissible at some points, one
/// is pushed point by point.
struct Made {
    space: StateSpace,
    dims: usize,
}

impl Made {
    fn new(dims: usize) -> Self {
        let mut axes: Vec<ContinuousAxis> = (0..dims - 1)
            .map(|j| ContinuousAxis::new(format!("h{j}"), 0.0, 1.0, 4).unwrap())
            .collect();
        axes.push(ContinuousAxis::new("z", 0.0, 1.0, 11).unwrap());
        let space = StateSpace::new(axes, vec![DiscreteAxis::new("mode", 2).unwrap()]).unwrap();
        Self { space, dims }
    }
    /// Next head values for control `u` (0, 1/3 node steps and off-node).
    fn head(&self, head: &[f64], u: u32) -> Vec<f64> {
        head.iter()
            .enumerate()
            .map(|(j, &h)| match (u + j as u32) % 3 {
                0 => h,
                1 => (h + 1.0 / 3.0).min(1.0),
                _ => 0.5 * h + 0.07 * f64::from(u),
            })
            .collect()
    }
    fn last(&self, z: f64, u: u32) -> f64 {
        z + 0.03 * (f64::from(u) - 2.5) * (1.0 + z)
    }
    fn cost(&self, k: usize, head: &[f64], z: f64, mode: u32, u: u32) -> f64 {
        if u == 4 && z > 0.75 {
            return f64::NAN; // inadmissible here
        }
        let h: f64 = head.iter().sum();
        (f64::from(u) - 1.7 - 0.1 * k as f64).powi(2) * 0.1
            + h * 0.2
            + (z - 0.4).abs()
            + f64::from(mode)
    }
}

impl Problem for Made {
    type StageData = ();
    fn state_space(&self) -> &StateSpace {
        &self.space
    }
    fn stages(&self) -> usize {
        6
    }
    fn transitions<S: TransitionSink>(&self, k: usize, _: &(), x: &State<'_>, sink: &mut S) {
        let c = x.continuous();
        let (head, z) = (&c[..self.dims - 1], c[self.dims - 1]);
        let mode = x.discrete()[0];
        for u in 0..6u32 {
            let mut next = self.head(head, u);
            next.push(self.last(z, u));
            sink.push(u, &next, &[u % 2], self.cost(k, head, z, mode, u));
        }
    }
    fn row_transitions<S: RowSink>(&self, k: usize, _: &(), row: &Row<'_>, sink: &mut S) -> bool {
        let (head, mode) = (row.head(), row.discrete()[0]);
        for u in 0..6u32 {
            let next_head = self.head(head, u);
            if u == 3 {
                for (j, &z) in row.last_values().iter().enumerate() {
                    let mut next = next_head.clone();
                    next.push(self.last(z, u));
                    sink.point(j)
                        .push(u, &next, &[u % 2], self.cost(k, head, z, mode, u));
                }
                continue;
            }
            let last: Vec<f64> = row.last_values().iter().map(|&z| self.last(z, u)).collect();
            let cost: Vec<f64> = row
                .last_values()
                .iter()
                .map(|&z| self.cost(k, head, z, mode, u))
                .collect();
            sink.push_row(u, &next_head, &[u % 2], &last, &cost);
        }
        true
    }
    fn final_set(&self) -> FinalSet {
        FinalSet::unconstrained().with_window(self.dims - 1, 0.3, 0.6)
    }
}

#[test]
fn made_up_problems_of_one_to_three_dims_by_rows_equal_point_by_point() {
    for dims in 1..=3 {
        let p = Made::new(dims);
        let mut x = vec![0.0; dims];
        x[dims - 1] = 0.5;
        let x0 = Point::new(x, vec![0]);
        for b in [Boundary::LevelSet, Boundary::Penalty { big: 50.0 }] {
            rows_equal_points(&p, &x0, b);
        }
    }
}

#[test]
fn a_malformed_row_push_is_an_invalid_problem() {
    struct Bad(Made);
    impl Problem for Bad {
        type StageData = ();
        fn state_space(&self) -> &StateSpace {
            self.0.state_space()
        }
        fn stages(&self) -> usize {
            2
        }
        fn transitions<S: TransitionSink>(&self, k: usize, d: &(), x: &State<'_>, sink: &mut S) {
            self.0.transitions(k, d, x, sink);
        }
        fn row_transitions<S: RowSink>(
            &self,
            _: usize,
            _: &(),
            row: &Row<'_>,
            sink: &mut S,
        ) -> bool {
            // One next value short: the head of a 2-D problem has 1 value.
            let n = row.len();
            sink.push_row(0, &[], &[0], &vec![0.5; n], &vec![1.0; n]);
            true
        }
    }
    let err = Solver::builder()
        .build()
        .unwrap()
        .backward(&Bad(Made::new(2)))
        .unwrap_err();
    assert!(matches!(err, DpError::InvalidProblem { .. }), "{err:?}");
    assert!(
        err.to_string().contains("wrong number of state values"),
        "{err}"
    );
}
