//! What a study's `[performance]`, `[requirements]`, `[cost]` and `[tco]`
//! say about each plant and case: the plant's ratings and performance
//! figures, whether it meets the requirements (and which it missed), its
//! component cost, and each case's total cost of ownership. One set of
//! serde types: the run's, the results file's and `--json`'s.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{CaseResult, StudyResults};

/// One plant's assessment (`--json`'s `assessments`, `/assessments/<plant>`
/// in a results file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantAssessment {
    /// The study's name of the plant.
    pub plant: String,
    /// Every rating the plant tells, by key with its unit in the name
    /// (`engine_kw` kW, `engine_displacement_l` L, `em1_kw`, `em2_kw` kW,
    /// `battery_kwh` kWh, `battery_ah` A·h, `mass_kg` kg).
    pub ratings: BTreeMap<String, f64>,
    /// Every performance figure, by key with its unit in the name
    /// (`accel_0_100_s` s, `top_speed_kmh` km/h, `grade_pct_at_100kmh` %,
    /// `electric_range_km` km); `None` where the test gave no value (its
    /// reason in [`PlantAssessment::performance_errors`]). Empty without
    /// `[performance]` and `[requirements]`.
    pub performance: BTreeMap<String, Option<f64>>,
    /// Why a test gave no value, by figure key.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub performance_errors: BTreeMap<String, String>,
    /// Wall time of the performance tests, s (0 when none ran).
    pub performance_wall_s: f64,
    /// Whether every `[requirements]` entry is met (`None` without
    /// `[requirements]`).
    pub meets_requirements: Option<bool>,
    /// The requirements missed, each with the figure and the limit (e.g.
    /// `accel_0_100_s_max: 14.2 s, required <= 12 s`).
    pub missed: Vec<String>,
    /// Whether the plant's cases were optimised (`false`: it missed a
    /// requirement and `[requirements] evaluate_failing` is off, or it
    /// failed before its DP).
    pub evaluated: bool,
    /// The component cost in the `[cost]` preset's dollars (`engine_usd`,
    /// `em1_usd`, `em2_usd`, `battery_usd`, `total_usd`; markup applied);
    /// `None` without `[cost]`.
    pub component_cost: Option<BTreeMap<String, f64>>,
}

/// The pricing every component cost of a study used (`--json`'s
/// `cost_basis`, the `/cost` group's attributes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CostBasis {
    /// The preset's name.
    pub preset: String,
    /// The dollar year of every price (USD of that year).
    pub dollar_year: u16,
    /// The preset's public source.
    pub source: String,
    /// Every coefficient actually used (the preset's, or the study's
    /// override), by `[cost]` key with its unit in the name
    /// (`engine_usd_per_kw` USD/kW, `engine_usd` USD, `em_usd_per_kw`,
    /// `em_usd`, `battery_usd_per_kwh` USD/kWh, `battery_usd`, `markup` 1).
    pub coefficients: BTreeMap<String, f64>,
}

/// The total cost of ownership of one case (`--json`'s case `tco`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseTco {
    /// Energy cost of the case's optimum per distance: its fuel and net
    /// electricity at the criterion's prices, money units per km (the
    /// criterion's prices are taken to be in the preset's dollars).
    pub energy_cost_per_km: f64,
    /// The energy cost over `[tco] years`, discounted, USD.
    pub energy_discounted_usd: f64,
    /// The plant's component cost, USD.
    pub component_usd: f64,
    /// Component cost plus discounted energy cost, USD.
    pub tco_usd: f64,
    /// TCO per distance driven over the years, USD/km.
    pub tco_usd_per_km: f64,
}

impl StudyResults {
    /// The assessment of plant `plant`, if the study assessed it.
    pub fn assessment(&self, plant: &str) -> Option<&PlantAssessment> {
        self.assessments.iter().find(|a| a.plant == plant)
    }

    /// The TCO of case `c`: `None` without `[tco]` (or without its plant's
    /// component cost).
    pub fn tco(&self, c: &CaseResult) -> Option<CaseTco> {
        let f = &self.study.file;
        let spec = f.tco.as_ref()?;
        let component = *self
            .assessment(&c.plant)?
            .component_cost
            .as_ref()?
            .get("total_usd")?;
        let p = f.plants.iter().position(|p| p.name == c.plant)?;
        let k = f.cases.iter().position(|k| k.name == c.case)?;
        let criterion = f.criterion_of(p, k);
        let info = &self.plant(&c.plant)?.info;
        let litres = capsimo_plant::fuel_litres(c.fuel_g / 1000.0, info.fuel_density_kg_per_m3);
        let kwh = c.metrics.electricity_kwh.unwrap_or(0.0);
        // Per km of the case's own cycle.
        let cycle = self.cycle_named(&c.cycle).unwrap_or_else(|| self.cycle());
        let km = cycle.distance_m() / 1000.0;
        let per_km = criterion.energy_cost(litres, kwh) / km;
        let t = capsimo_cost::tco(component, per_km, spec);
        Some(CaseTco {
            energy_cost_per_km: t.energy_cost_per_km,
            energy_discounted_usd: t.energy_discounted,
            component_usd: t.component_usd,
            tco_usd: t.total,
            tco_usd_per_km: t.cost_per_km,
        })
    }
}

/// The HDF5 form: `/assessments/<plant>` (attrs `performance_wall_s` [s],
/// `meets_requirements` (absent without `[requirements]`), `missed` (one
/// per line), `evaluated`; subgroups `ratings`, `performance`,
/// `performance_errors`, `component_cost` with one attribute per key, the
/// unit in its name), `/cost` (attrs `preset`, `dollar_year`, `source` and
/// every coefficient), and per case `tco_*` attributes.
pub(super) mod h5 {
    use std::collections::BTreeMap;

