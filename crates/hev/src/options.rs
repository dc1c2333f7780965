//! The candidate operating points of a flow stage: for each gear and engine
//! state, the gridded continuous controls (engine torque, EM2 force, series
//! shaft speed) turned into [`OperatingPoint`]s by the QS model.

use capsimo_qsmodel::{OperatingPoint, PowertrainMaps, QsModel, SampleDemand};

use crate::settings::DpSettings;

/// One candidate operating point of a flow stage for a given gear and engine
/// state, before the state-dependent maps are applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FlowOption {
    /// Control id (unique within the stage).
    pub id: u32,
    /// Index into the stage's EM2 force values (for the EM2 table).
    pub em2_index: u16,
    /// Speeds, torques and forces.
    pub point: OperatingPoint,
}

/// The options of one flow stage.
pub(crate) struct StageOptions {
    /// `lists[gear * 2 + on]`.
    pub lists: Vec<Vec<FlowOption>>,
    /// EM2 force values of this stage, N.
    pub em2_forces: Vec<f64>,
}

/// Builds the options of the flow stage of one sample with demand `d`.
pub(crate) fn stage_options<M: PowertrainMaps>(
    qs: &QsModel<'_, M>,
    settings: &DpSettings,
    d: &SampleDemand,
) -> StageOptions {
    let m = qs.maps();
    let gears = m.gears();
    let standstill = d.standstill();
    let mut lists = vec![Vec::new(); (usize::from(gears) + 1) * 2];
    let mut next_id = 0_u32;
    let mut push = |list: &mut Vec<FlowOption>, em2_index: usize, point: OperatingPoint| {
        list.push(FlowOption {
            id: next_id,
            em2_index: em2_index as u16,
            point,
        });
        next_id += 1;
    };
    let em2_forces = em2_forces(qs, settings, d);
    let neutral_em2_index = em2_forces.len() - 1;
    // Neutral / standstill: the wheels and the engine side are decoupled.
    let f_veh = d.f_veh_n;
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
        (0..=gears).collect()
    } else {
        vec![0]
    };
    // Without stop/start the engine cannot stop: at standstill and in
    // neutral it idles (or runs), in gear it may still cut fuel (dragged).
    let can_stop = m.parts().stop_start;
    if f_em2.is_finite() {
        let stopped = OperatingPoint {
            omega_s_rad_s: 0.0,
            tau_s_nm: 0.0,
            tau_ice_nm: f64::NAN,
            f_em2_n: f_em2,
            f_trn_n: 0.0,
            f_brk_n: f_brk,
        };
        let series = series_points(qs, settings, &stopped);
        for &gear in &decoupled_gears {
            let off = usize::from(gear) * 2;
            if can_stop {
                push(&mut lists[off], em2_index, stopped);
            }
            for &point in &series {
                push(&mut lists[off + 1], em2_index, point);
            }
        }
    }
    // Braking on the friction brakes alone, in neutral: the way to slow
    // down when the battery must not take more charge (every other braking
    // option of a combined car regenerates).
    let idle_em2 = em2_forces.iter().position(|&f| f == 0.0);
    if let (false, true, Some(zero)) = (
        standstill,
        can_stop && m.has_em2() && f_veh < 0.0 && f_em2 != 0.0,
        idle_em2,
    ) {
        let friction = OperatingPoint {
            omega_s_rad_s: 0.0,
            tau_s_nm: 0.0,
            tau_ice_nm: f64::NAN,
            f_em2_n: 0.0,
            f_trn_n: 0.0,
            f_brk_n: f_veh,
        };
        push(&mut lists[0], zero, friction);
    }
    if !standstill {
        let with_em2 = if m.has_em2() { neutral_em2_index } else { 1 };
        for gear in 1..=gears {
            let off = usize::from(gear) * 2;
            for (fi, &f_em2) in em2_forces.iter().enumerate().take(with_em2) {
                let Some((dragged, running)) = qs.in_gear(gear, d, f_em2) else {
                    continue;
                };
                push(&mut lists[off], fi, dragged);
                let slipping = dragged.omega_s_rad_s < running.omega_s_rad_s;
                for point in running_in_gear(qs, settings, &running, slipping) {
                    push(&mut lists[off + 1], fi, point);
                }
            }
        }
    }
    StageOptions { lists, em2_forces }
}

