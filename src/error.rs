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
}

impl Error {
    /// Shorthand for [`Error::Study`].
    pub fn study(path: &Path, message: impl Into<String>) -> Self {
        Error::Study { path: path.to_path_buf(), message: message.into() }
    }
}
