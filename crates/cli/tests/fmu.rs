//! `capsimo export-fmu`, and `capsimo run` on a study whose plant is the
//! exported FMU (acceptance: maps and optimal fuel within 0.5 % of the
//! built-in plant).

mod common;

use std::path::Path;
use std::process::Output;

use common::{capsimo, entries, failed, ok, plant};

/// Runs `capsimo args` in the folder `dir`.
fn run_in(args: &[&str], dir: &Path) -> Output {
    capsimo().args(args).current_dir(dir).output().unwrap()
}

/// Exports plants/compact-combined.toml into `dir` as combined.fmu with a plant file combined-fmu.toml.
fn export(dir: &Path) {
    let out = run_in(
        &[
            "export-fmu",
            &plant("compact-combined"),
            "-o",
            "combined.fmu",
            "--plant-file",
            "combined-fmu.toml",
        ],
        dir,
    );
    let text = ok(&out);
    assert!(text.contains("FMI 2.0 co-simulation, guid {"), "{text}");
}

#[test]
fn export_fmu_writes_an_fmi2_archive_and_a_plant_file() {
    let dir = tempfile::tempdir().unwrap();
    export(dir.path());
    let bytes = std::fs::read(dir.path().join("combined.fmu")).unwrap();
    assert_eq!(&bytes[..2], b"PK", "a zip archive");
    let plant_file = std::fs::read_to_string(dir.path().join("combined-fmu.toml")).unwrap();
    assert!(
        plant_file.contains("kind = \"fmu\"") && plant_file.contains("fmu = \"combined.fmu\""),
        "{plant_file}"
    );
    // The FMU plant runs through the plant-file dispatch of the pipeline.
    let factory = capsimo::plant_factory(&dir.path().join("combined-fmu.toml")).unwrap();
    let info = factory.create().unwrap().info();
    assert_eq!(
        (info.name.as_str(), info.gears, info.parts.em2),
        ("compact-combined-fmu", 6, true)
    );
}

#[test]
fn export_errors_are_clear_and_nothing_is_left_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = capsimo()
        .args(["export-fmu", &plant("compact-combined"), "-o", "x.fmu"])
        .env("CAPSIMO_FMU_SLAVE", "/nonexistent/libcapsimo_fmu_slave.so")
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = failed(&out);
    assert!(
        err.contains("CAPSIMO_FMU_SLAVE names a file that does not exist"),
        "{err}"
    );
    let out = run_in(
        &["export-fmu", "no-such-plant.toml", "-o", "x.fmu"],
        dir.path(),
    );
    let err = failed(&out);
    assert!(
        err.contains("no-such-plant.toml: cannot read the plant file"),
        "{err}"
    );
    assert_eq!(entries(dir.path()), 0, "no partial FMU");
}

#[test]
fn a_broken_fmu_in_a_study_is_an_error_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    export(dir.path());
    std::fs::write(dir.path().join("combined.fmu"), "not a zip").unwrap();
    let study = "name = \"s\"\ncycle = \"nedc\"\n[[plant]]\nname = \"fmu\"\nfile = \"combined-fmu.toml\"\n[[case]]\nname = \"hot\"\nt0_c = 90.0\n";
    std::fs::write(dir.path().join("study.toml"), study).unwrap();
    let out = run_in(&["run", "study.toml", "--quiet"], dir.path());
    assert_eq!(out.status.code(), Some(1), "an error exit, not a signal");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("combined.fmu: not a zip archive"), "{err}");
}

#[test]
fn a_plant_file_declaring_a_topology_capsimo_cannot_optimise_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    export(dir.path());
    let file = dir.path().join("combined-fmu.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("has_battery = true"), "{text}");
    // Without a battery, the battery-power output is unmapped too (else the
    // plant file itself is refused, naming outputs.battery_power).
    std::fs::write(
        &file,
        text.replace("has_battery = true", "has_battery = false")
            .replace("battery_power = \"battery_power\"\n", ""),
    )
    .unwrap();
    let study = "name = \"s\"\ncycle = \"nedc\"\n[[plant]]\nname = \"fmu\"\nfile = \"combined-fmu.toml\"\n[[case]]\nname = \"hot\"\nt0_c = 90.0\n";
    std::fs::write(dir.path().join("study.toml"), study).unwrap();
    let out = run_in(&["run", "study.toml"], dir.path());
    let err = failed(&out);
    assert!(
        err.contains("declares a topology capsimo cannot optimise")
            && err.contains("EM1 and EM2 without a traction battery (has_battery = false)"),
        "{err}"
    );
    // Refused before any simulation: no demand run, no maps.
    assert!(
        !err.contains("] demand") && !err.contains("] maps"),
        "{err}"
    );
}

/// Largest relative difference of two map arrays, relative to the larger magnitude of the map.
fn map_deviation(a: &[f64], b: &[f64]) -> f64 {
    let scale = a
        .iter()
        .chain(b)
        .filter(|v| v.is_finite())
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(1e-300);
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() || y.is_finite())
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

fn flat<const N: usize>(m: &capsimo::qsmodel::grid::Map3<N>) -> Vec<f64> {
    m.values().iter().flatten().copied().collect()
}

