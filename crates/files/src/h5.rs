//! HDF5 helpers shared by every capsimo file: scalar attributes and 1-D
//! datasets carrying a `units` attribute (readable by h5py and MATLAB).

use std::str::FromStr;

use hdf5::types::VarLenUnicode;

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
