//! The conventional car's engine management: stop/start with the starter
//! (when the file has a `[starter]` table), the alternator that carries the
//! auxiliary load, and the 12 V battery's charge the alternator repays.

use super::{Ecu, Limits, TickState};
use crate::reference::dynamics::{Command, Model};

/// Share of the lowest fuelled speed up to which the starter cranks (the
/// engine fires from there, the speed above which the dynamics fuel it), 1.
const CRANK_FIRE_SHARE: f64 = 0.6;

/// Below this speed a slipping conventional car is launching, m/s.
const LAUNCH_SPEED_MPS: f64 = 5.0;

/// Decay of the conventional shift schedule's peak demand, N/s.
const PEAK_DECAY_N_PER_S: f64 = 500.0;

impl Ecu {
    /// Whether the plant is a conventional car (no electric machine, an
    /// alternator).
    pub(super) fn conventional(m: &Model) -> bool {
        m.p.alternator.is_some()
    }

    /// The lowest shaft speed at which the ECU fuels the engine, rad/s: the
    /// starter's firing speed for a stop/start car, else the lowest fuelled
    /// speed (a hybrid's EM1 brings the engine there).
    pub(super) fn fuel_speed_rad_s(m: &Model) -> f64 {
        let min_fuel = m.p.engine.min_fuel_speed_rad_s;
        if m.p.starter.is_some() {
            CRANK_FIRE_SHARE * min_fuel
        } else {
            min_fuel
        }
    }

    /// Stop/start of a conventional car: the engine stops once the car has
    /// stood `stop_delay_s` with nothing demanded and a warm engine, and
    /// restarts as soon as the driver demands a speed. Returns `Some(false)`
    /// while it should be stopped, `None` when the rules of a running
    /// engine apply (no starter: always `None`).
    pub(super) fn stop_start_conventional(&mut self, t: &TickState) -> Option<bool> {
        let s = t.m.p.starter.as_ref()?;
        let standing = t.v < 0.1 && t.inp.v_dem_mps < 0.01;
        self.standstill_timer_s = if standing {
            self.standstill_timer_s + t.dt
        } else {
            0.0
        };
        let stop = self.standstill_timer_s >= s.stop_delay_s && t.temp >= s.min_coolant_temp_c;
        stop.then_some(false)
    }

    /// Whether the clutch may close: a conventional car keeps it open while
    /// its engine is stopped or being cranked (the starter turns the engine
    /// alone); a hybrid always may.
    pub(super) fn clutch_allowed(&self, t: &TickState) -> bool {
        if !Self::conventional(t.m) {
            return true;
        }
        self.engine_on && !self.cranking(t)
    }

    /// The starter is turning a switched-on engine below its firing speed.
    fn cranking(&self, t: &TickState) -> bool {
        t.m.p.starter.is_some()
            && self.engine_on
            && t.inp.enables.ice
            && t.w < CRANK_FIRE_SHARE * t.m.p.engine.min_fuel_speed_rad_s
    }

    /// The 12 V side of a conventional car for this tick: the starter while
    /// cranking; while the engine runs the alternator delivers the aux load
    /// plus the recharge of what the 12 V battery gave while it stood, and
    /// the engine's torque request grows by the alternator's torque. Books
    /// the 12 V battery's estimated charge deficit (J).
    pub(super) fn low_voltage(&mut self, t: &TickState, cmd: &mut Command) {
        let p = &t.m.p;
        let Some(alt) = &p.alternator else {
            return;
        };
        let cranking = self.cranking(t);
        if let (Some(s), true) = (&p.starter, cranking) {
            cmd.starter_nm = s.crank_torque_nm;
            self.lv_deficit_j += s.crank_power_w * t.dt;
        }
        let recharge = if self.lv_deficit_j > 0.0 {
            alt.recharge_power_w
        } else {
            0.0
        };
        if cmd.fuel {
            cmd.alternator_w = alt.aux_power_w + recharge;
            self.lv_deficit_j = (self.lv_deficit_j - recharge * t.dt).max(0.0);
            let w = t.w.max(0.5 * p.engine.min_fuel_speed_rad_s);
            let tau_alt = cmd.alternator_w / (alt.efficiency * w);
            // On overrun (fuel cut, the engine dragged) the car drives the
            // alternator; above it the engine adds the alternator's torque,
            // fading in over one alternator torque above the fuel cut so
            // that the request stays continuous (no limit cycle at the edge).
            let friction = p.engine.friction_nm(t.w, t.temp);
            let share = ((cmd.ice_nm + friction) / tau_alt.max(1e-9)).clamp(0.0, 1.0);
            let max = p.engine.max_brake_torque_nm(t.w, t.temp);
            cmd.ice_nm = (cmd.ice_nm + share * tau_alt).min(max);
        } else if !cranking && t.w > 0.5 * p.engine.min_fuel_speed_rad_s {
            // On overrun the car drives the alternator through the dragged
            // engine: its torque adds to the drag, and the 12 V battery
            // gives nothing (else a fuel cut would leave a debt that the
            // fuelled engine repays later: a hidden state no map can see).
            cmd.alternator_w = alt.aux_power_w;
        } else {
            // The 12 V battery carries the load while the engine stands.
            self.lv_deficit_j += alt.aux_power_w * t.dt;
        }
    }

