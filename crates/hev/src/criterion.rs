//! The optimisation criterion of the paper's eq. (6) and the
//! charge-sustaining constraint (7).

use serde::Deserialize;

use crate::error::InvalidSetting;

/// The criterion of eq. (6) and the charge-sustaining constraint (7):
/// `ψ = c1·ṁ_f + c2·(max(soc − soc_max, 0) + max(soc_min − soc, 0))² +
/// c3·|Δon| + c4·min(|Δγ|, 1)`, `J = Σ ψ·h + c5·(soc(N) − soc_final)²`,
/// `|soc(N) − soc_final| ≤ final_soc_tolerance`.
///
/// Deserialises from the `[criterion]` table of a study file (every key
/// defaulted, unknown keys refused).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Criterion {
    /// c1: cost per kilogram of fuel, 1/kg (1000 makes the cost "grams").
    pub c1_fuel_per_kg: f64,
    /// c2: weight of the squared soc excursion outside the window, 1/s.
    pub c2_soc_window: f64,
    /// c3: cost of one engine start or stop per second of step, 1/s (applied as c3·h).
    pub c3_engine_switch: f64,
    /// c4: cost of one gear change per second of step, 1/s (applied as c4·h).
    pub c4_gear_shift: f64,
    /// c5: weight of the squared terminal soc deviation `(soc(N) − soc_final)²`.
    pub c5_terminal_soc: f64,
    /// Lower edge of the soc window, 1.
    pub soc_min: f64,
    /// Upper edge of the soc window, 1.
    pub soc_max: f64,
    /// Initial soc, 1 (the paper: 0.5).
    pub soc0: f64,
    /// Hard charge-sustaining tolerance: |soc(N) − soc_final| must not exceed it, 1.
    pub final_soc_tolerance: f64,
    /// Target final soc, 1 (default: `soc0`, charge sustaining). Set it to
    /// compare with a controller that ends elsewhere.
    pub soc_final: Option<f64>,
}

impl Criterion {
    /// The soc the trajectory must end at (within `final_soc_tolerance`), 1.
    pub fn soc_target(&self) -> f64 {
        self.soc_final.unwrap_or(self.soc0)
    }

    /// Whether a backward pass under `self` also serves `other`: every
    /// term equal, and the same final target (the initial soc itself only
    /// enters the forward pass). Cases that differ only in the initial
    /// coolant temperature, or in soc0 with an explicit `soc_final`, share
    /// one value function.
    pub fn same_backward(&self, other: &Criterion) -> bool {
        let target = |c: &Criterion| Criterion {
            soc0: 0.0,
            soc_final: Some(c.soc_target()),
            ..*c
        };
        target(self) == target(other)
    }

    /// The soc-window term of ψ, `c2·(max(soc − soc_max, 0) + max(soc_min − soc, 0))²`,
    /// per second.
    #[inline]
    pub fn soc_window_penalty(&self, soc: f64) -> f64 {
        let out = (soc - self.soc_max).max(0.0) + (self.soc_min - soc).max(0.0);
        self.c2_soc_window * out * out
    }

    /// The terminal term `c5·(soc(N) − soc_final)²`.
    pub fn terminal_cost(&self, soc_end: f64) -> f64 {
        let ds = soc_end - self.soc_target();
        self.c5_terminal_soc * ds * ds
    }

    /// Checks weights and soc values; the error names the key (without its
    /// table), the value and what was expected.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let weights = [
            ("c1_fuel_per_kg", self.c1_fuel_per_kg),
            ("c2_soc_window", self.c2_soc_window),
            ("c3_engine_switch", self.c3_engine_switch),
            ("c4_gear_shift", self.c4_gear_shift),
            ("c5_terminal_soc", self.c5_terminal_soc),
        ];
        for (key, value) in weights {
            if !(value.is_finite() && value >= 0.0) {
                return Err(InvalidSetting::new(key, value, "a finite weight >= 0"));
            }
        }
        if self.c1_fuel_per_kg <= 0.0 {
            return Err(InvalidSetting::new(
                "c1_fuel_per_kg",
                self.c1_fuel_per_kg,
                "a fuel weight > 0",
            ));
        }
        if !(0.0 < self.soc_min && self.soc_min < self.soc_max && self.soc_max < 1.0) {
            return Err(InvalidSetting::new(
                "soc_min, soc_max",
                format!("{}, {}", self.soc_min, self.soc_max),
                "0 < soc_min < soc_max < 1",
            ));
        }
        if !(self.soc0 > 0.0 && self.soc0 < 1.0) {
            return Err(InvalidSetting::new(
                "soc0",
                self.soc0,
                "an initial soc in (0, 1)",
            ));
        }
        if !(self.final_soc_tolerance.is_finite() && self.final_soc_tolerance > 0.0) {
            return Err(InvalidSetting::new(
                "final_soc_tolerance",
                self.final_soc_tolerance,
                "a tolerance > 0",
            ));
        }
        Ok(())
    }
}

impl Default for Criterion {
    fn default() -> Self {
        Criterion {
            c1_fuel_per_kg: 1000.0,
            c2_soc_window: 1.0e4,
            c3_engine_switch: 0.5,
            c4_gear_shift: 0.1,
            c5_terminal_soc: 1.0e5,
            soc_min: 0.4,
            soc_max: 0.6,
            soc0: 0.5,
            final_soc_tolerance: 0.005,
            soc_final: None,
        }
    }
}
