//! One variant of a sweep, made concrete: its study file and the plant
//! files it changes, written under `DIR/variants/ID/` (so that each can be
//! inspected and run alone), and its id: a hash of everything that defines
//! it (the variant's study and plant texts and capsimo's version).

use std::path::{Path, PathBuf};

use toml::{Table, Value};

use super::scale::{self, SCALINGS};
use super::spec::{SweepSpec, Target, sweep_key};
use crate::error::{Error, StudyError};
use crate::fingerprint::fnv1a;
use crate::study::Study;

/// A concrete variant: which values it takes, its files and its study.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Position in the sweep (0-based, in combination order).
    pub index: usize,
    /// 16 hex digits: a hash of the variant's study and plant texts.
    pub id: String,
    /// `(sweep key, value)` of every varied key.
    pub parameters: Vec<(String, Value)>,
    /// Mass the component scalings and battery size add to the vehicle
    /// (all plants together), kg.
    pub added_mass_kg: f64,
    /// The variant's study file text (plant paths absolute).
    pub study_text: String,
    /// The changed plant files: (plant name, text).
    pub plant_files: Vec<(String, String)>,
}

/// Where a variant's files are kept: `DIR/variants/ID/`.
pub fn variant_dir(out_dir: &Path, id: &str) -> PathBuf {
    out_dir.join("variants").join(id)
}

impl Variant {
    /// The study file of this variant in `dir` (its `variant_dir`).
    pub fn study_path(dir: &Path) -> PathBuf {
        dir.join("study.toml")
    }

    /// Writes the variant's study and plant files and `variant.json` (id,
    /// index, parameters, added mass, the sweep's map cache) into `dir`
    /// (atomically, each) and returns its study, parsed and checked against
    /// them: the folder alone can then be run ([`super::run_variant`]).
    pub fn write(&self, dir: &Path, cache_dir: &Path) -> Result<Study, Error> {
        let plants = dir.join("plants");
        std::fs::create_dir_all(&plants)
            .map_err(|e| Error::output(&plants, format!("cannot create the folder: {e}")))?;
        for (name, text) in &self.plant_files {
            write_text(&plants.join(format!("{name}.toml")), text)?;
        }
        let path = Self::study_path(dir);
        let text = self
            .study_text
            .replace(PLANTS_DIR, &plants.display().to_string());
        write_text(&path, &text)?;
        let meta = serde_json::json!({
            "id": self.id,
            "index": self.index,
            "parameters": super::run::parameters_json(self),
            "added_mass_kg": self.added_mass_kg,
            "cache_dir": cache_dir.display().to_string(),
        });
        write_text(&dir.join("variant.json"), &meta.to_string())?;
        Ok(Study::from_toml(&text, &path)?)
    }
}

/// A file written atomically.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    capsimo_files::write_atomically(path, |tmp| std::fs::write(tmp, text))
        .map_err(|e| Error::output(path, e.to_string()))
}

/// Stands for the variant's own plant folder in its study text until it
/// is written (the id must not depend on where the sweep's output is).
const PLANTS_DIR: &str = "@VARIANT_PLANTS@";

/// The parsed study file and plant files a sweep starts from.
struct Base {
    study: Table,
    plants: Vec<Option<Table>>,
}

/// Every variant of `spec` on `study`, each checked: a value the study
/// or a plant file rejects is an error naming the sweep key and the value,
/// with the file's own message (its plant file is loaded as written).
pub fn variants(study: &Study, spec: &SweepSpec, out_dir: &Path) -> Result<Vec<Variant>, Error> {
    let base = Base::read(study)?;
    let mut out: Vec<Variant> = Vec::new();
    // Folders this call creates: removed again when a later variant is
    // refused (a refused sweep leaves nothing; earlier runs' folders stay).
    let mut created = Vec::new();
    for (index, combo) in spec.combinations().into_iter().enumerate() {
        let parameters: Vec<(String, Value)> = spec
            .axes
            .iter()
            .zip(&combo)
            .map(|(a, &i)| (a.key.clone(), a.values[i].clone()))
            .collect();
        match build(study, spec, &base, index, parameters, out_dir) {
            Ok((v, fresh)) => {
                if fresh {
                    created.push(variant_dir(out_dir, &v.id));
                }
                out.push(v);
            }
            Err(e) => {
                for dir in created {
                    let _ = std::fs::remove_dir_all(dir);
                }
                return Err(e);
            }
        }
    }
    Ok(out)
}

