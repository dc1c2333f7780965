//! A scalar linear-quadratic problem against its Riccati solution: the DP
//! cost matches within grid error and converges as the grid is refined.

use crate::common::*;
use capsimo_dp::*;

#[test]
fn lq_matches_riccati_and_converges() {
    let x0 = 1.2;
    let mut errs = Vec::new();
    for (nx, nu) in [(21, 31), (81, 121), (321, 481)] {
        let p = Lq::new(nx, nu, 10);
        let exact = p.riccati_p0() * x0 * x0;
        for fwd in [ForwardMode::Reoptimize, ForwardMode::Policy] {
            let s = Solver::builder()
                .out_of_grid(OutOfGrid::Clamp)
                .forward(fwd)
                .build()
                .unwrap();
            let (_, tr) = s.solve(&p, &Point::new(vec![x0], vec![])).unwrap();
            let err = (tr.total_cost - exact) / exact;
            assert!(
                err > -1e-9,
                "DP beat the optimum: {} < {exact}",
                tr.total_cost
            );
            if fwd == ForwardMode::Reoptimize {
                errs.push(err);
            }
        }
        // The interpolated cost-to-go also approaches the Riccati value.
        let s = Solver::builder()
            .out_of_grid(OutOfGrid::Clamp)
            .build()
            .unwrap();
        let vf = s.backward(&p).unwrap();
        let mid = (nx - 1) * 4 / 5; // x = 1.2
        let v0 = vf.cost_to_go(0).unwrap()[mid];
        assert!(
            (v0 - exact).abs() / exact < 0.05,
            "V_0(1.2) = {v0}, exact {exact}"
        );
    }
    assert!(
        errs[0] > errs[1] && errs[1] > errs[2],
        "no convergence: {errs:?}"
    );
    assert!(errs[2] < 2e-3, "finest grid error {}", errs[2]);
}

/// `value_at` reads the cost-to-go between grid nodes as the backward pass
/// does: exact at nodes, the predicted cost at the initial state, and its
/// slope approaches the Riccati slope `2·P0·x`.
#[test]
fn value_at_interpolates_the_cost_to_go() {
    let p = Lq::new(321, 481, 10);
    let s = Solver::builder()
        .out_of_grid(OutOfGrid::Clamp)
        .build()
        .unwrap();
    let x0 = 1.2;
    let (vf, tr) = s.solve(&p, &Point::new(vec![x0], vec![])).unwrap();
    let axis = &vf.state_space().continuous()[0];
    for i in [0, 17, 160, 320] {
        let at = vf
            .value_at(0, &Point::new(vec![axis.value(i)], vec![]))
            .unwrap();
        assert_eq!(at, vf.cost_to_go(0).unwrap()[i], "node {i}");
    }
    let v0 = vf.value_at(0, &Point::new(vec![x0], vec![])).unwrap();
    assert!(
        (v0 - tr.predicted_cost).abs() <= 1e-12 * v0.abs().max(1.0),
        "{v0} vs predicted {}",
        tr.predicted_cost
    );
    let h = axis.step();
    let slope = (vf.value_at(0, &Point::new(vec![x0 + h], vec![])).unwrap()
        - vf.value_at(0, &Point::new(vec![x0 - h], vec![])).unwrap())
        / (2.0 * h);
    let exact = 2.0 * p.riccati_p0() * x0;
    assert!(
        (slope - exact).abs() / exact < 0.02,
        "slope {slope} vs Riccati {exact}"
    );
    // Outside the grid, beyond the last stage or of the wrong shape: None.
    assert!(
        vf.value_at(vf.stages() + 1, &Point::new(vec![x0], vec![]))
            .is_none()
    );
    assert!(vf.value_at(0, &Point::new(vec![x0, 0.0], vec![])).is_none());
}
