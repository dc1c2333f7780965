//! The built-in reference plants: a compact combined (series-parallel) HEV and
//! the same car as a mild parallel HEV (paper Section 2.2, Fig. 2, Section 3),
//! as a conventional car (engine and gearbox, alternator, optional stop/start
//! starter) and as a series HEV (engine-driven generator EM1, traction
//! machine EM2, no gearbox: gears = 0).
//!
//! A real ODE model behind the black-box contract:
//! * **Continuous states** `x_c`: vehicle speed, engine/EM1 shaft speed,
//!   half-shaft twist (driveline compliance), soc, coolant temperature,
//!   battery polarisation voltage — plus an energy ledger ([`Ledger`]).
//! * **Discrete states** `x_d`: gear, clutch phase (open, synchronising,
//!   slipping, locked), engine on/off, electric/parallel mode, driver and
//!   shaft-speed integrators, dwell timers — updated by an ECU every
//!   `controller.tick_s`, so that every event falls on a step boundary.
//! * Integrated by the adaptive Dormand–Prince 5(4) of [`crate::ode`] between
//!   ECU ticks.
//!
//! Parameters come from a TOML file ([`PlantParams`]); the variant from its
//! `kind` key.
//!
//! ```
//! use capsimo_plant::reference::ReferencePlantFactory;
//! use capsimo_plant::{InitialState, PlantFactory, PlantInputs};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../plants/compact-mild.toml");
//! let factory = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
//! let mut plant = factory.create().unwrap();
//! plant.reset(&InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 15.0 }).unwrap();
//! plant.set_inputs(&PlantInputs { v_dem_mps: 15.0, ..Default::default() }).unwrap();
//! plant.advance(10.0).unwrap();
//! assert!((plant.observe().v_veh_mps - 15.0).abs() < 0.1);
//! ```
//!
//! ## Definitions of the observations
//! * `f_veh_n`: the sum of the wheel forces of the front driveline, of EM2 and
//!   of the friction brakes (`F_trn + F_EM2 + F_brk`), i.e. the force that with
//!   the road load and `F_load` accelerates the equivalent mass.
//! * `tau_s_nm`, `omega_s_rad_s`: torque and speed of the shaft leaving EM1
//!   towards the clutch; the torque includes `tau_load` (it acts on this
//!   shaft), so that at steady state `tau_s = tau_ICE + tau_EM1`.
//! * `gear`: the selected gear (the new one from the start of a shift).

mod components;
mod dynamics;
mod ecu;
mod operating_line;
pub mod params;
pub mod sizing;

use std::path::Path;

pub use dynamics::Ledger;
pub use params::{EmissionParams, PlantKind, PlantParams};

/// Revision of the reference plants' behaviour (their dynamics and ECU
/// rules) for the same parameter file. Map caches key on it, so maps of a
/// plant file made before a change of behaviour are regenerated. 2: the
/// conventional car lugs in gear at its idle speed and holds its gear under
/// a demand the next one cannot carry. 3: the series car's operating line
/// keeps a 5 % torque reserve below full load.
pub const MODEL_REVISION: u32 = 3;

use crate::contract::{BatteryFacts, Species};
use crate::contract::{
    InitialState, Observation, Plant, PlantFactory, PlantInfo, PlantInputs, check_initial_state,
    check_inputs,
};
use crate::error::PlantError;
use crate::ode::Dopri5;
use crate::ratings::Ratings;
use dynamics::{Clutch, Command, LEDGER, Model, N, PHI, SOC, TEMP, URC, V, W};
use ecu::{Ecu, Phase};
use sizing::Component;

/// What the plant's components do at this instant — internal, not part of the
/// black-box contract (for tests and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Internals {
    /// Engine fuelled.
    pub engine_fuelled: bool,
    /// Engine brake torque, N·m.
    pub ice_nm: f64,
    /// EM1 torque, N·m.
    pub em1_nm: f64,
    /// EM2 torque, N·m.
    pub em2_nm: f64,
    /// Friction brake force (≤ 0 when moving forward), N.
    pub brake_n: f64,
    /// Front driveline wheel force, N.
    pub front_n: f64,
    /// EM2 wheel force, N.
    pub em2_n: f64,
    /// Clutch transmits torque (locked or slipping).
    pub clutch_closed: bool,
    /// Clutch locked.
    pub clutch_locked: bool,
    /// Battery current (positive discharging), A.
    pub battery_current_a: f64,
    /// Battery polarisation voltage, V.
    pub polarization_v: f64,
    /// Half-shaft twist, rad.
    pub twist_rad: f64,
}

/// A reference plant instance (combined, mild, conventional or series).
#[derive(Clone, Debug)]
pub struct ReferencePlant {
    model: Model,
    info: PlantInfo,
    x: [f64; N],
    t: f64,
    ticks: u64,
    ecu: Ecu,
    cmd: Command,
    inputs: PlantInputs,
    solver: Dopri5<N>,
    ready: bool,
    fresh: bool,
}

