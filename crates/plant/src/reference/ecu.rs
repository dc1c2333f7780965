//! The hidden controller `f_ctrl` of the reference plants: a discrete-time ECU
//! running every `controller.tick_s`. It holds the discrete states `x_dr`
//! (driver integrator, engine on/off with dwell timers, electric/parallel mode,
//! gear and clutch phase, shaft-speed integrator) and computes a [`Command`]
//! that the dynamics hold until the next tick.
//!
//! Rules (all enables set, no split command):
//! * **Driver**: PI on the speed error with feedforward of the road load and
//!   of the (filtered) change of `v_dem`; anti-windup while saturated; brake
//!   hold at standstill.
//! * **Combined**: electric driving on EM2 (clutch open, engine off) at low
//!   speed and power; **series mode** (clutch open, engine + EM1 generating at
//!   a fixed speed, EM2 driving) at low speed when soc is low; otherwise
//!   **parallel** (clutch locked) with load-point shifting through EM1, EM2
//!   boosting when the front saturates; regenerative braking on EM2 first.
//! * **Mild**: always coupled; the engine stops (no fuel, dragged by EM1) when
//!   braking, at standstill and at low power/speed (EM1 drives), and runs with
//!   load-point shifting otherwise; regeneration through EM1.
//! * **Start/stop** with minimum on and off times and hysteresis on every
//!   threshold; EM1 cranks the engine.
//! * **Conventional** (`conventional`): the engine alone; it idles, launches
//!   by clutch slip, lugs in gear down to halfway below idle, carries the
//!   alternator's torque; with a starter it stops at standstill and
//!   restarts on demand; a shift schedule guarded against hunting (no EM1
//!   fills the torque gap) that holds its gear under a demand the next one
//!   cannot carry.
//! * **Series** (`series`): no gearbox; a thermostat on soc, the engine on
//!   its operating line with EM1 holding the speed, EM2 driving and
//!   regenerating.
//! * **Shifts**: speed- and load-dependent schedule with hysteresis and a
//!   minimum dwell; a shift opens the clutch (torque interruption), EM1 (or the
//!   engine) synchronises the shaft, and the clutch closes when the slip is
//!   small (slipping first if the synchronisation times out).
//! * **Contract**: disabled sources get no torque, a held gear is kept,
//!   `SplitCommand` fields override the rules (EM1 takes the remaining shaft
//!   torque, the brakes the remaining negative force).
//!
//! [`Ecu::tick`] runs these in order; the driver is in `driver`, the shift
//! schedule and clutch phase in `shift`, mode and start/stop in `mode`, the
//! torque allocation (load-point shifting, series generation, regenerative
//! braking, EM2 boost, brakes) in `allocation`.

mod allocation;
mod conventional;
mod driver;
mod mode;
mod series;
mod shift;

use super::dynamics::{Clutch, Command, Model, N, PHI, SOC, TEMP, URC, V, W};
use crate::contract::PlantInputs;
use shift::When;

/// Clutch phase as the ECU sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Open, nothing to engage.
    Open,
    /// Open, synchronising the shaft for engagement (also during a shift).
    Syncing,
    /// Closing with slip.
    Slipping,
    /// Locked.
    Locked,
}

/// Discrete controller states `x_dr`.
#[derive(Clone, Debug)]
pub(crate) struct Ecu {
    integ_n: f64,
    /// The last demanded speeds (ring buffer), m/s.
    v_dem_hist: [f64; 4],
    v_dem_count: usize,
    a_ff: f64,
    sat_pos: bool,
    sat_neg: bool,
    pub(crate) engine_on: bool,
    engine_timer_s: f64,
    pub(crate) electric: bool,
    mode_timer_s: f64,
    pub(crate) gear: u8,
    pub(crate) phase: Phase,
    phase_timer_s: f64,
    shift_timer_s: f64,
    speed_integ_nm: f64,
    braking_timer_s: f64,
    low_demand_timer_s: f64,
    charge_request: bool,
    /// Time the car has stood with nothing demanded (stop/start), s.
    standstill_timer_s: f64,
    /// Charge the 12 V battery gave that the alternator has yet to repay, J.
    lv_deficit_j: f64,
    /// Recent peak of the driver's force demand (conventional shift schedule), N.
    f_peak_n: f64,
}

/// Torque limits of the shaft machines and the front force conversion.
struct Limits {
    t1_min: f64,
    t1_max: f64,
    f2_min: f64,
    f2_max: f64,
    friction: f64,
    t_ice_max: f64,
}

