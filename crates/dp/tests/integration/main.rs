//! capsimo-dp's integration tests in one test binary: the problems they share
//! (`common`, the 4-D HEV of the benches, the DPM model of the example) and
//! the solver instantiated for them are compiled and linked once, not once
//! per file.

mod common;
#[path = "../../benches/support/hev4d.rs"]
mod hev4d;
#[path = "../../examples/dpm_parallel_hev/model.rs"]
mod model;

mod dpm_benchmark;
mod errors;
mod exact;
mod lq;
mod parallel;
mod rows;
