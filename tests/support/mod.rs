//! Helpers shared by the root crate's integration tests.

use capsimo::results::CaseResult;

/// What a case's solve determines, printed (every f64 round-trips):
/// everything but the wall times, the label of a shared pass and the
/// baseline ratio (another study, another baseline).
pub fn solved(c: &CaseResult) -> String {
    let c = CaseResult {
        normalized: 0.0,
        dp_wall_s: 0.0,
        dp_evaluations_per_s: 0.0,
        dp_backward_from: None,
        ..c.clone()
    };
    format!("{c:?}")
}
