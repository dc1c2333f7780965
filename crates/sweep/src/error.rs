//! The sweep's error: the pipeline's own ([`capsimo::Error`]) or a sweep
//! value that the study or a plant file refuses.

use std::path::{Path, PathBuf};

use capsimo::{Error, StudyError};

/// Anything that can stop a sweep (a failing variant does not: it is
/// recorded with its error).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The study, a plant, the pipeline or an output file failed.
    #[error(transparent)]
    Run(#[from] Error),
    /// A sweep value that the study or a plant file refuses: the sweep key,
    /// the value, and the file's own error.
    #[error("{}: {key} = {value}: {cause}", study.display())]
    Value {
        /// The study file.
        study: PathBuf,
        /// The sweep key (`sweep."PLANT.section.key"`); several,
        /// comma-separated, when the variant's combination is refused.
        key: String,
        /// The value (values).
        value: String,
        /// Why the study or the plant file refuses it (part of the message).
        cause: Box<SweepError>,
    },
}

impl From<StudyError> for SweepError {
    fn from(e: StudyError) -> Self {
        SweepError::Run(Error::from(e))
    }
}

impl SweepError {
    /// An output file (or folder) failed.
    pub fn output(path: &Path, message: impl Into<String>) -> Self {
        SweepError::Run(Error::output(path, message))
    }

    /// Whether the sweep was stopped on request.
    pub fn is_interrupted(&self) -> bool {
        matches!(self, SweepError::Run(Error::Interrupted { .. }))
    }
}
