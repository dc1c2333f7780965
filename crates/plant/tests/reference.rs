//! Physics and contract tests of the reference plants (issue 3 acceptance).

use capsimo_plant::{
    Cycle, CycleRun, Enables, InitialState, Plant, PlantError, PlantInputs, ReferencePlant,
    SimulateOptions, SplitCommand, simulate_cycle,
};

fn path(kind: &str) -> String {
    format!(
        "{}/../../plants/compact-{kind}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn plant(kind: &str) -> ReferencePlant {
    ReferencePlant::from_file(path(kind).as_ref()).unwrap()
}

fn init(t0: f64, v: f64) -> InitialState {
    InitialState {
        soc: 0.5,
        coolant_temp_c: t0,
        v_veh_mps: v,
    }
}

/// Drives `p` over a shipped cycle from standstill at coolant `t0` °C.
fn drive(p: &mut ReferencePlant, cycle: &str, t0: f64) -> CycleRun {
    simulate_cycle(
        p,
        &Cycle::shipped(cycle).unwrap(),
        &init(t0, 0.0),
        &SimulateOptions::default(),
    )
    .unwrap()
}

const CYCLES: [&str; 5] = ["nedc", "wltc_3b", "udds", "hwfet", "us06"];

#[test]
fn both_plants_follow_every_cycle_within_2_kmh_hot_and_cold() {
    for kind in ["combined", "mild"] {
        for cycle in CYCLES {
            for t0 in [30.0, 90.0] {
                let mut p = plant(kind);
                let run = drive(&mut p, cycle, t0);
                let err_kmh = run.max_speed_error_mps * 3.6;
                assert!(
                    err_kmh < 2.0,
                    "{kind} {cycle} T0 {t0}: {err_kmh:.2} km/h at t = {} s",
                    run.max_speed_error_t_s
                );
                assert!(run.fuel_kg > 0.0);
                let soc = run.soc_final();
                assert!((0.3..0.8).contains(&soc), "{kind} {cycle}: final soc {soc}");
            }
        }
    }
}

fn nedc(kind: &str, t0: f64) -> (f64, ReferencePlant) {
    let mut p = plant(kind);
    let run = drive(&mut p, "nedc", t0);
    (run.fuel_l_per_100km(), p)
}

#[test]
fn nedc_fuel_is_plausible_and_the_combined_plant_is_no_worse() {
    for t0 in [30.0, 90.0] {
        let (combined, _) = nedc("combined", t0);
        let (mild, _) = nedc("mild", t0);
        assert!(
            (3.0..7.0).contains(&combined),
            "combined T0 {t0}: {combined:.2} L/100 km"
        );
        assert!(
            (3.0..7.0).contains(&mild),
            "mild T0 {t0}: {mild:.2} L/100 km"
        );
        assert!(
            combined <= mild,
            "T0 {t0}: combined {combined:.2} > mild {mild:.2} L/100 km"
        );
    }
}

#[test]
fn a_cold_start_costs_more_fuel_than_a_hot_start() {
    for kind in ["combined", "mild"] {
        let (cold, _) = nedc(kind, 30.0);
        let (hot, _) = nedc(kind, 95.0);
        assert!(
            cold > 1.02 * hot,
            "{kind}: cold {cold:.3} vs hot {hot:.3} L/100 km"
        );
    }
}

/// Stored + dissipated energy balances the sources over a whole cycle.
#[test]
fn energy_balance_closes_over_a_cycle() {
    for kind in ["combined", "mild"] {
        for cycle in ["nedc", "us06"] {
            let mut p = plant(kind);
            let run = drive(&mut p, cycle, 30.0);
            let soc0 = run.init.soc;
            let l = p.ledger();
            // Battery energy from the soc change and the OCV table, independent of the ledger.
            let b = p.params().battery.as_ref().unwrap();
            let soc1 = run.soc_final();
            let n = 2000;
            let mut e_batt = 0.0;
            for i in 0..n {
                let s = soc0 + (soc1 - soc0) * (i as f64 + 0.5) / n as f64;
                let ocv =
                    interp(&b.soc_breakpoints, &b.cell_ocv_v, s) * f64::from(b.cells_in_series);
                e_batt -= ocv * b.capacity_ah * 3600.0 * (soc1 - soc0) / n as f64;
            }
            assert!(
                (e_batt - l.battery_chemical_j).abs()
                    < 0.01 * l.battery_chemical_j.abs().max(0.01 * l.fuel_j),
                "{kind} {cycle}: battery {e_batt} vs ledger {}",
                l.battery_chemical_j
            );
            let sources = l.fuel_j + e_batt;
            let stored = p.mechanical_energy_j() + p.polarization_energy_j();
            let sinks = stored + l.dissipated_j();
            let rel = (sources - sinks).abs() / l.fuel_j;
            assert!(
                rel < 0.01,
                "{kind} {cycle}: sources {sources:.0} J, sinks {sinks:.0} J ({:.3} %)",
                rel * 100.0
            );
            // The road work the cycle needs is a sizeable share of the fuel energy.
            assert!(
                l.road_j > 0.1 * l.fuel_j && l.road_j < 0.5 * l.fuel_j,
                "{kind} {cycle}: road {} fuel {}",
                l.road_j,
                l.fuel_j
            );
            // The contract's trapezoidal fuel agrees with the ledger.
            let lhv = p.params().engine.fuel_lhv_j_per_kg;
            assert!((run.fuel_kg * lhv - l.fuel_j).abs() < 0.01 * l.fuel_j);
        }
    }
}

fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs
        .iter()
        .position(|&b| b >= x)
        .unwrap_or(xs.len() - 1)
        .max(1);
    let w = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + w * (ys[i] - ys[i - 1])
}

