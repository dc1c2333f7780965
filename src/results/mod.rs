//! What a study produces, in one set of types whether it was just run or
//! read back from a results file ([`read_hdf5`]): the per-plant demand and
//! maps, the per-case optimum and its replay. Written by [`write_hdf5`],
//! reported by [`report`].
//!
//! # HDF5 layout
//! Every dataset has a `units` attribute; the file is written to a temporary
//! file beside the target and renamed into place, so an error never leaves a
//! partial file.
//! ```text
//! /                          attrs format = "capsimo-results", format_version = 2,
//!                                  capsimo_version, study_name, study_toml, wall_s [s]
//! /cycles/<cycle>            every cycle of the study, by name: attrs name, order (0 the
//!                                  study's `cycle`, then as cases name them), cases (the
//!                                  case names on it, one per line); t [s], v_dem [m/s],
//!                                  grade [1]   (resampled at step_s)
//! /plants/<plant>            attrs file, gears, has_em1, has_em2, has_battery, stop_start, mass_kg [kg], fuel_density [kg/m^3],
//!                                  engine_kw [kW], engine_displacement_l [L], em1_kw [kW],
//!                                  em2_kw [kW] (ratings the plant tells), plug_in,
//!                                  reports_battery_power (the optional output, W),
//!                                  fuel_lhv [J/kg], split_commands, maps_wall_s [s],
//!                                  maps_cached, maps_file
//!   demand/<cycle>/          per cycle its cases use: attrs own_controller_fuel_g [g],
//!                                  max_speed_error_kmh [km/h];
//!                            t [s], v_veh [m/s], f_veh [N]     (forward simulation, per sample)
//!                            v_interval [m/s], f_interval [N]  (the QS demand, per interval)
//!   maps/                    the map set (layout of capsimo-qsmodel's map files)
//! /cases/<plant>/<case>      attrs cycle (its cycle's name), t0_c [degC], fuel_g [g], fuel_l_per_100km [L/100km],
//!                                  normalized [1], soc_final [1], engine_starts, gear_shifts,
//!                                  cost, dp_wall_s [s], dp_memory_bytes [B],
//!                                  dp_evaluations_per_s [1/s], dp_backward_from (the
//!                                  case whose value function was reused; absent if none),
//!                                  verify_fuel_g [g], verify_discrepancy_pct [%],
//!                                  verify_soc_final [1], verify_split_forced,
//!                                  verify_max_speed_error_kmh [km/h],
//!                                  verify_fuel_soc_corrected_g [g], verify_corrected_discrepancy_pct [%],
//!                                  soc_value_g [g] (marginal fuel value of one unit of soc)
//!                            t [s], v_veh [m/s], f_veh [N], soc [1] (N+1), coolant_temp [degC] (N+1),
//!                            gear [1], engine_on [1], tau_ice [N*m], tau_em1 [N*m], tau_s [N*m],
//!                            omega_s [rad/s], f_em2 [N], f_trn [N], f_brk [N], fuel_flow [kg/s]
//!     verify/                the dynamic replay at each sample time (N+1):
//!                            soc [1], coolant_temp [degC], fuel [g] (cumulative), v_veh [m/s]
//! /assessments/<plant>       (with [performance], [requirements] or [cost]) attrs
//!                                  performance_wall_s [s], meets_requirements, missed, evaluated;
//!                                  subgroups ratings, performance, performance_errors,
//!                                  component_cost [USD] (one attribute per key, unit in its name)
//! /cost                      (with [cost]) attrs preset, dollar_year, source, every coefficient
//! /failures/<i>              (only when something failed) attrs plant, case ("" when the
//!                                  whole plant failed), stage, message; in study order
//! ```
//! Format version 1 (before cases had cycles) had one `/cycle` group, each
//! plant's `demand/` series directly in it with `own_controller_fuel_g` and
//! `demand_max_speed_error_kmh` on the plant, and no case `cycle`: it is
//! still read, every case on that cycle. Attributes added after format
//! version 1 was first written (`fuel_lhv`,
//! `split_commands`, `demand_max_speed_error_kmh`, `dp_evaluations_per_s`,
//! `verify_max_speed_error_kmh`) read as NaN or false from older files.

use std::path::PathBuf;

use capsimo_hev::{Demand, PowertrainTrajectory};
use capsimo_plant::{Cycle, PlantInfo};
use capsimo_qsmodel::MapSet;

use crate::study::Study;

