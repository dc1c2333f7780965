//! The slave's state machine in safe Rust: variable storage, the lazy reset
//! and input hand-over to [`ReferencePlant`], and stepping. The FFI layer in
//! `ffi.rs` only converts pointers and catches panics.

use capsimo_plant::{
    Enables, InitialState, Observation, Plant, PlantInputs, ReferencePlant, SplitCommand,
};

use crate::vars::{self, Kind};

/// Number of Real value references below the outputs (inputs and parameters).
const REAL_SLOTS: usize = vars::FIRST_OUTPUT as usize;
/// Number of Boolean inputs.
const BOOL_SLOTS: usize = 9;

/// One instance of the exported plant.
pub(crate) struct Slave {
    plant: ReferencePlant,
    reals: [f64; REAL_SLOTS],
    bools: [bool; BOOL_SLOTS],
    gear_hold: i32,
    /// The plant must be reset (start, `fmi2Reset`, changed parameter).
    needs_reset: bool,
    /// Inputs changed since they were last handed to the plant.
    dirty: bool,
    obs: Observation,
    /// `obs` is up to date (the plant has not changed since it was read).
    obs_valid: bool,
    time_s: f64,
}

impl Slave {
    pub(crate) fn new(plant: ReferencePlant) -> Slave {
        let mut slave = Slave {
            plant,
            reals: [0.0; REAL_SLOTS],
            bools: [false; BOOL_SLOTS],
            gear_hold: -1,
            needs_reset: true,
            dirty: true,
            obs: Observation::default(),
            obs_valid: false,
            time_s: 0.0,
        };
        slave.start_values();
        slave
    }

    /// All inputs and parameters back to their start values (`fmi2Reset`).
    pub(crate) fn start_values(&mut self) {
        for v in vars::VARIABLES
            .iter()
            .filter(|v| v.causality != vars::Causality::Output)
        {
            match v.kind {
                Kind::Real => self.reals[v.vr as usize] = v.start,
                Kind::Boolean => self.bools[v.vr as usize] = v.start != 0.0,
                Kind::Integer => self.gear_hold = v.start as i32,
            }
        }
        self.needs_reset = true;
        self.dirty = true;
        self.time_s = 0.0;
    }

    fn initial_state(&self) -> InitialState {
        InitialState {
            soc: self.reals[vars::SOC0 as usize],
            coolant_temp_c: self.reals[vars::T0 as usize],
            v_veh_mps: self.reals[vars::V0 as usize],
        }
    }

    fn inputs(&self) -> Result<PlantInputs, String> {
        let r = |vr: u32| self.reals[vr as usize];
        let b = |vr: u32| self.bools[vr as usize];
        let when = |flag: u32, value: f64| b(flag).then_some(value);
        let gear_hold =
            match self.gear_hold {
                -1 => None,
                g => Some(u8::try_from(g).map_err(|_| {
                    format!("gear_hold = {g}: expected -1 (none) or a gear 0..=255")
                })?),
            };
        let [ice, em1, em2, brake] = vars::ENABLES.map(b);
        Ok(PlantInputs {
            enables: Enables {
                ice,
                em1,
                em2,
                brake,
            },
            f_load_n: r(vars::F_LOAD),
            tau_load_nm: r(vars::TAU_LOAD),
            soc_ext_per_s: r(vars::SOC_EXT),
            coolant_ext_k_per_s: r(vars::T_EXT),
            gear_hold,
            v_dem_mps: r(vars::V_DEM),
            slope_rad: r(vars::SLOPE),
            split: SplitCommand {
                ice_torque_nm: when(vars::ICE_TORQUE_SET, r(vars::ICE_TORQUE_CMD)),
                em2_force_n: when(vars::EM2_FORCE_SET, r(vars::EM2_FORCE_CMD)),
                shaft_speed_rad_s: when(vars::SHAFT_SPEED_SET, r(vars::SHAFT_SPEED_CMD)),
                engine_on: b(vars::ENGINE_ON_SET).then_some(b(vars::ENGINE_ON_CMD)),
            },
        })
    }

