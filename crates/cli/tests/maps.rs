//! `capsimo maps` end to end on the mild reference plant.

mod common;

use common::{capsimo, entries, failed, ok, plant};

#[test]
fn maps_json_lists_every_map_and_writes_a_loadable_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("maps.h5");
    let output = capsimo()
        .args(["maps", &plant("compact-mild"), "-o"])
        .arg(&out)
        .args(["--json", "--quiet"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(&output)).unwrap();
    for map in ["ice", "em1", "trn"] {
        for key in [
            "points",
            "settled",
            "infeasible",
            "unsettled",
            "edge_probes",
            "simulated_s",
        ] {
            assert!(v["maps"][map][key].is_number(), "{map}.{key} in {v}");
        }
    }
    assert!(
        v["maps"].get("em2").is_none(),
        "the mild plant has no f_EM2"
    );
    assert!(v["simulated_s_total"].as_f64().unwrap() > 0.0);
    assert!(v["wall_s"].is_number());
    let maps = capsimo::qsmodel::MapSet::load(&out).unwrap();
    assert!(maps.em2.is_none());
    // Only the finished file is left in the directory.
    assert_eq!(entries(dir.path()), 1);
}

#[test]
fn a_bad_maps_table_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        format!(
            "plant = \"{}\"\n[maps.ice]\nomega_rpm = 3\n",
            plant("compact-mild")
        ),
    )
    .unwrap();
    let output = capsimo()
        .args(["maps"])
        .arg(&study)
        .args(["-o"])
        .arg(dir.path().join("m.h5"))
        .output()
        .unwrap();
    let err = failed(&output);
    assert!(err.contains("omega_rpm"), "{err}");
    assert!(!dir.path().join("m.h5").exists());
}
