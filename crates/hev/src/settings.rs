//! The DP's settings for the HEV problem: state grids, control grids and the
//! memory limit (the `[dp]` table of a study file).

use serde::Deserialize;

use crate::criterion::Criterion;
use crate::error::InvalidSetting;

/// What the HEV DP is solved with: the grids of the continuous states
/// (coolant temperature, soc), the number of values of each continuous
/// control per state, and the memory limit.
///
/// Deserialises from the `[dp]` table of a study file (every key defaulted,
/// unknown keys refused).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DpSettings {
    /// Lowest soc of the grid, 1.
    pub soc_min: f64,
    /// Highest soc of the grid, 1.
    pub soc_max: f64,
    /// Number of soc grid points.
    pub soc_points: usize,
    /// Lowest coolant temperature of the grid, °C.
    pub coolant_min_c: f64,
    /// Highest coolant temperature of the grid, °C.
    pub coolant_max_c: f64,
    /// Number of coolant-temperature grid points.
    pub coolant_points: usize,
    /// Number of engine-torque values per state (between the map's bounds).
    pub ice_torque_points: usize,
    /// Number of EM2-force values per state (between the map's bounds).
    pub em2_force_points: usize,
    /// Number of shaft-speed values in series mode (neutral, engine on).
    pub series_speed_points: usize,
    /// Largest memory the DP may use, GiB (checked before allocating).
    pub memory_limit_gib: f64,
}

impl DpSettings {
    /// Spacing of the soc grid, 1 (soc_points ≥ 3 after validation).
    pub fn soc_step(&self) -> f64 {
        (self.soc_max - self.soc_min) / (self.soc_points.max(2) - 1) as f64
    }

    /// The memory limit, bytes.
    pub fn memory_limit_bytes(&self) -> u64 {
        (self.memory_limit_gib * f64::from(1u32 << 30)) as u64
    }

    /// Checks grids and the limit; the error names the key (without the
    /// `dp.` table), the value and what was expected. See also
    /// [`DpSettings::check_socs_on_grid`].
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if !(0.0 <= self.soc_min && self.soc_min < self.soc_max && self.soc_max <= 1.0) {
            return Err(InvalidSetting::new(
                "soc_min, soc_max",
                format!("{}, {}", self.soc_min, self.soc_max),
                "0 <= soc_min < soc_max <= 1",
            ));
        }
        if !(self.coolant_min_c < self.coolant_max_c
            && self.coolant_min_c >= -40.0
            && self.coolant_max_c <= 130.0)
        {
            return Err(InvalidSetting::new(
                "coolant_min_c, coolant_max_c",
                format!("{}, {}", self.coolant_min_c, self.coolant_max_c),
                "-40 <= min < max <= 130 degC",
            ));
        }
        let counts = [
            ("soc_points", self.soc_points, 3, 2001),
            ("coolant_points", self.coolant_points, 2, 101),
            ("ice_torque_points", self.ice_torque_points, 2, 401),
            ("em2_force_points", self.em2_force_points, 2, 401),
            ("series_speed_points", self.series_speed_points, 1, 101),
        ];
        for (key, value, lo, hi) in counts {
            if !(lo..=hi).contains(&value) {
                return Err(InvalidSetting::new(
                    key,
                    value,
                    format!("{lo}..={hi} points"),
                ));
            }
        }
        if !(self.memory_limit_gib.is_finite() && self.memory_limit_gib > 0.0) {
            return Err(InvalidSetting::new(
                "memory_limit_gib",
                self.memory_limit_gib,
                "a limit > 0 GiB",
            ));
        }
        Ok(())
    }

    /// Checks that the initial soc, the target final soc and the final-soc
    /// window's edges or floor of `criterion` lie inside the soc grid; the
    /// error names the key (`soc0`, `soc_final`, `final_soc_min`,
    /// `final_soc_max`, `final_soc_floor`).
    pub fn check_socs_on_grid(&self, criterion: &Criterion) -> Result<(), InvalidSetting> {
        for (key, value) in [
            ("soc0", Some(criterion.soc0)),
            ("soc_final", criterion.soc_final),
            ("final_soc_min", criterion.final_soc_min),
            ("final_soc_max", criterion.final_soc_max),
            ("final_soc_floor", criterion.final_soc_floor),
        ] {
            if let Some(v) = value
                && !(v >= self.soc_min && v <= self.soc_max)
            {
                return Err(InvalidSetting::new(
                    key,
                    v,
                    format!("inside the DP grid {}..{}", self.soc_min, self.soc_max),
                ));
            }
        }
        Ok(())
    }
}

impl Default for DpSettings {
    fn default() -> Self {
        DpSettings {
            soc_min: 0.3,
            soc_max: 0.7,
            soc_points: 121,
            coolant_min_c: 20.0,
            coolant_max_c: 110.0,
            coolant_points: 10,
            ice_torque_points: 15,
            em2_force_points: 15,
            series_speed_points: 6,
            memory_limit_gib: 8.0,
        }
    }
}
