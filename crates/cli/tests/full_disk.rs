//! A disk that fills while capsimo writes, through the real `capsimo` binary:
//! results (`run -o`), maps (`maps -o`), the map cache, sweep variants and
//! tables, FMUs (`export-fmu`) and trajectories (`simulate --out`). Each ends in a named error that names
//! the file and says the disk is full (or the file too large), with the
//! previous file's bytes unchanged, no temporary file left, and no signal.
//!
//! Most tests set a file-size limit in the child (RLIMIT_FSIZE, as
//! `ulimit -f` does): deterministic and unprivileged. SIGXFSZ is *not*
//! ignored by the test: capsimo must ignore it itself, or the first write
//! past the limit kills it. One test fills a real tmpfs (ENOSPC); it needs
//! root (mount), and says so on stderr when it is skipped.
#![cfg(target_os = "linux")]

#[macro_use]
mod common;

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use common::{capsimo, plant};

/// Coarse map grids and DP so that a study runs in seconds.
const COARSE: &str = concat!(
    r#"
[criterion]
final_soc_tolerance = 0.02

[dp]
soc_points = 41
coolant_points = 3
ice_torque_points = 5

"#,
    tiny_maps!(),
    r#"[maps.detector]
max_time_s = 60.0
"#
);

/// The one-plant, one-case study in `dir` (with a two-variant `[sweep]`).
fn study(dir: &Path) -> PathBuf {
    let path = dir.join("study.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"full-disk\"\ncycle = \"nedc\"\n\n[[plant]]\nname = \"combined\"\nfile = \"{}\"\n\n[[case]]\nname = \"hot\"\nt0_c = 90.0\n\n[sweep]\n\"combined.battery.capacity_ah\" = [7.0, 7.5]\n{COARSE}",
            plant("compact-combined")
        ),
    )
    .unwrap();
    path
}

/// A study run once without limits: its folder (study.toml, the warm map
/// cache `cache/`, the results `results.h5`), shared by the tests.
fn fixture() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("full-disk-fixture");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = capsimo()
            .arg("run")
            .arg(study(&dir))
            .arg("--cache-dir")
            .arg(dir.join("cache"))
            .arg("-o")
            .arg(dir.join("results.h5"))
            .arg("-q")
            .output()
            .unwrap();
        common::ok(&out);
        dir
    })
}

/// Runs `cmd` with a file-size limit of `bytes` (RLIMIT_FSIZE) in the child.
fn limited(mut cmd: Command, bytes: u64) -> Output {
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between
    // fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            let limit = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    cmd.output().unwrap()
}

/// The words of a full disk (`NoSpace`) or a file-size limit (`TooLarge`).
const NO_SPACE: &str = "no space left on the device";
const TOO_LARGE: &str = "file too large";

/// Asserts that `out` failed by itself (no signal, exit code not 0) with a
/// message naming `target` and saying `words`; its stderr.
fn assert_full(out: &Output, target: &Path, words: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.signal(),
        None,
        "capsimo was killed by a signal; stderr: {stderr}"
    );
    assert!(
        !out.status.success(),
        "expected a failure; stderr: {stderr}"
    );
    let target = target.display().to_string();
    assert!(
        stderr.contains(words) && stderr.contains(&format!("writing {target}")),
        "expected `{words}` and `writing {target}` in stderr:\n{stderr}"
    );
    stderr
}

/// Files under `dir` (recursively) whose name marks an unfinished write.
fn temp_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            found.extend(temp_files(&path));
        } else if path.to_string_lossy().contains(".tmp-") {
            found.push(path);
        }
    }
    found
}

/// Asserts that `path` holds `bytes` and that `dir` holds no temporary file.
fn assert_kept(path: &Path, bytes: &[u8], dir: &Path) {
    let now = std::fs::read(path).unwrap();
    assert!(
        now == bytes,
        "{} was changed: {} bytes, previously {}",
        path.display(),
        now.len(),
        bytes.len()
    );
    assert_eq!(
        temp_files(dir),
        Vec::<PathBuf>::new(),
        "temporary files left"
    );
}

#[test]
fn run_output_past_the_file_size_limit_keeps_the_previous_results_file() {
    let fix = fixture();
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("results.h5");
    let previous = std::fs::read(fix.join("results.h5")).unwrap();
    assert!(previous.len() > 128 << 10, "{} bytes", previous.len());
    std::fs::write(&target, &previous).unwrap();
    let mut cmd = capsimo();
    cmd.arg("run")
        .arg(fix.join("study.toml"))
        .arg("--cache-dir")
        .arg(fix.join("cache"))
        .arg("-o")
        .arg(&target)
        .arg("-q");
    let out = limited(cmd, 64 << 10);
    assert_full(&out, &target, TOO_LARGE);
    assert_kept(&target, &previous, dir.path());
    assert_eq!(common::entries(dir.path()), 1);
}

