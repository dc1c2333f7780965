//! `capsimo check`: sizes, memory and time of a study's DPs before any
//! simulation, and the memory check every run makes first.

use capsimo_hev::{DpEstimate, estimate};

use crate::error::Error;
use crate::plants::plant_factory;
use crate::study::Study;

/// What `capsimo check` reports: sizes, memory and a time estimate of the DP
/// per case (on the longest cycle a case runs on), without generating maps. JSON object with `dp_states`,
/// `dp_stages`, `dp_memory_bytes`, `dp_memory_limit_bytes`, `dp_evaluations`,
/// `dp_seconds_estimate`, `samples`, `cases`, `plants`.
pub fn estimate_study(study: &Study) -> Result<serde_json::Value, Error> {
    let f = &study.file;
    let mut gears = 0u8;
    let mut has_em2 = false;
    for plant in &f.plants {
        let Some(path) = study.plant_path(plant) else {
            continue;
        };
        let info = plant_factory(&path)?.create()?.info();
        gears = gears.max(info.gears);
        has_em2 |= info.parts.em2;
    }
    // Sized for the longest cycle a case runs on.
    let samples = crate::cycles::StudyCycles::load(study)?.longest_intervals();
    let e = check_memory(study, samples, gears, has_em2)?;
    Ok(serde_json::json!({
        "study": f.name,
        "plants": f.plants.len(),
        "cases": f.cases.len(),
        "samples": samples,
        "dp_states": e.states,
        "dp_stages": e.stages,
        "dp_memory_bytes": e.memory.bytes,
        "dp_memory_limit_bytes": f.dp.memory_limit_bytes(),
        "dp_evaluations": e.evaluations,
        "dp_seconds_estimate": e.seconds,
    }))
}

/// The DP estimate of one case of `study` for plants of up to `gears`
/// forward gears, refused with [`capsimo_dp::DpError::MemoryLimit`] when it
/// exceeds `dp.memory_limit_gib`.
pub fn check_memory(
    study: &Study,
    samples: usize,
    gears: u8,
    has_em2: bool,
) -> Result<DpEstimate, Error> {
    let d = &study.file.dp;
    let e = estimate(d, gears, has_em2, samples)?;
    let limit = d.memory_limit_bytes();
    if e.memory.bytes > limit {
        return Err(Error::Dp(capsimo_dp::DpError::MemoryLimit {
            grid: format!(
                "{} (dp.memory_limit_gib = {})",
                e.memory.grid, d.memory_limit_gib
            ),
            estimate_bytes: e.memory.bytes,
            limit_bytes: limit,
        }));
    }
    Ok(e)
}
