//! The map-generation configuration: grids, held states, tolerances.
//!
//! [`MapGrids`] is what a study file embeds as its `[maps]` table (serde,
//! unknown keys rejected, units in key names). Every table and key has a
//! default suited to the reference compact-car plants, so `[maps]` may be
//! empty or absent:
//! ```toml
//! [maps.ice]
//! omega_s_rad_s = { start = 80.0, stop = 600.0, n = 14 }
//! temp_c = { start = 20.0, stop = 100.0, n = 5 }
//! tau_s_nm = { start = -80.0, stop = 180.0, n = 27 }
//! [maps.detector]
//! window_s = 1.5
//! ```

use serde::{Deserialize, Serialize};

use crate::detector::DetectorConfig;
use crate::error::QsError;
use crate::grid::Axis;

/// A regular grid `start..=stop` with `n` nodes (units: those of the key).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// First node.
    pub start: f64,
    /// Last node (≥ `start`).
    pub stop: f64,
    /// Number of nodes (≥ 1; 1 means only `start`).
    pub n: usize,
}

impl GridSpec {
    /// Shorthand constructor.
    pub const fn new(start: f64, stop: f64, n: usize) -> Self {
        GridSpec { start, stop, n }
    }

    /// The axis, or a configuration error naming `key`.
    pub fn axis(&self, key: &str) -> Result<Axis, QsError> {
        if !(self.start.is_finite() && self.stop.is_finite())
            || self.n == 0
            || (self.n > 1 && self.stop <= self.start)
        {
            return Err(QsError::Config {
                key: key.into(),
                message: format!(
                    "expected finite start < stop and n >= 1, got start = {}, stop = {}, n = {}",
                    self.start, self.stop, self.n
                ),
            });
        }
        Axis::linspace(self.start, self.stop, self.n)
    }
}

/// Grids of `f_ICE` (enables `{1,0,0,1}`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IceGrid {
    /// Shaft (engine) speed, rad/s.
    pub omega_s_rad_s: GridSpec,
    /// Coolant temperature held during the runs, °C.
    pub temp_c: GridSpec,
    /// Shaft torque of the saved map (the engine brake torque), N·m.
    pub tau_s_nm: GridSpec,
}

impl Default for IceGrid {
    fn default() -> Self {
        IceGrid {
            omega_s_rad_s: GridSpec::new(80.0, 600.0, 14),
            temp_c: GridSpec::new(20.0, 100.0, 5),
            tau_s_nm: GridSpec::new(-80.0, 180.0, 27),
        }
    }
}

/// Grids of `f_EM1` (enables `{0,1,0,1}`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Em1Grid {
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: GridSpec,
    /// State of charge held during the runs, fraction.
    pub soc: GridSpec,
    /// EM1 torque of the saved map (shaft torque minus the drag of the
    /// unfuelled ICE), N·m.
    pub tau_em1_nm: GridSpec,
}

impl Default for Em1Grid {
    fn default() -> Self {
        Em1Grid {
            omega_s_rad_s: GridSpec::new(80.0, 600.0, 14),
            soc: GridSpec::new(0.3, 0.7, 3),
            tau_em1_nm: GridSpec::new(-100.0, 100.0, 21),
        }
    }
}

/// Grids of `f_trn` (enables `{1,1,0,1}`); every forward gear of the plant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrnGrid {
    /// Vehicle speed, m/s.
    pub v_veh_mps: GridSpec,
    /// Transmission output force at the wheels, N.
    pub f_trn_n: GridSpec,
}

impl Default for TrnGrid {
    fn default() -> Self {
        TrnGrid {
            v_veh_mps: GridSpec::new(1.0, 45.0, 12),
            f_trn_n: GridSpec::new(-4000.0, 6000.0, 26),
        }
    }
}

/// Grids of `f_EM2` (enables `{0,0,1,0}`, neutral held).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Em2Grid {
    /// Vehicle speed, m/s.
    pub v_veh_mps: GridSpec,
    /// State of charge held during the runs, fraction.
    pub soc: GridSpec,
    /// EM2 force at the wheels, N.
    pub f_em2_n: GridSpec,
}

impl Default for Em2Grid {
    fn default() -> Self {
        Em2Grid {
            v_veh_mps: GridSpec::new(1.0, 45.0, 12),
            soc: GridSpec::new(0.3, 0.7, 3),
            f_em2_n: GridSpec::new(-3000.0, 3000.0, 25),
        }
    }
}

/// Grids of the engine-off curves (all sources disabled, standing still).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineOffGrid {
    /// Coolant temperature of the cooling curve, °C.
    pub temp_c: GridSpec,
    /// State of charge of the auxiliary-drain curve, fraction.
    pub soc: GridSpec,
}

impl Default for EngineOffGrid {
    fn default() -> Self {
        EngineOffGrid {
            temp_c: GridSpec::new(-10.0, 110.0, 13),
            soc: GridSpec::new(0.2, 0.8, 7),
        }
    }
}

