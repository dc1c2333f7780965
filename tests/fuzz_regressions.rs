//! Replays every input the fuzzers found a problem with (minimised, under
//! `tests/fuzz-regressions/<target>/`) through the same target body the fuzz
//! binaries run (`fuzz/targets.rs`): each must now return a typed error or a
//! value, never panic. Also writes the HDF5 seed files of the fuzz corpus.

#[path = "../fuzz/targets.rs"]
mod targets;

use std::path::{Path, PathBuf};

fn regressions_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions")
}

#[test]
fn every_regression_input_passes_its_target() {
    let mut replayed = 0;
    let mut failed = Vec::new();
    for (name, target) in targets::TARGETS {
        let Ok(entries) = std::fs::read_dir(regressions_dir().join(name)) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            let data = std::fs::read(&path).unwrap();
            if std::panic::catch_unwind(|| target(&data)).is_err() {
                failed.push(path.display().to_string());
            }
            replayed += 1;
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {replayed} inputs panicked: {failed:?}",
        failed.len()
    );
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
