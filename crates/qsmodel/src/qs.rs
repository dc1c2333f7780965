//! The quasi-static model of paper eqs. (3)–(4) on top of the maps — the one
//! implementation that the DP, explicit-control evaluation and library users
//! share.
//!
//! A sample's demand (`v_veh`, `F_veh`) and a control (gear, engine on/off,
//! engine torque, EM2 force, and the shaft speed in series mode) fix an
//! [`OperatingPoint`] — speeds, torques and forces that close both power
//! balances `τ_ICE + τ_EM1 = τ_s` and `F_EM2 + F_trn + F_brk = F_veh`. The
//! continuous states (coolant temperature `T`, `soc`) then give, through the
//! maps, the fuel flow, the coolant rate and
//! `d soc/dt = soċ_aux + soċ_EM1 + soċ_EM2` ([`QsResult`]) — or, where the
//! maps have `f_bat` (the plant reports its battery power,
//! [`crate::battery`]), `d soc/dt = f_bat(P_aux + P_EM1 + P_EM2, soc)`.
//! Each part's *draw* on the battery is its soc rate (1/s) or its
//! electrical power (W) accordingly; [`QsModel::soc_rate`] turns the sum of
//! the draws into the soc rate.
//!
//! The split into an operating point (state-independent) and its
//! state-dependent parts ([`QsModel::ice_part`], [`QsModel::em1_part`],
//! [`QsModel::em2_draw`]) is what lets a DP tabulate each part once per
//! grid node; [`QsModel::evaluate`] composes them for one point.
//!
//! ## Semantics (sample demand `F_veh`, `v_veh`)
//! * Standstill (`v_veh <` [`STANDSTILL_MPS`]): the clutch is open whatever
//!   the gear; the wheels need no force; a running engine can charge through
//!   EM1.
//! * Neutral (γ = 0): the front driveline is open. EM2 delivers `F_veh`
//!   (braking: as much regeneration as EM2 allows, friction brakes the rest);
//!   a running engine drives EM1 as a generator at a chosen `ω_s` (series
//!   mode); a stopped engine does not turn.
//! * In gear: `F_trn = F_veh − F_EM2` goes through `f_trn` to `(ω_s, τ_s)`
//!   (below the engine's lowest speed the clutch slips: ω_s is raised to it,
//!   or to the control's `ω_s` where a running engine revs higher to launch,
//!   and a slipping clutch cannot brake); when `F_trn` is below the
//!   transmission's lower bound the friction brakes take the rest. A running
//!   engine gives `τ_ICE` and EM1 the remainder `τ_EM1 = τ_s − τ_ICE`; a
//!   stopped engine is dragged at the gearbox speed (fuel cut, its drag
//!   torque is the ICE map's lowest torque) and EM1 regenerates no more than
//!   its bound — the rest is braked at the wheels.
//! * With the engine stopped, the auxiliary load's soc rate comes from the
//!   engine-off curve over soc; with it turning, from `f_ICE`.

use crate::powertrain::PowertrainMaps;

/// Speed below which the vehicle counts as standing, m/s.
pub const STANDSTILL_MPS: f64 = 0.1;

/// The demand of one sample (from the cycle simulation of the dynamic model).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SampleDemand {
    /// Vehicle speed, m/s.
    pub v_mps: f64,
    /// Traction force at the wheels, N.
    pub f_veh_n: f64,
}

impl SampleDemand {
    /// Whether the vehicle stands (speed below [`STANDSTILL_MPS`]).
    pub fn standstill(&self) -> bool {
        self.v_mps < STANDSTILL_MPS
    }
}

/// The continuous states of the QS model.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct QsState {
    /// Coolant temperature, °C.
    pub coolant_temp_c: f64,
    /// Battery state of charge, 1.
    pub soc: f64,
}

