//! The HEV energy-management problem of the paper (eqs. 5–10) on a
//! quasi-static model, as a [`capsimo_dp::Problem`].
//!
//! States `x_q = [T, soc, γ, on]`: coolant temperature (°C) and state of
//! charge are continuous DP dimensions, gear (0 = neutral … G) and engine
//! on/off are exact discrete ones. Controls per sample: `u_on ∈ {−1, 0, 1}`,
//! `u_γ ∈ {−6, …, 2}`, the engine torque `τ_ICE`, the EM2 force `F_EM2` and —
//! only in neutral, i.e. series mode — the shaft speed `ω_s`; `τ_EM1` and
//! `F_brk ≤ 0` follow from the power balance (eq. 3).
//!
//! ## Two DP stages per sample
//! The switching decisions (`u_on`, `u_γ`) change only the discrete states and
//! cost `c3·|Δon| + c4·min(|Δγ|, 1)`; the continuous controls then act with
//! the new gear and engine state. capsimo therefore splits every sample `k`
//! into a *switch* stage `2k` (continuous states unchanged, so no
//! interpolation error) and a *flow* stage `2k + 1` (gear and on fixed). This
//! is the same optimisation as one stage with the product control set, at a
//! fraction of the cost: the continuous controls are searched once per
//! `(T, soc, γ', on')` instead of once per `(T, soc, γ, on, γ', on')`.
//!
//! ## Semantics of the flow stage (sample k, demand `F_veh`, `v_veh`)
//! * Standstill (`v_veh < 0.1 m/s`): the clutch is open whatever the gear;
//!   the wheels need no force; a running engine can charge through EM1.
//! * Neutral (γ = 0): the front driveline is open. EM2 delivers `F_veh`
//!   (braking: as much regeneration as EM2 allows, friction brakes the rest);
//!   a running engine drives EM1 as a generator at a chosen `ω_s` (series
//!   mode); a stopped engine does not turn.
//! * In gear: `F_trn = F_veh − F_EM2` goes through `f_trn` to `(ω_s, τ_s)`
//!   (below the engine's lowest speed the clutch slips: ω_s is raised to it);
//!   when `F_trn` is below the transmission's lower bound the friction brakes
//!   take the rest. A running engine gives `τ_ICE` and EM1 the remainder
//!   `τ_EM1 = τ_s − τ_ICE`; a stopped engine is dragged (fuel cut, its drag
//!   torque is the ICE map's lowest torque) and EM1 regenerates no more than
//!   its bound — the rest is braked at the wheels.

use capsimo_dp::{Axis, DiscreteAxis, FinalSet, Problem, State, StateSpace, TransitionSink};
use rayon::prelude::*;

use crate::study::{Criterion, DpGrids};

/// What the HEV problem needs of a quasi-static model (paper eq. 4). Every
/// function returns `None` outside the model's operating region.
pub trait PowertrainMaps: Sync {
    /// Whether the powertrain has an EM2 on the rear axle.
    fn has_em2(&self) -> bool;
    /// Number of forward gears G (gears are 0 = neutral, 1..=G).
    fn gears(&self) -> u8;
    /// `f_ICE`: at shaft speed ω (rad/s), engine torque τ (N·m) and coolant
    /// temperature T (°C): fuel flow (kg/s), coolant rate (K/s), auxiliary soc
    /// rate (1/s).
    fn ice(&self, omega_rad_s: f64, torque_nm: f64, temp_c: f64) -> Option<IcePoint>;
    /// Engine torque range at ω and T, N·m: (drag torque when motored with
    /// fuel cut — negative —, full-load torque).
    fn ice_torque_bounds(&self, omega_rad_s: f64, temp_c: f64) -> Option<(f64, f64)>;
    /// Engine speed range of the maps, rad/s (lowest running speed, highest).
    fn ice_speed_range(&self) -> (f64, f64);
    /// `f_EM1`: soc rate (1/s) of EM1 alone at ω (rad/s) and EM1 torque τ (N·m).
    fn em1(&self, omega_rad_s: f64, torque_nm: f64, soc: f64) -> Option<f64>;
    /// EM1 torque range at ω and soc, N·m (most regenerative, most motoring).
    fn em1_torque_bounds(&self, omega_rad_s: f64, soc: f64) -> Option<(f64, f64)>;
    /// `f_trn`: shaft speed (rad/s) and torque (N·m) that give the force
    /// `F_trn` (N) at the wheels at speed v (m/s) in gear γ ≥ 1.
    fn trn(&self, gear: u8, v_mps: f64, force_n: f64) -> Option<(f64, f64)>;
    /// Transmission output force range in gear γ at speed v, N.
    fn trn_force_bounds(&self, gear: u8, v_mps: f64) -> Option<(f64, f64)>;
    /// `f_EM2`: soc rate (1/s) of EM2 alone giving force F (N) at speed v (m/s).
    fn em2(&self, v_mps: f64, force_n: f64, soc: f64) -> Option<f64>;
    /// EM2 force range at v and soc, N (most regenerative, most driving).
    fn em2_force_bounds(&self, v_mps: f64, soc: f64) -> Option<(f64, f64)>;
    /// Coolant rate with the engine stopped, K/s, at T (°C).
    fn engine_off_coolant_rate(&self, temp_c: f64) -> f64;
    /// Soc rate of the auxiliary load with the engine stopped, 1/s.
    fn aux_soc_rate(&self, soc: f64) -> f64;
}

/// Outputs of `f_ICE` at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcePoint {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Coolant temperature rate, K/s.
    pub coolant_rate_k_s: f64,
    /// Soc rate of the auxiliary load, 1/s.
    pub aux_soc_rate: f64,
}

/// The demand at each sample interval, from the forward simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Demand {
    /// Vehicle speed over each interval, m/s.
    pub v_mps: Vec<f64>,
    /// Traction force at the wheels over each interval, N.
    pub f_n: Vec<f64>,
    /// Step h, s.
    pub h_s: f64,
}

/// Speed below which the vehicle counts as standing, m/s.
pub const STANDSTILL_MPS: f64 = 0.1;

/// Continuous state dimensions.
const TEMP: usize = 0;
const SOC: usize = 1;

/// One candidate operating point of the flow stage for a given gear and
/// engine state, before the state-dependent maps are applied.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FlowOption {
    /// Control id (unique within the stage).
    id: u32,
    /// Shaft speed, rad/s (0: engine stopped and decoupled).
    omega: f64,
    /// Shaft torque demanded by the wheels, N·m (0 in neutral/standstill).
    tau_s: f64,
    /// Engine torque, N·m; NaN for "stopped or dragged" (engine off).
    tau_ice: f64,
    /// EM2 force, N.
    f_em2: f64,
    /// Transmission output force, N.
    f_trn: f64,
    /// Friction brake force before any EM1-limit correction, N (≤ 0).
    f_brk: f64,
    /// Index into the stage's EM2 force values (for the EM2 table).
    em2_index: u16,
}

