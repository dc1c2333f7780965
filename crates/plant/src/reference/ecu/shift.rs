//! Gear and clutch: the shift schedule and the clutch phase that follows a
//! gear change or the mode (open, synchronising, slipping, locked).

use super::{Ecu, Phase, TickState};
use crate::contract::PlantInputs;
use crate::reference::dynamics::Model;

/// ECU ticks ahead over which a conventional car's declutching anticipates
/// the fall of the gearbox speed while decelerating, 1.
const DECLUTCH_LEAD_TICKS: f64 = 2.0;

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
        if n == 0 {
            // A fixed reduction: no gear to choose.
            return 0;
        }
        if v < 1.0 {
            return 1;
        }
        let ww = v / r;
        let power = (f_dem * v).max(0.0);
        let w_min = c.shift_low_speed_rad_s
            + (c.shift_high_speed_rad_s - c.shift_low_speed_rad_s)
                * (power / c.shift_reference_power_w).min(1.0);
        let current = self.gear.max(1);
        let eta = m.dl.efficiency;
        let conventional = Self::conventional(m);
        let feasible = |g: u8| {
            let wg = m.ratio(g) * ww;
            // A gear other than the current one must leave room below the upshift speed.
            // A conventional car also leaves room for the speed it gains
            // over half the dwell (the shortest time before a downshift) at the demanded acceleration (no kick-down into
            // a gear it must leave again at once).
            let gain = if conventional {
                m.ratio(g) * (f_dem.max(0.0) / m.m_eq) * 0.5 * c.shift_min_dwell_s / r
            } else {
                0.0
            };
            let margin = if g == current {
                0.0
            } else {
                2.0 * c.shift_hysteresis_rad_s + gain
            };
            if wg > c.shift_max_speed_rad_s - margin {
                return false;
            }
            if f_dem <= 0.0 {
                return true;
            }
            // A conventional car upshifts only into a gear that carries a
            // quarter more than the demand: the shift's torque gap raises it.
            let upshift_margin = if conventional && g > current {
                1.25
            } else {
                1.0
            };
            let need = upshift_margin * f_dem * r / (m.ratio(g) * eta);
            let mut avail = 0.0;
            if en.ice {
                avail += p.engine.max_brake_torque_nm(wg, temp);
            }
            if en.em1 {
                avail += m.em1.max_torque_nm(wg);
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
        if best == 0 && conventional && !initial {
            // No gear carries the demand with its reserve: the one that gives
            // the most wheel force at full load, of those above idle with
            // room for the dwell's speed gain.
            best = Self::strongest_gear(m, ww, f_dem, temp).unwrap_or(0);
        }
        if best == 0 {
            // Too slow for every threshold: the lowest gear with room below the upshift speed.
            let room = c.shift_max_speed_rad_s - 2.0 * c.shift_hysteresis_rad_s;
            best = (1..=n).find(|&g| m.ratio(g) * ww <= room).unwrap_or(n);
        }
        if initial {
            return best;
        }
        // A conventional car at full load in its gear stays in it (an
        // upshift would lose power) until the engine nears its top speed.
        if conventional
            && best > current
            && !feasible(current)
            && m.ratio(current) * ww < c.shift_max_speed_rad_s - c.shift_hysteresis_rad_s
        {
            best = current;
        }
        if conventional
            && best > current
            && Self::holds_for_power(m, ww, f_dem, temp, (best, current))
        {
            best = current;
        }
        let full_load_ok = feasible(current);
        self.dwell(m, ww, f_dem, temp, (best, current), full_load_ok)
    }

    /// A conventional car's hold under a high demand (a TCU's kick-down
    /// hold): it keeps the `current` gear rather than upshift to `best`
    /// while `best` cannot carry the demand `f_dem` (N) with the torque
    /// reserve at wheel speed `ww` (rad/s), the current gear gives more
    /// full-load wheel force, and the engine stays a hysteresis below its top
    /// speed. The upshift's torque gap (no EM1 fills it) then comes later,
    /// where the demand has eased, and the higher gear does not lag behind it.
    fn holds_for_power(
        m: &Model,
        ww: f64,
        f_dem: f64,
        temp: f64,
        (best, current): (u8, u8),
    ) -> bool {
        let p = &m.p;
        let (e, c) = (&p.engine, &p.controller);
        let r = p.vehicle.wheel_radius_m;
        let full_load = |g: u8| e.max_brake_torque_nm(m.ratio(g) * ww, temp);
        let need = f_dem.max(0.0) * r / (m.ratio(best) * m.dl.efficiency);
        let force = |g: u8| m.ratio(g) * full_load(g);
        need > c.shift_torque_reserve * full_load(best)
            && force(current) > force(best)
            && m.ratio(current) * ww < e.max_speed_rad_s - c.shift_hysteresis_rad_s
    }

    /// The shift dwell and the no-decision-while-shifting rule applied to
    /// the schedule's choice `(best, current)` at wheel speed `ww` (rad/s)
    /// and demand `f_dem` (N); `feasible_now` says whether the current gear
    /// carries the demand with its reserve.
    fn dwell(
        &self,
        m: &Model,
        ww: f64,
        f_dem: f64,
        temp: f64,
        (best, current): (u8, u8),
        feasible_now: bool,
    ) -> u8 {
        let p = &m.p;
        let c = &p.controller;
        let (r, eta) = (p.vehicle.wheel_radius_m, m.dl.efficiency);
        // No new decision while a shift is under way (unless the engine over-revs).
        let shifting = matches!(self.phase, Phase::Syncing | Phase::Slipping)
            && self.shift_timer_s < c.shift_min_dwell_s;
        if shifting && m.ratio(current) * ww <= c.shift_max_speed_rad_s {
            return current;
        }
        // The dwell holds the current gear while it can: a conventional car
        // does not kick down again right after a shift (its torque gap would
        // raise the demand and start a hunt) while the gear carries the
        // demand at full load above idle; a hybrid while it carries it with
        // the torque reserve.
        let current_ok = if Self::conventional(m) {
            let wc = m.ratio(current) * ww;
            let need = f_dem.max(0.0) * r / (m.ratio(current) * eta);
            wc >= p.engine.idle_speed_rad_s && need <= p.engine.max_brake_torque_nm(wc, temp)
        } else {
            feasible_now && m.ratio(current) * ww >= p.engine.min_fuel_speed_rad_s
        };
        if best > current && self.shift_timer_s < c.shift_min_dwell_s && current_ok {
            return current;
        }
        if best < current && self.shift_timer_s < 0.5 * c.shift_min_dwell_s && current_ok {
            return current;
        }
        best
    }

    /// The gear with the most full-load wheel force at wheel speed `ww`
    /// (rad/s) among those whose engine speed is above idle and leaves room
    /// below the forced upshift for the dwell's speed gain at demand `f_dem`
    /// (N); `None` if no gear does.
    fn strongest_gear(m: &Model, ww: f64, f_dem: f64, temp: f64) -> Option<u8> {
        let c = &m.p.controller;
        let e = &m.p.engine;
        let r = m.p.vehicle.wheel_radius_m;
        (1..=m.gears())
            .filter(|&g| {
                let wg = m.ratio(g) * ww;
                let gain = m.ratio(g) * (f_dem.max(0.0) / m.m_eq) * 0.5 * c.shift_min_dwell_s / r;
                wg >= e.idle_speed_rad_s
                    && wg <= c.shift_max_speed_rad_s - 2.0 * c.shift_hysteresis_rad_s - gain
            })
            .max_by(|&a, &b| {
                let force = |g: u8| m.ratio(g) * e.max_brake_torque_nm(m.ratio(g) * ww, temp);
                force(a).total_cmp(&force(b))
            })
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
        // A conventional car declutches before the engine stalls (it cannot
        // be restarted in gear): halfway between its lowest fuelled speed and
        // idle, so that it lugs in gear at the idle speed itself (a shaft
        // speed the map generator realises in gear; declutching at idle
        // slipped the clutch there and ran the engine above the gearbox),
        // raised by what the gearbox speed falls in DECLUTCH_LEAD_TICKS at
        // the demanded deceleration (hard braking in a low gear); a hybrid
        // just above its lowest fuelled speed (EM1 holds it there).
        let conventional = Self::conventional(t.m);
        // (on the shaft's own speed too: the half shafts' shuffle swings it
        // around the gearbox speed in low gears).
        let (margin, w_low) = if conventional {
            let falling = t.m.ratio(self.gear) * (-self.a_ff).max(0.0) / p.vehicle.wheel_radius_m;
            let lead = falling * DECLUTCH_LEAD_TICKS * p.controller.tick_s;
            (0.5 * (idle - min_fuel) + lead, w.min(w_sync))
        } else {
            (2.0, w_sync)
        };
        let needs_idle = self.engine_on
            && en.ice
            && w_low < min_fuel + margin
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
            Phase::Locked if needs_idle && (w < min_fuel || conventional) => {
                self.set_phase(Phase::Slipping)
            }
            _ => {}
        }
        if self.phase == Phase::Syncing {
            if slip.abs() < t.m.dl.lock_slip_rad_s
                && self.phase_timer_s >= t.m.dl.shift_time_s - 1e-9
                && !needs_idle
            {
                self.set_phase(Phase::Locked);
            } else if self.phase_timer_s >= t.m.dl.sync_timeout_s
                || (self.phase_timer_s >= t.m.dl.shift_time_s - 1e-9
                    && (slip > 0.0 && w > idle || needs_idle && fuelled_now))
            {
                // Upshift (shaft faster than the gearbox): close slipping, the
                // clutch pulls the shaft down while it drives the car.
                self.set_phase(Phase::Slipping);
            }
        } else if self.phase == Phase::Slipping {
            let bump_start = !fuelled_now && !en.em1;
            let tol = t.m.dl.lock_slip_rad_s;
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
