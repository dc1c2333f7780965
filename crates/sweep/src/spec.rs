//! The `[sweep]` table of a study file: which keys vary, over which values,
//! and how the lists combine (`mode = "grid"`: every combination, the last
//! key fastest; `"zip"`: the lists taken together).
//!
//! A key names what it varies:
//! - `cycle`: the cycle (a shipped name or a CSV path, as the study's `cycle`);
//! - `criterion.KEY`, `dp.KEY`, `maps.KEY`: a key of the study's own tables;
//! - `PLANT.SECTION.KEY` (`PLANT` a `[[plant]]` name): a key of that plant's
//!   file (nested sections too, e.g. `combined.engine.emissions.hc_cold_factor`),
//!   or one of the component scalings of
//!   [`capsimo_plant::reference::sizing`] (`PLANT.engine.power_scale`,
//!   `PLANT.em1.power_scale`, `PLANT.em2.power_scale`).
//!
//! Keys may be quoted (`"combined.battery.cells_in_series" = [50, 75]`) or
//! written as nested tables; both mean the same.

use std::path::Path;

use capsimo::{Study, StudyError};

/// Most variants a `[sweep]` may make: each is a study run of seconds to
/// minutes, so more is a mistake (and a grid's product of list lengths
/// grows fast). Checked on the product of the lists' lengths before any
/// variant is built.
pub const MAX_VARIANTS: usize = 100_000;

/// How the value lists of a sweep combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepMode {
    /// Every combination of the lists (the last key varies fastest).
    Grid,
    /// The lists taken together, element by element (all of one length).
    Zip,
}

/// What one sweep key varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// The study's cycle.
    Cycle,
    /// A key of the study's `[criterion]`, `[dp]` or `[maps]` table:
    /// (table, key).
    Study(String, String),
    /// A key of a plant's file: the `[[plant]]` index and the key's path
    /// below the file's top level (e.g. `["battery", "cells_in_series"]`).
    Plant(usize, Vec<String>),
}

/// One varied key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The key as written in `[sweep]` (dotted), e.g.
    /// `combined.battery.cells_in_series`.
    pub key: String,
    /// What it varies.
    pub target: Target,
    /// Its values, in the order given.
    pub values: Vec<toml::Value>,
}

/// A study's `[sweep]`: its keys and how they combine.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// `grid` or `zip`.
    pub mode: SweepMode,
    /// The varied keys (in the table's key order).
    pub axes: Vec<Axis>,
}

/// The study sections a sweep key may vary.
const STUDY_TABLES: [&str; 3] = ["criterion", "dp", "maps"];

impl SweepSpec {
    /// The `[sweep]` of `study` (`None` when it has none), checked: known
    /// keys, non-empty lists, equal lengths in zip mode. Whether a value is
    /// acceptable is checked when the variants are built (by the plant
    /// file's and the study's own rules).
    pub fn of(study: &Study) -> Result<Option<SweepSpec>, StudyError> {
        let table: toml::Table = study.text.parse().map_err(|e: toml::de::Error| {
            StudyError::key(&study.path, "sweep", e.message().to_string())
        })?;
        let Some(sweep) = table.get("sweep") else {
            return Ok(None);
        };
        let file = &study.path;
        let Some(sweep) = sweep.as_table() else {
            return Err(StudyError::invalid(
                file,
                "sweep",
                sweep,
                "a table of keys and value lists",
            ));
        };
        let mut mode = SweepMode::Grid;
        let mut flat = Vec::new();
        for (key, value) in sweep {
            if key == "mode" {
                mode = parse_mode(file, value)?;
                continue;
            }
            flatten(key, value, &mut flat);
        }
        let mut axes = Vec::with_capacity(flat.len());
        for (key, value) in flat {
            let target = target_of(study, &key)?;
            let values = match value {
                toml::Value::Array(values) if !values.is_empty() => values,
                toml::Value::Array(_) => {
                    return Err(StudyError::invalid(
                        file,
                        sweep_key(&key),
                        "[]",
                        "a non-empty list of values",
                    ));
                }
                other => {
                    return Err(StudyError::invalid(
                        file,
                        sweep_key(&key),
                        other,
                        "a list of values, e.g. [1.0, 1.5]",
                    ));
                }
            };
            axes.push(Axis {
                key,
                target,
                values,
            });
        }
        if axes.is_empty() {
            return Err(StudyError::key(
                file,
                "sweep",
                "no key varies: give at least one key and its list of values",
            ));
        }
        if mode == SweepMode::Zip
            && let Some(a) = axes.iter().find(|a| a.values.len() != axes[0].values.len())
        {
            return Err(StudyError::invalid(
                file,
                sweep_key(&a.key),
                format!("{} values", a.values.len()),
                format!(
                    "as many values as \"{}\" ({}): mode = \"zip\" takes the lists together",
                    axes[0].key,
                    axes[0].values.len()
                ),
            ));
        }
        let spec = SweepSpec { mode, axes };
        spec.check_size(file)?;
        Ok(Some(spec))
    }

