//! Replays every input the fuzzers found a problem with (minimised, under
//! `tests/fuzz-regressions/<target>/`) through the same target body the fuzz
//! binaries run (`fuzz/targets.rs`): each must now return a typed error or a
//! value within a deadline, never panic or hang; each target replays as many
//! inputs as `REPLAYED` says. Also writes the HDF5 seed files of the fuzz corpus.

#[path = "../fuzz/targets.rs"]
mod targets;

use std::path::{Path, PathBuf};

fn regressions_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions")
}

/// How many regression inputs each target's folder holds: replaying fewer
/// (a folder moved, renamed or emptied) or more (an input added without
/// updating this table) fails. Every target is listed, 0 for none.
const REPLAYED: &[(&str, usize)] = &[
    ("study_file", 0),
    ("plant_file", 0),
    ("cycle_csv", 5),
    ("map_file", 0),
    ("results_file", 2),
    ("model_description", 0),
    ("fmu_zip", 0),
];

/// Time one input may take before it counts as a hang, s: the fuzz runs'
/// `-timeout` (`scripts/dev.sh fuzz`).
const DEADLINE_S: u64 = 10;

/// Runs `target` on the input at `path` in a thread of its own: `Ok(true)`
/// when it returned, `Ok(false)` when it panicked, `Err` when it was still
/// running at the deadline (the thread is left behind; the process ends it).
fn replay(target: targets::Target, path: &Path) -> Result<bool, String> {
    let data = std::fs::read(path).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let (name, body) = target;
    std::thread::Builder::new()
        .name(format!("{name}: {}", path.display()))
        .spawn(move || {
            let returned = std::panic::catch_unwind(|| body(&data)).is_ok();
            // The receiver may have given up at the deadline.
            let _ = tx.send(returned);
        })
        .unwrap();
    rx.recv_timeout(std::time::Duration::from_secs(DEADLINE_S))
        .map_err(|_| format!("{} still running after {DEADLINE_S} s", path.display()))
}

#[test]
fn every_regression_input_passes_its_target() {
    assert_eq!(
        REPLAYED.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
        targets::TARGETS.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
        "REPLAYED lists every target, in order"
    );
    let mut failed = Vec::new();
    for (&target, &(name, expected)) in targets::TARGETS.iter().zip(REPLAYED) {
        let dir = regressions_dir().join(name);
        let paths: Vec<PathBuf> = match std::fs::read_dir(&dir) {
            Ok(entries) => entries.map(|e| e.unwrap().path()).collect(),
            Err(_) if expected == 0 => Vec::new(),
            Err(e) => panic!(
                "{name}: {expected} inputs expected in {}: {e}",
                dir.display()
            ),
        };
        assert_eq!(
            paths.len(),
            expected,
            "{name}: inputs in {}: {paths:?}",
            dir.display()
        );
        for path in &paths {
            match replay(target, path) {
                Ok(true) => {}
                Ok(false) => failed.push(format!("{} panicked", path.display())),
                Err(hang) => failed.push(hang),
            }
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

#[test]
fn regression_folders_are_named_after_targets() {
    let Ok(entries) = std::fs::read_dir(regressions_dir()) else {
        return;
    };
    for entry in entries {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            targets::TARGETS.iter().any(|(t, _)| *t == name),
            "tests/fuzz-regressions/{name} is not a fuzz target (files there would never be replayed)"
        );
    }
}

/// A small generated map file loads, and passes the map target; with
/// `CAPSIMO_FUZZ_SEEDS=<dir>` set it is written there as `maps.h5` (with a
/// results file of a one-case study as `results.h5`) to seed the fuzzers.
#[test]
fn hdf5_seed_files_load() {
    use capsimo::qsmodel::testing::AnalyticFactory;
    use capsimo::qsmodel::{GeneratorOptions, MapGenerator, MapGrids, MapSet, NoObserver};
    let mut g = MapGrids::default();
    g.ice.omega_s_rad_s.n = 3;
    g.ice.temp_c.n = 2;
    g.em1.omega_s_rad_s.n = 3;
    g.trn.v_veh_mps.n = 3;
    g.em2.v_veh_mps.n = 3;
    let (maps, _) = MapGenerator::new(&AnalyticFactory::default(), g, GeneratorOptions::default())
        .unwrap()
        .generate(&NoObserver)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("maps.h5");
    maps.save(&path, None).unwrap();
    MapSet::load(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    targets::map_file(&bytes);
    let Some(seeds) = std::env::var_os("CAPSIMO_FUZZ_SEEDS").map(PathBuf::from) else {
        return;
    };
    std::fs::create_dir_all(seeds.join("map_file")).unwrap();
    std::fs::write(seeds.join("map_file/maps.h5"), &bytes).unwrap();
    let plants = Path::new(env!("CARGO_MANIFEST_DIR")).join("plants");
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        format!(
            "name = \"seed\"\ncycle = \"nedc\"\nstep_s = 1.0\n\
             [[plant]]\nname = \"mild\"\nfile = \"{}/compact-mild.toml\"\n\
             [dp]\nsoc_points = 11\ncoolant_points = 3\n\
             [[case]]\nname = \"warm\"\nt0_c = 60.0\n",
            plants.display()
        ),
    )
    .unwrap();
    let study = capsimo::Study::load(&study).unwrap();
    let options = capsimo::RunOptions {
        cache_dir: Some(Path::new(env!("CARGO_TARGET_TMPDIR")).join("map-cache")),
        no_cache: false,
        ..Default::default()
    };
    let run = capsimo::run_study(&study, &options, &capsimo::QuietRun).unwrap();
    let results = dir.path().join("results.h5");
    capsimo::results::write_hdf5(&run, &results).unwrap();
    capsimo::results::read_hdf5(&results).unwrap();
    std::fs::create_dir_all(seeds.join("results_file")).unwrap();
    std::fs::copy(&results, seeds.join("results_file/results.h5")).unwrap();
}
