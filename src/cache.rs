//! The map cache: generated maps are kept in `.capsimo-cache/` beside the
//! study (or a folder of the caller's), keyed by the plant's parameters, the
//! map grids, the map format and the generator revision. A damaged or
//! foreign cache file is regenerated; a cache file is written atomically, so
//! the cache holds only complete entries.

use std::path::PathBuf;
use std::time::Instant;

use capsimo_qsmodel::{GenerationObserver, GeneratorOptions, MapGenerator, MapGrids, MapSet};

use crate::error::Error;
use crate::plants::PlantSource;
use capsimo_files::fingerprint::fnv1a;

/// Maps of one plant and where they came from.
pub struct CachedMaps {
    /// The maps.
    pub maps: MapSet,
    /// The cache file (empty when the plant is never cached).
    pub file: PathBuf,
    /// Whether they were taken from the cache.
    pub cached: bool,
    /// Generation wall time, s (0 when cached).
    pub wall_s: f64,
}

/// A map cache in one folder.
pub struct MapCache {
    /// The cache folder.
    pub dir: PathBuf,
    /// Regenerate even when a matching entry exists.
    pub refresh: bool,
}

impl MapCache {
    /// The maps of `source` on `grids`: from the cache when the plant and the
    /// map configuration are unchanged, else generated (and cached when the
    /// plant has a cache key). `name` names the plant when it has no file.
    pub fn maps(
        &self,
        name: &str,
        source: &PlantSource,
        grids: &MapGrids,
        observer: &dyn GenerationObserver,
    ) -> Result<CachedMaps, Error> {
        let config = grids.to_toml_string()?;
        let file = self.entry(name, source, &config);
        if let Some(file) = &file
            && !self.refresh
            && file.is_file()
        {
            match MapSet::load(file) {
                Ok(maps) if maps.info.config_toml == config => {
                    return Ok(CachedMaps {
                        maps,
                        file: file.clone(),
                        cached: true,
                        wall_s: 0.0,
                    });
                }
                // A cache file from another version or a damaged one: regenerate.
                _ => {}
            }
        }
        let start = Instant::now();
        let generator = MapGenerator::new(
            source.factory.as_ref(),
            grids.clone(),
            GeneratorOptions::default(),
        )?;
        let (maps, report) = generator.generate(observer)?;
        let wall_s = start.elapsed().as_secs_f64();
        let file = match file {
            Some(file) => {
                std::fs::create_dir_all(&self.dir).map_err(|e| {
                    Error::output(
                        &self.dir,
                        format!("cannot create the map cache folder: {e}"),
                    )
                })?;
                maps.save(&file, Some(&report))?;
                file
            }
            None => PathBuf::new(),
        };
        Ok(CachedMaps {
            maps,
            file,
            cached: false,
            wall_s,
        })
    }

    /// The cache file of a plant (`None`: never cached).
    fn entry(&self, name: &str, source: &PlantSource, config: &str) -> Option<PathBuf> {
        let key = source.cache_key.as_ref()?;
        let stem = source
            .file
            .as_ref()
            .and_then(|f| f.file_stem())
            .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned());
        Some(self.dir.join(format!(
            "{stem}-{:016x}.h5",
            fnv1a(&[
                env!("CARGO_PKG_VERSION"),
                &capsimo_qsmodel::io::FORMAT_VERSION.to_string(),
                &capsimo_qsmodel::GENERATOR_REVISION.to_string(),
                key,
                config
            ])
        )))
    }
}
