//! A scalar linear-quadratic problem against its Riccati solution: the DP
//! cost matches within grid error and converges as the grid is refined.

mod common;
use capsimo_dp::*;
use common::*;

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