/// The powertrain controls of one sample.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct QsControl {
    /// Gear during the sample, 0 = neutral.
    pub gear: u8,
    /// Engine running (fuelled) during the sample.
    pub engine_on: bool,
    /// Engine torque when running, N·m.
    pub tau_ice_nm: f64,
    /// EM2 force at the wheels, N (> 0 driving; ignored without EM2).
    pub f_em2_n: f64,
    /// Shaft speed of a running engine in neutral or at standstill (series
    /// mode), rad/s; in gear, the speed of a running engine launching on a
    /// slipping clutch (at least its lowest speed; ignored otherwise).
    pub omega_s_rad_s: f64,
}

/// Speeds, torques and forces of one sample that close both power balances
/// before the state-dependent maps are applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Shaft speed, rad/s (0: engine stopped and decoupled).
    pub omega_s_rad_s: f64,
    /// Shaft torque demanded by the wheels, N·m (0 in neutral and at standstill).
    pub tau_s_nm: f64,
    /// Engine torque, N·m; NaN when the engine is not fuelled (stopped, or
    /// dragged at its drag torque when the shaft turns).
    pub tau_ice_nm: f64,
    /// EM2 force, N.
    pub f_em2_n: f64,
    /// Transmission output force, N.
    pub f_trn_n: f64,
    /// Friction brake force before any EM1-limit correction, N (≤ 0).
    pub f_brk_n: f64,
}

impl OperatingPoint {
    /// Whether the engine runs (is fuelled).
    pub fn engine_running(&self) -> bool {
        self.tau_ice_nm.is_finite()
    }

    /// Whether the shaft of engine and EM1 turns (running or dragged).
    pub fn shaft_turning(&self) -> bool {
        self.omega_s_rad_s != 0.0
    }
}

/// The engine's part of an operating point at one coolant temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcePart {
    /// Fuel mass flow, kg/s (NaN: infeasible).
    pub fuel_kg_s: f64,
    /// Coolant temperature rate, K/s.
    pub coolant_rate_k_s: f64,
    /// Draw of the auxiliary load ([`QsModel::soc_rate`]: 1/s, or W with
    /// `f_bat`); NaN for a stopped engine, whose auxiliary draw depends on
    /// soc ([`QsModel::aux_draw`]).
    pub aux_draw: f64,
    /// Engine torque, N·m (the drag torque when dragged, 0 when stopped).
    pub tau_ice_nm: f64,
    /// Engine-out NOx, HC and CO flows (`Species::ALL` order), kg/s (0
    /// unfuelled).
    pub engine_out_kg_s: [f64; 3],
}

impl IcePart {
    /// An infeasible engine part (every quantity NaN).
    pub const INFEASIBLE: IcePart = IcePart {
        fuel_kg_s: f64::NAN,
        coolant_rate_k_s: f64::NAN,
        aux_draw: f64::NAN,
        tau_ice_nm: f64::NAN,
        engine_out_kg_s: [f64::NAN; 3],
    };

    /// Whether the engine can run this point.
    pub fn feasible(&self) -> bool {
        self.fuel_kg_s.is_finite()
    }
}

/// EM1's part of an operating point at one soc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Em1Part {
    /// EM1's draw on the battery ([`QsModel::soc_rate`]: 1/s, or W with
    /// `f_bat`).
    pub draw: f64,
    /// EM1 torque, N·m.
    pub tau_em1_nm: f64,
    /// Friction brake force, N (≤ 0): more than the operating point's when
    /// EM1 cannot absorb a dragged engine's braking torque.
    pub f_brk_n: f64,
}

/// What one sample costs and does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QsResult {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Engine-out NOx, HC and CO flows (`Species::ALL` order), kg/s.
    pub engine_out_kg_s: [f64; 3],
    /// Coolant temperature rate, K/s.
    pub coolant_rate_k_s: f64,
    /// Soc rate of the sum of the draws ([`QsModel::soc_rate`]), 1/s.
    pub soc_rate_per_s: f64,
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: f64,
    /// Shaft torque, N·m.
    pub tau_s_nm: f64,
    /// Engine torque, N·m (negative when dragged unfuelled, 0 when stopped).
    pub tau_ice_nm: f64,
    /// EM1 torque, N·m.
    pub tau_em1_nm: f64,
    /// EM2 force, N.
    pub f_em2_n: f64,
    /// Transmission output force, N.
    pub f_trn_n: f64,
    /// Friction brake force, N (≤ 0).
    pub f_brk_n: f64,
}

