//! Every metric of a case, whatever its criterion optimised: fuel, CO2,
//! engine-out NOx, HC and CO, battery charge throughput, net electricity and
//! energy cost — for the QS
//! optimum and, measured the same way, for its replay in the dynamic plant.

use capsimo_hev::Criterion;
use capsimo_plant::{BatteryFacts, PlantInfo, Species, fuel_l_per_100km, fuel_litres};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

/// The metrics of one trajectory (QS optimum or dynamic replay).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Fuel, g.
    pub fuel_g: f64,
    /// Fuel per distance, L/100 km.
    pub fuel_l_per_100km: f64,
    /// CO2, g: tank-to-wheel from the fuel, plus the electricity intensity
    /// times the net battery energy where the plant tells its battery (a
    /// trajectory that ends with more charge is credited).
    pub co2_g: f64,
    /// CO2 per distance, g/km.
    pub co2_g_per_km: f64,
    /// Engine-out NOx, HC and CO (`Species::ALL` order), g; `None` for a
    /// species the plant does not report.
    pub engine_out_g: [Option<f64>; 3],
    /// The same per distance, g/km.
    pub engine_out_g_per_km: [Option<f64>; 3],
    /// Charge throughput `∫|I| dt`, A·h, from the soc changes between
    /// samples; `None` when the plant tells no battery facts.
    pub battery_throughput_ah: Option<f64>,
    /// Net electricity drawn from the battery, kWh (positive: it ended
    /// with less charge); 0 for a plant without a traction battery, `None`
    /// for one that tells no battery facts.
    pub electricity_kwh: Option<f64>,
    /// Energy cost, money units: fuel litres at the fuel price plus the net
    /// electricity, replaced at the plug through the charger, at the
    /// electricity price; `None` without battery facts.
    pub energy_cost: Option<f64>,
}

/// What the metrics are computed from, besides the trajectory.
#[derive(Clone, Copy, Debug)]
pub struct MetricBasis<'a> {
    /// The plant's static facts (fuel density, battery).
    pub plant: &'a PlantInfo,
    /// The case's criterion (CO2 factors, prices).
    pub criterion: &'a Criterion,
    /// Cycle distance, m.
    pub distance_m: f64,
}

impl Metrics {
    /// The metrics of a trajectory with `fuel_g` (g), engine-out NOx, HC and
    /// CO `engine_out_g` (g, `Species::ALL` order; read only for the species
    /// the plant reports) and the soc at every sample time `soc` (1, first
    /// to last).
    pub fn of(basis: MetricBasis<'_>, fuel_g: f64, engine_out_g: [f64; 3], soc: &[f64]) -> Self {
        let c = basis.criterion;
        let km = basis.distance_m / 1000.0;
        let litres = fuel_litres(fuel_g / 1000.0, basis.plant.fuel_density_kg_per_m3);
        let battery: Option<BatteryFacts> = basis.plant.battery;
        let net_dsoc = match (soc.first(), soc.last()) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        };
        // A car without a traction battery draws no electricity: its energy
        // cost is its fuel's.
        let electricity_kwh = if basis.plant.parts.battery {
            battery.map(|b| b.energy_kwh(net_dsoc))
        } else {
            Some(0.0)
        };
        let throughput: f64 = soc.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let co2_g = c.co2_g(fuel_g, electricity_kwh.unwrap_or(0.0));
        let engine_out_g = Species::ALL.map(|s| {
            basis
                .plant
                .emissions
                .contains(&s)
                .then(|| engine_out_g[s.index()])
        });
        Metrics {
            fuel_g,
            fuel_l_per_100km: fuel_l_per_100km(
                fuel_g / 1000.0,
                basis.plant.fuel_density_kg_per_m3,
                basis.distance_m,
            ),
            co2_g,
            co2_g_per_km: co2_g / km,
            engine_out_g,
            engine_out_g_per_km: engine_out_g.map(|g| g.map(|g| g / km)),
            battery_throughput_ah: battery.map(|b| b.charge_ah(throughput)),
            electricity_kwh,
            energy_cost: electricity_kwh.map(|e| c.energy_cost(litres, e)),
        }
    }

    /// The JSON object of `--json` (`metrics`): the keys `fuel_g`,
    /// `fuel_l_per_100km`, `co2_g`, `co2_g_per_km`, `nox_g`, `nox_g_per_km`,
    /// `hc_g`, `hc_g_per_km`, `co_g`, `co_g_per_km`, `battery_throughput_ah`,
    /// `electricity_kwh`, `energy_cost`; a key is absent where the plant
    /// lacks what it needs (the serde form of [`Metrics`]).
    pub fn json(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }

    /// `(name, value)` of every metric, `None` where not available; the
    /// names are those of JSON, HDF5 attributes (with a prefix) and Python.
    pub fn entries(&self) -> [(&'static str, Option<f64>); 13] {
        let ([nox, hc, co], [nox_km, hc_km, co_km]) = (self.engine_out_g, self.engine_out_g_per_km);
        [
            ("fuel_g", Some(self.fuel_g)),
            ("fuel_l_per_100km", Some(self.fuel_l_per_100km)),
            ("co2_g", Some(self.co2_g)),
            ("co2_g_per_km", Some(self.co2_g_per_km)),
            ("nox_g", nox),
            ("nox_g_per_km", nox_km),
            ("hc_g", hc),
            ("hc_g_per_km", hc_km),
            ("co_g", co),
            ("co_g_per_km", co_km),
            ("battery_throughput_ah", self.battery_throughput_ah),
            ("electricity_kwh", self.electricity_kwh),
            ("energy_cost", self.energy_cost),
        ]
    }

    /// The metrics from `(name, value)` pairs as [`Metrics::entries`] gives
    /// them (reading results files back); absent names stay `None` (NaN for
    /// the always-present ones).
    pub fn from_entries(get: impl Fn(&str) -> Option<f64>) -> Self {
        let nan = |k: &str| get(k).unwrap_or(f64::NAN);
        Metrics {
            fuel_g: nan("fuel_g"),
            fuel_l_per_100km: nan("fuel_l_per_100km"),
            co2_g: nan("co2_g"),
            co2_g_per_km: nan("co2_g_per_km"),
            engine_out_g: [get("nox_g"), get("hc_g"), get("co_g")],
            engine_out_g_per_km: [get("nox_g_per_km"), get("hc_g_per_km"), get("co_g_per_km")],
            battery_throughput_ah: get("battery_throughput_ah"),
            electricity_kwh: get("electricity_kwh"),
            energy_cost: get("energy_cost"),
        }
    }
}