mod assessment;
mod baseline;
mod metrics;
mod read;
pub mod report;
mod summary;
mod write;

pub use assessment::{CaseTco, CostBasis, PlantAssessment};
pub(crate) use baseline::normalise;
pub use capsimo_files::h5::Verify;
pub use metrics::{MetricBasis, Metrics};
pub use read::{read_hdf5, read_hdf5_with};
pub use summary::{CaseSummary, DemandSummary, PlantSummary, ReplaySummary, StudySummary};
pub use write::{check_output, write_hdf5};

/// Value of the root `format` attribute.
pub const FORMAT: &str = "capsimo-results";
/// Value of the root `format_version` attribute.
pub const FORMAT_VERSION: u32 = 2;

/// Everything a study run produces (or a results file holds).
#[derive(Clone, Debug)]
pub struct StudyResults {
    /// The study as run.
    pub study: Study,
    /// Every cycle of the study resampled at its step, each once: the
    /// study's `cycle` first ([`StudyResults::cycle`]), then each other
    /// cycle a case names, in case order. Names are unique.
    pub cycles: Vec<Cycle>,
    /// The cycle name of each of the study's cases, in study order.
    pub case_cycles: Vec<String>,
    /// Per plant (study order): name, facts, demand, maps and where the maps
    /// came from.
    pub plants: Vec<PlantResults>,
    /// Per (plant, case) that succeeded, in study order (plant-major).
    pub cases: Vec<CaseResult>,
    /// The plants and cases that failed while the others went on, in study
    /// order (empty when everything succeeded, or with
    /// [`crate::RunOptions::strict`]).
    pub failures: Vec<Failure>,
    /// Per plant the study assessed (`[performance]`, `[requirements]`,
    /// `[cost]`), in study order, including plants that missed a
    /// requirement or failed later; empty when the study asks for none.
    pub assessments: Vec<PlantAssessment>,
    /// The pricing of the component costs (`None` without `[cost]`).
    pub cost_basis: Option<CostBasis>,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Version of the capsimo that ran the study.
    pub capsimo_version: String,
}

impl StudyResults {
    /// The study's own cycle (its `cycle` key), resampled: the cycle of
    /// every case that names none.
    pub fn cycle(&self) -> &Cycle {
        &self.cycles[0]
    }

    /// The cycle named `name` (a [`CaseResult::cycle`]), if the study has it.
    pub fn cycle_named(&self, name: &str) -> Option<&Cycle> {
        self.cycles.iter().find(|c| c.name() == name)
    }

    /// The result of one (plant, case), if present.
    pub fn case(&self, plant: &str, case: &str) -> Option<&CaseResult> {
        self.cases
            .iter()
            .find(|c| c.plant == plant && c.case == case)
    }

    /// The results of one plant, if present.
    pub fn plant(&self, name: &str) -> Option<&PlantResults> {
        self.plants.iter().find(|p| p.name == name)
    }

    /// The failure of one (plant, case), or of its whole plant, if it failed.
    pub fn failure(&self, plant: &str, case: &str) -> Option<&Failure> {
        self.failures
            .iter()
            .find(|f| f.plant == plant && f.case.as_deref().is_none_or(|c| c == case))
    }

    /// The baseline (plant, case) names when the study's baseline failed,
    /// so that none of the cases normalised to it could be (their
    /// `normalized` is NaN).
    pub fn baseline_failed(&self) -> Option<(&str, &str)> {
        let f = &self.study.file;
        let (bp, bc) = self.study.baseline().ok()?;
        let (plant, case) = (f.plants[bp].name.as_str(), f.cases[bc].name.as_str());
        self.failure(plant, case).map(|_| (plant, case))
    }

    /// The baseline ("plant", "case") case `c` is normalised to: the rule
    /// of docs/studies.md, "Normalisation" (per cycle).
    pub fn baseline_of(&self, c: &CaseResult) -> Option<(String, String)> {
        baseline::baseline_names(&self.study, &self.case_cycles, c)
    }

    /// The baselines that did not run (failed, or their plant missed a
    /// requirement), each with the cases normalised to it (whose
    /// `normalized` is NaN), in study order.
    pub fn missing_baselines(&self) -> Vec<((String, String), Vec<&CaseResult>)> {
        let mut out: Vec<((String, String), Vec<&CaseResult>)> = Vec::new();
        for c in &self.cases {
            let Some(b) = self.baseline_of(c) else {
                continue;
            };
            if self.case(&b.0, &b.1).is_some() {
                continue;
            }
            match out.iter_mut().find(|(x, _)| *x == b) {
                Some((_, cases)) => cases.push(c),
                None => out.push((b, vec![c])),
            }
        }
        out
    }

