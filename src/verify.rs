//! Verification: the optimal control replayed in the dynamic plant (SPEC
//! "Verification") — the honest measure of the QS model's accuracy.
//!
//! For every interval the plant gets the optimal gear (held), engine state
//! and, when it takes split commands, the engine torque (with an EM1 to
//! take the rest of the shaft torque), the EM2 force and — in series mode —
//! the shaft speed; its own driver still closes the speed loop, so EM1 (or,
//! without EM1, the engine) takes the remainder of the shaft torque and the
//! brakes the rest. Fuel and final soc are compared with the QS model's prediction.
//! The replay runs the plant crate's one simulation loop
//! ([`capsimo_plant::drive_cycle`]).

use capsimo_hev::PowertrainTrajectory;
use capsimo_plant::{
    Cycle, Enables, InitialState, PlantFactory, PlantInfo, PlantInputs, SplitCommand, drive_cycle,
};

use crate::error::Error;
use crate::results::{Metrics, Replay, ReplayTrace};

/// Sub-step of the replay, s (the reference is updated at this rate).
const SUBSTEP_S: f64 = 0.1;

/// The plant inputs that force interval `k` of an optimal trajectory.
pub fn forced_inputs(traj: &PowertrainTrajectory, k: usize, info: &PlantInfo) -> PlantInputs {
    let on = traj.engine_on[k];
    let gear = traj.gear[k];
    let split = if info.split_commands {
        SplitCommand {
            engine_on: Some(on),
            // Without EM1 the engine gives the shaft torque the driver asks.
            ice_torque_nm: (on && info.parts.em1).then_some(traj.tau_ice_nm[k]),
            em2_force_n: info.parts.em2.then_some(traj.f_em2_n[k]),
            shaft_speed_rad_s: (on && gear == 0).then_some(traj.omega_s_rad_s[k]),
        }
    } else {
        SplitCommand::default()
    };
    PlantInputs {
        enables: Enables {
            ice: on || info.split_commands,
            ..Enables::ALL
        },
        gear_hold: Some(gear),
        split,
        ..PlantInputs::default()
    }
}

/// Replays `traj` (on `cycle`, resampled at the study's step) in a fresh
/// plant from coolant temperature `t0_c` (°C) and `soc0`.
pub fn replay(
    factory: &dyn PlantFactory,
    cycle: &Cycle,
    traj: &PowertrainTrajectory,
    info: &PlantInfo,
    t0_c: f64,
    soc0: f64,
) -> Result<Replay, Error> {
    if traj.len() + 1 != cycle.len() {
        return Err(Error::Internal {
            message: format!(
                "a trajectory of {} intervals replayed on a cycle of {} samples",
                traj.len(),
                cycle.len()
            ),
        });
    }
    let mut plant = factory.create()?;
    let init = InitialState {
        soc: soc0,
        coolant_temp_c: t0_c,
        v_veh_mps: cycle.speed_mps()[0],
    };
    let run = drive_cycle(plant.as_mut(), cycle, &init, SUBSTEP_S, |k| {
        forced_inputs(traj, k, info)
    })?;
    let trace = ReplayTrace {
        soc: run.samples.iter().map(|o| o.soc).collect(),
        coolant_temp_c: run.samples.iter().map(|o| o.coolant_temp_c).collect(),
        fuel_g: run.fuel_kg_at_samples.iter().map(|f| f * 1000.0).collect(),
        v_veh_mps: run.samples.iter().map(|o| o.v_veh_mps).collect(),
    };
    Ok(Replay {
        fuel_g: run.fuel_kg * 1000.0,
        engine_out_g: run.engine_out_kg.map(|m| m * 1000.0),
        soc_final: run.soc_final(),
        discrepancy_pct: 0.0,
        soc_difference: 0.0,
        fuel_soc_corrected_g: f64::NAN,
        corrected_discrepancy_pct: f64::NAN,
        max_speed_error_kmh: run.max_speed_error_mps * 3.6,
        split_forced: info.split_commands,
        metrics: Metrics::default(),
        trace,
    })
}
