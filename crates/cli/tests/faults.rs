//! Faults inside a plant and interrupts, through the real `capsimo` binary:
//! the fault-injecting plant (`kind = "faulty"`, capsimo_plant::faulty)
//! under `simulate`, `maps`, `run` and `sweep`; SIGINT/SIGTERM sent to a
//! running process. Each fault is a named error (plant, call or map point,
//! time, signal), never a crash; nothing partial is left behind.

#[macro_use]
mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

use common::{capsimo, failed, root};

/// A faulty plant file in `dir` around the reference combined plant.
fn faulty(dir: &Path, fault: &str, after_s: f64) -> PathBuf {
    faulty_when(dir, fault, after_s, "always")
}

/// [`faulty`] acting only `when` (`[fault] when`: "always" or "gear-held").
fn faulty_when(dir: &Path, fault: &str, after_s: f64, when: &str) -> PathBuf {
    let path = if when == "always" {
        dir.join(format!("{fault}.toml"))
    } else {
        dir.join(format!("{fault}-{when}.toml"))
    };
    let healthy = root().join("plants/compact-combined.toml");
    std::fs::write(
        &path,
        format!(
            "kind = \"faulty\"\nwraps = \"{}\"\n\n[fault]\nkind = \"{fault}\"\nafter_s = {after_s:?}\nslow_s_per_call = 0.02\nwhen = \"{when}\"\n",
            healthy.display()
        ),
    )
    .unwrap();
    path
}

/// Coarse map grids (and a short detector cap) so that a fault shows fast.
const COARSE_MAPS: &str = concat!(
    r#"
"#,
    tiny_maps!(),
    r#"[maps.detector]
max_time_s = 20.0
"#
);

/// A `capsimo maps` input: the plant with coarse grids.
fn maps_input(dir: &Path, plant: &Path) -> PathBuf {
    let path = dir.join("maps-input.toml");
    std::fs::write(
        &path,
        format!("plant = \"{}\"\n{COARSE_MAPS}", plant.display()),
    )
    .unwrap();
    path
}

/// A one-plant, one-case study on `plant` with coarse grids.
fn study(dir: &Path, plant: &Path, extra: &str) -> PathBuf {
    let path = dir.join("study.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"faults\"\ncycle = \"nedc\"\n\n[[plant]]\nname = \"sick\"\nfile = \"{}\"\n\n[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n[dp]\nsoc_points = 21\ncoolant_points = 3\nice_torque_points = 5\n{extra}{COARSE_MAPS}",
            plant.display()
        ),
    )
    .unwrap();
    path
}

/// Files in `dir` (recursively) whose name marks an unfinished write.
fn temp_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            found.extend(temp_files(&p));
        } else if p
            .file_name()
            .is_some_and(|n| n.to_string_lossy().contains(".tmp-"))
        {
            found.push(p);
        }
    }
    found
}

fn in_dir(dir: &Path, args: &[&str]) -> Output {
    capsimo().args(args).current_dir(dir).output().unwrap()
}

#[test]
fn simulate_names_each_fault_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (fault, says) in [
        ("panic", "panicked in `advance` at t = "),
        ("nan", "`fuel_flow` = NaN at t = "),
        ("infinite", "`fuel_flow` = inf at t = "),
        ("error", "step failed at t = "),
    ] {
        let plant = faulty(dir.path(), fault, 30.0);
        let out = in_dir(
            dir.path(),
            &[
                "simulate",
                "--plant",
                plant.to_str().unwrap(),
                "--cycle",
                "nedc",
                "--out",
                "run.csv",
            ],
        );
        let err = failed(&out);
        assert!(err.contains(says), "{fault}: {err}");
        assert!(
            err.contains(&format!("{fault}.toml")),
            "{fault} names the plant file: {err}"
        );
        // One error, no panic report from the plant's thread.
        assert!(
            !err.contains("panicked at") && out.status.code() == Some(1),
            "{fault}: {err}"
        );
        assert!(!dir.path().join("run.csv").exists(), "{fault}");
        assert!(temp_files(dir.path()).is_empty(), "{fault}");
    }
}