/// How kept states are held and the values they are held at where they are
/// not gridded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoldConfig {
    /// State of charge held where it is not gridded, fraction.
    pub soc: f64,
    /// Coolant temperature held where it is not gridded (EM1, trn, EM2 maps), °C.
    pub temp_c: f64,
    /// Gain of the hold feedback: the external rate is
    /// `−(natural rate) − gain·(x − x_target)`, 1/s.
    pub gain_per_s: f64,
}

impl Default for HoldConfig {
    fn default() -> Self {
        HoldConfig {
            soc: 0.5,
            temp_c: 90.0,
            gain_per_s: 4.0,
        }
    }
}

/// How a shaft speed of the ICE and EM1 maps is produced: a held gear and a
/// demanded vehicle speed `v = ω_s / ratio(γ)`, ratios measured through the
/// contract.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShaftSpeedConfig {
    /// Preferred vehicle speed: the gear whose `v` is closest to it is used, m/s.
    pub v_pref_mps: f64,
    /// Lowest vehicle speed accepted for a gear, m/s.
    pub v_min_mps: f64,
    /// Highest vehicle speed accepted for a gear, m/s.
    pub v_max_mps: f64,
    /// Vehicle speed of the ratio measurement runs, m/s.
    pub v_ratio_mps: f64,
}

impl Default for ShaftSpeedConfig {
    fn default() -> Self {
        ShaftSpeedConfig {
            v_pref_mps: 20.0,
            v_min_mps: 1.5,
            v_max_mps: 45.0,
            v_ratio_mps: 10.0,
        }
    }
}

/// When a point counts as infeasible and how a bound is located.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeasibilityConfig {
    /// Speed error beyond which a point whose error still grows is
    /// infeasible, m/s (plus `speed_tol_rel·v_dem`).
    pub speed_tol_mps: f64,
    /// Relative part of the speed tolerance, fraction of `v_dem`.
    pub speed_tol_rel: f64,
    /// Largest speed error of a settled point that still counts as holding
    /// the speed, m/s.
    pub settled_speed_tol_mps: f64,
    /// Bisection steps that locate the upper bound between the last feasible
    /// and the first infeasible load.
    pub bound_refinements: u32,
    /// A sweep stops at a saturated bound when the measured load moves less
    /// than this fraction of the requested step (brakes took over).
    pub saturation_ratio: f64,
}

impl Default for FeasibilityConfig {
    fn default() -> Self {
        FeasibilityConfig {
            speed_tol_mps: 1.0,
            speed_tol_rel: 0.03,
            settled_speed_tol_mps: 0.1,
            bound_refinements: 4,
            saturation_ratio: 0.25,
        }
    }
}

/// Scales of the watched signals (their units): the detector tolerances are
/// multiples of these.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SignalScales {
    /// Vehicle speed, m/s.
    pub v_veh_mps: f64,
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: f64,
    /// Shaft torque, N·m.
    pub tau_s_nm: f64,
    /// Traction force, N.
    pub f_veh_n: f64,
    /// Fuel flow, kg/s.
    pub fuel_kg_s: f64,
    /// Natural d soc/dt, 1/s.
    pub dsoc_per_s: f64,
    /// Natural coolant dT/dt, K/s.
    pub dtemp_k_per_s: f64,
}

impl Default for SignalScales {
    fn default() -> Self {
        SignalScales {
            v_veh_mps: 0.2,
            omega_s_rad_s: 2.0,
            tau_s_nm: 2.0,
            f_veh_n: 20.0,
            fuel_kg_s: 1e-4,
            dsoc_per_s: 1e-4,
            dtemp_k_per_s: 1e-2,
        }
    }
}

impl SignalScales {
    /// The scales in the order of the watched signal vector
    /// `[v_veh, omega_s, tau_s, f_veh, fuel, dsoc_nat, dtemp_nat]`.
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.v_veh_mps,
            self.omega_s_rad_s,
            self.tau_s_nm,
            self.f_veh_n,
            self.fuel_kg_s,
            self.dsoc_per_s,
            self.dtemp_k_per_s,
        ]
    }
}

/// The whole map-generation configuration: the `[maps]` table of a study.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapGrids {
    /// `f_ICE` grids.
    pub ice: IceGrid,
    /// `f_EM1` grids.
    pub em1: Em1Grid,
    /// `f_trn` grids.
    pub trn: TrnGrid,
    /// `f_EM2` grids (ignored for a plant without EM2).
    pub em2: Em2Grid,
    /// Engine-off cooling and auxiliary-drain curves.
    pub engine_off: EngineOffGrid,
    /// Held states.
    pub hold: HoldConfig,
    /// Shaft-speed realisation for the ICE and EM1 maps.
    pub shaft_speed: ShaftSpeedConfig,
    /// Feasibility and bound detection.
    pub feasibility: FeasibilityConfig,
    /// Equilibrium detector tolerances.
    pub detector: DetectorConfig,
    /// Scales of the watched signals.
    pub scales: SignalScales,
}

