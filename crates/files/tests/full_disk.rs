//! The library under a real file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored):
//! libhdf5's and Rust's writes fail with EFBIG inside
//! [`capsimo_files::h5::create_checked`] and
//! [`capsimo_files::write_atomically`]; each gives [`WriteError::Full`]
//! naming the target, keeps the previous file, leaves no temporary file and
//! no open file descriptor. One test in its own binary: the limit is
//! process-wide.
#![cfg(all(target_os = "linux", feature = "hdf5"))]

use std::path::Path;

use capsimo_files::WriteError;
use capsimo_files::full::Full;

/// Open file descriptors of this process.
fn open_fds() -> usize {
    std::fs::read_dir("/proc/self/fd").unwrap().count()
}

/// Sets the soft file-size limit of this process, bytes.
fn set_limit(bytes: libc::rlim_t) {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain system calls on a valid struct.
    unsafe {
        assert_eq!(libc::getrlimit(libc::RLIMIT_FSIZE, &mut limit), 0);
        limit.rlim_cur = bytes;
        assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &limit), 0);
    }
}

fn assert_full<E: std::fmt::Debug>(got: Result<(), WriteError<E>>, target: &Path) {
    match got {
        Err(WriteError::Full { path, full }) => {
            assert_eq!((path.as_path(), full), (target, Full::TooLarge));
        }
        other => panic!(
            "expected WriteError::Full for {}: {other:?}",
            target.display()
        ),
    }
}

#[test]
fn writes_past_the_file_size_limit_are_full_errors_that_leave_nothing_behind() {
    // SAFETY: ignoring a signal runs no code.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    let dir = tempfile::tempdir().unwrap();
    let h5 = dir.path().join("maps.h5");
    let csv = dir.path().join("table.csv");
    std::fs::write(&h5, b"previous maps").unwrap();
    std::fs::write(&csv, b"previous table").unwrap();
    let values: Vec<f64> = (0..100_000).map(f64::from).collect(); // 800 kB
    let fds = open_fds();
    set_limit(64 << 10);
    let hdf5 = capsimo_files::h5::create_checked(&h5, |file| {
        capsimo_files::h5::write_series(file, "v", "m/s", &values).map(|_| ())
    });
    let text =
        capsimo_files::write_atomically(&csv, |tmp| std::fs::write(tmp, "x".repeat(1 << 20)));
    set_limit(libc::RLIM_INFINITY);
    assert_full(hdf5, &h5);
    assert_full(text, &csv);
    assert_eq!(std::fs::read(&h5).unwrap(), b"previous maps");
    assert_eq!(std::fs::read(&csv).unwrap(), b"previous table");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        2,
        "no temporary left"
    );
    assert_eq!(open_fds(), fds, "no file left open");
}
