//! The conventional, stop/start and series reference plants (issue 27):
//! they load, follow the cycles with their own controllers, and book their
//! energy honestly.

use capsimo_plant::{
    Cycle, CycleRun, Enables, InitialState, Plant, PlantInputs, ReferencePlant, SimulateOptions,
    SplitCommand, simulate_cycle,
};

fn path(name: &str) -> String {
    format!("{}/../../plants/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn plant(name: &str) -> ReferencePlant {
    ReferencePlant::from_file(path(name).as_ref()).unwrap()
}

fn drive(p: &mut ReferencePlant, cycle: &str, t0: f64) -> CycleRun {
    let init = InitialState {
        soc: 0.5,
        coolant_temp_c: t0,
        v_veh_mps: 0.0,
    };
    simulate_cycle(
        p,
        &Cycle::shipped(cycle).unwrap(),
        &init,
        &SimulateOptions::default(),
    )
    .unwrap()
}

const CONVENTIONAL: [&str; 2] = ["compact-conventional", "compact-conventional-stop-start"];
const CYCLES: [&str; 5] = ["nedc", "wltc_3b", "ftp75", "hwfet", "us06"];

/// Drives both conventional cars over `cycles`, hot and cold, asserting
/// the 2 km/h speed band, a positive fuel use and a constant soc.
fn conventional_cars_follow(cycles: &[&str]) {
    for name in CONVENTIONAL {
        for &cycle in cycles {
            for t0 in [30.0, 90.0] {
                let mut p = plant(name);
                let run = drive(&mut p, cycle, t0);
                let err_kmh = run.max_speed_error_mps * 3.6;
                eprintln!(
                    "{name} {cycle} T0 {t0}: {err_kmh:.2} km/h, {:.2} L/100 km",
                    run.fuel_l_per_100km()
                );
                assert!(
                    err_kmh < 2.0,
                    "{name} {cycle} T0 {t0}: {err_kmh:.2} km/h at t = {} s",
                    run.max_speed_error_t_s
                );
                assert!(run.fuel_kg > 0.0);
                assert_eq!(run.soc_final(), 0.5, "{name}: no battery, soc constant");
            }
        }
    }
}

#[test]
fn the_conventional_plants_follow_nedc_wltc_ftp_and_hwfet_within_2_kmh() {
    conventional_cars_follow(&CYCLES[..4]);
}

/// US06's 2.9 m/s² launch at 136 s: the 1-2 upshift's torque gap (no EM1
/// or EM2 fills it) and 2nd gear's full load below the demand lagged the
/// car 2.1 km/h until its controller held 1st under a demand 2nd cannot
/// carry (1.9 km/h); braking hard to a stop in 1st (334 s) it must declutch
/// early enough not to stall.
#[test]
fn the_conventional_plants_follow_us06_within_2_kmh() {
    conventional_cars_follow(&CYCLES[4..]);
}

#[test]
fn the_series_plant_follows_every_cycle_within_2_kmh_in_gear_0() {
    for cycle in CYCLES {
        for t0 in [30.0, 90.0] {
            let mut p = plant("compact-series");
            assert_eq!(p.info().gears, 0);
            let run = drive(&mut p, cycle, t0);
            let err_kmh = run.max_speed_error_mps * 3.6;
            eprintln!(
                "series {cycle} T0 {t0}: {err_kmh:.2} km/h, {:.2} L/100 km, soc {:.3}",
                run.fuel_l_per_100km(),
                run.soc_final()
            );
            assert!(
                err_kmh < 2.0,
                "series {cycle} T0 {t0}: {err_kmh:.2} km/h at t = {} s",
                run.max_speed_error_t_s
            );
            assert!(run.samples.iter().all(|o| o.gear == 0));
            let soc = run.soc_final();
            assert!((0.3..0.8).contains(&soc), "series {cycle}: final soc {soc}");
        }
    }
}

/// A public figure for a comparable car: FASTSim 3.1 (NREL, BSD-3-Clause)
/// with its rule-based control gives a 1644 kg conventional sedan 6.7-6.8
/// L/100 km on UDDS, NEDC and WLTC (REFERENCE-DATA.md). The reference
/// conventional car (1361 kg, an older 1.9 L port-injected engine) must lie
/// within 15 % of 6.75 L/100 km on NEDC and WLTC from a type-approval cold
/// start (30 °C) and hot; stop/start saves 2-12 % on NEDC.
#[test]
fn conventional_fuel_is_near_a_public_figure_and_stop_start_saves() {
    let public = 6.75;
    let mut nedc = [0.0; 2];
    for (k, name) in CONVENTIONAL.iter().enumerate() {
        for cycle in ["nedc", "wltc_3b"] {
            for t0 in [30.0, 90.0] {
                let l = drive(&mut plant(name), cycle, t0).fuel_l_per_100km();
                eprintln!("{name} {cycle} T0 {t0}: {l:.2} L/100 km (public {public})");
                assert!(
                    (l / public - 1.0).abs() < 0.15,
                    "{name} {cycle} T0 {t0}: {l:.2} L/100 km"
                );
                if cycle == "nedc" && t0 == 30.0 {
                    nedc[k] = l;
                }
            }
        }
    }
    let saving = 1.0 - nedc[1] / nedc[0];
    assert!(
        (0.02..0.12).contains(&saving),
        "stop/start saves {saving:.3}"
    );
}

/// The stop/start car stops its engine at standstill once warm and
/// restarts it with the starter; the plain car idles throughout. The 12 V
/// battery's energy (aux while stopped, cranking) is booked and the energy
/// balance of the conventional cars closes.
#[test]
fn stop_start_stops_at_standstill_and_the_energy_balance_closes() {
    for name in CONVENTIONAL {
        let mut p = plant(name);
        let run = drive(&mut p, "nedc", 90.0);
        // Standstill samples (demand 0, car at rest) with no fuel.
        // (The first sample is the reset's, before the ECU's first tick.)
        let stopped = run
            .samples
            .iter()
            .zip(&run.v_dem_mps)
            .skip(1)
            .filter(|(o, v)| **v == 0.0 && o.v_veh_mps.abs() < 0.01)
            .map(|(o, _)| o.fuel_flow_kg_s == 0.0)
            .collect::<Vec<_>>();
        let share = stopped.iter().filter(|&&b| b).count() as f64 / stopped.len() as f64;
        if name.ends_with("stop-start") {
            assert!(
                share > 0.6,
                "{name}: engine off on {share:.2} of standstill"
            );
        } else {
            assert_eq!(share, 0.0, "{name}: the engine idles at standstill");
        }
        let l = p.ledger();
        // (No battery: its loss is 0.)
        let sinks = p.mechanical_energy_j() + l.dissipated_j();
        let sources = l.fuel_j + l.battery_chemical_j;
        let rel = (sources - sinks).abs() / l.fuel_j;
        assert!(
            rel < 0.01,
            "{name}: sources {sources:.0} J, sinks {sinks:.0} J"
        );
        // The aux energy is carried by the engine: what the 12 V battery
        // still owes at the end is small beside it.
        assert!(
            l.aux_j > 0.0 && l.battery_chemical_j.abs() < 0.25 * l.aux_j,
            "{name}: {l:?}"
        );
    }
}

/// The series car's shaft holds a commanded speed at standstill, as the map
/// generator's f_ICE and f_EM1 lines need: with the engine alone (EM1
/// disabled) against the load torque, τ_s = τ_load at equilibrium; with EM1
/// alone the unfuelled engine is dragged.
#[test]
fn the_series_shaft_holds_a_commanded_speed_with_either_source() {
    for (enables, engine_on, load) in [
        (Enables::ICE_MAP, true, 100.0),
        (Enables::EM1_MAP, false, 80.0),
    ] {
        let mut p = plant("compact-series");
        p.reset(&InitialState {
            soc: 0.5,
            coolant_temp_c: 90.0,
            v_veh_mps: 0.0,
        })
        .unwrap();
        let inputs = PlantInputs {
            enables,
            tau_load_nm: load,
            split: SplitCommand {
                shaft_speed_rad_s: Some(250.0),
                engine_on: Some(engine_on),
                ..SplitCommand::default()
            },
            ..PlantInputs::default()
        };
        p.set_inputs(&inputs).unwrap();
        p.advance(20.0).unwrap();
        let o = p.observe();
        let i = p.internals();
        assert!((o.omega_s_rad_s - 250.0).abs() < 1.0, "{enables:?}: {o:?}");
        assert!((o.tau_s_nm - load).abs() < 1e-6, "{enables:?}: {o:?}");
        assert_eq!(o.gear, 0);
        assert!(o.v_veh_mps.abs() < 1e-3, "{o:?}");
        if engine_on {
            assert!(i.engine_fuelled && i.em1_nm == 0.0, "{i:?}");
            assert!((i.ice_nm - load).abs() < 2.0, "engine torque {}", i.ice_nm);
        } else {
            assert!(!i.engine_fuelled && i.ice_nm < 0.0, "{i:?}");
            assert!((i.em1_nm + i.ice_nm - load).abs() < 2.0, "{i:?}");
        }
    }
}

/// While the stop/start engine stands, the 12 V battery carries the aux
/// load and the ledger books it; once the engine runs, the alternator
/// repays it at `recharge_power_w`.
#[test]
fn the_12_v_battery_carries_the_aux_load_while_the_engine_stands() {
    let mut p = plant("compact-conventional-stop-start");
    let aux = p.params().aux_power_w();
    let recharge = p.params().alternator.as_ref().unwrap().recharge_power_w;
    p.reset(&InitialState {
        soc: 0.5,
        coolant_temp_c: 90.0,
        v_veh_mps: 0.0,
    })
    .unwrap();
    p.set_inputs(&PlantInputs::default()).unwrap();
    p.advance(41.0).unwrap();
    assert!(!p.engine_on() && p.observe().fuel_flow_kg_s == 0.0);
    // The engine stopped after the 1 s delay (and ran down): 40 s of aux.
    let owed = p.ledger().battery_chemical_j;
    assert!(
        (owed - aux * 40.0).abs() < 0.03 * aux * 40.0,
        "12 V energy {owed:.0} J, aux over 40 s {:.0} J",
        aux * 40.0
    );
    // Demand a speed: the starter cranks (its energy is owed too), then the
    // alternator repays the charge.
    p.set_inputs(&PlantInputs {
        v_dem_mps: 5.0,
        ..PlantInputs::default()
    })
    .unwrap();
    p.advance(5.0).unwrap();
    assert!(p.engine_on() && p.observe().fuel_flow_kg_s > 0.0);
    let after_start = p.ledger().battery_chemical_j;
    p.advance(20.0).unwrap();
    let repaid = after_start - p.ledger().battery_chemical_j;
    assert!(
        (repaid - recharge * 20.0).abs() < 0.1 * recharge * 20.0,
        "repaid {repaid:.0} J in 20 s at {recharge} W"
    );
}