    /// Whether the cases run on more than one cycle.
    pub fn several_cycles(&self) -> bool {
        self.case_cycles.iter().any(|c| *c != self.case_cycles[0])
    }

    /// The names of [`StudyResults::cycles`], in order.
    pub fn cycle_names(&self) -> Vec<String> {
        self.cycles.iter().map(|c| c.name().to_string()).collect()
    }
}

/// A plant or case that failed while the rest of the study went on.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    /// Plant name.
    pub plant: String,
    /// Case name; `None` when the plant itself failed (its file, demand run,
    /// outputs or maps) and none of its cases ran.
    pub case: Option<String>,
    /// The stage that failed: `plant` (its file), `demand`, `criterion` (it
    /// lacks an output the criterion needs), `maps`, `dp` or `verify`.
    pub stage: String,
    /// The error, as the run reported it.
    pub message: String,
}

/// The per-plant part of the results.
#[derive(Clone, Debug)]
pub struct PlantResults {
    /// Name in the study.
    pub name: String,
    /// The plant's parameter file (empty for a plant object).
    pub file: PathBuf,
    /// Static facts.
    pub info: PlantInfo,
    /// Demand on each cycle its cases use, in the order of
    /// [`StudyResults::cycles`] (each names its cycle).
    pub demands: Vec<DemandRun>,
    /// The QS maps.
    pub maps: MapSet,
    /// Where the maps came from: the cache file path (empty when not cached).
    pub maps_file: PathBuf,
    /// Whether the maps were reused from the cache.
    pub maps_cached: bool,
    /// Map generation wall time, s (0 when cached).
    pub maps_wall_s: f64,
}

impl PlantResults {
    /// The demand on the cycle named `cycle`, if the plant ran it.
    pub fn demand(&self, cycle: &str) -> Option<&DemandRun> {
        self.demands.iter().find(|d| d.cycle == cycle)
    }
}

/// The demand of one plant on one cycle: its forward simulation with its
/// own controller.
#[derive(Clone, Debug, PartialEq)]
pub struct DemandRun {
    /// The cycle's name ([`Cycle::name`]).
    pub cycle: String,
    /// Per-interval demand for the QS model.
    pub demand: Demand,
    /// Vehicle speed at each cycle sample of the forward simulation, m/s.
    pub v_samples_mps: Vec<f64>,
    /// Traction force at each cycle sample, N.
    pub f_samples_n: Vec<f64>,
    /// Fuel of the plant's own controller on the cycle, g (from a hot start).
    pub own_controller_fuel_g: f64,
    /// Largest speed error of the forward simulation, km/h.
    pub max_speed_error_kmh: f64,
}

/// The result of one (plant, case).
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// Plant name.
    pub plant: String,
    /// Case name.
    pub case: String,
    /// The name of the case's cycle ([`Cycle::name`], one of
    /// [`StudyResults::cycles`]).
    pub cycle: String,
    /// Initial coolant temperature, °C.
    pub t0_c: f64,
    /// Optimal fuel, g.
    pub fuel_g: f64,
    /// Optimal fuel per distance, L/100 km.
    pub fuel_l_per_100km: f64,
    /// Fuel relative to the case's baseline on its cycle, 1 (NaN when it
    /// did not run, [`StudyResults::missing_baselines`]).
    pub normalized: f64,
    /// Final soc of the optimal trajectory, 1.
    pub soc_final: f64,
    /// Engine starts of the optimal trajectory.
    pub engine_starts: usize,
    /// Gear shifts of the optimal trajectory.
    pub gear_shifts: usize,
    /// Total DP cost (criterion eq. 6 + terminal).
    pub cost: f64,
    /// Marginal value of charge at the start, g of fuel per unit soc (see
    /// [`capsimo_hev::Optimum::soc_value_g`]). It prices the replay's soc
    /// difference in fuel.
    pub soc_value_g: f64,
    /// Every metric of the optimum, whatever the criterion optimised.
    pub metrics: Metrics,
    /// Replay of the optimal control in the dynamic plant.
    pub verify: Replay,
    /// DP wall time, s: the backward and forward pass, or only the forward
    /// pass when the value function came from another case
    /// ([`CaseResult::dp_backward_from`]).
    pub dp_wall_s: f64,
    /// The case of the same plant whose backward pass (value function) this
    /// case reused, its criterion needing the same one; `None` when it ran
    /// its own.
    pub dp_backward_from: Option<String>,
    /// DP memory estimate, bytes.
    pub dp_memory_bytes: u64,
    /// State-control evaluations per second of the backward pass, 1/s.
    pub dp_evaluations_per_s: f64,
    /// The optimal trajectory.
    pub trajectory: PowertrainTrajectory,
}

