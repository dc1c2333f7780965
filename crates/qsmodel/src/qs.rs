//! The quasi-static model of paper eqs. (3)–(4) on top of the maps.
//!
//! Given the demand of a sample (`v_veh`, `F_veh`), the continuous states
//! (`T`, `soc`) and a control (engine on/off, gear, engine torque, EM2 force,
//! and the shaft speed in neutral), [`QsModel::evaluate`] closes the power
//! balances
//! `τ_ICE + τ_EM1 = τ_s` and `F_EM2 + F_trn + F_brk = F_veh` and returns the
//! fuel flow, `d soc/dt = soċ_aux + soċ_EM1 + soċ_EM2`, the coolant rate and
//! whether the point is feasible.
//!
//! Rules of the composition:
//! - In gear (`γ ≥ 1`): `F_trn = max(F_veh − F_EM2, F_trn,min(γ, v))`, the rest
//!   (≤ 0) is friction braking; `f_trn` gives `ω_s, τ_s`; with the engine on
//!   `τ_ICE` is the control, with it off the engine is dragged
//!   (`τ_ICE = τ_ICE,drag(ω_s, T)`, no fuel, coolant and auxiliary rates from
//!   `f_ICE` at the drag torque); `τ_EM1 = τ_s − τ_ICE`.
//! - In neutral (`γ = 0`, series mode): `F_trn = 0`, `F_veh − F_EM2 ≤ 0` is
//!   braked; with the engine on it runs at the control's `ω_s` and EM1
//!   absorbs its torque (`τ_EM1 = −τ_ICE`); off, the shaft stands still and
//!   the engine-off curves give the coolant and auxiliary rates.
//! - A zero EM torque outside its map counts as zero electrical power.

use crate::maps::MapSet;

/// The demand of one sample (from the cycle simulation of the dynamic model).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Demand {
    /// Vehicle speed, m/s.
    pub v_mps: f64,
    /// Traction force at the wheels, N.
    pub f_veh_n: f64,
}

/// The continuous states of the QS model.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct QsState {
    /// Coolant temperature, °C.
    pub temp_c: f64,
    /// Battery state of charge, fraction.
    pub soc: f64,
}

/// The powertrain settings during one sample.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct QsControl {
    /// Engine running (fuelled) during the sample.
    pub engine_on: bool,
    /// Gear during the sample, 0 = neutral.
    pub gear: u8,
    /// Shaft speed in neutral with the engine on, rad/s (ignored in gear).
    pub omega_s_rad_s: f64,
    /// Engine torque when on, N·m.
    pub tau_ice_nm: f64,
    /// EM2 force at the wheels, N (> 0 driving).
    pub f_em2_n: f64,
}

/// What one sample costs and does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QsResult {
    /// Whether every component is inside its operating region.
    pub feasible: bool,
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// d soc/dt, 1/s.
    pub dsoc_per_s: f64,
    /// Coolant temperature rate, K/s.
    pub dtemp_k_per_s: f64,
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: f64,
    /// Shaft torque, N·m.
    pub tau_s_nm: f64,
    /// Engine torque, N·m.
    pub tau_ice_nm: f64,
    /// EM1 torque, N·m.
    pub tau_em1_nm: f64,
    /// Transmission output force, N.
    pub f_trn_n: f64,
    /// Friction brake force (≤ 0), N.
    pub f_brk_n: f64,
}

impl QsResult {
    /// An infeasible result (every quantity NaN).
    pub const INFEASIBLE: QsResult = QsResult {
        feasible: false,
        fuel_kg_s: f64::NAN,
        dsoc_per_s: f64::NAN,
        dtemp_k_per_s: f64::NAN,
        omega_s_rad_s: f64::NAN,
        tau_s_nm: f64::NAN,
        tau_ice_nm: f64::NAN,
        tau_em1_nm: f64::NAN,
        f_trn_n: f64::NAN,
        f_brk_n: f64::NAN,
    };
}

/// The QS model: the maps of one plant and the eq. 3–4 composition.
#[derive(Clone, Debug, PartialEq)]
pub struct QsModel {
    maps: MapSet,
}

impl QsModel {
    /// The model over a generated or loaded map set.
    pub fn new(maps: MapSet) -> Self {
        QsModel { maps }
    }

    /// The maps.
    pub fn maps(&self) -> &MapSet {
        &self.maps
    }

    /// Evaluates one sample (see the [module docs](self)); allocation-free.
    #[inline]
    pub fn evaluate(&self, demand: &Demand, state: &QsState, control: &QsControl) -> QsResult {
        self.try_evaluate(demand, state, control)
            .unwrap_or(QsResult::INFEASIBLE)
    }

    #[inline]
    fn try_evaluate(&self, d: &Demand, x: &QsState, u: &QsControl) -> Option<QsResult> {
        let m = &self.maps;
        let (v, soc, temp) = (d.v_mps, x.soc, x.temp_c);
        let dsoc_em2 = match &m.em2 {
            Some(em2) => em2
                .eval(v, u.f_em2_n, soc)
                .or((u.f_em2_n == 0.0).then_some(0.0))?,
            None if u.f_em2_n == 0.0 => 0.0,
            None => return None,
        };
        let f_req = d.f_veh_n - u.f_em2_n;
        let (omega, tau_s, f_trn, f_brk) = if u.gear == 0 {
            if f_req > 1e-9 * (1.0 + d.f_veh_n.abs()) {
                return None;
            }
            (
                if u.engine_on { u.omega_s_rad_s } else { 0.0 },
                0.0,
                0.0,
                f_req.min(0.0),
            )
        } else {
            let (lo, hi) = m.trn.force_bounds(u.gear, v);
            if !(f_req <= hi) {
                return None;
            }
            let f_trn = f_req.max(lo);
            let t = m.trn.eval(u.gear, v, f_trn)?;
            (t.omega_s_rad_s, t.tau_s_nm, f_trn, f_req - f_trn)
        };
        let rotating = u.gear != 0 || u.engine_on;
        let (tau_ice, fuel, dtemp, aux) = if rotating {
            let tau_ice = if u.engine_on {
                u.tau_ice_nm
            } else {
                m.ice.torque_bounds(omega, temp).0
            };
            let o = m.ice.eval(omega, tau_ice, temp)?;
            (
                tau_ice,
                if u.engine_on { o.fuel_kg_s } else { 0.0 },
                o.dtemp_k_per_s,
                o.dsoc_aux_per_s,
            )
        } else {
            (
                0.0,
                0.0,
                m.engine_off.dtemp_k_per_s(temp),
                m.engine_off.dsoc_aux_per_s(temp),
            )
        };
        let tau_em1 = tau_s - tau_ice;
        let dsoc_em1 = if rotating {
            m.em1
                .eval(omega, tau_em1, soc)
                .or((tau_em1 == 0.0).then_some(0.0))?
        } else {
            0.0
        };
        Some(QsResult {
            feasible: true,
            fuel_kg_s: fuel,
            dsoc_per_s: aux + dsoc_em1 + dsoc_em2,
            dtemp_k_per_s: dtemp,
            omega_s_rad_s: omega,
            tau_s_nm: tau_s,
            tau_ice_nm: tau_ice,
            tau_em1_nm: tau_em1,
            f_trn_n: f_trn,
            f_brk_n: f_brk,
        })
    }
}
