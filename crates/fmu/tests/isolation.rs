//! Crash-isolated FMUs: a deliberately faulty FMU written in C
//! (`tests/faulty/faulty_fmu.c`, compiled here with `cc`) segfaults, aborts,
//! hangs, exits or returns NaN in `fmi2DoStep`; in a host process each fault
//! is a named error while this test process lives on.
#![cfg(unix)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use capsimo_fmu::error::HostExit;
use capsimo_fmu::host::{self, Client, protocol::Op};
use capsimo_fmu::loader::Unpacked;
use capsimo_fmu::schema::{FmuPlantFile, Isolation};
use capsimo_fmu::{FmuError, FmuPlant, FmuPlantFactory, export};
use capsimo_plant::{InitialState, Plant, PlantError, PlantFactory, PlantInputs};

const FAULTY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/faulty");
const NONE: i32 = 0;
const SEGFAULT: i32 = 1;
const ABORT: i32 = 2;
const HANG: i32 = 3;
const NAN: i32 = 4;
const EXIT: i32 = 5;

/// The hosts of this test binary are `capsimo-fmu-host` (no capsimo CLI here).
fn use_test_host() {
    host::set_host_command(env!("CARGO_BIN_EXE_capsimo-fmu-host"), ["fmu-host"]);
}

/// `faulty.fmu`, compiled and zipped once per test run.
fn faulty_fmu() -> &'static Path {
    static FMU: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, fmu) = FMU.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let so = dir.path().join("faulty.so");
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
        let out = std::process::Command::new(&cc)
            .args(["-shared", "-fPIC", "-O1", "-o"])
            .arg(&so)
            .arg(Path::new(FAULTY).join("faulty_fmu.c"))
            .output()
            .unwrap_or_else(|e| panic!("cannot run {cc}: {e}"));
        assert!(
            out.status.success(),
            "{cc} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let fmu = dir.path().join("faulty.fmu");
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
        let (platform, suffix) = capsimo_fmu::unzip::PLATFORM;
        let entries = [
            (
                "modelDescription.xml".to_string(),
                Path::new(FAULTY).join("modelDescription.xml"),
            ),
            (format!("binaries/{platform}/faulty{suffix}"), so),
        ];
        for (name, file) in entries {
            zip.start_file(name, zip::write::SimpleFileOptions::default())
                .unwrap();
            zip.write_all(&std::fs::read(file).unwrap()).unwrap();
        }
        zip.finish().unwrap();
        (dir, fmu)
    });
    fmu
}