impl ReferencePlant {
    /// A plant from validated parameters.
    pub fn new(params: PlantParams) -> Result<ReferencePlant, PlantError> {
        params.check(Path::new(&params.name))?;
        let s = &params.solver;
        let a = s.atol_speed_mps;
        let mut atol = [f64::INFINITY; N];
        atol[V] = a;
        atol[W] = a * 10.0;
        atol[PHI] = a * 1e-2;
        atol[SOC] = a * 1e-2;
        atol[TEMP] = a * 10.0;
        atol[URC] = a * 10.0;
        let mut solver = Dopri5::new(s.rtol, atol);
        solver.h_max = s.max_step_s;
        solver.h_min = 1e-10;
        let model = Model::new(params);
        let p = &model.p;
        let info = PlantInfo {
            name: p.name.clone(),
            gears: model.gears(),
            parts: p.parts(),
            split_commands: true,
            mass_kg: p.vehicle.mass_kg,
            fuel_lhv_j_per_kg: p.engine.fuel_lhv_j_per_kg,
            fuel_density_kg_per_m3: p.engine.fuel_density_kg_per_m3,
            // Series cells: the pack's charge is one cell's; its nominal
            // voltage the open-circuit voltage at half charge.
            battery: p.battery.as_ref().map(|b| BatteryFacts {
                capacity_ah: b.capacity_ah,
                nominal_voltage_v: b.ocv_v(0.5),
            }),
            emissions: if p.engine.emissions.is_some() {
                Species::ALL.to_vec()
            } else {
                vec![]
            },
            ratings: Ratings {
                engine_kw: p.peak_power_kw(Component::Engine),
                engine_displacement_l: Some(p.engine.displacement_l),
                em1_kw: p.peak_power_kw(Component::Em1),
                em2_kw: p.peak_power_kw(Component::Em2),
            },
            plug_in: p.battery.as_ref().is_some_and(|b| b.plug_in),
            reports_battery_power: p.battery.is_some(),
        };
        Ok(ReferencePlant {
            model,
            info,
            x: [0.0; N],
            t: 0.0,
            ticks: 0,
            ecu: Ecu::new(),
            cmd: Command::default(),
            inputs: PlantInputs::default(),
            solver,
            ready: false,
            fresh: false,
        })
    }

    /// Loads a parameter file and builds the plant.
    pub fn from_file(path: &Path) -> Result<ReferencePlant, PlantError> {
        Self::new(PlantParams::load(path)?)
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.model.p
    }

    /// The energy ledger since the last reset, J.
    pub fn ledger(&self) -> Ledger {
        Ledger::from_state(&self.x)
    }

    /// Kinetic energy of the equivalent vehicle mass and the shaft plus the
    /// elastic energy of the half shafts, J.
    pub fn mechanical_energy_j(&self) -> f64 {
        self.model.mechanical_energy_j(&self.x)
    }

    /// Energy stored in the battery's polarisation capacitance, J.
    pub fn polarization_energy_j(&self) -> f64 {
        self.model.polarization_energy_j(&self.x)
    }

    /// Counters of the integrator since creation.
    pub fn solver_stats(&self) -> crate::ode::OdeStats {
        self.solver.stats()
    }

    /// What the components do now (not part of the contract).
    pub fn internals(&self) -> Internals {
        let mut dx = [0.0; N];
        let o = self.model.rhs(&self.x, &self.cmd, &self.inputs, &mut dx);
        Internals {
            engine_fuelled: dx[LEDGER] > 0.0,
            ice_nm: o.ice_nm,
            em1_nm: o.em1_nm,
            em2_nm: o.em2_nm,
            brake_n: o.f_brake_n,
            front_n: o.f_front_n,
            em2_n: o.f_em2_n,
            clutch_closed: self.cmd.clutch != Clutch::Open && self.cmd.gear > 0,
            clutch_locked: self.cmd.clutch == Clutch::Locked && self.cmd.gear > 0,
            battery_current_a: o.i_batt_a,
            polarization_v: self.x[URC],
            twist_rad: self.x[PHI],
        }
    }

    /// Replaces the command, handling the clutch events: opening releases the
    /// half-shaft twist (its elastic energy is booked as a driveline loss).
    fn apply(&mut self, cmd: Command) {
        let was_locked = self.cmd.clutch == Clutch::Locked && self.cmd.gear > 0;
        let locked = cmd.clutch == Clutch::Locked && cmd.gear > 0;
        if was_locked && (!locked || cmd.gear != self.cmd.gear) {
            let k = self.model.dl.stiffness_nm_per_rad;
            self.x[LEDGER + 6] += 0.5 * k * self.x[PHI] * self.x[PHI];
            self.x[PHI] = 0.0;
        }
        if !was_locked && locked {
            self.x[PHI] = 0.0;
        }
        self.cmd = cmd;
    }

    fn fail(&mut self, reason: String) -> PlantError {
        self.ready = false;
        PlantError::StepFailed {
            t_s: self.t,
            reason,
        }
    }
}