/// Coasting in neutral with everything off follows `m_eq dv/dt = -(F_r + c v²)`,
/// whose closed form is `v(t) = sqrt(a/b) tan(atan(v0 sqrt(b/a)) - sqrt(ab) t)`.
#[test]
fn coast_down_from_100_kmh_matches_the_road_load_equation() {
    for kind in ["combined", "mild"] {
        let mut p = plant(kind);
        let v0 = 100.0 / 3.6;
        p.reset(&init(90.0, v0)).unwrap();
        let off = Enables {
            ice: false,
            em1: false,
            em2: false,
            brake: false,
        };
        p.set_inputs(&PlantInputs {
            enables: off,
            gear_hold: Some(0),
            v_dem_mps: 0.0,
            ..Default::default()
        })
        .unwrap();
        let par = p.params().clone();
        let veh = &par.vehicle;
        let r = veh.wheel_radius_m;
        let mut j = 4.0 * veh.wheel_inertia_kg_m2;
        if let Some(em2) = &par.em2 {
            j += em2.inertia_kg_m2 * em2.reduction_ratio.powi(2);
        }
        let m_eq = veh.mass_kg + j / (r * r);
        let a = veh.rolling_coefficient * veh.mass_kg * veh.gravity_m_per_s2 / m_eq;
        let b = 0.5 * veh.air_density_kg_per_m3 * veh.drag_area_m2 / m_eq;
        for k in 1..=6 {
            p.advance(10.0).unwrap();
            let t = 10.0 * k as f64;
            let exact = (a / b).sqrt() * ((v0 * (b / a).sqrt()).atan() - (a * b).sqrt() * t).tan();
            let v = p.observe().v_veh_mps;
            assert!(
                (v - exact).abs() < 1e-4 * v0,
                "{kind} t {t}: v {v} vs {exact}"
            );
            assert_eq!(p.observe().f_veh_n, 0.0);
        }
        // It really slows down: ~100 -> ~60 km/h within a minute.
        assert!(p.observe().v_veh_mps < 0.75 * v0);
    }
}

/// Runs the plant at constant inputs, returns the observations over the last
/// `window` seconds (sampled each 0.5 s).
fn settle(
    p: &mut ReferencePlant,
    inputs: &PlantInputs,
    total: f64,
    window: f64,
) -> Vec<capsimo_plant::Observation> {
    p.set_inputs(inputs).unwrap();
    let mut out = Vec::new();
    let mut t = 0.0;
    while t < total {
        p.advance(0.5).unwrap();
        t += 0.5;
        if t > total - window {
            out.push(p.observe());
        }
    }
    out
}

fn span(obs: &[capsimo_plant::Observation], f: impl Fn(&capsimo_plant::Observation) -> f64) -> f64 {
    let (lo, hi) = obs
        .iter()
        .map(&f)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    hi - lo
}

