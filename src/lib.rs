//! # capsimo — the optimal fuel-saving potential of a hybrid powertrain concept
//!
//! The root crate ties the pipeline together for Rust users, the CLI and Python:
//! a dynamic (possibly black-box) plant is simulated over a driving cycle to get
//! the demand, simulated at gridded constant inputs until equilibrium to build a
//! quasi-static model of maps, and dynamic programming over the cycle finds the
//! fuel-optimal torque split. Data flows one way:
//! plant → demand and maps → QS model → DP → results.
//!
//! The stages live in their own crates, re-exported here:
//! [`plant`] (contract, cycles, reference plants), [`qsmodel`] (map generation
//! and the QS model), [`dp`] (the generic DP solver).
#![warn(missing_docs)]

pub use capsimo_dp as dp;
pub use capsimo_fmu as fmu;
pub use capsimo_plant as plant;
pub use capsimo_qsmodel as qsmodel;

pub mod error;
pub mod hev;
pub mod pipeline;
pub mod plots;
pub mod report;
pub mod results;
pub mod study;
pub mod verify;

pub use error::Error;
pub use study::Study;