    use capsimo_files::h5::{read_attr, read_str_attr, write_attr, write_str_attr};

    use super::{CaseTco, CostBasis, PlantAssessment};

    /// Attributes `name → value` of a subgroup `name` of `g`.
    fn write_numbers(
        g: &hdf5::Group,
        name: &str,
        values: &mut dyn Iterator<Item = (&String, f64)>,
    ) -> hdf5::Result<()> {
        let sub = g.create_group(name)?;
        for (key, value) in values {
            write_attr(&sub, key, value)?;
        }
        Ok(())
    }

    /// Every attribute of subgroup `name` of `g` (none if it is absent).
    fn read_numbers(g: &hdf5::Group, name: &str) -> hdf5::Result<BTreeMap<String, f64>> {
        let Ok(sub) = g.group(name) else {
            return Ok(BTreeMap::new());
        };
        sub.attr_names()?
            .into_iter()
            .map(|k| Ok((k.clone(), read_attr::<f64>(&sub, &k)?)))
            .collect()
    }

    /// Writes `assessments` and `basis` into `file`.
    pub fn write(
        file: &hdf5::Group,
        assessments: &[PlantAssessment],
        basis: Option<&CostBasis>,
    ) -> hdf5::Result<()> {
        if !assessments.is_empty() {
            let all = file.create_group("assessments")?;
            for a in assessments {
                let g = all.create_group(&a.plant)?;
                write_attr(&g, "performance_wall_s", a.performance_wall_s)?;
                if let Some(meets) = a.meets_requirements {
                    write_attr(&g, "meets_requirements", u64::from(meets))?;
                }
                write_str_attr(&g, "missed", &a.missed.join("\n"))?;
                write_attr(&g, "evaluated", u64::from(a.evaluated))?;
                write_numbers(&g, "ratings", &mut a.ratings.iter().map(|(k, v)| (k, *v)))?;
                write_numbers(
                    &g,
                    "performance",
                    &mut a
                        .performance
                        .iter()
                        .map(|(k, v)| (k, v.unwrap_or(f64::NAN))),
                )?;
                let errors = g.create_group("performance_errors")?;
                for (key, message) in &a.performance_errors {
                    write_str_attr(&errors, key, message)?;
                }
                if let Some(cost) = &a.component_cost {
                    write_numbers(&g, "component_cost", &mut cost.iter().map(|(k, v)| (k, *v)))?;
                }
            }
        }
        if let Some(b) = basis {
            let g = file.create_group("cost")?;
            write_str_attr(&g, "preset", &b.preset)?;
            write_attr(&g, "dollar_year", u64::from(b.dollar_year))?;
            write_str_attr(&g, "source", &b.source)?;
            for (key, value) in &b.coefficients {
                write_attr(&g, key, *value)?;
            }
        }
        Ok(())
    }

    /// The assessments and cost basis of `file` (none in older files).
    pub fn read(file: &hdf5::Group) -> hdf5::Result<(Vec<PlantAssessment>, Option<CostBasis>)> {
        let mut assessments = Vec::new();
        if let Ok(all) = file.group("assessments") {
            for plant in all.member_names()? {
                let g = all.group(&plant)?;
                let errors = g.group("performance_errors")?;
                let missed = read_str_attr(&g, "missed")?;
                assessments.push(PlantAssessment {
                    ratings: read_numbers(&g, "ratings")?,
                    performance: read_numbers(&g, "performance")?
                        .into_iter()
                        .map(|(k, v)| (k, (!v.is_nan()).then_some(v)))
                        .collect(),
                    performance_errors: errors
                        .attr_names()?
                        .into_iter()
                        .map(|k| Ok((k.clone(), read_str_attr(&errors, &k)?)))
                        .collect::<hdf5::Result<_>>()?,
                    performance_wall_s: read_attr(&g, "performance_wall_s")?,
                    meets_requirements: read_attr::<u64>(&g, "meets_requirements")
                        .ok()
                        .map(|v| v != 0),
                    missed: missed.lines().map(str::to_string).collect(),
                    evaluated: read_attr::<u64>(&g, "evaluated")? != 0,
                    component_cost: g
                        .group("component_cost")
                        .is_ok()
                        .then(|| read_numbers(&g, "component_cost"))
                        .transpose()?,
                    plant,
                });
            }
        }
        let basis = match file.group("cost") {
            Err(_) => None,
            Ok(g) => Some(CostBasis {
                preset: read_str_attr(&g, "preset")?,
                dollar_year: u16::try_from(read_attr::<u64>(&g, "dollar_year")?)
                    .map_err(|e| hdf5::Error::from(e.to_string()))?,
                source: read_str_attr(&g, "source")?,
                coefficients: g
                    .attr_names()?
                    .into_iter()
                    .filter(|k| !matches!(k.as_str(), "preset" | "dollar_year" | "source"))
                    .map(|k| Ok((k.clone(), read_attr::<f64>(&g, &k)?)))
                    .collect::<hdf5::Result<_>>()?,
            }),
        };
        Ok((assessments, basis))
    }

    /// A case's TCO attributes, with their units in the names.
    pub fn write_tco(g: &hdf5::Group, tco: &CaseTco) -> hdf5::Result<()> {
        for (name, value) in [
            ("tco_energy_cost_per_km", tco.energy_cost_per_km),
            ("tco_energy_discounted_usd", tco.energy_discounted_usd),
            ("tco_component_usd", tco.component_usd),
            ("tco_usd", tco.tco_usd),
            ("tco_usd_per_km", tco.tco_usd_per_km),
        ] {
            write_attr(g, name, value)?;
        }
        Ok(())
    }
}
