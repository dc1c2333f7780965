//! Tests of the HEV problem on closed-form maps.

use capsimo_dp::{ForwardMode, Point, Problem, Solver, State, TransitionSink};
use capsimo_qsmodel::testing::{
    ANALYTIC_RATIOS as RATIOS, ANALYTIC_WHEEL_RADIUS_M as R_W, AnalyticMaps,
};
use capsimo_qsmodel::{PowertrainMaps, QsState, STANDSTILL_MPS};

use crate::problem::FlowStage;
use crate::{Criterion, Demand, DpSettings, HevProblem};

/// The DP optimum from 60 °C and soc 0.5, re-optimised in the forward pass.
fn solve(p: &HevProblem<'_, AnalyticMaps>) -> capsimo_dp::Trajectory {
    let solver = Solver::builder()
        .forward(ForwardMode::Reoptimize)
        .build()
        .unwrap();
    let (_, traj) = solver
        .solve(p, &Point::new(vec![60.0, 0.5], vec![0, 0]))
        .unwrap();
    traj
}

/// A short urban trip: accelerate, cruise, brake, stand.
pub(crate) fn demand() -> Demand {
    let mut v = Vec::new();
    let mut f = Vec::new();
    let mass = 1400.0;
    let mut speed: f64 = 0.0;
    for k in 0..60 {
        let a = match k {
            0..=2 => 0.0,
            3..=14 => 1.0,
            15..=39 => 0.0,
            40..=51 => -1.0,
            _ => 0.0,
        };
        let next = (speed + a).max(0.0);
        let mean = 0.5 * (speed + next);
        v.push(mean);
        f.push(if mean > 0.0 {
            mass * a + 150.0 + 0.4 * mean * mean
        } else {
            0.0
        });
        speed = next;
    }
    Demand {
        v_mps: v,
        f_n: f,
        h_s: 1.0,
    }
}

fn grids() -> DpSettings {
    DpSettings {
        soc_min: 0.4,
        soc_max: 0.6,
        soc_points: 41,
        coolant_min_c: 20.0,
        coolant_max_c: 100.0,
        coolant_points: 5,
        ice_torque_points: 9,
        em2_force_points: 9,
        series_speed_points: 4,
        memory_limit_gib: 2.0,
    }
}

fn criterion() -> Criterion {
    Criterion {
        final_soc_tolerance: 0.01,
        ..Criterion::default()
    }
}

struct Recorder(Vec<(u32, Vec<f64>, Vec<u32>, f64)>);
impl TransitionSink for Recorder {
    fn push(&mut self, control: u32, next_continuous: &[f64], next_discrete: &[u32], cost: f64) {
        self.0.push((
            control,
            next_continuous.to_vec(),
            next_discrete.to_vec(),
            cost,
        ));
    }
}

