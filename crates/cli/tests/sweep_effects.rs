//! A sweep's axes take effect, and a variant is what a plain run of its
//! emitted study gives, bit for bit. Four variants (mode = "zip"), each
//! differing from the first in one axis: the cycle (a CSV path relative to
//! the study, or a shipped name), `criterion.c4_gear_shift`, a plant key
//! (`combined.battery.capacity_ah`). Coarse maps and DP keep it fast.

mod common;

use std::path::{Path, PathBuf};

use capsimo::Study;
use capsimo::plant::Cycle;
use capsimo::results::{StudyResults, read_hdf5};
use common::{COARSE_MAPS, capsimo, ok, root};

/// The study: its own cycle (NEDC) is never run, every variant names its
/// cycle; a coarse DP (Table 1's weights) on one case.
const STUDY: &str = r#"
name = "effects"
cycle = "nedc"
step_s = 1.0

[[plant]]
name = "combined"
file = "combined.toml"

[criterion]
c1_fuel_per_kg = 1000.0
c2_soc_window = 1.0e4
c3_engine_switch = 1.0
c4_gear_shift = 0.2
c5_terminal_soc = 1.0e5
soc_min = 0.4
soc_max = 0.6
soc0 = 0.5
final_soc_tolerance = 0.005

[dp]
soc_min = 0.3
soc_max = 0.7
soc_points = 21
coolant_min_c = 20.0
coolant_max_c = 100.0
coolant_points = 5
ice_torque_points = 7
em2_force_points = 7
series_speed_points = 6

[[case]]
name = "cold"
t0_c = 30.0
"#;

/// Variant 0 the reference; 1: another cycle; 2: another gear-shift
/// weight; 3: another battery.
const SWEEP: &str = r#"
[sweep]
mode = "zip"
cycle = ["short.csv", "jp_10_15", "short.csv", "short.csv"]
criterion.c4_gear_shift = [0.0, 0.0, 20.0, 0.0]
"combined.battery.capacity_ah" = [5.0, 5.0, 5.0, 7.0]
"#;

/// The study folder: the study, its plant file and `short.csv` (the first
/// 240 s of JP 10-15) beside it.
fn study_dir(dir: &Path, sweep: &str) -> PathBuf {
    std::fs::copy(
        root().join("plants/compact-combined.toml"),
        dir.join("combined.toml"),
    )
    .unwrap();
    let jp = std::fs::read_to_string(root().join("cycles/jp_10_15.csv")).unwrap();
    let short: Vec<&str> = jp.lines().take(241).collect();
    std::fs::write(dir.join("short.csv"), short.join("\n") + "\n").unwrap();
    let path = dir.join("effects.toml");
    std::fs::write(&path, format!("{STUDY}{COARSE_MAPS}{sweep}")).unwrap();
    path
}

/// A case's JSON summary without its wall times (the rest is determined).
fn without_walls(case: &serde_json::Value) -> serde_json::Value {
    let mut case = case.clone();
    let map = case.as_object_mut().unwrap();
    for key in ["dp_wall_s", "dp_evaluations_per_s"] {
        assert!(map.remove(key).is_some(), "{key}");
    }
    case
}

/// What must be equal, bit for bit, between two runs of one study: the
/// cycle, the demand and every case's trajectory, replay and figures, in
/// their printed forms (which round-trip every f64, NaN included).
fn same_results(a: &StudyResults, b: &StudyResults, what: &str) {
    let printed = |r: &StudyResults| {
        let cases: Vec<String> = r
            .cases
            .iter()
            .map(|c| {
                format!(
                    "{:?} {:?} {:?} {:?} {:?} {:?}",
                    c.trajectory,
                    c.verify.trace,
                    c.fuel_g.to_bits(),
                    c.cost.to_bits(),
                    c.soc_value_g.to_bits(),
                    c.verify.fuel_g.to_bits()
                )
            })
            .collect();
        (
            format!("{:?}", r.cycles),
            format!("{:?}", r.plants[0].demands),
            cases,
        )
    };
    let (a, b) = (printed(a), printed(b));
    assert!(a.0 == b.0, "{what}: the cycles differ");
    assert!(a.1 == b.1, "{what}: the demands differ");
    assert!(a.2 == b.2, "{what}: the cases differ");
}