/// What one option does at one state: rates and the applied torques.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flow {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Coolant temperature rate, K/s.
    pub coolant_rate_k_s: f64,
    /// Total soc rate, 1/s.
    pub soc_rate: f64,
    /// Shaft speed, rad/s.
    pub omega_s: f64,
    /// Shaft torque, N·m.
    pub tau_s: f64,
    /// Engine torque, N·m (negative when dragged unfuelled, 0 when stopped).
    pub tau_ice: f64,
    /// EM1 torque, N·m.
    pub tau_em1: f64,
    /// EM2 force, N.
    pub f_em2: f64,
    /// Transmission output force, N.
    pub f_trn: f64,
    /// Friction brake force, N (≤ 0).
    pub f_brk: f64,
}

/// The controls of one sample given explicitly (see [`HevProblem::evaluate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleControls {
    /// Gear, 0 = neutral.
    pub gear: u8,
    /// Engine running (fuelled).
    pub engine_on: bool,
    /// Engine torque, N·m (used when running).
    pub tau_ice_nm: f64,
    /// EM2 force, N (ignored without EM2).
    pub f_em2_n: f64,
    /// Shaft speed of a running engine in neutral or at standstill, rad/s.
    pub omega_s_rad_s: f64,
}

/// Per flow-stage data: the options per (gear, on) and the state-separable
/// tables the backward pass reads at grid points.
#[derive(Default)]
pub struct FlowStage {
    /// `options[gear * 2 + on]`.
    options: Vec<Vec<FlowOption>>,
    /// ICE part per option and temperature grid index:
    /// `ice[slot][i]` = (fuel, coolant rate, aux soc rate, drag torque) with
    /// NaN fuel when infeasible. `slot` is the option's position across all lists.
    ice: Vec<[f64; 4]>,
    /// EM1 soc rate blocks: per soc index for a running engine, per
    /// (temperature, soc) index for a dragged one (its drag depends on T).
    em: Vec<f64>,
    /// Start of each option's block in `em` (`u32::MAX`: stopped engine).
    em_index: Vec<u32>,
    /// Offset of each options list in the flattened tables.
    offsets: Vec<usize>,
    /// EM2 soc rate per (EM2 force index, soc index).
    em2: Vec<f64>,
    /// EM2 force values of this stage, N.
    em2_forces: Vec<f64>,
}

/// The HEV problem on a QS model.
pub struct HevProblem<'m, M: PowertrainMaps> {
    maps: &'m M,
    demand: Demand,
    criterion: Criterion,
    space: StateSpace,
    temps: Vec<f64>,
    socs: Vec<f64>,
    grids: DpGrids,
    gears: u8,
    /// Read the per-stage tables at grid points (the fast path); `false`
    /// evaluates the maps directly everywhere (to check the tables).
    use_tables: bool,
}

impl<'m, M: PowertrainMaps> HevProblem<'m, M> {
    /// The problem for one case: maps, demand per interval, criterion and grids.
    pub fn new(
        maps: &'m M,
        demand: Demand,
        criterion: Criterion,
        grids: DpGrids,
    ) -> Result<Self, capsimo_dp::DpError> {
        let gears = maps.gears();
        let space = StateSpace::new(
            vec![
                Axis::new(
                    "coolant_temp_c",
                    grids.coolant_min_c,
                    grids.coolant_max_c,
                    grids.coolant_points,
                )?,
                Axis::new("soc", grids.soc_min, grids.soc_max, grids.soc_points)?,
            ],
            vec![
                DiscreteAxis::new("gear", usize::from(gears) + 1)?,
                DiscreteAxis::new("engine_on", 2)?,
            ],
        )?;
        let temps = space.continuous()[TEMP].values();
        let socs = space.continuous()[SOC].values();
        Ok(HevProblem {
            maps,
            demand,
            criterion,
            space,
            temps,
            socs,
            grids,
            gears,
            use_tables: true,
        })
    }

    /// The demand the problem was built with.
    pub fn demand(&self) -> &Demand {
        &self.demand
    }

    /// Number of samples (intervals) of the cycle; the DP has twice as many stages.
    pub fn samples(&self) -> usize {
        self.demand.v_mps.len()
    }

    /// Builds the options of the flow stage of sample `k`.
    fn options(&self, k: usize) -> (Vec<Vec<FlowOption>>, Vec<f64>) {
        let v = self.demand.v_mps[k];
        let f_veh = self.demand.f_n[k];
        let m = self.maps;
        let g = &self.grids;
        let standstill = v < STANDSTILL_MPS;
        let (w_lo, w_hi) = m.ice_speed_range();
        let mut lists = vec![Vec::new(); (usize::from(self.gears) + 1) * 2];
        let mut next_id = 0_u32;
        let mut push = |list: &mut Vec<FlowOption>, option: FlowOption| {
            list.push(FlowOption {
                id: next_id,
                ..option
            });
            next_id += 1;
        };
        // EM2 force values of this stage (a single zero for the mild plant or at standstill).
        let em2_forces: Vec<f64> = if !m.has_em2() || standstill {
            vec![0.0]
        } else {
            let mid_soc = 0.5 * (g.soc_min + g.soc_max);
            match m.em2_force_bounds(v, mid_soc) {
                Some((lo, hi)) => {
                    let trn_max = (1..=self.gears)
                        .filter_map(|gear| m.trn_force_bounds(gear, v))
                        .map(|b| b.1)
                        .fold(f64::NEG_INFINITY, f64::max);
                    let lo = lo.max(f_veh.min(0.0)).max(if trn_max.is_finite() {
                        f_veh - trn_max
                    } else {
                        lo
                    });
                    let hi = hi.min(f_veh.max(0.0));
                    let mut values = linspace(lo.min(hi), hi.max(lo), g.em2_force_points);
                    // EM2 idle exactly (its inverter gated off): the maps are sharp there.
                    if lo < 0.0 && hi > 0.0 && !values.contains(&0.0) {
                        values.push(0.0);
                    }
                    // Neutral needs exactly F_veh (driving) or full regeneration (braking).
                    let neutral = if f_veh > 0.0 { f_veh } else { f_veh.max(lo) };
                    values.push(neutral);
                    values
                }
                None => vec![0.0],
            }
        };
        let neutral_em2_index = em2_forces.len() - 1;
        // Neutral / standstill: the wheels and the engine side are decoupled.
        let (f_em2, f_brk, em2_index) = if standstill {
            (0.0, f_veh.min(0.0), 0)
        } else if m.has_em2() {
            let f = em2_forces[neutral_em2_index];
            (f, (f_veh - f).min(0.0), neutral_em2_index)
        } else if f_veh <= 0.0 {
            (0.0, f_veh, 0)
        } else {
            (f64::NAN, f64::NAN, 0) // mild plant cannot drive in neutral
        };
        let decoupled_gears: Vec<u8> = if standstill {
            (0..=self.gears).collect()
        } else {
            vec![0]
        };
        if f_em2.is_finite() {
            let base = FlowOption {
                id: 0,
                omega: 0.0,
                tau_s: 0.0,
                tau_ice: f64::NAN,
                f_em2,
                f_trn: 0.0,
                f_brk,
                em2_index: em2_index as u16,
            };
            for &gear in &decoupled_gears {
                let off = usize::from(gear) * 2;
                push(&mut lists[off], base);
                // Series mode: engine drives EM1 at a chosen speed.
                for omega in linspace(
                    w_lo,
                    (w_lo + 0.5 * (w_hi - w_lo)).min(w_hi),
                    g.series_speed_points,
                ) {
                    if let Some((_, tmax)) = m.ice_torque_bounds(omega, self.grids.coolant_max_c) {
                        for tau in linspace(0.0, tmax, g.ice_torque_points) {
                            push(
                                &mut lists[off + 1],
                                FlowOption {
                                    omega,
                                    tau_ice: tau,
                                    ..base
                                },
                            );
                        }
                    }
                }
            }
        }
        if !standstill {
            for gear in 1..=self.gears {
                let Some((trn_lo, trn_hi)) = m.trn_force_bounds(gear, v) else {
                    continue;
                };
                let off = usize::from(gear) * 2;
                for (fi, &f_em2) in em2_forces.iter().enumerate().take(if m.has_em2() {
                    neutral_em2_index
                } else {
                    1
                }) {
                    let Some((dragged, base)) =
                        self.coupled(gear, k, f_em2, fi as u16, (trn_lo, trn_hi))
                    else {
                        continue;
                    };
                    push(&mut lists[off], dragged);
                    let (omega, tau_s) = (base.omega, base.tau_s);
                    if let Some((_, tmax)) = m.ice_torque_bounds(omega, self.grids.coolant_max_c) {
                        let taus = linspace(0.0, tmax, g.ice_torque_points);
                        // The engine alone (EM1 idle, τ_EM1 = 0 exactly): between two
                        // grid torques EM1 would run at a small torque, where its
                        // losses jump (inverter gating) and interpolate poorly.
                        let alone = (tau_s > 0.0 && tau_s < tmax && !taus.contains(&tau_s))
                            .then_some(tau_s);
                        for tau in taus.into_iter().chain(alone) {
                            push(
                                &mut lists[off + 1],
                                FlowOption {
                                    tau_ice: tau,
                                    ..base
                                },
                            );
                        }
                    }
                }
            }
        }
        (lists, em2_forces)
    }

