//! The names (and units) of the series and metrics Python sees, each taken
//! from its Rust home: a case's trajectory from
//! [`PowertrainTrajectory::REAL_SERIES`], its replay from
//! [`ReplayTrace::SERIES`], a simulation from the contract's
//! [`Observation::FIELDS`] (and its optional battery power) and the metrics
//! from [`Metrics::entries`]. The
//! getters build their dicts in these orders, and the module constants
//! `capsimo.SERIES` and `capsimo.METRICS` hand the same lists to Python (the
//! stub refers to them instead of listing the names again).

use pyo3::prelude::*;
use pyo3::types::PyDict;

use capsimo::ReplayTrace;
use capsimo::hev::PowertrainTrajectory;
use capsimo::plant::Observation;
use capsimo::results::Metrics;

/// The time column, s: the contract's first observation field (`t`).
pub const TIME: (&str, &str) = Observation::FIELDS[0];

/// The gear series (uint8, 0 = neutral) of a trajectory and of a simulation
/// (one of the contract's [`Observation::FIELDS`]).
pub const GEAR: &str = "gear";

/// The discrete series of a case's trajectory, after the real ones: `gear`
/// (uint8) and `engine_on` (bool).
pub const TRAJECTORY_DISCRETE: [(&str, &str); 2] = [(GEAR, "1"), ("engine_on", "1")];

/// The demanded speed of a simulation, m/s, the column after `t`.
pub const V_DEM: (&str, &str) = ("v_dem", "m/s");

/// `(name, unit)` of `CaseResult.trajectory`, in its order.
pub fn trajectory() -> impl Iterator<Item = (&'static str, &'static str)> {
    PowertrainTrajectory::REAL_SERIES
        .into_iter()
        .chain(TRAJECTORY_DISCRETE)
}

/// `(name, unit)` of `CaseResult.replay`, in its order: the sample time,
/// then the replay's series.
pub fn replay() -> impl Iterator<Item = (&'static str, &'static str)> {
    std::iter::once(TIME).chain(ReplayTrace::SERIES)
}

/// The battery power of a simulation, W (> 0 discharging), the last column:
/// the contract's optional output, a column only for a plant reporting it
/// ([`PlantInfo::reports_battery_power`](capsimo::plant::PlantInfo::reports_battery_power)).
pub const BATTERY_POWER: (&str, &str) = (capsimo::plant::BATTERY_POWER_FIELD, "W");

/// `(name, unit)` of `Simulation.trajectory`, in its order: the
/// observation's fields with the demanded speed after `t`, then the
/// battery power ([`BATTERY_POWER`], only for a plant reporting it).
pub fn simulation() -> impl Iterator<Item = (&'static str, &'static str)> {
    let [first, rest @ ..] = Observation::FIELDS;
    [first, V_DEM]
        .into_iter()
        .chain(rest)
        .chain([BATTERY_POWER])
}

/// The metric names of `CaseResult.metrics` (and `verify["metrics"]`), in
/// the order of [`Metrics::entries`].
pub fn metrics() -> Vec<&'static str> {
    Metrics::default()
        .entries()
        .into_iter()
        .map(|(name, _)| name)
        .collect()
}

/// `capsimo.SERIES`: `{"trajectory": {name: unit}, "replay": {...},
/// "simulation": {...}}`, each in the order of its getter's dict.
pub fn series_dict(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    let groups: [(&str, Vec<(&str, &str)>); 3] = [
        ("trajectory", trajectory().collect()),
        ("replay", replay().collect()),
        ("simulation", simulation().collect()),
    ];
    for (group, columns) in groups {
        let d = PyDict::new(py);
        for (name, unit) in columns {
            d.set_item(name, unit)?;
        }
        out.set_item(group, d)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_simulation_columns_are_the_observation_fields_and_the_demanded_speed() {
        let names: Vec<&str> = simulation().map(|(n, _)| n).collect();
        assert_eq!(names.len(), Observation::FIELDS.len() + 2);
        assert_eq!(names[..2], [TIME.0, V_DEM.0]);
        assert_eq!(names.last(), Some(&"battery_power"));
        assert!(Observation::FIELDS.iter().any(|(n, _)| *n == GEAR));
        assert_eq!(TIME, ("t", "s"));
    }

    #[test]
    fn the_metric_names_are_those_of_the_entries_and_distinct() {
        let names = metrics();
        assert_eq!(names.len(), Metrics::default().entries().len());
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }
}