#[test]
fn maps_name_the_plant_map_point_time_and_signal_of_each_fault() {
    let dir = tempfile::tempdir().unwrap();
    for (fault, after_s, says) in [
        ("panic", 5.0, "panicked in `advance` at t = "),
        ("nan", 5.0, "`fuel_flow` = NaN at t = "),
        ("error", 5.0, "step failed at t = "),
        ("never-settles", 0.0, "did not settle within 20 s"),
    ] {
        let plant = faulty(dir.path(), fault, after_s);
        let input = maps_input(dir.path(), &plant);
        let out = in_dir(
            dir.path(),
            &["maps", input.to_str().unwrap(), "-o", "maps.h5", "--quiet"],
        );
        let err = failed(&out);
        assert!(err.contains(says), "{fault}: {err}");
        assert!(err.contains("plant \"compact-combined\""), "{fault}: {err}");
        // The map and the grid point (coordinates and load).
        assert!(
            err.contains("map ") && err.contains(" = "),
            "{fault}: {err}"
        );
        if fault == "never-settles" {
            assert!(err.contains("`dsoc_dt_natural` kept moving"), "{err}");
        }
        assert!(!dir.path().join("maps.h5").exists(), "{fault}");
        assert!(temp_files(dir.path()).is_empty(), "{fault}");
    }
}

#[test]
fn a_plant_failing_over_the_cycle_is_named_with_the_demand_stage_and_nothing_is_cached() {
    let dir = tempfile::tempdir().unwrap();
    for (fault, after_s, says) in [
        ("panic", 30.0, "panicked in `advance`"),
        ("nan", 90.0, "`fuel_flow` = NaN"),
    ] {
        let plant = faulty(dir.path(), fault, after_s);
        let study = study(dir.path(), &plant, "");
        let out = in_dir(
            dir.path(),
            &[
                "run",
                study.to_str().unwrap(),
                "-o",
                "results.h5",
                "--quiet",
                "--cache-dir",
                "cache",
            ],
        );
        let err = failed(&out);
        assert!(err.contains(says), "{fault}: {err}");
        assert!(
            err.contains("plant \"sick\" (demand over the cycle)"),
            "{fault} names the plant and the stage: {err}"
        );
        assert!(!dir.path().join("results.h5").exists());
        assert!(temp_files(dir.path()).is_empty(), "{fault}");
        // The demand run comes before the maps: no map was started.
        assert!(!dir.path().join("cache").exists(), "{fault}");
    }
}

#[test]
fn a_run_on_a_faulty_plant_is_an_error_and_the_cache_keeps_only_complete_entries() {
    // A healthy plant, then one that is healthy over the cycle (the demand
    // run passes) and reads NaN from its first map point on: its fault acts
    // only while a gear is held, as in every map point.
    let dir = tempfile::tempdir().unwrap();
    let healthy = root().join("plants/compact-combined-downsized.toml");
    let sick = faulty_when(dir.path(), "nan", 0.0, "gear-held");
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        format!(
            "name = \"faults\"\ncycle = \"nedc\"\n\n[[plant]]\nname = \"well\"\nfile = \"{}\"\n\n[[plant]]\nname = \"sick\"\nfile = \"{}\"\n\n[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n[dp]\nsoc_points = 21\ncoolant_points = 3\nice_torque_points = 5\n{}",
            healthy.display(),
            sick.display(),
            common::COARSE_MAPS
        ),
    )
    .unwrap();
    let out = in_dir(
        dir.path(),
        &[
            "run",
            study.to_str().unwrap(),
            "-o",
            "results.h5",
            "--quiet",
            "--cache-dir",
            "cache",
            // The whole run fails with the first error (without it the
            // healthy plant's results would be kept: tests/case_failures.rs).
            "--strict",
        ],
    );
    let err = failed(&out);
    // The map, the plant (as it names itself: the wrapped one) and the grid
    // point, then the plant's fault.
    let (map, rest) = err
        .strip_prefix("error: map ")
        .and_then(|e| e.split_once(": plant \"compact-combined\" failed at "))
        .unwrap_or_else(|| panic!("names the map and the plant: {err}"));
    assert!(!map.is_empty() && !map.contains(' '), "{err}");
    let (point, cause) = rest.split_once('\n').unwrap();
    assert!(
        point.contains(" = ") && point.contains("soc = "),
        "names the point: {err}"
    );
    assert!(
        cause.contains("`fuel_flow` = NaN at t = "),
        "the fault: {err}"
    );
    assert!(!err.contains("demand"), "the demand run passed: {err}");
    assert!(!dir.path().join("results.h5").exists());
    assert!(
        temp_files(dir.path()).is_empty(),
        "{:?}",
        temp_files(dir.path())
    );
    // The cache holds the healthy plant's complete, readable entry and none
    // of the sick plant.
    let entries: Vec<PathBuf> = std::fs::read_dir(dir.path().join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let name = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert!(
        name(&entries[0]).starts_with("compact-combined-downsized-"),
        "{entries:?}"
    );
    let maps = capsimo_qsmodel::MapSet::load(&entries[0]).unwrap();
    assert!(maps.em2.is_some(), "the combined plant's full set");
}

