//! Study files: which concepts to compare, on which cycle, under which criterion.
//!
//! A study is a TOML file (see `studies/table1.toml`). Unknown keys are
//! errors naming the key and its line; values out of range are errors naming
//! the key, the value and what was expected. Paths (plant files, a cycle CSV)
//! are relative to the study file's folder.

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use capsimo_hev::{Criterion, DpSettings, FinalSoc};

use crate::error::{FileProblem, StudyError};

/// Most `[[case]]` tables a study may have: each case is a DP run of seconds
/// to minutes, so more is a mistake (a sweep is the tool for many designs).
/// Checked when the study is parsed, before anything runs.
pub const MAX_CASES: usize = 1_000;
/// Most `[[plant]]` tables a study may have (each needs its own maps).
pub const MAX_PLANTS: usize = 100;

/// A whole study, as written in its TOML file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Short name of the study (used in file names and reports).
    pub name: String,
    /// Free text shown in reports.
    #[serde(default)]
    pub description: String,
    /// Shipped cycle name (`capsimo cycles`) or a CSV path.
    pub cycle: String,
    /// Constant DP/QS step h, s.
    #[serde(default = "default_step")]
    pub step_s: f64,
    /// The case results are normalised by, as `"plant/case"`. Default: the
    /// first case of the first plant.
    #[serde(default)]
    pub baseline: Option<String>,
    /// The concepts to compare.
    #[serde(rename = "plant")]
    pub plants: Vec<StudyPlant>,
    /// The optimisation criterion of eq. (6) (defaults of the paper's study).
    #[serde(default)]
    pub criterion: Criterion,
    /// DP grids and memory limit.
    #[serde(default)]
    pub dp: DpSettings,
    /// Map-generation grids and tolerances (defaults suit the reference plants).
    #[serde(default)]
    pub maps: capsimo_qsmodel::MapGrids,
    /// Largest speed error allowed in the forward simulation that gives the
    /// demand, km/h: a plant that cannot follow the cycle closer is an error.
    #[serde(default = "default_speed_error")]
    pub max_speed_error_kmh: f64,
    /// Cases: initial conditions and criterion overrides.
    #[serde(rename = "case")]
    pub cases: Vec<Case>,
    /// A design-space sweep (`capsimo sweep`; [`crate::sweep`]): read
    /// there, ignored by `capsimo run`, which runs the study as written.
    #[serde(default)]
    pub sweep: Option<toml::Table>,
}

fn default_step() -> f64 {
    1.0
}

fn default_speed_error() -> f64 {
    3.0
}

/// One concept of a study.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyPlant {
    /// Name used in tables and results (e.g. `"combined"`).
    pub name: String,
    /// Plant file, relative to the study file. Only a plant supplied from
    /// Python (an object, not a file) may leave it out.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// This plant's own initial soc and soc constraints (e.g. a plug-in
    /// variant that starts full and may deplete), between the study's
    /// `[criterion]` and a case's overrides.
    #[serde(default)]
    pub criterion: PlantCriterion,
}

/// The criterion keys one plant may set for itself (`[[plant]]`'s
/// `criterion = { … }`): its initial soc and its soc constraints. Units as
/// in [`Criterion`].
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlantCriterion {
    /// Initial soc, 1.
    pub soc0: Option<f64>,
    /// Target final soc of the charge-sustaining window, 1.
    pub soc_final: Option<f64>,
    /// The final-soc constraint.
    pub final_soc: Option<FinalSoc>,
    /// Lowest final soc of a window, 1.
    pub final_soc_min: Option<f64>,
    /// Highest final soc of a window, 1.
    pub final_soc_max: Option<f64>,
    /// Final-soc floor, 1.
    pub final_soc_floor: Option<f64>,
    /// Hard lower soc bound, 1.
    pub soc_hard_min: Option<f64>,
    /// Hard upper soc bound, 1.
    pub soc_hard_max: Option<f64>,
}

impl PlantCriterion {
    /// `base` with this plant's keys applied.
    pub fn apply(&self, base: &Criterion) -> Criterion {
        Criterion {
            soc0: self.soc0.unwrap_or(base.soc0),
            soc_final: self.soc_final.or(base.soc_final),
            final_soc: self.final_soc.unwrap_or(base.final_soc),
            final_soc_min: self.final_soc_min.or(base.final_soc_min),
            final_soc_max: self.final_soc_max.or(base.final_soc_max),
            final_soc_floor: self.final_soc_floor.or(base.final_soc_floor),
            soc_hard_min: self.soc_hard_min.or(base.soc_hard_min),
            soc_hard_max: self.soc_hard_max.or(base.soc_hard_max),
            ..*base
        }
    }
}