/// What one tick works from: the states, the driver's demand and the
/// electrical budgets, all fixed before the tick decides anything.
struct TickState<'a> {
    /// The plant model and its parameters.
    m: &'a Model,
    /// The inputs held over this tick.
    inp: &'a PlantInputs,
    /// ECU period, s.
    dt: f64,
    /// Vehicle speed, m/s.
    v: f64,
    /// Shaft (engine/EM1) speed, rad/s.
    w: f64,
    /// State of charge, 1.
    soc: f64,
    /// Coolant temperature, °C.
    temp: f64,
    /// Wheel speed (not below zero), rad/s.
    ww: f64,
    /// EM2 exists and is enabled.
    em2: bool,
    /// Driver's wheel force demand, N.
    f_dem: f64,
    /// Driver's wheel power demand (not below zero speed), W.
    p_dem: f64,
    /// Electrical power the machines may draw (battery limit less aux), W.
    p_el_dis: f64,
    /// Electrical power the machines may feed (battery limit plus aux), W.
    p_el_chg: f64,
    /// Auxiliary electrical load, W.
    aux: f64,
    /// Share of the regenerative torque left at this speed (fades out near standstill), 1.
    regen_fade: f64,
}

impl<'a> TickState<'a> {
    fn new(m: &'a Model, x: &[f64; N], inp: &'a PlantInputs, dt: f64, f_dem: f64) -> Self {
        let p = &m.p;
        let v = x[V];
        let soc = x[SOC];
        let (p_dis, p_chg) = p
            .battery
            .as_ref()
            .map_or((0.0, 0.0), |b| b.power_limits_w(soc, x[URC]));
        // A conventional car's aux load is on the alternator, not on the machines' budget.
        let aux = p.battery.as_ref().map_or(0.0, |b| b.aux_power_w);
        TickState {
            m,
            inp,
            dt,
            v,
            w: x[W],
            soc,
            temp: x[TEMP],
            ww: v.max(0.0) / p.vehicle.wheel_radius_m,
            em2: Ecu::em2_usable(m, inp),
            f_dem,
            p_dem: f_dem * v.max(0.0),
            p_el_dis: (p_dis - aux).max(0.0),
            p_el_chg: p_chg + aux,
            aux,
            regen_fade: (v / p.controller.regen_min_speed_mps.max(1e-3)).clamp(0.0, 1.0),
        }
    }

    /// The driver asks for a negative wheel force.
    fn braking(&self) -> bool {
        self.f_dem < 0.0
    }

    /// The engine is the only enabled source (it must run on its own).
    fn sole_ice(&self) -> bool {
        let en = self.inp.enables;
        en.ice && !en.em1 && !self.em2
    }
}

impl Ecu {
    pub(crate) fn new() -> Ecu {
        Ecu {
            integ_n: 0.0,
            v_dem_hist: [0.0; 4],
            v_dem_count: 0,
            a_ff: 0.0,
            sat_pos: false,
            sat_neg: false,
            engine_on: false,
            engine_timer_s: 1e3,
            electric: false,
            mode_timer_s: 1e3,
            gear: 1,
            phase: Phase::Open,
            phase_timer_s: 0.0,
            shift_timer_s: 1e3,
            speed_integ_nm: 0.0,
            braking_timer_s: 0.0,
            low_demand_timer_s: 0.0,
            charge_request: false,
            standstill_timer_s: 0.0,
            lv_deficit_j: 0.0,
            f_peak_n: 0.0,
        }
    }

    /// Whether EM2 exists and is enabled.
    fn em2_usable(m: &Model, inp: &PlantInputs) -> bool {
        m.p.em2.is_some() && inp.enables.em2
    }