    /// Brings the plant up to date with the variables: reset if needed, then
    /// hand over changed inputs, then refresh the observation.
    fn sync(&mut self) -> Result<(), String> {
        if self.needs_reset {
            self.plant
                .reset(&self.initial_state())
                .map_err(|e| e.to_string())?;
            self.needs_reset = false;
            self.dirty = true;
        }
        if self.dirty {
            let inputs = self.inputs()?;
            self.plant.set_inputs(&inputs).map_err(|e| e.to_string())?;
            self.dirty = false;
        }
        self.obs = self.plant.observe();
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: start the plant at `time_s`.
    pub(crate) fn initialise(&mut self, start_s: f64) -> Result<(), String> {
        self.needs_reset = true;
        self.obs_valid = false;
        self.sync()?;
        self.time_s = start_s;
        Ok(())
    }

    pub(crate) fn get_real(&mut self, vr: u32) -> Result<f64, String> {
        let slot = vr as usize;
        if slot < REAL_SLOTS && vars::find(Kind::Real, vr).is_some() {
            return Ok(self.reals[slot]);
        }
        let o = {
            self.sync()?;
            &self.obs
        };
        let values = [
            o.soc,
            o.dsoc_dt_per_s,
            o.coolant_temp_c,
            o.dcoolant_dt_k_per_s,
            o.fuel_flow_kg_s,
            o.v_veh_mps,
            o.f_veh_n,
            o.tau_s_nm,
            o.omega_s_rad_s,
            o.engine_out_kg_s[0],
            o.engine_out_kg_s[1],
            o.engine_out_kg_s[2],
            o.battery_power_w,
        ];
        vr.checked_sub(vars::FIRST_OUTPUT)
            .and_then(|i| values.get(i as usize).copied())
            .ok_or_else(|| format!("no Real variable with value reference {vr}"))
    }

    pub(crate) fn set_real(&mut self, vr: u32, value: f64) -> Result<(), String> {
        let var = vars::find(Kind::Real, vr).filter(|v| v.causality != vars::Causality::Output);
        let var =
            var.ok_or_else(|| format!("no settable Real variable with value reference {vr}"))?;
        self.reals[vr as usize] = value;
        if var.causality == vars::Causality::Parameter {
            self.needs_reset = true;
        }
        self.dirty = true;
        Ok(())
    }

    pub(crate) fn get_integer(&mut self, vr: u32) -> Result<i32, String> {
        match vr {
            vars::GEAR_HOLD => Ok(self.gear_hold),
            vars::GEAR => {
                self.sync()?;
                Ok(i32::from(self.obs.gear))
            }
            _ => Err(format!("no Integer variable with value reference {vr}")),
        }
    }

    pub(crate) fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), String> {
        if vr != vars::GEAR_HOLD {
            return Err(format!(
                "no settable Integer variable with value reference {vr}"
            ));
        }
        self.gear_hold = value;
        self.dirty = true;
        Ok(())
    }

    pub(crate) fn get_boolean(&self, vr: u32) -> Result<bool, String> {
        self.bools
            .get(vr as usize)
            .copied()
            .ok_or_else(|| format!("no Boolean variable with value reference {vr}"))
    }

    pub(crate) fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), String> {
        let slot = self
            .bools
            .get_mut(vr as usize)
            .ok_or_else(|| format!("no Boolean variable with value reference {vr}"))?;
        *slot = value;
        self.dirty = true;
        Ok(())
    }

    /// `fmi2DoStep` from `t_s` over `h_s`.
    pub(crate) fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<(), String> {
        if (t_s - self.time_s).abs() > 1e-9 * (1.0 + t_s.abs()) {
            return Err(format!(
                "doStep at t = {t_s} s, but the slave is at t = {} s",
                self.time_s
            ));
        }
        self.sync()?;
        self.plant.advance(h_s).map_err(|e| {
            // The plant needs a reset after a failure; the host must call fmi2Reset.
            self.needs_reset = true;
            e.to_string()
        })?;
        self.time_s = t_s + h_s;
        self.obs_valid = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slave() -> Slave {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../plants/compact-combined.toml"
        );
        Slave::new(ReferencePlant::from_file(path.as_ref()).unwrap())
    }

    #[test]
    fn steps_like_the_plant_itself() {
        let mut s = slave();
        s.set_real(vars::T0, 90.0).unwrap();
        s.set_real(vars::V0, 10.0).unwrap();
        s.initialise(0.0).unwrap();
        s.set_real(vars::V_DEM, 12.0).unwrap();
        for k in 0..20 {
            s.do_step(f64::from(k) * 0.5, 0.5).unwrap();
        }
        let mut p = ReferencePlant::from_file(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../plants/compact-combined.toml"
            )
            .as_ref(),
        )
        .unwrap();
        p.reset(&InitialState {
            soc: 0.5,
            coolant_temp_c: 90.0,
            v_veh_mps: 10.0,
        })
        .unwrap();
        p.set_inputs(&PlantInputs {
            v_dem_mps: 12.0,
            ..Default::default()
        })
        .unwrap();
        for _ in 0..20 {
            p.advance(0.5).unwrap();
        }
        assert_eq!(
            s.get_real(vars::FIRST_OUTPUT + 5).unwrap(),
            p.observe().v_veh_mps
        );
        assert_eq!(
            s.get_integer(vars::GEAR).unwrap(),
            i32::from(p.observe().gear)
        );
    }

    #[test]
    fn bad_references_and_steps_are_errors() {
        let mut s = slave();
        assert!(s.set_real(vars::FIRST_OUTPUT, 1.0).is_err());
        assert!(s.get_real(99).is_err());
        assert!(s.set_integer(vars::GEAR, 1).is_err());
        assert!(s.set_boolean(42, true).is_err());
        s.initialise(0.0).unwrap();
        assert!(
            s.do_step(5.0, 1.0)
                .unwrap_err()
                .contains("slave is at t = 0")
        );
        s.set_integer(vars::GEAR_HOLD, -7).unwrap();
        assert!(s.do_step(0.0, 1.0).unwrap_err().contains("gear_hold = -7"));
    }
}
