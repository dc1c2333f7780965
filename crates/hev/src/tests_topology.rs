//! Tests of the HEV problem for the topologies beside the hybrids: the
//! conventional car (no EM1, EM2 or battery; with and without stop/start)
//! and the series car (no gearbox), on closed-form maps.

use capsimo_dp::Observer;
use capsimo_qsmodel::testing::AnalyticTopology;
use capsimo_qsmodel::{PowertrainMaps, QsControl, SampleDemand};

use crate::solve::solver;
use crate::{Criterion, Demand, DpSettings, HevProblem, Optimum};

struct Quiet;
impl Observer for Quiet {}

/// A tiny trip: stand, pull away, cruise, brake, stand (7 samples of 1 s).
fn tiny_demand() -> Demand {
    let mass = 1400.0;
    let v: Vec<f64> = vec![0.0, 1.0, 3.0, 5.0, 5.0, 3.0, 0.0];
    let a: Vec<f64> = vec![0.0, 2.0, 2.0, 2.0, 0.0, -2.0, 0.0];
    let f = v
        .iter()
        .zip(&a)
        .map(|(&v, &a)| {
            if v > 0.0 {
                mass * a + 150.0 + 0.4 * v * v
            } else {
                0.0
            }
        })
        .collect();
    Demand {
        v_mps: v,
        f_n: f,
        h_s: 1.0,
    }
}

fn settings() -> DpSettings {
    DpSettings {
        soc_min: 0.4,
        soc_max: 0.6,
        soc_points: 21,
        coolant_min_c: 20.0,
        coolant_max_c: 100.0,
        coolant_points: 81,
        ice_torque_points: 9,
        em2_force_points: 9,
        series_speed_points: 4,
        memory_limit_gib: 1.0,
    }
}

fn criterion() -> Criterion {
    Criterion {
        c3_engine_switch: 0.3,
        c4_gear_shift: 0.05,
        ..Criterion::default()
    }
}

fn optimum<M: PowertrainMaps>(p: &HevProblem<'_, M>, t0_c: f64) -> Optimum {
    let solver = solver(p.settings()).unwrap();
    let value = p.backward(&solver, &mut Quiet).unwrap();
    p.optimum(&value, t0_c).unwrap()
}

/// The controls of a conventional car in one sample, found from the QS
/// model's public API rather than the DP's option lists: the gear, and
/// whether the engine runs. Running in gear it gives the shaft torque;
/// running in neutral or standing it idles; stopped in gear it is dragged.
fn conventional_control<M: PowertrainMaps>(
    p: &HevProblem<'_, M>,
    d: &SampleDemand,
    gear: u8,
    on: bool,
) -> Option<QsControl> {
    let maps = p.qs().maps();
    let coupled = gear > 0 && !d.standstill();
    if !on && !coupled && !maps.parts().stop_start {
        return None; // the engine cannot stop
    }
    let (tau_ice_nm, omega_s_rad_s) = match (on, coupled) {
        (true, true) => (p.qs().in_gear(gear, d, 0.0)?.1.tau_s_nm, 0.0),
        (true, false) => (0.0, maps.ice_speed_range().0),
        (false, _) => (0.0, 0.0),
    };
    Some(QsControl {
        gear,
        engine_on: on,
        tau_ice_nm,
        f_em2_n: 0.0,
        omega_s_rad_s,
    })
}

/// The least cost over every sequence of gears and engine states (the
/// switch penalties of eq. 6 included), from neutral with the engine off.
fn brute_force<M: PowertrainMaps>(
    p: &HevProblem<'_, M>,
    k: usize,
    (gear, on): (u8, bool),
    temp_c: f64,
) -> f64 {
    let demand = p.demand();
    if k == demand.len() {
        return 0.0;
    }
    let c = p.criterion();
    let s = p.settings();
    let d = demand.sample(k).unwrap();
    let weights = c.stage_weights(745.0, None);
    let mut best = f64::INFINITY;
    for next_gear in gear.saturating_sub(6)..=(gear + 2).min(p.gears()) {
        for next_on in [false, true] {
            let Some(control) = conventional_control(p, &d, next_gear, next_on) else {
                continue;
            };
            let Some(r) = p.evaluate(k, temp_c, 0.5, &control) else {
                continue;
            };
            let switch = c.c3_engine_switch * f64::from(u8::from(next_on != on))
                + c.c4_gear_shift * f64::from(u8::from(next_gear != gear));
            let flow = weights.flow_cost_per_s(r.fuel_kg_s, &r.engine_out_kg_s);
            let next_temp =
                (temp_c + r.coolant_rate_k_s * demand.h_s).clamp(s.coolant_min_c, s.coolant_max_c);
            let rest = brute_force(p, k + 1, (next_gear, next_on), next_temp);
            best = best.min((switch + flow) * demand.h_s + rest);
        }
    }
    best
}

