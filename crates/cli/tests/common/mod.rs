//! Helpers shared by the CLI's integration tests (each test file uses some).
// Each test file uses only some of these helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The workspace root (where `plants/` is).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `plants/<name>.toml` of the workspace, as a string for an argument list.
pub fn plant(name: &str) -> String {
    root()
        .join(format!("plants/{name}.toml"))
        .display()
        .to_string()
}

/// The `capsimo` binary under test, not yet run.
pub fn capsimo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_capsimo"))
}

/// Runs `capsimo args` to the end.
pub fn run(args: &[&str]) -> Output {
    capsimo().args(args).output().expect("run capsimo")
}

/// Asserts that the run succeeded (showing its output if not); its stdout.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts that the run failed; its stderr.
pub fn failed(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "expected a failure; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// How many entries the folder `dir` holds.
pub fn entries(dir: &Path) -> usize {
    std::fs::read_dir(dir).unwrap().count()
}

/// Map grids of 3 x 2 x 6 points and so on: the plant's behaviour is
/// barely resolved, but a study on them runs in seconds (for tests about
/// what happens around the maps, not what they hold).
#[macro_export]
macro_rules! tiny_maps {
    () => {
        r#"
[maps.ice]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 3 }
temp_c = { start = 40.0, stop = 90.0, n = 2 }
tau_s_nm = { start = -40.0, stop = 160.0, n = 6 }
[maps.em1]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 3 }
soc = { start = 0.4, stop = 0.6, n = 2 }
tau_em1_nm = { start = -80.0, stop = 80.0, n = 5 }
[maps.trn]
v_veh_mps = { start = 2.0, stop = 34.0, n = 3 }
f_trn_n = { start = -3000.0, stop = 4000.0, n = 6 }
[maps.em2]
v_veh_mps = { start = 2.0, stop = 34.0, n = 3 }
soc = { start = 0.4, stop = 0.6, n = 2 }
f_em2_n = { start = -2000.0, stop = 2000.0, n = 5 }
"#
    };
}

/// Map grids with about a quarter of the default points (same ranges).
pub const COARSE_MAPS: &str = r#"
[maps.ice]
omega_s_rad_s = { start = 80.0, stop = 600.0, n = 7 }
temp_c = { start = 20.0, stop = 100.0, n = 3 }
tau_s_nm = { start = -80.0, stop = 180.0, n = 14 }

[maps.em1]
omega_s_rad_s = { start = 80.0, stop = 600.0, n = 7 }
soc = { start = 0.3, stop = 0.7, n = 2 }
tau_em1_nm = { start = -100.0, stop = 100.0, n = 11 }

[maps.trn]
v_veh_mps = { start = 1.0, stop = 45.0, n = 6 }
f_trn_n = { start = -4000.0, stop = 6000.0, n = 13 }

[maps.em2]
v_veh_mps = { start = 1.0, stop = 45.0, n = 6 }
soc = { start = 0.3, stop = 0.7, n = 2 }
f_em2_n = { start = -3000.0, stop = 3000.0, n = 13 }
"#;
