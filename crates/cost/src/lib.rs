//! # capsimo-cost — component cost presets and total cost of ownership
//!
//! A study's `[cost]` names a preset ([`presets()`]: public sources, each
//! with its dollar year) and may override any coefficient ([`CostSpec`]);
//! [`CostSpec::resolve`] gives the [`Pricing`] actually used, which every
//! output reports ([`Pricing::coefficients`]) so that a reader can recompute
//! each cost. A plant's components are priced from its ratings
//! ([`Pricing::component_cost`]):
//!
//! ```text
//! cost = markup · [ (engine.per_unit · engine_kw + engine.fixed)
//!                 + (em.per_unit · em1_kw + em.fixed)
//!                 + (em.per_unit · em2_kw + em.fixed)      (EM2 only where the plant has one)
//!                 + (battery.per_unit · battery_kwh + battery.fixed) ]
//! ```
//!
//! with the peak powers in kW and the battery's nominal energy (soc 0 → 1)
//! in kWh. The electric machines are priced with their inverters.
//!
//! A study's `[tco]` ([`TcoSpec`]) adds the discounted energy cost of a case
//! to the component cost ([`tco()`]). The energy cost per km comes from the
//! case's fuel and electricity per km at the criterion's prices, which must
//! therefore be in the preset's dollars (e.g. USD2019 per litre and per kWh
//! for `epa-omega-2019`): this crate cannot check the currency.

#![doc = include_str!("../README.md")]

pub mod presets;
mod tco;

use serde::Deserialize;

pub use presets::{PRESETS, Preset};
pub use tco::{Tco, TcoSpec, tco};

use capsimo_plant::{PlantInfo, Rating};

/// Why a cost or TCO cannot be computed; every variant names the key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CostError {
    /// `[cost] preset` names no preset.
    #[error("[cost] preset = {name:?}: no such preset; the presets are {known}")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The presets' names, comma-separated.
        known: String,
    },
    /// A coefficient override is not a finite number in its range.
    #[error("[cost] {key} = {value}: expected {expected}")]
    BadCoefficient {
        /// The key, e.g. `"engine_usd_per_kw"`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What was expected, with its unit.
        expected: &'static str,
    },
    /// The plant does not tell a rating the cost needs.
    #[error("plant {plant:?} does not tell its rating `{rating}` ({unit}), which [cost] needs")]
    MissingRating {
        /// The plant's name.
        plant: String,
        /// The rating's key ([`Rating::key`]).
        rating: &'static str,
        /// Its unit ([`Rating::unit`]).
        unit: &'static str,
    },
    /// A rating the cost needs is negative or not finite.
    #[error(
        "plant {plant:?}: rating `{rating}` = {value} {unit}: a cost needs a finite rating >= 0"
    )]
    BadRating {
        /// The plant's name.
        plant: String,
        /// The rating's key ([`Rating::key`]).
        rating: &'static str,
        /// The rating, in `unit`.
        value: f64,
        /// Its unit ([`Rating::unit`]).
        unit: &'static str,
    },
    /// A `[tco]` value is not a finite number in its range.
    #[error("[tco] {key} = {value}: expected {expected}")]
    BadTco {
        /// The key, e.g. `"discount_rate"`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What was expected, with its unit.
        expected: &'static str,
    },
}

/// A component price `per_unit · size + fixed` before the markup (dollars of
/// the preset's year: USD per kW or per kWh, and USD).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    /// Dollars per unit of size (kW of peak power, kWh of nominal energy).
    pub per_unit: f64,
    /// Dollars per component, whatever its size.
    pub fixed: f64,
}

impl Linear {
    /// The price of a component of `size` (kW or kWh), USD, before the markup.
    pub fn at(&self, size: f64) -> f64 {
        self.per_unit * size + self.fixed
    }
}

