//! Torque allocation for the clutch phase: parallel split with load-point
//! shifting when locked, shaft speed control (cranking, synchronising, series
//! generation) when open, clutch torque when slipping; then EM2 boost and the
//! friction brakes for what is left.

use super::{Ecu, Limits, Phase, TickState};
use crate::reference::dynamics::{Command, Model};

/// Torques and forces of one allocation, before the EM2 top-up and the brakes.
pub(super) struct Allocation {
    /// Engine brake torque, N·m.
    ice: f64,
    /// EM1 torque, N·m.
    em1: f64,
    /// Clutch torque while slipping, N·m.
    clutch_nm: f64,
    /// Front driveline wheel force, N.
    f_front: f64,
    /// EM2 wheel force, N.
    f2: f64,
}

/// EM2's wheel force while the clutch is open or slipping: the commanded
/// force, else `default`, within the limits; 0 without EM2, N.
fn em2_force(t: &TickState, lim: &Limits, default: f64) -> f64 {
    if t.em2 {
        t.inp
            .split
            .em2_force_n
            .unwrap_or(default)
            .clamp(lim.f2_min, lim.f2_max)
    } else {
        0.0
    }
}

impl Ecu {
    /// Clutch locked: regenerative braking on EM2 first (combined), then the
    /// shaft torque split between engine and EM1 with load-point shifting.
    pub(super) fn allocate_locked(
        &mut self,
        t: &TickState,
        lim: &mut Limits,
        fuel: bool,
    ) -> Allocation {
        let m = t.m;
        let p = &m.p;
        let split = t.inp.split;
        let (v, r, eta) = (t.v, p.vehicle.wheel_radius_m, t.m.dl.efficiency);
        let ig = m.ratio(self.gear);
        let mut f2 = 0.0;
        if t.em2 {
            if t.braking() {
                f2 = t.f_dem.max(lim.f2_min);
            }
            if let Some(f) = split.em2_force_n {
                f2 = f.clamp(lim.f2_min, lim.f2_max);
            }
        }
        let p_left_dis = (t.p_el_dis - (f2 * v).max(0.0) / 0.9).max(0.0);
        let p_left_chg = (t.p_el_chg + (f2 * v).min(0.0) * 0.9).max(0.0);
        Self::em1_limits(t, lim, p_left_dis, p_left_chg, t.regen_fade);
        let f_front_dem = t.f_dem - f2;
        let tau_dem = if f_front_dem >= 0.0 {
            f_front_dem * r / (ig * eta)
        } else {
            f_front_dem * r * eta / ig
        };
        let (ice, em1) = self.split_parallel(m, lim, tau_dem, t.soc, fuel, split.ice_torque_nm);
        if t.em2 && t.inp.enables.em1 {
            // EM2's boost gets the electrical budget EM1 left (as when the
            // clutch is open): one battery limit for both machines.
            let p1 = Self::em1_power_w(m, em1, t.w);
            let (f2_min, f2_max) = (lim.f2_min, lim.f2_max);
            let p_left = t.p_el_dis - (f2 * v).max(0.0) / 0.9 - p1;
            Self::em2_limits(t, lim, p_left, t.p_el_chg + p1);
            lim.f2_min = lim.f2_min.max(f2_min);
            lim.f2_max = lim.f2_max.min(f2_max);
        }
        let shaft = ice + em1;
        let f_front = if shaft >= 0.0 {
            shaft * ig * eta / r
        } else {
            shaft * ig / (eta * r)
        };
        self.speed_integ_nm = 0.0;
        Allocation {
            ice,
            em1,
            clutch_nm: 0.0,
            f_front,
            f2,
        }
    }

