//! The QS model against the reference plant: steady states of the dynamic
//! plant at points off the map grid are reproduced by interpolation.

use std::sync::OnceLock;

use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::{Enables, InitialState, Observation, Plant, PlantFactory, PlantInputs};
use capsimo_qsmodel::{GeneratorOptions, MapGenerator, MapGrids, MapSet, NoObserver};

fn factory() -> ReferencePlantFactory {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../plants/compact-combined.toml"
    );
    ReferencePlantFactory::from_file(path.as_ref()).unwrap()
}

/// The default map set of the plant, generated once for all tests.
fn maps() -> &'static MapSet {
    static MAPS: OnceLock<MapSet> = OnceLock::new();
    MAPS.get_or_init(|| {
        let f = factory();
        let generator =
            MapGenerator::new(&f, MapGrids::default(), GeneratorOptions::default()).unwrap();
        generator.generate(&NoObserver).unwrap().0
    })
}

/// Holds `inputs` for `seconds`, keeping the coolant at `temp_c` with the
/// external rate (as the map generator does); returns the last observation
/// and the natural coolant rate.
fn settle(
    plant: &mut dyn Plant,
    mut inputs: PlantInputs,
    temp_c: f64,
    seconds: f64,
) -> (Observation, f64) {
    let dt = 0.05;
    let mut obs = plant.observe();
    for _ in 0..(seconds / dt) as usize {
        let natural = obs.dcoolant_dt_k_per_s - inputs.coolant_ext_k_per_s;
        inputs.coolant_ext_k_per_s = -natural - 4.0 * (obs.coolant_temp_c - temp_c);
        plant.set_inputs(&inputs).unwrap();
        plant.advance(dt).unwrap();
        obs = plant.observe();
    }
    (obs, obs.dcoolant_dt_k_per_s - inputs.coolant_ext_k_per_s)
}