/// `[cost]` of a study: a preset's name and optional overrides of each of its
/// coefficients (dollars of the preset's year).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSpec {
    /// The preset's name ([`presets()`]), e.g. `"epa-omega-2019"`.
    pub preset: String,
    /// Markup from cost to price, 1 (> 0).
    pub markup: Option<f64>,
    /// Engine, USD per kW of peak power (>= 0).
    pub engine_usd_per_kw: Option<f64>,
    /// Engine, fixed USD (>= 0).
    pub engine_usd: Option<f64>,
    /// Each electric machine with its inverter, USD per kW of peak power (>= 0).
    pub em_usd_per_kw: Option<f64>,
    /// Each electric machine with its inverter, fixed USD (>= 0).
    pub em_usd: Option<f64>,
    /// Battery, USD per kWh of nominal energy (>= 0).
    pub battery_usd_per_kwh: Option<f64>,
    /// Battery, fixed USD (>= 0).
    pub battery_usd: Option<f64>,
}

/// Every preset ([`PRESETS`]).
pub fn presets() -> &'static [Preset] {
    &PRESETS
}

/// The coefficients actually used: a preset with the study's overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Pricing {
    /// The preset's name.
    pub preset: String,
    /// The year of the dollars.
    pub dollar_year: u16,
    /// The preset's source ([`Preset::source`]).
    pub source: String,
    /// Engine, per kW of peak power.
    pub engine: Linear,
    /// Each electric machine with its inverter, per kW of peak power.
    pub em: Linear,
    /// Battery, per kWh of nominal energy.
    pub battery: Linear,
    /// Markup from cost to price, 1.
    pub markup: f64,
}

/// The component cost of one plant, USD of the pricing's year, markup
/// applied; 0 for a component the plant does not have (EM2 of a mild car).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentCost {
    /// The engine, USD.
    pub engine_usd: f64,
    /// EM1 with its inverter, USD.
    pub em1_usd: f64,
    /// EM2 with its inverter, USD (0 without an EM2).
    pub em2_usd: f64,
    /// The traction battery, USD.
    pub battery_usd: f64,
    /// The sum of the four, USD.
    pub total_usd: f64,
}

impl ComponentCost {
    /// The figures with their output keys, in output order.
    pub fn entries(&self) -> [(&'static str, f64); 5] {
        [
            ("engine_usd", self.engine_usd),
            ("em1_usd", self.em1_usd),
            ("em2_usd", self.em2_usd),
            ("battery_usd", self.battery_usd),
            ("total_usd", self.total_usd),
        ]
    }
}

/// The sizes a cost needs: peak powers, kW, and the battery's nominal
/// energy, kWh; a part the plant does not have ([`PlantInfo::parts`]) is
/// `None` and costs nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentSizes {
    /// Engine peak power, kW.
    pub engine_kw: f64,
    /// EM1 peak power, kW (`None`: the plant has no EM1).
    pub em1_kw: Option<f64>,
    /// EM2 peak power, kW (`None`: the plant has no EM2).
    pub em2_kw: Option<f64>,
    /// Battery energy at its nominal voltage (soc 0 → 1), kWh (`None`: the
    /// plant has no traction battery).
    pub battery_kwh: Option<f64>,
}

impl ComponentSizes {
    /// The sizes of `info`'s plant. The engine is always priced, and so is
    /// each part [`PlantInfo::parts`] says the plant has: a plant that does
    /// not tell their ratings gets [`CostError::MissingRating`]. A part it
    /// does not have is absent (cost 0).
    pub fn of(info: &PlantInfo) -> Result<ComponentSizes, CostError> {
        let need = |r: Rating| {
            let v = info.rating(r).ok_or_else(|| CostError::MissingRating {
                plant: info.name.clone(),
                rating: r.key(),
                unit: r.unit(),
            })?;
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(CostError::BadRating {
                    plant: info.name.clone(),
                    rating: r.key(),
                    value: v,
                    unit: r.unit(),
                })
            }
        };
        let parts = info.parts;
        let part = |present: bool, r: Rating| present.then(|| need(r)).transpose();
        Ok(ComponentSizes {
            engine_kw: need(Rating::EngineKw)?,
            em1_kw: part(parts.em1, Rating::Em1Kw)?,
            em2_kw: part(parts.em2, Rating::Em2Kw)?,
            battery_kwh: part(parts.battery, Rating::BatteryKwh)?,
        })
    }
}