    /// Clutch open or synchronising: the shaft first (cranking, synchronising
    /// to `w_sync` in rad/s, series generation), EM2 drives with what is left.
    pub(super) fn allocate_open(
        &mut self,
        t: &TickState,
        lim: &mut Limits,
        fuel: bool,
        w_sync: f64,
    ) -> Allocation {
        let m = t.m;
        let en = t.inp.enables;
        let split = t.inp.split;
        let w = t.w;
        Self::em1_limits(t, lim, t.p_el_dis, t.p_el_chg, 1.0);
        let mut f2 = em2_force(t, lim, t.f_dem);
        if Self::series(t) {
            // The generator is asked for what EM2 wants within its own
            // curve (the battery alone limits it less than with the
            // generator's power).
            Self::em2_limits(t, lim, 1e9, 1e9);
            let f2_want = t
                .inp
                .split
                .em2_force_n
                .unwrap_or(t.f_dem)
                .clamp(lim.f2_min, lim.f2_max);
            // EM1 may feed what the battery takes plus what EM2 draws.
            let p_em2 = (f2_want * t.v).max(0.0) / 0.9;
            Self::em1_limits(t, lim, t.p_el_dis, t.p_el_chg + p_em2, 1.0);
            // No clutch: the shaft carries only the contract's load torque.
            let (ice, em1) = match self.series_shaft(t, lim, f2_want) {
                Some((target, ice_target)) => {
                    let load = t.inp.tau_load_nm;
                    self.speed_control(t, lim, target, load, ice_target, fuel)
                }
                None => {
                    self.speed_integ_nm = 0.0;
                    (-lim.friction, 0.0)
                }
            };
            let p1 = Self::em1_power_w(m, em1, w);
            Self::em2_limits(t, lim, t.p_el_dis - p1, t.p_el_chg + p1);
            f2 = f2_want.clamp(lim.f2_min, lim.f2_max);
            return Allocation {
                ice,
                em1,
                clutch_nm: 0.0,
                f_front: 0.0,
                f2,
            };
        }
        let (ice, em1) = match self.open_shaft_target(t, w_sync) {
            Some(target) => {
                let ice_target =
                    split
                        .ice_torque_nm
                        .unwrap_or(if self.phase == Phase::Open && en.em1 {
                            Self::series_engine_torque_nm(t, lim, f2)
                        } else {
                            0.0
                        });
                self.speed_control(t, lim, target, 0.0, ice_target, fuel)
            }
            None => {
                self.speed_integ_nm = 0.0;
                (-lim.friction, 0.0)
            }
        };
        if t.em2 {
            // EM2 gets the electrical budget EM1 left.
            let p1 = if en.em1 {
                Self::em1_power_w(m, em1, w)
            } else {
                0.0
            };
            Self::em2_limits(t, lim, t.p_el_dis - p1, t.p_el_chg + p1);
            f2 = f2.clamp(lim.f2_min, lim.f2_max);
        }
        Allocation {
            ice,
            em1,
            clutch_nm: 0.0,
            f_front: 0.0,
            f2,
        }
    }

    /// Shaft speed to hold with the clutch open, rad/s: the gearbox speed
    /// `w_sync` (not below idle for a running engine) while synchronising, the
    /// series (or commanded, or idle) speed for a running engine, none for a
    /// stopped one.
    fn open_shaft_target(&self, t: &TickState, w_sync: f64) -> Option<f64> {
        let c = &t.m.p.controller;
        let idle = t.m.p.engine.idle_speed_rad_s;
        if self.phase == Phase::Syncing {
            Some(if self.engine_on {
                w_sync.max(idle)
            } else {
                w_sync
            })
        } else if self.engine_on {
            Some(
                t.inp
                    .split
                    .shaft_speed_rad_s
                    .unwrap_or(if t.inp.enables.em1 {
                        c.series_speed_rad_s
                    } else {
                        idle
                    }),
            )
        } else {
            None
        }
    }

    /// Engine torque in series mode, N·m, with EM2 at wheel force `f2` (N).
    fn series_engine_torque_nm(t: &TickState, lim: &Limits, f2: f64) -> f64 {
        let c = &t.m.p.controller;
        let idle = t.m.p.engine.idle_speed_rad_s;
        let (v, soc) = (t.v, t.soc);
        // Series power: what EM2 and the aux draw plus charging below target soc.
        let p_em2 = if f2 >= 0.0 {
            f2 * v / 0.9
        } else {
            f2 * v * 0.9
        };
        let charge = (c.series_charge_power_w * (c.soc_target - soc) / 0.05)
            .clamp(0.0, c.series_charge_power_w);
        let p_gen = (p_em2 + t.aux + charge).max(0.0) / 0.88;
        // Series: at least the efficient load while the battery takes charge.
        let below = ((c.lps_floor_max_soc - soc) / 0.04).clamp(0.0, 1.0);
        let floor = below * c.lps_min_load_fraction * lim.t_ice_max;
        (p_gen / t.w.max(idle)).max(floor)
    }

    /// Clutch slipping: it transmits the front demand (or pulls a shaft below
    /// the gearbox speed `w_sync`, rad/s, up), the engine feeds that torque
    /// forward and EM1 holds the shaft just above `w_sync`.
    pub(super) fn allocate_slipping(
        &mut self,
        t: &TickState,
        lim: &mut Limits,
        fuel: bool,
        w_sync: f64,
    ) -> Allocation {
        let m = t.m;
        let p = &m.p;
        let split = t.inp.split;
        let (w, r, eta, dt) = (t.w, p.vehicle.wheel_radius_m, t.m.dl.efficiency, t.dt);
        let ig = m.ratio(self.gear);
        let f2 = em2_force(t, lim, 0.0);
        Self::em1_limits(t, lim, t.p_el_dis, t.p_el_chg, 1.0);
        let slip = w - w_sync;
        let tau_dem = (t.f_dem - f2).max(0.0) * r / (ig * eta);
        let cap = t.m.dl.clutch_capacity_nm;
        // Held at standstill with nothing demanded (the driver brakes, v_dem
        // 0) the clutch stays open: an AMT does not creep against the brakes
        // (a running engine would burn its output in the clutch). Launching,
        // it transmits at least 10 N·m so the slip closes from above.
        // A conventional car coming to rest brakes declutched too.
        let held = tau_dem <= 0.0 && (t.inp.v_dem_mps <= 0.0 || Self::conventional(m));
        let clutch_nm = if slip >= 0.0 && held {
            0.0
        } else if slip >= 0.0 {
            // (A conventional car's engine idles above the gearbox anyway:
            // no floor, whose step would make a limit cycle where the
            // demand crosses zero.)
            let floor = if Self::conventional(m) { 0.0 } else { 10.0 };
            Self::launch_torque_nm(t, lim, tau_dem, w_sync).clamp(floor, cap)
        } else {
            -(m.j_shaft * (-slip) / (4.0 * dt)).clamp(5.0, 0.3 * cap)
        };
        // Aim a little above the gearbox speed so that the slip closes from above.
        let target = (w_sync + 0.5 * t.m.dl.lock_slip_rad_s).max(if self.engine_on {
            Self::launch_speed_rad_s(t, lim, tau_dem, w_sync)
        } else {
            0.0
        });
        let (ice, em1) = if slip >= 0.0 || fuel {
            // The engine feeds the clutch torque forward (or gives the commanded
            // torque of a split command), EM1 corrects the speed.
            let ice_target = split.ice_torque_nm.unwrap_or(clutch_nm);
            self.speed_control(t, lim, target, clutch_nm, ice_target, fuel)
        } else {
            (-lim.friction, 0.0)
        };
        let tau_out = ig * clutch_nm;
        Allocation {
            ice,
            em1,
            clutch_nm,
            f_front: tau_out * (1.0 - (1.0 - eta) * tau_out.signum()) / r,
            f2,
        }
    }

