//! The tests against closed-form answers: a point mass with constant
//! tractive power P (force-capped at low speed), road load F0·cos θ + c·v² +
//! m·g·sin θ and its own speed controller, behind the black-box contract;
//! optionally with a battery boost of B watts on top of P while soc stays
//! above a floor, which the sustained figures must not count.

use capsimo_performance::{PerformanceError, PerformanceSpec, run_performance};
use capsimo_plant::{
    InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs,
    check_initial_state, check_inputs,
};

/// Mass, kg.
const M: f64 = 1200.0;
/// Tractive power, W.
const P: f64 = 60_000.0;
/// Force cap at low speed, N.
const F_MAX: f64 = 5000.0;
/// Rolling resistance on the flat, N.
const F0: f64 = 150.0;
/// Aerodynamic coefficient, N·s²/m².
const C: f64 = 0.4;
/// Gravity, m/s².
const G: f64 = 9.81;
/// Battery energy of the boosting variant, J (1 kWh).
const E_BATT_J: f64 = 3.6e6;
/// The boost stops at this soc, 1.
const SOC_FLOOR: f64 = 0.3;

/// The analytic plant: m dv/dt = F − F0·cos θ − c·v² − m·g·sin θ with
/// F = clamp(k·m·(v_dem − v) + F_road(v_dem), −F_MAX, min(F_MAX, (P + b)/v)),
/// b = `boost_w` while soc > [`SOC_FLOOR`] (else 0), the battery supplying
/// max(0, F·v − P).
struct Analytic {
    v: f64,
    soc: f64,
    t: f64,
    inputs: PlantInputs,
    ready: bool,
    boost_w: f64,
    soc_floor: f64,
}

fn road_n(v: f64, slope: f64) -> f64 {
    F0 * slope.cos() + C * v * v + M * G * slope.sin()
}

fn traction_max_n(v: f64) -> f64 {
    traction_max_with_n(v, P)
}

fn traction_max_with_n(v: f64, power_w: f64) -> f64 {
    F_MAX.min(power_w / v.max(1e-9))
}

impl Analytic {
    fn force(&self, v: f64, soc: f64) -> f64 {
        let i = &self.inputs;
        let boost = if soc > self.soc_floor {
            self.boost_w
        } else {
            0.0
        };
        let demand = 5.0 * M * (i.v_dem_mps - v) + road_n(i.v_dem_mps, i.slope_rad);
        demand.clamp(-F_MAX, traction_max_with_n(v, P + boost))
    }

    /// (dv/dt, dsoc/dt).
    fn rates(&self, v: f64, soc: f64) -> (f64, f64) {
        let f = self.force(v, soc);
        let battery_w = (f * v - P).max(0.0);
        (
            (f - road_n(v, self.inputs.slope_rad)) / M,
            -battery_w / E_BATT_J,
        )
    }
}

impl Plant for Analytic {
    fn info(&self) -> PlantInfo {
        PlantInfo {
            reports_battery_power: false,
            name: "analytic".into(),
            gears: 1,
            parts: capsimo_plant::Parts::MILD,
            split_commands: false,
            mass_kg: M,
            fuel_lhv_j_per_kg: 42.7e6,
            fuel_density_kg_per_m3: 745.0,
            battery: None,
            emissions: vec![],
            ratings: Default::default(),
            plug_in: false,
        }
    }
    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        check_initial_state(init)?;
        self.v = init.v_veh_mps;
        self.soc = init.soc;
        self.t = 0.0;
        self.inputs = PlantInputs {
            v_dem_mps: init.v_veh_mps,
            ..Default::default()
        };
        self.ready = true;
        Ok(())
    }
    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        check_inputs(inputs, &self.info())?;
        self.inputs = *inputs;
        Ok(())
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        // RK4 in steps of at most 1 ms.
        let n = (dt_s / 1e-3).ceil() as usize;
        let h = dt_s / n as f64;
        for _ in 0..n {
            let (v, s) = (self.v, self.soc);
            let k1 = self.rates(v, s);
            let k2 = self.rates(v + 0.5 * h * k1.0, s + 0.5 * h * k1.1);
            let k3 = self.rates(v + 0.5 * h * k2.0, s + 0.5 * h * k2.1);
            let k4 = self.rates(v + h * k3.0, s + h * k3.1);
            self.v += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            self.soc += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        self.t += dt_s;
        Ok(())
    }
    fn observe(&self) -> Observation {
        Observation {
            t_s: self.t,
            soc: self.soc,
            dsoc_dt_per_s: self.rates(self.v, self.soc).1,
            coolant_temp_c: 90.0,
            gear: 1,
            v_veh_mps: self.v,
            f_veh_n: self.force(self.v, self.soc),
            ..Default::default()
        }
    }
}

