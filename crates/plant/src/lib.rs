//! # capsimo-plant — the black-box plant contract and the driving cycles
//!
//! This crate owns everything on the plant's side of capsimo's pipeline: the
//! step interface through which the tool drives a dynamic vehicle model without
//! seeing inside it ([`Plant`], [`PlantFactory`], paper Section 2.2), the
//! driving cycles that form the reference `r(t) = [v_dem, slope]`
//! ([`cycle::Cycle`], paper eq. 1), and the built-in reference plants. It knows
//! nothing about maps or dynamic programming.
//!
//! ## A tour
//! A plant is stepped like an FMI co-simulation slave:
//! ```
//! use capsimo_plant::{Enables, InitialState, Plant, PlantInputs};
//! fn run(plant: &mut dyn Plant) -> Result<f64, capsimo_plant::PlantError> {
//!     plant.reset(&InitialState { soc: 0.5, coolant_temp_c: 90.0, v_veh_mps: 0.0 })?;
//!     let inputs = PlantInputs { v_dem_mps: 10.0, enables: Enables::ALL, ..Default::default() };
//!     plant.set_inputs(&inputs)?;
//!     for _ in 0..100 {
//!         plant.advance(0.1)?; // seconds
//!     }
//!     Ok(plant.observe().v_veh_mps)
//! }
//! ```
//! The built-in reference plants ([`reference`](mod@reference): a combined and a mild
//! parallel HEV from `plants/*.toml`) implement the contract with an adaptive
//! Dormand–Prince integrator ([`ode`]); [`simulate::simulate_cycle`] drives any
//! plant over a cycle with its own controller to get the demand.
//!
//! All quantities are SI (m/s, N, N·m, rad/s, kg, s, W); coolant temperature
//! is in °C and says so in its name.
#![doc = include_str!("../README.md")]

pub mod contract;
pub mod cycle;
pub mod error;
pub mod faulty;
pub mod guard;
pub mod ode;
pub mod ratings;
pub mod reference;
pub mod simulate;
pub mod topology;

pub use contract::{
    BATTERY_POWER_FIELD, BatteryFacts, ENGINE_OUT_FIELDS, Enables, InitialState, Observation,
    Plant, PlantFactory, PlantInfo, PlantInputs, Species, SplitCommand, check_initial_state,
    check_inputs, check_observation,
};
pub use cycle::{Cycle, CycleError};
pub use error::{FileProblem, PlantError};
pub use guard::{GuardedFactory, StopFlag};
pub use ratings::{Rating, Ratings};
pub use reference::{PlantKind, PlantParams, ReferencePlant, ReferencePlantFactory};
pub use simulate::{
    CycleRun, SimulateOptions, drive_cycle, fuel_l_per_100km, fuel_litres, simulate_cycle,
};
pub use topology::{Parts, Topology};