    /// The two in-gear operating points for EM2 force `f_em2` in sample `k`:
    /// with the engine stopped (dragged at the gearbox speed, however low —
    /// fuel cut needs no lowest speed) and running (`tau_ice` still NaN, to
    /// be set). A running engine turns at least at its lowest speed: below it
    /// the clutch slips (launch) and passes τ_s — but only forwards; a
    /// slipping clutch cannot brake the wheels, so braking goes to the brakes.
    /// `None` when the transmission cannot take the rest of the force.
    fn coupled(
        &self,
        gear: u8,
        k: usize,
        f_em2: f64,
        em2_index: u16,
        (trn_lo, trn_hi): (f64, f64),
    ) -> Option<(FlowOption, FlowOption)> {
        let m = self.maps;
        let (w_lo, w_hi) = m.ice_speed_range();
        let (v, f_veh) = (self.demand.v_mps[k], self.demand.f_n[k]);
        let rest = f_veh - f_em2;
        if rest > trn_hi {
            return None;
        }
        let f_trn = rest.max(trn_lo);
        let f_brk = rest - f_trn;
        let (omega, tau_s) = m.trn(gear, v, f_trn)?;
        if omega > w_hi {
            return None;
        }
        let dragged = FlowOption {
            id: 0,
            omega,
            tau_s,
            tau_ice: f64::NAN,
            f_em2,
            f_trn,
            f_brk,
            em2_index,
        };
        let running = if omega >= w_lo {
            dragged
        } else if tau_s >= 0.0 {
            FlowOption {
                omega: w_lo,
                ..dragged
            }
        } else {
            FlowOption {
                omega: w_lo,
                tau_s: 0.0,
                f_trn: 0.0,
                f_brk: rest.min(0.0),
                ..dragged
            }
        };
        Some((dragged, running))
    }

    /// The flow of explicitly given controls in sample `k` at coolant
    /// temperature `temp_c` (°C) and `soc` — e.g. a rule-based controller's
    /// choice, not one of the DP's gridded options — with the same semantics
    /// as the options (see the module doc). `None` where the QS model says
    /// the controls are infeasible.
    pub fn evaluate(&self, k: usize, temp_c: f64, soc: f64, c: &SampleControls) -> Option<Flow> {
        let m = self.maps;
        let (v, f_veh) = (*self.demand.v_mps.get(k)?, self.demand.f_n[k]);
        let moving = v >= STANDSTILL_MPS;
        let neutral = !moving || c.gear == 0;
        let f_em2 = match (m.has_em2() && moving, neutral) {
            (false, _) => 0.0,
            // In neutral EM2 alone drives the wheels: it delivers F_veh; when
            // braking, what it regenerates (the brakes take the rest).
            (true, true) if f_veh > 0.0 => f_veh,
            (true, true) => c.f_em2_n.clamp(f_veh, 0.0),
            (true, false) => c.f_em2_n,
        };
        let tau_ice = if c.engine_on { c.tau_ice_nm } else { f64::NAN };
        let o = if neutral {
            if moving && f_veh - f_em2 > 1e-9 * f_veh.abs().max(1.0) {
                return None; // in neutral without EM2 nothing drives the wheels
            }
            let omega = if c.engine_on { c.omega_s_rad_s } else { 0.0 };
            FlowOption {
                id: 0,
                omega,
                tau_s: 0.0,
                tau_ice,
                f_em2,
                f_trn: 0.0,
                f_brk: (f_veh - f_em2).min(0.0),
                em2_index: 0,
            }
        } else {
            let bounds = m.trn_force_bounds(c.gear, v)?;
            let (dragged, running) = self.coupled(c.gear, k, f_em2, 0, bounds)?;
            if c.engine_on {
                FlowOption { tau_ice, ..running }
            } else {
                dragged
            }
        };
        self.flow(&o, &[f_em2], k, temp_c, soc)
    }

