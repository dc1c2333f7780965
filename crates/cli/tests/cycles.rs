//! `capsimo cycles` and the CLI's general behaviour.

mod common;

use common::{capsimo, ok, run};

#[test]
fn cycles_json_lists_every_shipped_cycle_with_statistics() {
    let rows: serde_json::Value = serde_json::from_str(&ok(&run(&["cycles", "--json"]))).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 7);
    let nedc = rows.iter().find(|r| r["name"] == "nedc").unwrap();
    assert_eq!(nedc["samples"], 1181);
    assert_eq!(nedc["duration_s"], 1180.0);
    assert!((nedc["distance_km"].as_f64().unwrap() - 11.0).abs() <= 0.05);
    assert!((nedc["max_speed_kmh"].as_f64().unwrap() - 120.0).abs() < 1e-9);
    let wltc = rows.iter().find(|r| r["name"] == "wltc_3b").unwrap();
    assert_eq!(wltc["duration_s"], 1800.0);
    assert!((wltc["distance_km"].as_f64().unwrap() - 23.27).abs() < 0.005);
    for r in rows {
        for key in [
            "name",
            "samples",
            "duration_s",
            "distance_km",
            "max_speed_kmh",
        ] {
            assert!(!r[key].is_null(), "{key} missing in {r}");
        }
    }
}

#[test]
fn cycles_table_is_readable() {
    let text = ok(&run(&["cycles"]));
    assert!(
        text.contains("nedc") && text.contains("distance km"),
        "{text}"
    );
}

#[test]
fn help_is_available_for_every_subcommand() {
    for sub in [
        vec!["--help"],
        vec!["cycles", "--help"],
        vec!["simulate", "--help"],
        vec!["maps", "--help"],
    ] {
        let out = ok(&run(&sub));
        assert!(out.contains("Usage"), "{sub:?}");
    }
}

#[test]
fn errors_go_to_stderr_with_a_non_zero_exit() {
    let out = run(&["no-such-command"]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    assert!(!out.stderr.is_empty());
}

#[test]
fn a_closed_stdout_pipe_ends_quietly() {
    // The reader goes away before capsimo writes: no panic message, and no
    // "failed printing to stdout" error exit.
    let mut child = capsimo()
        .args(["cycles", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run capsimo");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "stderr: {err}"
    );
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        const SIGPIPE: i32 = 13; // Linux and the BSDs
        assert!(
            out.status.success() || out.status.signal() == Some(SIGPIPE),
            "{:?}",
            out.status
        );
    }
}
