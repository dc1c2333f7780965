//! # capsimo-qsmodel — automatic model simplification and the quasi-static model
//!
//! This crate owns the step from a dynamic, possibly black-box plant to the
//! quasi-static (QS) model of the paper (Sections 2.3–2.4): it simulates a plant
//! through the [`capsimo_plant::Plant`] contract at gridded constant inputs until
//! equilibrium, records the static maps `f_ICE`, `f_EM1`, `f_trn`, `f_EM2` with
//! their operating regions, and evaluates the QS model of eqs. (3)–(4) on them.
#![warn(missing_docs)]
