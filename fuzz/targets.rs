//! The bodies of capsimo's fuzz targets, one function per input format, each
//! feeding raw bytes to the library's real entry point for that format. Shared
//! by the cargo-fuzz binaries (`fuzz/fuzz_targets/*.rs`) and the stable
//! regression test (`tests/fuzz_regressions.rs`), which replays every file under
//! `tests/fuzz-regressions/<target>/`.
//!
//! A target passes when the entry point returns (`Ok` or a typed error); a
//! panic, abort, hang or runaway allocation is a finding.
// Each fuzz binary uses one of these targets.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

use capsimo::fmu::md::ModelDescription;
use capsimo::fmu::schema::FmuPlantFile;
use capsimo::plant::{Cycle, PlantParams};
use capsimo::qsmodel::MapSet;

/// A target: the name of its fuzz binary and regression folder, and its body.
pub type Target = (&'static str, fn(&[u8]));

/// Every target.
pub const TARGETS: &[Target] = &[
    ("study_file", study_file),
    ("plant_file", plant_file),
    ("cycle_csv", cycle_csv),
    ("map_file", map_file),
    ("results_file", results_file),
    ("model_description", model_description),
    ("fmu_zip", fmu_zip),
];

/// A fresh temporary folder (in RAM under /dev/shm where there is one).
fn temp_dir() -> tempfile::TempDir {
    let shm = Path::new("/dev/shm");
    if shm.is_dir() {
        tempfile::tempdir_in(shm)
    } else {
        tempfile::tempdir()
    }
    .expect("a temporary folder for the fuzz input")
}

/// Writes `data` to a fresh file in a temporary folder and hands its path
/// to `f`.
fn with_file(data: &[u8], name: &str, f: impl FnOnce(&Path)) {
    let dir = temp_dir();
    let path: PathBuf = dir.path().join(name);
    std::fs::File::create(&path)
        .and_then(|mut file| file.write_all(data))
        .expect("writing the fuzz input");
    f(&path);
}

/// A study file (TOML): parse and validate it, pick its baseline, and
/// expand its `[sweep]` ([`study_sweep`]).
pub fn study_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(study) = capsimo::Study::parse(text, Path::new("fuzz-study.toml")) {
        let _ = study.baseline();
        let _ = study.cycle_arg();
        let _ = study_sweep(study);
    }
}

/// The plant file every plant of a fuzzed sweep is given: the study's own
/// paths are replaced, so that a fuzzed path makes the target read no file
/// of the machine (`/dev/zero`, …).
const SWEEP_PLANT: &str = include_str!("../plants/compact-combined.toml");

/// Most variants the target builds and writes (a folder each). The sweep's
/// own limit, `MAX_VARIANTS`, is checked first, from the list lengths.
const FUZZ_VARIANTS: usize = 16;

/// A study's `[sweep]`: its spec (the variant limit, checked from the list
/// lengths before anything is built), and for a sweep of at most
/// [`FUZZ_VARIANTS`] variants the whole expansion: every variant built,
/// written to a temporary folder and checked by the plant file's and the
/// study's rules, as `capsimo sweep --emit` does. Returns the number of
/// variants expanded (`None`: no sweep, a refused one, or one too large to
/// expand here).
pub fn study_sweep(study: capsimo::Study) -> Option<usize> {
    use capsimo_sweep::{MAX_VARIANTS, Sweep, SweepSpec};
    let spec = SweepSpec::of(&study).ok()??;
    let count = spec.variant_count();
    assert!(count <= MAX_VARIANTS, "{count} variants passed the limit");
    if count > FUZZ_VARIANTS {
        return None;
    }
    assert_eq!(spec.combinations().len(), count);
    let dir = temp_dir();
    let mut study = study;
    for (i, plant) in study.file.plants.iter_mut().enumerate() {
        let path = dir.path().join(format!("plant-{i}.toml"));
        std::fs::write(&path, SWEEP_PLANT).expect("writing the sweep's plant file");
        plant.file = Some(path);
    }
    study.path = dir.path().join("fuzz-study.toml");
    let sweep = Sweep::new(study, &dir.path().join("out")).ok()?;
    assert_eq!(sweep.variants.len(), count);
    Some(count)
}

/// A plant file (TOML), read both as a reference plant and as an FMU plant.
pub fn plant_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz-plant.toml");
    let _ = capsimo::fmu::peek_kind(text);
    let _ = PlantParams::from_toml_str(text, path);
    if let Ok(file) = FmuPlantFile::from_toml_str(text, path) {
        let _ = file.all_maps();
        let _ = file.info.battery();
    }
}

/// A driving cycle CSV.
pub fn cycle_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cycle) = Cycle::from_csv_str(text, Path::new("fuzz-cycle.csv")) {
        let _ = cycle.distance_m();
        let _ = cycle.resample(1.0);
    }
}

/// A map file (HDF5), opened as `MapSet::load` does for the map cache.
pub fn map_file(data: &[u8]) {
    with_file(data, "maps.h5", |path| {
        let _ = MapSet::load(path);
    });
}

/// A results file (HDF5), read as `capsimo report` / `load_results` do.
pub fn results_file(data: &[u8]) {
    with_file(data, "results.h5", |path| {
        let _ = capsimo::results::read_hdf5(path);
    });
}

/// An FMU's `modelDescription.xml`.
pub fn model_description(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = ModelDescription::parse(text, Path::new("fuzz.fmu"));
}

/// An FMU archive: unzip it (with the unpacker's limits) and read its model
/// description, as `Fmu::open` does before loading the binary (which is never
/// loaded here).
pub fn fmu_zip(data: &[u8]) {
    with_file(data, "fuzz.fmu", |path| {
        let into = path.with_extension("unpacked");
        if std::fs::create_dir(&into).is_ok() {
            let _ = capsimo::fmu::unzip::unpack(path, &into);
        }
    });
}
