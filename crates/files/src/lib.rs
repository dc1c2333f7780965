//! # capsimo-files — how capsimo writes files
//!
//! One home for the things every writer of capsimo needs:
//!
//! - [`write_atomically`]: a file appears complete or not at all. The content
//!   goes to a hidden temporary file beside the target (same folder, so the
//!   final rename is atomic); only a finished file is renamed over the target,
//!   and a failed (or panicking) writer leaves nothing behind.
//! - [`h5`] (feature `hdf5`): scalar attributes and 1-D datasets with a
//!   `units` attribute, written and read the same way by every HDF5 file of
//!   capsimo (maps, results, demand trajectories).
//! - [`checksum`]: the SHA-256 every capsimo HDF5 file carries in its user
//!   block, checked before libhdf5 opens the file ([`h5::create_checked`],
//!   [`h5::open_checked`]).
//! - [`full`]: a full disk (ENOSPC) or a reached file-size limit (EFBIG)
//!   recognised in any writer's error, so that it becomes
//!   [`WriteError::Full`] naming the target.
//! - [`fingerprint`]: stable content hashes (FNV-1a) for cache keys and ids.
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("table.csv");
//! capsimo_files::write_atomically(&path, |tmp| std::fs::write(tmp, "t [s],v [m/s]\n0,0\n")).unwrap();
//! assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1); // no temporary left
//! ```
#![doc = include_str!("../README.md")]

use std::path::{Path, PathBuf};

pub mod checksum;
pub mod fingerprint;
pub mod full;
#[cfg(feature = "hdf5")]
pub mod h5;

/// Why an atomic write failed; nothing was left at the target or beside it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError<E> {
    /// The writer failed while filling the temporary file.
    #[error("{0}")]
    Write(E),
    /// The finished temporary file could not be moved over the target.
    #[error("cannot move the finished file into place: {source}")]
    Persist {
        /// The target path.
        path: PathBuf,
        /// The rename's error.
        source: std::io::Error,
    },
    /// The disk filled (or the process's file-size limit was reached) while
    /// the file was written or flushed: the temporary file was removed and
    /// the target, if it existed, is unchanged.
    #[error("{}", full.message(path))]
    Full {
        /// The target path.
        path: PathBuf,
        /// Which condition.
        full: full::Full,
    },
    /// The writer panicked (the temporary file was removed).
    #[error("the writer panicked: {message}")]
    Panicked {
        /// The panic's message.
        message: String,
    },
}

impl<E> WriteError<E> {
    /// Maps the writer's error, keeping the other kinds.
    pub fn map<F>(self, f: impl FnOnce(E) -> F) -> WriteError<F> {
        match self {
            WriteError::Write(e) => WriteError::Write(f(e)),
            WriteError::Persist { path, source } => WriteError::Persist { path, source },
            WriteError::Full { path, full } => WriteError::Full { path, full },
            WriteError::Panicked { message } => WriteError::Panicked { message },
        }
    }
}

/// A temporary path beside `path`: hidden, unique per process and call, and
/// ending in the target's extension (some writers choose the format by it,
/// e.g. a PNG encoder), e.g. `out/.table1.tmp-4242-17.h5` for `out/table1.h5`.
pub fn temp_path(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let stem = path
        .file_stem()
        .map_or_else(|| "file".into(), |s| s.to_string_lossy().into_owned());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = match path.extension() {
        Some(ext) => format!(
            ".{stem}.tmp-{}-{n}.{}",
            std::process::id(),
            ext.to_string_lossy()
        ),
        None => format!(".{stem}.tmp-{}-{n}", std::process::id()),
    };
    path.with_file_name(name)
}

