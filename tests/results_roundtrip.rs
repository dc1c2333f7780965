//! A results file read back with `capsimo::results::read_hdf5` holds what the
//! run produced (the Python package reads results files through it).

use capsimo::Study;
use capsimo::{QuietRun, RunOptions, run_study};

#[test]
fn results_file_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let plants = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("plants");
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        format!(
            "name = \"roundtrip\"\ncycle = \"nedc\"\nstep_s = 1.0\nbaseline = \"mild/warm\"\n\
             [[plant]]\nname = \"mild\"\nfile = \"{}/compact-mild.toml\"\n\
             [dp]\nsoc_points = 21\ncoolant_points = 5\n\
             [[case]]\nname = \"warm\"\nt0_c = 60.0\n",
            plants.display()
        ),
    )
    .unwrap();
    let study = Study::load(&study).unwrap();
    let options = RunOptions {
        // The map cache shared by the test suite (keyed like the real cache).
        cache_dir: Some(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("map-cache")),
        no_cache: false,
        ..Default::default()
    };
    let run = run_study(&study, &options, &QuietRun).unwrap();
    let path = dir.path().join("results.h5");
    capsimo::results::write_hdf5(&run, &path).unwrap();
    let back = capsimo::results::read_hdf5(&path).unwrap();

    assert_eq!(back.study.file.name, "roundtrip");
    assert_eq!(back.study.text, study.text);
    assert_eq!(back.cycles, run.cycles);
    assert_eq!(back.case_cycles, run.case_cycles);
    assert_eq!(back.plants.len(), 1);
    assert_eq!(back.plants[0].info, run.plants[0].info);
    assert_eq!(back.plants[0].demands, run.plants[0].demands);
    // The file holds the same StudyResults: every report reads the same.
    use capsimo::results::report;
    assert_eq!(report::summary_json(&back), report::summary_json(&run));
    assert_eq!(report::table1(&back), report::table1(&run));
    assert_eq!(report::details(&back), report::details(&run));
    // Loaded results write the same file again.
    let again = dir.path().join("again.h5");
    capsimo::results::write_hdf5(&back, &again).unwrap();
    let twice = capsimo::results::read_hdf5(&again).unwrap();
    assert_eq!(report::summary_json(&twice), report::summary_json(&run));
    // NaN marks values beyond the operating region: compare the printed form.
    let printed = |m: &capsimo::qsmodel::MapSet| format!("{m:?}");
    assert!(
        printed(&back.plants[0].maps) == printed(&run.plants[0].maps),
        "maps round trip exactly"
    );
    let (a, b) = (&run.cases[0], &back.cases[0]);
    assert_eq!(
        (a.plant.as_str(), a.case.as_str()),
        (b.plant.as_str(), b.case.as_str())
    );
    for (name, x, y) in [
        ("fuel_g", a.fuel_g, b.fuel_g),
        ("soc_final", a.soc_final, b.soc_final),
        ("cost", a.cost, b.cost),
        ("soc_value_g", a.soc_value_g, b.soc_value_g),
        ("verify.fuel_g", a.verify.fuel_g, b.verify.fuel_g),
        (
            "verify.corrected",
            a.verify.corrected_discrepancy_pct,
            b.verify.corrected_discrepancy_pct,
        ),
    ] {
        assert_eq!(x, y, "{name}");
    }
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(a.verify.trace, b.verify.trace);
    assert_eq!(b.verify.trace.soc.len(), a.trajectory.soc.len());
    assert!(
        a.soc_value_g > 100.0 && a.soc_value_g < 2000.0,
        "soc value {} g",
        a.soc_value_g
    );
}

/// A results file of format version 1 (before cases had cycles: one
/// `/cycle`, each plant's `demand/` series in its group), written by
/// capsimo before that change (`tests/data/results-v1.h5`: the mild plant on
/// the first 60 s of JP 10-15, one case), still reads: every case on its one
/// cycle, the plant's demand on it.
#[test]
fn a_results_file_of_format_version_1_still_reads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/results-v1.h5");
    let r = capsimo::results::read_hdf5(&path).unwrap();
    let names: Vec<&str> = r.cycles.iter().map(|c| c.name()).collect();
    assert_eq!(names, ["short60"]);
    assert_eq!(r.cycle().len(), 61);
    assert_eq!(r.case_cycles, ["short60"]);
    assert_eq!(r.cases.len(), 1);
    assert_eq!(r.cases[0].cycle, "short60");
    let demand = r.plants[0].demand("short60").unwrap();
    assert_eq!(r.plants[0].demands.len(), 1);
    assert_eq!(demand.demand.len(), 60);
    assert!(demand.own_controller_fuel_g > 0.0 && demand.max_speed_error_kmh.is_finite());
    assert_eq!(r.cases[0].normalized, 1.0);
    let json = capsimo::results::report::summary_json(&r);
    assert_eq!(json["cycles"], serde_json::json!(["short60"]));
    assert_eq!(json["cases"][0]["cycle"], "short60");
    // Written again, it is a file of the current version holding the same.
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("again.h5");
    capsimo::results::write_hdf5(&r, &again).unwrap();
    let back = capsimo::results::read_hdf5(&again).unwrap();
    assert_eq!(back.plants[0].demands, r.plants[0].demands);
    assert_eq!(capsimo::results::report::summary_json(&back), json);
}
