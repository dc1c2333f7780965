//! Failures isolated per plant and case, through the real `capsimo` binary:
//! a study with a plant that fails (a panic in its demand run) and a case
//! whose DP is infeasible keeps every other result, bit for bit equal to a
//! run without the failing ones, and records each failure in the text
//! report, the JSON, the results file and the exit code (3).

#[macro_use]
mod common;

use std::path::{Path, PathBuf};

use common::{capsimo, root};

/// Coarse maps and a coarse DP: this is about which results are kept.
const COARSE: &str = concat!(
    r#"
[dp]
soc_points = 21
coolant_points = 3
ice_torque_points = 5
"#,
    tiny_maps!()
);

/// The healthy plant's cases: `hot`, and `tight`, whose final soc window
/// (±1e-5) no soc grid state reaches, so its DP is infeasible.
const CASES: &str = "[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n[[case]]\nname = \"tight\"\nt0_c = 90.0\nfinal_soc_tolerance = 0.00001\n\n";

/// A fault-injecting plant that panics 30 s into any simulation (so in its
/// demand run, before any map).
fn sick_plant(dir: &Path) -> PathBuf {
    let path = dir.join("sick.toml");
    let healthy = root().join("plants/compact-combined.toml");
    std::fs::write(
        &path,
        format!(
            "kind = \"faulty\"\nwraps = \"{}\"\n\n[fault]\nkind = \"panic\"\nafter_s = 30.0\n",
            healthy.display()
        ),
    )
    .unwrap();
    path
}

/// A study file `name.toml` in `dir` with these plant and case tables.
fn study(dir: &Path, name: &str, head: &str, plants: &[(&str, &Path)], cases: &str) -> PathBuf {
    let mut text = format!("name = \"{name}\"\ncycle = \"nedc\"\n{head}\n");
    for (plant, file) in plants {
        text += &format!(
            "[[plant]]\nname = \"{plant}\"\nfile = \"{}\"\n\n",
            file.display()
        );
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text + cases + COARSE).unwrap();
    path
}

fn run(dir: &Path, args: &[&str]) -> std::process::Output {
    capsimo()
        .args(args)
        .args(["--quiet", "--cache-dir", "cache"])
        .current_dir(dir)
        .output()
        .unwrap()
}

