//! The series car's energy management: a thermostat on the state of charge
//! (the engine starts below `thermostat_soc_on`, stops above
//! `thermostat_soc_off`, each after its minimum on or off time) and
//! operating-line generation (the engine at its most efficient torque for
//! the power asked, the speed held by EM1).

use super::{Ecu, Limits, TickState};
use crate::reference::operating_line::OperatingLine;

/// Generator (EM1 and inverter) efficiency the power command assumes, 1.
const GENERATOR_EFFICIENCY: f64 = 0.9;
/// EM2 (motor and inverter) efficiency the power command assumes, 1.
const MOTOR_EFFICIENCY: f64 = 0.9;
/// Share of the battery's power EM2 may want before the engine starts
/// whatever the soc (early enough that EM2 still gets its demand while EM1
/// cranks), 1.
const SHORT_SHARE: f64 = 0.6;

impl Ecu {
    /// Whether the plant is a series car (no gearbox, EM1 generating only).
    pub(super) fn series(t: &TickState) -> bool {
        t.m.line.is_some()
    }

    /// The thermostat: the engine is wanted on below `thermostat_soc_on` and
    /// stays on until the soc exceeds `thermostat_soc_off`; it also starts
    /// when EM2 wants more than [`SHORT_SHARE`] of what the battery gives. Returns whether it
    /// is wanted on and whether that skips the dwell (the power shortfall).
    pub(super) fn thermostat(&mut self, t: &TickState) -> (bool, bool) {
        let c = &t.m.p.controller;
        if t.soc < c.thermostat_soc_on {
            self.charge_request = true;
        } else if t.soc > c.thermostat_soc_off {
            self.charge_request = false;
        }
        let p_el = (t.p_dem / MOTOR_EFFICIENCY).max(0.0);
        let short = p_el > SHORT_SHARE * t.p_el_dis;
        (self.charge_request || short, short && !self.engine_on)
    }

    /// The engine power the series car asks for, W: what EM2 draws (`f2` N
    /// at the wheels) and the aux load, plus the charging power while the
    /// thermostat asks for charge, through the generator; on the line.
    fn series_power_w(&self, t: &TickState, f2: f64) -> f64 {
        let c = &t.m.p.controller;
        let p_em2 = if f2 >= 0.0 {
            f2 * t.v / MOTOR_EFFICIENCY
        } else {
            f2 * t.v * MOTOR_EFFICIENCY
        };
        let charge = if self.charge_request {
            c.series_charge_power_w
        } else {
            0.0
        };
        let line = t.m.line.as_ref().map_or(0.0, OperatingLine::max_power_w);
        ((p_em2 + t.aux + charge) / GENERATOR_EFFICIENCY).clamp(0.0, line)
    }

    /// The series car's shaft target with EM2 at `f2` (N): the commanded
    /// speed of a split command (held by EM1, or by the engine's governor
    /// when EM1 is disabled, even with the engine off), else the operating
    /// line's speed for the power asked while the engine runs; and the
    /// engine torque for it (N·m).
    pub(super) fn series_shaft(&self, t: &TickState, lim: &Limits, f2: f64) -> Option<(f64, f64)> {
        let line = t.m.line.as_ref()?;
        let idle = t.m.p.engine.idle_speed_rad_s;
        let p_eng = self.series_power_w(t, f2);
        let w_line = line.speed_rad_s(p_eng);
        let torque = (p_eng / t.w.max(idle)).min(lim.t_ice_max);
        match t.inp.split.shaft_speed_rad_s {
            Some(w) => Some((w, t.inp.split.ice_torque_nm.unwrap_or(torque))),
            None if self.engine_on => Some((w_line, t.inp.split.ice_torque_nm.unwrap_or(torque))),
            None => None,
        }
    }
}