/// The outcome of a replay of the optimal control in the dynamic plant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replay {
    /// Fuel of the dynamic plant, g.
    pub fuel_g: f64,
    /// Engine-out NOx, HC and CO of the dynamic plant (`Species::ALL`
    /// order), g; 0 for a species it does not report.
    pub engine_out_g: [f64; 3],
    /// Final soc of the dynamic plant, 1.
    pub soc_final: f64,
    /// (dynamic − QS) / QS fuel, %.
    pub discrepancy_pct: f64,
    /// Dynamic − QS final soc, 1.
    pub soc_difference: f64,
    /// Dynamic fuel with its soc difference priced at the DP's marginal
    /// value of charge, g: `fuel_g − soc_value_g · soc_difference` (the fuel
    /// the replay would have used to end at the QS prediction's soc).
    pub fuel_soc_corrected_g: f64,
    /// (soc-corrected dynamic − QS) / QS fuel, %.
    pub corrected_discrepancy_pct: f64,
    /// Largest |v − v_dem| of the replay, km/h.
    pub max_speed_error_kmh: f64,
    /// Whether the torque split was forced (the plant takes split commands);
    /// otherwise only enables and gears were.
    pub split_forced: bool,
    /// The replay's metrics, measured as the optimum's are.
    pub metrics: Metrics,
    /// The dynamic plant at every sample time, N + 1 values like the optimal
    /// trajectory's soc (empty when not recorded).
    pub trace: ReplayTrace,
}

/// The replay's states at each sample time, for comparison with the QS
/// prediction sample by sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayTrace {
    /// State of charge, 1.
    pub soc: Vec<f64>,
    /// Coolant temperature, °C.
    pub coolant_temp_c: Vec<f64>,
    /// Fuel used since the start, g.
    pub fuel_g: Vec<f64>,
    /// Vehicle speed, m/s.
    pub v_veh_mps: Vec<f64>,
}

impl ReplayTrace {
    /// Names and units of the series, as results files and Python name them.
    pub const SERIES: [(&'static str, &'static str); 4] = [
        ("soc", "1"),
        ("coolant_temp", "degC"),
        ("fuel", "g"),
        ("v_veh", "m/s"),
    ];

    /// The series with their names and units (see [`Self::SERIES`]).
    pub fn series(&self) -> [(&'static str, &'static str, &[f64]); 4] {
        let [a, b, c, d] = Self::SERIES;
        [
            (a.0, a.1, &self.soc),
            (b.0, b.1, &self.coolant_temp_c),
            (c.0, c.1, &self.fuel_g),
            (d.0, d.1, &self.v_veh_mps),
        ]
    }

    /// The series by name, to fill (see [`Self::series`]).
    pub fn series_mut(&mut self) -> [(&'static str, &mut Vec<f64>); 4] {
        let n = Self::SERIES.map(|(name, _)| name);
        [
            (n[0], &mut self.soc),
            (n[1], &mut self.coolant_temp_c),
            (n[2], &mut self.fuel_g),
            (n[3], &mut self.v_veh_mps),
        ]
    }
}

impl Replay {
    /// Fills the comparison with the QS prediction (fuel g, final soc).
    /// `soc_value_g` is the marginal value of charge, g per unit soc (NaN:
    /// unknown, the corrected figures are NaN too).
    pub fn set_reference(&mut self, qs_fuel_g: f64, qs_soc_final: f64, soc_value_g: f64) {
        let pct = |fuel: f64| {
            if qs_fuel_g > 0.0 {
                (fuel - qs_fuel_g) / qs_fuel_g * 100.0
            } else {
                0.0
            }
        };
        self.discrepancy_pct = pct(self.fuel_g);
        self.soc_difference = self.soc_final - qs_soc_final;
        self.fuel_soc_corrected_g = self.fuel_g - soc_value_g * self.soc_difference;
        self.corrected_discrepancy_pct = pct(self.fuel_soc_corrected_g);
    }
}
