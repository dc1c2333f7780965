//! `capsimo maps` end to end on the mild reference plant (coarse grids).

mod common;

use common::{capsimo, entries, failed, ok, plant};

#[test]
fn maps_json_lists_every_map_and_writes_a_loadable_file() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("maps-input.toml");
    let text = format!(
        "plant = \"{}\"\n{}",
        plant("compact-mild"),
        common::COARSE_MAPS
    );
    std::fs::write(&input, &text).unwrap();
    let out = dir.path().join("maps.h5");
    let output = capsimo()
        .args(["maps"])
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--json", "--quiet"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(&output)).unwrap();
    // The expected sizes from the grid the input defines and the plant's
    // gears (its file), not from capsimo's counters.
    let grid: toml::Table = text.parse().unwrap();
    let n = |map: &str, axis: &str| -> u64 {
        grid["maps"][map][axis]["n"]
            .as_integer()
            .unwrap()
            .try_into()
            .unwrap()
    };
    let plant_file: toml::Table = std::fs::read_to_string(plant("compact-mild"))
        .unwrap()
        .parse()
        .unwrap();
    let gears = plant_file["driveline"]["gear_ratios"]
        .as_array()
        .unwrap()
        .len() as u64;
    // (map, lines: the axes each line holds fixed, nodes: lines × its load axis)
    let expected = [
        (
            "ice",
            n("ice", "omega_s_rad_s") * n("ice", "temp_c"),
            n("ice", "tau_s_nm"),
        ),
        (
            "em1",
            n("em1", "omega_s_rad_s") * n("em1", "soc"),
            n("em1", "tau_em1_nm"),
        ),
        ("trn", n("trn", "v_veh_mps") * gears, n("trn", "f_trn_n")),
    ];
    let maps = capsimo::qsmodel::MapSet::load(&out).unwrap();
    for (map, lines, load_points) in expected {
        let m = &v["maps"][map];
        let count = |key: &str| {
            m[key]
                .as_u64()
                .unwrap_or_else(|| panic!("{map}.{key} in {v}"))
        };
        assert_eq!(count("lines"), lines, "{map}: {m}");
        assert_eq!(count("nodes"), lines * load_points, "{map}: {m}");
        // Every simulated point has one status, and every line has a point.
        assert_eq!(
            count("settled") + count("infeasible") + count("unsettled") + count("edge_probes"),
            count("points"),
            "{map}: {m}"
        );
        assert!(count("points") >= lines, "{map}: {m}");
        // The feasible nodes are those of the file written.
        let feasible = match map {
            "ice" => maps.ice.0.feasible(),
            "em1" => maps.em1.as_ref().unwrap().0.feasible(),
            _ => maps.trn.as_ref().unwrap().0.feasible(),
        };
        assert_eq!(feasible.len() as u64, lines * load_points, "{map}");
        let in_file = feasible.iter().filter(|&&f| f).count() as u64;
        assert_eq!(count("feasible_nodes"), in_file, "{map}: {m}");
        assert!(in_file > 0, "{map}");
        assert!(m["simulated_s"].as_f64().unwrap() > 0.0, "{map}: {m}");
    }
    assert!(
        v["maps"].get("em2").is_none(),
        "the mild plant has no f_EM2"
    );
    assert!(v["simulated_s_total"].as_f64().unwrap() > 0.0);
    assert!(v["wall_s"].is_number());
    assert!(maps.em2.is_none());
    // Only the input and the finished file are left in the directory.
    assert_eq!(entries(dir.path()), 2);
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