    /// Refuses more than [`MAX_VARIANTS`] variants, from the lists' lengths.
    fn check_size(&self, file: &Path) -> Result<(), StudyError> {
        let count = self.variant_count();
        if count <= MAX_VARIANTS {
            return Ok(());
        }
        let lengths: Vec<String> = self
            .axes
            .iter()
            .map(|a| a.values.len().to_string())
            .collect();
        let shape = match self.mode {
            SweepMode::Grid => lengths.join(" x "),
            SweepMode::Zip => format!("zipped lists of {}", lengths[0]),
        };
        let count = match count {
            usize::MAX => "more than 2^64".to_string(),
            n => n.to_string(),
        };
        Err(StudyError::invalid(
            file,
            "sweep",
            format!("{count} variants ({shape})"),
            format!("at most {MAX_VARIANTS} variants (the limit on variants per sweep)"),
        ))
    }

    /// How many variants the sweep makes (saturating at `usize::MAX`),
    /// from the lists' lengths alone.
    pub fn variant_count(&self) -> usize {
        match self.mode {
            SweepMode::Zip => self.axes.first().map_or(0, |a| a.values.len()),
            SweepMode::Grid => self
                .axes
                .iter()
                .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
                .unwrap_or(usize::MAX),
        }
    }

    /// The variants: per variant, the index of each axis's value.
    pub fn combinations(&self) -> Vec<Vec<usize>> {
        match self.mode {
            SweepMode::Zip => (0..self.axes[0].values.len())
                .map(|i| vec![i; self.axes.len()])
                .collect(),
            SweepMode::Grid => {
                let mut out = vec![vec![]];
                for a in &self.axes {
                    out = out
                        .into_iter()
                        .flat_map(|prefix: Vec<usize>| {
                            (0..a.values.len()).map(move |i| {
                                let mut v = prefix.clone();
                                v.push(i);
                                v
                            })
                        })
                        .collect();
                }
                out
            }
        }
    }
}

/// The `mode` of a `[sweep]`.
fn parse_mode(file: &Path, value: &toml::Value) -> Result<SweepMode, StudyError> {
    match value.as_str() {
        Some("grid") => Ok(SweepMode::Grid),
        Some("zip") => Ok(SweepMode::Zip),
        _ => Err(StudyError::invalid(
            file,
            "sweep.mode",
            value,
            "\"grid\" (every combination) or \"zip\" (the lists taken together)",
        )),
    }
}

/// The name of sweep key `key` in messages.
pub(crate) fn sweep_key(key: &str) -> String {
    format!("sweep.\"{key}\"")
}

/// Nested tables below `[sweep]` as dotted keys (`a.b = [..]` and
/// `"a.b" = [..]` alike).
fn flatten(prefix: &str, value: &toml::Value, out: &mut Vec<(String, toml::Value)>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{prefix}.{k}"), v, out);
            }
        }
        v => out.push((prefix.to_string(), v.clone())),
    }
}

