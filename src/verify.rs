//! Verification: the optimal control replayed in the dynamic plant (SPEC
//! "Verification") — the honest measure of the QS model's accuracy.
//!
//! For every interval the plant gets the optimal gear (held), engine state
//! and, when it takes split commands, the engine torque, the EM2 force and —
//! in series mode — the shaft speed; its own driver still closes the speed
//! loop, so EM1 takes the remainder of the shaft torque and the brakes the
//! rest. Fuel and final soc are compared with the QS model's prediction.

use capsimo_plant::{
    Cycle, Enables, InitialState, PlantFactory, PlantInfo, PlantInputs, SplitCommand,
    check_observation,
};

use crate::error::Error;
use crate::pipeline::Trajectory;

/// Sub-step of the replay, s (the reference is updated at this rate).
const SUBSTEP_S: f64 = 0.1;

/// The outcome of a replay.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replay {
    /// Fuel of the dynamic plant, g.
    pub fuel_g: f64,
    /// Final soc of the dynamic plant.
    pub soc_final: f64,
    /// (dynamic − QS) / QS fuel, %.
    pub discrepancy_pct: f64,
    /// Dynamic − QS final soc.
    pub soc_difference: f64,
    /// Dynamic fuel with its soc difference priced at the DP's marginal
    /// value of charge, g: `fuel_g − soc_value_g · soc_difference` (the fuel
    /// the replay would have used to end at the QS prediction's soc).
    pub fuel_soc_corrected_g: f64,
    /// (soc-corrected dynamic − QS) / QS fuel, %.
    pub corrected_discrepancy_pct: f64,
    /// Largest |v − v_dem| of the replay, km/h.
    pub max_speed_error_kmh: f64,
    /// Whether the torque split was forced (the plant takes split commands);
    /// otherwise only enables and gears were.
    pub split_forced: bool,
    /// The dynamic plant at every sample time, N + 1 values like the optimal
    /// trajectory's soc (empty when not recorded).
    pub trace: ReplayTrace,
}

/// The replay's states at each sample time, for comparison with the QS
/// prediction sample by sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayTrace {
    /// State of charge, 1.
    pub soc: Vec<f64>,
    /// Coolant temperature, °C.
    pub coolant_temp_c: Vec<f64>,
    /// Fuel used since the start, g.
    pub fuel_g: Vec<f64>,
    /// Vehicle speed, m/s.
    pub v_veh_mps: Vec<f64>,
}

impl ReplayTrace {
    fn push(&mut self, obs: &capsimo_plant::Observation, fuel_kg: f64) {
        self.soc.push(obs.soc);
        self.coolant_temp_c.push(obs.coolant_temp_c);
        self.fuel_g.push(fuel_kg * 1000.0);
        self.v_veh_mps.push(obs.v_veh_mps);
    }
}

impl Replay {
    /// Fills the comparison with the QS prediction (fuel g, final soc).
    /// `soc_value_g` is the marginal value of charge, g per unit soc (NaN:
    /// unknown, the corrected figures are NaN too).
    pub fn set_reference(&mut self, qs_fuel_g: f64, qs_soc_final: f64, soc_value_g: f64) {
        let pct = |fuel: f64| {
            if qs_fuel_g > 0.0 {
                (fuel - qs_fuel_g) / qs_fuel_g * 100.0
            } else {
                0.0
            }
        };
        self.discrepancy_pct = pct(self.fuel_g);
        self.soc_difference = self.soc_final - qs_soc_final;
        self.fuel_soc_corrected_g = self.fuel_g - soc_value_g * self.soc_difference;
        self.corrected_discrepancy_pct = pct(self.fuel_soc_corrected_g);
    }
}

/// The plant inputs that force interval `k` of an optimal trajectory.
pub fn forced_inputs(traj: &Trajectory, k: usize, info: &PlantInfo) -> PlantInputs {
    let on = traj.engine_on[k];
    let gear = traj.gear[k];
    let split = if info.split_commands {
        SplitCommand {
            engine_on: Some(on),
            ice_torque_nm: on.then_some(traj.tau_ice_nm[k]),
            em2_force_n: info.has_em2.then_some(traj.f_em2_n[k]),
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

/// Replays `traj` (on `cycle`, resampled at the study's step) in a fresh plant.
pub fn replay(
    factory: &dyn PlantFactory,
    cycle: &Cycle,
    traj: &Trajectory,
    info: &PlantInfo,
    t0_c: f64,
    soc0: f64,
) -> Result<Replay, Error> {
    let mut plant = factory.create()?;
    let t = cycle.time_s();
    plant.reset(&InitialState {
        soc: soc0,
        coolant_temp_c: t0_c,
        v_veh_mps: cycle.speed_mps()[0],
    })?;
    let mut last = plant.observe();
    let (mut fuel, mut max_err) = (0.0, 0.0_f64);
    let intervals = traj.gear.len().min(t.len() - 1);
    let mut trace = ReplayTrace::default();
    trace.push(&last, 0.0);
    for k in 0..intervals {
        let mut inputs = forced_inputs(traj, k, info);
        let span = t[k + 1] - t[k];
        let subs = (span / SUBSTEP_S).ceil().max(1.0) as usize;
        let h = span / subs as f64;
        for j in 1..=subs {
            let (v_dem, grade) = cycle.at(t[k] + j as f64 * h);
            inputs.v_dem_mps = v_dem;
            inputs.slope_rad = grade.atan();
            plant.set_inputs(&inputs)?;
            plant.advance(h)?;
            let obs = plant.observe();
            check_observation(&obs, info)?;
            fuel += 0.5 * h * (last.fuel_flow_kg_s + obs.fuel_flow_kg_s);
            last = obs;
        }
        max_err = max_err.max((last.v_veh_mps - cycle.speed_mps()[k + 1]).abs());
        trace.push(&last, fuel);
    }
    Ok(Replay {
        fuel_g: fuel * 1000.0,
        soc_final: last.soc,
        discrepancy_pct: 0.0,
        soc_difference: 0.0,
        fuel_soc_corrected_g: f64::NAN,
        corrected_discrepancy_pct: f64::NAN,
        max_speed_error_kmh: max_err * 3.6,
        split_forced: info.split_commands,
        trace,
    })
}