#[test]
fn a_study_on_the_exported_fmu_matches_the_built_in_plant_within_half_a_percent() {
    let dir = tempfile::tempdir().unwrap();
    export(dir.path());
    let study = format!(
        r#"name = "fmu-vs-builtin"
description = "The combined HEV on NEDC, hot start: built-in plant against the same plant exported as an FMU"
cycle = "nedc"
step_s = 1.0
baseline = "builtin/hot"

[[plant]]
name = "builtin"
file = "{}"

[[plant]]
name = "fmu"
file = "combined-fmu.toml"

[[case]]
name = "hot"
t0_c = 90.0

# A coarser DP than the default keeps the test short; both plants get the same.
[dp]
soc_points = 41
coolant_points = 4
ice_torque_points = 7
em2_force_points = 7
series_speed_points = 4
"#,
        plant("compact-combined")
    );
    std::fs::write(dir.path().join("study.toml"), study).unwrap();
    let out = run_in(
        &[
            "run",
            "study.toml",
            "--json",
            "--quiet",
            "--cache-dir",
            "cache",
        ],
        dir.path(),
    );
    let v: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let fuel = |plant: &str| {
        v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["plant"] == plant)
            .unwrap()["fuel_g"]
            .as_f64()
            .unwrap()
    };
    let (builtin, fmu) = (fuel("builtin"), fuel("fmu"));
    let diff_pct = 100.0 * (fmu - builtin).abs() / builtin;
    let plants = v["plants"].as_array().unwrap();
    let wall = |name: &str| {
        plants.iter().find(|p| p["plant"] == name).unwrap()["maps_wall_s"]
            .as_f64()
            .unwrap()
    };
    let maps = |name: &str| {
        let file = plants.iter().find(|p| p["plant"] == name).unwrap()["maps_file"]
            .as_str()
            .unwrap()
            .to_string();
        capsimo::qsmodel::MapSet::load(&dir.path().join(file)).unwrap()
    };
    let (a, b) = (maps("builtin"), maps("fmu"));
    let deviations = [
        map_deviation(&flat(&a.ice.0), &flat(&b.ice.0)),
        map_deviation(
            &flat(&a.em1.as_ref().unwrap().0),
            &flat(&b.em1.as_ref().unwrap().0),
        ),
        map_deviation(
            &flat(&a.trn.as_ref().unwrap().0),
            &flat(&b.trn.as_ref().unwrap().0),
        ),
    ];
    println!(
        "optimal fuel: built-in {builtin:.3} g, FMU {fmu:.3} g ({diff_pct:.4} %); map wall time built-in {:.2} s, FMU {:.2} s; map deviations {deviations:?}",
        wall("builtin"),
        wall("fmu")
    );
    assert!(diff_pct <= 0.5, "optimal fuel differs by {diff_pct} %");
    for d in deviations {
        assert!(d <= 0.005, "maps differ by {d}");
    }
}

/// The faulty test FMU of the fmu crate (`crates/fmu/tests/faulty`),
/// compiled with `cc` and zipped into `dir` with a plant file for `fault`
/// (1 segfault, 2 abort, …) at `fault_time` s; returns the plant file name.
fn faulty_plant(dir: &Path, fault: i32, fault_time_s: f64) -> &'static str {
    let src = common::root().join("crates/fmu/tests/faulty");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let so = dir.join("faulty.so");
    let out = std::process::Command::new(&cc)
        .args(["-shared", "-fPIC", "-O1", "-o"])
        .arg(&so)
        .arg(src.join("faulty_fmu.c"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut zip = zip::ZipWriter::new(std::fs::File::create(dir.join("faulty.fmu")).unwrap());
    for (name, file) in [
        ("modelDescription.xml", src.join("modelDescription.xml")),
        ("binaries/linux64/faulty.so", so),
    ] {
        zip.start_file(name, zip::write::SimpleFileOptions::default())
            .unwrap();
        std::io::Write::write_all(&mut zip, &std::fs::read(file).unwrap()).unwrap();
    }
    zip.finish().unwrap();
    let text = std::fs::read_to_string(src.join("faulty.toml")).unwrap()
        + &format!("\n[parameters]\nfault = {fault}\nfault_time = {fault_time_s:?}\n");
    std::fs::write(dir.join("faulty.toml"), text).unwrap();
    "faulty.toml"
}

#[test]
#[cfg(target_os = "linux")]
fn a_segfaulting_fmu_is_an_error_exit_of_capsimo_naming_the_signal() {
    let dir = tempfile::tempdir().unwrap();
    let plant = faulty_plant(dir.path(), 1, 30.0);
    let out = run_in(
        &["simulate", "--plant", plant, "--cycle", "nedc"],
        dir.path(),
    );
    // The host (`capsimo fmu-host`) died; capsimo itself exits with an error.
    assert_eq!(out.status.code(), Some(1), "an error exit, not a signal");
    let err = String::from_utf8_lossy(&out.stderr);
    for part in ["faulty.fmu", "SIGSEGV", "fmi2DoStep", "t = 30.0"] {
        assert!(err.contains(part), "{part} missing in: {err}");
    }
}
