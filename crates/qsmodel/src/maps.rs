//! The four maps of the QS model (paper eq. 4) and the engine-off curves, as
//! typed wrappers over [`Map3`] with fast scalar lookups.

use crate::grid::{Map3, Table1};

/// Names and units of a map's axes and outputs (as saved to HDF5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapMeta {
    /// Short name (`ice`, `em1`, `trn`, `em2`), also the HDF5 group.
    pub name: &'static str,
    /// The paper's name (`f_ICE`, …).
    pub title: &'static str,
    /// Axes `[x, y, z]` as (name, unit); `z` is the load axis.
    pub axes: [(&'static str, &'static str); 3],
    /// Outputs as (name, unit).
    pub outputs: &'static [(&'static str, &'static str)],
    /// How many of the outputs, from the first, every file holds; the rest
    /// are optional (the electrical powers, written only from a plant that
    /// reports its battery power: 0 without).
    pub required: usize,
}

/// Which map (or curve) a simulation belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MapKind {
    /// `f_ICE`.
    Ice,
    /// `f_EM1`.
    Em1,
    /// `f_trn`.
    Trn,
    /// `f_EM2`.
    Em2,
    /// The engine-off cooling and auxiliary-drain curves.
    EngineOff,
}

impl MapKind {
    /// All kinds in generation order.
    pub const ALL: [MapKind; 5] = [
        MapKind::EngineOff,
        MapKind::Trn,
        MapKind::Ice,
        MapKind::Em1,
        MapKind::Em2,
    ];

    /// Short name (`ice`, `em1`, `trn`, `em2`, `engine_off`).
    pub fn name(self) -> &'static str {
        match self {
            MapKind::Ice => "ice",
            MapKind::Em1 => "em1",
            MapKind::Trn => "trn",
            MapKind::Em2 => "em2",
            MapKind::EngineOff => "engine_off",
        }
    }
}

/// Outputs of `f_ICE`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IceOut {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Natural coolant temperature rate (without external heating), K/s.
    pub dtemp_k_per_s: f64,
    /// d soc/dt of the auxiliary load, 1/s.
    pub dsoc_aux_per_s: f64,
    /// Electrical power of the auxiliary load at the battery, W (0 unless
    /// the plant reports its battery power).
    pub p_aux_w: f64,
    /// Engine-out NOx, HC and CO flows (`Species::ALL` order), kg/s; 0 for
    /// the species the plant does not report ([`MapSetInfo::emissions`]).
    pub engine_out_kg_s: [f64; 3],
}

/// `f_ICE(ω_s, τ_ICE, T) → [fuel flow, dT/dt, dsoc_aux/dt, NOx, HC, CO
/// flows, auxiliary power]`, axes `[ω_s, T, τ_s]`.
#[derive(Clone, Debug, PartialEq)]
pub struct IceMap(pub Map3<7>);

impl IceMap {
    /// Names and units.
    pub const META: MapMeta = MapMeta {
        name: "ice",
        title: "f_ICE",
        axes: [("omega_s", "rad/s"), ("temp", "degC"), ("tau_s", "N*m")],
        outputs: &[
            ("fuel_flow", "kg/s"),
            ("dtemp_dt", "K/s"),
            ("dsoc_aux_dt", "1/s"),
            ("nox_flow", "kg/s"),
            ("hc_flow", "kg/s"),
            ("co_flow", "kg/s"),
            ("p_aux", "W"),
        ],
        required: 6,
    };

    /// The outputs at shaft speed `omega_rad_s` (rad/s), engine torque
    /// `tau_nm` (N·m) and coolant temperature `coolant_temp_c` (°C); `None` outside
    /// the operating region.
    #[inline]
    pub fn eval(&self, omega_rad_s: f64, tau_nm: f64, coolant_temp_c: f64) -> Option<IceOut> {
        self.0
            .eval(omega_rad_s, coolant_temp_c, tau_nm)
            .map(|[f, t, s, nox, hc, co, p]| IceOut {
                fuel_kg_s: f.max(0.0),
                dtemp_k_per_s: t,
                dsoc_aux_per_s: s,
                p_aux_w: p,
                engine_out_kg_s: [nox.max(0.0), hc.max(0.0), co.max(0.0)],
            })
    }

    /// Achievable engine torque `(min, max)` at `omega_rad_s` and `coolant_temp_c`, N·m;
    /// the minimum is the drag (motoring) torque. NaN outside the map.
    #[inline]
    pub fn torque_bounds(&self, omega_rad_s: f64, coolant_temp_c: f64) -> (f64, f64) {
        self.0.bounds(omega_rad_s, coolant_temp_c)
    }