    /// The ICE part of an option at temperature T: (fuel, coolant rate, aux
    /// soc rate, engine torque). NaN fuel when infeasible.
    fn ice_part(&self, o: &FlowOption, temp_c: f64) -> [f64; 4] {
        let m = self.maps;
        const INFEASIBLE: [f64; 4] = [f64::NAN; 4];
        if o.tau_ice.is_finite() {
            return match m.ice(o.omega, o.tau_ice, temp_c) {
                Some(p) => [p.fuel_kg_s, p.coolant_rate_k_s, p.aux_soc_rate, o.tau_ice],
                None => INFEASIBLE,
            };
        }
        if o.omega == 0.0 {
            // Engine stopped and decoupled.
            return [0.0, m.engine_off_coolant_rate(temp_c), f64::NAN, 0.0];
        }
        // Engine dragged unfuelled at its drag torque. Below the maps' lowest
        // speed (a stopped engine dragged at a low gearbox speed) the drag and
        // the coolant rate are those of that speed.
        let omega = o.omega.max(m.ice_speed_range().0);
        match m.ice_torque_bounds(omega, temp_c) {
            Some((drag, _)) => match m.ice(omega, drag, temp_c) {
                Some(p) => [0.0, p.coolant_rate_k_s, p.aux_soc_rate, drag],
                None => INFEASIBLE,
            },
            None => INFEASIBLE,
        }
    }

    /// The whole flow of an option at (T, soc), evaluated directly on the maps.
    fn flow(
        &self,
        o: &FlowOption,
        em2_forces: &[f64],
        k: usize,
        temp_c: f64,
        soc: f64,
    ) -> Option<Flow> {
        let [fuel, coolant, aux, tau_ice] = self.ice_part(o, temp_c);
        if !fuel.is_finite() {
            return None;
        }
        let aux = if aux.is_finite() {
            aux
        } else {
            self.maps.aux_soc_rate(soc)
        };
        let (em1_rate, tau_em1, f_brk) = self.em1_part(o, tau_ice, soc, k)?;
        let em2_rate = self.em2_rate(em2_forces[usize::from(o.em2_index)], k, soc)?;
        Some(Flow {
            fuel_kg_s: fuel,
            coolant_rate_k_s: coolant,
            soc_rate: aux + em1_rate + em2_rate,
            omega_s: o.omega,
            tau_s: tau_ice + tau_em1,
            tau_ice,
            tau_em1,
            f_em2: o.f_em2,
            f_trn: o.f_trn,
            f_brk,
        })
    }

    /// EM1's soc rate, torque and the brake force for an option given the
    /// engine torque. A stopped engine's EM1 limit moves the excess braking to
    /// the friction brakes; a running engine's does not (infeasible).
    fn em1_part(
        &self,
        o: &FlowOption,
        tau_ice: f64,
        soc: f64,
        k: usize,
    ) -> Option<(f64, f64, f64)> {
        if o.omega == 0.0 {
            return Some((0.0, 0.0, o.f_brk));
        }
        let m = self.maps;
        let want = o.tau_s - tau_ice;
        let (lo, hi) = m.em1_torque_bounds(o.omega, soc)?;
        if want > hi {
            return None;
        }
        let (tau_em1, f_brk) = if want >= lo {
            (want, o.f_brk)
        } else if !o.tau_ice.is_finite() && o.tau_s < 0.0 {
            // Dragged engine while braking: EM1 takes what it can, the brakes the
            // rest. The shaft torque shrinks in proportion (f_trn is nearly
            // proportional to τ_s at fixed gear and speed).
            let taken = lo + tau_ice; // shaft torque actually absorbed
            let share = (taken / o.tau_s).clamp(0.0, 1.0);
            let f_trn = o.f_trn * share;
            (lo, o.f_brk + (o.f_trn - f_trn))
        } else {
            return None;
        };
        let _ = k;
        m.em1(o.omega, tau_em1, soc)
            .map(|rate| (rate, tau_em1, f_brk))
    }

    fn em2_rate(&self, f_em2: f64, k: usize, soc: f64) -> Option<f64> {
        if f_em2 == 0.0 || !self.maps.has_em2() {
            return Some(0.0);
        }
        self.maps.em2(self.demand.v_mps[k], f_em2, soc)
    }

    fn soc_penalty(&self, soc: f64) -> f64 {
        let c = &self.criterion;
        let out = (soc - c.soc_max).max(0.0) + (c.soc_min - soc).max(0.0);
        c.c2_soc_window * out * out
    }

    /// Decodes the flow-stage control `id` applied at (T, soc, γ, on) in
    /// sample `k`, evaluated directly on the maps.
    pub fn decode(&self, k: usize, state: &State<'_>, id: u32) -> Option<Flow> {
        let (lists, forces) = self.options(k);
        let [gear, on] = [state.discrete()[0], state.discrete()[1]];
        let list = &lists[(gear * 2 + on) as usize];
        let o = list.iter().find(|o| o.id == id)?;
        let x = state.continuous();
        self.flow(o, &forces, k, x[TEMP], x[SOC])
    }

    /// The criterion of this problem.
    pub fn criterion(&self) -> &Criterion {
        &self.criterion
    }
}

fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n <= 1 || hi <= lo {
        return vec![lo];
    }
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