fn run_report(dir: &Path, args: &[&str]) -> std::process::Output {
    capsimo()
        .arg("report")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// A `--json` report's case without its wall times and rates.
fn without_timings(case: &serde_json::Value) -> serde_json::Value {
    let mut case = case.clone();
    case.as_object_mut()
        .unwrap()
        .retain(|k, _| !k.contains("wall_s") && !k.ends_with("_per_s"));
    case
}

/// `capsimo report` prints what the run printed (`report`), failures
/// included; a file edited after the run is refused unless `--no-verify`.
fn report_reads_the_file_back(dir: &Path, report: &serde_json::Value) {
    // `capsimo report` prints what the run printed, failures included.
    let out = run_report(dir, &["both.h5", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reported: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(reported["failed"], report["failed"]);
    assert_eq!(
        without_timings(&reported["cases"][0]),
        without_timings(&report["cases"][0])
    );
    // Edited after the run (a valid HDF5 file, another checksum): refused,
    // unless --no-verify.
    let file = hdf5::File::open_rw(dir.join("both.h5")).unwrap();
    capsimo_files::h5::write_str_attr(&file, "note", "edited").unwrap();
    file.close().unwrap();
    let out = run_report(dir, &["both.h5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("both.h5: the file is damaged or was changed after capsimo wrote it"),
        "{err}"
    );
    assert!(err.contains("capsimo report --no-verify"), "{err}");
    let out = run_report(dir, &["missing.h5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("missing.h5: cannot read the file: No such file"),
        "{err}"
    );
    assert!(
        !err.contains("--no-verify"),
        "a missing file is not damaged: {err}"
    );
    let out = run_report(dir, &["both.h5", "--no-verify", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_failing_plant_and_case_are_recorded_and_every_other_result_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let healthy = root().join("plants/compact-combined.toml");
    let sick = sick_plant(dir.path());
    let both = study(
        dir.path(),
        "both",
        "",
        &[("healthy", &healthy), ("sick", &sick)],
        CASES,
    );
    let out = run(
        dir.path(),
        &["run", both.to_str().unwrap(), "--json", "-o", "both.h5"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("2 of the study's plants or cases failed"),
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 1, "{report}");
    assert_eq!(
        (cases[0]["plant"].as_str(), cases[0]["case"].as_str()),
        (Some("healthy"), Some("hot"))
    );
    let failed = report["failed"].as_array().unwrap();
    assert_eq!(failed.len(), 2, "{report}");
    // Study order: healthy's tight case, then the whole sick plant.
    assert_eq!(failed[0]["plant"], "healthy");
    assert_eq!(failed[0]["case"], "tight");
    assert_eq!(failed[0]["stage"], "dp");
    let tight = failed[0]["message"].as_str().unwrap();
    assert!(
        tight.contains("infeasible") && tight.contains("final_soc_tolerance"),
        "{tight}"
    );
    assert_eq!(failed[1]["plant"], "sick");
    assert_eq!(failed[1]["case"], serde_json::Value::Null);
    assert_eq!(failed[1]["stage"], "demand");
    let panic = failed[1]["message"].as_str().unwrap();
    assert!(
        panic.contains("panicked in `advance`") && panic.contains("sick"),
        "{panic}"
    );
    assert_eq!(report["plants"].as_array().unwrap().len(), 1);

    // The kept result equals a run of the healthy plant's hot case alone.
    let alone = study(
        dir.path(),
        "alone",
        "",
        &[("healthy", &healthy)],
        "[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n",
    );
    let out = run(dir.path(), &["run", alone.to_str().unwrap(), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report_alone: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        without_timings(&cases[0]),
        without_timings(&report_alone["cases"][0])
    );
    assert_eq!(report_alone["failed"].as_array().unwrap().len(), 0);

    // The results file holds the failures in /failures, in study order.
    let file = hdf5::File::open(dir.path().join("both.h5")).unwrap();
    let g = file.group("failures").unwrap();
    assert_eq!(g.member_names().unwrap().len(), 2);
    let attr =
        |i: &str, name: &str| capsimo_files::h5::read_str_attr(&g.group(i).unwrap(), name).unwrap();
    assert_eq!(
        (attr("0", "plant"), attr("0", "case"), attr("0", "stage")),
        ("healthy".into(), "tight".into(), "dp".into())
    );
    assert_eq!(
        (attr("1", "plant"), attr("1", "case"), attr("1", "stage")),
        ("sick".into(), String::new(), "demand".into())
    );
    assert_eq!(attr("1", "message"), panic);
    assert!(file.group("cases/sick").is_err() && file.group("plants/sick").is_err());
    drop((g, file));

    report_reads_the_file_back(dir.path(), &report);

    // The text report: a failed cell, a failed row with the reason.
    let out = run(dir.path(), &["run", both.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("healthy      tight       failed in dp: "),
        "{text}"
    );
    assert!(
        text.contains("sick         (all)       failed in demand: "),
        "{text}"
    );
    let sick_row = text
        .lines()
        .find(|l| l.starts_with("sick ") && !l.contains("failed in"))
        .unwrap();
    assert_eq!(sick_row.matches("failed").count(), 2, "{sick_row}");
}

#[test]
fn strict_stops_at_the_first_failure_and_a_failed_baseline_normalises_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let healthy = root().join("plants/compact-combined.toml");
    let sick = sick_plant(dir.path());
    let plants = [("healthy", healthy.as_path()), ("sick", sick.as_path())];
    let hot = "[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n";
    let s = study(dir.path(), "s", "baseline = \"sick/hot\"", &plants, hot);
    let out = run(
        dir.path(),
        &["run", s.to_str().unwrap(), "--strict", "-o", "strict.h5"],
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("panicked in `advance`"), "{stderr}");
    assert!(!dir.path().join("strict.h5").exists());

    let out = run(dir.path(), &["run", s.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        report["cases"][0]["normalized"],
        serde_json::Value::Null,
        "{report}"
    );
    assert!(report["cases"][0]["fuel_g"].as_f64().unwrap() > 0.0);
    let out = run(dir.path(), &["run", s.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("(not normalised: the baseline sick / hot failed)"),
        "{text}"
    );

    // Nothing succeeded: the run is the first failure's error.
    let only_sick = study(dir.path(), "only", "", &[("sick", &sick)], hot);
    let out = run(
        dir.path(),
        &["run", only_sick.to_str().unwrap(), "-o", "only.h5"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("panicked in `advance`"));
    assert!(!dir.path().join("only.h5").exists());
}
