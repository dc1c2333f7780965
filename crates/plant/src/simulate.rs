//! Forward simulation of a plant over a driving cycle with the plant's own
//! controller — the demand `F_veh(k), v_veh(k)` of the pipeline (paper
//! Section 2.3) and the `capsimo simulate` command. Uses nothing but the
//! black-box contract.
//!
//! Between two cycle samples the reference is interpolated linearly and given
//! to the plant in sub-steps of at most [`SimulateOptions::substep_s`]; each
//! sub-step holds the demanded speed of its *end* (a one-sub-step preview, as a
//! driver looks ahead). Fuel and distance are integrated with the trapezoidal
//! rule over the sub-steps.
//!
//! ```
//! use capsimo_plant::reference::ReferencePlantFactory;
//! use capsimo_plant::simulate::{simulate_cycle, SimulateOptions};
//! use capsimo_plant::{Cycle, InitialState, PlantFactory};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../plants/compact-combined.toml");
//! let mut plant = ReferencePlantFactory::from_file(path.as_ref()).unwrap().create().unwrap();
//! let cycle = Cycle::shipped("nedc").unwrap();
//! let run = simulate_cycle(plant.as_mut(), &cycle, &InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 0.0 }, &SimulateOptions::default()).unwrap();
//! assert!(run.max_speed_error_mps < 2.0 / 3.6);
//! assert!(run.fuel_l_per_100km() > 2.0 && run.fuel_l_per_100km() < 8.0);
//! ```

use crate::contract::{InitialState, Observation, Plant, PlantInputs, check_observation};
use crate::cycle::Cycle;
use crate::error::PlantError;

/// How a cycle is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulateOptions {
    /// Longest `advance` call between reference updates, s.
    pub substep_s: f64,
    /// Inputs besides the reference (enables, loads, gear hold, split);
    /// `v_dem_mps` and `slope_rad` are overwritten from the cycle.
    pub inputs: PlantInputs,
}

impl Default for SimulateOptions {
    fn default() -> Self {
        SimulateOptions {
            substep_s: 0.05,
            inputs: PlantInputs::default(),
        }
    }
}

/// The result of one cycle simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleRun {
    /// The cycle's name.
    pub cycle: String,
    /// One observation per cycle sample (the first right after reset).
    pub samples: Vec<Observation>,
    /// The demanded speed at each sample, m/s.
    pub v_dem_mps: Vec<f64>,
    /// Fuel burnt since the start at each sample, kg (the first is 0).
    pub fuel_kg_at_samples: Vec<f64>,
    /// Fuel burnt, kg.
    pub fuel_kg: f64,
    /// Engine-out NOx, HC and CO emitted (`Species::ALL` order, trapezoidal
    /// over the sub-steps like the fuel), kg; 0 for a species the plant does
    /// not report.
    pub engine_out_kg: [f64; 3],
    /// Distance driven, m.
    pub distance_m: f64,
    /// Largest |v_veh − v_dem| over the samples, m/s.
    pub max_speed_error_mps: f64,
    /// Time of that largest error, s.
    pub max_speed_error_t_s: f64,
    /// Initial state the run started from.
    pub init: InitialState,
    /// Fuel density of the plant, kg/m³ (for L/100 km).
    pub fuel_density_kg_per_m3: f64,
}

impl CycleRun {
    /// Fuel volume per distance, L/100 km (0 for a zero distance).
    pub fn fuel_l_per_100km(&self) -> f64 {
        fuel_l_per_100km(self.fuel_kg, self.fuel_density_kg_per_m3, self.distance_m)
    }

    /// State of charge at the end, 1.
    pub fn soc_final(&self) -> f64 {
        self.samples.last().map_or(self.init.soc, |o| o.soc)
    }
}

/// Fuel volume per distance, L/100 km, of `fuel_kg` (kg) of a fuel of
/// density `density_kg_per_m3` (kg/m³) over `distance_m` (m); 0 for a zero
/// distance.
pub fn fuel_l_per_100km(fuel_kg: f64, density_kg_per_m3: f64, distance_m: f64) -> f64 {
    if distance_m <= 0.0 {
        return 0.0;
    }
    fuel_litres(fuel_kg, density_kg_per_m3) / (distance_m / 1e5)
}

/// The volume of `fuel_kg` kg of fuel of density `density_kg_per_m3`
/// (kg/m³), L.
pub fn fuel_litres(fuel_kg: f64, density_kg_per_m3: f64) -> f64 {
    fuel_kg / density_kg_per_m3 * 1000.0
}