fn assert_settled(name: &str, obs: &[capsimo_plant::Observation], battery_a: f64) {
    let last = obs.last().unwrap();
    assert!(
        span(obs, |o| o.v_veh_mps) < 2e-3,
        "{name}: v not settled {}",
        span(obs, |o| o.v_veh_mps)
    );
    assert!(
        span(obs, |o| o.omega_s_rad_s) < 0.05,
        "{name}: omega_s not settled"
    );
    assert!(
        span(obs, |o| o.tau_s_nm) < 0.2,
        "{name}: tau_s not settled {}",
        span(obs, |o| o.tau_s_nm)
    );
    assert!(
        span(obs, |o| o.f_veh_n) < 2.0,
        "{name}: F_veh not settled {}",
        span(obs, |o| o.f_veh_n)
    );
    assert!(
        span(obs, |o| o.fuel_flow_kg_s) < 1e-3 * last.fuel_flow_kg_s.max(1e-4),
        "{name}: fuel not settled"
    );
    // The battery's RC branch (30 s) relaxes slowly: 1 % of the current's rate.
    let rate = battery_a.abs() / (7.0 * 3600.0);
    assert!(
        span(obs, |o| o.dsoc_dt_per_s) < 0.01 * rate + 1e-7,
        "{name}: dsoc/dt not settled {} (rate {rate})",
        span(obs, |o| o.dsoc_dt_per_s)
    );
}

/// Holds soc as the tool does: `steps` steps of 0.25 s, each cancelling the
/// observed d soc/dt with the external rate.
fn hold_soc(p: &mut ReferencePlant, inputs: &mut PlantInputs, steps: usize) {
    for _ in 0..steps {
        inputs.soc_ext_per_s -= p.observe().dsoc_dt_per_s;
        p.set_inputs(inputs).unwrap();
        p.advance(0.25).unwrap();
    }
}

/// Which kept state a map point holds with its external rate.
enum Held {
    Coolant,
    Soc,
}

/// One map point as the generator runs it: reset at the speed, constant
/// inputs, the held state's external rate refined three times, then 20 s more.
/// Returns the plant, the final inputs and the observations of the last 5 s.
fn map_point(
    kind: &str,
    v: f64,
    mut inputs: PlantInputs,
    held: Held,
) -> (ReferencePlant, PlantInputs, Vec<capsimo_plant::Observation>) {
    let mut p = plant(kind);
    p.reset(&init(90.0, v)).unwrap();
    for _ in 0..3 {
        let o = *settle(&mut p, &inputs, 10.0, 1.0).last().unwrap();
        match held {
            Held::Coolant => inputs.coolant_ext_k_per_s -= o.dcoolant_dt_k_per_s,
            Held::Soc => inputs.soc_ext_per_s -= o.dsoc_dt_per_s,
        }
    }
    let obs = settle(&mut p, &inputs, 20.0, 5.0);
    (p, inputs, obs)
}

#[test]
fn f_ice_pattern_settles_and_only_the_engine_drives() {
    for kind in ["combined", "mild"] {
        for (gear, v, tau_load) in [(3u8, 12.0, 20.0), (5, 25.0, -15.0), (2, 8.0, 60.0)] {
            let inputs = PlantInputs {
                enables: Enables::ICE_MAP,
                gear_hold: Some(gear),
                tau_load_nm: tau_load,
                v_dem_mps: v,
                ..Default::default()
            };
            let (p, _, obs) = map_point(kind, v, inputs, Held::Coolant);
            let name = format!("{kind} f_ICE g{gear} v{v} tau_load {tau_load}");
            assert_settled(&name, &obs, p.internals().battery_current_a);
            let o = obs.last().unwrap();
            assert_eq!(o.gear, gear);
            assert!((o.v_veh_mps - v).abs() < 0.01, "{name}: v {}", o.v_veh_mps);
            assert!(o.dcoolant_dt_k_per_s.abs() < 1e-5, "{name}: T not held");
            assert!(o.fuel_flow_kg_s > 0.0, "{name}: no fuel");
            let i = p.internals();
            assert_eq!(i.em1_nm, 0.0, "{name}");
            assert_eq!(i.em2_nm, 0.0, "{name}");
            // Steady state: the shaft torque is the engine torque.
            assert!(
                (o.tau_s_nm - i.ice_nm).abs() < 0.05,
                "{name}: tau_s {} vs ice {}",
                o.tau_s_nm,
                i.ice_nm
            );
            // Only the aux load drains the battery.
            let aux_rate = p.params().aux_power_w()
                / (270.0 * p.params().battery.as_ref().unwrap().capacity_ah * 3600.0);
            assert!(
                o.dsoc_dt_per_s < 0.0 && o.dsoc_dt_per_s > -2.0 * aux_rate,
                "{name}: dsoc {}",
                o.dsoc_dt_per_s
            );
        }
    }
}