#[test]
fn the_dp_over_a_conventional_car_equals_brute_force_on_a_tiny_cycle() {
    for stop_start in [false, true] {
        let maps = AnalyticTopology::conventional(stop_start);
        let p = HevProblem::new(&maps, tiny_demand(), criterion(), settings()).unwrap();
        for t0 in [40.0, 90.0] {
            let dp = optimum(&p, t0).cost;
            let exact = brute_force(&p, 0, (0, false), t0);
            assert!(
                (dp - exact).abs() <= 1e-9 * exact.abs(),
                "stop/start {stop_start}, T0 {t0} degC: DP {dp} vs brute force {exact}"
            );
        }
    }
}

#[test]
fn a_conventional_optimum_uses_no_part_the_car_lacks_and_stops_only_with_stop_start() {
    let mut fuel = Vec::new();
    for stop_start in [false, true] {
        let maps = AnalyticTopology::conventional(stop_start);
        let p = HevProblem::new(&maps, crate::tests::demand(), criterion(), settings()).unwrap();
        let o = optimum(&p, 60.0);
        let t = &o.trajectory;
        assert!(t.soc.iter().all(|&s| s == 0.5), "soc moved: {:?}", t.soc);
        assert!(t.tau_em1_nm.iter().all(|&x| x == 0.0), "{:?}", t.tau_em1_nm);
        assert!(t.f_em2_n.iter().all(|&x| x == 0.0), "{:?}", t.f_em2_n);
        // Standing at the start (3 s) and the end (8 s, longer than a
        // restart's penalty is worth in idle fuel): the engine idles
        // without stop/start and is stopped with it.
        let standing = [0, t.len() - 1];
        for k in standing {
            assert_eq!(
                t.engine_on[k], !stop_start,
                "sample {k}, stop/start {stop_start}"
            );
        }
        fuel.push(t.fuel_kg_s.iter().sum::<f64>());
    }
    assert!(fuel[1] < fuel[0], "stop/start saves nothing: {fuel:?}");
}

#[test]
fn a_series_optimum_never_has_a_gear_and_its_generator_takes_the_engine_torque() {
    let maps = AnalyticTopology::series();
    let mut c = criterion();
    c.final_soc_tolerance = 0.02;
    let p = HevProblem::new(&maps, crate::tests::demand(), c, settings()).unwrap();
    assert_eq!(p.gears(), 0);
    let o = optimum(&p, 60.0);
    let t = &o.trajectory;
    assert!(t.gear.iter().all(|&g| g == 0), "{:?}", t.gear);
    assert!(t.f_trn_n.iter().all(|&f| f == 0.0), "{:?}", t.f_trn_n);
    assert!(t.engine_on.iter().any(|&on| on), "the engine never ran");
    for k in 0..t.len() {
        if t.engine_on[k] {
            assert!(t.omega_s_rad_s[k] > 0.0);
            assert!(
                (t.tau_em1_nm[k] + t.tau_ice_nm[k]).abs() < 1e-9,
                "sample {k}"
            );
        }
        // EM2 alone drives the wheels; the brakes only brake.
        assert!(t.f_brk_n[k] <= 0.0);
        if t.f_veh_n[k] > 0.0 {
            assert!((t.f_em2_n[k] - t.f_veh_n[k]).abs() < 1e-9, "sample {k}");
        }
    }
}

#[test]
fn a_topology_capsimo_cannot_optimise_is_refused_naming_what_is_missing() {
    let mut maps = AnalyticTopology::conventional(true);
    maps.parts.em2 = true;
    let e = HevProblem::new(&maps, tiny_demand(), criterion(), settings())
        .err()
        .expect("EM2 without a battery is refused");
    let m = e.to_string();
    assert!(m.contains("has_battery = false"), "{m}");
}
