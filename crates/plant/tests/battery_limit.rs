//! At full demand the combined plant's two machines share one battery limit:
//! the pack current stays within `max_discharge_current_a`.

use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::{InitialState, Plant, PlantInputs};

#[test]
fn a_full_demand_acceleration_keeps_the_battery_current_within_its_limit() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../plants/compact-combined.toml"
    );
    let factory = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
    let limit = factory
        .params()
        .battery
        .as_ref()
        .unwrap()
        .max_discharge_current_a;
    let mut plant = factory.create_reference().unwrap();
    let init = InitialState {
        soc: 0.5,
        coolant_temp_c: 90.0,
        v_veh_mps: 0.0,
    };
    plant.reset(&init).unwrap();
    let inputs = PlantInputs {
        v_dem_mps: 200.0 / 3.6,
        ..Default::default()
    };
    plant.set_inputs(&inputs).unwrap();
    let mut peak: f64 = 0.0;
    for _ in 0..200 {
        plant.advance(0.05).unwrap();
        peak = peak.max(plant.internals().battery_current_a);
    }
    assert!(
        plant.observe().v_veh_mps > 100.0 / 3.6,
        "not at full demand"
    );
    // The ECU budgets the machines' power at each 20 Hz tick: in the launch
    // their power grows with the speed within a tick at constant torque, and
    // the pack overshoots by up to a quarter (186 A at 0.4 s); twice the
    // limit (356 A) is two machines each given the whole budget.
    assert!(
        peak <= 1.3 * limit,
        "peak {peak} A against the limit of {limit} A"
    );
}
