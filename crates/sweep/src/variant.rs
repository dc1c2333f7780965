//! One variant of a sweep, made concrete: its study file and the plant
//! files it changes, written under `DIR/variants/ID/` (so that each can be
//! inspected and run alone), and its id: a hash of everything that defines
//! it (the variant's study and plant texts and capsimo's version).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use toml::{Table, Value};

use capsimo::{Error, Study, StudyError};
use capsimo_files::fingerprint::fnv1a;
use capsimo_plant::StopFlag;
use capsimo_plant::reference::PlantParams;
use capsimo_plant::reference::sizing::{Component, POWER_SCALE_KEY, SizingError};

use crate::error::SweepError;
use crate::record::{ParameterValue, Parameters, RECORD_VERSION, VariantMeta, write_text};
use crate::spec::{SweepSpec, Target, sweep_key};
use crate::stop::{self, Point};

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
    /// them: the folder alone can then be run ([`crate::run_variant`]).
    pub fn write(&self, dir: &Path, cache_dir: &Path) -> Result<Study, SweepError> {
        let plants = dir.join("plants");
        std::fs::create_dir_all(&plants)
            .map_err(|e| SweepError::output(&plants, format!("cannot create the folder: {e}")))?;
        for (name, text) in &self.plant_files {
            write_text(&plants.join(format!("{name}.toml")), text)?;
        }
        let path = Self::study_path(dir);
        let text = self
            .study_text
            .replace(PLANTS_DIR, &plants.display().to_string());
        write_text(&path, &text)?;
        VariantMeta {
            version: RECORD_VERSION,
            id: self.id.clone(),
            index: self.index,
            parameters: self.parameter_values(),
            added_mass_kg: self.added_mass_kg,
            cache_dir: cache_dir.to_path_buf(),
        }
        .write(dir)?;
        Ok(Study::from_toml(&text, &path)?)
    }

    /// The varied keys and their values, as the records hold them.
    pub fn parameter_values(&self) -> Parameters {
        self.parameters
            .iter()
            .map(|(k, v)| (k.clone(), ParameterValue::of_toml(v)))
            .collect()
    }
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
/// `stop` is looked at before each variant: once raised, the expansion
/// ends with [`capsimo::Error::Interrupted`].
pub fn variants(
    study: &Study,
    spec: &SweepSpec,
    out_dir: &Path,
    stop: &StopFlag,
) -> Result<Vec<Variant>, SweepError> {
    let base = Base::read(study)?;
    let mut out: Vec<Variant> = Vec::new();
    // Folders this call creates: removed again when a later variant is
    // refused or the expansion is stopped (it then leaves nothing; earlier
    // runs' folders stay).
    let mut created = Vec::new();
    // The index of each id: two variants of one id would share a folder
    // and a record.
    let mut ids: HashMap<String, usize> = HashMap::new();
    for (index, combo) in spec.combinations().into_iter().enumerate() {
        let built = stop::check(stop, stop::EXPANSION, Point::Variant).and_then(|()| {
            let parameters: Vec<(String, Value)> = spec
                .axes
                .iter()
                .zip(&combo)
                .map(|(a, &i)| (a.key.clone(), a.values[i].clone()))
                .collect();
            build(study, spec, &base, index, parameters, out_dir)
        });
        let built = built.and_then(|(v, fresh)| match ids.get(&v.id) {
            Some(&first) => Err(duplicate(study, &out[first], &v)),
            None => Ok((v, fresh)),
        });
        match built {
            Ok((v, fresh)) => {
                if fresh {
                    created.push(variant_dir(out_dir, &v.id));
                }
                ids.insert(v.id.clone(), index);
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

/// Variant `again` makes the same files as variant `first`: refused (the
/// values repeat, or differ only in how they are written, e.g. `5` and
/// `5.0`).
fn duplicate(study: &Study, first: &Variant, again: &Variant) -> SweepError {
    let values = |v: &Variant| {
        v.parameters
            .iter()
            .map(|(k, x)| format!("{k} = {x}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    StudyError::key(
        &study.path,
        "sweep",
        format!(
            "variant {} ({}) is variant {} ({}) again: the values give the same study and plant files; give each value once",
            again.index,
            values(again),
            first.index,
            values(first)
        ),
    )
    .into()
}

impl Base {
    fn read(study: &Study) -> Result<Base, SweepError> {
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
                let text = StudyError::read_text(&path)?;
                let t: Table = text.parse().map_err(|e: toml::de::Error| {
                    StudyError::key(&path, "plant file", e.message().to_string())
                })?;
                Ok(Some(t))
            })
            .collect::<Result<_, SweepError>>()?;
        Ok(Base {
            study: table,
            plants,
        })
    }
}

/// A sweep key's value refused, with the reason.
fn refused(study: &Study, key: &str, value: &Value, source: SweepError) -> SweepError {
    SweepError::Value {
        study: study.path.clone(),
        key: sweep_key(key),
        value: value.to_string(),
        cause: Box::new(source),
    }
}

/// What the sweep's axes do to one variant before its files are written:
/// the study table, the changed plant tables, and per plant the component
/// scalings asked for (sweep key, component, factor).
struct Edits {
    study: Table,
    plants: Vec<Option<Table>>,
    scalings: Vec<Vec<(String, Component, f64)>>,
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
) -> Result<(Variant, bool), SweepError> {
    let mut edits = apply_axes(study, spec, base, &parameters)?;
    let mut added_mass_kg = 0.0;
    let mut plant_files = Vec::new();
    for (p, plant) in edits.plants.iter_mut().enumerate() {
        let Some(plant) = plant else { continue };
        let entry = &study.file.plants[p];
        added_mass_kg += resize_plant(study, base, p, plant, &edits.scalings[p])?;
        let original_path = study.plant_path(entry).ok_or_else(|| Error::Internal {
            message: format!("plant {}: a changed plant has no file", entry.name),
        })?;
        absolute_fmu(plant, &original_path);
        let text = toml::to_string(plant).map_err(|e| Error::Internal {
            message: format!("plant {}: {e}", entry.name),
        })?;
        plant_files.push((entry.name.clone(), text));
    }
    set_plant_paths(study, &mut edits.study, &plant_files);
    let study_text = toml::to_string(&edits.study).map_err(|e| Error::Internal {
        message: e.to_string(),
    })?;
    let id = variant_id(base, &edits.plants, &study_text, &plant_files);
    let variant = Variant {
        index,
        id,
        parameters,
        added_mass_kg,
        study_text,
        plant_files,
    };
    let dir = variant_dir(out_dir, &variant.id);
    let fresh = !dir.exists();
    if let Err(e) = check_variant(study, &variant, &dir) {
        // Nothing of a refused variant stays.
        if fresh {
            let _ = std::fs::remove_dir_all(&dir);
        }
        return Err(match e {
            e @ SweepError::Value { .. } => e,
            e => refused_all(study, &variant.parameters.iter().collect::<Vec<_>>(), e),
        });
    }
    Ok((variant, fresh))
}

/// Applies every axis's value to the study table or a copy of the plant
/// file it varies; component scalings are collected, not yet applied.
fn apply_axes(
    study: &Study,
    spec: &SweepSpec,
    base: &Base,
    parameters: &[(String, Value)],
) -> Result<Edits, SweepError> {
    let mut edits = Edits {
        study: base.study.clone(),
        plants: vec![None; base.plants.len()],
        scalings: vec![vec![]; base.plants.len()],
    };
    // The study's own cycle, unless an axis sets it: a CSV path, too, must
    // name the same file from the variant's folder.
    let cycle = resolve_cycle(study, &study.file.cycle);
    edits.study.insert("cycle".into(), Value::String(cycle));
    // A case's own cycle, too (a `cycle` axis sets the study's alone).
    if let Some(Value::Array(cases)) = edits.study.get_mut("case") {
        for case in cases.iter_mut().filter_map(Value::as_table_mut) {
            if let Some(own) = case.get("cycle").and_then(Value::as_str) {
                let own = resolve_cycle(study, own);
                case.insert("cycle".into(), Value::String(own));
            }
        }
    }
    for (axis, (key, value)) in spec.axes.iter().zip(parameters) {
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
                edits
                    .study
                    .insert("cycle".into(), Value::String(resolve_cycle(study, name)));
            }
            Target::Study(section, k) => {
                let t = edits
                    .study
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
                let plant = edits.plants[*p].get_or_insert_with(|| original.clone());
                match scaling_of(path) {
                    Some(component) => {
                        let Some(s) = ParameterValue::of_toml(value).as_f64() else {
                            return Err(StudyError::invalid(
                                &study.path,
                                sweep_key(key),
                                value,
                                "a scale factor, a number > 0",
                            )
                            .into());
                        };
                        edits.scalings[*p].push((key.clone(), component, s));
                    }
                    None => set_plant_key(study, key, plant, path, value)?,
                }
            }
        }
    }
    Ok(edits)
}

/// The component a plant key's path scales (`engine.power_scale`), if any.
fn scaling_of(path: &[String]) -> Option<Component> {
    match path {
        [section, key] if key == POWER_SCALE_KEY => Component::of_section(section),
        _ => None,
    }
}

/// Makes changed plant `p` physical: a reference plant's battery follows
/// its new size, the component `scalings` apply, and the vehicle mass
/// follows them all (the plant's table is rewritten from its typed
/// parameters). Another plant file (an FMU) keeps its edited table and
/// refuses scalings. Returns the mass added, kg.
fn resize_plant(
    study: &Study,
    base: &Base,
    p: usize,
    plant: &mut Table,
    scalings: &[(String, Component, f64)],
) -> Result<f64, SweepError> {
    let name = &study.file.plants[p].name;
    let original = base.plants[p].as_ref().map(PlantParams::from_table);
    let (original, mut params) = match (original, PlantParams::from_table(plant)) {
        (Some(Ok(original)), Ok(params)) => (original, params),
        // A plant file that is no reference plant (an FMU) keeps its keys
        // as set; only a scaling needs the typed parameters.
        (_, edited) => {
            let Some((key, ..)) = scalings.first() else {
                return Ok(0.0);
            };
            let cause = edited.err().unwrap_or(SizingError::NotReference {
                cause: "the study's own plant file is not one".into(),
            });
            return Err(sizing_error(study, key, cause));
        }
    };
    let mut kg = params.follow_battery(original.battery_size());
    for (key, component, s) in scalings {
        kg += params
            .scale_power(*component, *s)
            .map_err(|e| sizing_error(study, key, e))?;
    }
    if kg != 0.0 {
        params.add_mass(kg);
    }
    *plant = params.to_table().map_err(|e| Error::Internal {
        message: format!("plant {name}: {e}"),
    })?;
    Ok(kg)
}

/// The variant's id: a hash of capsimo's version, the study text and every
/// plant file's text (unchanged plants by their content too: an edited
/// plant file is another variant).
fn variant_id(
    base: &Base,
    changed: &[Option<Table>],
    study_text: &str,
    plant_files: &[(String, String)],
) -> String {
    let mut parts: Vec<&str> = vec![env!("CARGO_PKG_VERSION"), study_text];
    for (name, text) in plant_files {
        parts.push(name);
        parts.push(text);
    }
    let unchanged: Vec<String> = base
        .plants
        .iter()
        .zip(changed)
        .filter(|(_, changed)| changed.is_none())
        .filter_map(|(b, _)| b.as_ref().map(|t| t.to_string()))
        .collect();
    parts.extend(unchanged.iter().map(String::as_str));
    format!("{:016x}", fnv1a(&parts))
}

/// Writes the variant's folder and checks it by the study's and the plant
/// files' own rules.
fn check_variant(study: &Study, variant: &Variant, dir: &Path) -> Result<(), SweepError> {
    variant.write(dir, &study.base_dir().join(".capsimo-cache"))?;
    for (p, entry) in study.file.plants.iter().enumerate() {
        if variant.plant_files.iter().any(|(n, _)| n == &entry.name) {
            let path = dir.join("plants").join(format!("{}.toml", entry.name));
            capsimo::plant_factory(&path)
                .map_err(|e| plant_refused(study, &variant.parameters, p, e.into()))?;
        }
    }
    Ok(())
}

/// [`refused`] for the sweep values `parameters` together: the one key
/// and value, or all keys and all values, comma-separated.
fn refused_all(study: &Study, parameters: &[&(String, Value)], e: SweepError) -> SweepError {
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

/// A sizing's problem as an error naming `key`.
fn sizing_error(study: &Study, key: &str, e: SizingError) -> SweepError {
    StudyError::key(&study.path, sweep_key(key), e.to_string()).into()
}

/// A shipped cycle name as it is; a CSV path absolute (against the study's
/// folder, itself made absolute: the variant's study lives elsewhere).
fn resolve_cycle(study: &Study, name: &str) -> String {
    if capsimo_plant::Cycle::shipped_description(name).is_some() || Path::new(name).is_absolute() {
        name.to_string()
    } else {
        absolute(&study.base_dir().join(name))
    }
}

/// `path` made absolute against the current folder (a study given by a
/// relative path has a relative folder), as text.
fn absolute(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

/// Sets `path` of `plant` to `value`: the key must exist, and the value be
/// of its kind (a number for a number, a list for a list, …).
fn set_plant_key(
    study: &Study,
    key: &str,
    plant: &mut Table,
    path: &[String],
    value: &Value,
) -> Result<(), SweepError> {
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
                Component::ALL
                    .iter()
                    .map(|c| format!("{}.{POWER_SCALE_KEY}", c.section()))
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
fn plant_refused(
    study: &Study,
    parameters: &[(String, Value)],
    p: usize,
    e: SweepError,
) -> SweepError {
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
            absolute(&p)
        } else {
            continue;
        };
        t.insert("file".into(), Value::String(path));
    }
}