#[test]
fn f_em1_pattern_settles_drags_the_unfuelled_engine_and_holds_soc() {
    for kind in ["combined", "mild"] {
        for (gear, v, tau_load) in [(3u8, 12.0, 10.0), (4, 18.0, -30.0)] {
            let inputs = PlantInputs {
                enables: Enables::EM1_MAP,
                gear_hold: Some(gear),
                tau_load_nm: tau_load,
                v_dem_mps: v,
                ..Default::default()
            };
            let (mut p, mut inputs, obs) = map_point(kind, v, inputs, Held::Soc);
            let name = format!("{kind} f_EM1 g{gear} v{v} tau_load {tau_load}");
            assert_settled(&name, &obs, p.internals().battery_current_a);
            let o = obs.last().unwrap();
            assert_eq!(o.fuel_flow_kg_s, 0.0, "{name}");
            assert!((o.v_veh_mps - v).abs() < 0.01, "{name}");
            let i = p.internals();
            assert!(i.ice_nm < 0.0, "{name}: the engine is dragged");
            assert!((o.tau_s_nm - (i.ice_nm + i.em1_nm)).abs() < 0.05, "{name}");
            // Holding soc as the tool does (cancelling d soc/dt each step) keeps it constant.
            let soc_before = p.observe().soc;
            hold_soc(&mut p, &mut inputs, 80);
            let soc = p.observe().soc;
            assert!(
                (soc - soc_before).abs() < 1e-6,
                "{name}: soc moved {}",
                soc - soc_before
            );
        }
    }
}

#[test]
fn holding_soc_with_the_external_rate_keeps_it_constant() {
    let mut p = plant("combined");
    p.reset(&init(90.0, 14.0)).unwrap();
    let mut inputs = PlantInputs {
        enables: Enables::EM2_MAP,
        v_dem_mps: 14.0,
        f_load_n: 150.0,
        ..Default::default()
    };
    settle(&mut p, &inputs, 10.0, 1.0);
    // The tool cancels d soc/dt with the external rate, as the map generator does.
    let soc0 = p.observe().soc;
    hold_soc(&mut p, &mut inputs, 400);
    assert!(
        inputs.soc_ext_per_s > 1e-5,
        "the external rate replaces a real discharge"
    );
    assert!(
        (p.observe().soc - soc0).abs() < 1e-6,
        "soc drift {}",
        p.observe().soc - soc0
    );
}

#[test]
fn f_trn_pattern_settles_in_every_gear() {
    for kind in ["combined", "mild"] {
        for gear in 1..=6u8 {
            let v = [4.0, 7.0, 11.0, 15.0, 19.0, 21.0][usize::from(gear) - 1];
            for f_load in [0.0, 400.0] {
                let mut p = plant(kind);
                p.reset(&init(90.0, v)).unwrap();
                let inputs = PlantInputs {
                    enables: Enables::TRN_MAP,
                    gear_hold: Some(gear),
                    f_load_n: f_load,
                    v_dem_mps: v,
                    ..Default::default()
                };
                let obs = settle(&mut p, &inputs, 40.0, 5.0);
                let name = format!("{kind} f_trn g{gear} v{v} F_load {f_load}");
                let o = obs.last().unwrap();
                assert!(
                    span(&obs, |o| o.v_veh_mps) < 2e-3 && span(&obs, |o| o.tau_s_nm) < 0.2,
                    "{name}: not settled"
                );
                assert_eq!(o.gear, gear);
                assert!((o.v_veh_mps - v).abs() < 0.01, "{name}: v {}", o.v_veh_mps);
                let ratio =
                    p.params().driveline.as_ref().unwrap().gear_ratios[usize::from(gear) - 1];
                assert!(
                    (o.omega_s_rad_s - ratio * v / p.params().vehicle.wheel_radius_m).abs() < 0.05,
                    "{name}: omega_s"
                );
                // Positive shaft power covers the wheel power plus transmission losses.
                assert!(
                    o.tau_s_nm * o.omega_s_rad_s > o.f_veh_n * o.v_veh_mps,
                    "{name}"
                );
            }
        }
    }
}