impl Base {
    fn read(study: &Study) -> Result<Base, Error> {
        let bad =
            |e: toml::de::Error| StudyError::key(&study.path, "sweep", e.message().to_string());
        let mut table: Table = study.text.parse().map_err(bad)?;
        table.remove("sweep");
        let plants = study
            .file
            .plants
            .iter()
            .map(|p| {
                let Some(path) = study.plant_path(p) else {
                    return Ok(None);
                };
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    StudyError::new(
                        &path,
                        crate::error::FileProblem::Unreadable {
                            cause: e.to_string(),
                        },
                    )
                })?;
                let t: Table = text.parse().map_err(|e: toml::de::Error| {
                    StudyError::key(&path, "plant file", e.message().to_string())
                })?;
                Ok(Some(t))
            })
            .collect::<Result<_, Error>>()?;
        Ok(Base {
            study: table,
            plants,
        })
    }
}

/// A sweep key's value refused, with the reason.
fn refused(study: &Study, key: &str, value: &Value, source: Error) -> Error {
    Error::SweepValue {
        study: study.path.clone(),
        key: sweep_key(key),
        value: value.to_string(),
        cause: Box::new(source),
    }
}

/// Variant `index` with `parameters`, its folder written; whether this
/// call created the folder.
fn build(
    study: &Study,
    spec: &SweepSpec,
    base: &Base,
    index: usize,
    parameters: Vec<(String, Value)>,
    out_dir: &Path,
) -> Result<(Variant, bool), Error> {
    let mut table = base.study.clone();
    let mut plants: Vec<Option<Table>> = vec![None; base.plants.len()];
    let mut scalings: Vec<Vec<(String, String, f64)>> = vec![vec![]; base.plants.len()];
    for (axis, (key, value)) in spec.axes.iter().zip(&parameters) {
        match &axis.target {
            Target::Cycle => {
                let Some(name) = value.as_str() else {
                    return Err(StudyError::invalid(
                        &study.path,
                        sweep_key(key),
                        value,
                        "a cycle name or CSV path (a string)",
                    )
                    .into());
                };
                table.insert("cycle".into(), Value::String(resolve_cycle(study, name)));
            }
            Target::Study(section, k) => {
                let t = table
                    .entry(section.clone())
                    .or_insert_with(|| Value::Table(Table::new()));
                if let Some(t) = t.as_table_mut() {
                    t.insert(k.clone(), value.clone());
                }
            }
            Target::Plant(p, path) => {
                let Some(original) = &base.plants[*p] else {
                    return Err(StudyError::key(
                        &study.path,
                        sweep_key(key),
                        "the plant has no file (a Python plant object cannot be swept)",
                    )
                    .into());
                };
                let plant = plants[*p].get_or_insert_with(|| original.clone());
                if path.len() == 2 && SCALINGS.contains(&(path[0].as_str(), path[1].as_str())) {
                    let Some(s) = scale::as_f64(value) else {
                        return Err(StudyError::invalid(
                            &study.path,
                            sweep_key(key),
                            value,
                            "a scale factor, a number > 0",
                        )
                        .into());
                    };
                    scalings[*p].push((key.clone(), path[0].clone(), s));
                } else {
                    set_plant_key(study, key, plant, path, value)?;
                }
            }
        }
    }
    let mut added_mass_kg = 0.0;
    let mut plant_files = Vec::new();
    for (p, plant) in plants.iter_mut().enumerate() {
        let Some(plant) = plant else { continue };
        let original = base.plants[p].as_ref().expect("a changed plant has a file");
        let mut kg = 0.0;
        if let (Some(before), Some(_)) = (scale::battery_size(original), scale::battery_size(plant))
        {
            kg += scale::follow_battery(plant, before)
                .map_err(|e| scale_error(study, &study.file.plants[p].name, e))?;
        }
        for (key, section, s) in &scalings[p] {
            kg += scale::apply(plant, section, *s).map_err(|e| scale_error(study, key, e))?;
        }
        if kg != 0.0 {
            scale::add_mass(plant, kg)
                .map_err(|e| scale_error(study, &study.file.plants[p].name, e))?;
        }
        added_mass_kg += kg;
        let entry = &study.file.plants[p];
        let original_path = study.plant_path(entry).expect("a changed plant has a file");
        absolute_fmu(plant, &original_path);
        let text = toml::to_string(plant).map_err(|e| Error::Internal {
            message: format!("plant {}: {e}", entry.name),
        })?;
        plant_files.push((entry.name.clone(), text));
    }
    set_plant_paths(study, &mut table, &plant_files);
    let study_text = toml::to_string(&table).map_err(|e| Error::Internal {
        message: e.to_string(),
    })?;
    let mut parts: Vec<&str> = vec![env!("CARGO_PKG_VERSION"), &study_text];
    for (name, text) in &plant_files {
        parts.push(name);
        parts.push(text);
    }
    // Unchanged plants are named by path in the study text; their content
    // counts too (an edited plant file is another variant).
    let unchanged: Vec<String> = base
        .plants
        .iter()
        .zip(&plants)
        .filter(|(_, changed)| changed.is_none())
        .filter_map(|(b, _)| b.as_ref().map(|t| t.to_string()))
        .collect();
    parts.extend(unchanged.iter().map(String::as_str));
    let id = format!("{:016x}", fnv1a(&parts));
    let variant = Variant {
        index,
        id,
        parameters,
        added_mass_kg,
        study_text,
        plant_files,
    };
    // The plant files' and the study's own rules on the variant's values.
    let dir = variant_dir(out_dir, &variant.id);
    let fresh = !dir.exists();
    let checked = variant
        .write(&dir, &study.base_dir().join(".capsimo-cache"))
        .and_then(|_| {
            for (p, entry) in study.file.plants.iter().enumerate() {
                if variant.plant_files.iter().any(|(n, _)| n == &entry.name) {
                    let path = dir.join("plants").join(format!("{}.toml", entry.name));
                    crate::plants::plant_factory(&path)
                        .map_err(|e| plant_refused(study, &variant.parameters, p, e))?;
                }
            }
            Ok(())
        });
    if let Err(e) = checked {
        // Nothing of a refused variant stays.
        if fresh {
            let _ = std::fs::remove_dir_all(&dir);
        }
        return Err(match e {
            e @ Error::SweepValue { .. } => e,
            e => refused_all(study, &variant.parameters.iter().collect::<Vec<_>>(), e),
        });
    }
    Ok((variant, fresh))
}

