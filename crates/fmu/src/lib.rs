//! # capsimo-fmu — FMUs as capsimo plants, and the reference plant as an FMU
//!
//! In industry a non-transparent vehicle model usually comes as an FMU (the
//! FMI standard's zip of a compiled model and its `modelDescription.xml`).
//! This crate lets capsimo drive an **FMI 2.0 co-simulation** FMU through the
//! plant contract of [`capsimo_plant`] with no code from the user: a plant file
//! with `kind = "fmu"` names the `.fmu` and maps FMU variables to the
//! contract's inputs, initial values and observations, with unit scale
//! factors ([`schema`]). [`FmuPlantFactory`] loads the FMU once (one library
//! per FMU, shared by all instances) and creates one instance per worker —
//! or one at a time when the FMU says `canBeInstantiatedOnlyOncePerProcess`
//! ([`capsimo_plant::PlantFactory::max_instances`]).
//!
//! The other direction, [`export::export_fmu`], packs a reference plant
//! (`plants/*.toml`) with the `capsimo-fmu-slave` library into an FMU that any
//! FMI 2.0 host can simulate.
//!
//! ```no_run
//! use capsimo_fmu::FmuPlantFactory;
//! use capsimo_plant::{InitialState, PlantFactory, PlantInputs};
//! let factory = FmuPlantFactory::from_file("plants/example-fmu.toml".as_ref())?;
//! let mut plant = factory.create()?;
//! plant.reset(&InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 10.0 })?;
//! plant.set_inputs(&PlantInputs { v_dem_mps: 10.0, ..Default::default() })?;
//! plant.advance(1.0)?; // s
//! println!("{} m/s", plant.observe().v_veh_mps);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![doc = include_str!("../README.md")]

pub mod error;
pub mod export;
pub mod host;
pub mod loader;
pub mod md;
pub mod plant;
pub mod schema;
pub mod unzip;

pub use error::FmuError;
pub use plant::{FmuPlant, FmuPlantFactory};
pub use schema::peek_kind;
