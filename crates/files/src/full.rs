//! Recognising a full disk (or a reached file-size limit) in a writer's error.
//!
//! A writer that runs out of space fails with ENOSPC ("no space left on
//! device", errno 28) or, under a file-size limit such as `ulimit -f`
//! (RLIMIT_FSIZE, with SIGXFSZ ignored), with EFBIG ("file too large",
//! errno 27). Rust's I/O errors carry the errno; libhdf5 only puts it in its
//! error text (`… errno = 28, error message = 'No space left on device' …`,
//! together with the temporary file's name and a timestamp), which is not a
//! message for a user. [`crate::write_atomically`] recognises both and gives
//! [`crate::WriteError::Full`], which names the target and says what happened.

/// How a write ran out of room.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Full {
    /// The file system has no space left (ENOSPC, errno 28).
    NoSpace,
    /// The file would exceed the file-size limit of the process (EFBIG,
    /// errno 27), e.g. a `ulimit -f`, or the file system's largest file.
    TooLarge,
}

/// ENOSPC on Linux (and the other Unix systems capsimo runs on).
const ENOSPC: i32 = 28;
/// EFBIG on Linux (and the other Unix systems capsimo runs on).
const EFBIG: i32 = 27;

impl Full {
    /// The errno of this condition (28 or 27).
    pub fn errno(self) -> i32 {
        match self {
            Full::NoSpace => ENOSPC,
            Full::TooLarge => EFBIG,
        }
    }

    /// The message of a write of `path` that failed so: what happened, that
    /// nothing was written there, and what to do. Every error type holding a
    /// [`Full`] renders it with this.
    pub fn message(self, path: &std::path::Path) -> String {
        format!(
            "{self} writing {}: nothing was written there (a previous file, if any, is unchanged); {}",
            path.display(),
            self.remedy()
        )
    }

    /// What to do about it, e.g. "free some space and run again".
    pub fn remedy(self) -> &'static str {
        match self {
            Full::NoSpace => "free some space on it and run again",
            Full::TooLarge => "raise the limit (or free space) and run again",
        }
    }

    /// An [`std::io::Error`] of this condition (for callers whose error
    /// types hold one).
    pub fn io_error(self) -> std::io::Error {
        std::io::Error::from_raw_os_error(self.errno())
    }

    /// The condition of an I/O error, if it is one of the two.
    pub fn of_io(e: &std::io::Error) -> Option<Full> {
        match e.raw_os_error() {
            Some(ENOSPC) => Some(Full::NoSpace),
            Some(EFBIG) => Some(Full::TooLarge),
            _ => match e.kind() {
                std::io::ErrorKind::StorageFull => Some(Full::NoSpace),
                std::io::ErrorKind::FileTooLarge => Some(Full::TooLarge),
                _ => None,
            },
        }
    }

    /// The condition named in an error's text, if any: Rust's `(os error
    /// 28)`, libhdf5's `errno = 28`, the C library's texts ("No space left
    /// on device", "File too large") and this module's own messages (so a
    /// message passed on as text is still recognised).
    pub fn of_text(text: &str) -> Option<Full> {
        let lower = text.to_lowercase();
        let has = |n: i32| {
            lower.contains(&format!("os error {n})"))
                || lower.contains(&format!("errno = {n},"))
                || lower.contains(&format!("errno = {n}'"))
                || lower.ends_with(&format!("errno = {n}"))
        };
        if has(ENOSPC) || lower.contains("no space left on device") || lower.contains(NO_SPACE) {
            Some(Full::NoSpace)
        } else if has(EFBIG) || lower.contains("file too large") {
            Some(Full::TooLarge)
        } else {
            None
        }
    }
}

/// The start of [`Full::NoSpace`]'s message (lower case).
const NO_SPACE: &str = "no space left on the device";

impl std::fmt::Display for Full {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Full::NoSpace => write!(f, "{NO_SPACE} (os error {ENOSPC})"),
            Full::TooLarge => write!(
                f,
                "file too large: over the file-size limit of this process, e.g. `ulimit -f` (os error {EFBIG})"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_errors_are_recognised_by_errno_and_kind() {
        let no_space = std::io::Error::from_raw_os_error(28);
        assert_eq!(Full::of_io(&no_space), Some(Full::NoSpace));
        assert_eq!(
            Full::of_io(&Full::TooLarge.io_error()),
            Some(Full::TooLarge)
        );
        let kind = std::io::Error::from(std::io::ErrorKind::StorageFull);
        assert_eq!(Full::of_io(&kind), Some(Full::NoSpace));
        let other = std::io::Error::from_raw_os_error(13);
        assert_eq!(Full::of_io(&other), None);
    }

    #[test]
    fn libhdf5_and_rust_texts_are_recognised_and_other_numbers_are_not() {
        // libhdf5 1.10's texts, as captured on a 24 KiB tmpfs and under `ulimit -f 16`.
        let hdf5_enospc = "H5Fcreate(): unable to create file: file write failed: time = Sun Dec 20 00:17:30 2026\n, filename = 'mnt/.m.tmp-19935-0.h5', file descriptor = 3, errno = 28, error message = 'No space left on device', buf = 0x5582c9e89058, total write size = 96";
        let hdf5_efbig = "H5FD__sec2_truncate(): unable to extend file properly, errno = 27, error message = 'File too large': file write failed";
        assert_eq!(Full::of_text(hdf5_enospc), Some(Full::NoSpace));
        assert_eq!(Full::of_text(hdf5_efbig), Some(Full::TooLarge));
        let rust = Full::NoSpace.io_error().to_string();
        assert_eq!(Full::of_text(&rust), Some(Full::NoSpace), "{rust}");
        assert_eq!(
            Full::of_text(&Full::TooLarge.to_string()),
            Some(Full::TooLarge)
        );
        assert_eq!(
            Full::of_text(&Full::NoSpace.to_string()),
            Some(Full::NoSpace)
        );
        for other in [
            "errno = 2, error message = 'No such file or directory'",
            "Permission denied (os error 13)",
            "expected 28 points, errno = 280, got 27",
        ] {
            assert_eq!(Full::of_text(other), None, "{other}");
        }
    }
}