impl<M: PowertrainMaps> Problem for HevProblem<'_, M> {
    type StageData = FlowStage;

    fn state_space(&self) -> &StateSpace {
        &self.space
    }

    fn stages(&self) -> usize {
        2 * self.samples()
    }

    fn prepare_stage(&self, stage: usize) -> FlowStage {
        if stage % 2 == 0 {
            return FlowStage::default();
        }
        let k = stage / 2;
        let (options, em2_forces) = self.options(k);
        let mut offsets = Vec::with_capacity(options.len() + 1);
        let mut total = 0;
        for list in &options {
            offsets.push(total);
            total += list.len();
        }
        offsets.push(total);
        let flat: Vec<&FlowOption> = options.iter().flatten().collect();
        // The tables are independent per option: build them in parallel.
        let parts: Vec<(Vec<[f64; 4]>, Vec<f64>)> = flat
            .par_iter()
            .map(|o| {
                let ice: Vec<[f64; 4]> = self.temps.iter().map(|&t| self.ice_part(o, t)).collect();
                let em = if o.tau_ice.is_finite() {
                    // Running engine: τ_EM1 does not depend on T.
                    self.socs
                        .iter()
                        .map(|&s| self.em1_part(o, o.tau_ice, s, k).map_or(f64::NAN, |r| r.0))
                        .collect()
                } else if o.omega > 0.0 {
                    // Dragged engine: τ_EM1 = τ_s − drag(ω, T) depends on T and soc.
                    let mut block = Vec::with_capacity(self.temps.len() * self.socs.len());
                    for row in &ice {
                        for &s in &self.socs {
                            let rate = if row[0].is_finite() {
                                self.em1_part(o, row[3], s, k).map_or(f64::NAN, |r| r.0)
                            } else {
                                f64::NAN
                            };
                            block.push(rate);
                        }
                    }
                    block
                } else {
                    Vec::new() // stopped engine: no EM1
                };
                (ice, em)
            })
            .collect();
        let mut ice = Vec::with_capacity(total * self.temps.len());
        let mut em = Vec::new();
        let mut em_index = Vec::with_capacity(total);
        for (rows, block) in parts {
            ice.extend(rows);
            em_index.push(if block.is_empty() {
                u32::MAX
            } else {
                em.len() as u32
            });
            em.extend(block);
        }
        let ns = self.socs.len();
        let mut em2 = Vec::with_capacity(em2_forces.len() * ns);
        for &f in &em2_forces {
            for &s in &self.socs {
                em2.push(self.em2_rate(f, k, s).unwrap_or(f64::NAN));
            }
        }
        FlowStage {
            options,
            ice,
            em,
            em_index,
            offsets,
            em2,
            em2_forces,
        }
    }

    fn transitions<S: TransitionSink>(
        &self,
        stage: usize,
        data: &FlowStage,
        state: &State<'_>,
        sink: &mut S,
    ) {
        let x = state.continuous();
        let d = state.discrete();
        let (gear, on) = (d[0], d[1]);
        let h = self.demand.h_s;
        let c = &self.criterion;
        if stage % 2 == 0 {
            // Switch stage: choose the gear and engine state used in this sample.
            let lo = gear.saturating_sub(6);
            let hi = (gear + 2).min(u32::from(self.gears));
            for next_gear in lo..=hi {
                for next_on in 0..2_u32 {
                    let cost = (c.c3_engine_switch * f64::from(next_on.abs_diff(on))
                        + c.c4_gear_shift * f64::from(u8::from(next_gear != gear)))
                        * h;
                    sink.push(next_gear * 2 + next_on, x, &[next_gear, next_on], cost);
                }
            }
            return;
        }
        let k = stage / 2;
        let slot = (gear * 2 + on) as usize;
        let list = &data.options[slot];
        let (temp, soc) = (x[TEMP], x[SOC]);
        let penalty = self.soc_penalty(soc) * h;
        let grid = if self.use_tables {
            state.grid_index()
        } else {
            None
        };
        let mut next = [0.0; 2];
        for (n, o) in list.iter().enumerate() {
            let (fuel, coolant, soc_rate) = match grid {
                Some(idx) if o.omega > 0.0 => {
                    let (i, j) = (idx[TEMP], idx[SOC]);
                    let flat = data.offsets[slot] + n;
                    let [fuel, coolant, aux, _] = data.ice[flat * self.temps.len() + i];
                    let start = data.em_index[flat] as usize;
                    let em1 = if o.tau_ice.is_finite() {
                        data.em[start + j]
                    } else {
                        data.em[start + i * self.socs.len() + j]
                    };
                    let em2 = data.em2[usize::from(o.em2_index) * self.socs.len() + j];
                    (fuel, coolant, aux + em1 + em2)
                }
                _ => match self.flow(o, &data.em2_forces, k, temp, soc) {
                    Some(f) => (f.fuel_kg_s, f.coolant_rate_k_s, f.soc_rate),
                    None => continue,
                },
            };
            if !(fuel.is_finite() && soc_rate.is_finite() && coolant.is_finite()) {
                continue;
            }
            // The coolant grid spans the temperatures that matter; beyond its ends
            // the thermostat (top) or the ambient (bottom) holds T, so clamp.
            next[TEMP] =
                (temp + coolant * h).clamp(self.grids.coolant_min_c, self.grids.coolant_max_c);
            next[SOC] = soc + soc_rate * h;
            sink.push(o.id, &next, d, c.c1_fuel_per_kg * fuel * h + penalty);
        }
    }

    fn control_count(&self) -> u32 {
        // Upper bound of the ids one flow stage hands out (see `options`), so
        // that the solver can store the policy compactly.
        let g = &self.grids;
        let gears = u64::from(self.gears) + 1;
        let decoupled = gears * (1 + (g.series_speed_points * g.ice_torque_points) as u64);
        // Per EM2 force (the grid, zero and the neutral value): dragged, the
        // engine torques and the engine alone.
        let coupled = gears * (g.em2_force_points as u64 + 2) * (g.ice_torque_points as u64 + 2);
        let bound = decoupled + coupled + 2 * gears;
        u32::try_from(bound).unwrap_or(u32::MAX)
    }

    fn terminal_cost(&self, state: &State<'_>) -> f64 {
        let ds = state.continuous()[SOC] - self.criterion.soc_target();
        self.criterion.c5_terminal_soc * ds * ds
    }

    fn final_set(&self) -> FinalSet {
        let c = &self.criterion;
        FinalSet::unconstrained().with_window(
            SOC,
            c.soc_target() - c.final_soc_tolerance,
            c.soc_target() + c.final_soc_tolerance,
        )
    }
}

/// The generated maps of a plant, seen through [`PowertrainMaps`].
impl PowertrainMaps for capsimo_qsmodel::MapSet {
    fn has_em2(&self) -> bool {
        self.em2.is_some()
    }

    fn gears(&self) -> u8 {
        self.info.gears
    }

    // Temperatures and socs beyond a map's axis take the value at its end
    // (above its hottest temperature the thermostat holds the engine there).
    #[inline]
    fn ice(&self, omega_rad_s: f64, torque_nm: f64, temp_c: f64) -> Option<IcePoint> {
        let temp_c = clamp_to(&self.ice.map().axes()[1], temp_c);
        self.ice
            .eval(omega_rad_s, torque_nm, temp_c)
            .map(|o| IcePoint {
                fuel_kg_s: o.fuel_kg_s,
                coolant_rate_k_s: o.dtemp_k_per_s,
                aux_soc_rate: o.dsoc_aux_per_s,
            })
    }

    #[inline]
    fn ice_torque_bounds(&self, omega_rad_s: f64, temp_c: f64) -> Option<(f64, f64)> {
        let temp_c = clamp_to(&self.ice.map().axes()[1], temp_c);
        finite_pair(self.ice.torque_bounds(omega_rad_s, temp_c))
    }

    fn ice_speed_range(&self) -> (f64, f64) {
        let axis = &self.ice.map().axes()[0];
        (axis.start(), axis.stop())
    }

    // Below the map's lowest speed (an engine dragged at a low gearbox speed)
    // the soc rate is extrapolated linearly in speed from the two lowest speed
    // nodes: an electric machine's power τ·ω plus losses is close to linear in
    // ω at fixed torque. Torque bounds there are those of the lowest speed
    // (the constant-torque region).
    #[inline]
    fn em1(&self, omega_rad_s: f64, torque_nm: f64, soc: f64) -> Option<f64> {
        let soc = clamp_to(&self.em1.map().axes()[1], soc);
        let axis = &self.em1.map().axes()[0];
        if omega_rad_s >= axis.start() || axis.len() < 2 {
            return self.em1.eval(omega_rad_s, torque_nm, soc);
        }
        let (w0, w1) = (axis.start(), axis.start() + axis.step());
        let (r0, r1) = (
            self.em1.eval(w0, torque_nm, soc)?,
            self.em1.eval(w1, torque_nm, soc)?,
        );
        Some(r0 + (omega_rad_s.max(0.0) - w0) / (w1 - w0) * (r1 - r0))
    }

