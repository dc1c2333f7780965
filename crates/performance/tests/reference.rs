//! The tests on the reference plants (crates/plant/src/reference): monotone
//! in the engine's size, never faster than the energy bound, at full demand,
//! and the electric range of the plug-in plant.

use capsimo_performance::{PerformanceError, PerformanceSpec, run_performance};
use capsimo_plant::PlantParams;
use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::reference::sizing::Component;

fn params(file: &str) -> PlantParams {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../plants")
        .join(file);
    PlantParams::load(&path).unwrap()
}

/// The combined plant with its engine scaled by `s` (the mass following).
fn engine_scaled(s: f64) -> PlantParams {
    let mut p = params("compact-combined.toml");
    let kg = p.scale_power(Component::Engine, s).unwrap();
    p.add_mass(kg);
    p
}

/// m·v²/(2·P_max) for v = 100 km/h, with P_max the sum of the sources' peak
/// powers: no car of that mass and power reaches 100 km/h sooner, s.
fn energy_bound_0_100_s(p: &PlantParams) -> f64 {
    let kw: f64 = Component::ALL
        .iter()
        .filter_map(|&c| p.peak_power_kw(c))
        .sum();
    let v = 100.0 / 3.6;
    p.vehicle.mass_kg * v * v / (2.0 * kw * 1000.0)
}

#[test]
fn a_smaller_engine_is_slower_and_climbs_less_and_never_beats_the_energy_bound() {
    let spec = PerformanceSpec {
        top_speed: false,
        grade_at_kmh: vec![100.0],
        ..Default::default()
    };
    let mut figures = Vec::new();
    for s in [1.0, 0.6] {
        let p = engine_scaled(s);
        let bound = energy_bound_0_100_s(&p);
        let perf = run_performance(&ReferencePlantFactory::new(p).unwrap(), &spec, 0.5).unwrap();
        let t = perf.value("accel_0_100_s").unwrap();
        assert!(
            t > bound,
            "engine x{s}: 0-100 in {t} s beats the bound {bound} s"
        );
        figures.push((t, perf.value("grade_pct_at_100kmh").unwrap()));
    }
    let ((t_full, g_full), (t_small, g_small)) = (figures[0], figures[1]);
    assert!(
        t_small > t_full,
        "0-100: x0.6 {t_small} s vs x1.0 {t_full} s"
    );
    assert!(
        g_small < g_full,
        "grade at 100 km/h: x0.6 {g_small} % vs x1.0 {g_full} %"
    );
}

#[test]
fn the_acceleration_runs_are_at_full_demand() {
    // A demand 100 or 300 km/h above the target gives the same times: the
    // driver saturates, so the plant delivers all it can.
    let run = |margin: f64| {
        let spec = PerformanceSpec {
            top_speed: false,
            grade_at_kmh: vec![],
            demand_margin_kmh: margin,
            ..Default::default()
        };
        let f = ReferencePlantFactory::new(params("compact-mild.toml")).unwrap();
        run_performance(&f, &spec, 0.5).unwrap()
    };
    let (a, b) = (run(100.0), run(300.0));
    for key in ["accel_0_50_s", "accel_0_100_s", "accel_80_120_s"] {
        let (x, y) = (a.value(key).unwrap(), b.value(key).unwrap());
        assert!((x - y).abs() <= 0.005 * x, "{key}: {x} s vs {y} s");
    }
}

#[test]
fn the_electric_range_ends_at_the_soc_floor_and_is_named_on_a_hybrid() {
    let range = |floor: f64| {
        let spec = PerformanceSpec {
            accel: false,
            top_speed: false,
            grade_at_kmh: vec![],
            electric_range_cycle: Some("wltc_3b".into()),
            electric_range_soc_floor: Some(floor),
            ..Default::default()
        };
        let f = ReferencePlantFactory::new(params("compact-combined-plugin.toml")).unwrap();
        run_performance(&f, &spec, 0.9)
            .unwrap()
            .value("electric_range_km")
            .unwrap()
    };
    let (long, short) = (range(0.3), range(0.6));
    // 9.4 kWh x 0.6 of soc at ~0.15 kWh/km on the WLTC: tens of km.
    assert!(long > 15.0 && long < 80.0, "{long} km");
    assert!(
        short < 0.6 * long,
        "floor 0.6: {short} km vs floor 0.3: {long} km"
    );
    let spec = PerformanceSpec {
        electric_range_cycle: Some("wltc_3b".into()),
        ..Default::default()
    };
    let f = ReferencePlantFactory::new(params("compact-mild.toml")).unwrap();
    let err = run_performance(&f, &spec, 0.5).unwrap_err();
    assert!(matches!(err, PerformanceError::NotPlugIn { .. }), "{err}");
}

/// The steepest grade the engine alone can hold at `v` (m/s): its peak power
/// through the driveline against the road load and the climbing force, %.
fn engine_grade_bound_pct(p: &PlantParams, v: f64) -> f64 {
    let kw = p.peak_power_kw(Component::Engine).unwrap();
    let veh = &p.vehicle;
    let m = veh.mass_kg;
    let g = veh.gravity_m_per_s2;
    let drag = 0.5 * veh.air_density_kg_per_m3 * veh.drag_area_m2 * v * v;
    // sin θ from m g (sin θ + c_r cos θ) ≤ η P / v − drag, with cos θ ≈ 1
    // (an upper bound: cos θ < 1 only lowers the rolling resistance a little).
    let sin = (p.driveline.as_ref().unwrap().efficiency * kw * 1000.0 / v - drag) / (m * g)
        - veh.rolling_coefficient;
    100.0 * sin / (1.0 - sin * sin).sqrt()
}

#[test]
fn a_grade_is_climbed_in_the_best_gear_and_never_beyond_the_engines_power() {
    let p = params("compact-combined.toml");
    let factory = ReferencePlantFactory::new(p.clone()).unwrap();
    let grade = |any_gear: bool| {
        let spec = PerformanceSpec {
            accel: false,
            top_speed: false,
            grade_at_kmh: vec![100.0],
            grade_any_gear: any_gear,
            ..Default::default()
        };
        let perf = run_performance(&factory, &spec, 0.5).unwrap();
        perf.value("grade_pct_at_100kmh").unwrap()
    };
    let (own, any) = (grade(false), grade(true));
    // The reference ECU's schedule keeps 6th gear at 100 km/h under load
    // (it counts EM1's torque as reserve), where the engine gives about half
    // its peak power: a held lower gear climbs much more.
    assert!(
        any > own + 5.0,
        "any gear {any} % vs own shift logic {own} %"
    );
    let bound = engine_grade_bound_pct(&p, 100.0 / 3.6);
    assert!(
        any < bound,
        "any gear {any} % beyond the engine's {bound} %"
    );
    assert!(
        any > 0.8 * bound,
        "any gear {any} % far below the engine's {bound} %"
    );
}
