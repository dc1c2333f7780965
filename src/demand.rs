//! The demand of a plant on one of the study's cycles: the forward simulation with
//! its own controller (paper Section 2.3), checked against the cycle.

use capsimo_hev::Demand;
use capsimo_plant::simulate::{SimulateOptions, simulate_cycle};
use capsimo_plant::{Cycle, InitialState, PlantFactory, PlantInfo};

use crate::error::Error;
use crate::results::DemandRun;

/// Coolant temperature of the forward simulation, °C: a hot start (the
/// demand at the wheels does not depend on it; the own controller's fuel is
/// reported from a hot start).
const DEMAND_COOLANT_TEMP_C: f64 = 90.0;

/// Simulates a plant of the study named `name` over `cycle` from `soc0` with
/// its own controller; an error when it misses the cycle by more than
/// `tolerance_kmh` (km/h) anywhere.
pub fn simulate_demand(
    factory: &dyn PlantFactory,
    cycle: &Cycle,
    soc0: f64,
    tolerance_kmh: f64,
    name: &str,
) -> Result<(PlantInfo, DemandRun), Error> {
    let mut plant = factory.create()?;
    let info = plant.info();
    let init = InitialState {
        soc: soc0,
        coolant_temp_c: DEMAND_COOLANT_TEMP_C,
        v_veh_mps: 0.0,
    };
    let run = simulate_cycle(plant.as_mut(), cycle, &init, &SimulateOptions::default()).map_err(
        |source| Error::PlantFailed {
            plant: name.to_string(),
            stage: "demand",
            source,
        },
    )?;
    let max_err_kmh = run.max_speed_error_mps * 3.6;
    if max_err_kmh > tolerance_kmh {
        let k = cycle
            .time_s()
            .iter()
            .position(|&t| t == run.max_speed_error_t_s)
            .unwrap_or(0);
        return Err(Error::CannotFollow {
            plant: name.to_string(),
            cycle: cycle.name().to_string(),
            t_s: run.max_speed_error_t_s,
            sample: k,
            v_dem_kmh: cycle.speed_mps()[k] * 3.6,
            v_kmh: run.samples[k].v_veh_mps * 3.6,
            tolerance_kmh,
        });
    }
    Ok((
        info,
        DemandRun {
            cycle: cycle.name().to_string(),
            demand: Demand::from_run(&run, cycle),
            v_samples_mps: run.samples.iter().map(|o| o.v_veh_mps).collect(),
            f_samples_n: run.samples.iter().map(|o| o.f_veh_n).collect(),
            own_controller_fuel_g: run.fuel_kg * 1000.0,
            max_speed_error_kmh: max_err_kmh,
        },
    ))
}
