//! Where a study's plants come from: plant files (a reference plant or an
//! FMU), or objects a binding supplies (Python plants).

use std::path::{Path, PathBuf};

use capsimo_plant::faulty::FaultyPlantFactory;
use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::{GuardedFactory, PlantFactory, StopFlag};

use crate::error::{Error, StudyError};
use crate::study::{Study, StudyPlant};

/// A plant factory for a plant file: an FMU plant (`kind = "fmu"`,
/// [`capsimo_fmu::FmuPlantFactory`]), a fault-injecting test plant (`kind =
/// "faulty"`, [`capsimo_plant::faulty`]) or a reference plant (`kind =
/// "combined"` or `"mild"`). Unguarded: see [`guarded_plant_factory`].
pub fn plant_factory(path: &Path) -> Result<Box<dyn PlantFactory>, Error> {
    let kind = std::fs::read_to_string(path)
        .ok()
        .and_then(|text| capsimo_fmu::peek_kind(&text));
    match kind.as_deref() {
        Some("fmu") => {
            let factory = capsimo_fmu::FmuPlantFactory::from_file(path)
                .map_err(capsimo_plant::PlantError::from)?;
            Ok(Box::new(factory))
        }
        Some("faulty") => Ok(Box::new(FaultyPlantFactory::from_file(
            path,
            plant_factory,
        )?)),
        _ => Ok(Box::new(ReferencePlantFactory::from_file(path)?)),
    }
}

/// [`plant_factory`] behind the contract's guard ([`GuardedFactory`]): a
/// panic in the plant becomes an error, observations are checked, and the
/// plants stop at their next call once `stop` is raised.
pub fn guarded_plant_factory(path: &Path, stop: &StopFlag) -> Result<Box<dyn PlantFactory>, Error> {
    Ok(Box::new(GuardedFactory::new(
        plant_factory(path)?,
        stop.clone(),
    )))
}

/// A plant of a study, ready to be simulated.
pub struct PlantSource {
    /// Creates instances (one per worker).
    pub factory: Box<dyn PlantFactory>,
    /// The file it came from (shown in reports), if any.
    pub file: Option<PathBuf>,
    /// Text identifying the plant's parameters for the map cache (`None`:
    /// never cache its maps).
    pub cache_key: Option<String>,
}

/// Turns the `[[plant]]` entries of a study into plants. The CLI uses
/// [`FileResolver`]; Python adds plants written in Python.
pub trait PlantResolver: Sync {
    /// The plant for one entry.
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, Error>;
}

/// Plants from their files (`file = ...` of each `[[plant]]`).
pub struct FileResolver;

impl PlantResolver for FileResolver {
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, Error> {
        let path = study.plant_path(plant).ok_or_else(|| {
            StudyError::key(
                &study.path,
                format!("plant \"{}\"", plant.name),
                "no `file` given (only Python can supply a plant object)",
            )
        })?;
        let text = StudyError::read_text(&path)?;
        Ok(PlantSource {
            factory: plant_factory(&path)?,
            cache_key: Some(plant_file_key(&path, text)?),
            file: Some(path),
        })
    }
}

/// The map-cache key of a plant file's `text`: its TOML content (values,
/// not layout: comments and formatting do not count, so a sweep's emitted
/// copy of an unchanged plant shares its maps), the reference plants'
/// [`MODEL_REVISION`](capsimo_plant::reference::MODEL_REVISION) (a changed
/// behaviour must not reuse old maps), and for an FMU plant file the hash of
/// the FMU it names (a rebuilt FMU must not reuse old maps either).
fn plant_file_key(path: &Path, text: String) -> Result<String, Error> {
    let Ok(table) = text.parse::<toml::Table>() else {
        return Ok(text);
    };
    let mut text = table.to_string();
    text.push_str(&format!(
        "\n# reference model revision {}",
        capsimo_plant::reference::MODEL_REVISION
    ));
    if let Some(fmu) = table.get("fmu").and_then(|v| v.as_str()) {
        let fmu_path = path.parent().unwrap_or(Path::new(".")).join(fmu);
        let bytes = std::fs::read(&fmu_path).map_err(|e| {
            StudyError::key(
                path,
                format!("fmu = \"{fmu}\""),
                format!("cannot read {}: {e}", fmu_path.display()),
            )
        })?;
        text.push_str(&format!(
            "\n# fmu content hash {:016x}",
            capsimo_files::fingerprint::fnv1a_bytes(&bytes)
        ));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reference plant's maps are cached under its file's values and the
    /// revision of the reference plants' behaviour, not the layout.
    #[test]
    fn a_plant_file_key_names_the_reference_model_revision() {
        let path = Path::new("plants/x.toml");
        let key = plant_file_key(path, "kind = \"conventional\"   # comment\n".into()).unwrap();
        let revision = format!(
            "# reference model revision {}",
            capsimo_plant::reference::MODEL_REVISION
        );
        assert!(key.ends_with(&revision), "{key}");
        assert_eq!(
            key,
            plant_file_key(path, "kind=\"conventional\"\n".into()).unwrap()
        );
    }
}
