//! Normalisation per cycle: each case's fuel relative to its baseline's on
//! the same cycle (docs/studies.md, "Normalisation").
//!
//! The rule, for a case on cycle C: the case's own `baseline` if it names
//! one; else the study's baseline (`baseline`, default the first plant's
//! first case) when that case is on C; else the baseline plant's first case
//! on C. A case whose baseline did not run (it failed, or its plant missed a
//! requirement) is NaN, and the report says why.

use super::CaseResult;
use crate::study::Study;

/// The (plant, case) indices case `case` (index) of any plant is normalised
/// to, given the cycle name of every case of the study (`case_cycles`, in
/// study order). Invalid baselines were refused with the study.
pub fn baseline_of(study: &Study, case_cycles: &[String], case: usize) -> (usize, usize) {
    if let Ok(Some(own)) = study.case_baseline(case) {
        return own;
    }
    let (bp, bc) = study.baseline().unwrap_or((0, 0));
    let on = |k: usize| case_cycles.get(k) == case_cycles.get(case);
    if on(bc) {
        return (bp, bc);
    }
    // The case itself is on its cycle: a first one always exists.
    let first = (0..case_cycles.len()).find(|&k| on(k)).unwrap_or(case);
    (bp, first)
}

/// The ("plant", "case") names case `c` is normalised to.
pub fn baseline_names(
    study: &Study,
    case_cycles: &[String],
    c: &CaseResult,
) -> Option<(String, String)> {
    let f = &study.file;
    let k = f.cases.iter().position(|k| k.name == c.case)?;
    let (bp, bc) = baseline_of(study, case_cycles, k);
    Some((f.plants[bp].name.clone(), f.cases[bc].name.clone()))
}

/// Sets every case's `normalized`: its fuel / its baseline's ([`baseline_of`];
/// NaN when the baseline did not run).
pub fn normalise(study: &Study, case_cycles: &[String], cases: &mut [CaseResult]) {
    let fuel: Vec<Option<f64>> = cases
        .iter()
        .map(|c| {
            let (plant, case) = baseline_names(study, case_cycles, c)?;
            cases
                .iter()
                .find(|b| b.plant == plant && b.case == case)
                .map(|b| b.fuel_g)
        })
        .collect();
    for (c, base) in cases.iter_mut().zip(fuel) {
        c.normalized = c.fuel_g / base.unwrap_or(f64::NAN);
    }
}
