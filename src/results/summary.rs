//! The typed summaries of a study's results: what `capsimo run --json`
//! prints, Python returns and every sweep record holds, as serde structs
//! that are written and read back the same way (NaN is written as `null`
//! and read back as NaN).

use serde::{Deserialize, Deserializer, Serialize};

use super::{
    CaseResult, CaseTco, CostBasis, Failure, Metrics, PlantAssessment, PlantResults, StudyResults,
};

/// A number that JSON writes as `null` when it is NaN (serde_json's rule),
/// read back as NaN.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The replay of one case in the dynamic plant, as summarised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplaySummary {
    /// Fuel of the replay, g.
    #[serde(deserialize_with = "nan_if_null")]
    pub fuel_g: f64,
    /// (replay − QS) / QS fuel, %.
    #[serde(deserialize_with = "nan_if_null")]
    pub discrepancy_pct: f64,
    /// Final soc of the replay, 1.
    #[serde(deserialize_with = "nan_if_null")]
    pub soc_final: f64,
    /// Replay − QS final soc, 1.
    #[serde(deserialize_with = "nan_if_null")]
    pub soc_difference: f64,
    /// Replay fuel corrected by the value of the soc difference, g.
    #[serde(deserialize_with = "nan_if_null")]
    pub fuel_soc_corrected_g: f64,
    /// The corrected discrepancy, %.
    #[serde(deserialize_with = "nan_if_null")]
    pub corrected_discrepancy_pct: f64,
    /// Largest speed error of the replay, km/h.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_speed_error_kmh: f64,
    /// Whether the plant had to force the torque split.
    pub split_forced: bool,
    /// Every metric of the replay.
    pub metrics: Metrics,
}

/// One case of a study, as summarised (`--json`'s `cases`, a sweep
/// record's `cases`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// Plant name.
    pub plant: String,
    /// Case name.
    pub case: String,
    /// The name of the case's cycle (empty in a record written before
    /// cases had cycles).
    #[serde(default)]
    pub cycle: String,
    /// Initial coolant temperature, °C.
    #[serde(deserialize_with = "nan_if_null")]
    pub t0_c: f64,
    /// Fuel of the optimum, g.
    #[serde(deserialize_with = "nan_if_null")]
    pub fuel_g: f64,
    /// Fuel per distance, L/100 km.
    #[serde(deserialize_with = "nan_if_null")]
    pub fuel_l_per_100km: f64,
    /// Fuel / the baseline's fuel, 1.
    #[serde(deserialize_with = "nan_if_null")]
    pub normalized: f64,
    /// Final soc, 1.
    #[serde(deserialize_with = "nan_if_null")]
    pub soc_final: f64,
    /// Engine starts of the optimum, 1.
    pub engine_starts: usize,
    /// Gear shifts of the optimum, 1.
    pub gear_shifts: usize,
    /// Total DP cost (criterion eq. 6 and the terminal cost), 1.
    #[serde(deserialize_with = "nan_if_null")]
    pub cost: f64,
    /// Marginal fuel value of one unit of soc, g.
    #[serde(deserialize_with = "nan_if_null")]
    pub soc_value_g: f64,
    /// Every metric of the optimum.
    pub metrics: Metrics,
    /// The replay in the dynamic plant.
    pub verify: ReplaySummary,
    /// DP wall time, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub dp_wall_s: f64,
    /// The case whose backward pass this one reused, if any.
    pub dp_backward_from: Option<String>,
    /// Memory of the DP, B.
    pub dp_memory_bytes: u64,
    /// State-control evaluations per second of the backward pass, 1/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub dp_evaluations_per_s: f64,
    /// The case's total cost of ownership (`[tco]` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tco: Option<CaseTco>,
}

/// One demand run of a plant, as summarised (`--json`'s `plants[].demands`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemandSummary {
    /// The cycle's name.
    pub cycle: String,
    /// Fuel of the plant's own controller over the cycle, g.
    #[serde(deserialize_with = "nan_if_null")]
    pub own_controller_fuel_g: f64,
    /// Largest speed error of the demand run, km/h.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_speed_error_kmh: f64,
}

/// One plant of a study, as summarised (`--json`'s `plants`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSummary {
    /// Plant name.
    pub plant: String,
    /// Plant file.
    pub file: String,
    /// Fuel of the plant's own controller over its first cycle (the
    /// study's, when a case runs on it), g; every cycle's in `demands`.
    #[serde(deserialize_with = "nan_if_null")]
    pub own_controller_fuel_g: f64,
    /// Largest speed error of that demand run, km/h.
    #[serde(deserialize_with = "nan_if_null")]
    pub demand_max_speed_error_kmh: f64,
    /// The demand run on each cycle its cases use (empty in a record
    /// written before cases had cycles).
    #[serde(default)]
    pub demands: Vec<DemandSummary>,
    /// The map file used.
    pub maps_file: String,
    /// Whether the maps came from the cache.
    pub maps_cached: bool,
    /// Wall time of the map generation (or of reading them), s.
    #[serde(deserialize_with = "nan_if_null")]
    pub maps_wall_s: f64,
}