/// Analytic plants with a battery boost of `.0` W down to soc [`SOC_FLOOR`].
struct Boosting(f64);

/// Analytic plants without boost.
const FACTORY: Boosting = Boosting(0.0);

/// Analytic plants whose boost of `.0` W never stops (no soc floor): a
/// controller that drains its battery whenever the demand saturates.
struct Draining(f64);

impl PlantFactory for Draining {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(Analytic {
            v: 0.0,
            soc: 0.5,
            t: 0.0,
            inputs: PlantInputs::default(),
            ready: false,
            boost_w: self.0,
            soc_floor: f64::NEG_INFINITY,
        }))
    }
}

impl PlantFactory for Boosting {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(Analytic {
            v: 0.0,
            soc: 0.5,
            t: 0.0,
            inputs: PlantInputs::default(),
            ready: false,
            boost_w: self.0,
            soc_floor: SOC_FLOOR,
        }))
    }
}

/// Time from `v0` to `v1` (m/s) at full force, s: ∫ m dv / (F_max(v) − F_road(v))
/// by composite Simpson with 200 000 intervals.
fn accel_time_s(v0: f64, v1: f64) -> f64 {
    accel_time_with_s(v0, v1, P)
}

/// [`accel_time_s`] with tractive power `power_w` (W).
fn accel_time_with_s(v0: f64, v1: f64, power_w: f64) -> f64 {
    let f = |v: f64| M / (traction_max_with_n(v, power_w) - road_n(v, 0.0));
    let n = 200_000;
    let h = (v1 - v0) / n as f64;
    let mut sum = f(v0) + f(v1);
    for k in 1..n {
        let w = if k % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(v0 + k as f64 * h);
    }
    sum * h / 3.0
}