/// The EM2 force values of a stage, N: a single zero for the mild plant or at
/// standstill; else the grid between what EM2 can do and what the wheels
/// need, zero (EM2 idle), and last the neutral value.
fn em2_forces<M: PowertrainMaps>(
    qs: &QsModel<'_, M>,
    settings: &DpSettings,
    d: &SampleDemand,
) -> Vec<f64> {
    let m = qs.maps();
    let (v, f_veh) = (d.v_mps, d.f_veh_n);
    if !m.has_em2() || d.standstill() {
        return vec![0.0];
    }
    let mid_soc = 0.5 * (settings.soc_min + settings.soc_max);
    let Some((lo, hi)) = m.em2_force_bounds(v, mid_soc) else {
        return vec![0.0];
    };
    let trn_max = (1..=m.gears())
        .filter_map(|gear| m.trn_force_bounds(gear, v))
        .map(|b| b.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let lo = lo.max(f_veh.min(0.0)).max(if trn_max.is_finite() {
        f_veh - trn_max
    } else {
        lo
    });
    let hi = hi.min(f_veh.max(0.0));
    let mut values = linspace(lo.min(hi), hi.max(lo), settings.em2_force_points);
    // EM2 idle exactly (its inverter gated off): the maps are sharp there.
    if lo < 0.0 && hi > 0.0 && !values.contains(&0.0) {
        values.push(0.0);
    }
    // Neutral needs exactly F_veh (driving) or full regeneration (braking).
    let neutral = if f_veh > 0.0 { f_veh } else { f_veh.max(lo) };
    values.push(neutral);
    values
}

/// Series mode: the decoupled engine drives EM1 at a chosen speed and
/// torque. Without EM1 nothing takes its torque: it idles (its lowest
/// speed, no torque).
fn series_points<M: PowertrainMaps>(
    qs: &QsModel<'_, M>,
    settings: &DpSettings,
    stopped: &OperatingPoint,
) -> Vec<OperatingPoint> {
    let m = qs.maps();
    let (w_lo, w_hi) = m.ice_speed_range();
    if !m.parts().em1 {
        return vec![OperatingPoint {
            omega_s_rad_s: w_lo,
            tau_ice_nm: 0.0,
            ..*stopped
        }];
    }
    // A parallel car generates in series mode at low vehicle speeds, where
    // the lower half of the engine's speed range serves; a series car's
    // engine does nothing else, up to its full power at its highest speeds.
    let top = if m.gears() == 0 {
        w_hi
    } else {
        (w_lo + 0.5 * (w_hi - w_lo)).min(w_hi)
    };
    let mut points = Vec::new();
    for omega in linspace(w_lo, top, settings.series_speed_points) {
        if let Some((_, tmax)) = m.ice_torque_bounds(omega, settings.coolant_max_c) {
            for tau in linspace(0.0, tmax, settings.ice_torque_points) {
                points.push(OperatingPoint {
                    omega_s_rad_s: omega,
                    tau_ice_nm: tau,
                    ..*stopped
                });
            }
        }
    }
    points
}

/// A running engine in gear: the gridded engine torques and the engine
/// alone. Without EM1 only the engine alone: it gives the shaft torque,
/// whatever it is (down to its drag, where the maps say at each
/// temperature); launching on a `slipping` clutch it may rev above its
/// lowest speed to give a torque it cannot give there.
fn running_in_gear<M: PowertrainMaps>(
    qs: &QsModel<'_, M>,
    settings: &DpSettings,
    running: &OperatingPoint,
    slipping: bool,
) -> Vec<OperatingPoint> {
    let (omega, tau_s) = (running.omega_s_rad_s, running.tau_s_nm);
    let Some((_, tmax)) = qs.maps().ice_torque_bounds(omega, settings.coolant_max_c) else {
        return Vec::new();
    };
    if !qs.maps().parts().em1 {
        let alone = OperatingPoint {
            tau_ice_nm: tau_s,
            ..*running
        };
        return if tau_s <= tmax {
            vec![alone]
        } else if slipping {
            launch_speeds(qs, settings, tau_s)
                .into_iter()
                .map(|w| OperatingPoint {
                    omega_s_rad_s: w,
                    ..alone
                })
                .collect()
        } else {
            Vec::new()
        };
    }
    let taus = linspace(0.0, tmax, settings.ice_torque_points);
    // The engine alone (EM1 idle, τ_EM1 = 0 exactly): between two grid
    // torques EM1 would run at a small torque, where its losses jump
    // (inverter gating) and interpolate poorly.
    let alone = (tau_s > 0.0 && tau_s < tmax && !taus.contains(&tau_s)).then_some(tau_s);
    taus.into_iter()
        .chain(alone)
        .map(|tau| OperatingPoint {
            tau_ice_nm: tau,
            ..*running
        })
        .collect()
}

/// The engine speeds (rad/s) of a launch on a slipping clutch that must give
/// the shaft torque `tau_s` (N·m): the lowest speed of the ICE map's lower
/// half whose full-load torque reaches it hot, and the lowest cold (a cold
/// engine's friction takes more); none when no speed does.
fn launch_speeds<M: PowertrainMaps>(
    qs: &QsModel<'_, M>,
    settings: &DpSettings,
    tau_s: f64,
) -> Vec<f64> {
    let m = qs.maps();
    let (w_lo, w_hi) = m.ice_speed_range();
    let speeds = linspace(w_lo, w_lo + 0.5 * (w_hi - w_lo), 24);
    let lowest = |temp_c: f64| {
        speeds.iter().copied().find(|&w| {
            m.ice_torque_bounds(w, temp_c)
                .is_some_and(|(_, hi)| hi >= tau_s)
        })
    };
    let mut out: Vec<f64> = [settings.coolant_max_c, settings.coolant_min_c]
        .into_iter()
        .filter_map(lowest)
        .collect();
    out.dedup();
    out
}

/// `n` evenly spaced values from `lo` to `hi` (just `lo` when `n ≤ 1` or the
/// range is empty).
pub(crate) fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n <= 1 || hi <= lo {
        return vec![lo];
    }
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Upper bound of the ids one flow stage hands out (see [`stage_options`]),
/// so that the solver can store the policy compactly.
pub(crate) fn control_count(settings: &DpSettings, gears: u8) -> u32 {
    let g = settings;
    let gears = u64::from(gears) + 1;
    let decoupled = gears * (1 + (g.series_speed_points * g.ice_torque_points) as u64);
    // Per EM2 force (the grid, zero and the neutral value): dragged, the
    // engine torques and the engine alone.
    let coupled = gears * (g.em2_force_points as u64 + 2) * (g.ice_torque_points as u64 + 2);
    let bound = decoupled + coupled + 2 * gears;
    u32::try_from(bound).unwrap_or(u32::MAX)
}