#[test]
fn maps_output_past_the_file_size_limit_keeps_the_previous_maps_file() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("input.toml");
    let maps = COARSE[COARSE.find("[maps.ice]").unwrap()..].to_string();
    std::fs::write(
        &input,
        format!("plant = \"{}\"\n{maps}", plant("compact-combined")),
    )
    .unwrap();
    let target = dir.path().join("maps.h5");
    let previous = b"the previous maps file".repeat(100);
    std::fs::write(&target, &previous).unwrap();
    let mut cmd = capsimo();
    cmd.arg("maps")
        .arg(&input)
        .arg("-o")
        .arg(&target)
        .arg("--quiet");
    let out = limited(cmd, 16 << 10);
    let err = assert_full(&out, &target, TOO_LARGE);
    // libhdf5's own text (errno, temporary file name, timestamp) is not shown.
    assert!(!err.contains("H5F") && !err.contains(".tmp-"), "{err}");
    assert_kept(&target, &previous, dir.path());
}

#[test]
fn a_map_cache_entry_past_the_limit_is_an_error_and_the_old_entry_is_kept() {
    let fix = fixture();
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    std::fs::create_dir(&cache).unwrap();
    let mut entries = std::fs::read_dir(fix.join("cache")).unwrap();
    let original = entries.next().unwrap().unwrap().path();
    assert!(entries.next().is_none(), "one entry in the fixture's cache");
    // A damaged entry: the run regenerates the maps and saves them over it.
    let entry = cache.join(original.file_name().unwrap());
    let mut damaged = std::fs::read(&original).unwrap();
    let middle = damaged.len() / 2;
    damaged[middle..middle + 64].fill(0x5a);
    std::fs::write(&entry, &damaged).unwrap();
    let mut cmd = capsimo();
    cmd.arg("run")
        .arg(fix.join("study.toml"))
        .arg("--cache-dir")
        .arg(&cache)
        .arg("-q");
    let out = limited(cmd, 16 << 10);
    assert_full(&out, &entry, TOO_LARGE);
    assert_kept(&entry, &damaged, &cache);
    assert_eq!(common::entries(&cache), 1);
}

#[test]
fn export_fmu_past_the_file_size_limit_keeps_the_previous_fmu() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("combined.fmu");
    let previous = b"PK the previous FMU".to_vec();
    std::fs::write(&target, &previous).unwrap();
    let mut cmd = capsimo();
    cmd.args(["export-fmu", &plant("compact-combined"), "-o"])
        .arg(&target)
        .arg("--plant-file")
        .arg(dir.path().join("combined-fmu.toml"));
    let out = limited(cmd, 64 << 10);
    let err = assert_full(&out, &target, TOO_LARGE);
    assert!(!err.contains("ZipWriter"), "{err}");
    assert_kept(&target, &previous, dir.path());
    assert!(!dir.path().join("combined-fmu.toml").exists());
}

#[test]
fn simulate_trajectories_past_the_file_size_limit_keep_the_previous_files() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["demand.h5", "demand.csv"] {
        let target = dir.path().join(name);
        let previous = format!("the previous {name}").into_bytes();
        std::fs::write(&target, &previous).unwrap();
        let mut cmd = capsimo();
        cmd.args([
            "simulate",
            "--plant",
            &plant("compact-mild"),
            "--cycle",
            "nedc",
        ])
        .arg("--out")
        .arg(&target);
        let out = limited(cmd, 8 << 10);
        assert_full(&out, &target, TOO_LARGE);
        assert_kept(&target, &previous, dir.path());
    }
}

/// `capsimo sweep` of the fixture's study into `out` (cache `cache`).
fn sweep(out: &Path, cache: &Path) -> Command {
    let mut cmd = capsimo();
    cmd.arg("sweep")
        .arg(fixture().join("study.toml"))
        .arg("-o")
        .arg(out)
        .arg("--cache-dir")
        .arg(cache)
        .arg("-q");
    cmd
}