impl StudyFile {
    /// The criterion of case `case` on plant `plant` (indices): the study's
    /// `[criterion]`, then the plant's keys, then the case's overrides.
    pub fn criterion_of(&self, plant: usize, case: usize) -> Criterion {
        self.cases[case].criterion(&self.plants[plant].criterion.apply(&self.criterion))
    }
}

/// One case: initial conditions and overrides of the criterion.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name used in tables and results (e.g. `"cold"`).
    pub name: String,
    /// Initial coolant temperature, °C.
    pub t0_c: f64,
    /// Override of c1, 1/kg.
    #[serde(default)]
    pub c1_fuel_per_kg: Option<f64>,
    /// Override of c2.
    #[serde(default)]
    pub c2_soc_window: Option<f64>,
    /// Override of c3.
    #[serde(default)]
    pub c3_engine_switch: Option<f64>,
    /// Override of c4.
    #[serde(default)]
    pub c4_gear_shift: Option<f64>,
    /// Override of c5.
    #[serde(default)]
    pub c5_terminal_soc: Option<f64>,
    /// Override of the initial soc, fraction.
    #[serde(default)]
    pub soc0: Option<f64>,
    /// Override of the target final soc, fraction.
    #[serde(default)]
    pub soc_final: Option<f64>,
    /// Override of the final-soc constraint (`sustaining`, `window`, `free`).
    #[serde(default)]
    pub final_soc: Option<FinalSoc>,
    /// Override of the window's lowest final soc, fraction.
    #[serde(default)]
    pub final_soc_min: Option<f64>,
    /// Override of the window's highest final soc, fraction.
    #[serde(default)]
    pub final_soc_max: Option<f64>,
    /// Override of the final-soc floor, fraction.
    #[serde(default)]
    pub final_soc_floor: Option<f64>,
    /// Override of the CO2 weight, 1/g.
    #[serde(default)]
    pub c_co2_per_g: Option<f64>,
    /// Override of the energy-cost weight, per money unit.
    #[serde(default)]
    pub c_energy_cost: Option<f64>,
    /// Override of the wear weight, 1/(A·h).
    #[serde(default)]
    pub c_wear_per_ah: Option<f64>,
    /// Override of the wear term's soc stress, 1.
    #[serde(default)]
    pub wear_soc_stress: Option<f64>,
    /// Override of the engine-out NOx weight, 1/g.
    #[serde(default)]
    pub c_nox_per_g: Option<f64>,
    /// Override of the engine-out HC weight, 1/g.
    #[serde(default)]
    pub c_hc_per_g: Option<f64>,
    /// Override of the engine-out CO weight, 1/g.
    #[serde(default)]
    pub c_co_per_g: Option<f64>,
}

impl Case {
    /// The study's criterion with this case's overrides applied.
    pub fn criterion(&self, base: &Criterion) -> Criterion {
        Criterion {
            c1_fuel_per_kg: self.c1_fuel_per_kg.unwrap_or(base.c1_fuel_per_kg),
            c2_soc_window: self.c2_soc_window.unwrap_or(base.c2_soc_window),
            c3_engine_switch: self.c3_engine_switch.unwrap_or(base.c3_engine_switch),
            c4_gear_shift: self.c4_gear_shift.unwrap_or(base.c4_gear_shift),
            c5_terminal_soc: self.c5_terminal_soc.unwrap_or(base.c5_terminal_soc),
            c_co2_per_g: self.c_co2_per_g.unwrap_or(base.c_co2_per_g),
            c_energy_cost: self.c_energy_cost.unwrap_or(base.c_energy_cost),
            c_wear_per_ah: self.c_wear_per_ah.unwrap_or(base.c_wear_per_ah),
            wear_soc_stress: self.wear_soc_stress.unwrap_or(base.wear_soc_stress),
            c_nox_per_g: self.c_nox_per_g.unwrap_or(base.c_nox_per_g),
            c_hc_per_g: self.c_hc_per_g.unwrap_or(base.c_hc_per_g),
            c_co_per_g: self.c_co_per_g.unwrap_or(base.c_co_per_g),
            // The soc keys a case shares with a plant, applied the plant's way.
            ..PlantCriterion {
                soc0: self.soc0,
                soc_final: self.soc_final,
                final_soc: self.final_soc,
                final_soc_min: self.final_soc_min,
                final_soc_max: self.final_soc_max,
                final_soc_floor: self.final_soc_floor,
                ..PlantCriterion::default()
            }
            .apply(base)
        }
    }
}