    /// The underlying grid map.
    pub fn map(&self) -> &Map3<7> {
        &self.0
    }
}

/// `f_EM1(ω_s, τ_EM1, soc) → [soċ_EM1, P_EM1]`, axes `[ω_s, soc, τ_EM1]`.
/// `τ_EM1` is the machine's own torque (shaft torque minus the drag of the
/// unfuelled ICE); `soċ_EM1` and the electrical power `P_EM1` (W, at the
/// battery, > 0 motoring; 0 unless the plant reports its battery power)
/// exclude the auxiliary load.
#[derive(Clone, Debug, PartialEq)]
pub struct Em1Map(pub Map3<2>);

impl Em1Map {
    /// Names and units.
    pub const META: MapMeta = MapMeta {
        name: "em1",
        title: "f_EM1",
        axes: [("omega_s", "rad/s"), ("soc", "1"), ("tau_em1", "N*m")],
        outputs: &[("dsoc_em1_dt", "1/s"), ("p_em1", "W")],
        required: 1,
    };

    /// d soc/dt of EM1 (1/s) at `omega_rad_s` (rad/s), EM1 torque `tau_nm`
    /// (N·m, > 0 motoring) and `soc`; `None` outside the operating region.
    #[inline]
    pub fn eval(&self, omega_rad_s: f64, tau_nm: f64, soc: f64) -> Option<f64> {
        self.0.eval(omega_rad_s, soc, tau_nm).map(|[d, _]| d)
    }

    /// Electrical power of EM1 at the battery (W, > 0 motoring) at
    /// `omega_rad_s` (rad/s), EM1 torque `tau_nm` (N·m) and `soc`; `None`
    /// outside the operating region (0 unless the plant reports its
    /// battery power).
    #[inline]
    pub fn power_w(&self, omega_rad_s: f64, tau_nm: f64, soc: f64) -> Option<f64> {
        self.0.eval(omega_rad_s, soc, tau_nm).map(|[_, p]| p)
    }

    /// Achievable EM1 torque `(min, max)`, N·m; NaN outside the map.
    #[inline]
    pub fn torque_bounds(&self, omega_rad_s: f64, soc: f64) -> (f64, f64) {
        self.0.bounds(omega_rad_s, soc)
    }

    /// The underlying grid map.
    pub fn map(&self) -> &Map3<2> {
        &self.0
    }
}

/// Outputs of `f_trn`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrnOut {
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: f64,
    /// Shaft torque the transmission needs, N·m.
    pub tau_s_nm: f64,
}

/// `f_trn(γ, v_veh, F_trn) → [ω_s, τ_s]`, axes `[γ, v_veh, F_trn]` (γ = 1..=gears).
#[derive(Clone, Debug, PartialEq)]
pub struct TrnMap(pub Map3<2>);

impl TrnMap {
    /// Names and units.
    pub const META: MapMeta = MapMeta {
        name: "trn",
        title: "f_trn",
        axes: [("gear", "1"), ("v_veh", "m/s"), ("f_trn", "N")],
        outputs: &[("omega_s", "rad/s"), ("tau_s", "N*m")],
        required: 2,
    };

    /// Shaft speed and torque in `gear` (≥ 1) at `v_mps` (m/s) for the
    /// transmission output force `f_n` (N); `None` outside the region.
    #[inline]
    pub fn eval(&self, gear: u8, v_mps: f64, f_n: f64) -> Option<TrnOut> {
        self.0
            .eval(f64::from(gear), v_mps, f_n)
            .map(|[w, t]| TrnOut {
                omega_s_rad_s: w,
                tau_s_nm: t,
            })
    }

    /// Achievable transmission force `(min, max)` in `gear` at `v_mps`, N.
    #[inline]
    pub fn force_bounds(&self, gear: u8, v_mps: f64) -> (f64, f64) {
        self.0.bounds(f64::from(gear), v_mps)
    }

    /// The underlying grid map.
    pub fn map(&self) -> &Map3<2> {
        &self.0
    }
}

/// `f_EM2(v_veh, F_EM2, soc) → [soċ_EM2, P_EM2]`, axes `[v_veh, soc,
/// F_EM2]`, excluding the auxiliary load; `P_EM2` is EM2's electrical power
/// at the battery (W, > 0 driving; 0 unless the plant reports its battery
/// power).
#[derive(Clone, Debug, PartialEq)]
pub struct Em2Map(pub Map3<2>);