/// The variant folders of the sweep in `out` that hold a `result.json`, and
/// those that do not.
fn finished(out: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out.join("variants"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    dirs.sort();
    dirs.into_iter()
        .partition(|d| d.join("result.json").exists())
}

#[test]
fn a_sweep_stops_on_a_full_disk_unrecorded_and_its_tables_keep_their_previous_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("sw"), dir.path().join("cache"));
    // The first variant's results.h5 is over the limit (its maps, 31 KiB,
    // are not): the sweep stops with the error and records nothing.
    let stopped = limited(sweep(&out, &cache), 64 << 10);
    let err = assert_full(&stopped, &out, TOO_LARGE);
    assert_ne!(
        stopped.status.code(),
        Some(3),
        "not a failed variant: {err}"
    );
    assert!(err.contains("results.h5"), "{err}");
    let (done, todo) = finished(&out);
    assert_eq!((done.len(), todo.len()), (0, 2), "{done:?}");
    assert!(!out.join("sweep.csv").exists() && !out.join("sweep.h5").exists());
    assert_eq!(temp_files(dir.path()), Vec::<PathBuf>::new());
    // With space, the re-run redoes both variants.
    let again = common::ok(&sweep(&out, &cache).output().unwrap());
    assert!(again.contains("2 variants (2 run, 0 skipped"), "{again}");
    // The tables past the limit: sweep.h5 (about 20 KiB) is not written, and
    // the finished ones keep their bytes.
    let csv = std::fs::read(out.join("sweep.csv")).unwrap();
    let h5 = std::fs::read(out.join("sweep.h5")).unwrap();
    let table = limited(sweep(&out, &cache), 8 << 10);
    assert_full(&table, &out.join("sweep.h5"), TOO_LARGE);
    assert_kept(&out.join("sweep.h5"), &h5, dir.path());
    assert_kept(&out.join("sweep.csv"), &csv, dir.path());
}

/// A tmpfs mounted on a folder for the life of the value.
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// Mounts a tmpfs of `bytes` on `dir`; `None` (and why, on stderr) when
    /// this process may not mount.
    fn mount(dir: &Path, bytes: u64) -> Option<Tmpfs> {
        use std::ffi::CString;
        use std::os::unix::ffi::OsStrExt;
        let target = CString::new(dir.as_os_str().as_bytes()).unwrap();
        let options = CString::new(format!("size={bytes}")).unwrap();
        // SAFETY: valid NUL-terminated strings; mount(2) reads them only.
        let rc = unsafe {
            libc::mount(
                c"tmpfs".as_ptr(),
                target.as_ptr(),
                c"tmpfs".as_ptr(),
                0,
                options.as_ptr().cast(),
            )
        };
        if rc == 0 {
            return Some(Tmpfs(dir.to_path_buf()));
        }
        let e = std::io::Error::last_os_error();
        assert_eq!(
            e.raw_os_error(),
            Some(libc::EPERM),
            "mounting a tmpfs on {} failed: {e}",
            dir.display()
        );
        eprintln!(
            "SKIPPED the tmpfs full-disk test: mounting a tmpfs is not permitted here ({e}); run as root to include it"
        );
        None
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        use std::os::unix::ffi::OsStrExt;
        let target = std::ffi::CString::new(self.0.as_os_str().as_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        unsafe { libc::umount2(target.as_ptr(), libc::MNT_DETACH) };
    }
}

#[test]
fn a_tmpfs_that_fills_during_the_second_variant_keeps_the_first_and_records_no_half() {
    let fix = fixture();
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    // Room for one variant's results (and the small files), not for two.
    let results = std::fs::metadata(fix.join("results.h5")).unwrap().len();
    let Some(_tmpfs) = Tmpfs::mount(&mnt, (results * 3 / 2 + (64 << 10)) & !4095) else {
        return;
    };
    let out = mnt.join("sw");
    let stopped = sweep(&out, &dir.path().join("cache")).output().unwrap();
    let (done, todo) = finished(&out);
    assert_eq!((done.len(), todo.len()), (1, 1), "{done:?} {todo:?}");
    let err = assert_full(&stopped, &todo[0].join("results.h5"), NO_SPACE);
    assert_ne!(
        stopped.status.code(),
        Some(3),
        "not a failed variant: {err}"
    );
    let record = std::fs::read_to_string(done[0].join("result.json")).unwrap();
    assert!(record.contains("\"error\": null"), "{record}");
    assert!(done[0].join("results.h5").is_file());
    assert!(!todo[0].join("results.h5").exists());
    assert_eq!(temp_files(&mnt), Vec::<PathBuf>::new());
}
