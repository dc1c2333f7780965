//! Manual exploration (ignored): `cargo test --release --test explore -- --ignored --nocapture`.
use capsimo_plant::{Cycle, InitialState, ReferencePlant, SimulateOptions, simulate_cycle};

#[test]
#[ignore]
fn explore() {
    for kind in ["combined", "mild"] {
        let path = format!("{}/../../plants/compact-{kind}.toml", env!("CARGO_MANIFEST_DIR"));
        for cyc in ["nedc", "us06"] {
            let mut plant = ReferencePlant::from_file(path.as_ref()).unwrap();
            let cycle = Cycle::shipped(cyc).unwrap();
            let t = std::time::Instant::now();
            let run = simulate_cycle(&mut plant, &cycle, &InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 0.0 }, &SimulateOptions::default()).unwrap();
            println!("{kind} {cyc}: {:.2} L/100km soc {:.3} err {:.2} km/h at {} wall {:.3} {:?}", run.fuel_l_per_100km(), run.soc_final(), run.max_speed_error_mps * 3.6, run.max_speed_error_t_s, t.elapsed().as_secs_f64(), plant.solver_stats());
        }
    }
}

#[test]
#[ignore]
fn where_steps_go() {
    use capsimo_plant::{Plant, PlantInputs};
    let path = format!("{}/../../plants/compact-combined.toml", env!("CARGO_MANIFEST_DIR"));
    let mut plant = ReferencePlant::from_file(path.as_ref()).unwrap();
    let cycle = Cycle::shipped("nedc").unwrap();
    plant.reset(&InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 0.0 }).unwrap();
    let mut hist = std::collections::BTreeMap::new();
    let mut t = 0.0;
    while t < 1180.0 {
        let (v, _) = cycle.at(t + 0.05);
        plant.set_inputs(&PlantInputs { v_dem_mps: v, ..Default::default() }).unwrap();
        let before = plant.solver_stats();
        plant.advance(0.05).unwrap();
        let after = plant.solver_stats();
        let o = plant.observe();
        let i = plant.internals();
        if after.accepted - before.accepted > 1 && t < 200.0 { let o = plant.observe(); println!("t {t:.2} ev {} acc {} rej {} v {:.3} w {:.2} gear {} soc {:.4} {:?}", after.evaluations - before.evaluations, after.accepted - before.accepted, after.rejected-before.rejected, o.v_veh_mps, o.omega_s_rad_s, o.gear, o.soc, plant.internals()); }
        let key = format!("g{} locked{} fuel{} v>0.5:{}", o.gear, i.clutch_locked, i.engine_fuelled, o.v_veh_mps > 0.5);
        let e = hist.entry(key).or_insert((0usize, 0usize, 0usize));
        e.0 += 1;
        e.1 += after.accepted - before.accepted;
        e.2 += after.rejected - before.rejected;
        t += 0.05;
    }
    for (k, v) in hist { println!("{k}: ticks {} acc {} rej {}", v.0, v.1, v.2); }
}

#[test]
#[ignore]
fn window() {
    use capsimo_plant::{Plant, PlantInputs};
    let spec = std::env::var("EXPLORE").unwrap_or_else(|_| "mild us06 130 145 90".into());
    let a: Vec<&str> = spec.split_whitespace().collect();
    let (lo, hi, t0): (f64, f64, f64) = (a[2].parse().unwrap(), a[3].parse().unwrap(), a[4].parse().unwrap());
    let path = format!("{}/../../plants/compact-{}.toml", env!("CARGO_MANIFEST_DIR"), a[0]);
    let mut plant = ReferencePlant::from_file(path.as_ref()).unwrap();
    let cycle = Cycle::shipped(a[1]).unwrap();
    plant.reset(&InitialState { soc: 0.5, coolant_temp_c: t0, v_veh_mps: 0.0 }).unwrap();
    let mut t: f64 = 0.0;
    let mut k = 0u64;
    while t < hi {
        let (v, _) = cycle.at(t + 0.1);
        plant.set_inputs(&PlantInputs { v_dem_mps: v, ..Default::default() }).unwrap();
        plant.advance(0.1).unwrap();
        k += 1;
        t = k as f64 * 0.1;
        if t >= lo && k % 2 == 0 {
            let o = plant.observe();
            let i = plant.internals();
            println!("t {t:6.1} vd {:5.2} v {:5.2} e {:5.2} g {} on {} sh {} lk {} w {:5.1} ice {:6.1} em1 {:6.1} Ff {:6.0} F2 {:6.0} Fb {:6.0} soc {:.3}",
                cycle.at(t).0, o.v_veh_mps, (o.v_veh_mps - cycle.at(t).0) * 3.6, o.gear, plant.engine_on() as u8, plant.shifting() as u8, i.clutch_locked as u8, o.omega_s_rad_s, i.ice_nm, i.em1_nm, i.front_n, i.em2_n, i.brake_n, o.soc);
        }
    }
}