#[test]
fn f_em2_pattern_settles_with_the_front_driveline_idle() {
    let mut p = plant("combined");
    for (v, f_load) in [(5.0, 300.0), (15.0, 0.0), (25.0, -1200.0), (10.0, -2500.0)] {
        p.reset(&init(90.0, v)).unwrap();
        let inputs = PlantInputs {
            enables: Enables::EM2_MAP,
            gear_hold: None,
            f_load_n: f_load,
            v_dem_mps: v,
            ..Default::default()
        };
        let obs = settle(&mut p, &inputs, 30.0, 5.0);
        let name = format!("f_EM2 v{v} F_load {f_load}");
        assert_settled(&name, &obs, p.internals().battery_current_a);
        let o = obs.last().unwrap();
        let i = p.internals();
        assert!((o.v_veh_mps - v).abs() < 0.01, "{name}: v {}", o.v_veh_mps);
        assert_eq!(i.front_n, 0.0, "{name}");
        assert_eq!(i.brake_n, 0.0, "{name}");
        assert!(
            o.omega_s_rad_s.abs() < 1e-2,
            "{name}: engine still turning {}",
            o.omega_s_rad_s
        );
        assert!((o.f_veh_n - i.em2_n).abs() < 1e-9, "{name}");
        if f_load < 0.0 {
            assert!(o.dsoc_dt_per_s > 0.0, "{name}: regeneration charges");
        }
    }
}

#[test]
fn series_mode_in_neutral_holds_an_engine_speed() {
    let mut p = plant("combined");
    p.reset(&InitialState {
        soc: 0.4,
        coolant_temp_c: 90.0,
        v_veh_mps: 0.0,
    })
    .unwrap();
    let inputs = PlantInputs {
        gear_hold: Some(0),
        v_dem_mps: 0.0,
        ..Default::default()
    };
    let obs = settle(&mut p, &inputs, 20.0, 5.0);
    let o = obs.last().unwrap();
    assert!(o.fuel_flow_kg_s > 0.0 && o.omega_s_rad_s > 100.0, "{o:?}");
    assert!(span(&obs, |o| o.omega_s_rad_s) < 0.05);
    assert!(o.dsoc_dt_per_s > 0.0, "standstill charging");
    // The commanded shaft speed replaces the controller's choice.
    let split = SplitCommand {
        shaft_speed_rad_s: Some(250.0),
        ice_torque_nm: Some(60.0),
        engine_on: Some(true),
        em2_force_n: None,
    };
    let obs = settle(&mut p, &PlantInputs { split, ..inputs }, 10.0, 2.0);
    let o = obs.last().unwrap();
    assert!((o.omega_s_rad_s - 250.0).abs() < 0.5, "{}", o.omega_s_rad_s);
    assert!((p.internals().ice_nm - 60.0).abs() < 1e-9);
}

#[test]
fn disabling_the_ice_at_speed_slows_the_car_unless_an_em_drives() {
    for kind in ["combined", "mild"] {
        let mut p = plant(kind);
        let v = 80.0 / 3.6;
        p.reset(&init(90.0, v)).unwrap();
        settle(
            &mut p,
            &PlantInputs {
                v_dem_mps: v,
                ..Default::default()
            },
            10.0,
            0.5,
        );
        let only_brake = Enables {
            ice: false,
            em1: false,
            em2: false,
            brake: true,
        };
        settle(
            &mut p,
            &PlantInputs {
                enables: only_brake,
                v_dem_mps: v,
                ..Default::default()
            },
            10.0,
            0.5,
        );
        assert!(
            p.observe().v_veh_mps < v - 1.5,
            "{kind}: {}",
            p.observe().v_veh_mps
        );
        assert_eq!(p.observe().fuel_flow_kg_s, 0.0);
    }
    // EM2 alone holds the speed; so does EM1 (dragging the engine).
    for (kind, enables) in [
        (
            "combined",
            Enables {
                ice: false,
                em1: false,
                em2: true,
                brake: true,
            },
        ),
        ("mild", Enables::EM1_MAP),
    ] {
        let mut p = plant(kind);
        let v = 60.0 / 3.6;
        p.reset(&init(90.0, v)).unwrap();
        settle(
            &mut p,
            &PlantInputs {
                enables,
                v_dem_mps: v,
                ..Default::default()
            },
            20.0,
            0.5,
        );
        assert!(
            (p.observe().v_veh_mps - v).abs() < 0.05,
            "{kind}: {}",
            p.observe().v_veh_mps
        );
        assert_eq!(p.observe().fuel_flow_kg_s, 0.0);
    }
}

