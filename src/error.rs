//! The root crate's error: one enum wrapping each stage's error.

use std::path::{Path, PathBuf};

/// Anything that can stop a study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The study file is unreadable or invalid (the message names key and line).
    #[error("{path}: {message}")]
    Study {
        /// The study file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A plant, its parameters or a cycle failed.
    #[error(transparent)]
    Plant(#[from] capsimo_plant::PlantError),
    /// A driving cycle is invalid.
    #[error(transparent)]
    Cycle(#[from] capsimo_plant::CycleError),
    /// The DP solver failed (memory limit, no feasible solution, …).
    #[error(transparent)]
    Dp(#[from] capsimo_dp::DpError),
    /// Map generation or a map file failed.
    #[error(transparent)]
    Maps(#[from] capsimo_qsmodel::QsError),
    /// The DP of one (plant, case) failed.
    #[error("plant \"{plant}\", case \"{case}\": {error}{hint}")]
    Case {
        /// Plant name.
        plant: String,
        /// Case name.
        case: String,
        /// The solver's error.
        error: capsimo_dp::DpError,
        /// What it means for the study (sample, time, the keys to change);
        /// empty or starting with "; ".
        hint: String,
    },
    /// The plant cannot follow the cycle with its own controller.
    #[error(
        "plant \"{plant}\" cannot follow cycle {cycle}: at t = {t_s} s (sample {sample}) it drives {v_kmh:.1} km/h for a demanded {v_dem_kmh:.1} km/h, more than the {tolerance_kmh} km/h allowed (max_speed_error_kmh)"
    )]
    CannotFollow {
        /// Plant name.
        plant: String,
        /// Cycle name.
        cycle: String,
        /// Time of the largest error, s.
        t_s: f64,
        /// Its sample index.
        sample: usize,
        /// Demanded speed there, km/h.
        v_dem_kmh: f64,
        /// Actual speed there, km/h.
        v_kmh: f64,
        /// Allowed error, km/h.
        tolerance_kmh: f64,
    },
    /// Writing an output file failed (nothing partial is left behind).
    #[error("{path}: {message}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// An internal inconsistency (a bug): please report it.
    #[error("internal error: {message}")]
    Internal {
        /// What went wrong.
        message: String,
    },
}

impl Error {
    /// Shorthand for [`Error::Case`].
    pub fn case(plant: &str, case: &str, source: capsimo_dp::DpError, hint: String) -> Self {
        Error::Case {
            plant: plant.to_string(),
            case: case.to_string(),
            error: source,
            hint,
        }
    }

    /// Shorthand for [`Error::Study`].
    pub fn study(path: &Path, message: impl Into<String>) -> Self {
        Error::Study {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