    #[inline]
    fn em1_torque_bounds(&self, omega_rad_s: f64, soc: f64) -> Option<(f64, f64)> {
        let omega_rad_s = omega_rad_s.max(self.em1.map().axes()[0].start());
        finite_pair(
            self.em1
                .torque_bounds(omega_rad_s, clamp_to(&self.em1.map().axes()[1], soc)),
        )
    }

    #[inline]
    fn trn(&self, gear: u8, v_mps: f64, force_n: f64) -> Option<(f64, f64)> {
        // Below the map's lowest speed (launch) the torque is that of its
        // lowest speed and the shaft speed scales with v (a locked gear).
        let axis = &self.trn.map().axes()[1];
        let at = clamp_to(axis, v_mps);
        let scale = if v_mps < at && at > 0.0 {
            v_mps.max(0.0) / at
        } else {
            1.0
        };
        self.trn
            .eval(gear, at, force_n)
            .map(|o| (o.omega_s_rad_s * scale, o.tau_s_nm))
    }

    #[inline]
    fn trn_force_bounds(&self, gear: u8, v_mps: f64) -> Option<(f64, f64)> {
        finite_pair(
            self.trn
                .force_bounds(gear, clamp_to(&self.trn.map().axes()[1], v_mps)),
        )
    }

    #[inline]
    fn em2(&self, v_mps: f64, force_n: f64, soc: f64) -> Option<f64> {
        let em2 = self.em2.as_ref()?;
        let axes = em2.map().axes();
        em2.eval(clamp_to(&axes[0], v_mps), force_n, clamp_to(&axes[1], soc))
    }

    #[inline]
    fn em2_force_bounds(&self, v_mps: f64, soc: f64) -> Option<(f64, f64)> {
        let em2 = self.em2.as_ref()?;
        let axes = em2.map().axes();
        finite_pair(em2.force_bounds(clamp_to(&axes[0], v_mps), clamp_to(&axes[1], soc)))
    }

    fn engine_off_coolant_rate(&self, temp_c: f64) -> f64 {
        self.engine_off
            .dtemp_k_per_s(clamp_to(self.engine_off.cooling.axis(), temp_c))
    }

    fn aux_soc_rate(&self, soc: f64) -> f64 {
        self.engine_off
            .aux
            .eval(clamp_to(self.engine_off.aux.axis(), soc))[0]
    }
}

fn clamp_to(axis: &capsimo_qsmodel::Axis, x: f64) -> f64 {
    x.clamp(axis.start(), axis.stop())
}

