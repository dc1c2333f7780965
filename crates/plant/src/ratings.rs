//! Component ratings: the sizes a plant tells about itself so that
//! requirements and component cost can be computed without looking inside
//! it (engine and machine peak powers, engine displacement; the battery's
//! energy and capacity come from [`BatteryFacts`](crate::BatteryFacts), the
//! test mass from [`PlantInfo::mass_kg`]). [`Rating`] is the one home of
//! their names and units in every output.

use crate::contract::PlantInfo;
use crate::error::PlantError;

/// Peak powers and displacement a plant declares; `None` where the plant
/// has no such component or does not tell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ratings {
    /// Engine peak (full-load) power, kW.
    pub engine_kw: Option<f64>,
    /// Engine displacement, L.
    pub engine_displacement_l: Option<f64>,
    /// EM1 (engine-shaft machine) peak power, kW.
    pub em1_kw: Option<f64>,
    /// EM2 (rear-axle machine) peak power, kW.
    pub em2_kw: Option<f64>,
}

/// One rating of a plant, as read by [`PlantInfo::rating`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Rating {
    /// Engine peak power, kW.
    EngineKw,
    /// Engine displacement, L.
    EngineDisplacementL,
    /// EM1 peak power, kW.
    Em1Kw,
    /// EM2 peak power, kW.
    Em2Kw,
    /// Traction battery energy at its nominal voltage (soc 0 → 1), kWh.
    BatteryKwh,
    /// Traction battery charge capacity, A·h.
    BatteryAh,
    /// Vehicle test mass, kg.
    MassKg,
}

impl Rating {
    /// Every rating, in output order.
    pub const ALL: [Rating; 7] = [
        Rating::EngineKw,
        Rating::EngineDisplacementL,
        Rating::Em1Kw,
        Rating::Em2Kw,
        Rating::BatteryKwh,
        Rating::BatteryAh,
        Rating::MassKg,
    ];

    /// The key in plant files, Python `info()`, JSON and HDF5 attributes.
    pub fn key(self) -> &'static str {
        match self {
            Rating::EngineKw => "engine_kw",
            Rating::EngineDisplacementL => "engine_displacement_l",
            Rating::Em1Kw => "em1_kw",
            Rating::Em2Kw => "em2_kw",
            Rating::BatteryKwh => "battery_kwh",
            Rating::BatteryAh => "battery_ah",
            Rating::MassKg => "mass_kg",
        }
    }

    /// The unit, as written in HDF5 `units` attributes.
    pub fn unit(self) -> &'static str {
        match self {
            Rating::EngineKw | Rating::Em1Kw | Rating::Em2Kw => "kW",
            Rating::EngineDisplacementL => "L",
            Rating::BatteryKwh => "kWh",
            Rating::BatteryAh => "A*h",
            Rating::MassKg => "kg",
        }
    }

    /// The rating with key `key`.
    pub fn from_key(key: &str) -> Option<Rating> {
        Rating::ALL.into_iter().find(|r| r.key() == key)
    }
}

impl Ratings {
    /// The field of `rating`, for the ratings kept here (`None` for the
    /// battery and the mass, which live elsewhere in [`PlantInfo`]).
    fn field_mut(&mut self, rating: Rating) -> Option<&mut Option<f64>> {
        match rating {
            Rating::EngineKw => Some(&mut self.engine_kw),
            Rating::EngineDisplacementL => Some(&mut self.engine_displacement_l),
            Rating::Em1Kw => Some(&mut self.em1_kw),
            Rating::Em2Kw => Some(&mut self.em2_kw),
            Rating::BatteryKwh | Rating::BatteryAh | Rating::MassKg => None,
        }
    }

    /// Sets the rating `key` (one of the four kept here) to `value`; `false`
    /// for any other key. For plant files and Python `info()`.
    pub fn set(&mut self, key: &str, value: f64) -> bool {
        match Rating::from_key(key).and_then(|r| self.field_mut(r)) {
            Some(field) => {
                *field = Some(value);
                true
            }
            None => false,
        }
    }

