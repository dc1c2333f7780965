//! A reset forgets everything: a reused instance reproduces a fresh one bit
//! for bit (the map generator's workers reuse their instances).

use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::simulate::{SimulateOptions, simulate_cycle};
use capsimo_plant::{Cycle, InitialState, PlantFactory};

#[test]
fn a_reset_instance_repeats_a_fresh_one_exactly() {
    for plant in ["compact-combined", "compact-mild"] {
        let path = format!("{}/../../plants/{plant}.toml", env!("CARGO_MANIFEST_DIR"));
        let factory = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
        let cycle = Cycle::shipped("jp_10_15").unwrap();
        let init = InitialState {
            soc: 0.5,
            coolant_temp_c: 40.0,
            v_veh_mps: 0.0,
        };
        let mut reused = factory.create().unwrap();
        // Some unrelated history first.
        simulate_cycle(
            reused.as_mut(),
            &Cycle::shipped("us06").unwrap(),
            &InitialState {
                soc: 0.6,
                coolant_temp_c: 90.0,
                v_veh_mps: 0.0,
            },
            &SimulateOptions::default(),
        )
        .unwrap();
        let again =
            simulate_cycle(reused.as_mut(), &cycle, &init, &SimulateOptions::default()).unwrap();
        let fresh = simulate_cycle(
            factory.create().unwrap().as_mut(),
            &cycle,
            &init,
            &SimulateOptions::default(),
        )
        .unwrap();
        assert_eq!(again.fuel_kg.to_bits(), fresh.fuel_kg.to_bits(), "{plant}");
        assert_eq!(again.samples, fresh.samples, "{plant}");
    }
}