/// What sweep key `key` varies, or an error naming it and what is known.
fn target_of(study: &Study, key: &str) -> Result<Target, StudyError> {
    let file: &Path = &study.path;
    let parts: Vec<&str> = key.split('.').collect();
    if parts == ["cycle"] {
        return Ok(Target::Cycle);
    }
    let plants: Vec<&str> = study.file.plants.iter().map(|p| p.name.as_str()).collect();
    let expected = || {
        format!(
            "cycle, criterion.KEY, dp.KEY, maps.KEY or PLANT.SECTION.KEY with PLANT one of the study's plants ({})",
            plants.join(", ")
        )
    };
    match parts.as_slice() {
        [table, k] if STUDY_TABLES.contains(table) => {
            Ok(Target::Study(table.to_string(), k.to_string()))
        }
        [plant, path @ ..] if path.len() >= 2 => {
            let Some(index) = plants.iter().position(|p| p == plant) else {
                return Err(StudyError::key(
                    file,
                    sweep_key(key),
                    format!("no plant \"{plant}\" in the study: expected {}", expected()),
                ));
            };
            Ok(Target::Plant(
                index,
                path.iter().map(|s| s.to_string()).collect(),
            ))
        }
        _ => Err(StudyError::key(
            file,
            sweep_key(key),
            format!("unknown sweep key: expected {}", expected()),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(sweep: &str) -> Study {
        let text = format!(
            "name = \"s\"\ncycle = \"nedc\"\n[[plant]]\nname = \"combined\"\nfile = \"p.toml\"\n[[case]]\nname = \"cold\"\nt0_c = 30.0\n{sweep}"
        );
        Study::parse(&text, Path::new("/x/s.toml")).unwrap()
    }

    fn error(sweep: &str) -> String {
        SweepSpec::of(&study(sweep)).unwrap_err().to_string()
    }

    #[test]
    fn grid_and_zip_combine_the_lists() {
        let s = SweepSpec::of(&study("[sweep]\n\"combined.em2.power_scale\" = [0.5, 1.0]\ncycle = [\"nedc\", \"wltc_3b\", \"ftp75\"]\n"))
            .unwrap()
            .unwrap();
        assert_eq!(s.mode, SweepMode::Grid);
        let c = s.combinations();
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], vec![0, 0]);
        assert_eq!(c[1], vec![0, 1], "the last key varies fastest");
        assert_eq!(c[5], vec![1, 2]);
        // Nested tables are dotted keys.
        let s = SweepSpec::of(&study("[sweep]\nmode = \"zip\"\ncombined.battery.capacity_ah = [5.0, 7.0]\ncriterion.c3_engine_switch = [0.0, 1.0]\n"))
            .unwrap()
            .unwrap();
        assert_eq!(s.combinations(), vec![vec![0, 0], vec![1, 1]]);
        assert_eq!(
            s.axes[0].target,
            Target::Plant(0, vec!["battery".into(), "capacity_ah".into()])
        );
        assert_eq!(
            s.axes[1].target,
            Target::Study("criterion".into(), "c3_engine_switch".into())
        );
        assert_eq!(SweepSpec::of(&study("")).unwrap(), None);
    }

    #[test]
    fn bad_keys_and_lists_are_named() {
        let e = error("[sweep]\n\"hybrid.battery.capacity_ah\" = [5.0]\n");
        assert!(
            e.contains("sweep.\"hybrid.battery.capacity_ah\"")
                && e.contains("no plant \"hybrid\"")
                && e.contains("combined"),
            "{e}"
        );
        let e = error("[sweep]\n\"combined.battery\" = [5.0]\n");
        assert!(
            e.contains("sweep.\"combined.battery\"") && e.contains("unknown sweep key"),
            "{e}"
        );
        let e = error("[sweep]\n\"combined.battery.capacity_ah\" = []\n");
        assert!(
            e.contains("sweep.\"combined.battery.capacity_ah\"") && e.contains("non-empty"),
            "{e}"
        );
        let e = error("[sweep]\n\"combined.battery.capacity_ah\" = 5.0\n");
        assert!(e.contains("a list of values"), "{e}");
        let e = error(
            "[sweep]\nmode = \"zip\"\n\"combined.battery.capacity_ah\" = [5.0, 6.0]\ncycle = [\"nedc\"]\n",
        );
        assert!(
            e.contains("sweep.\"cycle\"") && e.contains("1 values") && e.contains("as many values"),
            "{e}"
        );
        let e = error("[sweep]\nmode = \"all\"\ncycle = [\"nedc\"]\n");
        assert!(e.contains("sweep.mode") && e.contains("\"grid\""), "{e}");
        let e = error("[sweep]\nmode = \"grid\"\n");
        assert!(e.contains("no key varies"), "{e}");
    }

    #[test]
    fn a_sweep_of_more_variants_than_the_limit_is_refused_from_its_list_lengths() {
        // Five keys of 100 values: 10^10 variants, refused before any is built.
        let list = format!(
            "[{}]",
            (0..100)
                .map(|i| format!("{}.0", i + 1))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let keys = [
            "c1_fuel_per_kg",
            "c2_soc_window",
            "c3_engine_switch",
            "c4_gear_shift",
            "c5_terminal_soc",
        ];
        let sweep: String = keys
            .iter()
            .map(|k| format!("criterion.{k} = {list}\n"))
            .collect();
        let start = std::time::Instant::now();
        let e = error(&format!("[sweep]\n{sweep}"));
        assert!(
            e.contains("sweep = 10000000000 variants (100 x 100 x 100 x 100 x 100)")
                && e.contains(&format!("at most {MAX_VARIANTS} variants")),
            "{e}"
        );
        assert!(
            start.elapsed().as_secs_f64() < 1.0,
            "checked before expanding"
        );
        // Just at the limit is fine, one more is not.
        let s = study(&format!(
            "[sweep]\ncriterion.c1_fuel_per_kg = {list}\ncriterion.c2_soc_window = {list}\ncriterion.c3_engine_switch = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]\n"
        ));
        assert_eq!(
            SweepSpec::of(&s).unwrap().unwrap().variant_count(),
            MAX_VARIANTS
        );
        let e = error(&format!(
            "[sweep]\ncriterion.c1_fuel_per_kg = {list}\ncriterion.c2_soc_window = {list}\ncriterion.c3_engine_switch = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0]\n"
        ));
        assert!(e.contains("110000 variants"), "{e}");
    }
}