/// A plant file for the faulty FMU in `dir` with `top` keys and a fault.
fn plant_file(dir: &Path, top: &str, fault: i32, fault_time_s: f64) -> PathBuf {
    std::fs::copy(faulty_fmu(), dir.join("faulty.fmu")).unwrap();
    let text = std::fs::read_to_string(Path::new(FAULTY).join("faulty.toml")).unwrap();
    let text = text.replacen("[info]", &format!("{top}\n[info]"), 1)
        + &format!("\n[parameters]\nfault = {fault}\nfault_time = {fault_time_s:?}\n");
    let file = dir.join("faulty.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn factory(dir: &Path, top: &str, fault: i32, fault_time_s: f64) -> FmuPlantFactory {
    use_test_host();
    FmuPlantFactory::from_file(&plant_file(dir, top, fault, fault_time_s)).unwrap()
}

const INIT: InitialState = InitialState {
    soc: 0.5,
    coolant_temp_c: 90.0,
    v_veh_mps: 0.0,
};

/// Resets and drives `plant` toward 10 m/s in steps of `dt` s until `t_end`
/// s or the first error; the observations, then the error.
fn drive(plant: &mut dyn Plant, dt: f64, t_end: f64) -> (Vec<[f64; 4]>, Option<PlantError>) {
    plant.reset(&INIT).unwrap();
    let mut seen = Vec::new();
    let inputs = PlantInputs {
        v_dem_mps: 10.0,
        ..Default::default()
    };
    let mut t = 0.0;
    while t < t_end - 1e-9 {
        if let Err(e) = plant.set_inputs(&inputs).and_then(|()| plant.advance(dt)) {
            return (seen, Some(e));
        }
        t += dt;
        let o = plant.observe();
        seen.push([o.t_s, o.v_veh_mps, o.f_veh_n, o.fuel_flow_kg_s]);
    }
    (seen, None)
}

/// Whether process `pid` is gone (not even a zombie: it was reaped).
fn gone(pid: u32) -> bool {
    !Path::new(&format!("/proc/{pid}")).exists()
}

/// The typed error of running `fault` at t = 1 s straight through a
/// [`Client`]: setup, the fault parameters, steps of 0.5 s from 0.
fn client_fault(fault: i32, timeout_s: f64) -> FmuError {
    use_test_host();
    let unpacked = Unpacked::open(faulty_fmu()).unwrap();
    let mut client = Client::spawn(&unpacked, &[], "direct", timeout_s).unwrap();
    let (mut r, mut i) = (Vec::new(), Vec::new());
    let setup = [
        Op::SetInteger(&[0], &[fault]),
        Op::SetReal(&[22, 8], &[1.0, 10.0]),
        Op::SetupExperiment(0.0),
        Op::EnterInit,
        Op::ExitInit,
    ];
    client.call(&setup, &mut r, &mut i).unwrap();
    let step = [
        Op::DoSteps {
            t: 0.0,
            h: 0.5,
            n: 4,
        },
        Op::GetReal(&[18]),
    ];
    let err = client.call(&step, &mut r, &mut i).unwrap_err();
    let pid = client.pid();
    assert!(gone(pid), "host {pid} not reaped after {err}");
    // A dead client refuses further calls instead of hanging.
    let again = client.call(&step, &mut r, &mut i).unwrap_err();
    assert!(matches!(again, FmuError::Host { .. }), "{again}");
    err
}

#[test]
fn a_healthy_foreign_fmu_runs_in_a_host_by_default_and_exactly_as_in_process() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let isolated = factory(a.path(), "", NONE, 1e300);
    assert_eq!(
        isolated.isolation(),
        Isolation::Process,
        "foreign FMU default"
    );
    let in_process = factory(b.path(), "isolation = \"none\"", NONE, 1e300);
    assert_eq!(in_process.isolation(), Isolation::None);
    let mut p = isolated.create_fmu().unwrap();
    let mut q = in_process.create_fmu().unwrap();
    assert!(p.host_pid().is_some() && q.host_pid().is_none());
    let (seen_p, err_p) = drive(&mut p, 0.5, 10.0);
    let (seen_q, err_q) = drive(&mut q, 0.5, 10.0);
    assert!(err_p.is_none() && err_q.is_none(), "{err_p:?} {err_q:?}");
    assert_eq!(seen_p.len(), 20);
    assert!((seen_p[19][1] - 10.0).abs() < 0.01, "{:?}", seen_p[19]);
    assert!(seen_p[0][3] > 0.0, "fuel flow while accelerating");
    assert_eq!(seen_p, seen_q, "host and in-process differ");
}

