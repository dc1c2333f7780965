//! `capsimo run` and `capsimo check`: bad input gets a clear error and leaves
//! no results file. (The full study is exercised by the Python suite, which
//! compares `capsimo run --json` with `capsimo.run`.)

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::COARSE_MAPS;

fn capsimo(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_capsimo"))
        .args(args)
        .output()
        .expect("run capsimo")
}

/// `capsimo run` with the map cache shared by the test suite (keyed like the
/// real cache, so the reference plants' maps are generated once per machine).
fn run_args<'a>(study: &'a Path, extra: &[&'a str]) -> Vec<String> {
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("map-cache");
    let mut args = vec![
        "run".to_string(),
        study.display().to_string(),
        "--cache-dir".to_string(),
        cache.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn fails_to_run(study: &Path, extra: &[&str], expected: &[&str]) {
    let args = run_args(study, extra);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    fails_with(&args, expected);
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A copy of the Table 1 study in a temp folder with `edit` applied.
fn study(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(root().join("studies/table1.toml")).unwrap();
    let plants = root().join("plants");
    let text = text.replace("../plants/", &format!("{}/", plants.display()));
    let path = dir.join("study.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// `text` with the value of every `key = …` line set to `value` (the
/// comment after it dropped); panics if no line has the key.
fn set_key(text: &str, key: &str, value: &str) -> String {
    let mut found = false;
    let lines: Vec<String> = text
        .lines()
        .map(|line| match line.split_once('=') {
            Some((k, _)) if k.trim() == key => {
                found = true;
                format!("{key} = {value}")
            }
            _ => line.to_string(),
        })
        .collect();
    assert!(found, "no `{key} = …` line");
    lines.join("\n") + "\n"
}

fn fails_with(args: &[&str], expected: &[&str]) {
    let out = capsimo(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    for e in expected {
        assert!(
            err.contains(e),
            "expected `{e}` in stderr of {args:?}:\n{err}"
        );
    }
}

#[test]
fn check_validates_and_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), |t| t);
    let out = capsimo(&["check", s.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["cases"], 3);
    assert_eq!(v["dp_stages"], 2 * 1180);
    assert_eq!(v["dp_states"], 9 * 121 * 7 * 2);
    assert!(v["dp_memory_bytes"].as_f64().unwrap() > 1e8);
}

#[test]
fn unknown_keys_are_named_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), |t| {
        t.replace("step_s = 1.0", "step_s = 1.0\nstepsize = 2")
    });
    fails_with(
        &["check", s.to_str().unwrap()],
        &["study.toml", "unknown field `stepsize`", "line 15"],
    );
    fails_to_run(&s, &[], &["unknown field `stepsize`"]);
}

#[test]
fn a_grid_too_large_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.h5");
    let s = study(dir.path(), |t| {
        set_key(&t, "soc_points", "2001")
            .replace("memory_limit_gib = 8.0", "memory_limit_gib = 1.0")
    });
    fails_with(
        &["check", s.to_str().unwrap()],
        &["DP grid too large", "soc[2001]", "dp.memory_limit_gib = 1"],
    );
    let t0 = std::time::Instant::now();
    fails_to_run(&s, &["-o", out.to_str().unwrap()], &["DP grid too large"]);
    assert!(t0.elapsed().as_secs() < 20, "refused only after simulating");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the study file is left"
    );
}

#[test]
fn a_cycle_the_plant_cannot_follow_names_the_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.h5");
    let s = study(dir.path(), |t| {
        t.replace("step_s = 1.0", "step_s = 1.0\nmax_speed_error_kmh = 0.01")
    });
    fails_to_run(
        &s,
        &["-o", out.to_str().unwrap(), "-q"],
        &["cannot follow cycle nedc", "at t = ", "km/h"],
    );
    assert!(!out.exists());
}

