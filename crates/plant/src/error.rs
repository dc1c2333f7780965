//! The typed errors of the plant crate.

use std::path::PathBuf;

/// Everything that can go wrong with a plant, its parameters or a cycle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// An input (or initial state) outside what the contract allows.
    #[error("invalid plant input `{name}` = {value}: expected {expected}")]
    InvalidInput {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expected: String,
    },
    /// The plant was used before [`crate::Plant::reset`] or after a failure.
    #[error("plant used before reset (call reset after creating it or after an error)")]
    NotReset,
    /// The integration or the plant's internals failed at a time.
    #[error("plant step failed at t = {t_s:.3} s: {reason}")]
    StepFailed {
        /// Simulation time of the failure, s.
        t_s: f64,
        /// What happened.
        reason: String,
    },
    /// A plant returned an observation that breaks the contract.
    #[error("plant observation `{field}` = {value} at t = {t_s:.3} s: expected {expected}")]
    BadObservation {
        /// Simulation time, s.
        t_s: f64,
        /// Observation field.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expected: String,
    },
    /// A parameter file could not be read or is invalid.
    #[error("{path}: {message}")]
    Parameters {
        /// File the parameters came from.
        path: PathBuf,
        /// What is wrong, naming the key (and line where known).
        message: String,
    },
    /// A driving-cycle file or name is invalid.
    #[error(transparent)]
    Cycle(#[from] crate::cycle::CycleError),
    /// An external plant backend (FMU, Python) failed.
    #[error("{backend} plant: {message}")]
    Backend {
        /// Which kind of plant (e.g. "FMU model.fmu", "Python").
        backend: String,
        /// What failed.
        message: String,
    },
}

impl PlantError {
    /// Shorthand for [`PlantError::InvalidInput`].
    pub fn invalid_input(name: &'static str, value: f64, expected: &str) -> Self {
        PlantError::InvalidInput {
            name,
            value,
            expected: expected.to_string(),
        }
    }
}

/// A TOML error as `line L, column C: message` — the one rendering every
/// capsimo file (plant, FMU plant, study) uses, so that messages name the place.
pub fn toml_error_message(text: &str, error: &toml::de::Error) -> String {
    match error.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: {}", error.message().trim())
        }
        None => error.message().trim().to_string(),
    }
}
