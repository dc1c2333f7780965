//! The crate's one error type.

/// Everything that can go wrong when setting up or solving a DP problem.
///
/// Every variant carries the data needed to act on it (which dimension, which
/// stage, how many bytes).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DpError {
    /// A state-grid dimension is malformed (too few points, non-finite or
    /// reversed bounds).
    #[error("invalid grid dimension `{dim}`: {reason}")]
    InvalidGrid {
        /// Name of the offending dimension.
        dim: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A solver setting is out of range.
    #[error("invalid solver setting `{setting}`: {reason}")]
    InvalidSettings {
        /// Name of the builder setting.
        setting: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The problem is inconsistent with its own state space or with the chosen
    /// solver settings (wrong number of values in a transition, an initial
    /// state outside the grid, a terminal cost that is not finite, ...).
    #[error("invalid problem: {reason}")]
    InvalidProblem {
        /// What is wrong.
        reason: String,
    },
    /// Solving would need more memory than the configured limit. Nothing has
    /// been allocated when this is returned.
    #[error(
        "DP grid too large: {grid} needs about {} MiB, the limit is {} MiB \
         (raise it with SolverBuilder::memory_limit_bytes or use a coarser grid)",
        estimate_bytes / (1 << 20),
        limit_bytes / (1 << 20)
    )]
    MemoryLimit {
        /// Human-readable description of the grid sizes.
        grid: String,
        /// Estimated bytes the solver would allocate.
        estimate_bytes: u64,
        /// The configured limit in bytes.
        limit_bytes: u64,
    },
    /// No feasible trajectory exists (at least on the grid) from the given
    /// initial state; `reason` names the constraint when it is known.
    #[error("problem infeasible at stage {stage}: {reason}")]
    Infeasible {
        /// Stage at which infeasibility was detected (0 = initial state).
        stage: usize,
        /// Which kind of constraint cannot be met (for callers that explain it
        /// in their own terms).
        constraint: Infeasibility,
        /// Which constraint cannot be met, in words.
        reason: String,
    },
    /// The rayon thread pool could not be built.
    #[error("cannot build the thread pool: {0}")]
    ThreadPool(String),
    /// The observer asked to stop ([`crate::Observer::should_stop`]) after
    /// the backward pass finished `done` of `total` stages.
    #[error("stopped after {done} of {total} stages of the backward pass")]
    Stopped {
        /// Stages finished.
        done: usize,
        /// Stages in all.
        total: usize,
    },
}

/// The kind of constraint behind [`DpError::Infeasible`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Infeasibility {
    /// The final-state window cannot be reached (from any grid state at that
    /// stage, or from the initial state).
    FinalSet,
    /// No control is admissible at a state of the forward pass.
    NoAdmissibleControl,
    /// Every trajectory meets the penalty (penalty boundary: a constraint or
    /// the final window is violated).
    Penalty,
}
