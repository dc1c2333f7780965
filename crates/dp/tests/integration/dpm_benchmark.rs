//! The DPM parallel-HEV benchmark: final soc honours the window, the
//! boundary treatments bring the coarse grid close to the fine-grid optimum,
//! and the big-penalty method shows its interpolation error.

use crate::model;
use capsimo_dp::*;

/// Fuel of the 801 x 201 grid (README table), g.
const FINE_G: f64 = 120.107;

fn fuel(nx: usize, nu: usize, b: Boundary, fwd: ForwardMode) -> (f64, f64) {
    let cycle = model::Cycle::parse(model::CYCLE_CSV).unwrap();
    assert_eq!(cycle.v.len(), 661);
    assert!((cycle.distance_m() - 4163.582500352).abs() < 1e-6);
    let p = model::DpmHev::new(cycle, nx, nu).unwrap();
    let s = Solver::builder().boundary(b).forward(fwd).build().unwrap();
    let (_, tr) = s.solve(&p, &Point::new(vec![0.55], vec![])).unwrap();
    let soc = tr.states.last().unwrap().continuous[0];
    // Violations are reported exactly when the window is missed.
    assert_eq!(tr.final_violations.is_empty(), (0.55..=0.56).contains(&soc));
    if fwd == ForwardMode::Reoptimize {
        assert!((0.55..=0.56).contains(&soc), "{b:?}: final soc {soc}");
    }
    (tr.stage_costs.iter().sum::<f64>() * 1000.0, soc)
}

#[test]
fn coarse_grid_with_boundary_treatment_is_close_to_fine_grid() {
    let rel = |g: f64| (g - FINE_G).abs() / FINE_G;
    let (line, _) = fuel(61, 21, Boundary::Line, ForwardMode::Reoptimize);
    let (level, _) = fuel(61, 21, Boundary::LevelSet, ForwardMode::Reoptimize);
    let (none, _) = fuel(
        61,
        21,
        Boundary::Penalty { big: 1000.0 },
        ForwardMode::Reoptimize,
    );
    assert!(rel(line) < 0.005, "line {line}");
    assert!(rel(level) < 0.025, "level set {level}");
    assert!(
        rel(none) > 0.05,
        "penalty {none} should show the MyInf error"
    );
    let (mid, _) = fuel(201, 51, Boundary::LevelSet, ForwardMode::Reoptimize);
    assert!(
        rel(mid) < rel(level) && rel(mid) < 0.005,
        "level set 201x51 {mid}"
    );
}

#[test]
fn stored_policy_forward_pass_is_close_but_less_accurate() {
    // Nearest-grid-point policy: close in fuel, but it may miss the narrow
    // window by a little (reported in final_violations); re-optimising does not.
    let (g, soc) = fuel(121, 41, Boundary::LevelSet, ForwardMode::Policy);
    assert!((g - FINE_G).abs() / FINE_G < 0.03, "{g}");
    assert!((soc - 0.555).abs() < 0.01, "{soc}");
}