/// Written as a map of [`Metrics::entries`] (absent where `None`).
impl Serialize for Metrics {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let entries = self.entries();
        let mut map = s.serialize_map(Some(entries.iter().filter(|e| e.1.is_some()).count()))?;
        for (key, value) in entries {
            if let Some(v) = value {
                map.serialize_entry(key, &v)?;
            }
        }
        map.end()
    }
}

/// Read from a map of [`Metrics::entries`]' names (`null` reads as NaN or
/// absent, as [`Metrics::from_entries`] does).
impl<'de> Deserialize<'de> for Metrics {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let map = std::collections::BTreeMap::<String, Option<f64>>::deserialize(d)?;
        Ok(Metrics::from_entries(|k| map.get(k).copied().flatten()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn plant(battery: Option<BatteryFacts>) -> PlantInfo {
        PlantInfo {
            reports_battery_power: false,
            name: "p".into(),
            gears: 6,
            parts: capsimo_plant::Parts::HYBRID,
            split_commands: true,
            mass_kg: 1400.0,
            fuel_lhv_j_per_kg: 42.6e6,
            fuel_density_kg_per_m3: 745.0,
            battery,
            emissions: vec![Species::Nox],
            ratings: capsimo_plant::Ratings::default(),
            plug_in: false,
        }
    }

    #[test]
    fn metrics_follow_from_fuel_soc_and_the_plants_battery() {
        let battery = BatteryFacts {
            capacity_ah: 10.0,
            nominal_voltage_v: 200.0,
        };
        let info = plant(Some(battery));
        let c = Criterion::default();
        let basis = MetricBasis {
            plant: &info,
            criterion: &c,
            distance_m: 10_000.0,
        };
        // Down 0.1, up 0.05, down 0.05: throughput 0.2, net 0.1 discharged.
        let m = Metrics::of(basis, 745.0, [2.0, 3.0, 4.0], &[0.6, 0.5, 0.55, 0.5]);
        assert!((m.fuel_l_per_100km - 10.0).abs() < 1e-12, "1 L over 10 km");
        assert!((m.battery_throughput_ah.unwrap() - 2.0).abs() < 1e-12);
        let e = m.electricity_kwh.unwrap();
        assert!((e - 0.2).abs() < 1e-12, "0.1 × 10 A·h × 200 V = 0.2 kWh");
        assert!((m.co2_g - (745.0 * 3.17 + 0.2 * 250.0)).abs() < 1e-9);
        assert!((m.co2_g_per_km - m.co2_g / 10.0).abs() < 1e-12);
        assert!((m.energy_cost.unwrap() - (1.80 + 0.2 / 0.9 * 0.30)).abs() < 1e-12);
        assert_eq!(
            m.engine_out_g,
            [Some(2.0), None, None],
            "only reported species"
        );
        assert_eq!(m.engine_out_g_per_km[0], Some(0.2));
        // Ending fuller is credited.
        let up = Metrics::of(basis, 745.0, [0.0; 3], &[0.5, 0.6]);
        assert!(up.electricity_kwh.unwrap() < 0.0 && up.co2_g < 745.0 * 3.17);
        // Round trip through the names.
        let back =
            Metrics::from_entries(|k| m.entries().iter().find(|e| e.0 == k).and_then(|e| e.1));
        assert_eq!(back, m);
    }

    #[test]
    fn without_battery_facts_the_battery_metrics_are_absent() {
        let info = plant(None);
        let c = Criterion::default();
        let m = Metrics::of(
            MetricBasis {
                plant: &info,
                criterion: &c,
                distance_m: 5000.0,
            },
            300.0,
            [1.0, 1.0, 1.0],
            &[0.5, 0.4],
        );
        let j = m.json();
        for key in ["battery_throughput_ah", "electricity_kwh", "energy_cost"] {
            assert!(j.get(key).is_none(), "{key} present: {j}");
        }
        assert_eq!(j["co2_g"], json!(300.0 * 3.17));
        // The plant reports NOx only: HC and CO are absent, not 0.
        assert_eq!(j["nox_g"], json!(1.0));
        assert_eq!(j["nox_g_per_km"], json!(0.2));
        for key in ["hc_g", "hc_g_per_km", "co_g", "co_g_per_km"] {
            assert!(j.get(key).is_none(), "{key} present: {j}");
        }
    }
}
