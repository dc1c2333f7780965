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
    /// The plant failed while simulating a grid point.
    #[error("map {map}: the plant failed at {point}")]
    PlantAt {
        /// Map name.
        map: &'static str,
        /// The grid point.
        point: String,
        /// The plant's error.
        #[source]
        source: PlantError,
    },
    /// The plant failed outside any grid point (creating an instance).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// Reading or writing an HDF5 map file failed.
    #[error("{path}: {message}")]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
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