/// Speed where P = F_road(v)·v on the flat, m/s (bisection on the cubic).
fn top_speed_mps() -> f64 {
    let (mut lo, mut hi) = (1.0, 200.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if P > road_n(mid, 0.0) * mid {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Steepest grade at `v` (m/s), %: F0·cos θ + m·g·sin θ = F_max(v) − c·v², so
/// θ = asin(rhs / R) − φ with R = √(F0² + (m g)²), φ = atan2(F0, m g).
fn steepest_grade_pct(v: f64) -> f64 {
    let rhs = traction_max_n(v) - C * v * v;
    let mg = M * G;
    let r = (F0 * F0 + mg * mg).sqrt();
    let theta = (rhs / r).asin() - F0.atan2(mg);
    100.0 * theta.tan()
}

fn within(actual: f64, expected: f64, rel: f64) -> bool {
    (actual - expected).abs() <= rel * expected.abs()
}

#[test]
fn the_figures_match_the_closed_forms_within_one_percent() {
    let spec = PerformanceSpec::default();
    let p = run_performance(&FACTORY, &spec, 0.5).unwrap();
    for (key, v0, v1) in [
        ("accel_0_50_s", 0.0, 50.0),
        ("accel_0_100_s", 0.0, 100.0),
        ("accel_80_120_s", 80.0, 120.0),
    ] {
        let expected = accel_time_s(v0 / 3.6, v1 / 3.6);
        let got = p.value(key).unwrap();
        assert!(
            within(got, expected, 0.01),
            "{key}: {got} s vs {expected} s"
        );
    }
    let top = top_speed_mps() * 3.6;
    let got = p.value("top_speed_kmh").unwrap();
    assert!(within(got, top, 0.01), "top speed {got} vs {top} km/h");
    for v in [50.0, 100.0] {
        let expected = steepest_grade_pct(v / 3.6);
        let key = format!("grade_pct_at_{v}kmh");
        let got = p.value(&key).unwrap();
        assert!(within(got, expected, 0.01), "{key}: {got} vs {expected} %");
    }
    // The force cap matters at 50 km/h (P/v = 4320 N < 5000 N: power-limited)
    // and the 0-50 run crosses from the force cap to the power limit at
    // P/F_MAX = 43.2 km/h: both regimes are in the answers above.
    const { assert!(P / F_MAX * 3.6 < 50.0) };
}

#[test]
fn a_battery_boost_speeds_the_acceleration_but_not_the_sustained_figures() {
    // 30 kW of boost from a 1 kWh battery: 0.2 of soc lasts 24 s at full boost,
    // longer than the acceleration runs (which see P + B) and far shorter
    // than "indefinitely" (the top speed and the grades see P alone).
    let boost = 30_000.0;
    let p = run_performance(&Boosting(boost), &PerformanceSpec::default(), 0.5).unwrap();
    for (key, v0, v1) in [
        ("accel_0_100_s", 0.0, 100.0),
        ("accel_80_120_s", 80.0, 120.0),
    ] {
        let expected = accel_time_with_s(v0 / 3.6, v1 / 3.6, P + boost);
        let got = p.value(key).unwrap();
        assert!(
            within(got, expected, 0.01),
            "{key}: {got} s vs {expected} s"
        );
    }
    let top = top_speed_mps() * 3.6;
    let got = p.value("top_speed_kmh").unwrap();
    assert!(
        within(got, top, 0.01),
        "top speed {got} vs {top} km/h (engine alone)"
    );
    let expected = steepest_grade_pct(100.0 / 3.6);
    let got = p.value("grade_pct_at_100kmh").unwrap();
    assert!(
        within(got, expected, 0.01),
        "grade at 100 km/h: {got} vs {expected} %"
    );
}

#[test]
fn a_speed_held_only_by_draining_the_battery_is_not_the_top_speed() {
    // The full demand settles at the top speed of P + B with the battery
    // draining for good; the sustained top speed is that of P alone (found
    // below the full-demand speed, where the controller needs no boost).
    let spec = PerformanceSpec {
        accel: false,
        grade_at_kmh: vec![],
        ..Default::default()
    };
    let p = run_performance(&Draining(30_000.0), &spec, 0.5).unwrap();
    let top = top_speed_mps() * 3.6;
    let got = p.value("top_speed_kmh").unwrap();
    assert!(
        within(got, top, 0.01),
        "top speed {got} vs {top} km/h (engine alone)"
    );
}

#[test]
fn a_grade_above_the_top_speed_and_a_time_cap_are_named() {
    let spec = PerformanceSpec {
        accel: false,
        grade_at_kmh: vec![250.0],
        ..Default::default()
    };
    let p = run_performance(&FACTORY, &spec, 0.5).unwrap();
    let top = p.value("top_speed_kmh").unwrap();
    let f = p.figure("grade_pct_at_250kmh").unwrap();
    assert_eq!(f.value, None);
    let msg = f.error.as_deref().unwrap();
    assert!(
        msg.contains("250 km/h is above the plant's top speed")
            && msg.contains(&format!("{top:.1} km/h")),
        "{msg}"
    );
    // 0-100 takes ~9.7 s: a 5 s cap names the test, the cap and the speed reached.
    let spec = PerformanceSpec {
        top_speed: false,
        grade_at_kmh: vec![],
        time_cap_s: 5.0,
        ..Default::default()
    };
    let p = run_performance(&FACTORY, &spec, 0.5).unwrap();
    let msg = p.figure("accel_0_100_s").unwrap().error.clone().unwrap();
    assert!(
        msg.starts_with("accel_0_100_s: no answer within the cap of 5 s")
            && msg.contains("(time_cap_s)"),
        "{msg}"
    );
    assert!(p.value("accel_0_50_s").is_some());
}

#[test]
fn a_non_plug_in_plant_has_no_electric_range() {
    let spec = PerformanceSpec {
        electric_range_cycle: Some("nedc".into()),
        ..Default::default()
    };
    let err = run_performance(&FACTORY, &spec, 0.5).unwrap_err();
    assert!(
        matches!(&err, PerformanceError::NotPlugIn { plant } if plant == "analytic"),
        "{err}"
    );
    assert!(err.to_string().contains("not a plug-in"), "{err}");
}
