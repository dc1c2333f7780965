//! Options of a generation run that are not part of the map configuration.

use serde::Serialize;

/// How each point is simulated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum Mode {
    /// Equilibrium detection, warm start, skipping beyond found bounds.
    Adaptive,
    /// Every grid point from a reset for a fixed horizon, no detection, no
    /// warm start, no skipping: the baseline the adaptive mode is measured
    /// against.
    FixedHorizon {
        /// Simulated time per point, s.
        horizon_s: f64,
    },
}

impl Mode {
    /// The mode as recorded in [`MapSetInfo::mode`](crate::maps::MapSetInfo::mode).
    pub(super) fn describe(self) -> String {
        match self {
            Mode::Adaptive => "adaptive".to_string(),
            Mode::FixedHorizon { horizon_s } => format!("fixed_horizon {horizon_s} s"),
        }
    }
}

/// Options of a generation run that are not part of the map configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneratorOptions {
    /// Adaptive (default) or fixed-horizon.
    pub mode: Mode,
    /// Worker threads (`None`: rayon's default, limited by the factory).
    pub threads: Option<usize>,
    /// Return [`QsError::Unsettled`](crate::error::QsError::Unsettled) for
    /// the first unsettled point instead of reporting it.
    pub fail_on_unsettled: bool,
}

impl Default for GeneratorOptions {
    fn default() -> Self {
        GeneratorOptions {
            mode: Mode::Adaptive,
            threads: None,
            fail_on_unsettled: false,
        }
    }
}