    /// The clutch torque of a slipping launch for the demanded `tau_dem`
    /// (N·m at the clutch): a conventional car's engine alone feeds the
    /// clutch, so it gets no more than the engine has in hand at its speed
    /// (nothing at its lowest fuelled speed, rising to 90 % of full load at
    /// the launch speed, so that the engine revs up to it), lest the launch
    /// stall it; a hybrid's EM1 helps, so it gets it all. `w_sync` is the
    /// gearbox speed, rad/s.
    pub(super) fn launch_torque_nm(t: &TickState, lim: &Limits, tau_dem: f64, w_sync: f64) -> f64 {
        if !Self::conventional(t.m) {
            return tau_dem;
        }
        let min_fuel = t.m.p.engine.min_fuel_speed_rad_s;
        let w_launch = Self::launch_speed_rad_s(t, lim, tau_dem, w_sync);
        let share = ((t.w - min_fuel) / (w_launch - min_fuel).max(1.0)).clamp(0.0, 1.0);
        tau_dem.min(0.9 * lim.t_ice_max * share)
    }

    /// The lowest engine speed of a slipping launch (gearbox speed `w_sync`
    /// below idle, rad/s), rad/s: idle, raised for
    /// a conventional car towards the shift schedule's high-load speed as the
    /// demand nears full load (a driver launching hard revs the engine).
    pub(super) fn launch_speed_rad_s(
        t: &TickState,
        lim: &Limits,
        tau_dem: f64,
        w_sync: f64,
    ) -> f64 {
        let p = &t.m.p;
        let idle = p.engine.idle_speed_rad_s;
        // Only while launching (below LAUNCH_SPEED_MPS), not when an upshift
        // closes slipping; the clutch locks once the gearbox reaches it.
        if !Self::conventional(t.m) || lim.t_ice_max <= 0.0 || t.v >= LAUNCH_SPEED_MPS {
            return idle;
        }
        let c = &p.controller;
        let load = (tau_dem / lim.t_ice_max).clamp(0.0, 1.0);
        let w = idle
            + (c.shift_low_speed_rad_s - idle).max(0.0) * load
            + (c.shift_high_speed_rad_s - c.shift_low_speed_rad_s).max(0.0) * (load - 0.5).max(0.0);
        if w_sync >= w { idle } else { w }
    }

    /// The demand the shift schedule sees, N: the driver's `f_dem` for a
    /// hybrid; for a conventional car its recent peak, decaying at
    /// [`PEAK_DECAY_N_PER_S`], so that a short dip in a hard acceleration
    /// does not upshift into a gear the next burst must kick down from
    /// (each shift is a torque gap without EM1 to fill it).
    pub(super) fn schedule_demand_n(&mut self, m: &Model, f_dem: f64, dt: f64) -> f64 {
        if !Self::conventional(m) {
            return f_dem;
        }
        self.f_peak_n = f_dem.max(self.f_peak_n - PEAK_DECAY_N_PER_S * dt);
        self.f_peak_n
    }
}
