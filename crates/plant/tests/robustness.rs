//! Random constant inputs, as the map generator grids them, never make the
//! plants fail or break the observation contract.

use capsimo_plant::{Enables, InitialState, Plant, PlantInputs, ReferencePlant, check_observation};
use proptest::prelude::*;

fn plant(kind: &str) -> ReferencePlant {
    ReferencePlant::from_file(
        format!(
            "{}/../../plants/compact-{kind}.toml",
            env!("CARGO_MANIFEST_DIR")
        )
        .as_ref(),
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]
    #[test]
    fn constant_inputs_never_fail(
        combined in any::<bool>(),
        pattern in 0usize..5,
        gear in proptest::option::of(0u8..=6),
        v in 0.0f64..40.0,
        f_load in -3000.0f64..3000.0,
        tau_load in -80.0f64..80.0,
        soc in 0.25f64..0.8,
        t0 in -10.0f64..110.0,
    ) {
        let mut p = plant(if combined { "combined" } else { "mild" });
        let enables = [Enables::ALL, Enables::ICE_MAP, Enables::EM1_MAP, Enables::TRN_MAP, Enables::EM2_MAP][pattern];
        p.reset(&InitialState { soc, coolant_temp_c: t0, v_veh_mps: v }).unwrap();
        let inputs = PlantInputs { enables, gear_hold: gear, v_dem_mps: v, f_load_n: f_load, tau_load_nm: tau_load, ..Default::default() };
        p.set_inputs(&inputs).unwrap();
        let info = p.info();
        for _ in 0..40 {
            p.advance(0.5).unwrap();
            let o = p.observe();
            check_observation(&o, &info).unwrap();
            // A load that opposes motion may push a car without drive backwards; nothing else may.
            if f_load <= 0.0 && tau_load <= 0.0 {
                prop_assert!(o.v_veh_mps > -0.5, "v {}", o.v_veh_mps);
            }
            prop_assert!(o.fuel_flow_kg_s >= 0.0);
            if !enables.ice { prop_assert_eq!(o.fuel_flow_kg_s, 0.0); }
            if let Some(g) = gear { prop_assert_eq!(o.gear, g); }
            let i = p.internals();
            if !enables.em1 { prop_assert_eq!(i.em1_nm, 0.0); }
            if !enables.em2 { prop_assert_eq!(i.em2_nm, 0.0); }
            if !enables.brake { prop_assert_eq!(i.brake_n, 0.0); }
        }
    }
}