    /// The force the allocation left: EM2 boosts (combined) the positive rest,
    /// the brakes take the negative rest; what neither covers saturates the
    /// driver. Builds the command (without the fuel flag).
    pub(super) fn top_up_and_brake(
        &mut self,
        t: &TickState,
        lim: &Limits,
        a: Allocation,
    ) -> Command {
        let p = &t.m.p;
        let en = t.inp.enables;
        let f_dem = t.f_dem;
        let mut f2 = a.f2;
        let mut brake = 0.0;
        // Remaining force: EM2 boost (combined), brakes for the negative rest.
        let mut rest = f_dem - f2 - a.f_front;
        if rest > 0.0 && t.em2 && t.inp.split.em2_force_n.is_none() && self.phase != Phase::Slipping
        {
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
        let r = p.vehicle.wheel_radius_m;
        let em2_nm = p.em2.as_ref().map_or(0.0, |m2| f2 * r / m2.reduction_ratio);
        self.command(
            a.ice,
            if en.em1 { a.em1 } else { 0.0 },
            if t.em2 { em2_nm } else { 0.0 },
            brake,
            a.clutch_nm,
        )
    }

    /// EM2 wheel-force limits (at the wheel speed, when EM2 is enabled) from
    /// its curve and the electrical budget: `p_dis` W to draw, `p_chg` W to
    /// feed, the regenerative force faded as the tick says.
    pub(super) fn em2_limits(t: &TickState, lim: &mut Limits, p_dis: f64, p_chg: f64) {
        let (m, regen_fade) = (t.m, t.regen_fade);
        lim.f2_min = 0.0;
        lim.f2_max = 0.0;
        if let (Some(m2), true) = (&m.p.em2, t.em2) {
            let w2 = t.ww * m2.reduction_ratio;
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
        tau * w + m.em1.loss_w(tau, w)
    }

    /// EM1 torque limits (at the shaft speed, when EM1 is enabled) from its
    /// curve and the electrical budget: `p_dis` W to draw, `p_chg` W to feed,
    /// the regenerative torque times `regen_fade` (1).
    fn em1_limits(t: &TickState, lim: &mut Limits, p_dis: f64, p_chg: f64, regen_fade: f64) {
        let (m, w) = (t.m, t.w);
        if !t.inp.enables.em1 {
            lim.t1_min = 0.0;
            lim.t1_max = 0.0;
            return;
        }
        let e = &m.em1;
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
            // Without EM1 nothing shifts the load point.
            None if m.p.em1.is_none() => tau_dem.clamp(0.0, lim.t_ice_max),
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
    /// speed towards `target` (rad/s) with feedforward of the clutch torque
    /// `tau_clutch` (N·m), the engine at `ice_target` (N·m) when fuelled.
    /// Returns (engine, EM1), N·m.
    fn speed_control(
        &mut self,
        t: &TickState,
        lim: &Limits,
        target: f64,
        tau_clutch: f64,
        ice_target: f64,
        fuel: bool,
    ) -> (f64, f64) {
        let (m, w, dt, em1) = (t.m, t.w, t.dt, t.inp.enables.em1);
        let k = m.p.controller.speed_control_bandwidth_per_s;
        let err = target - w;
        let ki = 0.25 * k * k * m.j_shaft;
        let integ = (self.speed_integ_nm + ki * err * dt).clamp(-60.0, 60.0);
        let tau_net = m.j_shaft * k * err + integ + tau_clutch;
        // Anti-windup of an engine that holds the speed alone: no integration
        // while its torque saturates in the direction of the error.
        let saturated = fuel
            && !em1
            && (err < 0.0 && tau_net < -lim.friction || err > 0.0 && tau_net > lim.t_ice_max);
        if !saturated {
            self.speed_integ_nm = integ;
        }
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