impl MapGrids {
    /// Checks ranges and consistency, naming the first bad key.
    pub fn validate(&self) -> Result<(), QsError> {
        let grids = [
            ("ice.omega_s_rad_s", self.ice.omega_s_rad_s),
            ("ice.temp_c", self.ice.temp_c),
            ("ice.tau_s_nm", self.ice.tau_s_nm),
            ("em1.omega_s_rad_s", self.em1.omega_s_rad_s),
            ("em1.soc", self.em1.soc),
            ("em1.tau_em1_nm", self.em1.tau_em1_nm),
            ("trn.v_veh_mps", self.trn.v_veh_mps),
            ("trn.f_trn_n", self.trn.f_trn_n),
            ("em2.v_veh_mps", self.em2.v_veh_mps),
            ("em2.soc", self.em2.soc),
            ("em2.f_em2_n", self.em2.f_em2_n),
            ("engine_off.temp_c", self.engine_off.temp_c),
            ("engine_off.soc", self.engine_off.soc),
        ];
        for (key, g) in grids {
            g.axis(key)?;
        }
        let bad = |key: &str, message: String| {
            Err(QsError::Config {
                key: key.into(),
                message,
            })
        };
        for (key, g) in [
            ("em1.soc", self.em1.soc),
            ("em2.soc", self.em2.soc),
            ("engine_off.soc", self.engine_off.soc),
        ] {
            if g.start < 0.0 || g.stop > 1.0 {
                return bad(key, "a state of charge must lie in 0..=1".into());
            }
        }
        for (key, g) in [
            ("trn.v_veh_mps", self.trn.v_veh_mps),
            ("em2.v_veh_mps", self.em2.v_veh_mps),
        ] {
            if g.start <= 0.0 {
                return bad(key, "vehicle speeds must be > 0 m/s".into());
            }
        }
        if self.ice.omega_s_rad_s.start <= 0.0 || self.em1.omega_s_rad_s.start <= 0.0 {
            return bad("ice.omega_s_rad_s", "shaft speeds must be > 0 rad/s".into());
        }
        if !(0.0..=1.0).contains(&self.hold.soc) {
            return bad(
                "hold.soc",
                format!("{} is not a state of charge in 0..=1", self.hold.soc),
            );
        }
        if !(self.hold.gain_per_s > 0.0 && self.hold.gain_per_s * self.detector.dt_s <= 1.0) {
            return bad(
                "hold.gain_per_s",
                "must be > 0 and <= 1 / detector.dt_s for a stable hold".into(),
            );
        }
        let d = &self.detector;
        if !(d.dt_s > 0.0
            && d.window_s >= 2.0 * d.dt_s
            && d.max_time_s > d.min_time_s.max(d.window_s))
        {
            return bad(
                "detector",
                "need dt_s > 0, window_s >= 2·dt_s and max_time_s > max(min_time_s, window_s)"
                    .into(),
            );
        }
        if !(d.range_tol > 0.0 && d.deriv_tol_per_s > 0.0) {
            return bad("detector", "tolerances must be > 0".into());
        }
        if self.scales.as_array().iter().any(|s| !(*s > 0.0)) {
            return bad("scales", "every signal scale must be > 0".into());
        }
        let s = &self.shaft_speed;
        if !(s.v_min_mps > 0.0 && s.v_min_mps < s.v_max_mps && s.v_ratio_mps > 0.0) {
            return bad(
                "shaft_speed",
                "need 0 < v_min_mps < v_max_mps and v_ratio_mps > 0".into(),
            );
        }
        let f = &self.feasibility;
        if !(f.speed_tol_mps > 0.0
            && f.settled_speed_tol_mps > 0.0
            && (0.0..1.0).contains(&f.saturation_ratio))
        {
            return bad(
                "feasibility",
                "need positive speed tolerances and saturation_ratio in 0..1".into(),
            );
        }
        Ok(())
    }

    /// Parses a TOML `[maps]` table body (unknown keys rejected) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, QsError> {
        let grids: MapGrids = toml::from_str(text).map_err(|e| QsError::Config {
            key: "maps".into(),
            message: e.to_string(),
        })?;
        grids.validate()?;
        Ok(grids)
    }

    /// The configuration as TOML text (saved with the maps).
    pub fn to_toml_string(&self) -> Result<String, QsError> {
        toml::to_string(self).map_err(|e| QsError::Config {
            key: "maps".into(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip_through_toml() {
        let g = MapGrids::default();
        g.validate().unwrap();
        let text = g.to_toml_string().unwrap();
        assert_eq!(MapGrids::from_toml_str(&text).unwrap(), g);
    }

    #[test]
    fn unknown_keys_and_bad_ranges_are_rejected() {
        let e = MapGrids::from_toml_str("[ice]\nomega_rpm = 3\n").unwrap_err();
        assert!(e.to_string().contains("omega_rpm"), "{e}");
        let e = MapGrids::from_toml_str("[em1]\nsoc = { start = 0.5, stop = 1.5, n = 3 }\n")
            .unwrap_err();
        assert!(e.to_string().contains("em1.soc"), "{e}");
        let e = MapGrids::from_toml_str("[ice]\ntau_s_nm = { start = 5.0, stop = 1.0, n = 3 }\n")
            .unwrap_err();
        assert!(e.to_string().contains("ice.tau_s_nm"), "{e}");
    }
}