/// Writes `path` atomically: `write` fills the temporary path it is given
/// (see [`temp_path`]); when it succeeds the file is flushed to disk
/// (fsync), renamed over `path` and the folder flushed too, so that after a
/// power loss `path` holds the old or the new content, never a torn one;
/// when it fails or panics the temporary file is removed and `path` is
/// untouched. A writer's error that says the disk is full or the file too
/// large (ENOSPC, EFBIG: recognised in its text, `{e:#}`, by
/// [`full::Full::of_text`]) becomes [`WriteError::Full`], as does a flush or
/// rename failing so.
pub fn write_atomically<E: std::fmt::Display>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), WriteError<E>> {
    let tmp = temp_path(path);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| write(&tmp)));
    let full = |full| WriteError::Full {
        path: path.to_path_buf(),
        full,
    };
    let result = match outcome {
        Ok(Ok(())) => persist(&tmp, path).map_err(|source| match full::Full::of_io(&source) {
            Some(f) => full(f),
            None => WriteError::Persist {
                path: path.to_path_buf(),
                source,
            },
        }),
        Ok(Err(e)) => Err(match full::Full::of_text(&format!("{e:#}")) {
            Some(f) => full(f),
            None => WriteError::Write(e),
        }),
        Err(panic) => Err(WriteError::Panicked {
            message: panic_message(panic.as_ref()),
        }),
    };
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Flushes `tmp` to disk, renames it to `path` and flushes the folder (the
/// rename itself is durable only then).
fn persist(tmp: &Path, path: &Path) -> std::io::Result<()> {
    std::fs::File::open(tmp)?.sync_all()?;
    std::fs::rename(tmp, path)?;
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    // A folder opens read-only on Unix; elsewhere syncing it is not possible.
    #[cfg(unix)]
    std::fs::File::open(folder)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = folder;
    Ok(())
}

/// The text of a panic payload (`&str` or `String`; otherwise "unknown panic").
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Why [`check_writable`] refuses a path.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum NotWritable {
    /// The path is an existing folder.
    #[error("is a folder: expected a file name, e.g. results.h5")]
    IsFolder,
    /// The parent folder does not exist.
    #[error("the folder {} does not exist: expected an existing folder", folder.display())]
    NoFolder {
        /// The missing folder.
        folder: PathBuf,
    },
    /// A file cannot be created in the folder.
    #[error("cannot write in {}: {message}", folder.display())]
    Denied {
        /// The folder.
        folder: PathBuf,
        /// The operating system's message.
        message: String,
    },
}

/// Checks before a long run that `path` can be written: it is not a folder,
/// its folder exists and a file can be created there (probed with a
/// temporary file that is removed at once).
pub fn check_writable(path: &Path) -> Result<(), NotWritable> {
    if path.is_dir() {
        return Err(NotWritable::IsFolder);
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(NotWritable::NoFolder {
            folder: folder.to_path_buf(),
        });
    }
    let probe = temp_path(path);
    std::fs::write(&probe, b"").map_err(|e| NotWritable::Denied {
        folder: folder.to_path_buf(),
        message: e.to_string(),
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_finished_file_replaces_the_target_and_no_temporary_remains() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, "old").unwrap();
        write_atomically(&path, |tmp| std::fs::write(tmp, "new")).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(entries(dir.path()), ["a.txt"]);
    }

    #[test]
    fn a_failing_or_panicking_writer_leaves_the_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.h5");
        std::fs::write(&path, "old").unwrap();
        let failed = write_atomically(&path, |tmp| {
            std::fs::write(tmp, "half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(matches!(failed, Err(WriteError::Write(_))));
        let panicked = write_atomically::<std::io::Error>(&path, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            panic!("boom")
        });
        match panicked {
            Err(WriteError::Panicked { message }) => assert_eq!(message, "boom"),
            other => panic!("{other:?}"),
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(entries(dir.path()), ["a.h5"]);
    }

    #[test]
    fn a_writer_that_fills_the_disk_is_a_named_full_error_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("maps.h5");
        std::fs::write(&path, "old").unwrap();
        // ENOSPC as Rust's I/O gives it, and EFBIG as libhdf5 words it.
        let no_space = write_atomically(&path, |tmp| {
            std::fs::write(tmp, "half")?;
            Err(std::io::Error::from_raw_os_error(28))
        });
        let too_large = write_atomically(&path, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            Err(
                "H5FD__sec2_truncate(): unable to extend file properly, errno = 27, error message = 'File too large'",
            )
        });
        for (got, full) in [
            (no_space.map_err(|e| e.to_string()), full::Full::NoSpace),
            (too_large.map_err(|e| e.to_string()), full::Full::TooLarge),
        ] {
            let msg = got.unwrap_err();
            assert!(
                msg.contains(&format!("(os error {})", full.errno())),
                "{msg}"
            );
            assert!(
                msg.contains(&format!("writing {}", path.display())),
                "{msg}"
            );
        }
        let no_space = write_atomically(&path, |_| Err(full::Full::NoSpace.io_error()));
        match no_space {
            Err(WriteError::Full { path: p, full }) => {
                assert_eq!((p, full), (path.clone(), full::Full::NoSpace));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(entries(dir.path()), ["maps.h5"]);
    }

    #[test]
    fn temporary_paths_are_hidden_unique_and_keep_the_extension() {
        let a = temp_path(Path::new("out/fig.png"));
        let b = temp_path(Path::new("out/fig.png"));
        assert_ne!(a, b);
        assert_eq!(a.parent(), Some(Path::new("out")));
        let name = a.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(".fig.tmp-") && name.ends_with(".png"),
            "{name}"
        );
    }

    #[test]
    fn check_writable_names_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(check_writable(dir.path()), Err(NotWritable::IsFolder));
        let missing = dir.path().join("no/such/x.h5");
        assert!(matches!(
            check_writable(&missing),
            Err(NotWritable::NoFolder { .. })
        ));
        check_writable(&dir.path().join("x.h5")).unwrap();
        assert!(entries(dir.path()).is_empty());
    }
}