#[test]
fn capsimo_exported_fmus_run_in_process_by_default_and_also_in_a_host() {
    use_test_host();
    let dir = tempfile::tempdir().unwrap();
    let slave = export::find_slave_library(None).expect("slave library");
    let fmu = dir.path().join("cc.fmu");
    let params = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/compact-combined.toml");
    let done = export::export_fmu(&params, &fmu, &slave).unwrap();
    let text = export::plant_file_toml(
        &capsimo_plant::PlantParams::load(&params).unwrap(),
        "cc.fmu",
        &done.guid,
    );
    let own = dir.path().join("own.toml");
    std::fs::write(&own, &text).unwrap();
    let hosted = dir.path().join("hosted.toml");
    std::fs::write(
        &hosted,
        text.replacen("[info]", "isolation = \"process\"\n[info]", 1),
    )
    .unwrap();
    let own = FmuPlantFactory::from_file(&own).unwrap();
    let hosted = FmuPlantFactory::from_file(&hosted).unwrap();
    assert_eq!(
        own.isolation(),
        Isolation::None,
        "capsimo's own FMU default"
    );
    assert_eq!(hosted.isolation(), Isolation::Process);
    let (seen_own, e1) = drive(&mut *own.create().unwrap(), 0.5, 8.0);
    let (seen_hosted, e2) = drive(&mut *hosted.create().unwrap(), 0.5, 8.0);
    assert!(e1.is_none() && e2.is_none(), "{e1:?} {e2:?}");
    assert_eq!(seen_own, seen_hosted);
}

#[test]
fn a_segfault_in_do_step_is_a_named_error_and_a_new_host_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let f = factory(dir.path(), "", SEGFAULT, 2.0);
    let mut plant = f.create_fmu().unwrap();
    let (seen, err) = drive(&mut plant, 0.5, 10.0);
    assert_eq!(seen.len(), 4, "steps before t = 2 s run");
    let pid = plant.host_pid();
    assert!(pid.is_none(), "the dead host is dropped");
    match err {
        Some(PlantError::StepFailed { t_s, reason }) => {
            assert_eq!(t_s, 2.0);
            for part in ["faulty.fmu", "SIGSEGV", "fmi2DoStep", "t = 2.000 s"] {
                assert!(reason.contains(part), "{part} missing in: {reason}");
            }
        }
        other => panic!("expected StepFailed, got {other:?}"),
    }
    // Failed: no more steps until a reset, which starts a new host.
    assert!(matches!(plant.advance(0.5), Err(PlantError::NotReset)));
    let (seen, err) = drive(&mut plant, 0.5, 1.5);
    assert!(err.is_none() && seen.len() == 3, "{err:?}");
    assert!(plant.host_pid().is_some());
    // And the factory still creates plants.
    let (_, err) = drive(&mut *f.create().unwrap(), 0.5, 1.0);
    assert!(err.is_none(), "{err:?}");

    let typed = client_fault(SEGFAULT, 10.0);
    assert!(
        matches!(
            typed,
            FmuError::HostDied {
                function: "fmi2DoStep",
                t_s: Some(1.0),
                how: HostExit::Signal {
                    name: "SIGSEGV",
                    ..
                },
                ..
            }
        ),
        "{typed:?}"
    );
}

#[test]
fn an_abort_is_a_named_error() {
    let typed = client_fault(ABORT, 10.0);
    assert!(
        matches!(
            typed,
            FmuError::HostDied {
                function: "fmi2DoStep",
                t_s: Some(1.0),
                how: HostExit::Signal {
                    name: "SIGABRT",
                    ..
                },
                ..
            }
        ),
        "{typed:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    let mut plant = factory(dir.path(), "", ABORT, 1.0).create_fmu().unwrap();
    let (_, err) = drive(&mut plant, 0.5, 10.0);
    let reason = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        reason.contains("SIGABRT") && reason.contains("t = 1.000 s"),
        "{reason}"
    );
}

#[test]
fn an_unexpected_exit_is_a_named_error() {
    let typed = client_fault(EXIT, 10.0);
    assert!(
        matches!(
            typed,
            FmuError::HostDied {
                function: "fmi2DoStep",
                how: HostExit::Exited { code: 3 },
                ..
            }
        ),
        "{typed:?}"
    );
    assert!(
        typed.to_string().contains("exited with status 3"),
        "{typed}"
    );
}