#[test]
fn decoded_flows_close_both_power_balances() {
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let mut checked = 0;
        for k in [1, 5, 20, 45, 55] {
            let data = p.prepare_stage(2 * k + 1);
            for gear in 0..=3_u32 {
                for on in 0..2_u32 {
                    let state_values = [60.0, 0.47];
                    let disc = [gear, on];
                    let state = State::new(&state_values, &disc);
                    let mut rec = Recorder(Vec::new());
                    p.transitions(2 * k + 1, &data, &state, &mut rec);
                    for (id, next, nd, cost) in rec.0 {
                        assert_eq!(nd, disc);
                        let flow = p.decode(k, &state, id).unwrap();
                        let d = p.demand();
                        // eq. 3: τ_ICE + τ_EM1 = τ_s, F_EM2 + F_trn + F_brk = F_veh
                        assert!((flow.tau_ice_nm + flow.tau_em1_nm - flow.tau_s_nm).abs() < 1e-9);
                        let wheel = flow.f_em2_n + flow.f_trn_n + flow.f_brk_n;
                        if d.v_mps[k] >= STANDSTILL_MPS {
                            assert!(
                                (wheel - d.f_n[k]).abs() < 1e-6,
                                "k {k} gear {gear} on {on}: {wheel} vs {}",
                                d.f_n[k]
                            );
                        }
                        assert!(flow.f_brk_n <= 1e-12);
                        if !em2 {
                            assert_eq!(flow.f_em2_n, 0.0);
                        }
                        if on == 0 {
                            assert_eq!(flow.fuel_kg_s, 0.0);
                        }
                        assert!((next[1] - (0.47 + flow.soc_rate_per_s)).abs() < 1e-12);
                        assert!((cost - 1000.0 * flow.fuel_kg_s).abs() < 1e-12);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }
}

#[test]
fn the_mild_car_cannot_drive_in_neutral_and_the_combined_car_can() {
    let k = 20; // cruising
    for (em2, expect) in [(false, 0), (true, 1)] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let data = p.prepare_stage(2 * k + 1);
        let mut rec = Recorder(Vec::new());
        p.transitions(
            2 * k + 1,
            &data,
            &State::new(&[60.0, 0.5], &[0, 0]),
            &mut rec,
        );
        assert_eq!(rec.0.len(), expect);
    }
}

#[test]
fn switch_stage_limits_upshifts_to_two_gears_and_charges_switches() {
    let maps = AnalyticMaps { em2: true };
    let crit = Criterion {
        c3_engine_switch: 2.0,
        c4_gear_shift: 0.5,
        ..criterion()
    };
    let p = HevProblem::new(&maps, demand(), crit, grids()).unwrap();
    let mut rec = Recorder(Vec::new());
    p.transitions(
        0,
        &FlowStage::default(),
        &State::new(&[60.0, 0.5], &[0, 0]),
        &mut rec,
    );
    let gears: std::collections::BTreeSet<u32> = rec.0.iter().map(|r| r.2[0]).collect();
    assert_eq!(gears.into_iter().collect::<Vec<_>>(), [0, 1, 2]);
    for (_, next, nd, cost) in &rec.0 {
        assert_eq!(next, &vec![60.0, 0.5]);
        let expected = 2.0 * f64::from(nd[1]) + 0.5 * f64::from(u8::from(nd[0] != 0));
        assert_eq!(*cost, expected);
    }
}

/// A rule-based controller on the same QS problem: engine on whenever
/// moving, gear by speed, least fuel among options that keep soc near 0.5.
fn rule_based_cost(p: &HevProblem<'_, AnalyticMaps>) -> Option<(f64, f64)> {
    let mut x = [60.0, 0.5];
    let (mut gear, mut on) = (0_u32, 0_u32);
    let mut cost = 0.0;
    let c = *p.criterion();
    for k in 0..p.samples() {
        let v = p.demand().v_mps[k];
        let want_gear = if v < STANDSTILL_MPS {
            0
        } else if v < 4.0 {
            1
        } else if v < 9.0 {
            2
        } else {
            3
        };
        let want_gear = want_gear.min(gear + 2);
        let want_on = u32::from(v >= STANDSTILL_MPS);
        cost += c.c3_engine_switch * f64::from(want_on.abs_diff(on))
            + c.c4_gear_shift * f64::from(u8::from(want_gear != gear));
        gear = want_gear;
        on = want_on;
        let data = p.prepare_stage(2 * k + 1);
        let mut rec = Recorder(Vec::new());
        p.transitions(2 * k + 1, &data, &State::new(&x, &[gear, on]), &mut rec);
        // Charge-sustaining rule: prefer the option whose soc change pulls toward 0.5.
        let best = rec.0.iter().min_by(|a, b| {
            let score = |r: &(u32, Vec<f64>, Vec<u32>, f64)| r.3 + 1e4 * (r.1[1] - 0.5).powi(2);
            score(a).total_cmp(&score(b))
        })?;
        cost += best.3;
        x = [best.1[0], best.1[1]];
    }
    let ds = x[1] - 0.5;
    Some((cost + c.c5_terminal_soc * ds * ds, x[1]))
}

#[test]
fn dp_is_never_worse_than_a_rule_based_controller_on_the_same_qs_model() {
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let traj = solve(&p);
        assert!(
            traj.final_violations.is_empty(),
            "{:?}",
            traj.final_violations
        );
        let (rule_cost, rule_soc) = rule_based_cost(&p).unwrap();
        let dp_cost = traj.total_cost;
        assert!(
            dp_cost <= rule_cost + 1e-9,
            "em2 {em2}: DP {dp_cost} vs rule {rule_cost} (soc {rule_soc})"
        );
    }
}

#[test]
fn predicted_and_realised_costs_converge_as_the_soc_grid_is_refined() {
    let maps = AnalyticMaps { em2: true };
    let mut gaps = Vec::new();
    // Grids 4x apart: the gap is not monotone between close grids (the
    // optimum switches between engine-on and electric endings).
    for soc_points in [41, 161, 641] {
        let p = HevProblem::new(
            &maps,
            demand(),
            criterion(),
            DpSettings {
                soc_points,
                ..grids()
            },
        )
        .unwrap();
        let traj = solve(&p);
        gaps.push((traj.predicted_cost - traj.total_cost).abs() / traj.total_cost);
    }
    eprintln!("relative gaps predicted vs realised: {gaps:?}");
    assert!(
        gaps[2] < gaps[0] && gaps[2] < gaps[1] && gaps[2] < 0.01,
        "{gaps:?}"
    );
}

#[test]
fn every_running_in_gear_list_offers_the_engine_alone() {
    // τ_EM1 = 0 exactly, not a grid torque next to it (EM1's losses jump
    // at small torques: inverter gating).
    let maps = AnalyticMaps { em2: true };
    let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
    let mut checked = 0;
    for k in (0..p.samples())
        .filter(|&k| p.demand().f_n[k] > 0.0 && p.demand().v_mps[k] >= STANDSTILL_MPS)
    {
        let lists = p.options(k).lists;
        for gear in 1..=p.gears() {
            let running = &lists[usize::from(gear) * 2 + 1];
            for o in running.iter().filter(|o| o.point.tau_s_nm > 0.0) {
                let (_, tmax) = maps
                    .ice_torque_bounds(o.point.omega_s_rad_s, p.settings().coolant_max_c)
                    .unwrap();
                if o.point.tau_s_nm < tmax {
                    let alone = running.iter().any(|a| {
                        a.point.f_em2_n == o.point.f_em2_n && a.point.tau_ice_nm == a.point.tau_s_nm
                    });
                    assert!(
                        alone,
                        "sample {k}, gear {gear}, F_EM2 {}: no engine-alone option",
                        o.point.f_em2_n
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "{checked}");
}

#[test]
fn below_the_engine_speed_a_stopped_engine_is_dragged_and_a_slipping_clutch_does_not_brake() {
    let maps = AnalyticMaps { em2: false };
    let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
    let (w_lo, _) = maps.ice_speed_range();
    let (mut braking, mut driving) = (0, 0);
    for k in (0..p.samples()).filter(|&k| p.demand().v_mps[k] >= STANDSTILL_MPS) {
        let lists = p.options(k).lists;
        let w_trn = p.demand().v_mps[k] * RATIOS[0] / R_W;
        if w_trn >= w_lo {
            continue;
        }
        let stopped = &lists[2];
        let running = &lists[3];
        assert!(
            stopped
                .iter()
                .all(|o| (o.point.omega_s_rad_s - w_trn).abs() < 1e-9),
            "sample {k}: a stopped engine turns with the gearbox"
        );
        assert!(
            running.iter().all(|o| o.point.omega_s_rad_s == w_lo),
            "sample {k}: a running engine turns at its lowest speed"
        );
        if p.demand().f_n[k] < 0.0 {
            // Braking: no option passes a negative torque through the slipping clutch.
            assert!(
                running.iter().all(|o| o.point.tau_s_nm == 0.0
                    && o.point.f_trn_n == 0.0
                    && o.point.f_brk_n <= p.demand().f_n[k] + 1e-9),
                "sample {k}"
            );
            braking += 1;
        } else {
            assert!(
                running.iter().all(|o| o.point.tau_s_nm > 0.0),
                "sample {k}: launch through the slipping clutch"
            );
            driving += 1;
        }
    }
    assert!(
        braking > 0 && driving > 0,
        "braking {braking}, driving {driving} samples below the engine speed"
    );
}

#[test]
fn stage_tables_agree_with_direct_map_evaluation() {
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let solver = Solver::builder().build().unwrap();
        let mut p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let fast = solver.backward(&p).unwrap();
        p.use_tables = false;
        let direct = solver.backward(&p).unwrap();
        for k in 0..p.stages() {
            let (a, b) = (fast.cost_to_go(k).unwrap(), direct.cost_to_go(k).unwrap());
            for (x, y) in a.iter().zip(b) {
                assert!(
                    x == y || (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                    "stage {k}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn the_combined_car_needs_less_fuel_than_the_mild_one() {
    let mut fuel = Vec::new();
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let traj = solve(&p);
        let mut grams = 0.0;
        for k in 0..p.samples() {
            let s = &traj.states[2 * k + 1];
            grams += 1000.0
                * p.decode(k, &s.as_state(), traj.controls[2 * k + 1])
                    .unwrap()
                    .fuel_kg_s;
        }
        fuel.push(grams);
    }
    assert!(
        fuel[1] < fuel[0],
        "combined {} g vs mild {} g",
        fuel[1],
        fuel[0]
    );
}

#[test]
fn every_dp_option_evaluates_identically_through_the_public_qs_api() {
    // One implementation of eqs. 3–4: an option of the DP's list, decoded,
    // and the same control given to `QsModel::evaluate` (through
    // `HevProblem::evaluate`) agree to the last bit.
    let mut checked = 0;
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        for k in 0..p.samples() {
            let options = p.options(k);
            for (slot, list) in options.lists.iter().enumerate() {
                let (gear, on) = ((slot / 2) as u8, slot % 2 == 1);
                for o in list {
                    for (temp, soc) in [(35.0, 0.43), (88.0, 0.55)] {
                        let state_values = [temp, soc];
                        let disc = [u32::from(gear), u32::from(on)];
                        let via_dp = p.decode(k, &State::new(&state_values, &disc), o.id);
                        let control = p.option_control(gear, on, o);
                        let via_qs = p.evaluate(k, temp, soc, &control);
                        assert_eq!(
                            via_dp, via_qs,
                            "sample {k}, gear {gear}, on {on}, option {}",
                            o.id
                        );
                        if let Some(r) = via_qs {
                            let direct = p.qs().evaluate(
                                &p.demand().sample(k).unwrap(),
                                &QsState {
                                    coolant_temp_c: temp,
                                    soc,
                                },
                                &control,
                            );
                            assert_eq!(Some(r), direct);
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

/// One backward pass serves cases that differ only in the initial state:
/// the optimum of each initial coolant temperature (and, with an explicit
/// final soc, each initial soc) from a shared value function is exactly that
/// of a separate solve.
#[test]
fn a_shared_backward_pass_gives_exactly_the_optima_of_separate_solves() {
    let maps = AnalyticMaps { em2: true };
    let solver = crate::solver(&grids()).unwrap();
    let target = Criterion {
        soc_final: Some(0.5),
        ..criterion()
    };
    let cases = [(30.0, 0.5), (90.0, 0.5), (30.0, 0.48), (60.0, 0.53)];
    let shared_problem = HevProblem::new(&maps, demand(), target, grids()).unwrap();
    let shared = shared_problem
        .backward(&solver, &mut capsimo_dp::NoObserver)
        .unwrap();
    for (t0, soc0) in cases {
        let own = Criterion { soc0, ..target };
        assert!(own.same_backward(&target));
        let p = HevProblem::new(&maps, demand(), own, grids()).unwrap();
        let value = p.backward(&solver, &mut capsimo_dp::NoObserver).unwrap();
        let separate = p.optimum(&value, t0).unwrap();
        let from_shared = shared_problem.optimum_from(&shared, t0, soc0).unwrap();
        assert_eq!(from_shared, separate, "t0 {t0} °C, soc0 {soc0}");
    }
    // Charge sustaining: the target is soc0 itself, so soc0 changes the pass.
    let other_soc0 = Criterion {
        soc0: 0.52,
        ..criterion()
    };
    assert!(!criterion().same_backward(&other_soc0));
    assert!(criterion().same_backward(&criterion()));
    let other_weight = Criterion {
        c3_engine_switch: 0.0,
        ..criterion()
    };
    assert!(!criterion().same_backward(&other_weight));
}

/// The forward pass reads no grid tables (`prepare_forward_stage`): its
/// trajectory equals that of a forward pass given the backward pass's full
/// stage data.
#[test]
fn the_forward_pass_without_grid_tables_equals_one_with_them() {
    struct WithTables<'a>(&'a HevProblem<'a, AnalyticMaps>);
    impl Problem for WithTables<'_> {
        type StageData = FlowStage;
        fn state_space(&self) -> &capsimo_dp::StateSpace {
            self.0.state_space()
        }
        fn stages(&self) -> usize {
            self.0.stages()
        }
        fn prepare_stage(&self, stage: usize) -> FlowStage {
            self.0.prepare_stage(stage)
        }
        fn prepare_forward_stage(&self, stage: usize) -> FlowStage {
            self.0.prepare_stage(stage)
        }
        fn transitions<S: TransitionSink>(
            &self,
            stage: usize,
            data: &FlowStage,
            state: &State<'_>,
            sink: &mut S,
        ) {
            self.0.transitions(stage, data, state, sink);
        }
        fn terminal_cost(&self, state: &State<'_>) -> f64 {
            self.0.terminal_cost(state)
        }
        fn final_set(&self) -> capsimo_dp::FinalSet {
            self.0.final_set()
        }
        fn control_count(&self) -> u32 {
            self.0.control_count()
        }
    }
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let solver = crate::solver(&grids()).unwrap();
        let value = solver.backward(&p).unwrap();
        // From a grid point (the first stage then has grid tables to read).
        let x0 = Point::new(vec![60.0, 0.5], vec![0, 0]);
        let light = value.forward(&p, &x0).unwrap();
        let full = value.forward(&WithTables(&p), &x0).unwrap();
        assert_eq!(light, full, "em2 {em2}");
    }
}

#[test]
fn the_row_path_gives_exactly_the_point_by_point_solution() {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for em2 in [false, true] {
        let maps = AnalyticMaps { em2 };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let solver = crate::solver(&grids()).unwrap();
        let by_rows = solver.backward(&p).unwrap();
        let by_points = solver.backward(&capsimo_dp::PointByPoint(&p)).unwrap();
        for k in 0..=p.stages() {
            assert_eq!(
                bits(by_rows.cost_to_go(k).unwrap()),
                bits(by_points.cost_to_go(k).unwrap()),
                "em2 {em2}, stage {k}"
            );
            assert_eq!(
                bits(by_rows.level_set(k).unwrap()),
                bits(by_points.level_set(k).unwrap()),
                "em2 {em2}, stage {k}"
            );
        }
        assert_eq!(by_rows.stats().evaluations, by_points.stats().evaluations);
        assert_eq!(
            p.optimum(&by_rows, 30.0).unwrap(),
            p.optimum(&by_points, 30.0).unwrap()
        );
    }
}

#[test]
fn a_free_final_soc_or_a_window_relaxes_charge_sustaining_and_hard_bounds_hold() {
    use crate::FinalSoc;
    let maps = AnalyticMaps { em2: true };
    let fuel_g = |t: &capsimo_dp::Trajectory| {
        t.stage_costs.iter().sum::<f64>() // c1 = 1000/kg: grams plus the penalty terms
    };
    let run = |c: Criterion| {
        let p = HevProblem::new(&maps, demand(), c, grids()).unwrap();
        solve(&p)
    };
    let soc_end = |t: &capsimo_dp::Trajectory| t.states.last().unwrap().continuous[1];
    let sustaining = run(criterion());
    let floor = 0.44;
    let free = run(Criterion {
        final_soc: FinalSoc::Free,
        final_soc_floor: Some(floor),
        ..criterion()
    });
    // A superset of final states and no terminal term: never more costly.
    assert!(
        free.total_cost <= sustaining.total_cost + 1e-9,
        "{} > {}",
        free.total_cost,
        sustaining.total_cost
    );
    assert!(free.final_violations.is_empty());
    assert!(soc_end(&free) >= floor - 1e-9);
    assert!(
        soc_end(&free) < soc_end(&sustaining),
        "free {} sustaining {}",
        soc_end(&free),
        soc_end(&sustaining)
    );
    assert!(fuel_g(&free) < fuel_g(&sustaining));
    let window = run(Criterion {
        final_soc: FinalSoc::Window,
        final_soc_min: Some(0.47),
        final_soc_max: Some(0.48),
        ..criterion()
    });
    assert!(window.final_violations.is_empty());
    assert!(
        (0.47 - 1e-9..=0.48 + 1e-9).contains(&soc_end(&window)),
        "{}",
        soc_end(&window)
    );
    // Hard bounds: no step of the optimum leaves them.
    // (The unbounded optimum dips to 0.46 here.)
    let (lo, hi) = (0.475, 0.59);
    let bounded = run(Criterion {
        soc_hard_min: Some(lo),
        soc_hard_max: Some(hi),
        ..criterion()
    });
    for s in &bounded.states {
        assert!(
            (lo - 1e-9..=hi + 1e-9).contains(&s.continuous[1]),
            "soc {} outside",
            s.continuous[1]
        );
    }
    let unbounded_range = sustaining.states.iter().map(|s| s.continuous[1]);
    assert!(
        unbounded_range.clone().any(|s| s < lo || s > hi),
        "the bounds must bind for this test"
    );
}

#[test]
fn weighing_battery_wear_lowers_the_charge_throughput() {
    let maps = AnalyticMaps { em2: true };
    let battery = Some(capsimo_plant::BatteryFacts {
        capacity_ah: 6.5,
        nominal_voltage_v: 200.0,
    });
    let throughput = |c: Criterion| {
        let p = HevProblem::new(&maps, demand(), c, grids())
            .unwrap()
            .with_plant_facts(745.0, battery);
        let t = solve(&p);
        let socs: Vec<f64> = t.states.iter().map(|s| s.continuous[1]).collect();
        socs.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() * 6.5
    };
    let fuel_only = throughput(criterion());
    let worn = throughput(Criterion {
        c_wear_per_ah: 200.0,
        ..criterion()
    });
    assert!(
        worn < 0.8 * fuel_only,
        "wear-weighted {worn} A·h, fuel only {fuel_only} A·h"
    );
}

/// The optimum under `c`: its NOx (g, summed from the decoded trajectory's
/// flows) and its cost without the NOx term (fuel, soc and switching terms).
fn nox_and_rest(maps: &AnalyticMaps, c: Criterion) -> (f64, f64) {
    let fine = DpSettings {
        soc_points: 121,
        ice_torque_points: 13,
        em2_force_points: 13,
        ..grids()
    };
    let p = HevProblem::new(maps, demand(), c, fine).unwrap();
    let dp = solve(&p);
    let nox_g = p.trajectory(&dp).unwrap().engine_out_g(p.demand().h_s)[0];
    (nox_g, dp.total_cost - c.c_nox_per_g * nox_g)
}

#[test]
fn weighing_nox_trades_the_other_terms_for_nox_monotonically() {
    // The analytic engine's NOx per fuel rises with load: the fuel optimum
    // loads it, a NOx weight unloads it. For an exact optimiser of
    // J = R + w·NOx, w1 < w2 implies NOx(w2) <= NOx(w1) and R(w2) >= R(w1)
    // (add the two optimality inequalities); the DP meets it within its
    // grid's suboptimality, 0.1 % on this grid (on the coarser grid of the
    // other tests R falls by 0.3 % from w = 0 to 20). Fuel alone may fall
    // too: R also holds the terminal-soc term, and a short trip's final soc
    // moves its fuel.
    let maps = AnalyticMaps { em2: true };
    let mut points: Vec<(f64, f64, f64)> = Vec::new();
    for w in [0.0, 20.0, 100.0, 500.0] {
        let (nox, rest) = nox_and_rest(
            &maps,
            Criterion {
                c_nox_per_g: w,
                ..criterion()
            },
        );
        if let Some(&(_, n0, r0)) = points.last() {
            assert!(
                nox <= n0 * 1.001,
                "NOx rose: {points:?}, then ({w}, {nox}, {rest})"
            );
            assert!(
                rest >= r0 * 0.999,
                "the rest fell: {points:?}, then ({w}, {nox}, {rest})"
            );
        }
        points.push((w, nox, rest));
    }
    let (first, last) = (points[0], points[points.len() - 1]);
    assert!(last.1 < 0.8 * first.1, "NOx not cut by 20 %: {points:?}");
}

#[test]
fn the_wear_terms_soc_stress_weighs_charge_moved_far_from_half() {
    let b = capsimo_plant::BatteryFacts {
        capacity_ah: 10.0,
        nominal_voltage_v: 300.0,
    };
    let plain = Criterion {
        c_wear_per_ah: 1.0,
        ..criterion()
    }
    .stage_weights(745.0, Some(b));
    let stressed = Criterion {
        c_wear_per_ah: 1.0,
        wear_soc_stress: 3.0,
        ..criterion()
    }
    .stage_weights(745.0, Some(b));
    // 0.01 of soc is 0.1 A·h; at half charge the stress is 1.
    assert!((plain.soc_cost(0.3, 0.01) - 0.1).abs() < 1e-12);
    assert_eq!(stressed.soc_cost(0.495, 0.01), plain.soc_cost(0.495, 0.01));
    // Around soc 0.9 (middle of the step): 1 + 3·0.8² = 2.92 times.
    assert!((stressed.soc_cost(0.895, 0.01) - 0.1 * 2.92).abs() < 1e-12);
    assert!((stressed.soc_cost(0.105, -0.01) - 0.1 * 2.92).abs() < 1e-12);
    // Unweighted, the flow cost is c1 times the fuel bit for bit.
    let w = criterion().stage_weights(745.0, None);
    assert_eq!(
        w.flow_cost_per_s(2e-4, &[1e-6, 2e-6, 3e-6]),
        criterion().c1_fuel_per_kg * 2e-4
    );
    let nox = Criterion {
        c_nox_per_g: 50.0,
        ..criterion()
    }
    .stage_weights(745.0, None);
    assert!((nox.flow_cost_per_s(2e-4, &[1e-6, 2e-6, 3e-6]) - (0.2 + 50.0 * 1e-3)).abs() < 1e-12);
    let keys: Vec<_> = Criterion {
        c_nox_per_g: 1.0,
        c_co_per_g: 2.0,
        ..criterion()
    }
    .needs_emissions()
    .collect();
    assert_eq!(
        keys,
        [
            ("c_nox_per_g", capsimo_plant::Species::Nox),
            ("c_co_per_g", capsimo_plant::Species::Co)
        ]
    );
}

#[test]
fn stage_weights_collect_the_flow_linear_terms() {
    let b = capsimo_plant::BatteryFacts {
        capacity_ah: 10.0,
        nominal_voltage_v: 300.0,
    };
    // Eq. (6) alone: the fuel weight is c1 itself, bit for bit, and nothing on soc.
    let w = criterion().stage_weights(745.0, Some(b));
    assert_eq!(w.per_kg_fuel, criterion().c1_fuel_per_kg);
    assert_eq!((w.per_soc_drawn, w.per_soc_moved), (0.0, 0.0));
    assert_eq!(criterion().needs_battery(), None);
    let c = Criterion {
        c_co2_per_g: 0.5,
        c_energy_cost: 2.0,
        c_wear_per_ah: 3.0,
        ..criterion()
    };
    let w = c.stage_weights(750.0, Some(b));
    let per_kg = 1000.0 + 0.5 * 3.17 * 1000.0 + 2.0 * 1.80 * 1000.0 / 750.0;
    assert!((w.per_kg_fuel - per_kg).abs() < 1e-9);
    // One unit of soc is 3 kWh and 10 A·h here.
    assert!((w.per_soc_drawn - (0.5 * 250.0 + 2.0 * 0.30 / 0.90) * 3.0).abs() < 1e-9);
    assert!((w.per_soc_moved - 30.0).abs() < 1e-12);
    assert_eq!(c.needs_battery(), Some("c_wear_per_ah"));
}

#[test]
fn a_combined_car_can_brake_without_charging_the_battery() {
    // A full battery must still be able to slow down: every braking sample
    // offers friction braking alone (neutral, EM2 idle), and its transition
    // changes the soc by the auxiliary load only.
    let maps = AnalyticMaps { em2: true };
    let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
    let mut braking = 0;
    for k in (0..p.samples())
        .filter(|&k| p.demand().f_n[k] < 0.0 && p.demand().v_mps[k] >= STANDSTILL_MPS)
    {
        let options = p.options(k);
        let neutral_off = &options.lists[0];
        let friction = neutral_off
            .iter()
            .find(|o| o.point.f_em2_n == 0.0 && o.point.f_brk_n == p.demand().f_n[k]);
        let friction = friction.unwrap_or_else(|| panic!("sample {k}: no friction-only option"));
        let r = p
            .qs()
            .result(
                &p.demand().sample(k).unwrap(),
                &friction.point,
                &QsState {
                    coolant_temp_c: 60.0,
                    soc: 0.55,
                },
            )
            .expect("friction braking is feasible");
        assert!(
            r.soc_rate_per_s <= 0.0,
            "sample {k}: soc rate {} charges",
            r.soc_rate_per_s
        );
        braking += 1;
    }
    assert!(braking >= 5, "{braking} braking samples");
}

#[test]
fn a_full_plug_in_battery_brakes_by_friction_and_the_dp_stays_feasible() {
    // The plug-in case: soc 0.9 at the top of the DP grid, a free final soc,
    // and a car braking from 12 m/s, then driving the urban trip. Every
    // regenerative option would take the battery above the grid (infeasible)
    // while it is full; friction braking keeps the DP feasible.
    let mass = 1400.0;
    let mut demand = demand();
    for k in (0..12).rev() {
        let v = f64::from(k) + 0.5;
        demand.v_mps.insert(0, v);
        demand.f_n.insert(0, -mass + 150.0 + 0.4 * v * v);
    }
    let settings = DpSettings {
        soc_min: 0.4,
        soc_max: 0.9,
        soc_points: 51,
        ..grids()
    };
    let crit = Criterion {
        soc0: 0.9,
        soc_max: 0.9,
        final_soc: crate::FinalSoc::Free,
        final_soc_floor: Some(0.4),
        ..criterion()
    };
    let maps = AnalyticMaps { em2: true };
    let p = HevProblem::new(&maps, demand, crit, settings).unwrap();
    let solver = crate::solver(&settings).unwrap();
    let value = p.backward(&solver, &mut capsimo_dp::NoObserver).unwrap();
    let optimum = p
        .optimum(&value, 60.0)
        .expect("a feasible optimum from soc 0.9");
    assert!(optimum.cost.is_finite(), "{}", optimum.cost);
    let t = &optimum.trajectory;
    assert!(t.soc.iter().all(|&s| s <= 0.9 + 1e-9), "{:?}", t.soc);
    // Braking samples where the battery is full: regenerating as much as the
    // car can in neutral (EM2 braking) would take it above the grid. There
    // the friction brakes take the force (EM2 regenerates at most what fits).
    let h = p.demand().h_s;
    let mut full = 0;
    for k in (0..p.samples())
        .filter(|&k| p.demand().f_n[k] < 0.0 && p.demand().v_mps[k] >= STANDSTILL_MPS)
    {
        let state = QsState {
            coolant_temp_c: t.coolant_temp_c[k],
            soc: t.soc[k],
        };
        let sample = p.demand().sample(k).unwrap();
        let regen_per_s = p.options(k).lists[0]
            .iter()
            .filter_map(|o| p.qs().result(&sample, &o.point, &state))
            .map(|r| r.soc_rate_per_s)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(regen_per_s > 0.0, "sample {k}: no regenerative option");
        if t.soc[k] + regen_per_s * h > 0.9 {
            assert!(
                t.f_brk_n[k] < 0.0 && t.soc[k + 1] <= 0.9 + 1e-9,
                "sample {k} at soc {}: F_EM2 {} N, F_brk {} N of {} N",
                t.soc[k],
                t.f_em2_n[k],
                t.f_brk_n[k],
                p.demand().f_n[k]
            );
            full += 1;
        }
    }
    assert!(full >= 10, "{full} braking samples at a full battery");
    // The battery is used once it has room: the trip ends below where it began.
    assert!(t.soc[t.soc.len() - 1] < 0.9 - 0.01, "{:?}", t.soc);
}