/// The QS model: a powertrain's maps and the eq. 3–4 composition.
#[derive(Debug, PartialEq)]
pub struct QsModel<'m, M: ?Sized> {
    maps: &'m M,
}

impl<M: ?Sized> Clone for QsModel<'_, M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M: ?Sized> Copy for QsModel<'_, M> {}

impl<'m, M: PowertrainMaps + ?Sized> QsModel<'m, M> {
    /// The model over a generated, loaded or closed-form map set.
    pub fn new(maps: &'m M) -> Self {
        QsModel { maps }
    }

    /// The maps.
    pub fn maps(&self) -> &'m M {
        self.maps
    }

    /// Whether the parts' draws are electrical powers (W, the maps have
    /// `f_bat`) rather than soc rates (1/s, eq. 4).
    pub fn draws_are_powers(&self) -> bool {
        self.maps.battery().is_some()
    }

    /// The soc rate (1/s) of the sum of the parts' draws `draw` at `soc`
    /// (1): `f_bat(draw, soc)` with `f_bat`, else the sum itself (eq. 4).
    #[inline]
    pub fn soc_rate(&self, draw: f64, soc: f64) -> f64 {
        match self.maps.battery() {
            Some(b) => b.soc_rate(draw, soc),
            None => draw,
        }
    }

    /// The auxiliary load's draw with the engine stopped at `soc` (1): its
    /// soc rate (1/s) or, with `f_bat`, its power (W).
    pub fn aux_draw(&self, soc: f64) -> f64 {
        if self.draws_are_powers() {
            self.maps.aux_power(soc)
        } else {
            self.maps.aux_soc_rate(soc)
        }
    }

    /// Evaluates one sample (see the [module docs](self)); `None` where the
    /// maps say the controls are infeasible.
    pub fn evaluate(
        &self,
        demand: &SampleDemand,
        state: &QsState,
        control: &QsControl,
    ) -> Option<QsResult> {
        let point = self.operating_point(demand, control)?;
        self.result(demand, &point, state)
    }

    /// The operating point of explicitly given controls; `None` where the
    /// transmission cannot take the force or nothing drives the wheels.
    pub fn operating_point(
        &self,
        demand: &SampleDemand,
        control: &QsControl,
    ) -> Option<OperatingPoint> {
        let m = self.maps;
        let f_veh = demand.f_veh_n;
        let moving = !demand.standstill();
        let neutral = !moving || control.gear == 0;
        let f_em2 = match (m.has_em2() && moving, neutral) {
            (false, _) => 0.0,
            // In neutral EM2 alone drives the wheels: it delivers F_veh; when
            // braking, what it regenerates (the brakes take the rest).
            (true, true) if f_veh > 0.0 => f_veh,
            (true, true) => control.f_em2_n.clamp(f_veh, 0.0),
            (true, false) => control.f_em2_n,
        };
        let tau_ice = if control.engine_on {
            control.tau_ice_nm
        } else {
            f64::NAN
        };
        if !neutral {
            let (dragged, running) = self.in_gear(control.gear, demand, f_em2)?;
            // A slipping clutch lets a running engine rev above its lowest speed.
            let omega = if dragged.omega_s_rad_s < running.omega_s_rad_s {
                running.omega_s_rad_s.max(control.omega_s_rad_s)
            } else {
                running.omega_s_rad_s
            };
            return Some(if control.engine_on {
                OperatingPoint {
                    tau_ice_nm: tau_ice,
                    omega_s_rad_s: omega,
                    ..running
                }
            } else {
                dragged
            });
        }
        if moving && f_veh - f_em2 > 1e-9 * f_veh.abs().max(1.0) {
            return None; // in neutral without EM2 nothing drives the wheels
        }
        Some(OperatingPoint {
            omega_s_rad_s: if control.engine_on {
                control.omega_s_rad_s
            } else {
                0.0
            },
            tau_s_nm: 0.0,
            tau_ice_nm: tau_ice,
            f_em2_n: f_em2,
            f_trn_n: 0.0,
            f_brk_n: (f_veh - f_em2).min(0.0),
        })
    }

    /// The two in-gear operating points for EM2 force `f_em2_n` (N): with the
    /// engine stopped (dragged at the gearbox speed, however low — fuel cut
    /// needs no lowest speed; `tau_ice_nm` NaN) and running (`tau_ice_nm`
    /// still NaN, to be set). A running engine turns at least at its lowest
    /// speed: below it the clutch slips (launch) and passes τ_s — but only
    /// forwards; a slipping clutch cannot brake the wheels, so braking goes to
    /// the brakes. `None` when the transmission cannot take the rest of the
    /// force or the shaft would turn faster than the engine's highest speed.
    pub fn in_gear(
        &self,
        gear: u8,
        demand: &SampleDemand,
        f_em2_n: f64,
    ) -> Option<(OperatingPoint, OperatingPoint)> {
        let m = self.maps;
        let (trn_lo, trn_hi) = m.trn_force_bounds(gear, demand.v_mps)?;
        let (w_lo, w_hi) = m.ice_speed_range();
        let rest = demand.f_veh_n - f_em2_n;
        if rest > trn_hi {
            return None;
        }
        let f_trn = rest.max(trn_lo);
        let f_brk = rest - f_trn;
        let (omega, tau_s) = m.trn(gear, demand.v_mps, f_trn)?;
        if omega > w_hi {
            return None;
        }
        let dragged = OperatingPoint {
            omega_s_rad_s: omega,
            tau_s_nm: tau_s,
            tau_ice_nm: f64::NAN,
            f_em2_n,
            f_trn_n: f_trn,
            f_brk_n: f_brk,
        };
        let running = if omega >= w_lo {
            dragged
        } else if tau_s >= 0.0 {
            OperatingPoint {
                omega_s_rad_s: w_lo,
                ..dragged
            }
        } else {
            OperatingPoint {
                omega_s_rad_s: w_lo,
                tau_s_nm: 0.0,
                f_trn_n: 0.0,
                f_brk_n: rest.min(0.0),
                ..dragged
            }
        };
        Some((dragged, running))
    }

    /// The engine's part of an operating point at coolant temperature
    /// `coolant_temp_c` (°C); [`IcePart::INFEASIBLE`] outside `f_ICE`.
    pub fn ice_part(&self, point: &OperatingPoint, coolant_temp_c: f64) -> IcePart {
        let m = self.maps;
        if point.engine_running() {
            return match m.ice(point.omega_s_rad_s, point.tau_ice_nm, coolant_temp_c) {
                Some(p) => IcePart {
                    fuel_kg_s: p.fuel_kg_s,
                    coolant_rate_k_s: p.coolant_rate_k_s,
                    aux_draw: self.ice_aux_draw(&p),
                    tau_ice_nm: point.tau_ice_nm,
                    engine_out_kg_s: p.engine_out_kg_s,
                },
                None => IcePart::INFEASIBLE,
            };
        }
        if !point.shaft_turning() {
            // Engine stopped and decoupled.
            return IcePart {
                fuel_kg_s: 0.0,
                coolant_rate_k_s: m.engine_off_coolant_rate(coolant_temp_c),
                aux_draw: f64::NAN,
                tau_ice_nm: 0.0,
                engine_out_kg_s: [0.0; 3],
            };
        }
        // Engine dragged unfuelled at its drag torque. Below the maps' lowest
        // speed (a stopped engine dragged at a low gearbox speed) the drag and
        // the coolant rate are those of that speed.
        let omega = point.omega_s_rad_s.max(m.ice_speed_range().0);
        match m.ice_torque_bounds(omega, coolant_temp_c) {
            Some((drag, _)) => match m.ice(omega, drag, coolant_temp_c) {
                Some(p) => IcePart {
                    fuel_kg_s: 0.0,
                    coolant_rate_k_s: p.coolant_rate_k_s,
                    aux_draw: self.ice_aux_draw(&p),
                    tau_ice_nm: drag,
                    engine_out_kg_s: [0.0; 3],
                },
                None => IcePart::INFEASIBLE,
            },
            None => IcePart::INFEASIBLE,
        }
    }

    /// EM1's part of an operating point given the engine torque `tau_ice_nm`
    /// (N·m, from [`QsModel::ice_part`]) at `soc`. A dragged engine's EM1
    /// limit moves the excess braking to the friction brakes; a running
    /// engine's does not (`None`: infeasible).
    pub fn em1_part(&self, point: &OperatingPoint, tau_ice_nm: f64, soc: f64) -> Option<Em1Part> {
        if !point.shaft_turning() {
            return Some(Em1Part {
                draw: 0.0,
                tau_em1_nm: 0.0,
                f_brk_n: point.f_brk_n,
            });
        }
        let m = self.maps;
        let want = point.tau_s_nm - tau_ice_nm;
        let (lo, hi) = m.em1_torque_bounds(point.omega_s_rad_s, soc)?;
        if want > hi {
            return None;
        }
        let (tau_em1, f_brk) = if want >= lo {
            (want, point.f_brk_n)
        } else if !point.engine_running() && point.tau_s_nm < 0.0 {
            // Dragged engine while braking: EM1 takes what it can, the brakes the
            // rest. The shaft torque shrinks in proportion (f_trn is nearly
            // proportional to τ_s at fixed gear and speed).
            let taken = lo + tau_ice_nm; // shaft torque actually absorbed
            let share = (taken / point.tau_s_nm).clamp(0.0, 1.0);
            let f_trn = point.f_trn_n * share;
            (lo, point.f_brk_n + (point.f_trn_n - f_trn))
        } else {
            return None;
        };
        let draw = if self.draws_are_powers() {
            m.em1_power(point.omega_s_rad_s, tau_em1, soc)
        } else {
            m.em1(point.omega_s_rad_s, tau_em1, soc)
        };
        draw.map(|draw| Em1Part {
            draw,
            tau_em1_nm: tau_em1,
            f_brk_n: f_brk,
        })
    }

    /// EM1's draw (1/s or W, [`QsModel::soc_rate`]; NaN where infeasible)
    /// of an operating point with engine torque `tau_ice_nm` (N·m) at each
    /// of `socs` (1): the same as
    /// [`QsModel::em1_part`] soc by soc, but where the maps are piecewise
    /// linear in soc ([`PowertrainMaps::em1_soc_nodes`]) it evaluates the
    /// nodes only and interpolates between two nodes that are both feasible
    /// with EM1 at the requested torque — then every soc between them is too,
    /// since the torque bounds are linear there. Other socs are evaluated
    /// directly. Equal to the soc-by-soc evaluation up to rounding.
    pub fn em1_draws(&self, point: &OperatingPoint, tau_ice_nm: f64, socs: &[f64]) -> Vec<f64> {
        let direct = |s: f64| {
            self.em1_part(point, tau_ice_nm, s)
                .map_or(f64::NAN, |r| r.draw)
        };
        let nodes = match self.maps.em1_soc_nodes() {
            Some(nodes) if nodes.len() >= 2 && point.shaft_turning() => nodes,
            _ => return socs.iter().map(|&s| direct(s)).collect(),
        };
        // Node rates where EM1 delivers the requested torque itself (not
        // the dragged-braking branch, whose torque depends on soc).
        let want = point.tau_s_nm - tau_ice_nm;
        let at_nodes: Vec<Option<f64>> = nodes
            .iter()
            .map(|&s| {
                self.em1_part(point, tau_ice_nm, s)
                    .filter(|r| r.tau_em1_nm == want)
                    .map(|r| r.draw)
            })
            .collect();
        let last = nodes.len() - 1;
        // Per cell between nodes infeasible at both ends: whether the torque
        // bounds exclude `want` throughout (decided once, when first needed).
        let mut excluded: Vec<Option<bool>> = vec![None; last];
        socs.iter()
            .map(|&s| {
                if !(s >= nodes[0] && s <= nodes[last]) {
                    return direct(s);
                }
                let i = nodes[..last].partition_point(|&n| n <= s).saturating_sub(1);
                match (at_nodes[i], at_nodes[i + 1]) {
                    (Some(a), Some(b)) => {
                        let f = (s - nodes[i]) / (nodes[i + 1] - nodes[i]);
                        (1.0 - f) * a + f * b
                    }
                    (None, None)
                        if *excluded[i].get_or_insert_with(|| {
                            self.em1_cell_excludes(point, want, nodes[i], nodes[i + 1])
                        }) =>
                    {
                        f64::NAN
                    }
                    _ => direct(s),
                }
            })
            .collect()
    }

    /// Whether EM1's torque bounds exclude the torque `want` (N·m) at every
    /// soc in `[soc_a, soc_b]` between two soc nodes of its map, so that
    /// [`QsModel::em1_part`] is `None` there. Between nodes the bounds are
    /// linear in soc, so they stay between their values at the nodes; the
    /// margin (far above the rounding of the interpolation, far below any
    /// torque that matters) keeps the answer exact. `false` when unsure.
    fn em1_cell_excludes(&self, point: &OperatingPoint, want: f64, soc_a: f64, soc_b: f64) -> bool {
        let m = self.maps;
        let (Some((lo_a, hi_a)), Some((lo_b, hi_b))) = (
            m.em1_torque_bounds(point.omega_s_rad_s, soc_a),
            m.em1_torque_bounds(point.omega_s_rad_s, soc_b),
        ) else {
            return false;
        };
        let margin = |x: f64| 1e-12 * (1.0 + x.abs());
        let hi = hi_a.max(hi_b);
        let lo = lo_a.min(lo_b);
        // Above the upper bound: always infeasible. Below the lower bound:
        // infeasible unless a dragged engine brakes (EM1 then takes its
        // limit and the brakes the rest).
        let below_counts = point.engine_running() || point.tau_s_nm >= 0.0;
        want > hi + margin(hi) || (below_counts && want < lo - margin(lo))
    }

    /// EM2's draw (1/s or W, [`QsModel::soc_rate`]) giving `f_em2_n` (N)
    /// at `v_mps` (m/s) and `soc`: 0 for a zero force or without EM2.
    pub fn em2_draw(&self, v_mps: f64, f_em2_n: f64, soc: f64) -> Option<f64> {
        if f_em2_n == 0.0 || !self.maps.has_em2() {
            return Some(0.0);
        }
        if self.draws_are_powers() {
            self.maps.em2_power(v_mps, f_em2_n, soc)
        } else {
            self.maps.em2(v_mps, f_em2_n, soc)
        }
    }

    /// The auxiliary draw of an `f_ICE` point (1/s, or W with `f_bat`).
    fn ice_aux_draw(&self, p: &crate::powertrain::IcePoint) -> f64 {
        if self.draws_are_powers() {
            p.aux_power_w
        } else {
            p.aux_soc_rate
        }
    }

    /// The whole sample of an operating point at the continuous states.
    pub fn result(
        &self,
        demand: &SampleDemand,
        point: &OperatingPoint,
        state: &QsState,
    ) -> Option<QsResult> {
        let ice = self.ice_part(point, state.coolant_temp_c);
        if !ice.feasible() {
            return None;
        }
        let aux = if ice.aux_draw.is_finite() {
            ice.aux_draw
        } else {
            self.aux_draw(state.soc)
        };
        let em1 = self.em1_part(point, ice.tau_ice_nm, state.soc)?;
        let em2 = self.em2_draw(demand.v_mps, point.f_em2_n, state.soc)?;
        Some(QsResult {
            fuel_kg_s: ice.fuel_kg_s,
            engine_out_kg_s: ice.engine_out_kg_s,
            coolant_rate_k_s: ice.coolant_rate_k_s,
            soc_rate_per_s: self.soc_rate(aux + em1.draw + em2, state.soc),
            omega_s_rad_s: point.omega_s_rad_s,
            tau_s_nm: ice.tau_ice_nm + em1.tau_em1_nm,
            tau_ice_nm: ice.tau_ice_nm,
            tau_em1_nm: em1.tau_em1_nm,
            f_em2_n: point.f_em2_n,
            f_trn_n: point.f_trn_n,
            f_brk_n: em1.f_brk_n,
        })
    }
}