impl Em2Map {
    /// Names and units.
    pub const META: MapMeta = MapMeta {
        name: "em2",
        title: "f_EM2",
        axes: [("v_veh", "m/s"), ("soc", "1"), ("f_em2", "N")],
        outputs: &[("dsoc_em2_dt", "1/s"), ("p_em2", "W")],
        required: 1,
    };

    /// d soc/dt of EM2 (1/s) at `v_mps` (m/s), force `f_n` (N, > 0 driving)
    /// and `soc`; `None` outside the operating region.
    #[inline]
    pub fn eval(&self, v_mps: f64, f_n: f64, soc: f64) -> Option<f64> {
        self.0.eval(v_mps, soc, f_n).map(|[d, _]| d)
    }

    /// Electrical power of EM2 at the battery (W, > 0 driving) at `v_mps`
    /// (m/s), force `f_n` (N) and `soc`; `None` outside the operating region
    /// (0 unless the plant reports its battery power).
    #[inline]
    pub fn power_w(&self, v_mps: f64, f_n: f64, soc: f64) -> Option<f64> {
        self.0.eval(v_mps, soc, f_n).map(|[_, p]| p)
    }

    /// Achievable EM2 force `(min, max)` at `v_mps` and `soc`, N.
    #[inline]
    pub fn force_bounds(&self, v_mps: f64, soc: f64) -> (f64, f64) {
        self.0.bounds(v_mps, soc)
    }

    /// The underlying grid map.
    pub fn map(&self) -> &Map3<2> {
        &self.0
    }
}

/// What the QS model needs while the engine is off: the natural coolant rate
/// and auxiliary drain vs temperature, and the auxiliary drain vs soc (used to
/// net the EM maps).
#[derive(Clone, Debug, PartialEq)]
pub struct EngineOff {
    /// Over coolant temperature (°C): `[dT/dt (K/s), d soc_aux/dt (1/s)]`.
    pub cooling: Table1<2>,
    /// Over soc: `[d soc_aux/dt (1/s), auxiliary power at the battery (W;
    /// 0 unless the plant reports its battery power)]`.
    pub aux: Table1<2>,
}

impl EngineOff {
    /// Natural coolant rate with the engine off at `coolant_temp_c` (°C), K/s.
    #[inline]
    pub fn dtemp_k_per_s(&self, coolant_temp_c: f64) -> f64 {
        self.cooling.eval(coolant_temp_c)[0]
    }

    /// Auxiliary d soc/dt with the engine off, 1/s.
    #[inline]
    pub fn dsoc_aux_per_s(&self, coolant_temp_c: f64) -> f64 {
        self.cooling.eval(coolant_temp_c)[1]
    }
}

/// Facts about how a map set was made.
#[derive(Clone, Debug, PartialEq)]
pub struct MapSetInfo {
    /// The plant's name.
    pub plant_name: String,
    /// Forward gears of the plant (0: a fixed reduction, no `f_trn`).
    pub gears: u8,
    /// The plant's parts ([`capsimo_plant::Parts`]): which maps exist.
    pub parts: capsimo_plant::Parts,
    /// The generating configuration ([`crate::MapGrids`]) as TOML.
    pub config_toml: String,
    /// `adaptive` or `fixed_horizon`.
    pub mode: String,
    /// Measured overall ratio `ω_s / v_veh` per gear 1..=gears, rad/m (NaN if unknown).
    pub ratios_rad_per_m: Vec<f64>,
    /// The engine-out flows the plant reports (recorded in `f_ICE`).
    pub emissions: Vec<capsimo_plant::Species>,
}

/// The complete quasi-static model data of one plant.
#[derive(Clone, Debug, PartialEq)]
pub struct MapSet {
    /// `f_ICE`.
    pub ice: IceMap,
    /// `f_EM1` (`None` for a plant without EM1).
    pub em1: Option<Em1Map>,
    /// `f_trn` (`None` for a plant without a gearbox, `gears = 0`).
    pub trn: Option<TrnMap>,
    /// `f_EM2` (`None` for a plant without EM2).
    pub em2: Option<Em2Map>,
    /// Engine-off curves.
    pub engine_off: EngineOff,
    /// `f_bat`: the battery's soc rate over its terminal power, when the
    /// plant reports its battery power ([`crate::battery`]); `None`: the QS
    /// model adds soc rates (paper eq. 4).
    pub battery: Option<crate::battery::BatteryMap>,
    /// Provenance.
    pub info: MapSetInfo,
}
