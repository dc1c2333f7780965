//! # capsimo-fmu-slave — the reference plant as an FMI 2.0 co-simulation slave
//!
//! Built as a `cdylib`, this crate is the binary inside the FMUs that
//! `capsimo export-fmu` writes (`binaries/linux64/capsimo_fmu_slave.so`). It
//! exports the fmi2 C API around a [`capsimo_plant::ReferencePlant`] whose
//! parameters it reads from `resources/plant.toml` (found through the
//! `fmuResourceLocation` URI of `fmi2Instantiate`); the GUID is a hash of that
//! text ([`vars::guid`]), so a changed parameter file is caught.
//!
//! The variables (names, value references, SI units) are in [`vars`]; the
//! exporter writes `modelDescription.xml` from the same table. Every entry
//! point catches panics and reports failures through the FMI logger and
//! `fmi2Error`; unsupported functions (FMU state, directional derivatives,
//! asynchronous steps) return `fmi2Error`.
//!
//! Initialisation: set the parameters `soc0` (1), `T0` (°C) and `v0` (m/s),
//! then `fmi2EnterInitializationMode` / `fmi2ExitInitializationMode` reset
//! the plant; inputs set afterwards are held over each `fmi2DoStep`.
#![doc = include_str!("../README.md")]

pub mod ffi;
mod slave;
pub mod vars;