#[test]
fn an_endless_do_step_times_out_and_the_host_is_killed_and_reaped() {
    let start = Instant::now();
    let typed = client_fault(HANG, 1.0);
    assert!(
        matches!(
            typed,
            FmuError::HostTimeout {
                function: "fmi2DoStep",
                t_s: Some(1.0),
                timeout_s: 1.0,
                ..
            }
        ),
        "{typed:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    let mut plant = factory(dir.path(), "call_timeout_s = 1.0", HANG, 1.0)
        .create_fmu()
        .unwrap();
    let (seen, err) = drive(&mut plant, 0.5, 10.0);
    assert_eq!(seen.len(), 2);
    let reason = err.map(|e| e.to_string()).unwrap_or_default();
    for part in [
        "call_timeout_s = 1 s",
        "fmi2DoStep",
        "killed",
        "t = 1.000 s",
    ] {
        assert!(reason.contains(part), "{part} missing in: {reason}");
    }
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn nan_outputs_through_a_host_are_bad_observations() {
    let dir = tempfile::tempdir().unwrap();
    let mut plant = factory(dir.path(), "", NAN, 1.0).create_fmu().unwrap();
    let (seen, err) = drive(&mut plant, 0.5, 10.0);
    // The NaN read after the step at t = 1 s keeps the last good observation
    // and fails the next call.
    assert_eq!(seen.len(), 3);
    assert_eq!(seen[2], seen[1], "last good observation stands");
    assert!(
        matches!(
            err,
            Some(PlantError::BadObservation {
                field: "fuel_flow",
                ..
            })
        ),
        "{err:?}"
    );
}

#[test]
fn dropping_plants_and_factory_shuts_hosts_down_and_removes_the_unpacked_folder() {
    let dir = tempfile::tempdir().unwrap();
    let f = factory(dir.path(), "", NONE, 1e300);
    let unpacked = f.unpacked_dir().unwrap().to_path_buf();
    let mut plants = vec![f.create_fmu().unwrap(), f.create_fmu().unwrap()];
    let pids: Vec<u32> = plants.iter().filter_map(FmuPlant::host_pid).collect();
    assert_eq!(pids.len(), 2);
    for p in &mut plants {
        assert!(drive(p, 0.5, 1.0).1.is_none());
    }
    assert!(pids.iter().all(|&p| !gone(p)) && unpacked.is_dir());
    drop(plants);
    drop(f);
    assert!(pids.iter().all(|&p| gone(p)), "hosts {pids:?} left behind");
    assert!(!unpacked.exists(), "{} left behind", unpacked.display());
}

#[test]
fn isolation_and_call_timeout_s_are_checked_with_the_key_named() {
    let text = std::fs::read_to_string(Path::new(FAULTY).join("faulty.toml")).unwrap();
    let with = |top: &str| {
        FmuPlantFile::from_toml_str(
            &text.replacen("[info]", &format!("{top}\n[info]"), 1),
            Path::new("p.toml"),
        )
    };
    // The key's line: where `[info]` was (the setting goes just above it).
    let line = 1 + text.lines().position(|l| l.trim() == "[info]").unwrap();
    let unknown = format!(
        "p.toml: line {line}, column 13: isolation: unknown variant `thread`, expected `process` or `none`"
    );
    for (top, expected) in [
        (
            "call_timeout_s = 0.0",
            "p.toml: call_timeout_s = 0: expected a finite timeout > 0 s",
        ),
        (
            "call_timeout_s = -2.0",
            "p.toml: call_timeout_s = -2: expected a finite timeout > 0 s",
        ),
        (
            "call_timeout_s = inf",
            "p.toml: call_timeout_s = inf: expected a finite timeout > 0 s",
        ),
        ("isolation = \"thread\"", unknown.as_str()),
    ] {
        // The file, the key, the value given and what is expected.
        assert_eq!(with(top).unwrap_err().to_string(), expected, "{top}");
    }
    let ok = with("isolation = \"none\"\ncall_timeout_s = 2.5").unwrap();
    assert_eq!(
        (ok.isolation, ok.call_timeout_s),
        (Some(Isolation::None), Some(2.5))
    );
    assert_eq!(with("").unwrap().isolation, None);
}