#[test]
#[ignore]
fn series_standstill() {
    use capsimo_plant::{Plant, PlantInputs};
    let path = format!("{}/../../plants/compact-combined.toml", env!("CARGO_MANIFEST_DIR"));
    let mut p = ReferencePlant::from_file(path.as_ref()).unwrap();
    p.reset(&InitialState { soc: 0.4, coolant_temp_c: 90.0, v_veh_mps: 0.0 }).unwrap();
    p.set_inputs(&PlantInputs { gear_hold: Some(0), v_dem_mps: 0.0, ..Default::default() }).unwrap();
    for k in 0..10 {
        p.advance(0.2).unwrap();
        println!("{k} on {} {:?} {:?}", p.engine_on(), p.observe(), p.internals());
    }
}

#[test]
#[ignore]
fn fuel_quadrature() {
    for kind in ["combined", "mild"] {
        for sub in [0.2, 0.1, 0.05, 0.025] {
            let path = format!("{}/../../plants/compact-{kind}.toml", env!("CARGO_MANIFEST_DIR"));
            let mut p = ReferencePlant::from_file(path.as_ref()).unwrap();
            let run = simulate_cycle(&mut p, &Cycle::shipped("nedc").unwrap(), &InitialState { soc: 0.5, coolant_temp_c: 30.0, v_veh_mps: 0.0 }, &SimulateOptions { substep_s: sub, ..Default::default() }).unwrap();
            let l = p.ledger();
            println!("{kind} sub {sub}: soc {:.3} err {:.2} trapezoid {:.1} g ledger {:.1} g", run.soc_final(), run.max_speed_error_mps*3.6, run.fuel_kg * 1e3, l.fuel_j / p.params().engine.fuel_lhv_j_per_kg * 1e3);
        }
    }
}

#[test]
#[ignore]
fn breakdown() {
    use capsimo_plant::{Plant, PlantInputs};
    for kind in ["combined", "mild"] {
        let path = format!("{}/../../plants/compact-{kind}.toml", env!("CARGO_MANIFEST_DIR"));
        let mut p = ReferencePlant::from_file(path.as_ref()).unwrap();
        let cycle = Cycle::shipped("nedc").unwrap();
        p.reset(&InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 0.0 }).unwrap();
        let mut k = 0u64;
        let (mut f_locked, mut f_open, mut t_on, mut t_open_on, mut starts, mut was_on) = (0.0, 0.0, 0.0, 0.0, 0, false);
        let mut e_ice = 0.0;
        while (k as f64) * 0.05 < 1180.0 {
            let t = (k + 1) as f64 * 0.05;
            p.set_inputs(&PlantInputs { v_dem_mps: cycle.at(t).0, ..Default::default() }).unwrap();
            p.advance(0.05).unwrap();
            k += 1;
            let o = p.observe();
            let i = p.internals();
            if i.engine_fuelled { t_on += 0.05; if !i.clutch_locked { t_open_on += 0.05; f_open += o.fuel_flow_kg_s * 0.05 } else { f_locked += o.fuel_flow_kg_s * 0.05 } ; e_ice += i.ice_nm * o.omega_s_rad_s * 0.05; if !was_on { starts += 1 } }
            was_on = i.engine_fuelled;
        }
        let l = p.ledger();
        println!("{kind}: fuel locked {:.0} g open {:.0} g, on {:.0} s (open {:.0} s), starts {starts}, mean eff {:.3}, soc {:.3}", f_locked*1e3, f_open*1e3, t_on, t_open_on, e_ice / l.fuel_j, p.observe().soc);
        println!("  {:?}", l);
    }
}
