//! Study files: which concepts to compare, on which cycle, under which criterion.
//!
//! A study is a TOML file (see `studies/table1.toml`). Unknown keys are
//! errors naming the key and its line; values out of range are errors naming
//! the key, the value and what was expected. Paths (plant files, a cycle CSV)
//! are relative to the study file's folder.

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use capsimo_hev::{Criterion, CriterionLayer, DpSettings, FinalSoc};

use crate::error::{FileProblem, StudyError};

mod case;
mod refs;
pub use case::Case;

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
    /// The study's layer of the optimisation criterion of eq. (6), over
    /// [`Criterion::default`] (the paper's study).
    #[serde(default)]
    pub criterion: CriterionLayer,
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
    /// Performance tests run on every plant before its maps
    /// (`[performance]`; docs/requirements.md). Given only
    /// `[requirements]`, the default tests run.
    #[serde(default)]
    pub performance: Option<capsimo_performance::PerformanceSpec>,
    /// What a plant must achieve (`[requirements]`): a plant that misses
    /// one is reported so, and its DP is skipped unless `evaluate_failing`.
    #[serde(default)]
    pub requirements: Option<capsimo_performance::Requirements>,
    /// Component cost (`[cost]`: a preset and overrides; docs/cost.md).
    #[serde(default)]
    pub cost: Option<capsimo_cost::CostSpec>,
    /// Total cost of ownership per case (`[tco]`; needs `[cost]`).
    #[serde(default)]
    pub tco: Option<capsimo_cost::TcoSpec>,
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

