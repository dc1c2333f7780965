//! # capsimo-qsmodel — automatic model simplification and the quasi-static model
//!
//! This crate owns the step from a dynamic, possibly black-box plant to the
//! quasi-static (QS) model of the paper (Sections 2.3–2.4): it simulates a plant
//! through the [`capsimo_plant::Plant`] contract at gridded constant inputs until
//! equilibrium, records the static maps `f_ICE`, `f_EM1`, `f_trn`, `f_EM2` with
//! their operating regions, and evaluates the QS model of eqs. (3)–(4) on them.
//!
//! ## A tour
//! - [`MapGrids`] is the configuration (grids, held states, tolerances; the
//!   `[maps]` table of a study file, every key defaulted).
//! - [`MapGenerator`] runs the sweeps in parallel, each worker owning a plant
//!   from the [`capsimo_plant::PlantFactory`]; [`EquilibriumDetector`] decides
//!   when a point has settled; a [`GenerationObserver`] sees the progress.
//! - The result is a [`MapSet`] of typed maps ([`IceMap`], [`Em1Map`],
//!   [`TrnMap`], [`Em2Map`], [`EngineOff`]) over the regular-grid [`Map3`],
//!   saved to and loaded from HDF5 ([`MapSet::save`], [`MapSet::load`]).
//! - [`QsModel`] composes them per eqs. (3)–(4) — the one quasi-static model,
//!   shared by the DP (`capsimo-hev`), explicit-control evaluation and any
//!   library user — over anything that implements [`PowertrainMaps`] (the
//!   generated [`MapSet`], or closed-form maps in tests).
//!
//! ```no_run
//! use capsimo_qsmodel::{GeneratorOptions, MapGenerator, MapGrids, NoObserver, QsControl, QsModel, QsState, SampleDemand};
//! # fn run(factory: &dyn capsimo_plant::PlantFactory) -> Result<(), capsimo_qsmodel::QsError> {
//! let generator = MapGenerator::new(factory, MapGrids::default(), GeneratorOptions::default())?;
//! let (maps, report) = generator.generate(&NoObserver)?;
//! println!("f_ICE: {} points, {} s simulated", report.ice.points, report.ice.simulated_s);
//! maps.save(std::path::Path::new("maps.h5"), Some(&report))?;
//! let qs = QsModel::new(&maps);
//! let r = qs.evaluate(
//!     &SampleDemand { v_mps: 15.0, f_veh_n: 400.0 },
//!     &QsState { coolant_temp_c: 90.0, soc: 0.5 },
//!     &QsControl { engine_on: true, gear: 4, tau_ice_nm: 60.0, ..Default::default() },
//! );
//! match r {
//!     Some(r) => println!("fuel {} kg/s, d soc/dt {} 1/s", r.fuel_kg_s, r.soc_rate_per_s),
//!     None => println!("infeasible"),
//! }
//! # Ok(()) }
//! ```
//! All quantities are SI (m/s, N, N·m, rad/s, kg, s); coolant temperature in °C.
#![doc = include_str!("../README.md")]

pub mod battery;
pub mod config;
pub mod detector;
pub mod error;
pub mod generate;
pub mod grid;
pub mod io;
pub mod maps;
pub mod powertrain;
pub mod qs;
pub mod testing;

/// Revision of the map generator's semantics (how points are simulated,
/// bounds found and lines started). Caches of generated maps key on it, so
/// maps made by an older generator are regenerated even when the file format
/// is unchanged.
pub const GENERATOR_REVISION: u32 = 4;

pub use config::{GridSpec, MapGrids};
pub use detector::{DetectorConfig, EquilibriumDetector, Verdict};
pub use error::QsError;
pub use generate::{
    GenerationObserver, GenerationReport, GeneratorOptions, MapGenerator, MapStats, Mode,
    NoObserver, PointRecord, PointStatus, SIGNALS, UnsettledPoint, watched,
};
pub use grid::{Axis, Map3, Table1};
pub use maps::{
    Em1Map, Em2Map, EngineOff, IceMap, IceOut, MapKind, MapMeta, MapSet, MapSetInfo, TrnMap, TrnOut,
};
pub use powertrain::{IcePoint, PowertrainMaps, absent};
pub use qs::{
    Em1Part, IcePart, OperatingPoint, QsControl, QsModel, QsResult, QsState, STANDSTILL_MPS,
    SampleDemand,
};