/// Checks an override: finite, and > 0 (`positive`) or >= 0.
fn coefficient(
    key: &'static str,
    given: Option<f64>,
    preset: f64,
    positive: bool,
) -> Result<f64, CostError> {
    let Some(v) = given else { return Ok(preset) };
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(v)
    } else {
        Err(CostError::BadCoefficient {
            key,
            value: v,
            expected: if positive {
                "a finite number > 0"
            } else {
                "a finite price >= 0 (dollars of the preset's year)"
            },
        })
    }
}

impl CostSpec {
    /// The preset named by `preset` with every given override in place of
    /// its coefficient.
    pub fn resolve(&self) -> Result<Pricing, CostError> {
        let p = presets()
            .iter()
            .find(|p| p.name == self.preset)
            .ok_or_else(|| CostError::UnknownPreset {
                name: self.preset.clone(),
                known: presets()
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let line = |(k1, v1, p1): (&'static str, Option<f64>, f64),
                    (k2, v2, p2): (&'static str, Option<f64>, f64)| {
            Ok::<_, CostError>(Linear {
                per_unit: coefficient(k1, v1, p1, false)?,
                fixed: coefficient(k2, v2, p2, false)?,
            })
        };
        Ok(Pricing {
            preset: p.name.to_owned(),
            dollar_year: p.dollar_year,
            source: p.source.to_owned(),
            markup: coefficient("markup", self.markup, p.markup, true)?,
            engine: line(
                (
                    "engine_usd_per_kw",
                    self.engine_usd_per_kw,
                    p.engine.per_unit,
                ),
                ("engine_usd", self.engine_usd, p.engine.fixed),
            )?,
            em: line(
                ("em_usd_per_kw", self.em_usd_per_kw, p.em.per_unit),
                ("em_usd", self.em_usd, p.em.fixed),
            )?,
            battery: line(
                (
                    "battery_usd_per_kwh",
                    self.battery_usd_per_kwh,
                    p.battery.per_unit,
                ),
                ("battery_usd", self.battery_usd, p.battery.fixed),
            )?,
        })
    }
}

impl Pricing {
    /// The coefficients used, as `(key as in [`CostSpec`], unit, value)`:
    /// `markup` (1), then per-unit and fixed prices of the engine, the
    /// machines and the battery (e.g. `"USD2019/kW"`, `"USD2019"`).
    pub fn coefficients(&self) -> Vec<(&'static str, &'static str, f64)> {
        let [per_kw, usd, per_kwh] = presets::usd_units(self.dollar_year);
        vec![
            ("markup", "1", self.markup),
            ("engine_usd_per_kw", per_kw, self.engine.per_unit),
            ("engine_usd", usd, self.engine.fixed),
            ("em_usd_per_kw", per_kw, self.em.per_unit),
            ("em_usd", usd, self.em.fixed),
            ("battery_usd_per_kwh", per_kwh, self.battery.per_unit),
            ("battery_usd", usd, self.battery.fixed),
        ]
    }

    /// The component cost of a plant of `sizes`, USD (markup applied).
    pub fn cost_of(&self, sizes: &ComponentSizes) -> ComponentCost {
        let m = self.markup;
        let engine_usd = m * self.engine.at(sizes.engine_kw);
        let em1_usd = sizes.em1_kw.map_or(0.0, |kw| m * self.em.at(kw));
        let em2_usd = sizes.em2_kw.map_or(0.0, |kw| m * self.em.at(kw));
        let battery_usd = sizes
            .battery_kwh
            .map_or(0.0, |kwh| m * self.battery.at(kwh));
        ComponentCost {
            engine_usd,
            em1_usd,
            em2_usd,
            battery_usd,
            total_usd: engine_usd + em1_usd + em2_usd + battery_usd,
        }
    }

    /// The component cost of `info`'s plant from its ratings, USD (see
    /// [`ComponentSizes::of`] for which ratings it needs).
    pub fn component_cost(&self, info: &PlantInfo) -> Result<ComponentCost, CostError> {
        Ok(self.cost_of(&ComponentSizes::of(info)?))
    }
}

#[cfg(test)]
mod tests;