#[test]
fn a_sweep_records_the_faulty_variant_and_finishes_the_healthy_one() {
    let dir = tempfile::tempdir().unwrap();
    let plant = faulty(dir.path(), "panic", 1.0e9);
    let study = study(
        dir.path(),
        &plant,
        "\n[sweep]\n\"sick.fault.after_s\" = [1.0e9, 30.0]\n",
    );
    let out = in_dir(
        dir.path(),
        &[
            "sweep",
            study.to_str().unwrap(),
            "-o",
            "sw",
            "--quiet",
            "--cache-dir",
            "cache",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("sw/sweep.csv")).unwrap();
    assert!(csv.contains("panicked in `advance`"), "{csv}");
    assert_eq!(csv.lines().count(), 3, "{csv}");
}

/// Starts `capsimo args` in `dir`, waits `after`, sends `signal`; the exit
/// code and the time from the signal to the exit.
fn interrupted(
    dir: &Path,
    args: &[&str],
    after: Duration,
    signal: i32,
) -> (Option<i32>, Duration, String) {
    let mut child: Child = capsimo()
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    if child.try_wait().unwrap().is_some() {
        let out = child.wait_with_output().unwrap();
        panic!(
            "{args:?} finished before the signal: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // SAFETY: sending a signal to our own child process.
    unsafe {
        libc::kill(child.id() as i32, signal);
    }
    let sent = Instant::now();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        sent.elapsed(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn sigint_and_sigterm_stop_maps_run_and_sweep_cleanly_with_130_and_143() {
    let dir = tempfile::tempdir().unwrap();
    let plant = faulty(dir.path(), "slow", 0.0);
    let input = maps_input(dir.path(), &plant);
    let study = study(
        dir.path(),
        &plant,
        "\n[sweep]\n\"sick.fault.after_s\" = [0.0, 1.0]\n",
    );
    let cases: [(&[&str], i32, i32); 4] = [
        (
            &["maps", input.to_str().unwrap(), "-o", "maps.h5", "--quiet"],
            libc::SIGINT,
            130,
        ),
        (
            &["maps", input.to_str().unwrap(), "-o", "maps.h5", "--quiet"],
            libc::SIGTERM,
            143,
        ),
        (
            &[
                "run",
                study.to_str().unwrap(),
                "-o",
                "results.h5",
                "--quiet",
                "--cache-dir",
                "cache",
            ],
            libc::SIGINT,
            130,
        ),
        (
            &[
                "sweep",
                study.to_str().unwrap(),
                "-o",
                "sw",
                "--quiet",
                "--cache-dir",
                "cache",
            ],
            libc::SIGTERM,
            143,
        ),
    ];
    for (args, signal, code) in cases {
        let (got, took, err) = interrupted(dir.path(), args, Duration::from_millis(1500), signal);
        assert_eq!(got, Some(code), "{args:?}: {err}");
        assert!(
            took < Duration::from_secs(3),
            "{args:?} took {took:?} to stop"
        );
        assert!(err.contains("interrupted by SIG"), "{err}");
        for f in ["maps.h5", "results.h5", "sw/sweep.csv", "sw/sweep.h5"] {
            assert!(!dir.path().join(f).exists(), "{args:?} left {f}");
        }
        assert!(
            temp_files(dir.path()).is_empty(),
            "{args:?}: {:?}",
            temp_files(dir.path())
        );
        // No variant was recorded as finished or failed.
        if let Ok(variants) = std::fs::read_dir(dir.path().join("sw/variants")) {
            for v in variants.flatten() {
                assert!(!v.path().join("result.json").exists(), "{:?}", v.path());
            }
        }
    }
}