    /// The keys [`Ratings::set`] accepts.
    pub const KEYS: [&'static str; 4] = ["engine_kw", "engine_displacement_l", "em1_kw", "em2_kw"];
}

impl PlantInfo {
    /// The plant's `rating`, if it tells it.
    pub fn rating(&self, rating: Rating) -> Option<f64> {
        let r = &self.ratings;
        match rating {
            Rating::EngineKw => r.engine_kw,
            Rating::EngineDisplacementL => r.engine_displacement_l,
            Rating::Em1Kw => r.em1_kw,
            Rating::Em2Kw => r.em2_kw,
            Rating::BatteryKwh => self.battery.map(|b| b.energy_kwh(1.0)),
            Rating::BatteryAh => self.battery.map(|b| b.capacity_ah),
            Rating::MassKg => Some(self.mass_kg),
        }
    }

    /// The plant's `rating`, or [`PlantError::MissingRating`] naming the
    /// plant, the rating and what needs it (`needed_by`, e.g. `"[cost]"`).
    pub fn require_rating(&self, rating: Rating, needed_by: &str) -> Result<f64, PlantError> {
        self.rating(rating)
            .ok_or_else(|| PlantError::MissingRating {
                plant: self.name.clone(),
                rating: rating.key(),
                needed_by: needed_by.to_string(),
            })
    }

    /// Every rating the plant tells, as (key, unit, value), in
    /// [`Rating::ALL`] order.
    pub fn rating_entries(&self) -> Vec<(&'static str, &'static str, f64)> {
        Rating::ALL
            .into_iter()
            .filter_map(|r| self.rating(r).map(|v| (r.key(), r.unit(), v)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::BatteryFacts;

    fn info() -> PlantInfo {
        PlantInfo {
            reports_battery_power: false,
            name: "p".into(),
            gears: 6,
            parts: crate::Parts::MILD,
            split_commands: false,
            mass_kg: 1500.0,
            fuel_lhv_j_per_kg: 42.5e6,
            fuel_density_kg_per_m3: 745.0,
            battery: Some(BatteryFacts {
                capacity_ah: 7.0,
                nominal_voltage_v: 270.0,
            }),
            emissions: vec![],
            ratings: Ratings {
                engine_kw: Some(95.0),
                ..Ratings::default()
            },
            plug_in: false,
        }
    }

    #[test]
    fn every_rating_reads_its_own_value_and_keys_are_unique() {
        let i = info();
        assert_eq!(i.rating(Rating::EngineKw), Some(95.0));
        assert_eq!(i.rating(Rating::Em2Kw), None);
        assert!((i.rating(Rating::BatteryKwh).unwrap() - 1.89).abs() < 1e-12);
        assert_eq!(i.rating(Rating::BatteryAh), Some(7.0));
        assert_eq!(i.rating(Rating::MassKg), Some(1500.0));
        for r in Rating::ALL {
            assert_eq!(Rating::from_key(r.key()), Some(r));
        }
        let entries: Vec<_> = i.rating_entries().iter().map(|e| e.0).collect();
        assert_eq!(
            entries,
            ["engine_kw", "battery_kwh", "battery_ah", "mass_kg"]
        );
    }

    #[test]
    fn a_missing_rating_names_the_plant_the_rating_and_who_needs_it() {
        let e = info().require_rating(Rating::Em2Kw, "[cost]").unwrap_err();
        assert_eq!(
            e.to_string(),
            "plant \"p\" does not tell its rating `em2_kw` (kW), which [cost] needs"
        );
    }

    #[test]
    fn set_takes_only_the_kept_keys() {
        let mut r = Ratings::default();
        for key in Ratings::KEYS {
            assert!(r.set(key, 1.0), "{key}");
        }
        assert!(!r.set("battery_kwh", 1.0));
        assert_eq!(r.em1_kw, Some(1.0));
    }
}
