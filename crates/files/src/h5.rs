//! HDF5 helpers shared by every capsimo file: scalar attributes and 1-D
//! datasets carrying a `units` attribute (readable by h5py and MATLAB).

use std::path::{Path, PathBuf};
use std::str::FromStr;

use hdf5::types::VarLenUnicode;

use crate::WriteError;
use crate::checksum::{self, ChecksumError, USER_BLOCK_BYTES};

/// Whether a file's checksum is checked before libhdf5 opens it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Verify {
    /// Check it (the default): a damaged file, or one without a checksum, is
    /// refused unopened.
    #[default]
    Checksum,
    /// Open it unchecked: for a file edited on purpose (e.g. with h5py).
    /// libhdf5 then reads whatever bytes it holds.
    Skip,
}

/// Why [`open_checked`] did not give an open file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OpenError {
    /// The checksum was missing or wrong; libhdf5 never saw the file.
    #[error(transparent)]
    Checksum(#[from] ChecksumError),
    /// libhdf5 could not open it.
    #[error("{}: {message}", path.display())]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// libhdf5's message.
        message: String,
    },
}

/// Writes an HDF5 file atomically (see [`crate::write_atomically`]) with its
/// checksum ([`write_checked_at`] on the temporary file). Every HDF5 file of
/// capsimo is written through here or through [`write_checked_at`].
pub fn create_checked(
    path: &Path,
    write: impl FnOnce(&hdf5::File) -> hdf5::Result<()>,
) -> Result<(), WriteError<hdf5::Error>> {
    crate::write_atomically(path, |tmp| write_checked_at(tmp, write))
}

/// Creates the HDF5 file `path` with a [`USER_BLOCK_BYTES`] user block, lets
/// `write` fill it, closes it and stamps the SHA-256 of its bytes into the
/// user block ([`checksum::stamp`]). Not atomic by itself: for a writer that
/// already fills the temporary file of a [`crate::write_atomically`].
pub fn write_checked_at(
    path: &Path,
    write: impl FnOnce(&hdf5::File) -> hdf5::Result<()>,
) -> hdf5::Result<()> {
    let file = hdf5::File::with_options()
        .with_fcpl(|p| p.userblock(USER_BLOCK_BYTES))
        .create(path)?;
    write(&file)?;
    file.close()?;
    checksum::stamp(path).map_err(|e| hdf5::Error::from(e.to_string()))
}

/// Opens an HDF5 file for reading, after checking its checksum
/// ([`checksum::verify`]) unless `verify` is [`Verify::Skip`].
pub fn open_checked(path: &Path, verify: Verify) -> Result<hdf5::File, OpenError> {
    if verify == Verify::Checksum {
        checksum::verify(path)?;
    }
    hdf5::File::open(path).map_err(|e| OpenError::Hdf5 {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes a scalar string attribute.
pub fn write_str_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v = VarLenUnicode::from_str(value).map_err(|e| hdf5::Error::from(e.to_string()))?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&v)
}

/// Writes a scalar numeric attribute (f64, u64, u32, u8, …).
pub fn write_attr<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str, value: T) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(())
        .create(name)?
        .write_scalar(&value)
}

/// Reads a scalar string attribute. Its bytes are checked to be UTF-8
/// (hdf5-metno's `VarLenUnicode::as_str` does not check; a corrupted file
/// would give an invalid `str`).
pub fn read_str_attr(loc: &hdf5::Location, name: &str) -> hdf5::Result<String> {
    let v: VarLenUnicode = loc.attr(name)?.read_scalar()?;
    String::from_utf8(v.as_bytes().to_vec()).map_err(|e| {
        format!(
            "attribute `{name}` of `{}` is not UTF-8 text: {e}",
            loc.name()
        )
        .into()
    })
}

/// Reads a scalar numeric attribute.
pub fn read_attr<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str) -> hdf5::Result<T> {
    loc.attr(name)?.read_scalar()
}

/// Writes a 1-D dataset with its `units` attribute (e.g. `"m/s"`, `"1"`).
pub fn write_series<T: hdf5::H5Type + Clone>(
    group: &hdf5::Group,
    name: &str,
    units: &str,
    data: &[T],
) -> hdf5::Result<hdf5::Dataset> {
    let ds = group
        .new_dataset_builder()
        .with_data(&ndarray::ArrayView1::from(data))
        .create(name)?;
    write_str_attr(&ds, "units", units)?;
    Ok(ds)
}

/// Most values one dataset may hold for capsimo to read it: 2^24 = 16 777 216
/// (128 MiB of `f64`). Checked on the dimensions the file claims, before
/// anything is allocated.
pub const MAX_DATASET_VALUES: usize = 1 << 24;

