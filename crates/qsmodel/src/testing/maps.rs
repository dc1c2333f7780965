//! Closed-form QS maps of a small parallel / series-parallel car: a
//! [`PowertrainMaps`] whose every lookup is a formula, for testing the QS
//! model and the DP problem without generating maps.

use crate::powertrain::{IcePoint, PowertrainMaps, absent};

/// Wheel radius of [`AnalyticMaps`], m.
pub const ANALYTIC_WHEEL_RADIUS_M: f64 = 0.3;
/// Overall ratios of gears 1..=3 of [`AnalyticMaps`].
pub const ANALYTIC_RATIOS: [f64; 3] = [12.0, 7.0, 4.5];
const ETA_TRN: f64 = 0.95;
/// Battery energy, J.
const E_BATT_J: f64 = 1.5e3 * 3600.0;
/// Fuel lower heating value, J/kg.
const LHV: f64 = 43e6;

/// Closed-form maps: a Willans engine with a temperature-dependent drag,
/// electric machines with quadratic losses, a three-speed transmission.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AnalyticMaps {
    /// Whether the car has an EM2 on the rear axle (combined) or not (mild).
    pub em2: bool,
}

fn drag(omega: f64, temp: f64) -> f64 {
    -(8.0 + 0.02 * omega) * (1.0 + 0.01 * (90.0 - temp).max(0.0))
}

impl PowertrainMaps for AnalyticMaps {
    fn parts(&self) -> capsimo_plant::Parts {
        capsimo_plant::Parts {
            em2: self.em2,
            ..capsimo_plant::Parts::HYBRID
        }
    }
    fn gears(&self) -> u8 {
        ANALYTIC_RATIOS.len() as u8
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
            aux_power_w: 0.0, // no `f_bat`: eq. 4
            // NOx per fuel rises with load (as in real engines, so that
            // weighing NOx trades fuel for NOx); HC and CO per fuel constant.
            engine_out_kg_s: [
                (5.0 + 20.0 * (tau / 140.0).clamp(0.0, 1.0)) * 1e-3 * fuel,
                8.0e-3 * fuel,
                80.0e-3 * fuel,
            ],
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
        let i = *ANALYTIC_RATIOS.get(usize::from(gear).checked_sub(1)?)?;
        let (lo, hi) = self.trn_force_bounds(gear, v)?;
        if f < lo - 1e-9 || f > hi + 1e-9 {
            return None;
        }
        let omega = v * i / ANALYTIC_WHEEL_RADIUS_M;
        let tau = if f >= 0.0 {
            f * ANALYTIC_WHEEL_RADIUS_M / (i * ETA_TRN)
        } else {
            f * ANALYTIC_WHEEL_RADIUS_M * ETA_TRN / i
        } + 1.0;
        Some((omega, tau))
    }
    fn trn_force_bounds(&self, gear: u8, _v: f64) -> Option<(f64, f64)> {
        let i = *ANALYTIC_RATIOS.get(usize::from(gear).checked_sub(1)?)?;
        Some((
            -250.0 * i / ANALYTIC_WHEEL_RADIUS_M,
            240.0 * i / ANALYTIC_WHEEL_RADIUS_M,
        ))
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

/// [`AnalyticMaps`] with some parts taken away: a conventional car (no EM1,
/// EM2 or battery), or a series car (no gearbox), for testing the DP of
/// every topology. A missing part answers as
/// [`absent`](crate::powertrain::absent) says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticTopology {
    /// The parts the car has.
    pub parts: capsimo_plant::Parts,
    /// Whether it has the three-speed gearbox (`false`: gears = 0, a fixed
    /// reduction; EM2 drives the wheels).
    pub gearbox: bool,
}

impl AnalyticTopology {
    /// The conventional car (with or without stop/start).
    pub fn conventional(stop_start: bool) -> Self {
        AnalyticTopology {
            parts: capsimo_plant::Parts::conventional(stop_start),
            gearbox: true,
        }
    }

    /// The series car: engine and EM1 as its generator, EM2 at the wheels,
    /// no gearbox.
    pub fn series() -> Self {
        AnalyticTopology {
            parts: capsimo_plant::Parts::HYBRID,
            gearbox: false,
        }
    }

    fn full(&self) -> AnalyticMaps {
        AnalyticMaps {
            em2: self.parts.em2,
        }
    }
}

impl PowertrainMaps for AnalyticTopology {
    fn parts(&self) -> capsimo_plant::Parts {
        self.parts
    }
    fn gears(&self) -> u8 {
        if self.gearbox { self.full().gears() } else { 0 }
    }
    fn ice(&self, omega: f64, tau: f64, temp: f64) -> Option<IcePoint> {
        let p = self.full().ice(omega, tau, temp)?;
        Some(IcePoint {
            aux_soc_rate: if self.parts.battery {
                p.aux_soc_rate
            } else {
                absent::AUX_SOC_RATE
            },
            ..p
        })
    }
    fn ice_torque_bounds(&self, omega: f64, temp: f64) -> Option<(f64, f64)> {
        self.full().ice_torque_bounds(omega, temp)
    }
    fn ice_speed_range(&self) -> (f64, f64) {
        self.full().ice_speed_range()
    }
    fn em1(&self, omega: f64, tau: f64, soc: f64) -> Option<f64> {
        if self.parts.em1 {
            self.full().em1(omega, tau, soc)
        } else {
            absent::em1_soc_rate(tau)
        }
    }
    fn em1_torque_bounds(&self, omega: f64, soc: f64) -> Option<(f64, f64)> {
        if self.parts.em1 {
            self.full().em1_torque_bounds(omega, soc)
        } else {
            Some(absent::EM1_TORQUE_BOUNDS)
        }
    }
    fn trn(&self, gear: u8, v: f64, f: f64) -> Option<(f64, f64)> {
        self.gearbox.then(|| self.full().trn(gear, v, f))?
    }
    fn trn_force_bounds(&self, gear: u8, v: f64) -> Option<(f64, f64)> {
        self.gearbox
            .then(|| self.full().trn_force_bounds(gear, v))?
    }
    fn em2(&self, v: f64, f: f64, soc: f64) -> Option<f64> {
        self.full().em2(v, f, soc)
    }
    fn em2_force_bounds(&self, v: f64, soc: f64) -> Option<(f64, f64)> {
        self.full().em2_force_bounds(v, soc)
    }
    fn engine_off_coolant_rate(&self, temp: f64) -> f64 {
        self.full().engine_off_coolant_rate(temp)
    }
    fn aux_soc_rate(&self, soc: f64) -> f64 {
        if self.parts.battery {
            self.full().aux_soc_rate(soc)
        } else {
            absent::AUX_SOC_RATE
        }
    }
}
