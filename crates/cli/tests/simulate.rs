//! `capsimo simulate`: the summary, the JSON keys, the trajectory files, errors.

use std::process::Command;

fn capsimo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_capsimo"))
}

fn plant(kind: &str) -> String {
    format!(
        "{}/../../plants/compact-{kind}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn json_summary_has_the_documented_keys() {
    let out = capsimo()
        .args([
            "simulate",
            "--plant",
            &plant("combined"),
            "--cycle",
            "nedc",
            "--t0",
            "90",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
    let out = capsimo()
        .args([
            "simulate",
            "--plant",
            &plant("mild"),
            "--cycle",
            "hwfet",
            "--soc0",
            "0.55",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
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
    let out = capsimo()
        .args([
            "simulate",
            "--plant",
            &plant("combined"),
            "--cycle",
            "nedc",
            "--out",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn hdf5_trajectory_has_datasets_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("udds.h5");
    let out = capsimo()
        .args([
            "simulate",
            "--plant",
            &plant("mild"),
            "--cycle",
            "udds",
            "--out",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = hdf5::File::open(&path).unwrap();
    let v = file
        .dataset("demand/v_veh")
        .unwrap()
        .read_raw::<f64>()
        .unwrap();
    let f = file
        .dataset("demand/f_veh")
        .unwrap()
        .read_raw::<f64>()
        .unwrap();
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
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn errors_name_the_cause_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    // Unknown output extension: refused before simulating.
    let out = capsimo()
        .args([
            "simulate",
            "--plant",
            &plant("mild"),
            "--cycle",
            "nedc",
            "--out",
        ])
        .arg(dir.path().join("x.txt"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains(".csv"));
    // A bad parameter file names the key.
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(plant("mild"))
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
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("vehicle.mass_kg"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Unknown cycle.
    let out = capsimo()
        .args(["simulate", "--plant", &plant("mild"), "--cycle", "nope"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only bad.toml"
    );
}
