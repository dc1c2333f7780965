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

/// Writes `data` to a fresh file in a temporary folder (in RAM under /dev/shm
/// where there is one) and hands its path to `f`.
fn with_file(data: &[u8], name: &str, f: impl FnOnce(&Path)) {
    let shm = Path::new("/dev/shm");
    let dir = if shm.is_dir() {
        tempfile::tempdir_in(shm)
    } else {
        tempfile::tempdir()
    }
    .expect("a temporary folder for the fuzz input");
    let path: PathBuf = dir.path().join(name);
    std::fs::File::create(&path)
        .and_then(|mut file| file.write_all(data))
        .expect("writing the fuzz input");
    f(&path);
}

/// A study file (TOML): parse and validate it, then pick its baseline.
pub fn study_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(study) = capsimo::Study::parse(text, Path::new("fuzz-study.toml")) {
        let _ = study.baseline();
        let _ = study.cycle_arg();
    }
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