#[test]
fn gear_hold_holds_and_disabled_sources_give_no_torque_over_a_cycle() {
    let cycle = Cycle::shipped("udds").unwrap();
    for kind in ["combined", "mild"] {
        let mut p = plant(kind);
        p.reset(&init(60.0, 0.0)).unwrap();
        let enables = Enables {
            ice: true,
            em1: false,
            em2: true,
            brake: false,
        };
        let mut t = 0.0;
        while t < 600.0 {
            let (v, _) = cycle.at(t + 0.1);
            p.set_inputs(&PlantInputs {
                enables,
                gear_hold: Some(3),
                v_dem_mps: v,
                ..Default::default()
            })
            .unwrap();
            p.advance(0.1).unwrap();
            t += 0.1;
            let i = p.internals();
            assert_eq!(p.observe().gear, 3, "{kind} t {t}");
            assert_eq!(i.em1_nm, 0.0, "{kind} t {t}");
            assert_eq!(i.brake_n, 0.0, "{kind} t {t}");
        }
        let mut p = plant(kind);
        p.reset(&init(60.0, 10.0)).unwrap();
        let no_ice = Enables {
            ice: false,
            em1: true,
            em2: true,
            brake: true,
        };
        for k in 0..300 {
            let v = 10.0 + 3.0 * (k as f64 * 0.05).sin();
            p.set_inputs(&PlantInputs {
                enables: no_ice,
                v_dem_mps: v,
                ..Default::default()
            })
            .unwrap();
            p.advance(0.1).unwrap();
            assert_eq!(p.observe().fuel_flow_kg_s, 0.0);
            assert!(!p.internals().engine_fuelled);
        }
    }
}

#[test]
fn replayed_split_commands_are_honoured_while_the_driver_closes_the_loop() {
    let mut p = plant("combined");
    let v = 15.0;
    p.reset(&init(90.0, v)).unwrap();
    let split = SplitCommand {
        ice_torque_nm: Some(80.0),
        em2_force_n: Some(200.0),
        engine_on: Some(true),
        shaft_speed_rad_s: None,
    };
    let obs = settle(
        &mut p,
        &PlantInputs {
            gear_hold: Some(4),
            v_dem_mps: v,
            split,
            ..Default::default()
        },
        20.0,
        2.0,
    );
    let o = obs.last().unwrap();
    let i = p.internals();
    assert!((o.v_veh_mps - v).abs() < 0.01);
    assert!((i.ice_nm - 80.0).abs() < 1e-9, "{}", i.ice_nm);
    assert!((i.em2_n - 200.0).abs() < 1.0, "{}", i.em2_n);
    // EM1 takes the remainder: it generates the surplus of the engine.
    assert!(i.em1_nm < 0.0);
    assert!((o.tau_s_nm - (i.ice_nm + i.em1_nm)).abs() < 0.05);
}

#[test]
fn advance_handles_any_step_and_keeps_the_tick_phase() {
    let run = |dt: f64| {
        let mut p = plant("mild");
        p.reset(&init(90.0, 0.0)).unwrap();
        p.set_inputs(&PlantInputs {
            v_dem_mps: 10.0,
            ..Default::default()
        })
        .unwrap();
        let n = (20.0 / dt).round() as usize;
        for _ in 0..n {
            p.advance(dt).unwrap();
        }
        p.observe()
    };
    let a = run(0.1);
    for dt in [0.0125, 0.032, 0.08, 0.25, 1.0] {
        let b = run(dt);
        assert!((b.t_s - 20.0).abs() < 1e-9, "dt {dt}: t {}", b.t_s);
        assert!(
            (a.v_veh_mps - b.v_veh_mps).abs() < 1e-4,
            "dt {dt}: {} vs {}",
            a.v_veh_mps,
            b.v_veh_mps
        );
        assert!((a.soc - b.soc).abs() < 1e-6, "dt {dt}: {a:?} vs {b:?}");
    }
}

