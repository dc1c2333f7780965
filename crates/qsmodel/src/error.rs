//! The typed errors of the qsmodel crate.

use std::path::PathBuf;

use capsimo_plant::PlantError;

/// Everything that can go wrong while generating, saving, loading or
/// evaluating the quasi-static maps.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum QsError {
    /// A configuration value is out of range or inconsistent.
    #[error("map configuration `{key}`: {message}")]
    Config {
        /// The offending key (dotted path, e.g. `ice.tau_s_nm`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A grid point never settled within the time cap (raised only when the
    /// generator is configured to fail on unsettled points; otherwise they are
    /// reported in [`crate::GenerationReport::unsettled`]).
    #[error(
        "map {map}: the point {point} did not settle within {cap_s} s (`{signal}` kept moving)"
    )]
    Unsettled {
        /// Map name (`ice`, `em1`, `trn`, `em2`, `engine_off`).
        map: &'static str,
        /// The grid point, e.g. `omega_s = 200 rad/s, temp = 90 degC, tau_s = 40 N*m`.
        point: String,
        /// The first watched signal that was still moving.
        signal: &'static str,
        /// The time cap, s.
        cap_s: f64,
    },
    /// Most points of a map did not settle (the plant oscillates or drifts
    /// at constant inputs): see [`crate::generate::MAX_UNSETTLED_SHARE`].
    #[error(
        "map {map} of plant \"{plant}\": {unsettled} of {points} points did not settle within {cap_s} s ({inside} of them inside the operating region; at most half of the points, and a tenth inside, may fail); the first: {point} (`{signal}` kept moving)"
    )]
    NotSettling {
        /// The plant's name.
        plant: String,
        /// Map name.
        map: &'static str,
        /// Unsettled points (edge probes included).
        unsettled: usize,
        /// Unsettled points inside the operating region.
        inside: usize,
        /// Simulated points of the map.
        points: usize,
        /// The time cap per point, s.
        cap_s: f64,
        /// The first unsettled point (inside the region if any is), with its grid coordinates and load.
        point: String,
        /// The first watched signal still moving there.
        signal: &'static str,
    },
    /// The plant failed while simulating a grid point.
    #[error("map {map}: plant \"{plant}\" failed at {point}")]
    PlantAt {
        /// The plant's name ([`capsimo_plant::PlantInfo::name`]).
        plant: String,
        /// Map name.
        map: &'static str,
        /// The grid point.
        point: String,
        /// The plant's error (boxed, as in [`QsError::Plant`]).
        #[source]
        source: Box<PlantError>,
    },
    /// The plant failed outside any grid point (creating an instance). The
    /// plant's errors are boxed to keep `QsError` (inside every map call's
    /// `Result`) small.
    #[error(transparent)]
    Plant(Box<PlantError>),
    /// A map file's checksum is missing or does not match its bytes; the
    /// file was not opened.
    #[error(transparent)]
    Checksum(#[from] capsimo_files::checksum::ChecksumError),
    /// The disk filled (or the file-size limit was reached) while a map
    /// file was written; nothing was written there.
    #[error("{}", full.message(path))]
    DiskFull {
        /// The map file.
        path: PathBuf,
        /// Which condition.
        full: capsimo_files::full::Full,
    },
    /// Reading or writing an HDF5 map file failed.
    #[error("{path}: {message}")]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The plant's battery-power output does not describe a battery
    /// (`f_bat`, [`crate::battery`]).
    #[error("plant \"{plant}\": its battery power (output `battery_power`, W) {problem}")]
    BatteryPower {
        /// The plant's name.
        plant: String,
        /// What is wrong, with the soc and values.
        problem: String,
    },
    /// Map data are inconsistent (sizes, missing groups).
    #[error("invalid map data: {message}")]
    Format {
        /// What is wrong.
        message: String,
    },
    /// The worker thread pool could not be built.
    #[error("thread pool: {0}")]
    ThreadPool(String),
}

impl From<PlantError> for QsError {
    fn from(e: PlantError) -> QsError {
        QsError::Plant(Box::new(e))
    }
}
