//! # capsimo — the optimal fuel-saving potential of a hybrid powertrain concept
//!
//! The root crate runs the whole study for Rust users, the CLI and Python: a
//! dynamic (possibly black-box) plant is simulated over a driving cycle to get
//! the demand, simulated at gridded constant inputs until equilibrium to build
//! a quasi-static model of maps, and dynamic programming over the cycle finds
//! the fuel-optimal torque split, which is replayed in the dynamic plant.
//! Data flows one way:
//! plant → demand and maps → QS model → DP → results.
//!
//! The stages live in their own crates, re-exported here: [`plant`]
//! (contract, cycles, reference plants), [`fmu`] (FMU plants),
//! [`qsmodel`] (map generation and the QS model), [`dp`] (the generic DP
//! solver) and [`hev`] (the HEV problem for the DP).
//!
//! ```no_run
//! use capsimo::{QuietRun, RunOptions, Study, run_study};
//! # fn main() -> Result<(), capsimo::Error> {
//! let study = Study::load("studies/table1.toml".as_ref())?;
//! let results = run_study(&study, &RunOptions::default(), &QuietRun)?;
//! println!("{}", capsimo::results::report::table1(&results));
//! capsimo::results::write_hdf5(&results, "table1.h5".as_ref())?;
//! let back = capsimo::results::read_hdf5("table1.h5".as_ref())?; // the same StudyResults
//! assert_eq!(back.cases.len(), results.cases.len());
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub use capsimo_dp as dp;
pub use capsimo_fmu as fmu;
pub use capsimo_hev as hev;
pub use capsimo_plant as plant;
pub use capsimo_qsmodel as qsmodel;

mod assess;
mod cache;
mod check;
mod cycles;
mod demand;
pub mod error;
mod observer;
mod plants;
pub mod results;
mod run;
mod solve;
pub mod study;
pub mod verify;

pub use assess::{cost_basis, performance_spec};
pub use cache::{CachedMaps, MapCache};
pub use check::{check_memory, estimate_study};
pub use demand::simulate_demand;
pub use error::{CaseError, Error, FileProblem, InfeasibleHint, StudyError};
pub use observer::{QuietRun, RunObserver};
pub use plants::{FileResolver, PlantResolver, PlantSource, guarded_plant_factory, plant_factory};
pub use results::{CaseResult, DemandRun, PlantResults, Replay, ReplayTrace, StudyResults};
pub use run::{RunOptions, run_study, run_study_with};
pub use study::Study;