impl Plant for ReferencePlant {
    fn info(&self) -> PlantInfo {
        self.info.clone()
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        check_initial_state(init)?;
        self.x = [0.0; N];
        self.x[V] = init.v_veh_mps;
        self.x[SOC] = init.soc;
        self.x[TEMP] = init.coolant_temp_c;
        self.t = 0.0;
        self.ticks = 0;
        // A reset plant must not remember its past: the step-size controller
        // restarts too, so a run never depends on what the instance did before
        // (map workers reuse instances across sweep lines).
        self.solver.reset();
        self.inputs = PlantInputs {
            v_dem_mps: init.v_veh_mps,
            ..PlantInputs::default()
        };
        self.cmd = self.ecu.initialise(&self.model, &mut self.x, &self.inputs);
        self.ready = true;
        self.fresh = true;
        Ok(())
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        check_inputs(inputs, &self.info)?;
        self.inputs = *inputs;
        // A part the plant does not have cannot be enabled.
        let parts = self.info.parts;
        self.inputs.enables.em1 &= parts.em1;
        self.inputs.enables.em2 &= parts.em2;
        if self.fresh {
            // Before the first step: start the driveline consistently with the inputs.
            self.cmd = self.ecu.initialise(&self.model, &mut self.x, &self.inputs);
        }
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::invalid_input(
                "dt_s",
                dt_s,
                "a finite step > 0 s",
            ));
        }
        let tick = self.model.p.controller.tick_s;
        let t_end = self.t + dt_s;
        // Times within `eps` of a tick count as the tick (no slivers from rounding).
        let eps = 1e-6 * tick;
        while self.t < t_end {
            let next_tick = self.ticks as f64 * tick;
            if self.t >= next_tick - eps {
                let cmd = self.ecu.tick(&self.model, &self.x, &self.inputs, tick);
                self.apply(cmd);
                self.ticks += 1;
                continue;
            }
            let t1 = if next_tick < t_end - eps {
                next_tick
            } else {
                t_end
            };
            let model = &self.model;
            let cmd = self.cmd;
            let inputs = self.inputs;
            let result = self.solver.integrate(
                |_t, y, dy| {
                    model.rhs(y, &cmd, &inputs, dy);
                },
                self.t,
                &mut self.x,
                t1,
            );
            if let Err(e) = result {
                return Err(self.fail(e.to_string()));
            }
            self.t = t1;
        }
        self.t = t_end;
        if self.x[SOC] < -0.05 || self.x[SOC] > 1.05 {
            let soc = self.x[SOC];
            return Err(self.fail(format!("state of charge {soc:.3} left the battery's range")));
        }
        self.fresh = false;
        Ok(())
    }

    fn observe(&self) -> Observation {
        let mut dx = [0.0; N];
        let o = self.model.rhs(&self.x, &self.cmd, &self.inputs, &mut dx);
        Observation {
            t_s: self.t,
            soc: self.x[SOC],
            dsoc_dt_per_s: o.dsoc,
            coolant_temp_c: self.x[TEMP],
            dcoolant_dt_k_per_s: o.dtemp,
            gear: self.cmd.gear,
            fuel_flow_kg_s: o.fuel_kg_s,
            v_veh_mps: self.x[V],
            f_veh_n: o.f_veh_n,
            tau_s_nm: o.tau_s_nm,
            omega_s_rad_s: self.x[W],
            engine_out_kg_s: self
                .model
                .p
                .engine
                .emissions
                .as_ref()
                .map_or([0.0; 3], |e| {
                    e.engine_out_kg_s(self.x[W], o.ice_nm, o.fuel_kg_s, self.x[TEMP])
                }),
            battery_power_w: o.p_batt_w,
        }
    }
}

impl ReferencePlant {
    /// Whether the ECU has the engine switched on (it may still be unfuelled
    /// below its lowest running speed). Not part of the contract.
    pub fn engine_on(&self) -> bool {
        self.ecu.engine_on
    }

    /// Whether the ECU is synchronising or shifting (clutch open for engagement).
    pub fn shifting(&self) -> bool {
        self.ecu.phase == Phase::Syncing
    }
}

/// Creates [`ReferencePlant`]s from one parameter set (one per worker).
#[derive(Clone, Debug)]
pub struct ReferencePlantFactory {
    params: PlantParams,
}

impl ReferencePlantFactory {
    /// A factory for validated parameters.
    pub fn new(params: PlantParams) -> Result<ReferencePlantFactory, PlantError> {
        params.check(Path::new(&params.name))?;
        Ok(ReferencePlantFactory { params })
    }

    /// Loads and validates a parameter file.
    pub fn from_file(path: &Path) -> Result<ReferencePlantFactory, PlantError> {
        Ok(ReferencePlantFactory {
            params: PlantParams::load(path)?,
        })
    }

    /// The parameters every plant gets.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// A concrete plant (with the non-contract accessors).
    pub fn create_reference(&self) -> Result<ReferencePlant, PlantError> {
        ReferencePlant::new(self.params.clone())
    }
}

impl PlantFactory for ReferencePlantFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(self.create_reference()?))
    }
}