#[test]
fn engine_and_transmission_steady_states_off_the_grid() {
    let f = factory();
    let m = maps();
    let mut checked = 0;
    // (gear, shaft speed rad/s, load torque N·m, coolant °C): between grid nodes.
    for (gear, omega, tau_load, temp) in [
        (4_u8, 250.0, 35.0, 85.0),
        (3, 330.0, 55.0, 65.0),
        (5, 215.0, 75.0, 90.0),
    ] {
        let ratio = m.info.ratios_rad_per_m[usize::from(gear) - 1];
        let v = omega / ratio;
        let mut plant = f.create().unwrap();
        plant
            .reset(&InitialState {
                soc: 0.5,
                coolant_temp_c: temp,
                v_veh_mps: v,
            })
            .unwrap();
        let inputs = PlantInputs {
            enables: Enables::ICE_MAP,
            gear_hold: Some(gear),
            v_dem_mps: v,
            tau_load_nm: tau_load,
            ..PlantInputs::default()
        };
        let (obs, natural_rate) = settle(plant.as_mut(), inputs, temp, 40.0);
        assert!((obs.v_veh_mps - v).abs() < 0.2, "speed held");
        let q = m
            .ice
            .eval(obs.omega_s_rad_s, obs.tau_s_nm, obs.coolant_temp_c)
            .expect("inside the map");
        let rel = (q.fuel_kg_s - obs.fuel_flow_kg_s).abs() / obs.fuel_flow_kg_s;
        assert!(
            rel < 0.03,
            "fuel at ({:.1} rad/s, {:.1} N·m, {:.1} °C): map {} vs plant {} ({:.2} %)",
            obs.omega_s_rad_s,
            obs.tau_s_nm,
            obs.coolant_temp_c,
            q.fuel_kg_s,
            obs.fuel_flow_kg_s,
            rel * 100.0
        );
        // Below the thermostat band the coolant rate is smooth in T; inside it
        // (85–95 °C) a 10 K map grid cannot follow the opening thermostat.
        if temp < 80.0 {
            assert!(
                (q.dtemp_k_per_s - natural_rate).abs() < 0.02 + 0.05 * natural_rate.abs(),
                "coolant rate: map {} vs plant {natural_rate}",
                q.dtemp_k_per_s
            );
        }
        // The transmission map at the same operating point: ω_s and τ_s from F_veh.
        let t = m
            .trn
            .as_ref()
            .expect("a gearbox")
            .eval(gear, obs.v_veh_mps, obs.f_veh_n)
            .expect("inside the trn map");
        assert!(
            (t.omega_s_rad_s - obs.omega_s_rad_s).abs() < 0.01 * obs.omega_s_rad_s,
            "ω_s {} vs {}",
            t.omega_s_rad_s,
            obs.omega_s_rad_s
        );
        // τ_s also carries tau_load, which the transmission does not see.
        let tau_trn = obs.tau_s_nm - tau_load;
        assert!(
            (t.tau_s_nm - tau_trn).abs() < 1.0 + 0.03 * tau_trn.abs(),
            "τ_s {} vs {}",
            t.tau_s_nm,
            tau_trn
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// The lower torque bound of `f_ICE` is the engine's drag (motoring friction
/// with fuel cut), which the QS model uses for a stopped engine in gear: it
/// must match the plant's friction at every grid node, cold ones included
/// (the sweep ends there without settling, so the bound is bisected).
#[test]
fn ice_drag_bound_is_the_plant_friction() {
    let f = factory();
    let m = maps();
    let engine = &f.params().engine;
    let axes = m.ice.map().axes();
    let mut checked = 0;
    for w in axes[0].nodes() {
        for t in axes[1].nodes() {
            let (drag, _) = m.ice.torque_bounds(w, t);
            if !drag.is_finite() {
                continue;
            }
            let friction = engine.friction_nm(w, t);
            // Four bisections of a 10 N·m step: within 10/16 N·m, and never beyond.
            assert!(
                drag >= -friction - 0.05 && drag <= -friction + 10.0 / 16.0 + 0.05,
                "drag at {w} rad/s, {t} °C: map {drag:.2} N·m, plant -{friction:.2} N·m"
            );
            checked += 1;
        }
    }
    assert!(
        checked >= axes[0].len() * axes[1].len() - 2,
        "only {checked} nodes hold a bound"
    );
}

/// EM2 alone cannot carry the road load above its battery-limited top speed
/// (150 A of discharge: 25-30 kW at the terminals, so 36.5 m/s at soc 0.3 and
/// 38.6-39.1 m/s at 0.5-0.7, whereas its torque curve would reach ~50 m/s),
/// yet every smaller force is within its reach there, e.g. boosting the front
/// at 41 or 45 m/s. The `f_EM2` lines whose zero-load point fails must start
/// at a helping load: bounds at every node, the upper one the battery-limited
/// force (below the road load at those speeds).
#[test]
fn em2_map_covers_speeds_above_its_electric_top_speed() {
    let f = factory();
    let m = maps();
    let p = f.params();
    let (b, m2, r) = (
        p.battery.as_ref().unwrap(),
        p.em2.as_ref().unwrap(),
        p.vehicle.wheel_radius_m,
    );
    let em2 = m.em2.as_ref().expect("combined plant");
    let axes = em2.map().axes();
    let mut beyond = 0;
    for v in axes[0].nodes() {
        for soc in axes[1].nodes() {
            let (lo, hi) = em2.force_bounds(v, soc);
            assert!(
                lo < -500.0 && hi > 400.0,
                "v {v} m/s, soc {soc}: bounds [{lo:.1}, {hi:.1}] N"
            );
            // Largest steady EM2 force: 150 A with the polarisation settled
            // (u_rc = R_p·I), the auxiliary load first, then the machine's losses.
            let i = b.max_discharge_current_a;
            let res = b.resistance_ohm(soc, 1.0) + b.polarization_resistance_ohm();
            let p_em2 = i * (b.ocv_v(soc) - res * i) - b.aux_power_w;
            let w2 = v / r * m2.reduction_ratio;
            let tau = m2.torque_for_power_nm(p_em2, w2).min(m2.max_torque_nm(w2));
            let f_batt = tau * m2.reduction_ratio / r;
            let road = p.vehicle.road_load_n(v, 0.0);
            if road > f_batt {
                // Four bisections of a 250 N step (twice their resolution), never beyond.
                assert!(
                    hi <= f_batt + 5.0 && hi >= f_batt - 2.0 * 250.0 / 16.0,
                    "v {v} m/s, soc {soc}: upper bound {hi:.1} N, battery limit {f_batt:.1} N"
                );
                beyond += 1;
            }
        }
    }
    // 37 m/s at soc 0.3, 41 and 45 m/s at every soc.
    assert_eq!(beyond, 7);
}

/// Likewise EM1 alone cannot drag the unfuelled engine and drive the car at
/// the highest shaft speeds (its torque curve falls to 37-28 N·m at 520-600
/// rad/s, the hot drag is ~30 N·m): `f_EM1` must still hold its torque range
/// there, up to the torque curve.
#[test]
fn em1_map_covers_the_highest_shaft_speeds() {
    let f = factory();
    let m = maps();
    let e = f.params().em1.as_ref().unwrap();
    let axes = m.em1.as_ref().expect("EM1").map().axes();
    let mut checked = 0;
    for w in axes[0].nodes().into_iter().filter(|&w| w >= 480.0) {
        for soc in axes[1].nodes() {
            let (lo, hi) = m.em1.as_ref().expect("EM1").torque_bounds(w, soc);
            let curve = e.max_torque_nm(w);
            // The key subtracts f_ICE's drag bound at the held temperature,
            // not the plant's exact friction: within 2 N·m of the curve.
            assert!(
                (hi - curve).abs() < 2.0 && (lo + e.max_regen_nm(w)).abs() < 2.0,
                "{w} rad/s, soc {soc}: bounds [{lo:.1}, {hi:.1}] N·m, curve {curve:.1} N·m"
            );
            checked += 1;
        }
    }
    // 480, 520, 560 and 600 rad/s at every soc.
    assert_eq!(checked, 12);
}

/// EM1's soc rates along a row of socs from the map's soc nodes
/// (`QsModel::em1_soc_rates`, what the DP's stage tables use) equal the
/// soc-by-soc evaluation (`QsModel::em1_part`) up to rounding, with the same
/// infeasible socs — for running and dragged engines, motoring and braking
/// (the dragged-braking branch, whose torque depends on soc), and socs
/// beyond the map's soc axis.
#[test]
fn em1_soc_rows_from_the_map_nodes_equal_the_soc_by_soc_lookup() {
    use capsimo_qsmodel::{OperatingPoint, QsModel};
    let maps = maps();
    let qs = QsModel::new(maps);
    // The draws are powers (the plant reports its battery power): a floor of
    // 10 W is about 1e-6 1/s of soc rate for the reference pack (a few MJ).
    assert!(qs.draws_are_powers());
    let floor = 10.0;
    let socs: Vec<f64> = (0..=100).map(|i| 0.25 + 0.005 * f64::from(i)).collect();
    let (mut compared, mut feasible) = (0, 0);
    for omega in [20.0, 80.0, 150.0, 260.0, 410.0, 590.0] {
        for tau_s in [-180.0, -90.0, -30.0, -2.0, 0.0, 15.0, 60.0, 140.0, 230.0] {
            for (tau_ice_point, tau_ice) in [
                (50.0, 50.0),
                (0.0, 0.0),
                (120.0, 120.0),
                (f64::NAN, -25.0), // dragged at its drag torque
            ] {
                let point = OperatingPoint {
                    omega_s_rad_s: omega,
                    tau_s_nm: tau_s,
                    tau_ice_nm: tau_ice_point,
                    f_em2_n: 0.0,
                    f_trn_n: 10.0 * tau_s,
                    f_brk_n: 0.0,
                };
                let row = qs.em1_draws(&point, tau_ice, &socs);
                for (&s, &r) in socs.iter().zip(&row) {
                    let direct = qs.em1_part(&point, tau_ice, s).map_or(f64::NAN, |p| p.draw);
                    compared += 1;
                    if direct.is_nan() {
                        assert!(
                            r.is_nan(),
                            "ω {omega}, τ_s {tau_s}, τ_ICE {tau_ice}, soc {s}: {r} but infeasible"
                        );
                        continue;
                    }
                    feasible += 1;
                    assert!(
                        (r - direct).abs() <= 1e-12 * direct.abs().max(floor),
                        "ω {omega}, τ_s {tau_s}, τ_ICE {tau_ice}, soc {s}: row {r}, direct {direct}"
                    );
                }
            }
        }
    }
    assert!(
        feasible > compared / 3,
        "{feasible} of {compared} feasible: too few to test"
    );
}