/// Puts every key of `over` into `base`, descending into tables both have.
fn merge_tables(base: &mut toml::Table, over: &toml::Table) {
    for (key, value) in over {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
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
    /// This plant's own criterion keys (e.g. a plug-in variant that starts
    /// full and may deplete), between the study's `[criterion]` and a case's.
    #[serde(default)]
    pub criterion: CriterionLayer,
    /// Wall-time limit of one plant call (`reset`, `advance`), s: a call
    /// that takes longer fails this plant (once it returns: an in-process
    /// call cannot be interrupted; an isolated FMU's own `call_timeout_s`
    /// kills a call that never returns). `None`: no limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub call_timeout_s: Option<f64>,
    /// This plant's own map grids over the study's `[maps]`, key by key
    /// (e.g. `maps = { em1.tau_em1_nm = { start = -200.0, stop = 200.0, n = 21 } }`
    /// for a series car's generator, whose torque the study's grid does not
    /// reach). `None`: the study's grids.
    #[serde(default)]
    pub maps: Option<toml::Table>,
}

impl StudyFile {
    /// The map grids of plant `plant` (index): the study's `[maps]` with the
    /// plant's own `maps` keys over them (merged table by table).
    pub fn maps_of(
        &self,
        plant: usize,
    ) -> Result<capsimo_qsmodel::MapGrids, capsimo_qsmodel::QsError> {
        let Some(own) = &self.plants[plant].maps else {
            return Ok(self.maps.clone());
        };
        let study = self.maps.to_toml_string()?;
        let mut grids: toml::Table =
            toml::from_str(&study).map_err(|e| capsimo_qsmodel::QsError::Config {
                key: "maps".into(),
                message: e.to_string(),
            })?;
        merge_tables(&mut grids, own);
        let text = toml::to_string(&grids).map_err(|e| capsimo_qsmodel::QsError::Config {
            key: "maps".into(),
            message: e.to_string(),
        })?;
        capsimo_qsmodel::MapGrids::from_toml_str(&text)
    }

    /// The criterion of case `case` on plant `plant` (indices): the
    /// defaults, then the study's `[criterion]`, then the plant's keys, then
    /// the case's: the one place where the layers meet.
    pub fn criterion_of(&self, plant: usize, case: usize) -> Criterion {
        self.criterion_layers(Some(plant), Some(case))
    }

    /// The layers up to the study's (`None`, `None`), a plant's or a case's.
    fn criterion_layers(&self, plant: Option<usize>, case: Option<usize>) -> Criterion {
        let mut c = Criterion::default().with(&self.criterion);
        if let Some(p) = plant {
            c = c.with(&self.plants[p].criterion);
        }
        if let Some(k) = case {
            c = c.with(&self.cases[k].criterion);
        }
        c
    }

    /// The study's criterion alone: the defaults and `[criterion]`.
    pub fn study_criterion(&self) -> Criterion {
        self.criterion_layers(None, None)
    }

    /// Plant `plant`'s criterion before any case's keys (its demand run
    /// starts at this `soc0`).
    pub fn plant_criterion(&self, plant: usize) -> Criterion {
        self.criterion_layers(Some(plant), None)
    }

    /// The criterion of every (plant, case), plant-major: index
    /// `plant * cases + case`, as the results' cases.
    pub fn criteria(&self) -> Vec<Criterion> {
        (0..self.plants.len())
            .flat_map(|p| (0..self.cases.len()).map(move |c| self.criterion_of(p, c)))
            .collect()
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
        let text = StudyError::read_text(path)?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates study text; `path` names the source in errors and
    /// anchors relative paths, against which the plant files must exist.
    pub fn from_toml(text: &str, path: &Path) -> Result<Study, StudyError> {
        let study = Self::parse(text, path)?;
        study.check_plant_files()?;
        study.check_case_cycles()?;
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
        for (i, p) in f.plants.iter().enumerate() {
            if let Some(limit) = p.call_timeout_s
                && !(limit.is_finite() && limit > 0.0)
            {
                return Err(err(
                    &format!("plant[{i}].call_timeout_s"),
                    limit.to_string(),
                    "a wall-time limit > 0 s per plant call",
                ));
            }
        }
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
        for (p, plant) in f.plants.iter().enumerate() {
            f.maps_of(p).map_err(|e| {
                StudyError::key(
                    &self.path,
                    format!("[[plant]] \"{}\": maps", plant.name),
                    e.to_string(),
                )
            })?;
        }
        let criteria = f.criteria();
        self.validate_cases(&criteria)?;
        self.validate_dp(&criteria)?;
        self.baseline()?;
        for c in 0..f.cases.len() {
            self.case_baseline(c)?;
        }
        self.validate_assessment()
    }

    /// `[performance]`, `[requirements]`, `[cost]` and `[tco]`, each error
    /// naming its table (and the key inside it).
    fn validate_assessment(&self) -> Result<(), StudyError> {
        let f = &self.file;
        let key = |table: &str, e: &dyn std::fmt::Display| {
            StudyError::key(&self.path, table, e.to_string())
        };
        if let Some(p) = &f.performance {
            p.validate().map_err(|e| key("[performance]", &e))?;
        }
        if let Some(r) = &f.requirements {
            r.validate().map_err(|e| key("[requirements]", &e))?;
        }
        if let Some(c) = &f.cost {
            c.resolve().map_err(|e| key("[cost]", &e))?;
        }
        if let Some(t) = &f.tco {
            t.validate().map_err(|e| key("[tco]", &e))?;
            if f.cost.is_none() {
                return Err(StudyError::invalid(
                    &self.path,
                    "tco",
                    "[tco] without [cost]".to_string(),
                    "a [cost] table too: the TCO adds the component cost",
                ));
            }
        }
        Ok(())
    }

    /// A setting of a table, with the table named in the key.
    fn in_table(&self, table: &str, e: capsimo_hev::InvalidSetting) -> StudyError {
        StudyError::invalid(
            &self.path,
            format!("{table}.{}", e.key),
            e.value,
            e.expected,
        )
    }

    /// How errors name a case's criterion: `case "NAME"`, with the plant
    /// in front where the plant sets keys of its own.
    fn case_table(&self, plant: usize, case: usize) -> String {
        let (plant, case) = (&self.file.plants[plant], &self.file.cases[case]);
        if plant.criterion == CriterionLayer::default() {
            format!("case \"{}\"", case.name)
        } else {
            format!("plant \"{}\" case \"{}\"", plant.name, case.name)
        }
    }

    /// The study's criterion, every case's initial temperature and every
    /// (plant, case)'s criterion (`criteria`, plant-major).
    fn validate_cases(&self, criteria: &[Criterion]) -> Result<(), StudyError> {
        let f = &self.file;
        f.study_criterion()
            .validate()
            .map_err(|e| self.in_table("criterion", e))?;
        for (c, case) in f.cases.iter().enumerate() {
            let table = format!("case \"{}\"", case.name);
            let bad_t0 = |expected: String| {
                StudyError::invalid(
                    &self.path,
                    format!("{table} t0_c"),
                    case.t0_c.to_string(),
                    expected,
                )
            };
            if !(case.t0_c.is_finite() && (-40.0..=130.0).contains(&case.t0_c)) {
                return Err(bad_t0("a coolant temperature in -40..=130 degC".into()));
            }
            for p in 0..f.plants.len() {
                criteria[p * f.cases.len() + c]
                    .validate()
                    .map_err(|e| self.in_table(&self.case_table(p, c), e))?;
            }
            let d = &f.dp;
            if case.t0_c < d.coolant_min_c || case.t0_c > d.coolant_max_c {
                return Err(bad_t0(format!(
                    "a temperature inside the DP grid dp.coolant_min_c..dp.coolant_max_c = {}..{} degC",
                    d.coolant_min_c, d.coolant_max_c
                )));
            }
        }
        Ok(())
    }

    /// The DP settings, and every soc a criterion names on the DP's grid.
    fn validate_dp(&self, criteria: &[Criterion]) -> Result<(), StudyError> {
        let f = &self.file;
        f.dp.validate().map_err(|e| self.in_table("dp", e))?;
        f.dp.check_socs_on_grid(&f.study_criterion())
            .map_err(|e| self.in_table("criterion", e))?;
        for (j, criterion) in criteria.iter().enumerate() {
            let (p, c) = (j / f.cases.len(), j % f.cases.len());
            f.dp.check_socs_on_grid(criterion)
                .map_err(|e| self.in_table(&self.case_table(p, c), e))?;
        }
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
        let free = s.file.criterion_of(0, 1);
        assert_eq!(free.c3_engine_switch, 0.0);
        assert_eq!(free.c4_gear_shift, 0.0);
        assert_eq!(free.c1_fuel_per_kg, 1000.0);
        let cold = s.file.criterion_of(0, 0);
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
        assert!(
            m.contains("line 20") && m.contains("case[0].colour"),
            "a case's unknown key keeps its place: {m}"
        );
        // A case's criterion key of the wrong kind is named where it is.
        let m = message(&GOOD.replace(
            "t0_c = 30.0\n\n[[case]]",
            "t0_c = 30.0\nfinal_soc = \"fre\"\n\n[[case]]",
        ));
        assert!(
            m.contains("unknown variant `fre`") && m.contains("line 20"),
            "{m}"
        );
    }

    #[test]
    fn a_case_without_its_name_or_t0_is_named_with_its_line() {
        let m = message(&GOOD.replace("name = \"cold\"\nt0_c = 30.0\n", "name = \"cold\"\n"));
        assert!(
            m.contains("missing field `t0_c`") && m.contains("line 17, column 1"),
            "{m}"
        );
        let m = message(&GOOD.replace("name = \"cold\"\nt0_c = 30.0\n", "t0_c = 30.0\n"));
        assert!(
            m.contains("missing field `name`") && m.contains("line 17, column 1"),
            "{m}"
        );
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
                GOOD.replace("name = \"b\"", "name = \"b\"\ncall_timeout_s = 0.0"),
                "plant[1].call_timeout_s = 0: expected a wall-time limit > 0 s per plant call",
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
        let cold = s.file.criterion_of(0, 0);
        assert_eq!(cold.final_soc, FinalSoc::Free);
        assert_eq!(cold.final_window(), (0.35, f64::INFINITY));
        assert_eq!(cold.terminal_cost(0.35), 0.0);
        let other = s.file.criterion_of(0, 1);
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
    fn a_case_names_its_own_cycle_and_baseline() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "a.toml", "");
        write(dir.path(), "mine.csv", "0,0\n1,1\n");
        let text = GOOD.replace(
            "c4_gear_shift = 0.0\n",
            "c4_gear_shift = 0.0\ncycle = \"mine.csv\"\nbaseline = \"a/free\"\n",
        );
        let text = text.replace("t0_c = 30.0\n\n", "t0_c = 30.0\ncycle = \"HWFET\"\n\n");
        let s = Study::load(&write(dir.path(), "study.toml", &text)).unwrap();
        assert_eq!(s.case_cycle_arg(0), "HWFET");
        assert_eq!(
            s.case_cycle_arg(1),
            dir.path().join("mine.csv").display().to_string()
        );
        assert_eq!(s.cycle_arg(), "nedc");
        assert_eq!(
            (s.case_baseline(0).unwrap(), s.case_baseline(1).unwrap()),
            (None, Some((0, 1)))
        );
        // A case without its own cycle is on the study's.
        let s = load(GOOD).unwrap();
        assert_eq!(s.case_cycle_arg(0), "nedc");
    }

    #[test]
    fn a_bad_case_cycle_or_baseline_names_the_key_before_anything_runs() {
        let cycle = |c: &str| {
            GOOD.replace(
                "c4_gear_shift = 0.0\n",
                &format!("c4_gear_shift = 0.0\ncycle = \"{c}\"\n"),
            )
        };
        for c in ["foo", "missing.csv"] {
            let m = message(&cycle(c));
            assert!(
                m.contains(&format!("case \"free\" cycle = \"{c}\""))
                    && m.contains("expected a shipped cycle name (")
                    && m.contains("hwfet")
                    && m.contains("or a CSV cycle file (looked for"),
                "{m}"
            );
        }
        let m = message(&cycle("1").replace("cycle = \"1\"", "cycle = 1"));
        assert!(
            m.contains("invalid type") && m.contains("case[1].cycle"),
            "{m}"
        );
        let m = message(&GOOD.replace(
            "c4_gear_shift = 0.0\n",
            "c4_gear_shift = 0.0\nbaseline = \"a/warm\"\n",
        ));
        assert!(
            m.contains("case \"free\" baseline = \"a/warm\"")
                && m.contains("naming one of the plants (a, b) and cases (cold, free)"),
            "{m}"
        );
    }

    #[test]
    fn missing_required_keys_are_named() {
        let m = message(&GOOD.replace("cycle = \"nedc\"\n", ""));
        assert!(m.contains("missing field `cycle`"), "{m}");
    }

    #[test]
    fn a_plant_overrides_the_studys_map_grids_key_by_key() {
        let own = "name = \"b\"\nfile = \"a.toml\"\nmaps = { em1.tau_em1_nm = { start = -200.0, stop = 200.0, n = 41 } }\n";
        let text = GOOD.replace("name = \"b\"\nfile = \"a.toml\"\n", own);
        let s = load(&format!(
            "{text}\n[maps.em1]\nsoc = {{ start = 0.3, stop = 0.7, n = 5 }}\n"
        ))
        .unwrap();
        let (a, b) = (s.file.maps_of(0).unwrap(), s.file.maps_of(1).unwrap());
        assert_eq!(a, s.file.maps);
        assert_eq!(
            b.em1.tau_em1_nm,
            capsimo_qsmodel::GridSpec::new(-200.0, 200.0, 41)
        );
        // The rest are the study's, the plant's table's other keys included.
        assert_eq!(b.em1.soc, s.file.maps.em1.soc);
        assert_eq!(b.em1.soc.n, 5);
        assert_eq!(b.ice, a.ice);
        let bad = GOOD.replace(
            "name = \"b\"\nfile = \"a.toml\"\n",
            "name = \"b\"\nfile = \"a.toml\"\nmaps = { em1.tau_em1_nm = { start = 200.0, stop = -200.0, n = 41 } }\n",
        );
        let m = message(&bad);
        assert!(
            m.contains("[[plant]] \"b\": maps") && m.contains("em1.tau_em1_nm"),
            "{m}"
        );
    }
}
