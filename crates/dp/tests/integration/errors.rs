//! Every error path gets a clear error, never a panic.

use crate::common::*;
use capsimo_dp::*;

#[test]
fn memory_limit_names_grid_and_estimate() {
    let p = Lq::new(1001, 11, 1000);
    let s = Solver::builder()
        .memory_limit_bytes(1 << 20)
        .build()
        .unwrap();
    let est = s.estimate_memory(&p);
    assert!(est.bytes > 1 << 20);
    match s.backward(&p).unwrap_err() {
        DpError::MemoryLimit {
            grid,
            estimate_bytes,
            limit_bytes,
        } => {
            assert_eq!(estimate_bytes, est.bytes);
            assert_eq!(limit_bytes, 1 << 20);
            assert!(
                grid.contains("x[1001]") && grid.contains("1000 stages"),
                "{grid}"
            );
        }
        e => panic!("{e}"),
    }
    let msg = s.backward(&p).unwrap_err().to_string();
    assert!(msg.contains("MiB") && msg.contains("x[1001]"), "{msg}");
}

#[test]
fn invalid_settings_and_grids() {
    assert!(matches!(
        Solver::builder().threads(0).build(),
        Err(DpError::InvalidSettings {
            setting: "threads",
            ..
        })
    ));
    assert!(matches!(
        Solver::builder().memory_limit_bytes(0).build(),
        Err(DpError::InvalidSettings { .. })
    ));
    assert!(matches!(
        Solver::builder()
            .boundary(Boundary::Penalty { big: f64::NAN })
            .build(),
        Err(DpError::InvalidSettings { .. })
    ));
    assert!(matches!(
        ContinuousAxis::new("soc", 0.7, 0.4, 10),
        Err(DpError::InvalidGrid { .. })
    ));
    assert!(matches!(
        ContinuousAxis::new("soc", 0.4, 0.7, 1),
        Err(DpError::InvalidGrid { .. })
    ));
    assert!(matches!(
        DiscreteAxis::new("gear", 0),
        Err(DpError::InvalidGrid { .. })
    ));
    assert!(matches!(
        StateSpace::new(vec![], vec![]),
        Err(DpError::InvalidGrid { .. })
    ));
}

#[test]
fn line_needs_one_continuous_state() {
    let p = Lattice::new(&[3, 3], 1, 2, 0, None);
    let e = solver(Boundary::Line).backward(&p).unwrap_err();
    assert!(
        matches!(
            e,
            DpError::InvalidSettings {
                setting: "boundary",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn bad_initial_states() {
    let p = Lattice::new(&[5], 2, 2, 0, None);
    let vf = solver(Boundary::LevelSet).backward(&p).unwrap();
    for x0 in [
        Point::new(vec![7.0], vec![0]),
        Point::new(vec![1.0], vec![]),
        Point::new(vec![1.0], vec![5]),
    ] {
        assert!(
            matches!(vf.forward(&p, &x0), Err(DpError::InvalidProblem { .. })),
            "{x0:?}"
        );
    }
}

#[test]
fn bad_final_window_and_terminal_cost() {
    let mut p = Lattice::new(&[5], 1, 2, 0, Some((0, 8.0, 9.0)));
    assert!(matches!(
        solver(Boundary::LevelSet).backward(&p),
        Err(DpError::InvalidProblem { .. })
    ));
    p.window = Some((3, 1.0, 2.0));
    assert!(matches!(
        solver(Boundary::LevelSet).backward(&p),
        Err(DpError::InvalidProblem { .. })
    ));

    struct InfTerminal(Lq);
    impl Problem for InfTerminal {
        type StageData = ();
        fn state_space(&self) -> &StateSpace {
            self.0.state_space()
        }
        fn stages(&self) -> usize {
            1
        }
        fn transitions<S: TransitionSink>(&self, k: usize, d: &(), x: &State<'_>, sink: &mut S) {
            self.0.transitions(k, d, x, sink)
        }
        fn terminal_cost(&self, _: &State<'_>) -> f64 {
            f64::INFINITY
        }
    }
    let e = solver(Boundary::LevelSet)
        .backward(&InfTerminal(Lq::new(5, 5, 1)))
        .unwrap_err();
    assert!(e.to_string().contains("terminal cost"), "{e}");
}

#[test]
fn malformed_transitions_are_rejected() {
    // two values for one continuous dimension
    let p = Scripted::new(2, |_, x| vec![(0, vec![x, 1.0], 0.0)]);
    let e = solver(Boundary::LevelSet).backward(&p).unwrap_err();
    assert!(
        matches!(e, DpError::InvalidProblem { .. }) && e.to_string().contains("stage 1"),
        "{e}"
    );
}

#[test]
fn no_admissible_control_anywhere() {
    let p = Scripted::new(3, |_, x| vec![(0, vec![x + 5.0], 1.0)]); // always leaves the grid
    let e = solver(Boundary::LevelSet).backward(&p).unwrap_err();
    assert!(matches!(e, DpError::Infeasible { stage: 2, .. }), "{e}");
    let e = solver(Boundary::Penalty { big: 10.0 })
        .solve(&p, &Point::new(vec![0.0], vec![]))
        .unwrap_err();
    assert!(matches!(e, DpError::Infeasible { stage: 0, .. }), "{e}");
}

#[test]
fn clamping_is_explicit() {
    // Next state 1.5 is off the grid [0, 1]: infeasible by default, clamped on request.
    let p = Scripted::new(1, |_, _| vec![(0, vec![1.5], 1.0)]);
    let x0 = Point::new(vec![0.0], vec![]);
    assert!(solver(Boundary::LevelSet).solve(&p, &x0).is_err());
    let s = Solver::builder()
        .out_of_grid(OutOfGrid::Clamp)
        .build()
        .unwrap();
    let (_, tr) = s.solve(&p, &x0).unwrap();
    assert_eq!(tr.states[1].continuous, vec![1.5]); // the true state is kept
}

#[test]
fn observer_sees_every_stage() {
    #[derive(Default)]
    struct Count(Vec<usize>, bool);
    impl Observer for Count {
        fn stage_done(&mut self, stage: usize, _done: usize, _total: usize) {
            self.0.push(stage);
        }
        fn backward_finished(&mut self, _: f64) {
            self.1 = true;
        }
    }
    let p = Lq::new(11, 5, 7);
    let mut c = Count::default();
    solver(Boundary::LevelSet)
        .backward_observed(&p, &mut c)
        .unwrap();
    assert_eq!(c.0, vec![6, 5, 4, 3, 2, 1, 0]);
    assert!(c.1);
}

#[test]
fn an_observer_asking_to_stop_ends_the_backward_pass_after_that_stage() {
    struct StopAfter(usize, usize);
    impl Observer for StopAfter {
        fn stage_done(&mut self, _stage: usize, done: usize, _total: usize) {
            self.1 = done;
        }
        fn should_stop(&mut self) -> bool {
            self.1 >= self.0
        }
    }
    let p = Lq::new(11, 5, 7);
    let mut o = StopAfter(3, 0);
    let err = solver(Boundary::LevelSet)
        .backward_observed(&p, &mut o)
        .unwrap_err();
    assert!(
        matches!(err, DpError::Stopped { done: 3, total: 7 }),
        "{err}"
    );
    assert_eq!(o.1, 3, "no stage after the stop");
}