#[test]
fn each_axis_changes_its_variant_and_a_variant_equals_a_plain_run_of_its_study() {
    let dir = tempfile::tempdir().unwrap();
    study_dir(dir.path(), SWEEP);
    let cache = dir.path().join("cache");
    // The study and the output by relative paths, from the study's folder.
    let out = capsimo()
        .current_dir(dir.path())
        .args(["sweep", "effects.toml", "-o", "out", "--json", "-q"])
        .args(["--cache-dir", cache.to_str().unwrap()])
        .output()
        .unwrap();
    let summary: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let variants = summary["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 4);
    let mut results = Vec::new();
    for v in variants {
        assert!(v["error"].is_null(), "{v}");
        let folder = dir
            .path()
            .join("out/variants")
            .join(v["id"].as_str().unwrap());
        let p = &v["parameters"];
        // The emitted study names the variant's values.
        let study = Study::load(&folder.join("study.toml")).unwrap();
        let cycle = p["cycle"].as_str().unwrap();
        let expected_cycle = match cycle {
            "short.csv" => dir.path().join("short.csv").display().to_string(),
            name => name.to_string(),
        };
        assert_eq!(study.file.cycle, expected_cycle);
        let c4 = p["criterion.c4_gear_shift"].as_f64().unwrap();
        assert_eq!(study.file.criterion.c4_gear_shift, Some(c4));
        // The variant ran on its cycle, with its plant.
        let run = read_hdf5(&folder.join("results.h5")).unwrap();
        let on = Cycle::load(&expected_cycle).unwrap().resample(1.0).unwrap();
        assert!(
            *run.cycle() == on,
            "variant {}: not run on {cycle}",
            v["index"]
        );
        let ah = p["combined.battery.capacity_ah"].as_f64().unwrap();
        let battery = run.plants[0].info.battery.unwrap();
        assert_eq!(battery.capacity_ah, ah, "variant {}", v["index"]);
        // A plain `capsimo run` of the emitted study gives the same, bit
        // for bit (its maps from the sweep's cache).
        let plain_h5 = dir.path().join(format!("plain-{}.h5", v["index"]));
        let plain = capsimo()
            .args(["run", folder.join("study.toml").to_str().unwrap()])
            .args(["--json", "-q", "--cache-dir", cache.to_str().unwrap()])
            .args(["-o", plain_h5.to_str().unwrap()])
            .output()
            .unwrap();
        let plain_json: serde_json::Value = serde_json::from_str(&ok(&plain)).unwrap();
        let what = format!("variant {} ({p})", v["index"]);
        assert_eq!(
            without_walls(&v["cases"][0]),
            without_walls(&plain_json["cases"][0]),
            "{what}: the sweep's record and the plain run's summary"
        );
        same_results(&run, &read_hdf5(&plain_h5).unwrap(), &what);
        results.push((v["cases"][0].clone(), run));
    }
    let case = |i: usize, key: &str| results[i].0[key].as_f64().unwrap();
    // The cycle: another length and distance.
    let (short, jp) = (&results[0].1, &results[1].1);
    assert_eq!((short.cycle().len(), jp.cycle().len()), (240, 661));
    assert!(jp.cycle().distance_m() > 2.0 * short.cycle().distance_m());
    // The gear-shift weight: far fewer shifts at a high weight.
    let (shifts, heavy) = (case(0, "gear_shifts"), case(2, "gear_shifts"));
    assert!(
        heavy < shifts / 2.0,
        "gear shifts: {shifts} at c4 = 0, {heavy} at c4 = 20"
    );
    // The battery: another mass (its cells) and another optimum.
    let added = |i: usize| variants[i]["added_mass_kg"].as_f64().unwrap();
    assert!(added(3) > added(0), "the bigger battery weighs more");
    assert_ne!(case(3, "fuel_g"), case(0, "fuel_g"));
}

#[test]
fn variants_of_a_study_given_by_a_relative_path_name_its_files_absolutely() {
    // The study's own CSV cycle, and a plant that no axis changes: the
    // emitted study (in another folder) must still find both.
    let dir = tempfile::tempdir().unwrap();
    let path = study_dir(
        dir.path(),
        "[sweep]\ncriterion.c4_gear_shift = [0.0, 1.0]\n",
    );
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("cycle = \"nedc\"", "cycle = \"short.csv\"");
    std::fs::write(&path, text).unwrap();
    let out = capsimo()
        .current_dir(dir.path())
        .args(["sweep", "effects.toml", "--emit", "emitted"])
        .output()
        .unwrap();
    let listing = ok(&out);
    let folders: Vec<&str> = listing
        .lines()
        .map(|l| l.split('\t').next().unwrap())
        .collect();
    assert_eq!(folders.len(), 2, "{listing}");
    for folder in folders {
        let study = Study::load(&Path::new(folder).join("study.toml")).unwrap();
        assert_eq!(
            study.file.cycle,
            dir.path().join("short.csv").display().to_string()
        );
        Cycle::load(&study.cycle_arg()).unwrap();
        let plant = study.plant_path(&study.file.plants[0]).unwrap();
        assert!(
            plant.is_absolute() && plant.is_file(),
            "{}",
            plant.display()
        );
    }
}

#[test]
fn cases_on_their_own_cycles_carry_them_through_a_sweep_and_its_table() {
    // Two cases: the study's CSV cycle and a case's own (another CSV,
    // relative to the study, which a variant's study must still find).
    let dir = tempfile::tempdir().unwrap();
    let path = study_dir(
        dir.path(),
        "[sweep]\ncriterion.c4_gear_shift = [0.0, 1.0]\n",
    );
    let jp = std::fs::read_to_string(root().join("cycles/jp_10_15.csv")).unwrap();
    let other: Vec<&str> = jp.lines().take(121).collect();
    std::fs::write(dir.path().join("other.csv"), other.join("\n") + "\n").unwrap();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("cycle = \"nedc\"", "cycle = \"short.csv\"")
        .replace(
            "t0_c = 30.0\n",
            "t0_c = 30.0\n\n[[case]]\nname = \"other\"\nt0_c = 30.0\ncycle = \"other.csv\"\n",
        );
    std::fs::write(&path, text).unwrap();
    let out = capsimo()
        .current_dir(dir.path())
        .args(["sweep", "effects.toml", "-o", "out", "--json", "-q"])
        .arg("--cache-dir")
        .arg(Path::new(env!("CARGO_TARGET_TMPDIR")).join("map-cache"))
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    for v in json["variants"].as_array().unwrap() {
        let cycles: Vec<&str> = v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["cycle"].as_str().unwrap())
            .collect();
        assert_eq!(cycles, ["short", "other"], "{v}");
    }
    let csv = std::fs::read_to_string(dir.path().join("out/sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (case, cycle) = (at("case"), at("cycle"));
    assert_eq!(cycle, case + 1, "{header:?}");
    let rows: Vec<(String, String)> = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[case].to_string(), cells[cycle].to_string())
        })
        .collect();
    let expected = ["cold", "other", "cold", "other"].map(|c| {
        let on = if c == "cold" { "short" } else { "other" };
        (c.to_string(), on.to_string())
    });
    assert_eq!(rows, expected);
}
