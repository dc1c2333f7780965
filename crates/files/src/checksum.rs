//! Checksums of capsimo's HDF5 files, checked before libhdf5 opens them.
//!
//! libhdf5 trusts the bytes it reads: a damaged file (a full disk, a killed
//! copy, a bad sector) can make it return garbage values, run out of memory,
//! hang or crash the process (see `fuzz/known-crashes/`). So every HDF5 file
//! capsimo writes starts with a 512-byte HDF5 *user block* (which libhdf5,
//! h5py and MATLAB skip) holding the SHA-256 of all the bytes after it:
//!
//! ```text
//! bytes 0..512    "capsimo-sha256 <64 hex digits>\n", then zeros
//! bytes 512..     the HDF5 file proper (superblock first)
//! ```
//!
//! [`stamp`] writes the header into a finished file; [`verify`] recomputes
//! the hash from the bytes alone, without libhdf5. A crafted file with a valid
//! checksum is *not* caught: this guards against damage, not against attack.

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// Size of the user block that holds the checksum, bytes (the HDF5
/// superblock follows at this offset).
pub const USER_BLOCK_BYTES: u64 = 512;

/// The header's first bytes.
const MAGIC: &[u8] = b"capsimo-sha256 ";

/// HDF5's superblock signature.
const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// Why a file's checksum could not be confirmed; the file was not opened by
/// libhdf5.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ChecksumError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The read error.
        source: std::io::Error,
    },
    /// The file has no capsimo checksum: it was not written by capsimo (or by
    /// one from before file checksums), or its first bytes were overwritten.
    #[error(
        "{}: the file carries no capsimo checksum (expected the header `capsimo-sha256 <hex>` in its first {USER_BLOCK_BYTES} bytes): it was not written by capsimo (or by one from before file checksums), or its start is damaged; it was not opened",
        path.display()
    )]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// The bytes do not hash to the stored checksum: the file is damaged or
    /// was edited after capsimo wrote it.
    #[error(
        "{}: the file is damaged or was changed after capsimo wrote it: its {len} bytes hash to SHA-256 {computed}, the checksum it carries is {stored}; it was not opened",
        path.display()
    )]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// Its length, bytes.
        len: u64,
        /// The checksum stored in the header (hex).
        stored: String,
        /// The checksum of the bytes after the header (hex).
        computed: String,
    },
}

/// The SHA-256 (lower-case hex) of everything after the user block, and the
/// file's length in bytes.
fn hash_after_user_block(file: &mut std::fs::File) -> std::io::Result<(String, u64)> {
    let len = file.metadata()?.len();
    file.seek(SeekFrom::Start(USER_BLOCK_BYTES))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0_u8; 1 << 16];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    let hex = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((hex, len))
}

/// Writes the checksum header into the user block of `path`, a finished
/// HDF5 file created with a [`USER_BLOCK_BYTES`] user block (see
/// [`crate::h5::create_checked`]), and flushes it.
pub fn stamp(path: &Path) -> std::io::Result<()> {
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)?;
    let mut signature = [0_u8; 8];
    file.seek(SeekFrom::Start(USER_BLOCK_BYTES))?;
    file.read_exact(&mut signature)?;
    if &signature != HDF5_SIGNATURE {
        return Err(std::io::Error::other(format!(
            "{}: no HDF5 superblock at byte {USER_BLOCK_BYTES}: the file was not created with a {USER_BLOCK_BYTES}-byte user block",
            path.display()
        )));
    }
    let (hex, _) = hash_after_user_block(&mut file)?;
    let mut header = Vec::with_capacity(USER_BLOCK_BYTES as usize);
    header.extend_from_slice(MAGIC);
    header.extend_from_slice(hex.as_bytes());
    header.push(b'\n');
    header.resize(USER_BLOCK_BYTES as usize, 0);
    file.seek(SeekFrom::Start(0))?;
    file.write_all(&header)?;
    file.sync_all()
}