/// The number of values of `ds` (the product of its dimensions), or an error
/// naming the dataset and [`MAX_DATASET_VALUES`] if that is over the limit.
pub fn checked_len(ds: &hdf5::Dataset) -> hdf5::Result<usize> {
    let shape = ds.shape();
    match shape.iter().try_fold(1_usize, |n, &d| n.checked_mul(d)) {
        Some(n) if n <= MAX_DATASET_VALUES => Ok(n),
        n => Err(format!(
            "dataset `{}` claims dimensions {shape:?} ({} values), over the limit of {MAX_DATASET_VALUES} values per dataset",
            ds.name(),
            n.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string())
        )
        .into()),
    }
}

/// Reads a 1-D dataset (any dataset, flattened), refusing one over
/// [`MAX_DATASET_VALUES`] values before reading it.
pub fn read_series<T: hdf5::H5Type>(group: &hdf5::Group, name: &str) -> hdf5::Result<Vec<T>> {
    let ds = group.dataset(name)?;
    checked_len(&ds)?;
    ds.read_raw()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checked_file_opens_and_a_damaged_one_is_refused_unopened() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.h5");
        create_checked(&path, |file| {
            write_series(file, "v", "m/s", &[1.0, 2.0, 3.0]).map(|_| ())
        })
        .unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let file = open_checked(&path, Verify::Checksum).unwrap();
        assert_eq!(file.userblock(), USER_BLOCK_BYTES);
        assert_eq!(read_series::<f64>(&file, "v").unwrap(), [1.0, 2.0, 3.0]);
        file.close().unwrap();
        // Flip one byte of the stored values (1.0 = 00 00 00 00 00 00 F0 3F).
        let mut bytes = std::fs::read(&path).unwrap();
        let one = 1.0_f64.to_le_bytes();
        let at = bytes.windows(8).position(|w| w == one).unwrap();
        bytes[at + 6] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        let err = open_checked(&path, Verify::Checksum).unwrap_err();
        assert!(
            matches!(err, OpenError::Checksum(ChecksumError::Mismatch { .. })),
            "{err}"
        );
        // Skipping the check opens it, and libhdf5 reads the changed value.
        let file = open_checked(&path, Verify::Skip).unwrap();
        assert_ne!(read_series::<f64>(&file, "v").unwrap()[0], 1.0);
    }

    #[test]
    fn a_file_without_a_checksum_is_refused_unless_the_check_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plain.h5");
        hdf5::File::create(&path).unwrap().close().unwrap();
        let err = open_checked(&path, Verify::Checksum).unwrap_err();
        assert!(
            matches!(err, OpenError::Checksum(ChecksumError::Missing { .. })),
            "{err}"
        );
        open_checked(&path, Verify::Skip).unwrap();
    }

    #[test]
    fn a_string_attribute_that_is_not_utf8_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.h5");
        let file = hdf5::File::create(&path).unwrap();
        write_str_attr(&file, "text", "marker-\u{e9}-end").unwrap();
        file.close().unwrap();
        // Corrupt the stored string: "é" (C3 A9) becomes C3 41, not UTF-8.
        let mut bytes = std::fs::read(&path).unwrap();
        let at = bytes.windows(8).position(|w| w == b"marker-\xc3").unwrap();
        bytes[at + 8] = 0x41;
        std::fs::write(&path, bytes).unwrap();
        let file = hdf5::File::open(&path).unwrap();
        let err = read_str_attr(&file, "text").unwrap_err().to_string();
        assert!(
            err.contains("attribute `text` of `/` is not UTF-8 text"),
            "{err}"
        );
    }

    #[test]
    fn attributes_and_series_round_trip_with_units() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.h5");
        let file = hdf5::File::create(&path).unwrap();
        write_str_attr(&file, "format", "capsimo-test").unwrap();
        write_attr(&file, "wall_s", 1.5_f64).unwrap();
        write_attr(&file, "count", 7_u64).unwrap();
        let g = file.create_group("g").unwrap();
        let ds = write_series(&g, "v", "m/s", &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(read_str_attr(&ds, "units").unwrap(), "m/s");
        file.close().unwrap();
        let file = hdf5::File::open(&path).unwrap();
        assert_eq!(read_str_attr(&file, "format").unwrap(), "capsimo-test");
        assert_eq!(read_attr::<f64>(&file, "wall_s").unwrap(), 1.5);
        assert_eq!(read_attr::<u64>(&file, "count").unwrap(), 7);
        let g = file.group("g").unwrap();
        assert_eq!(read_series::<f64>(&g, "v").unwrap(), [1.0, 2.0, 3.0]);
    }
}
