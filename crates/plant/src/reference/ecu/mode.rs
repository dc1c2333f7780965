//! Mode and start/stop: electric (EV or series) or parallel driving, and the
//! engine on/off decision, each with hysteresis and dwell times.

use super::{Ecu, TickState};

/// The demand flags behind the mode and start/stop decisions of one tick.
pub(super) struct Demand {
    /// The front driveline can drive (a gear and the engine or EM1).
    front_possible: bool,
    /// No charge request is latched.
    soc_ok: bool,
    /// Series mode may drive (combined, charge requested, low speed and power).
    series_ok: bool,
    /// Electric driving may drive (combined, no charge request, low demand).
    ev_ok: bool,
    /// Low demand (or braking) has lasted long enough to stop or decouple the engine.
    low_sustained: bool,
    /// Braking has lasted long enough to decouple a running engine.
    sustained_braking: bool,
    /// Demand beyond electric driving: start the engine whatever the dwell.
    urgent: bool,
}

impl Ecu {
    /// Demand flags of this tick, with the charge-request latch and the
    /// low-demand and braking timers that debounce them.
    pub(super) fn assess_demand(
        &mut self,
        t: &TickState,
        f2_max: f64,
        front_possible: bool,
    ) -> Demand {
        let c = &t.m.p.controller;
        let en = t.inp.enables;
        let (v, soc, p_dem, f_dem) = (t.v, t.soc, t.p_dem, t.f_dem);
        // Mode (combined): electric/series with the clutch open, or parallel.
        let hyst = c.threshold_hysteresis;
        let widen = if self.electric {
            1.0 + hyst
        } else {
            1.0 - hyst
        };
        // Charge request latch: set below soc_low, cleared above soc_low + 2·hysteresis.
        if soc < c.soc_low {
            self.charge_request = true;
        } else if soc > c.soc_low + 2.0 * c.soc_hysteresis {
            self.charge_request = false;
        }
        let soc_ok = !self.charge_request;
        // Electric driving takes more power the fuller the battery (uses the charge of load-point shifting).
        let ev_power = c.ev_max_power_w * (1.0 + (soc - c.soc_target) / 0.1).clamp(0.5, 2.0);
        let low_demand = p_dem <= ev_power * widen && v <= c.ev_max_speed_mps * widen;
        let series_ok = t.em2
            && en.ice
            && en.em1
            && !soc_ok
            && v <= c.series_max_speed_mps * widen
            && p_dem <= c.ev_max_power_w * widen
            && f_dem <= 0.9 * f2_max.max(0.0);
        let ev_ok = t.em2 && soc_ok && low_demand && f_dem <= 0.9 * f2_max.max(0.0);
        let braking = t.braking();
        // Low demand must hold for a while before the engine stops or decouples.
        self.low_demand_timer_s = if low_demand || braking {
            self.low_demand_timer_s + t.dt
        } else {
            0.0
        };
        let low_sustained = self.low_demand_timer_s >= 2.0;
        // Demand beyond electric driving: start now, whatever the dwell.
        let urgent = p_dem > c.ev_max_power_w * (1.0 + hyst) || self.sat_pos && f_dem > 0.0;
        self.braking_timer_s = if braking {
            self.braking_timer_s + t.dt
        } else {
            0.0
        };
        // A short lift-off does not decouple a running engine.
        let sustained_braking = self.braking_timer_s >= 1.5;
        Demand {
            front_possible,
            soc_ok,
            series_ok,
            ev_ok,
            low_sustained,
            sustained_braking,
            urgent,
        }
    }

    /// Electric (clutch open: EV or series) or parallel, with a dwell of 1 s
    /// between changes unless a split command decides.
    pub(super) fn choose_mode(&mut self, t: &TickState, d: &Demand) {
        let c = &t.m.p.controller;
        let split = t.inp.split;
        let mut electric = if !d.front_possible {
            true
        } else if !t.em2 {
            false
        } else if split.engine_on.is_some() || split.ice_torque_nm.is_some() {
            // A replayed split decides itself: coupled unless the gear is neutral.
            false
        } else if t.braking() {
            self.electric
                || !self.engine_on
                || d.sustained_braking && self.engine_timer_s >= c.engine_min_on_s
        } else {
            (d.ev_ok || d.series_ok) && (self.electric || d.low_sustained || !self.engine_on)
        };
        if electric != self.electric
            && d.front_possible
            && self.mode_timer_s < 1.0
            && split.engine_on.is_none()
        {
            electric = self.electric;
        }
        if electric != self.electric {
            self.electric = electric;
            self.mode_timer_s = 0.0;
        }
    }

    /// Engine on/off with minimum on and off times; urgent demand, a sole
    /// engine, a split command and a disabled engine skip the dwell.
    pub(super) fn start_stop(&mut self, t: &TickState, d: &Demand) {
        let p = &t.m.p;
        let c = &p.controller;
        let en = t.inp.enables;
        let braking = t.braking();
        let mut on = if t.em2 {
            if self.electric {
                d.series_ok || (!d.soc_ok && t.v <= c.series_max_speed_mps && en.em1 && !braking)
            } else {
                true
            }
        } else {
            // Mild (or combined with EM2 disabled): stop when braking or at low demand.
            let em1_can = en.em1 && t.p_el_dis > 1000.0;
            // Braking needs no stop: the engine is unfuelled (fuel cut) anyway.
            let want = braking || !(d.soc_ok && d.low_sustained && em1_can);
            let stopped = t.w < p.engine.min_fuel_speed_rad_s && t.v < 0.5;
            (want || !em1_can) && !stopped
        };
        let mut forced = d.urgent && on && !self.engine_on;
        if Self::series(t) {
            (on, forced) = self.thermostat(t);
        }
        if t.sole_ice() {
            // A conventional stop/start engine stops at standstill; any
            // other engine that must run on its own runs.
            on = self.stop_start_conventional(t).unwrap_or(true);
            forced = true;
        }
        if let Some(b) = t.inp.split.engine_on {
            on = b;
            forced = true;
        }
        if !en.ice {
            on = false;
            forced = true;
        }
        if on != self.engine_on && !forced {
            let dwell = if self.engine_on {
                c.engine_min_on_s
            } else {
                c.engine_min_off_s
            };
            if self.engine_timer_s < dwell {
                on = self.engine_on;
            }
        }
        if on != self.engine_on {
            self.engine_on = on;
            self.engine_timer_s = 0.0;
        }
    }
}
