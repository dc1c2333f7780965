//! Errors of the HEV problem.

/// A setting outside its range: the key, the value as written and what was
/// expected. The study layer adds the file and the table.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key} = {value}: expected {expected}")]
pub struct InvalidSetting {
    /// The key (or keys, comma-separated) at fault, e.g. `soc_points`.
    pub key: String,
    /// The value as written.
    pub value: String,
    /// What was expected.
    pub expected: String,
}

impl InvalidSetting {
    /// The error for `key = value`, expecting `expected`.
    pub fn new(key: &str, value: impl ToString, expected: impl Into<String>) -> Self {
        InvalidSetting {
            key: key.to_string(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Anything that stops the optimisation of one case.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HevError {
    /// The DP solver failed (memory limit, infeasible, bad settings).
    #[error(transparent)]
    Dp(#[from] capsimo_dp::DpError),
    /// The optimal control of a sample does not decode into a QS point (a bug).
    #[error("the optimal control of sample {sample} does not decode (this is a bug)")]
    Undecodable {
        /// The sample (interval) index.
        sample: usize,
    },
}
