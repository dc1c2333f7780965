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
//! * **Shifts**: speed- and load-dependent schedule with hysteresis and a
//!   minimum dwell; a shift opens the clutch (torque interruption), EM1 (or the
//!   engine) synchronises the shaft, and the clutch closes when the slip is
//!   small (slipping first if the synchronisation times out).
//! * **Contract**: disabled sources get no torque, a held gear is kept,
//!   `SplitCommand` fields override the rules (EM1 takes the remaining shaft
//!   torque, the brakes the remaining negative force).

use super::dynamics::{Clutch, Command, Model, N, PHI, SOC, TEMP, URC, V, W};
use crate::contract::PlantInputs;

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
            None => self.schedule(m, v, f_road, x[TEMP], inp, true),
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
        }
    }

    fn push_v_dem(&mut self, v_dem: f64) {
        let n = self.v_dem_hist.len();
        if self.v_dem_count < n {
            // Not full yet: the oldest sample stays at index 0.
            self.v_dem_hist[self.v_dem_count] = v_dem;
        } else {
            self.v_dem_hist[self.v_dem_count % n] = v_dem;
        }
        self.v_dem_count += 1;
    }

    /// The driver: wheel force demand, N.
    fn driver(&mut self, m: &Model, v: f64, inp: &PlantInputs, dt: f64) -> f64 {
        let d = &m.p.driver;
        // Feedforward acceleration over the last ticks, so that a reference
        // refreshed slower than the ECU (a staircase) gives a smooth estimate.
        let n = self.v_dem_hist.len();
        let oldest = if self.v_dem_count < n {
            self.v_dem_hist[0]
        } else {
            self.v_dem_hist[self.v_dem_count % n]
        };
        let span = self.v_dem_count.min(n);
        let raw = if span == 0 {
            0.0
        } else {
            (inp.v_dem_mps - oldest) / (span as f64 * dt)
        };
        self.push_v_dem(inp.v_dem_mps);
        let alpha = dt / (dt + d.feedforward_filter_s);
        self.a_ff += alpha * (raw - self.a_ff);
        if inp.v_dem_mps < 0.01 && v < 0.3 {
            self.integ_n = 0.0;
            self.a_ff = 0.0;
            return -d.hold_force_n;
        }
        let e = inp.v_dem_mps - v;
        let winding_up = (self.sat_pos && e > 0.0) || (self.sat_neg && e < 0.0);
        if !winding_up {
            self.integ_n = (self.integ_n + d.ki_per_s2 * m.m_eq * e * dt)
                .clamp(-d.integrator_limit_n, d.integrator_limit_n);
        }
        let f_ff = m.m_eq * self.a_ff + m.p.vehicle.road_load_n(inp.v_dem_mps, inp.slope_rad);
        f_ff + d.kp_per_s * m.m_eq * e + self.integ_n
    }

    /// The shift schedule: the gear to be in, with hysteresis and dwell.
    fn schedule(
        &self,
        m: &Model,
        v: f64,
        f_dem: f64,
        temp: f64,
        inp: &PlantInputs,
        initial: bool,
    ) -> u8 {
        let p = &m.p;
        let c = &p.controller;
        let en = inp.enables;
        let r = p.vehicle.wheel_radius_m;
        let n = m.gears();
        if v < 1.0 {
            return 1;
        }
        let ww = v / r;
        let power = (f_dem * v).max(0.0);
        let w_min = c.shift_low_speed_rad_s
            + (c.shift_high_speed_rad_s - c.shift_low_speed_rad_s)
                * (power / c.shift_reference_power_w).min(1.0);
        let current = self.gear.max(1);
        let eta = p.driveline.efficiency;
        let feasible = |g: u8| {
            let wg = m.ratio(g) * ww;
            // A gear other than the current one must leave room below the upshift speed.
            let margin = if g == current {
                0.0
            } else {
                2.0 * c.shift_hysteresis_rad_s
            };
            if wg > c.shift_max_speed_rad_s - margin {
                return false;
            }
            if f_dem <= 0.0 {
                return true;
            }
            let need = f_dem * r / (m.ratio(g) * eta);
            let mut avail = 0.0;
            if en.ice {
                avail += p.engine.max_brake_torque_nm(wg, temp);
            }
            if en.em1 {
                avail += p.em1.max_torque_nm(wg);
            }
            need <= c.shift_torque_reserve * avail || avail == 0.0
        };
        let mut best = 0u8;
        for g in 1..=n {
            let wg = m.ratio(g) * ww;
            let threshold = if initial || g <= current {
                w_min
                    - if g == current {
                        c.shift_hysteresis_rad_s
                    } else {
                        0.0
                    }
            } else {
                w_min + c.shift_hysteresis_rad_s
            };
            if wg >= threshold && feasible(g) {
                best = g;
            }
        }
        if best == 0 {
            // Too slow for every gear's threshold: the lowest gear that is not over-revving.
            // Too slow for every threshold: the lowest gear with room below the upshift speed.
            let room = c.shift_max_speed_rad_s - 2.0 * c.shift_hysteresis_rad_s;
            best = (1..=n).find(|&g| m.ratio(g) * ww <= room).unwrap_or(n);
        }
        if initial {
            return best;
        }
        // No new decision while a shift is under way (unless the engine over-revs).
        let shifting = matches!(self.phase, Phase::Syncing | Phase::Slipping)
            && self.shift_timer_s < c.shift_min_dwell_s;
        if shifting && m.ratio(current) * ww <= c.shift_max_speed_rad_s {
            return current;
        }
        let current_ok =
            feasible(current) && m.ratio(current) * ww >= p.engine.min_fuel_speed_rad_s;
        if best > current && self.shift_timer_s < c.shift_min_dwell_s && current_ok {
            return current;
        }
        if best < current && self.shift_timer_s < 0.5 * c.shift_min_dwell_s && current_ok {
            return current;
        }
        best
    }

    /// One ECU tick: updates the discrete states and returns the command.
    pub(crate) fn tick(&mut self, m: &Model, x: &[f64; N], inp: &PlantInputs, dt: f64) -> Command {
        let p = &m.p;
        let c = &p.controller;
        let en = inp.enables;
        let r = p.vehicle.wheel_radius_m;
        let eta = p.driveline.efficiency;
        let v = x[V];
        let w = x[W];
        let soc = x[SOC];
        let temp = x[TEMP];
        let ww = v.max(0.0) / r;
        let em2 = Self::em2_usable(m, inp);
        let split = inp.split;
        self.engine_timer_s += dt;
        self.mode_timer_s += dt;
        self.phase_timer_s += dt;
        self.shift_timer_s += dt;

        let f_dem = self.driver(m, v, inp, dt);
        let p_dem = f_dem * v.max(0.0);

        // Electrical budgets and machine limits.
        let (p_dis, p_chg) = p.battery.power_limits_w(soc, x[URC]);
        let aux = p.battery.aux_power_w;
        let p_el_dis = (p_dis - aux).max(0.0);
        let p_el_chg = p_chg + aux;
        let regen_fade = (v / c.regen_min_speed_mps.max(1e-3)).clamp(0.0, 1.0);
        let mut lim = Limits {
            t1_min: 0.0,
            t1_max: 0.0,
            f2_min: 0.0,
            f2_max: 0.0,
            friction: 0.0,
            t_ice_max: 0.0,
        };
        Self::em2_limits(m, &mut lim, ww, p_el_dis, p_el_chg, em2, regen_fade);

        // Gear.
        let gear_target = match inp.gear_hold {
            Some(g) => g,
            None => self.schedule(m, v, f_dem, temp, inp, false),
        };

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
        let front_possible = gear_target > 0 && (en.ice || en.em1);
        let series_ok = em2
            && en.ice
            && en.em1
            && !soc_ok
            && v <= c.series_max_speed_mps * widen
            && p_dem <= c.ev_max_power_w * widen
            && f_dem <= 0.9 * lim.f2_max.max(0.0);
        let ev_ok = em2 && soc_ok && low_demand && f_dem <= 0.9 * lim.f2_max.max(0.0);
        let braking = f_dem < 0.0;
        // Low demand must hold for a while before the engine stops or decouples.
        self.low_demand_timer_s = if low_demand || braking {
            self.low_demand_timer_s + dt
        } else {
            0.0
        };
        let low_sustained = self.low_demand_timer_s >= 2.0;
        // Demand beyond electric driving: start now, whatever the dwell.
        let urgent = p_dem > c.ev_max_power_w * (1.0 + hyst) || self.sat_pos && f_dem > 0.0;
        self.braking_timer_s = if braking {
            self.braking_timer_s + dt
        } else {
            0.0
        };
        // A short lift-off does not decouple a running engine.
        let sustained_braking = self.braking_timer_s >= 1.5;
        let mut electric = if !front_possible {
            true
        } else if !em2 {
            false
        } else if split.engine_on.is_some() || split.ice_torque_nm.is_some() {
            // A replayed split decides itself: coupled unless the gear is neutral.
            false
        } else if braking {
            self.electric
                || !self.engine_on
                || sustained_braking && self.engine_timer_s >= c.engine_min_on_s
        } else {
            (ev_ok || series_ok) && (self.electric || low_sustained || !self.engine_on)
        };
        if electric != self.electric
            && front_possible
            && self.mode_timer_s < 1.0
            && split.engine_on.is_none()
        {
            electric = self.electric;
        }
        if electric != self.electric {
            self.electric = electric;
            self.mode_timer_s = 0.0;
        }

        // Engine on/off.
        let min_fuel_speed = p.engine.min_fuel_speed_rad_s;
        let sole_ice = en.ice && !en.em1 && !em2;
        let mut on = if em2 {
            if self.electric {
                series_ok || (!soc_ok && v <= c.series_max_speed_mps && en.em1 && !braking)
            } else {
                true
            }
        } else {
            // Mild (or combined with EM2 disabled): stop when braking or at low demand.
            let em1_can = en.em1 && p_el_dis > 1000.0;
            // Braking needs no stop: the engine is unfuelled (fuel cut) anyway.
            let want = braking || !(soc_ok && low_sustained && em1_can);
            let stopped = w < min_fuel_speed && v < 0.5;
            (want || !em1_can) && !stopped
        };
        let mut forced = urgent && on && !self.engine_on;
        if sole_ice {
            on = true;
            forced = true;
        }
        if let Some(b) = split.engine_on {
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

        // Clutch phase and gear.
        let want_locked = front_possible && !self.electric;
        let idle = p.engine.idle_speed_rad_s;
        let min_fuel = p.engine.min_fuel_speed_rad_s;
        if gear_target != self.gear {
            if matches!(self.phase, Phase::Locked | Phase::Slipping) {
                self.set_phase(Phase::Syncing);
            }
            self.gear = gear_target;
            self.shift_timer_s = 0.0;
        }
        let w_sync = m.ratio(self.gear) * ww;
        let fuelled_now = self.engine_on && en.ice && w >= min_fuel;
        // An engine that has to run cannot be locked below its lowest speed: when it
        // is the only source, when EM1 cannot launch, or when a split command asks
        // for its torque (a commanded running engine slips the clutch at idle
        // instead of being dragged up from standstill by EM1).
        let forced_running = split.ice_torque_nm.is_some();
        let needs_idle = self.engine_on
            && en.ice
            && w_sync < min_fuel + 2.0
            && (sole_ice || !en.em1 || p_el_dis < 1000.0 || forced_running);
        if !want_locked {
            if self.phase != Phase::Open {
                self.set_phase(Phase::Open);
            }
        } else {
            let slip = w - w_sync;
            match self.phase {
                Phase::Open => self.set_phase(Phase::Syncing),
                Phase::Locked if self.engine_on && en.ice && w < min_fuel && needs_idle => {
                    self.set_phase(Phase::Slipping)
                }
                _ => {}
            }
            if self.phase == Phase::Syncing {
                if slip.abs() < p.driveline.lock_slip_rad_s
                    && self.phase_timer_s >= p.driveline.shift_time_s - 1e-9
                    && !needs_idle
                {
                    self.set_phase(Phase::Locked);
                } else if self.phase_timer_s >= p.driveline.sync_timeout_s
                    || (self.phase_timer_s >= p.driveline.shift_time_s - 1e-9
                        && (slip > 0.0 && w > idle || needs_idle && fuelled_now))
                {
                    // Upshift (shaft faster than the gearbox): close slipping, the
                    // clutch pulls the shaft down while it drives the car.
                    self.set_phase(Phase::Slipping);
                }
            } else if self.phase == Phase::Slipping {
                let bump_start = !fuelled_now && !en.em1;
                let tol = p.driveline.lock_slip_rad_s;
                // The slip may pass zero within a tick: lock on a small overshoot too.
                let lockable = if bump_start {
                    slip.abs() < tol
                } else {
                    slip < tol && slip > -4.0 * tol
                };
                if lockable && !needs_idle {
                    self.set_phase(Phase::Locked);
                } else if slip < 0.0 && !bump_start {
                    // The shaft fell below the gearbox: open and synchronise again.
                    self.set_phase(Phase::Syncing);
                }
            }
        }

        // Limits of the shaft.
        lim.friction = p.engine.friction_nm(w, temp);
        lim.t_ice_max = p.engine.max_brake_torque_nm(w, temp);
        let fuel = self.engine_on && en.ice && w >= min_fuel && w < p.engine.max_speed_rad_s;
        let em1_regen_fade = if self.phase == Phase::Locked {
            regen_fade
        } else {
            1.0
        };

        // Allocation.
        let mut f2 = 0.0;
        let mut brake = 0.0;
        let (ice, em1, clutch_nm, f_front) = match self.phase {
            Phase::Locked => {
                let ig = m.ratio(self.gear);
                if em2 {
                    if braking {
                        f2 = f_dem.max(lim.f2_min);
                    }
                    if let Some(f) = split.em2_force_n {
                        f2 = f.clamp(lim.f2_min, lim.f2_max);
                    }
                }
                let p_left_dis = (p_el_dis - (f2 * v).max(0.0) / 0.9).max(0.0);
                let p_left_chg = (p_el_chg + (f2 * v).min(0.0) * 0.9).max(0.0);
                self.em1_limits(
                    m,
                    &mut lim,
                    w,
                    p_left_dis,
                    p_left_chg,
                    en.em1,
                    em1_regen_fade,
                );
                let f_front_dem = f_dem - f2;
                let tau_dem = if f_front_dem >= 0.0 {
                    f_front_dem * r / (ig * eta)
                } else {
                    f_front_dem * r * eta / ig
                };
                let (ice, em1) =
                    self.split_parallel(m, &lim, tau_dem, soc, fuel, split.ice_torque_nm);
                let shaft = ice + em1;
                let f_front = if shaft >= 0.0 {
                    shaft * ig * eta / r
                } else {
                    shaft * ig / (eta * r)
                };
                self.speed_integ_nm = 0.0;
                (ice, em1, 0.0, f_front)
            }
            Phase::Open | Phase::Syncing => {
                // The shaft first (cranking, synchronising, generating), EM2 with what is left.
                self.em1_limits(m, &mut lim, w, p_el_dis, p_el_chg, en.em1, 1.0);
                if em2 {
                    f2 = split
                        .em2_force_n
                        .unwrap_or(f_dem)
                        .clamp(lim.f2_min, lim.f2_max);
                }
                let target = if self.phase == Phase::Syncing {
                    Some(if self.engine_on {
                        w_sync.max(idle)
                    } else {
                        w_sync
                    })
                } else if self.engine_on {
                    Some(split.shaft_speed_rad_s.unwrap_or(if en.em1 {
                        c.series_speed_rad_s
                    } else {
                        idle
                    }))
                } else {
                    None
                };
                let (ice, em1) = match target {
                    Some(target) => {
                        // Series power: what EM2 and the aux draw plus charging below target soc.
                        let p_em2 = if f2 >= 0.0 {
                            f2 * v / 0.9
                        } else {
                            f2 * v * 0.9
                        };
                        let charge = (c.series_charge_power_w * (c.soc_target - soc) / 0.05)
                            .clamp(0.0, c.series_charge_power_w);
                        let p_gen = (p_em2 + aux + charge).max(0.0) / 0.88;
                        // Series: at least the efficient load while the battery takes charge.
                        let below = ((c.lps_floor_max_soc - soc) / 0.04).clamp(0.0, 1.0);
                        let floor = below * c.lps_min_load_fraction * lim.t_ice_max;
                        let series = (p_gen / w.max(idle)).max(floor);
                        let ice_target =
                            split
                                .ice_torque_nm
                                .unwrap_or(if self.phase == Phase::Open && en.em1 {
                                    series
                                } else {
                                    0.0
                                });
                        self.speed_control(m, &lim, target, w, 0.0, ice_target, fuel, en.em1, dt)
                    }
                    None => {
                        self.speed_integ_nm = 0.0;
                        (-lim.friction, 0.0)
                    }
                };
                if em2 {
                    let p1 = if en.em1 {
                        Self::em1_power_w(m, em1, w)
                    } else {
                        0.0
                    };
                    Self::em2_limits(
                        m,
                        &mut lim,
                        ww,
                        p_el_dis - p1,
                        p_el_chg + p1,
                        em2,
                        regen_fade,
                    );
                    f2 = f2.clamp(lim.f2_min, lim.f2_max);
                }
                (ice, em1, 0.0, 0.0)
            }
            Phase::Slipping => {
                let ig = m.ratio(self.gear);
                if em2 {
                    f2 = split
                        .em2_force_n
                        .unwrap_or(0.0)
                        .clamp(lim.f2_min, lim.f2_max);
                }
                self.em1_limits(m, &mut lim, w, p_el_dis, p_el_chg, en.em1, 1.0);
                let slip = w - w_sync;
                let tau_dem = (f_dem - f2).max(0.0) * r / (ig * eta);
                let cap = p.driveline.clutch_capacity_nm;
                let clutch_nm = if slip >= 0.0 {
                    tau_dem.clamp(10.0, cap)
                } else {
                    -(m.j_shaft * (-slip) / (4.0 * dt)).clamp(5.0, 0.3 * cap)
                };
                // Aim a little above the gearbox speed so that the slip closes from above.
                let target = (w_sync + 0.5 * p.driveline.lock_slip_rad_s).max(if self.engine_on {
                    idle
                } else {
                    0.0
                });
                let (ice, em1) = if slip >= 0.0 || fuel {
                    // The engine feeds the clutch torque forward (or gives the commanded
                    // torque of a split command), EM1 corrects the speed.
                    let ice_target = split.ice_torque_nm.unwrap_or(clutch_nm);
                    self.speed_control(m, &lim, target, w, clutch_nm, ice_target, fuel, en.em1, dt)
                } else {
                    (-lim.friction, 0.0)
                };
                let tau_out = ig * clutch_nm;
                (
                    ice,
                    em1,
                    clutch_nm,
                    tau_out * (1.0 - (1.0 - eta) * tau_out.signum()) / r,
                )
            }
        };
        // Remaining force: EM2 boost (combined), brakes for the negative rest.
        let mut rest = f_dem - f2 - f_front;
        if rest > 0.0 && em2 && split.em2_force_n.is_none() && self.phase != Phase::Slipping {
            let extra = rest.min(lim.f2_max - f2).max(0.0);
            f2 += extra;
            rest -= extra;
        }
        if rest < 0.0 && en.brake {
            brake = -rest;
            rest = 0.0;
        }
        self.sat_pos = rest > 0.02 * f_dem.abs().max(100.0) || self.phase == Phase::Syncing;
        self.sat_neg = rest < -0.02 * f_dem.abs().max(100.0);
        let em2_nm = p.em2.as_ref().map_or(0.0, |m2| f2 * r / m2.reduction_ratio);
        let mut cmd = self.command(
            ice,
            if en.em1 { em1 } else { 0.0 },
            if em2 { em2_nm } else { 0.0 },
            brake,
            clutch_nm,
        );
        cmd.fuel = fuel;
        cmd
    }

    fn set_phase(&mut self, phase: Phase) {
        self.phase = phase;
        self.phase_timer_s = 0.0;
        self.speed_integ_nm = 0.0;
    }

    /// EM2 wheel-force limits from its curve and the electrical budget.
    fn em2_limits(
        m: &Model,
        lim: &mut Limits,
        ww: f64,
        p_dis: f64,
        p_chg: f64,
        enabled: bool,
        regen_fade: f64,
    ) {
        lim.f2_min = 0.0;
        lim.f2_max = 0.0;
        if let (Some(m2), true) = (&m.p.em2, enabled) {
            let w2 = ww * m2.reduction_ratio;
            let t_max = m2
                .max_torque_nm(w2)
                .min(m2.torque_for_power_nm(p_dis.max(0.0), w2))
                .max(0.0);
            let t_min = -m2
                .max_regen_nm(w2)
                .min(-m2.torque_for_power_nm(-p_chg.max(0.0), w2))
                .max(0.0)
                * regen_fade;
            lim.f2_max = t_max * m2.reduction_ratio / m.p.vehicle.wheel_radius_m;
            lim.f2_min = t_min * m2.reduction_ratio / m.p.vehicle.wheel_radius_m;
        }
    }

    /// Electrical power of EM1 at torque `tau` and speed `w` (the ECU's estimate), W.
    fn em1_power_w(m: &Model, tau: f64, w: f64) -> f64 {
        tau * w + m.p.em1.loss_w(tau, w)
    }

    /// EM1 torque limits from its curve and the electrical budget.
    #[allow(clippy::too_many_arguments)]
    fn em1_limits(
        &self,
        m: &Model,
        lim: &mut Limits,
        w: f64,
        p_dis: f64,
        p_chg: f64,
        enabled: bool,
        regen_fade: f64,
    ) {
        if !enabled {
            lim.t1_min = 0.0;
            lim.t1_max = 0.0;
            return;
        }
        let e = &m.p.em1;
        lim.t1_max = e
            .max_torque_nm(w)
            .min(e.torque_for_power_nm(p_dis, w))
            .max(0.0);
        lim.t1_min =
            -(e.max_regen_nm(w).min(-e.torque_for_power_nm(-p_chg, w))).max(0.0) * regen_fade;
    }

    /// Parallel split of a shaft torque demand between engine and EM1 with
    /// load-point shifting. Returns (engine brake torque, EM1 torque).
    fn split_parallel(
        &self,
        m: &Model,
        lim: &Limits,
        tau_dem: f64,
        soc: f64,
        fuel: bool,
        ice_cmd: Option<f64>,
    ) -> (f64, f64) {
        let c = &m.p.controller;
        if !fuel {
            let ice = -lim.friction;
            return (ice, (tau_dem - ice).clamp(lim.t1_min, lim.t1_max));
        }
        let target = match ice_cmd {
            Some(t) => t,
            None if tau_dem <= 0.0 => -lim.friction,
            None => {
                let charge = (c.lps_torque_per_soc_nm * (c.soc_target - soc))
                    .clamp(-c.lps_max_torque_nm, c.lps_max_torque_nm);
                // Raise the load point towards efficient torque below `lps_floor_max_soc`.
                let below = ((c.lps_floor_max_soc - soc) / 0.04).clamp(0.0, 1.0);
                let floor = below * c.lps_min_load_fraction * lim.t_ice_max;
                (tau_dem + charge).max(floor).clamp(0.0, lim.t_ice_max)
            }
        };
        let ice = target.clamp(-lim.friction, lim.t_ice_max);
        let em1 = (tau_dem - ice).clamp(lim.t1_min, lim.t1_max);
        let ice = if ice_cmd.is_none() {
            (tau_dem - em1).clamp(-lim.friction, lim.t_ice_max)
        } else {
            ice
        };
        (ice, em1)
    }

    /// Shaft speed control (synchronisation, idle, series): PI on the shaft
    /// speed with feedforward of the clutch torque. Returns (engine, EM1).
    #[allow(clippy::too_many_arguments)]
    fn speed_control(
        &mut self,
        m: &Model,
        lim: &Limits,
        target: f64,
        w: f64,
        tau_clutch: f64,
        ice_target: f64,
        fuel: bool,
        em1: bool,
        dt: f64,
    ) -> (f64, f64) {
        let k = m.p.controller.speed_control_bandwidth_per_s;
        let err = target - w;
        let ki = 0.25 * k * k * m.j_shaft;
        self.speed_integ_nm = (self.speed_integ_nm + ki * err * dt).clamp(-60.0, 60.0);
        let tau_net = m.j_shaft * k * err + self.speed_integ_nm + tau_clutch;
        match (fuel, em1) {
            (true, true) => {
                let ice = ice_target.clamp(-lim.friction, lim.t_ice_max);
                let t1 = (tau_net - ice).clamp(lim.t1_min, lim.t1_max);
                ((tau_net - t1).clamp(-lim.friction, lim.t_ice_max), t1)
            }
            (true, false) => (tau_net.clamp(-lim.friction, lim.t_ice_max), 0.0),
            (false, true) => (
                -lim.friction,
                (tau_net + lim.friction).clamp(lim.t1_min, lim.t1_max),
            ),
            (false, false) => (-lim.friction, 0.0),
        }
    }
}
