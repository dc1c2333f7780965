//! Gear and clutch: the shift schedule and the clutch phase that follows a
//! gear change or the mode (open, synchronising, slipping, locked).

use super::{Ecu, Phase, TickState};
use crate::contract::PlantInputs;
use crate::reference::dynamics::Model;

/// When the shift schedule is asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum When {
    /// At a reset: the gear for the speed, without hysteresis or dwell.
    Reset,
    /// While driving: from the current gear, with hysteresis and dwell.
    Driving,
}

impl Ecu {
    /// The shift schedule: the gear to be in, with hysteresis and dwell
    /// while driving.
    pub(super) fn schedule(
        &self,
        m: &Model,
        v: f64,
        f_dem: f64,
        temp: f64,
        inp: &PlantInputs,
        when: When,
    ) -> u8 {
        let initial = when == When::Reset;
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

    /// Takes the scheduled gear; a shift under torque opens the clutch to
    /// synchronise the shaft.
    pub(super) fn change_gear(&mut self, gear_target: u8) {
        if gear_target != self.gear {
            if matches!(self.phase, Phase::Locked | Phase::Slipping) {
                self.set_phase(Phase::Syncing);
            }
            self.gear = gear_target;
            self.shift_timer_s = 0.0;
        }
    }

    /// Clutch phase: open when not wanted locked; otherwise synchronise, slip
    /// and lock as the slip to the gearbox speed `w_sync` (rad/s) allows.
    pub(super) fn update_clutch(&mut self, t: &TickState, want_locked: bool, w_sync: f64) {
        let p = &t.m.p;
        let en = t.inp.enables;
        let w = t.w;
        let idle = p.engine.idle_speed_rad_s;
        let min_fuel = p.engine.min_fuel_speed_rad_s;
        let fuelled_now = self.engine_on && en.ice && w >= min_fuel;
        // An engine that has to run cannot be locked below its lowest speed: when it
        // is the only source, when EM1 cannot launch, or when a split command asks
        // for its torque (a commanded running engine slips the clutch at idle
        // instead of being dragged up from standstill by EM1).
        let forced_running = t.inp.split.ice_torque_nm.is_some();
        let needs_idle = self.engine_on
            && en.ice
            && w_sync < min_fuel + 2.0
            && (t.sole_ice() || !en.em1 || t.p_el_dis < 1000.0 || forced_running);
        if !want_locked {
            if self.phase != Phase::Open {
                self.set_phase(Phase::Open);
            }
            return;
        }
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
}
