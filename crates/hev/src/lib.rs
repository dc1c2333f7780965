//! # capsimo-hev — the HEV energy-management problem for the DP
//!
//! The paper's optimisation problem (eqs. 5–10) on a quasi-static model, as a
//! [`capsimo_dp::Problem`]: which gear, engine state and torque split over a
//! driving cycle use the least fuel (criterion eq. 6) while sustaining charge
//! (eq. 7)? The crate knows maps and demands, not files: the study file's
//! `[criterion]` tables (study, plant, case) deserialise into
//! [`CriterionLayer`]s that [`Criterion::with`] applies in order, and `[dp]`
//! into [`DpSettings`].
//!
//! ## A tour
//! - [`Demand`]: what the wheels need per sample interval, built from the
//!   dynamic plant's forward simulation ([`Demand::from_run`]).
//! - [`HevProblem`]: states `x = [T, soc, γ, on]` — coolant temperature (°C)
//!   and state of charge as continuous DP dimensions, gear (0 = neutral … G)
//!   and engine on/off exact discrete ones. Each sample is a *switch* stage
//!   (`u_on ∈ {−1, 0, 1}`, `u_γ ∈ {−6, …, 2}`, cost `c3·|Δon| + c4·[Δγ ≠ 0]`,
//!   continuous states unchanged, so no interpolation error) and a *flow*
//!   stage (engine torque, EM2 force and — in series mode — shaft speed with
//!   gear and engine state fixed). The continuous controls are thus searched
//!   once per `(T, soc, γ', on')` instead of once per `(T, soc, γ, on, γ', on')`.
//!   Every option is an operating point of the one QS model
//!   ([`capsimo_qsmodel::QsModel`]), whose semantics (standstill, neutral and
//!   series mode, slipping clutch, dragged engine, EM1's regeneration bound)
//!   the module docs of [`capsimo_qsmodel::qs`] state.
//! - [`solver`], [`HevProblem::backward`] and [`HevProblem::optimum`]: the
//!   backward pass once per case, the optimum ([`Optimum`]: a
//!   [`PowertrainTrajectory`], the cost, the value of charge) per initial state.
//! - [`HevProblem::evaluate`]: the QS result of explicitly given controls
//!   (e.g. a rule-based strategy), with the DP's semantics.
//! - [`estimate`]: states, memory and time of a case's DP before any map exists.
//!
//! ```
//! use capsimo_hev::{Criterion, Demand, DpSettings, HevProblem, solver};
//! use capsimo_qsmodel::testing::AnalyticMaps;
//! let maps = AnalyticMaps { em2: true };
//! // Ten seconds of cruising at 10 m/s against 300 N.
//! let demand = Demand { v_mps: vec![10.0; 10], f_n: vec![300.0; 10], h_s: 1.0 };
//! let criterion = Criterion { final_soc_tolerance: 0.02, ..Criterion::default() };
//! let settings = DpSettings { soc_min: 0.4, soc_max: 0.6, soc_points: 21, coolant_points: 3, ..DpSettings::default() };
//! let problem = HevProblem::new(&maps, demand, criterion, settings)?;
//! let value = problem.backward(&solver(&settings)?, &mut capsimo_dp::NoObserver)?;
//! let optimum = problem.optimum(&value, 90.0)?;
//! assert_eq!(optimum.trajectory.len(), 10);
//! println!("{} g of fuel", optimum.trajectory.fuel_g(1.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//! All quantities are SI (m/s, N, N·m, rad/s, kg, s); coolant temperature in °C.
#![doc = include_str!("../README.md")]

mod criterion;
mod demand;
mod error;
mod options;
mod problem;
mod settings;
mod solve;
mod trajectory;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_topology;

pub use criterion::{Criterion, CriterionLayer, FinalSoc, StageWeights};
pub use demand::Demand;
pub use error::{HevError, InvalidSetting};
pub use problem::{FlowStage, HevProblem, state_space};
pub use settings::DpSettings;
pub use solve::{DpEstimate, EVALUATIONS_PER_SECOND, Optimum, estimate, solver};
pub use trajectory::PowertrainTrajectory;
