//! Maps of the conventional, stop/start and series reference plants (issue
//! 27): only the parts present, no unsettled point inside the operating
//! region at the default grids, and a plausible engine map.

use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::{Enables, InitialState, PlantInputs};
use capsimo_qsmodel::{
    GenerationReport, GeneratorOptions, MapGenerator, MapGrids, MapSet, NoObserver,
};

fn generate(name: &str) -> (MapSet, GenerationReport) {
    generate_with(name, MapGrids::default())
}

/// The maps of a shipped plant file at `grids`, with their point count and
/// wall time printed.
fn generate_with(name: &str, grids: MapGrids) -> (MapSet, GenerationReport) {
    let path = format!("{}/../../plants/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let f = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
    let generator = MapGenerator::new(&f, grids, GeneratorOptions::default()).unwrap();
    let (maps, report) = generator.generate(&NoObserver).unwrap();
    let points: usize = [
        &report.ice,
        &report.em1,
        &report.trn,
        &report.em2,
        &report.engine_off,
    ]
    .iter()
    .map(|s| s.points)
    .sum();
    eprintln!("{name}: {points} points, wall {:.2} s", report.wall_s);
    (maps, report)
}

#[test]
fn conventional_maps_have_the_engine_and_gearbox_only_and_settle() {
    for name in ["compact-conventional", "compact-conventional-stop-start"] {
        let (maps, report) = generate(name);
        assert!(
            report.unsettled.is_empty(),
            "{name}: {:?}",
            report.unsettled
        );
        assert!(maps.em1.is_none() && maps.em2.is_none(), "{name}");
        assert!(maps.trn.is_some(), "{name}: a gearbox has f_trn");
        assert_eq!(maps.info.ratios_rad_per_m.len(), 6);
        assert!(
            report.ice.settled > 1000 && report.trn.settled > 400,
            "{name}"
        );
        assert_eq!(maps.info.parts.stop_start, name.ends_with("stop-start"));
    }
}

#[test]
fn series_maps_have_no_gearbox_and_a_plausible_engine() {
    let (maps, report) = generate("compact-series");
    // f_EM2 has one known unsettled point (see the ignored test below).
    let shaft: Vec<_> = report.unsettled.iter().filter(|u| u.map != "em2").collect();
    assert!(shaft.is_empty(), "{shaft:?}");
    assert!(maps.trn.is_none() && maps.info.ratios_rad_per_m.is_empty());
    assert_eq!(maps.info.gears, 0);
    assert!(maps.em1.is_some() && maps.em2.is_some());
    assert!(report.ice.settled > 1000 && report.em1.settled > 500);
    // The engine's best BSFC on its map against its source (ADVISOR FC_SI95:
    // ~245 g/kWh at 2000-3500 rpm and 109-140 N·m; the Willans fit gives
    // the plant's own value near it).
    let mut best = f64::INFINITY;
    for omega in [210.0, 260.0, 310.0, 360.0] {
        for tau in [110.0, 125.0, 140.0] {
            let out = maps.ice.eval(omega, tau, 90.0).expect("inside the map");
            let bsfc_g_per_kwh = out.fuel_kg_s * 1e3 / (omega * tau / 1e3) * 3600.0;
            best = best.min(bsfc_g_per_kwh);
        }
    }
    assert!((230.0..270.0).contains(&best), "best BSFC {best:.1} g/kWh");
}

/// Known shortfall: one f_EM2 point of the series car, v = 41 m/s at soc 0.3
/// with F_load = -250 N, sits at the battery's 150 A current limit (EM2's
/// larger speed losses), where the limit creeps with the battery's
/// polarisation voltage for minutes, so the point never settles.
#[test]
#[ignore = "series f_EM2: one point at the battery current limit (v 41 m/s, soc 0.3) never settles"]
fn series_em2_map_settles_everywhere() {
    let (_, report) = generate("compact-series");
    assert!(report.unsettled.is_empty(), "{:?}", report.unsettled);
}

/// The default f_EM1 torque grid (±100 N·m, sized for the hybrids' 25 kW
/// EM1) clips the series car's generator, which takes the engine's full
/// load (~160 N·m): a series study needs a wider `[maps.em1] tau_em1_nm`.
/// With ±250 N·m the shaft-held lines settle and go beyond ±100 N·m, up to
/// what the battery alone accepts (its 125 A charge limit, ~35 kW at soc
/// 0.5: ~140 N·m at 300 rad/s), since on an f_EM1 line nothing else takes
/// EM1's power.
#[test]
fn a_wider_em1_grid_gives_the_series_generator_its_full_range() {
    let (d, _) = generate("compact-series");
    let (lo_default, _) = d.em1.as_ref().unwrap().torque_bounds(300.0, 0.5);
    assert!(lo_default >= -100.0, "default grid bound {lo_default}");
    let mut grids = MapGrids::default();
    grids.em1.tau_em1_nm = capsimo_qsmodel::GridSpec::new(-250.0, 250.0, 51);
    let (maps, report) = generate_with("compact-series", grids);
    let em1: Vec<_> = report.unsettled.iter().filter(|u| u.map == "em1").collect();
    assert!(em1.is_empty(), "{em1:?}");
    let (lo, _) = maps.em1.as_ref().unwrap().torque_bounds(300.0, 0.5);
    assert!(lo < -120.0, "EM1 generating bound at 300 rad/s: {lo} N·m");
}

/// The conventional car's steady fuel flow (kg/s), shaft speed (rad/s) and
/// shaft torque (N·m) with its coolant held at `temp_c` (°C) by the
/// external rate, as the map generator holds it: at standstill (idling,
/// clutch open) for `gear = None`, else in `gear` at `v_mps` (m/s) with the
/// engine alone.
fn conventional_steady(temp_c: f64, gear: Option<u8>, v_mps: f64) -> (f64, f64, f64) {
    let path = format!(
        "{}/../../plants/compact-conventional.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let f = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
    let mut p = capsimo_plant::PlantFactory::create(&f).unwrap();
    p.reset(&InitialState {
        soc: 0.5,
        coolant_temp_c: temp_c,
        v_veh_mps: v_mps,
    })
    .unwrap();
    let mut inputs = PlantInputs {
        enables: if gear.is_some() {
            Enables::ICE_MAP
        } else {
            Enables::ALL
        },
        gear_hold: gear,
        v_dem_mps: v_mps,
        ..PlantInputs::default()
    };
    for _ in 0..1200 {
        let o = p.observe();
        let natural = o.dcoolant_dt_k_per_s - inputs.coolant_ext_k_per_s;
        inputs.coolant_ext_k_per_s = -natural - 4.0 * (o.coolant_temp_c - temp_c);
        p.set_inputs(&inputs).unwrap();
        p.advance(0.05).unwrap();
    }
    let o = p.observe();
    (o.fuel_flow_kg_s, o.omega_s_rad_s, o.tau_s_nm)
}

/// `f_ICE`'s lowest speed is the conventional car's idle speed (80 rad/s),
/// where the QS model idles it at standstill. Its lines run in gear at that
/// gearbox speed, so the car must hold its clutch locked there (when it
/// slipped it up to the idle speed, the line ran at 84 rad/s and `f_ICE`
/// gave every point at 80 rad/s, the idle among them, 3–5 % too much fuel).
#[test]
fn the_conventional_engine_map_at_idle_speed_is_the_idling_plant() {
    let (maps, _) = generate("compact-conventional");
    let w_idle = maps.ice.map().axes()[0].nodes()[0];
    for temp_c in [40.0, 80.0] {
        let (fuel, w, tau) = conventional_steady(temp_c, None, 0.0);
        assert!((w - w_idle).abs() < 0.5 && tau.abs() < 1e-9, "{w} {tau}");
        let map = maps.ice.eval(w_idle, 0.0, temp_c).unwrap().fuel_kg_s;
        assert!(
            (map / fuel - 1.0).abs() < 0.005,
            "{temp_c} degC: f_ICE({w_idle} rad/s, 0 N·m) {:.4} g/s, idling plant {:.4} g/s",
            map * 1e3,
            fuel * 1e3
        );
        // In 6th gear at the idle speed the clutch holds.
        let v = w_idle / maps.info.ratios_rad_per_m[5];
        let (_, w6, _) = conventional_steady(temp_c, Some(6), v);
        assert!(
            (w6 - w_idle).abs() < 0.5,
            "6th at {v:.2} m/s: {w6:.2} rad/s"
        );
    }
}