#[test]
fn the_plant_must_be_reset_and_rejects_bad_steps() {
    let mut p = plant("combined");
    assert!(matches!(p.advance(0.1), Err(PlantError::NotReset)));
    assert!(matches!(
        p.set_inputs(&PlantInputs::default()),
        Err(PlantError::NotReset)
    ));
    p.reset(&init(20.0, 0.0)).unwrap();
    assert!(matches!(
        p.advance(0.0),
        Err(PlantError::InvalidInput { .. })
    ));
    assert!(matches!(
        p.advance(f64::NAN),
        Err(PlantError::InvalidInput { .. })
    ));
    assert!(
        p.reset(&InitialState {
            soc: 1.5,
            ..init(20.0, 0.0)
        })
        .is_err()
    );
    let info = p.info();
    assert_eq!(info.gears, 6);
    assert!(info.parts.em2 && info.split_commands);
    assert!(!plant("mild").info().parts.em2);
}

/// What the QS model needs when the ICE is off: the coolant's cooling rate vs
/// T, by convection only (the crank-driven pump stands still).
#[test]
fn a_stopped_engine_cools_by_convection_only() {
    let mut p = plant("combined");
    let th = p.params().thermal.clone();
    let mut last = 0.0;
    for t0 in [40.0, 70.0, 90.0, 100.0] {
        p.reset(&init(t0, 0.0)).unwrap();
        let off = Enables {
            ice: false,
            em1: false,
            em2: false,
            brake: true,
        };
        p.set_inputs(&PlantInputs {
            enables: off,
            v_dem_mps: 0.0,
            ..Default::default()
        })
        .unwrap();
        p.advance(1.0).unwrap();
        let o = p.observe();
        let expected = -th.convection_conductance_w_per_k * (o.coolant_temp_c - th.ambient_temp_c)
            / th.capacity_j_per_k;
        assert!(
            (o.dcoolant_dt_k_per_s - expected).abs() < 1e-9,
            "T {t0}: {} vs {expected}",
            o.dcoolant_dt_k_per_s
        );
        assert!(o.dcoolant_dt_k_per_s < last, "faster cooling when hotter");
        last = o.dcoolant_dt_k_per_s;
    }
}

/// A split command that asks a running engine for torque at launch (gear
/// held, wheels still below the engine's lowest speed) is honoured: the
/// clutch slips with the engine fuelled at its lowest speed, as the QS model
/// assumes — the engine is not dragged up unfuelled with the wheels.
#[test]
fn a_commanded_engine_torque_at_launch_slips_the_clutch_with_the_engine_fuelled() {
    for kind in ["mild", "combined"] {
        let mut p = plant(kind);
        p.reset(&init(60.0, 0.0)).unwrap();
        let mut inputs = PlantInputs {
            gear_hold: Some(2),
            split: SplitCommand {
                engine_on: Some(true),
                ice_torque_nm: Some(60.0),
                ..SplitCommand::default()
            },
            ..PlantInputs::default()
        };
        let dt = 0.05;
        let mut fuelled_slipping = 0;
        for i in 1..=40 {
            inputs.v_dem_mps = 1.0 * (i as f64 * dt); // 1 m/s² launch: 2 m/s after 2 s
            p.set_inputs(&inputs).unwrap();
            p.advance(dt).unwrap();
            let o = p.observe();
            let gearbox_speed = o.v_veh_mps * p.params().driveline.as_ref().unwrap().gear_ratios[1]
                / p.params().vehicle.wheel_radius_m;
            if i as f64 * dt >= 1.0 {
                let inside = p.internals();
                assert!(
                    inside.engine_fuelled,
                    "{kind}: engine not fuelled at t = {:.2} s (ω_s {:.1} rad/s)",
                    o.t_s, o.omega_s_rad_s
                );
                assert!(
                    o.omega_s_rad_s >= p.params().engine.min_fuel_speed_rad_s,
                    "{kind}: ω_s {:.1} rad/s below the fuel speed",
                    o.omega_s_rad_s
                );
                fuelled_slipping += usize::from(gearbox_speed < o.omega_s_rad_s - 5.0);
            }
        }
        assert!(
            fuelled_slipping > 10,
            "{kind}: the clutch should slip while the wheels are slow ({fuelled_slipping} samples)"
        );
        assert!(
            (p.observe().v_veh_mps - 2.0).abs() < 0.3,
            "{kind}: the launch follows the demand"
        );
    }
}