/// The checksum stored in the header of a file's first bytes, if any.
fn stored_checksum(head: &[u8]) -> Option<String> {
    let hex = head.strip_prefix(MAGIC)?.get(..64)?;
    let ok = hex
        .iter()
        .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(b));
    (ok && head.get(MAGIC.len() + 64) == Some(&b'\n'))
        .then(|| String::from_utf8_lossy(hex).into_owned())
}

/// Checks that `path` carries a capsimo checksum and that its bytes match it,
/// reading the file as plain bytes (libhdf5 is not involved).
pub fn verify(path: &Path) -> Result<(), ChecksumError> {
    let io = |source| ChecksumError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut head = vec![0_u8; USER_BLOCK_BYTES as usize];
    let mut filled = 0;
    while filled < head.len() {
        match file.read(&mut head[filled..]).map_err(io)? {
            0 => break,
            n => filled += n,
        }
    }
    let stored = stored_checksum(&head[..filled]).ok_or_else(|| ChecksumError::Missing {
        path: path.to_path_buf(),
    })?;
    let (computed, len) = hash_after_user_block(&mut file).map_err(io)?;
    if computed == stored {
        Ok(())
    } else {
        Err(ChecksumError::Mismatch {
            path: path.to_path_buf(),
            len,
            stored,
            computed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fake "HDF5" file: a zeroed user block, the signature, some payload.
    fn fake(dir: &Path) -> PathBuf {
        let path = dir.join("f.h5");
        let mut bytes = vec![0_u8; USER_BLOCK_BYTES as usize];
        bytes.extend_from_slice(HDF5_SIGNATURE);
        bytes.extend((0..5000_u32).map(|i| (i % 251) as u8));
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn a_stamped_file_verifies_and_any_changed_byte_is_caught() {
        let dir = tempfile::tempdir().unwrap();
        let path = fake(dir.path());
        stamp(&path).unwrap();
        verify(&path).unwrap();
        let good = std::fs::read(&path).unwrap();
        // The header names the hash that sha256sum would give the payload.
        let expected: String = Sha256::digest(&good[USER_BLOCK_BYTES as usize..])
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(stored_checksum(&good).unwrap(), expected);
        for at in [USER_BLOCK_BYTES as usize, 700, good.len() - 1] {
            let mut bad = good.clone();
            bad[at] ^= 0x01;
            std::fs::write(&path, &bad).unwrap();
            let err = verify(&path).unwrap_err();
            assert!(matches!(err, ChecksumError::Mismatch { .. }), "{err}");
            let msg = err.to_string();
            assert!(
                msg.contains("f.h5") && msg.contains("damaged") && msg.contains(&expected),
                "{msg}"
            );
        }
        // Truncated (a copy killed half-way).
        std::fs::write(&path, &good[..2000]).unwrap();
        assert!(matches!(verify(&path), Err(ChecksumError::Mismatch { .. })));
    }

    #[test]
    fn a_file_without_the_header_is_refused_as_unchecked() {
        let dir = tempfile::tempdir().unwrap();
        let path = fake(dir.path());
        let err = verify(&path).unwrap_err();
        assert!(matches!(err, ChecksumError::Missing { .. }), "{err}");
        std::fs::write(&path, b"capsimo-sha256 xyz").unwrap();
        assert!(matches!(verify(&path), Err(ChecksumError::Missing { .. })));
        std::fs::write(&path, b"").unwrap();
        assert!(matches!(verify(&path), Err(ChecksumError::Missing { .. })));
        let err = verify(&dir.path().join("absent.h5")).unwrap_err();
        assert!(matches!(err, ChecksumError::Io { .. }), "{err}");
    }

    #[test]
    fn stamping_a_file_without_a_user_block_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plain.h5");
        let mut bytes = HDF5_SIGNATURE.to_vec();
        bytes.resize(4096, 7);
        std::fs::write(&path, &bytes).unwrap();
        let err = stamp(&path).unwrap_err().to_string();
        assert!(err.contains("no HDF5 superblock at byte 512"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "left as it was");
    }
}
