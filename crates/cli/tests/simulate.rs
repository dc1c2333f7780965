//! `capsimo simulate`: the summary, the JSON keys, the trajectory files, errors.

mod common;

use std::process::Output;

use common::{capsimo, entries, failed, ok, plant};

/// `capsimo simulate` of the compact `kind` plant on `cycle`, with `extra` arguments.
fn simulate(kind: &str, cycle: &str, extra: &[&str]) -> Output {
    let plant = plant(&format!("compact-{kind}"));
    capsimo()
        .args(["simulate", "--plant", &plant, "--cycle", cycle])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn json_summary_has_the_documented_keys() {
    let out = ok(&simulate("combined", "nedc", &["--t0", "90", "--json"]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "fuel_g",
        "fuel_l_per_100km",
        "distance_km",
        "soc_final",
        "max_speed_error_kmh",
        "t0_c",
        "wall_s",
    ] {
        assert!(v[key].is_number(), "missing {key}: {v}");
    }
    assert_eq!(v["t0_c"], 90.0);
    let l = v["fuel_l_per_100km"].as_f64().unwrap();
    assert!((3.0..7.0).contains(&l), "{l}");
    assert!((v["distance_km"].as_f64().unwrap() - 11.0).abs() < 0.1);
    assert!(v["max_speed_error_kmh"].as_f64().unwrap() < 2.0);
}

#[test]
fn table_output_names_fuel_distance_soc_error_and_time() {
    let text = ok(&simulate("mild", "hwfet", &["--soc0", "0.55"]));
    for word in [
        "fuel",
        "L/100 km",
        "distance",
        "soc",
        "0.550",
        "max |v - v_dem|",
        "wall time",
    ] {
        assert!(text.contains(word), "{word} missing in\n{text}");
    }
}

#[test]
fn csv_trajectory_has_units_and_one_row_per_sample() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nedc.csv");
    ok(&simulate(
        "combined",
        "nedc",
        &["--out", path.to_str().unwrap()],
    ));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap();
    assert!(header.starts_with("t [s],v_dem [m/s],soc [1]"), "{header}");
    assert!(
        header.contains("v_veh [m/s]")
            && header.contains("f_veh [N]")
            && header.contains("tau_s [N*m]")
    );
    assert_eq!(lines.count(), 1181);
    // Only the target is left in the folder (the temporary file was renamed).
    assert_eq!(entries(dir.path()), 1);
}

#[test]
fn hdf5_trajectory_has_datasets_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("udds.h5");
    ok(&simulate(
        "mild",
        "udds",
        &["--out", path.to_str().unwrap()],
    ));
    let file = hdf5::File::open(&path).unwrap();
    let read = |name: &str| file.dataset(name).unwrap().read_raw::<f64>().unwrap();
    let (v, f) = (read("demand/v_veh"), read("demand/f_veh"));
    assert_eq!(v.len(), 1370);
    assert_eq!(f.len(), v.len());
    let units: hdf5::types::VarLenUnicode = file
        .dataset("demand/f_veh")
        .unwrap()
        .attr("units")
        .unwrap()
        .read_scalar()
        .unwrap();
    assert_eq!(units.as_str(), "N");
    assert_eq!(entries(dir.path()), 1);
}

#[test]
fn errors_name_the_cause_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    // Unknown output extension: refused before simulating.
    let x = dir.path().join("x.txt");
    let err = failed(&simulate("mild", "nedc", &["--out", x.to_str().unwrap()]));
    assert!(err.contains(".csv"), "{err}");
    // A bad parameter file names the key.
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(plant("compact-mild"))
        .unwrap()
        .replace("mass_kg = 1495.0", "mass_kg = -3.0");
    std::fs::write(&bad, text).unwrap();
    let out = capsimo()
        .args(["simulate", "--cycle", "nedc", "--plant"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("y.csv"))
        .output()
        .unwrap();
    let err = failed(&out);
    assert!(err.contains("vehicle.mass_kg"), "{err}");
    // Unknown cycle.
    let err = failed(&simulate("mild", "nope", &[]));
    assert!(err.contains("nope"), "{err}");
    assert_eq!(entries(dir.path()), 1, "only bad.toml");
}

#[test]
fn a_cycle_the_plant_cannot_follow_is_an_error_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    // 0 to 60 m/s (216 km/h) in 6 s: no car of ours follows that.
    let cycle = dir.path().join("rocket.csv");
    let mut text = String::from("time_seconds,speed_meters_per_second,grade\n");
    for t in 0..=30 {
        let v = (f64::from(t) * 10.0).min(60.0);
        text.push_str(&format!("{t}.0,{v},0.0\n"));
    }
    std::fs::write(&cycle, text).unwrap();
    let cycle = cycle.to_str().unwrap();
    let out = simulate("mild", cycle, &["--json"]);
    let err = failed(&out);
    assert!(
        err.contains("cannot follow")
            && err.contains("km/h")
            && err.contains("--allow-speed-error"),
        "{err}"
    );
    // The summary is still printed (it shows how far off the plant is).
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let worst = v["max_speed_error_kmh"].as_f64().unwrap();
    assert!(worst > 100.0, "{worst}");
    // Allowed, it is a plain run.
    let allowed = format!("{}", worst.ceil() + 1.0);
    ok(&simulate(
        "mild",
        cycle,
        &["--json", "--allow-speed-error", &allowed],
    ));
    let err = failed(&simulate("mild", "nedc", &["--allow-speed-error", "-1"]));
    assert!(err.contains("--allow-speed-error"), "{err}");
}