    /// Sets up a consistent initial state for `x[V]` and the inputs (called at
    /// reset and when inputs are set before the first advance). Writes the
    /// shaft speed and twist into `x`.
    pub(crate) fn initialise(&mut self, m: &Model, x: &mut [f64; N], inp: &PlantInputs) -> Command {
        let p = &m.p;
        let en = inp.enables;
        let v = x[V];
        let r = p.vehicle.wheel_radius_m;
        *self = Ecu::new();
        self.push_v_dem(inp.v_dem_mps);
        let f_road = p.vehicle.road_load_n(v, inp.slope_rad);
        self.gear = match inp.gear_hold {
            Some(g) => g,
            None => self.schedule(m, v, f_road, x[TEMP], inp, When::Reset),
        };
        let em2 = Self::em2_usable(m, inp);
        let c = &p.controller;
        self.charge_request = x[SOC] < c.soc_low;
        self.electric = em2 && v <= c.ev_max_speed_mps && !self.charge_request;
        let front = self.gear > 0 && (en.ice || en.em1) && !self.electric;
        let w_sync = m.ratio(self.gear) * v / r;
        let sole_ice = en.ice && !en.em1 && !em2;
        x[PHI] = 0.0;
        if front && (w_sync >= p.engine.min_fuel_speed_rad_s || !sole_ice) {
            self.phase = Phase::Locked;
            x[W] = w_sync;
            self.engine_on = en.ice
                && w_sync >= p.engine.idle_speed_rad_s
                && (v > p.controller.ev_max_speed_mps || !em2 && v > 0.5 || sole_ice);
        } else if sole_ice {
            // No starter other than EM1: an engine that must run on its own starts at reset.
            self.phase = if front { Phase::Slipping } else { Phase::Open };
            x[W] = p.engine.idle_speed_rad_s;
            self.engine_on = true;
        } else {
            self.phase = Phase::Open;
            x[W] = 0.0;
            self.engine_on = false;
        }
        self.command(0.0, 0.0, 0.0, 0.0, 0.0)
    }

    fn command(&self, ice: f64, em1: f64, em2: f64, brake: f64, clutch_nm: f64) -> Command {
        let clutch = match self.phase {
            Phase::Locked => Clutch::Locked,
            Phase::Slipping => Clutch::Slipping,
            _ => Clutch::Open,
        };
        Command {
            fuel: false,
            ice_nm: ice,
            em1_nm: em1,
            em2_nm: em2,
            brake_n: brake,
            clutch,
            clutch_nm,
            gear: self.gear,
            starter_nm: 0.0,
            alternator_w: 0.0,
        }
    }

    /// One ECU tick: updates the discrete states and returns the command.
    ///
    /// The order matters: the driver and the shift schedule see the previous
    /// tick's saturation and clutch phase, the mode and start/stop decisions
    /// come before the clutch follows them, and the torques are allocated for
    /// the phase the clutch is in after that.
    pub(crate) fn tick(&mut self, m: &Model, x: &[f64; N], inp: &PlantInputs, dt: f64) -> Command {
        self.engine_timer_s += dt;
        self.mode_timer_s += dt;
        self.phase_timer_s += dt;
        self.shift_timer_s += dt;
        let f_dem = self.driver(m, x[V], inp, dt);
        let t = TickState::new(m, x, inp, dt, f_dem);
        let mut lim = Limits {
            t1_min: 0.0,
            t1_max: 0.0,
            f2_min: 0.0,
            f2_max: 0.0,
            friction: 0.0,
            t_ice_max: 0.0,
        };
        Self::em2_limits(&t, &mut lim, t.p_el_dis, t.p_el_chg);

        let f_sched = self.schedule_demand_n(m, f_dem, dt);
        let gear_target = match inp.gear_hold {
            Some(g) => g,
            None => self.schedule(m, t.v, f_sched, t.temp, inp, When::Driving),
        };
        let front_possible = gear_target > 0 && (inp.enables.ice || inp.enables.em1);
        let demand = self.assess_demand(&t, lim.f2_max, front_possible);
        self.choose_mode(&t, &demand);
        self.start_stop(&t, &demand);
        self.change_gear(gear_target);
        let w_sync = m.ratio(self.gear) * t.ww;
        let clutch_wanted = front_possible && !self.electric && self.clutch_allowed(&t);
        self.update_clutch(&t, clutch_wanted, w_sync);

        // Limits of the shaft.
        let p = &m.p;
        lim.friction = p.engine.friction_nm(t.w, t.temp);
        lim.t_ice_max = p.engine.max_brake_torque_nm(t.w, t.temp);
        let fuel = self.engine_on
            && inp.enables.ice
            && t.w >= Self::fuel_speed_rad_s(m)
            && t.w < p.engine.max_speed_rad_s;
        let alloc = match self.phase {
            Phase::Locked => self.allocate_locked(&t, &mut lim, fuel),
            Phase::Open | Phase::Syncing => self.allocate_open(&t, &mut lim, fuel, w_sync),
            Phase::Slipping => self.allocate_slipping(&t, &mut lim, fuel, w_sync),
        };
        let mut cmd = self.top_up_and_brake(&t, &lim, alloc);
        cmd.fuel = fuel;
        self.low_voltage(&t, &mut cmd);
        cmd
    }

    fn set_phase(&mut self, phase: Phase) {
        self.phase = phase;
        self.phase_timer_s = 0.0;
        self.speed_integ_nm = 0.0;
    }
}