/// Simulates `plant` over `cycle` from `init` with its own controller.
///
/// Fails with the plant's error, or with [`PlantError::InvalidInput`] for a
/// bad sub-step.
pub fn simulate_cycle(
    plant: &mut dyn Plant,
    cycle: &Cycle,
    init: &InitialState,
    options: &SimulateOptions,
) -> Result<CycleRun, PlantError> {
    drive_cycle(plant, cycle, init, options.substep_s, |_| options.inputs)
}

/// Drives `plant` over `cycle` from `init` (its speed taken from the cycle's
/// first sample) with the inputs `inputs_for(k)` over interval `k` (from
/// sample `k` to `k + 1`; `v_dem_mps` and `slope_rad` are overwritten from
/// the cycle) — the one simulation loop of capsimo: the forward simulation
/// with the plant's own controller ([`simulate_cycle`]) and the replay of an
/// optimal control both run it. The inputs of interval 0 are set before the
/// first observation (the plant starts consistently with them).
///
/// Fails with the plant's error, or with [`PlantError::InvalidInput`] for a
/// bad sub-step `substep_s` (s).
pub fn drive_cycle(
    plant: &mut dyn Plant,
    cycle: &Cycle,
    init: &InitialState,
    substep_s: f64,
    mut inputs_for: impl FnMut(usize) -> PlantInputs,
) -> Result<CycleRun, PlantError> {
    if !(substep_s.is_finite() && substep_s > 0.0) {
        return Err(PlantError::invalid_input(
            "substep_s",
            substep_s,
            "a finite step > 0 s",
        ));
    }
    let info = plant.info();
    let t = cycle.time_s();
    let v = cycle.speed_mps();
    let n = cycle.len();
    let start = InitialState {
        v_veh_mps: v[0],
        ..*init
    };
    plant.reset(&start)?;
    let mut inputs = inputs_for(0);
    let (v0, g0) = cycle.at(t[0]);
    inputs.v_dem_mps = v0;
    inputs.slope_rad = g0.atan();
    plant.set_inputs(&inputs)?;
    let mut samples = Vec::with_capacity(n);
    let mut v_dem = Vec::with_capacity(n);
    let mut fuel_at = Vec::with_capacity(n);
    let mut last = plant.observe();
    check_observation(&last, &info)?;
    samples.push(last);
    v_dem.push(v[0]);
    fuel_at.push(0.0);
    let (mut fuel, mut distance) = (0.0, 0.0);
    let mut engine_out = [0.0; 3];
    let (mut max_err, mut max_err_t) = ((last.v_veh_mps - v[0]).abs(), t[0]);
    for k in 1..n {
        let mut inputs = inputs_for(k - 1);
        let span = t[k] - t[k - 1];
        let subs = (span / substep_s).ceil().max(1.0) as usize;
        let h = span / subs as f64;
        for j in 1..=subs {
            let t_end = if j == subs {
                t[k]
            } else {
                t[k - 1] + j as f64 * h
            };
            let (vd, grade) = cycle.at(t_end);
            inputs.v_dem_mps = vd;
            inputs.slope_rad = grade.atan();
            plant.set_inputs(&inputs)?;
            plant.advance(h)?;
            let obs = plant.observe();
            check_observation(&obs, &info)?;
            fuel += 0.5 * h * (last.fuel_flow_kg_s + obs.fuel_flow_kg_s);
            for (m, (a, b)) in engine_out
                .iter_mut()
                .zip(last.engine_out_kg_s.iter().zip(obs.engine_out_kg_s))
            {
                *m += 0.5 * h * (a + b);
            }
            distance += 0.5 * h * (last.v_veh_mps + obs.v_veh_mps);
            last = obs;
        }
        let err = (last.v_veh_mps - v[k]).abs();
        if err > max_err {
            max_err = err;
            max_err_t = t[k];
        }
        samples.push(last);
        v_dem.push(v[k]);
        fuel_at.push(fuel);
    }
    Ok(CycleRun {
        cycle: cycle.name().to_string(),
        samples,
        v_dem_mps: v_dem,
        fuel_kg_at_samples: fuel_at,
        fuel_kg: fuel,
        engine_out_kg: engine_out,
        distance_m: distance,
        max_speed_error_mps: max_err,
        max_speed_error_t_s: max_err_t,
        init: start,
        fuel_density_kg_per_m3: info.fuel_density_kg_per_m3,
    })
}