/// [`refused`] for the sweep values `parameters` together: the one key
/// and value, or all keys and all values, comma-separated.
fn refused_all(study: &Study, parameters: &[&(String, Value)], e: Error) -> Error {
    if let [(k, v)] = parameters {
        return refused(study, k, v, e);
    }
    let join = |f: &dyn Fn(&(String, Value)) -> String| {
        parameters
            .iter()
            .map(|p| f(p))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (keys, values) = (join(&|(k, _)| k.clone()), join(&|(_, v)| v.to_string()));
    refused(study, &keys, &Value::String(values), e)
}

/// A scaling's problem as an error naming `key`.
fn scale_error(study: &Study, key: &str, e: scale::ScaleProblem) -> Error {
    StudyError::key(&study.path, sweep_key(key), e.to_string()).into()
}

/// A shipped cycle name as it is; a CSV path absolute (against the study).
fn resolve_cycle(study: &Study, name: &str) -> String {
    if capsimo_plant::Cycle::shipped_description(name).is_some() || Path::new(name).is_absolute() {
        name.to_string()
    } else {
        study.base_dir().join(name).display().to_string()
    }
}

/// Sets `path` of `plant` to `value`: the key must exist, and the value be
/// of its kind (a number for a number, a list for a list, …).
fn set_plant_key(
    study: &Study,
    key: &str,
    plant: &mut Table,
    path: &[String],
    value: &Value,
) -> Result<(), Error> {
    let file = &study.path;
    let mut t = plant;
    for (depth, section) in path[..path.len() - 1].iter().enumerate() {
        let known = keys_of(t);
        t = match t.get_mut(section).and_then(Value::as_table_mut) {
            Some(next) => next,
            None => {
                let what = path[..=depth].join(".");
                return Err(StudyError::key(
                    file,
                    sweep_key(key),
                    format!("the plant file has no section [{what}]; it has {known}"),
                )
                .into());
            }
        };
    }
    let last = &path[path.len() - 1];
    let known = keys_of(t);
    let Some(old) = t.get(last) else {
        let scalings = if path.len() == 2 {
            format!(
                " (or a scaling: {})",
                SCALINGS
                    .iter()
                    .map(|(s, k)| format!("{s}.{k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        } else {
            String::new()
        };
        return Err(StudyError::key(
            file,
            sweep_key(key),
            format!(
                "the plant file's [{}] has no key {last}; it has {known}{scalings}",
                path[..path.len() - 1].join(".")
            ),
        )
        .into());
    };
    let new = match (old, value) {
        (Value::Float(_), Value::Integer(i)) => Value::Float(*i as f64),
        (a, b) if std::mem::discriminant(a) == std::mem::discriminant(b) => b.clone(),
        (a, b) => {
            return Err(StudyError::invalid(
                file,
                sweep_key(key),
                b,
                format!("a value of the kind the plant file has there ({a})"),
            )
            .into());
        }
    };
    t.insert(last.clone(), new);
    Ok(())
}

/// The keys of a table, for messages.
fn keys_of(t: &Table) -> String {
    t.keys().cloned().collect::<Vec<_>>().join(", ")
}

/// An FMU plant file's `fmu = "…"` made absolute (the emitted file lives
/// elsewhere than the original).
fn absolute_fmu(plant: &mut Table, original: &Path) {
    if let Some(Value::String(fmu)) = plant.get("fmu")
        && !Path::new(fmu).is_absolute()
    {
        let dir = original.parent().unwrap_or(Path::new("."));
        let abs = dir.join(fmu).display().to_string();
        plant.insert("fmu".into(), Value::String(abs));
    }
}

/// Plant `p`'s file refused: the error named by the variant's keys of
/// that plant.
fn plant_refused(study: &Study, parameters: &[(String, Value)], p: usize, e: Error) -> Error {
    let name = &study.file.plants[p].name;
    let mine: Vec<&(String, Value)> = parameters
        .iter()
        .filter(|(k, _)| k.split('.').next() == Some(name))
        .collect();
    refused_all(study, &mine, e)
}

/// The study table's plant files: a changed plant's in the variant's own
/// folder, the others absolute.
fn set_plant_paths(study: &Study, table: &mut Table, changed: &[(String, String)]) {
    let Some(Value::Array(list)) = table.get_mut("plant") else {
        return;
    };
    for (entry, plant) in list.iter_mut().zip(&study.file.plants) {
        let Some(t) = entry.as_table_mut() else {
            continue;
        };
        let path = if changed.iter().any(|(n, _)| n == &plant.name) {
            format!("{PLANTS_DIR}/{}.toml", plant.name)
        } else if let Some(p) = study.plant_path(plant) {
            p.display().to_string()
        } else {
            continue;
        };
        t.insert("file".into(), Value::String(path));
    }
}