/// The summary of a whole study (`capsimo run --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    /// The study's name.
    pub study: String,
    /// The name of the study's cycle (its `cycle` key).
    pub cycle: String,
    /// The names of every cycle of the study: its own first, then each
    /// other one a case names.
    #[serde(default)]
    pub cycles: Vec<String>,
    /// Every case, plant-major.
    pub cases: Vec<CaseSummary>,
    /// Every plant.
    pub plants: Vec<PlantSummary>,
    /// The plants and cases that failed while the others went on
    /// (empty when all succeeded).
    #[serde(default)]
    pub failed: Vec<Failure>,
    /// Every plant's ratings, performance figures, requirements and
    /// component cost (`[performance]`, `[requirements]`, `[cost]` only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assessments: Vec<PlantAssessment>,
    /// The pricing of the component costs (`[cost]` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost_basis: Option<CostBasis>,
    /// Wall time of the run, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_s: f64,
}

impl CaseSummary {
    /// The summary of case `c` of `results`.
    pub fn of(results: &StudyResults, c: &CaseResult) -> CaseSummary {
        let v = &c.verify;
        CaseSummary {
            plant: c.plant.clone(),
            case: c.case.clone(),
            cycle: c.cycle.clone(),
            t0_c: c.t0_c,
            fuel_g: c.fuel_g,
            fuel_l_per_100km: c.fuel_l_per_100km,
            normalized: c.normalized,
            soc_final: c.soc_final,
            engine_starts: c.engine_starts,
            gear_shifts: c.gear_shifts,
            cost: c.cost,
            soc_value_g: c.soc_value_g,
            metrics: c.metrics.clone(),
            verify: ReplaySummary {
                fuel_g: v.fuel_g,
                discrepancy_pct: v.discrepancy_pct,
                soc_final: v.soc_final,
                soc_difference: v.soc_difference,
                fuel_soc_corrected_g: v.fuel_soc_corrected_g,
                corrected_discrepancy_pct: v.corrected_discrepancy_pct,
                max_speed_error_kmh: v.max_speed_error_kmh,
                split_forced: v.split_forced,
                metrics: v.metrics.clone(),
            },
            dp_wall_s: c.dp_wall_s,
            dp_backward_from: c.dp_backward_from.clone(),
            dp_memory_bytes: c.dp_memory_bytes,
            dp_evaluations_per_s: c.dp_evaluations_per_s,
            tco: results.tco(c),
        }
    }
}

impl PlantSummary {
    /// The summary of plant `p`.
    pub fn of(p: &PlantResults) -> PlantSummary {
        let first = p.demands.first();
        PlantSummary {
            plant: p.name.clone(),
            file: p.file.display().to_string(),
            own_controller_fuel_g: first.map_or(f64::NAN, |d| d.own_controller_fuel_g),
            demand_max_speed_error_kmh: first.map_or(f64::NAN, |d| d.max_speed_error_kmh),
            demands: p
                .demands
                .iter()
                .map(|d| DemandSummary {
                    cycle: d.cycle.clone(),
                    own_controller_fuel_g: d.own_controller_fuel_g,
                    max_speed_error_kmh: d.max_speed_error_kmh,
                })
                .collect(),
            maps_file: p.maps_file.display().to_string(),
            maps_cached: p.maps_cached,
            maps_wall_s: p.maps_wall_s,
        }
    }
}

impl StudySummary {
    /// The summary of `results`.
    pub fn of(results: &StudyResults) -> StudySummary {
        StudySummary {
            study: results.study.file.name.clone(),
            cycle: results.cycle().name().to_string(),
            cycles: results.cycle_names(),
            cases: results
                .cases
                .iter()
                .map(|c| CaseSummary::of(results, c))
                .collect(),
            plants: results.plants.iter().map(PlantSummary::of).collect(),
            failed: results.failures.clone(),
            assessments: results.assessments.clone(),
            cost_basis: results.cost_basis.clone(),
            wall_s: results.wall_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_summary_round_trips_through_json_with_nan_as_null() {
        let s = CaseSummary {
            plant: "p".into(),
            case: "c".into(),
            cycle: "nedc".into(),
            t0_c: 20.0,
            fuel_g: 400.5,
            fuel_l_per_100km: 4.9,
            normalized: f64::NAN,
            soc_final: 0.5,
            engine_starts: 3,
            gear_shifts: 7,
            cost: 401.0,
            soc_value_g: -12.0,
            metrics: Metrics {
                fuel_g: 400.5,
                engine_out_g: [Some(1.0), None, None],
                battery_throughput_ah: Some(2.0),
                ..Metrics::default()
            },
            verify: ReplaySummary {
                fuel_g: 402.0,
                discrepancy_pct: 0.37,
                soc_final: 0.49,
                soc_difference: -0.01,
                fuel_soc_corrected_g: 401.9,
                corrected_discrepancy_pct: 0.35,
                max_speed_error_kmh: 1.2,
                split_forced: false,
                metrics: Metrics::default(),
            },
            dp_wall_s: 1.5,
            dp_backward_from: None,
            dp_memory_bytes: 1 << 20,
            dp_evaluations_per_s: 5e7,
            tco: None,
        };
        let json = serde_json::to_value(&s).unwrap();
        assert!(json["normalized"].is_null(), "{json}");
        assert!(json["metrics"].get("hc_g").is_none(), "{json}");
        let back: CaseSummary = serde_json::from_value(json).unwrap();
        assert!(back.normalized.is_nan());
        assert_eq!(
            CaseSummary {
                normalized: 0.0,
                ..back
            },
            CaseSummary {
                normalized: 0.0,
                ..s
            }
        );
    }
}