/// A loaded, validated study: the file's content plus where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// The parsed file.
    pub file: StudyFile,
    /// The study file's path.
    pub path: PathBuf,
    /// The TOML text as read (stored in results files).
    pub text: String,
}

impl Study {
    /// Reads, parses and validates a study file (its plant files must exist).
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            StudyError::new(
                path,
                FileProblem::Unreadable {
                    cause: e.to_string(),
                },
            )
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates study text; `path` names the source in errors and
    /// anchors relative paths, against which the plant files must exist.
    pub fn from_toml(text: &str, path: &Path) -> Result<Study, StudyError> {
        let study = Self::parse(text, path)?;
        study.check_plant_files()?;
        Ok(study)
    }

    /// Parses and validates study text without looking at the file system
    /// (e.g. the study stored in a results file, whose plant files may be
    /// elsewhere).
    pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
        let file: StudyFile = toml::from_str(text).map_err(|e| {
            StudyError::new(
                path,
                FileProblem::Toml(Box::new(capsimo_plant::error::TomlProblem::new(text, &e))),
            )
        })?;
        let study = Study {
            file,
            path: path.to_path_buf(),
            text: text.to_string(),
        };
        study.validate()?;
        Ok(study)
    }

    /// The folder relative paths are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// A plant's file resolved against the study's folder (`None` when the
    /// entry has none).
    pub fn plant_path(&self, plant: &StudyPlant) -> Option<PathBuf> {
        let file = plant.file.as_ref()?;
        Some(if file.is_absolute() {
            file.clone()
        } else {
            self.base_dir().join(file)
        })
    }

    /// The cycle argument resolved: a shipped name stays as it is, a path is
    /// made relative to the study's folder.
    pub fn cycle_arg(&self) -> String {
        if capsimo_plant::Cycle::shipped_description(&self.file.cycle).is_some() {
            return self.file.cycle.clone();
        }
        let p = Path::new(&self.file.cycle);
        if p.is_absolute() {
            self.file.cycle.clone()
        } else {
            self.base_dir().join(p).display().to_string()
        }
    }

    /// The baseline as (plant index, case index).
    pub fn baseline(&self) -> Result<(usize, usize), StudyError> {
        let Some(spec) = &self.file.baseline else {
            return Ok((0, 0));
        };
        let bad = || {
            StudyError::invalid(
                &self.path,
                "baseline",
                format!("\"{spec}\""),
                format!(
                    "\"plant/case\" naming one of the plants ({}) and cases ({})",
                    self.file
                        .plants
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                    self.file
                        .cases
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        };
        let (plant, case) = spec.split_once('/').ok_or_else(bad)?;
        let p = self
            .file
            .plants
            .iter()
            .position(|x| x.name == plant)
            .ok_or_else(bad)?;
        let c = self
            .file
            .cases
            .iter()
            .position(|x| x.name == case)
            .ok_or_else(bad)?;
        Ok((p, c))
    }

    /// Checks that every plant file named exists.
    pub fn check_plant_files(&self) -> Result<(), StudyError> {
        for plant in &self.file.plants {
            let (Some(path), Some(file)) = (self.plant_path(plant), &plant.file) else {
                continue;
            };
            if !path.is_file() {
                return Err(StudyError::invalid(
                    &self.path,
                    format!("plant \"{}\" file", plant.name),
                    format!("\"{}\"", file.display()),
                    format!("an existing plant file (looked for {})", path.display()),
                ));
            }
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), StudyError> {
        let f = &self.file;
        let err = |key: &str, value: String, expected: &str| {
            StudyError::invalid(&self.path, key, value, expected)
        };
        // A setting of a table, with the table named in the key.
        let in_table = |table: &str, e: capsimo_hev::InvalidSetting| {
            StudyError::invalid(
                &self.path,
                format!("{table}.{}", e.key),
                e.value,
                e.expected,
            )
        };
        if !(f.step_s.is_finite() && f.step_s > 0.0 && f.step_s <= 10.0) {
            return Err(err("step_s", f.step_s.to_string(), "a step in (0, 10] s"));
        }
        if f.plants.is_empty() {
            return Err(err("plant", "[]".into(), "at least one [[plant]] table"));
        }
        if f.cases.is_empty() {
            return Err(err("case", "[]".into(), "at least one [[case]] table"));
        }
        if f.cases.len() > MAX_CASES {
            return Err(err(
                "case",
                format!("{} [[case]] tables", f.cases.len()),
                &format!("at most {MAX_CASES} cases (the limit on cases per study)"),
            ));
        }
        if f.plants.len() > MAX_PLANTS {
            return Err(err(
                "plant",
                format!("{} [[plant]] tables", f.plants.len()),
                &format!("at most {MAX_PLANTS} plants (the limit on plants per study)"),
            ));
        }
        self.unique_names(f.plants.iter().map(|p| p.name.as_str()), "plant.name")?;
        self.unique_names(f.cases.iter().map(|c| c.name.as_str()), "case.name")?;
        if !(f.max_speed_error_kmh.is_finite() && f.max_speed_error_kmh > 0.0) {
            return Err(err(
                "max_speed_error_kmh",
                f.max_speed_error_kmh.to_string(),
                "a speed error > 0 km/h",
            ));
        }
        f.maps
            .validate()
            .map_err(|e| StudyError::key(&self.path, "[maps]", e.to_string()))?;
        f.criterion
            .validate()
            .map_err(|e| in_table("criterion", e))?;
        for (c, case) in f.cases.iter().enumerate() {
            let table = format!("case \"{}\"", case.name);
            if !(case.t0_c.is_finite() && (-40.0..=130.0).contains(&case.t0_c)) {
                return Err(err(
                    &format!("{table} t0_c"),
                    case.t0_c.to_string(),
                    "a coolant temperature in -40..=130 degC",
                ));
            }
            for (p, plant) in f.plants.iter().enumerate() {
                let table = if plant.criterion == PlantCriterion::default() {
                    table.clone()
                } else {
                    format!("plant \"{}\" {table}", plant.name)
                };
                f.criterion_of(p, c)
                    .validate()
                    .map_err(|e| in_table(&table, e))?;
            }
            let d = &f.dp;
            if case.t0_c < d.coolant_min_c || case.t0_c > d.coolant_max_c {
                return Err(err(
                    &format!("{table} t0_c"),
                    case.t0_c.to_string(),
                    &format!(
                        "a temperature inside the DP grid dp.coolant_min_c..dp.coolant_max_c = {}..{} degC",
                        d.coolant_min_c, d.coolant_max_c
                    ),
                ));
            }
        }
        f.dp.validate().map_err(|e| in_table("dp", e))?;
        f.dp.check_socs_on_grid(&f.criterion)
            .map_err(|e| in_table("criterion", e))?;
        for (p, plant) in f.plants.iter().enumerate() {
            for (c, case) in f.cases.iter().enumerate() {
                let table = if plant.criterion == PlantCriterion::default() {
                    format!("case \"{}\"", case.name)
                } else {
                    format!("plant \"{}\" case \"{}\"", plant.name, case.name)
                };
                f.dp.check_socs_on_grid(&f.criterion_of(p, c))
                    .map_err(|e| in_table(&table, e))?;
            }
        }
        self.baseline()?;
        Ok(())
    }

    fn unique_names<'a>(
        &self,
        names: impl Iterator<Item = &'a str>,
        key: &str,
    ) -> Result<(), StudyError> {
        let mut seen = std::collections::BTreeSet::new();
        for name in names {
            if name.is_empty() || name.contains('/') {
                return Err(StudyError::invalid(
                    &self.path,
                    key,
                    format!("\"{name}\""),
                    "a non-empty name without '/'",
                ));
            }
            if !seen.insert(name) {
                return Err(StudyError::invalid(
                    &self.path,
                    key,
                    format!("\"{name}\""),
                    "unique names, this one is repeated",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const GOOD: &str = r#"
name = "t"
cycle = "nedc"
baseline = "b/cold"

[[plant]]
name = "a"
file = "a.toml"

[[plant]]
name = "b"
file = "a.toml"

[criterion]
c3_engine_switch = 1.0

[[case]]
name = "cold"
t0_c = 30.0

[[case]]
name = "free"
t0_c = 30.0
c3_engine_switch = 0.0
c4_gear_shift = 0.0
"#;

    fn load(text: &str) -> Result<Study, StudyError> {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "a.toml", "");
        let path = write(dir.path(), "study.toml", text);
        Study::load(&path)
    }

    fn message(text: &str) -> String {
        load(text).unwrap_err().to_string()
    }

    #[test]
    fn a_good_study_loads_with_defaults_and_overrides() {
        let s = load(GOOD).unwrap();
        assert_eq!(s.file.step_s, 1.0);
        assert_eq!(s.baseline().unwrap(), (1, 0));
        let free = s.file.cases[1].criterion(&s.file.criterion);
        assert_eq!(free.c3_engine_switch, 0.0);
        assert_eq!(free.c4_gear_shift, 0.0);
        assert_eq!(free.c1_fuel_per_kg, 1000.0);
        let cold = s.file.cases[0].criterion(&s.file.criterion);
        assert_eq!(cold.c3_engine_switch, 1.0);
        assert!(s.plant_path(&s.file.plants[0]).unwrap().ends_with("a.toml"));
        assert_eq!(s.cycle_arg(), "nedc");
    }

    #[test]
    fn unknown_keys_are_named_with_their_line() {
        let text = GOOD.replace("c3_engine_switch = 1.0", "c3_engine_switch = 1.0\nc9 = 2");
        let m = message(&text);
        assert!(m.contains("unknown field `c9`"), "{m}");
        assert!(m.contains("line 16"), "{m}");
        assert!(m.contains("study.toml"), "{m}");
        let m = message(&GOOD.replace(
            "t0_c = 30.0\n\n[[case]]",
            "t0_c = 30.0\ncolour = 1\n\n[[case]]",
        ));
        assert!(m.contains("unknown field `colour`"), "{m}");
    }

    #[test]
    fn bad_values_name_key_value_and_expectation() {
        let cases = [
            (
                GOOD.replace("name = \"t\"", "name = \"t\"\nstep_s = -1"),
                "step_s = -1",
            ),
            (
                GOOD.replace("c3_engine_switch = 1.0", "c3_engine_switch = -1.0"),
                "criterion.c3_engine_switch = -1",
            ),
            (
                GOOD.replace("c3_engine_switch = 1.0", "soc_min = 0.7"),
                "soc_min, soc_max = 0.7, 0.6",
            ),
            (
                GOOD.replace("t0_c = 30.0\n\n", "t0_c = 300.0\n\n"),
                "case \"cold\" t0_c = 300",
            ),
            (
                GOOD.replace("t0_c = 30.0\n\n", "t0_c = 15.0\n\n"),
                "inside the DP grid",
            ),
            (
                GOOD.replace("baseline = \"b/cold\"", "baseline = \"c/cold\""),
                "baseline = \"c/cold\"",
            ),
            (
                GOOD.replace("name = \"b\"", "name = \"a\""),
                "plant.name = \"a\": expected unique",
            ),
            (
                GOOD.replace(
                    "file = \"a.toml\"\n\n[[plant]]",
                    "file = \"missing.toml\"\n\n[[plant]]",
                ),
                "an existing plant file",
            ),
            (
                format!("{GOOD}\n[dp]\nsoc_points = 1\n"),
                "dp.soc_points = 1",
            ),
        ];
        for (text, expected) in cases {
            let m = message(&text);
            assert!(m.contains(expected), "expected `{expected}` in: {m}");
        }
    }

    #[test]
    fn bad_final_soc_constraints_name_key_value_and_expectation() {
        let with = |keys: &str| {
            GOOD.replace(
                "c3_engine_switch = 1.0",
                &format!("c3_engine_switch = 1.0\n{keys}"),
            )
        };
        let cases = [
            (
                with("final_soc = \"fre\""),
                vec![
                    "criterion.final_soc: unknown variant `fre`",
                    "`sustaining`, `window`, `free`",
                    "line 16",
                ],
            ),
            (
                with("final_soc = \"free\""),
                vec![
                    "criterion.final_soc_floor = (missing)",
                    "with final_soc = \"free\"",
                ],
            ),
            (
                with("final_soc = \"free\"\nfinal_soc_floor = 0.2"),
                vec![
                    "criterion.final_soc_floor = 0.2",
                    "inside the DP grid 0.3..0.7",
                ],
            ),
            (
                with("final_soc = \"free\"\nfinal_soc_floor = 1.5"),
                vec!["criterion.final_soc_floor = 1.5", "a soc in (0, 1)"],
            ),
            (
                with("final_soc = \"window\"\nfinal_soc_min = 0.45"),
                vec!["criterion.final_soc_max = (missing)"],
            ),
            (
                with("final_soc = \"window\"\nfinal_soc_min = 0.5\nfinal_soc_max = 0.45"),
                vec![
                    "criterion.final_soc_min, final_soc_max = 0.5, 0.45",
                    "final_soc_min < final_soc_max",
                ],
            ),
            (
                with("soc_hard_min = 0.55"),
                vec!["criterion.soc0 = 0.5", "within the hard bounds 0.55..inf"],
            ),
            (
                with("charger_efficiency = 1.2"),
                vec![
                    "criterion.charger_efficiency = 1.2",
                    "an efficiency in (0, 1]",
                ],
            ),
            (
                with("co2_per_kg_fuel = -3"),
                vec![
                    "criterion.co2_per_kg_fuel = -3",
                    "a CO2 mass per fuel mass >= 0 kg/kg",
                ],
            ),
            (
                with("c_wear_per_ah = -1"),
                vec!["criterion.c_wear_per_ah = -1", "a finite weight >= 0"],
            ),
            (
                with("soc_hard_max = -0.1"),
                vec!["criterion.soc_hard_max = -0.1", "a soc in [0, 1]"],
            ),
            (
                with("c_nox_per_g = -1"),
                vec!["criterion.c_nox_per_g = -1", "a finite weight >= 0"],
            ),
            (
                with("wear_soc_stress = -2"),
                vec!["criterion.wear_soc_stress = -2", "a finite weight >= 0"],
            ),
            (
                GOOD.replace("t0_c = 30.0\n\n", "t0_c = 30.0\nc_co_per_g = -0.5\n\n"),
                vec!["case \"cold\".c_co_per_g = -0.5", "a finite weight >= 0"],
            ),
        ];
        for (text, expected) in cases {
            let m = message(&text);
            for e in expected {
                assert!(m.contains(e), "expected `{e}` in: {m}");
            }
        }
    }

    #[test]
    fn a_case_overrides_the_final_soc_constraint() {
        let text = GOOD.replace(
            "t0_c = 30.0\n\n",
            "t0_c = 30.0\nfinal_soc = \"free\"\nfinal_soc_floor = 0.35\n\n",
        );
        let s = load(&text).unwrap();
        let cold = s.file.cases[0].criterion(&s.file.criterion);
        assert_eq!(cold.final_soc, FinalSoc::Free);
        assert_eq!(cold.final_window(), (0.35, f64::INFINITY));
        assert_eq!(cold.terminal_cost(0.35), 0.0);
        let other = s.file.cases[1].criterion(&s.file.criterion);
        assert_eq!(other.final_soc, FinalSoc::Sustaining);
    }

    #[test]
    fn a_plant_sets_its_own_initial_soc_and_constraint_between_study_and_case() {
        let text = GOOD.replace(
            "name = \"b\"\nfile = \"a.toml\"",
            "name = \"b\"\nfile = \"a.toml\"\ncriterion = { soc0 = 0.6, final_soc = \"free\", final_soc_floor = 0.35 }",
        );
        let s = load(&text).unwrap();
        let (a, b) = (s.file.criterion_of(0, 0), s.file.criterion_of(1, 0));
        assert_eq!((a.soc0, a.final_soc), (0.5, FinalSoc::Sustaining));
        assert_eq!(
            (b.soc0, b.final_soc, b.final_soc_floor),
            (0.6, FinalSoc::Free, Some(0.35))
        );
        // The case's overrides still apply on top.
        assert_eq!(s.file.criterion_of(1, 1).c3_engine_switch, 0.0);
        // Errors name the plant and the key.
        let m = message(&text.replace("final_soc_floor = 0.35", "final_soc_floor = 0.1"));
        assert!(
            m.contains("plant \"b\" case \"cold\".final_soc_floor = 0.1"),
            "{m}"
        );
        assert!(m.contains("inside the DP grid"), "{m}");
        let m = message(&text.replace("soc0 = 0.6,", "soc_0 = 0.6,"));
        assert!(m.contains("unknown field `soc_0`"), "{m}");
    }

    #[test]
    fn missing_required_keys_are_named() {
        let m = message(&GOOD.replace("cycle = \"nedc\"\n", ""));
        assert!(m.contains("missing field `cycle`"), "{m}");
    }
}