#[test]
fn map_cache_is_reused_and_a_damaged_entry_is_regenerated() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let s = study(dir.path(), |t| {
        let t = t
            .replace("cycle = \"nedc\"", "cycle = \"jp_10_15\"")
            .replace("[[case]]\nname = \"hot\"\nt0_c = 100.0\n", "");
        // A coarse DP on coarse maps (their own cache entries): this test is
        // about the cache, not the optimum.
        let t = set_key(&set_key(&t, "soc_points", "21"), "coolant_points", "5");
        let t = set_key(
            &set_key(&t, "ice_torque_points", "7"),
            "em2_force_points",
            "7",
        );
        t + COARSE_MAPS
    });
    let run = || {
        let out = capsimo(&[
            "run",
            s.to_str().unwrap(),
            "--json",
            "-q",
            "--cache-dir",
            cache.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}: {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let first = run();
    assert_eq!(first["cases"].as_array().unwrap().len(), 4);
    assert_eq!(first["plants"][0]["maps_cached"], false);
    let second = run();
    assert_eq!(second["plants"][0]["maps_cached"], true);
    assert_eq!(
        optima(&first),
        optima(&second),
        "cached maps give the same optima"
    );
    let entries: Vec<PathBuf> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(entries.len(), 2, "{entries:?}");
    let intact: Vec<Vec<u8>> = entries.iter().map(|e| std::fs::read(e).unwrap()).collect();
    // Each way a cache file gets damaged: 4 KiB of random bytes in its middle
    // (a bad sector; unchecked, this once made the combined car's CO 1.6e230
    // g), cut short (a killed copy), replaced by another file, or replaced by
    // the inputs that crash libhdf5 itself (fuzz/known-crashes/). Each is
    // regenerated without being opened, and gives the same optima.
    let crashes = root().join("fuzz/known-crashes/libhdf5/map_file");
    let mut damages: Vec<(String, Damage)> = vec![
        (
            "4 KiB of random bytes in the middle".into(),
            Box::new(|b: &[u8]| {
                let mut b = b.to_vec();
                let mid = b.len() / 2;
                let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
                for byte in &mut b[mid..mid + 4096] {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    *byte = x as u8;
                }
                b
            }),
        ),
        (
            "cut to half".into(),
            Box::new(|b: &[u8]| b[..b.len() / 2].to_vec()),
        ),
        (
            "not HDF5".into(),
            Box::new(|_: &[u8]| b"not an HDF5 file".to_vec()),
        ),
    ];
    for crash in std::fs::read_dir(&crashes).unwrap() {
        let crash = crash.unwrap().path();
        let bytes = std::fs::read(&crash).unwrap();
        damages.push((
            crash.display().to_string(),
            Box::new(move |_: &[u8]| bytes.clone()),
        ));
    }
    assert!(damages.len() >= 6, "the known crash inputs are replayed");
    // Two damages a run, one in each plant's entry.
    for pair in damages.chunks(2) {
        let mut names = Vec::new();
        for ((entry, bytes), (damage, make)) in entries.iter().zip(&intact).zip(pair) {
            std::fs::write(entry, make(bytes)).unwrap();
            names.push(damage.as_str());
        }
        let again = run();
        for p in 0..names.len() {
            assert_eq!(again["plants"][p]["maps_cached"], false, "{names:?}");
        }
        assert_eq!(optima(&first), optima(&again), "{names:?}");
        for entry in &entries {
            capsimo_files::checksum::verify(entry)
                .unwrap_or_else(|e| panic!("{names:?}: the entry was not regenerated: {e}"));
        }
    }
    // Combined less fuel than mild in both cases; the paper's qualitative findings.
    let fuel = |i: usize| first["cases"][i]["fuel_g"].as_f64().unwrap();
    assert!(fuel(2) < fuel(0) && fuel(3) < fuel(1), "{first}");
}

/// Makes a damaged copy of a file's bytes.
type Damage = Box<dyn Fn(&[u8]) -> Vec<u8>>;

/// The cases of a `--json` report without their wall times: the optima and
/// every metric (fuel, emissions, soc, shifts), to compare runs exactly.
fn optima(report: &serde_json::Value) -> Vec<serde_json::Value> {
    let mut cases = report["cases"].as_array().unwrap().clone();
    for c in &mut cases {
        let c = c.as_object_mut().unwrap();
        c.retain(|k, _| !k.contains("wall_s") && !k.ends_with("_per_s"));
    }
    cases
}

#[test]
fn an_unwritable_output_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), |t| t);
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let out = blocker.join("results.h5"); // a folder that cannot exist
    let t0 = std::time::Instant::now();
    fails_to_run(
        &s,
        &["-o", out.to_str().unwrap(), "-q"],
        &["results.h5", "does not exist"],
    );
    assert!(t0.elapsed().as_secs() < 10, "refused only after the run");
    let missing = dir.path().join("new/sub/results.h5");
    fails_to_run(
        &s,
        &["-o", missing.to_str().unwrap(), "-q"],
        &["new/sub", "does not exist"],
    );
    assert!(!dir.path().join("new").exists());
}

#[test]
fn an_infeasible_dp_names_the_constraint_the_sample_and_the_keys() {
    // A charge-sustaining window far narrower than the soc grid: no grid
    // state reaches it, and the error says which study keys set it.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.h5");
    let s = study(dir.path(), |t| {
        let t = t.replace(
            "final_soc_tolerance = 0.005",
            "final_soc_tolerance = 0.00001",
        );
        set_key(&t, "soc_points", "5")
    });
    fails_to_run(
        &s,
        &["-o", out.to_str().unwrap(), "-q"],
        &[
            "case \"cold\"",
            "problem infeasible",
            "final-state window",
            "sample 1179 (t = 1179.0 s)",
            "criterion.final_soc_tolerance = 0.00001",
            "dp.soc_points = 5",
        ],
    );
    assert!(!out.exists(), "no partial results file");
}

#[test]
fn a_target_soc_outside_the_dp_grid_is_named_with_its_case() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), |t| {
        t.replacen("soc0 = 0.5", "soc0 = 0.5\nsoc_final = 0.95", 1)
    });
    fails_with(
        &["check", s.to_str().unwrap()],
        &[
            "criterion.soc_final = 0.95",
            "expected inside the DP grid 0.3..0.7",
        ],
    );
    let s = study(dir.path(), |t| {
        t.replace("t0_c = 100.0", "t0_c = 100.0\nsoc_final = 0.1")
    });
    fails_with(
        &["check", s.to_str().unwrap()],
        &[
            "case \"hot\".soc_final = 0.1",
            "expected inside the DP grid",
        ],
    );
    let s = study(dir.path(), |t| {
        t.replace("t0_c = 100.0", "t0_c = 100.0\nsoc0 = 0.8")
    });
    fails_with(
        &["check", s.to_str().unwrap()],
        &["case \"hot\".soc0 = 0.8", "expected inside the DP grid"],
    );
}