fn finite_pair((lo, hi): (f64, f64)) -> Option<(f64, f64)> {
    (lo.is_finite() && hi.is_finite() && lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use capsimo_dp::{ForwardMode, Point, Solver};

    /// Closed-form QS maps of a small parallel/series-parallel car.
    pub(crate) struct AnalyticMaps {
        pub em2: bool,
    }

    const R_W: f64 = 0.3;
    const RATIOS: [f64; 3] = [12.0, 7.0, 4.5];
    const ETA_TRN: f64 = 0.95;
    const E_BATT_J: f64 = 1.5e3 * 3600.0;
    const LHV: f64 = 43e6;

    fn drag(omega: f64, temp: f64) -> f64 {
        -(8.0 + 0.02 * omega) * (1.0 + 0.01 * (90.0 - temp).max(0.0))
    }

    impl PowertrainMaps for AnalyticMaps {
        fn has_em2(&self) -> bool {
            self.em2
        }
        fn gears(&self) -> u8 {
            RATIOS.len() as u8
        }
        fn ice(&self, omega: f64, tau: f64, temp: f64) -> Option<IcePoint> {
            let (lo, hi) = self.ice_torque_bounds(omega, temp)?;
            if tau < lo - 1e-9 || tau > hi + 1e-9 {
                return None;
            }
            // Willans: fuel power = (τ − drag)·ω / e, and an idle offset.
            let fuel_power = ((tau - drag(omega, temp)) * omega / 0.4 + 2000.0)
                * f64::from(u8::from(tau > lo + 1e-9));
            let fuel = fuel_power / LHV;
            Some(IcePoint {
                fuel_kg_s: fuel,
                coolant_rate_k_s: 0.3 * fuel_power / 1.0e5 - (temp - 20.0) * 1e-4,
                aux_soc_rate: -400.0 / E_BATT_J,
            })
        }
        fn ice_torque_bounds(&self, omega: f64, temp: f64) -> Option<(f64, f64)> {
            let (lo, hi) = self.ice_speed_range();
            (omega >= lo - 1e-9 && omega <= hi + 1e-9)
                .then(|| (drag(omega, temp), 140.0 - 0.05 * (omega - 300.0).abs()))
        }
        fn ice_speed_range(&self) -> (f64, f64) {
            (80.0, 600.0)
        }
        fn em1(&self, omega: f64, tau: f64, soc: f64) -> Option<f64> {
            let (lo, hi) = self.em1_torque_bounds(omega, soc)?;
            if tau < lo - 1e-9 || tau > hi + 1e-9 {
                return None;
            }
            let p_mech = tau * omega;
            let p_elec =
                p_mech + 0.004 * tau * tau * omega.max(1.0) / 10.0 + 150.0 + 0.05 * p_mech.abs();
            Some(-p_elec / E_BATT_J * (1.0 + 0.1 * (0.5 - soc)))
        }
        fn em1_torque_bounds(&self, omega: f64, _soc: f64) -> Option<(f64, f64)> {
            let t = (20_000.0 / omega.max(1.0)).min(100.0);
            Some((-t, t))
        }
        fn trn(&self, gear: u8, v: f64, f: f64) -> Option<(f64, f64)> {
            let i = *RATIOS.get(usize::from(gear).checked_sub(1)?)?;
            let (lo, hi) = self.trn_force_bounds(gear, v)?;
            if f < lo - 1e-9 || f > hi + 1e-9 {
                return None;
            }
            let omega = v * i / R_W;
            let tau = if f >= 0.0 {
                f * R_W / (i * ETA_TRN)
            } else {
                f * R_W * ETA_TRN / i
            } + 1.0;
            Some((omega, tau))
        }
        fn trn_force_bounds(&self, gear: u8, _v: f64) -> Option<(f64, f64)> {
            let i = *RATIOS.get(usize::from(gear).checked_sub(1)?)?;
            Some((-250.0 * i / R_W, 240.0 * i / R_W))
        }
        fn em2(&self, v: f64, f: f64, soc: f64) -> Option<f64> {
            let (lo, hi) = self.em2_force_bounds(v, soc)?;
            if f < lo - 1e-9 || f > hi + 1e-9 {
                return None;
            }
            let p = f * v;
            Some(-(if p > 0.0 { p / 0.9 } else { p * 0.9 }) / E_BATT_J)
        }
        fn em2_force_bounds(&self, v: f64, _soc: f64) -> Option<(f64, f64)> {
            let f = (30_000.0 / v.max(1.0)).min(3000.0);
            self.em2.then_some((-f, f))
        }
        fn engine_off_coolant_rate(&self, temp: f64) -> f64 {
            -(temp - 20.0) * 1e-4
        }
        fn aux_soc_rate(&self, _soc: f64) -> f64 {
            -400.0 / E_BATT_J
        }
    }

    /// A short urban trip: accelerate, cruise, brake, stand.
    pub(crate) fn demand() -> Demand {
        let mut v = Vec::new();
        let mut f = Vec::new();
        let mass = 1400.0;
        let mut speed: f64 = 0.0;
        for k in 0..60 {
            let a = match k {
                0..=2 => 0.0,
                3..=14 => 1.0,
                15..=39 => 0.0,
                40..=51 => -1.0,
                _ => 0.0,
            };
            let next = (speed + a).max(0.0);
            let mean = 0.5 * (speed + next);
            v.push(mean);
            f.push(if mean > 0.0 {
                mass * a + 150.0 + 0.4 * mean * mean
            } else {
                0.0
            });
            speed = next;
        }
        Demand {
            v_mps: v,
            f_n: f,
            h_s: 1.0,
        }
    }

    fn grids() -> DpGrids {
        DpGrids {
            soc_min: 0.4,
            soc_max: 0.6,
            soc_points: 41,
            coolant_min_c: 20.0,
            coolant_max_c: 100.0,
            coolant_points: 5,
            ice_torque_points: 9,
            em2_force_points: 9,
            series_speed_points: 4,
            memory_limit_gib: 2.0,
        }
    }

    fn criterion() -> Criterion {
        Criterion {
            final_soc_tolerance: 0.01,
            ..Criterion::default()
        }
    }

    struct Recorder(Vec<(u32, Vec<f64>, Vec<u32>, f64)>);
    impl TransitionSink for Recorder {
        fn push(
            &mut self,
            control: u32,
            next_continuous: &[f64],
            next_discrete: &[u32],
            cost: f64,
        ) {
            self.0.push((
                control,
                next_continuous.to_vec(),
                next_discrete.to_vec(),
                cost,
            ));
        }
    }

    #[test]
    fn decoded_flows_close_both_power_balances() {
        for em2 in [false, true] {
            let maps = AnalyticMaps { em2 };
            let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
            let mut checked = 0;
            for k in [1, 5, 20, 45, 55] {
                let data = p.prepare_stage(2 * k + 1);
                for gear in 0..=3_u32 {
                    for on in 0..2_u32 {
                        let state_values = [60.0, 0.47];
                        let disc = [gear, on];
                        let state = State::new(&state_values, &disc);
                        let mut rec = Recorder(Vec::new());
                        p.transitions(2 * k + 1, &data, &state, &mut rec);
                        for (id, next, nd, cost) in rec.0 {
                            assert_eq!(nd, disc);
                            let flow = p.decode(k, &state, id).unwrap();
                            let d = &p.demand;
                            // eq. 3: τ_ICE + τ_EM1 = τ_s, F_EM2 + F_trn + F_brk = F_veh
                            assert!((flow.tau_ice + flow.tau_em1 - flow.tau_s).abs() < 1e-9);
                            let wheel = flow.f_em2 + flow.f_trn + flow.f_brk;
                            if d.v_mps[k] >= STANDSTILL_MPS {
                                assert!(
                                    (wheel - d.f_n[k]).abs() < 1e-6,
                                    "k {k} gear {gear} on {on}: {wheel} vs {}",
                                    d.f_n[k]
                                );
                            }
                            assert!(flow.f_brk <= 1e-12);
                            if !em2 {
                                assert_eq!(flow.f_em2, 0.0);
                            }
                            if on == 0 {
                                assert_eq!(flow.fuel_kg_s, 0.0);
                            }
                            assert!((next[1] - (0.47 + flow.soc_rate)).abs() < 1e-12);
                            assert!((cost - 1000.0 * flow.fuel_kg_s).abs() < 1e-12);
                            checked += 1;
                        }
                    }
                }
            }
            assert!(checked > 100, "{checked}");
        }
    }

    #[test]
    fn the_mild_car_cannot_drive_in_neutral_and_the_combined_car_can() {
        let k = 20; // cruising
        for (em2, expect) in [(false, 0), (true, 1)] {
            let maps = AnalyticMaps { em2 };
            let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
            let data = p.prepare_stage(2 * k + 1);
            let mut rec = Recorder(Vec::new());
            p.transitions(
                2 * k + 1,
                &data,
                &State::new(&[60.0, 0.5], &[0, 0]),
                &mut rec,
            );
            assert_eq!(rec.0.len(), expect);
        }
    }

    #[test]
    fn switch_stage_limits_upshifts_to_two_gears_and_charges_switches() {
        let maps = AnalyticMaps { em2: true };
        let crit = Criterion {
            c3_engine_switch: 2.0,
            c4_gear_shift: 0.5,
            ..criterion()
        };
        let p = HevProblem::new(&maps, demand(), crit, grids()).unwrap();
        let mut rec = Recorder(Vec::new());
        p.transitions(
            0,
            &FlowStage::default(),
            &State::new(&[60.0, 0.5], &[0, 0]),
            &mut rec,
        );
        let gears: std::collections::BTreeSet<u32> = rec.0.iter().map(|r| r.2[0]).collect();
        assert_eq!(gears.into_iter().collect::<Vec<_>>(), [0, 1, 2]);
        for (_, next, nd, cost) in &rec.0 {
            assert_eq!(next, &vec![60.0, 0.5]);
            let expected = 2.0 * f64::from(nd[1]) + 0.5 * f64::from(u8::from(nd[0] != 0));
            assert_eq!(*cost, expected);
        }
    }

    /// A rule-based controller on the same QS problem: engine on whenever
    /// moving, gear by speed, least fuel among options that keep soc near 0.5.
    fn rule_based_cost(p: &HevProblem<'_, AnalyticMaps>) -> Option<(f64, f64)> {
        let mut x = [60.0, 0.5];
        let (mut gear, mut on) = (0_u32, 0_u32);
        let mut cost = 0.0;
        let c = *p.criterion();
        for k in 0..p.samples() {
            let v = p.demand.v_mps[k];
            let want_gear = if v < STANDSTILL_MPS {
                0
            } else if v < 4.0 {
                1
            } else if v < 9.0 {
                2
            } else {
                3
            };
            let want_gear = want_gear.min(gear + 2);
            let want_on = u32::from(v >= STANDSTILL_MPS);
            cost += c.c3_engine_switch * f64::from(want_on.abs_diff(on))
                + c.c4_gear_shift * f64::from(u8::from(want_gear != gear));
            gear = want_gear;
            on = want_on;
            let data = p.prepare_stage(2 * k + 1);
            let mut rec = Recorder(Vec::new());
            p.transitions(2 * k + 1, &data, &State::new(&x, &[gear, on]), &mut rec);
            // Charge-sustaining rule: prefer the option whose soc change pulls toward 0.5.
            let best = rec.0.iter().min_by(|a, b| {
                let score = |r: &(u32, Vec<f64>, Vec<u32>, f64)| r.3 + 1e4 * (r.1[1] - 0.5).powi(2);
                score(a).total_cmp(&score(b))
            })?;
            cost += best.3;
            x = [best.1[0], best.1[1]];
        }
        let ds = x[1] - 0.5;
        Some((cost + c.c5_terminal_soc * ds * ds, x[1]))
    }

    #[test]
    fn dp_is_never_worse_than_a_rule_based_controller_on_the_same_qs_model() {
        for em2 in [false, true] {
            let maps = AnalyticMaps { em2 };
            let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
            let solver = Solver::builder()
                .forward(ForwardMode::Reoptimize)
                .build()
                .unwrap();
            let (_, traj) = solver
                .solve(&p, &Point::new(vec![60.0, 0.5], vec![0, 0]))
                .unwrap();
            assert!(
                traj.final_violations.is_empty(),
                "{:?}",
                traj.final_violations
            );
            let (rule_cost, rule_soc) = rule_based_cost(&p).unwrap();
            let dp_cost = traj.total_cost;
            assert!(
                dp_cost <= rule_cost + 1e-9,
                "em2 {em2}: DP {dp_cost} vs rule {rule_cost} (soc {rule_soc})"
            );
        }
    }

    #[test]
    fn predicted_and_realised_costs_converge_as_the_soc_grid_is_refined() {
        let maps = AnalyticMaps { em2: true };
        let mut gaps = Vec::new();
        // Grids 4x apart: the gap is not monotone between close grids (the
        // optimum switches between engine-on and electric endings).
        for soc_points in [41, 161, 641] {
            let p = HevProblem::new(
                &maps,
                demand(),
                criterion(),
                DpGrids {
                    soc_points,
                    ..grids()
                },
            )
            .unwrap();
            let solver = Solver::builder()
                .forward(ForwardMode::Reoptimize)
                .build()
                .unwrap();
            let (_, traj) = solver
                .solve(&p, &Point::new(vec![60.0, 0.5], vec![0, 0]))
                .unwrap();
            gaps.push((traj.predicted_cost - traj.total_cost).abs() / traj.total_cost);
        }
        eprintln!("relative gaps predicted vs realised: {gaps:?}");
        assert!(
            gaps[2] < gaps[0] && gaps[2] < gaps[1] && gaps[2] < 0.01,
            "{gaps:?}"
        );
    }

    #[test]
    fn every_running_in_gear_list_offers_the_engine_alone() {
        // τ_EM1 = 0 exactly, not a grid torque next to it (EM1's losses jump
        // at small torques: inverter gating).
        let maps = AnalyticMaps { em2: true };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let mut checked = 0;
        for k in (0..p.samples())
            .filter(|&k| p.demand.f_n[k] > 0.0 && p.demand.v_mps[k] >= STANDSTILL_MPS)
        {
            let (lists, _) = p.options(k);
            for gear in 1..=p.gears {
                let running = &lists[usize::from(gear) * 2 + 1];
                for o in running.iter().filter(|o| o.tau_s > 0.0) {
                    let (_, tmax) = maps
                        .ice_torque_bounds(o.omega, p.grids.coolant_max_c)
                        .unwrap();
                    if o.tau_s < tmax {
                        let alone = running
                            .iter()
                            .any(|a| a.f_em2 == o.f_em2 && a.tau_ice == a.tau_s);
                        assert!(
                            alone,
                            "sample {k}, gear {gear}, F_EM2 {}: no engine-alone option",
                            o.f_em2
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn below_the_engine_speed_a_stopped_engine_is_dragged_and_a_slipping_clutch_does_not_brake() {
        let maps = AnalyticMaps { em2: false };
        let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
        let (w_lo, _) = maps.ice_speed_range();
        let (mut braking, mut driving) = (0, 0);
        for k in (0..p.samples()).filter(|&k| p.demand.v_mps[k] >= STANDSTILL_MPS) {
            let (lists, _) = p.options(k);
            let w_trn = p.demand.v_mps[k] * RATIOS[0] / R_W;
            if w_trn >= w_lo {
                continue;
            }
            let stopped = &lists[2];
            let running = &lists[3];
            assert!(
                stopped.iter().all(|o| (o.omega - w_trn).abs() < 1e-9),
                "sample {k}: a stopped engine turns with the gearbox"
            );
            assert!(
                running.iter().all(|o| o.omega == w_lo),
                "sample {k}: a running engine turns at its lowest speed"
            );
            if p.demand.f_n[k] < 0.0 {
                // Braking: no option passes a negative torque through the slipping clutch.
                assert!(
                    running.iter().all(|o| o.tau_s == 0.0
                        && o.f_trn == 0.0
                        && o.f_brk <= p.demand.f_n[k] + 1e-9),
                    "sample {k}"
                );
                braking += 1;
            } else {
                assert!(
                    running.iter().all(|o| o.tau_s > 0.0),
                    "sample {k}: launch through the slipping clutch"
                );
                driving += 1;
            }
        }
        assert!(
            braking > 0 && driving > 0,
            "braking {braking}, driving {driving} samples below the engine speed"
        );
    }

    #[test]
    fn stage_tables_agree_with_direct_map_evaluation() {
        for em2 in [false, true] {
            let maps = AnalyticMaps { em2 };
            let solver = Solver::builder().build().unwrap();
            let mut p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
            let fast = solver.backward(&p).unwrap();
            p.use_tables = false;
            let direct = solver.backward(&p).unwrap();
            for k in 0..p.stages() {
                let (a, b) = (fast.cost_to_go(k).unwrap(), direct.cost_to_go(k).unwrap());
                for (x, y) in a.iter().zip(b) {
                    assert!(
                        x == y || (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                        "stage {k}: {x} vs {y}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_combined_car_needs_less_fuel_than_the_mild_one() {
        let mut fuel = Vec::new();
        for em2 in [false, true] {
            let maps = AnalyticMaps { em2 };
            let p = HevProblem::new(&maps, demand(), criterion(), grids()).unwrap();
            let solver = Solver::builder()
                .forward(ForwardMode::Reoptimize)
                .build()
                .unwrap();
            let (_, traj) = solver
                .solve(&p, &Point::new(vec![60.0, 0.5], vec![0, 0]))
                .unwrap();
            let mut grams = 0.0;
            for k in 0..p.samples() {
                let s = &traj.states[2 * k + 1];
                grams += 1000.0
                    * p.decode(k, &s.as_state(), traj.controls[2 * k + 1])
                        .unwrap()
                        .fuel_kg_s;
            }
            fuel.push(grams);
        }
        assert!(
            fuel[1] < fuel[0],
            "combined {} g vs mild {} g",
            fuel[1],
            fuel[0]
        );
    }
}
