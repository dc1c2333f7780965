//! HDF5 round trip of a generated map set.

use capsimo_qsmodel::testing::AnalyticFactory;
use capsimo_qsmodel::{
    GenerationReport, GeneratorOptions, MapGenerator, MapGrids, MapSet, NoObserver,
};

fn small_grids() -> MapGrids {
    let mut g = MapGrids::default();
    g.ice.omega_s_rad_s.n = 4;
    g.ice.temp_c.n = 3;
    g.em1.omega_s_rad_s.n = 4;
    g.trn.v_veh_mps.n = 4;
    g.em2.v_veh_mps.n = 4;
    g
}

/// The map set of `factory` on the small grids.
fn generate(factory: &AnalyticFactory) -> (MapSet, GenerationReport) {
    MapGenerator::new(factory, small_grids(), GeneratorOptions::default())
        .unwrap()
        .generate(&NoObserver)
        .unwrap()
}

#[test]
fn round_trip_is_exact_and_atomic() {
    let (maps, report) = generate(&AnalyticFactory::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("maps.h5");
    maps.save(&path, Some(&report)).unwrap();
    let back = MapSet::load(&path).unwrap();
    // Bit-exact (NaN-aware): compare the debug renderings, which print every f64 exactly.
    assert_eq!(format!("{back:?}"), format!("{maps:?}"));
    assert_eq!(
        MapGrids::from_toml_str(&back.info.config_toml).unwrap(),
        small_grids()
    );
    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    // A failed write leaves nothing.
    let bad = dir.path().join("missing-dir").join("maps.h5");
    assert!(maps.save(&bad, None).is_err());
    assert!(!bad.exists());
}

#[test]
fn the_mild_plant_round_trips_without_em2() {
    let (maps, _) = generate(&AnalyticFactory {
        without_em2: true,
        ..Default::default()
    });
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mild.h5");
    maps.save(&path, None).unwrap();
    let back = MapSet::load(&path).unwrap();
    assert!(back.em2.is_none());
    assert_eq!(format!("{back:?}"), format!("{maps:?}"));
    let e = MapSet::load(&dir.path().join("nope.h5")).unwrap_err();
    assert!(e.to_string().contains("nope.h5"), "{e}");
}