/// The engine-out flows follow the plant file's `[engine.emissions]` at
/// every sample of a cold NEDC: zero without fuel, HC and CO their index
/// times the fuel flow times the cold factor (linear from 20 °C to 85 °C),
/// NOx within the table's range.
#[test]
fn engine_out_flows_follow_the_emission_indices_and_the_cold_factor() {
    let mut p = plant("combined");
    let info = p.info();
    assert_eq!(info.emissions, capsimo_plant::Species::ALL.to_vec());
    let run = drive(&mut p, "nedc", 30.0);
    let factor = |t: f64, cold: f64| 1.0 + (cold - 1.0) * ((85.0 - t) / 65.0).clamp(0.0, 1.0);
    let (mut fuelled, mut nox_g) = (0, 0.0);
    for o in &run.samples {
        let [nox, hc, co] = o.engine_out_kg_s;
        let fuel = o.fuel_flow_kg_s;
        if fuel <= 0.0 {
            assert_eq!(
                o.engine_out_kg_s, [0.0; 3],
                "t = {} s: no fuel, no emissions",
                o.t_s
            );
            continue;
        }
        fuelled += 1;
        let t = o.coolant_temp_c;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(
            close(hc, 8.3e-3 * factor(t, 2.0) * fuel),
            "HC at t = {} s",
            o.t_s
        );
        assert!(
            close(co, 84.5e-3 * factor(t, 2.5) * fuel),
            "CO at t = {} s",
            o.t_s
        );
        let index = nox / fuel / factor(t, 0.8) * 1e3;
        assert!(
            (0.0..=28.1 + 1e-9).contains(&index),
            "NOx index {index} g/kg at t = {} s",
            o.t_s
        );
        nox_g += nox;
    }
    assert!(fuelled > 100 && nox_g > 0.0, "{fuelled} fuelled samples");
    assert!(run.engine_out_kg[0] > 0.0 && run.engine_out_kg[1] > 0.0);
    // Without the table the plant reports none.
    let text = std::fs::read_to_string(path("combined")).unwrap();
    let start = text.find("[engine.emissions]").unwrap();
    let end = text[start..].find("[thermal]").unwrap() + start;
    let without = format!("{}{}", &text[..start], &text[end..]);
    let q = capsimo_plant::PlantParams::from_toml_str(&without, "c".as_ref()).unwrap();
    let q = ReferencePlant::new(q).unwrap();
    assert!(q.info().emissions.is_empty());
}

/// Standing in gear with the engine commanded to charge and nothing
/// demanded, the clutch stays open: the engine's torque goes to EM1 (the
/// battery charges), none to the wheels held by the brakes.
#[test]
fn a_car_held_in_gear_does_not_creep_against_its_brakes() {
    let mut p = plant("combined");
    p.reset(&init(60.0, 0.0)).unwrap();
    let inputs = PlantInputs {
        gear_hold: Some(1),
        split: SplitCommand {
            engine_on: Some(true),
            ice_torque_nm: Some(34.0),
            ..Default::default()
        },
        v_dem_mps: 0.0,
        ..PlantInputs::default()
    };
    p.set_inputs(&inputs).unwrap();
    for _ in 0..50 {
        p.advance(0.1).unwrap();
    }
    let o = p.observe();
    assert!(
        o.v_veh_mps.abs() < 0.01,
        "the car moved: {} m/s",
        o.v_veh_mps
    );
    assert!(
        o.tau_s_nm.abs() < 0.5,
        "the clutch transmits {} N·m",
        o.tau_s_nm
    );
    assert!(o.fuel_flow_kg_s > 0.0 && o.dsoc_dt_per_s > 0.0, "{o:?}");
}
