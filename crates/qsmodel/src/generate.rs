//! The map generator: simulates a plant through the contract at gridded
//! constant inputs until equilibrium (paper Section 2.4).
//!
//! # How a map is made
//! A map is a set of *sweep lines*: the two condition inputs are fixed (e.g.
//! shaft speed and coolant temperature) and the load input (`tau_load` or
//! `F_load`) is swept. Each line
//! 1. resets a plant at the held states, runs a first point at zero load and
//!    records the measured key (`τ_s` or `F_veh`) there; a line of one
//!    electric machine alone (`f_EM1`, `f_EM2`) whose zero-load point fails
//!    (the machine cannot carry the road load by itself, e.g. EM2 above its
//!    battery-limited top speed) starts instead at the nearest load step,
//!    towards the side that helps, where the speed is held;
//! 2. sweeps *down* through the map's load nodes below that key, then *up*
//!    through the nodes above it, so that the demanded power changes
//!    gradually; every point starts from the previous equilibrium (the plant
//!    keeps running, only the inputs change), the load for the next node is
//!    predicted by the secant through the last two equilibria;
//! 3. stops a direction at the first infeasible point (speed not held, see
//!    [`FeasibilityConfig`](crate::config::FeasibilityConfig)) after
//!    bisecting the bound, or when the measured key stops following the load
//!    (a saturated limit: the brakes took over) — nodes beyond a found bound
//!    are never simulated;
//! 4. resamples its equilibria onto the regular load axis by 1-D linear
//!    interpolation (extrapolated beyond the bounds, where the mask says
//!    infeasible) and records the bounds.
//!
//! Lines run in parallel on a rayon pool; each worker owns a plant from the
//! [`PlantFactory`] (at most [`PlantFactory::max_instances`] of them).
//!
//! # Shaft speed, gears and the ICE drag
//! The contract has no shaft-speed input. The overall ratio `ω_s / v_veh`
//! of each gear is measured from the zero-load points of `f_trn`; a shaft
//! speed of `f_ICE`/`f_EM1` is then realised by holding the gear whose vehicle
//! speed `ω_s / ratio` is closest to `shaft_speed.v_pref_mps` (within
//! `v_min_mps..=v_max_mps`) and demanding that speed.
//!
//! With EM1 alone the unfuelled ICE is dragged, so the measured `τ_s` is
//! `τ_EM1 + τ_ICE,drag(ω_s, T)`. `f_EM1` is keyed by the machine's own torque
//! `τ_EM1 = τ_s − τ_ICE,drag`, with `τ_ICE,drag` the lower torque bound of
//! `f_ICE` (fuel cut) at the held temperature; so eq. 3
//! `τ_ICE + τ_EM1 = τ_s` holds with `τ_ICE = τ_ICE,drag` when the engine is
//! off in gear. Every observed `d soc/dt` contains the auxiliary drain:
//! `f_EM1` and `f_EM2` subtract the drain measured with all sources off at the
//! same soc, so that eq. 4's sum does not count it twice.

use std::time::Instant;

use capsimo_plant::{
    Enables, InitialState, Observation, Plant, PlantFactory, PlantInfo, PlantInputs,
};
use rayon::prelude::*;
use serde::Serialize;

use crate::config::MapGrids;
use crate::detector::{EquilibriumDetector, Verdict};
use crate::error::QsError;
use crate::grid::{Axis, Map3, Table1, interp_extrapolate_spanned};
use crate::maps::{Em1Map, Em2Map, EngineOff, IceMap, MapKind, MapSet, MapSetInfo, TrnMap};

/// Names of the watched signals, in the order of [`SignalScales::as_array`](crate::config::SignalScales::as_array).
pub const SIGNALS: [&str; 7] = [
    "v_veh",
    "omega_s",
    "tau_s",
    "f_veh",
    "fuel_flow",
    "dsoc_dt_natural",
    "dtemp_dt_natural",
];

/// How each point is simulated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum Mode {
    /// Equilibrium detection, warm start, skipping beyond found bounds.
    Adaptive,
    /// Every grid point from a reset for a fixed horizon, no detection, no
    /// warm start, no skipping: the baseline the adaptive mode is measured
    /// against.
    FixedHorizon {
        /// Simulated time per point, s.
        horizon_s: f64,
    },
}

/// Options of a generation run that are not part of the map configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneratorOptions {
    /// Adaptive (default) or fixed-horizon.
    pub mode: Mode,
    /// Worker threads (`None`: rayon's default, limited by the factory).
    pub threads: Option<usize>,
    /// Return [`QsError::Unsettled`] for the first unsettled point instead of
    /// reporting it.
    pub fail_on_unsettled: bool,
}

impl Default for GeneratorOptions {
    fn default() -> Self {
        GeneratorOptions {
            mode: Mode::Adaptive,
            threads: None,
            fail_on_unsettled: false,
        }
    }
}

/// Hooks called during generation (progress bars, logging). Every hook does
/// nothing by default; they are called from worker threads.
pub trait GenerationObserver: Sync {
    /// A map starts with `lines` sweep lines.
    fn map_started(&self, _map: MapKind, _lines: usize) {}
    /// A sweep line finished after simulating `points` points.
    fn line_done(&self, _map: MapKind, _points: usize) {}
    /// A map finished.
    fn map_done(&self, _map: MapKind, _stats: &MapStats) {}
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl GenerationObserver for NoObserver {}

/// Figures of one map's generation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MapStats {
    /// Simulated points (grid nodes tried plus bound refinements).
    pub points: usize,
    /// Points that settled inside the operating region.
    pub settled: usize,
    /// Points the plant could not hold.
    pub infeasible: usize,
    /// Points still moving at the time cap (not used in the map).
    pub unsettled: usize,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Sweep lines.
    pub lines: usize,
    /// Nodes of the saved map.
    pub nodes: usize,
    /// Nodes of the saved map inside the operating region.
    pub feasible_nodes: usize,
}

/// A point that never settled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnsettledPoint {
    /// Map name.
    pub map: &'static str,
    /// The grid point and load.
    pub point: String,
    /// First watched signal still moving at the cap.
    pub signal: &'static str,
}

/// Outcome of one simulated point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStatus {
    /// Settled inside the operating region.
    Settled,
    /// The plant could not hold the point.
    Infeasible,
    /// Still moving at the cap.
    Unsettled,
}

/// Record of one simulated point (for diagnostics and tests).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointRecord {
    /// Map name.
    pub map: &'static str,
    /// Index of the sweep line within its map.
    pub line: usize,
    /// Load input applied (`tau_load` N·m or `F_load` N).
    pub load: f64,
    /// Measured map key at the end (`τ_s`/`τ_EM1` N·m or `F_veh` N).
    pub key: f64,
    /// Outcome.
    pub status: PointStatus,
    /// Time from the input change to the end of the point, s.
    pub duration_s: f64,
    /// Watched signals at the end, see [`SIGNALS`].
    pub signals: [f64; 7],
}

/// Everything a generation run reports besides the maps.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GenerationReport {
    /// `f_ICE`.
    pub ice: MapStats,
    /// `f_EM1`.
    pub em1: MapStats,
    /// `f_trn`.
    pub trn: MapStats,
    /// `f_EM2` (zero for a plant without EM2).
    pub em2: MapStats,
    /// Engine-off curves.
    pub engine_off: MapStats,
    /// Points that never settled.
    pub unsettled: Vec<UnsettledPoint>,
    /// Every simulated point.
    #[serde(skip)]
    pub points: Vec<PointRecord>,
    /// Total simulated time, s.
    pub simulated_s_total: f64,
    /// Total wall time, s.
    pub wall_s: f64,
}

impl GenerationReport {
    /// The figures of one map.
    pub fn stats(&self, map: MapKind) -> &MapStats {
        match map {
            MapKind::Ice => &self.ice,
            MapKind::Em1 => &self.em1,
            MapKind::Trn => &self.trn,
            MapKind::Em2 => &self.em2,
            MapKind::EngineOff => &self.engine_off,
        }
    }

    fn stats_mut(&mut self, map: MapKind) -> &mut MapStats {
        match map {
            MapKind::Ice => &mut self.ice,
            MapKind::Em1 => &mut self.em1,
            MapKind::Trn => &mut self.trn,
            MapKind::Em2 => &mut self.em2,
            MapKind::EngineOff => &mut self.engine_off,
        }
    }
}

/// Which load input a line sweeps.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Load {
    /// `tau_load` on the shaft; key `τ_s − key_offset`.
    Shaft,
    /// `F_load` at the wheels; key `F_veh`.
    Wheel,
}

/// One sweep line.
#[derive(Clone, Debug)]
struct LineSpec {
    map: MapKind,
    index: usize,
    label: String,
    enables: Enables,
    gear: Option<u8>,
    v_dem: f64,
    soc: f64,
    temp_c: f64,
    load: Load,
    /// Subtracted from the measured `τ_s` to form the key (the ICE drag for f_EM1).
    key_offset: f64,
    /// Load-axis nodes (ascending); empty: only the zero-load point.
    nodes: Vec<f64>,
    /// A signal other than the key that must keep following the load
    /// (`τ_s` of `f_trn`: when it stops, the brakes took over).
    response: Option<usize>,
    /// `false`: skip the line (no gear realises the speed, no drag known).
    runnable: bool,
    /// The first point may move away from zero load when the plant cannot
    /// hold the speed there (see `Worker::first_point`): lines of one
    /// electric machine holding the speed alone (`f_EM1`, `f_EM2`), whose
    /// zero-load point fails where the machine cannot carry the road load
    /// (and, for EM1, the engine's drag) although smaller torques are within
    /// its reach. Not `f_trn`, whose zero-load failures are shaft speeds
    /// beyond the engine's (fuel cut), nor `f_ICE`.
    move_start: bool,
}

/// A simulated equilibrium (or failure).
#[derive(Clone, Copy, Debug)]
struct Point {
    load: f64,
    key: f64,
    status: PointStatus,
    signal: usize,
    duration_s: f64,
    signals: [f64; 7],
}

/// All points of one line.
#[derive(Clone, Debug)]
struct LineResult {
    spec_index: usize,
    points: Vec<Point>,
    simulated_s: f64,
    /// Worker wall time of the line, s.
    _wall_s: f64,
}

/// Builds the maps of a plant from nothing but the [`Plant`] contract.
pub struct MapGenerator<'a> {
    factory: &'a dyn PlantFactory,
    grids: MapGrids,
    options: GeneratorOptions,
    info: PlantInfo,
}

impl<'a> MapGenerator<'a> {
    /// A generator for the plants of `factory`, checking the configuration.
    pub fn new(
        factory: &'a dyn PlantFactory,
        grids: MapGrids,
        options: GeneratorOptions,
    ) -> Result<Self, QsError> {
        grids.validate()?;
        if let Mode::FixedHorizon { horizon_s } = options.mode
            && !(horizon_s > grids.detector.window_s)
        {
            return Err(QsError::Config {
                key: "mode.horizon_s".into(),
                message: format!(
                    "the fixed horizon ({horizon_s} s) must exceed the detector window"
                ),
            });
        }
        let info = factory.create()?.info();
        let (ice, em1) = (&grids.ice, &grids.em1);
        if em1.omega_s_rad_s.start < ice.omega_s_rad_s.start
            || em1.omega_s_rad_s.stop > ice.omega_s_rad_s.stop
        {
            return Err(QsError::Config {
                key: "em1.omega_s_rad_s".into(),
                message:
                    "must lie within ice.omega_s_rad_s (f_EM1 is keyed by the ICE drag from f_ICE)"
                        .into(),
            });
        }
        if grids.hold.temp_c < ice.temp_c.start || grids.hold.temp_c > ice.temp_c.stop {
            return Err(QsError::Config {
                key: "hold.temp_c".into(),
                message: "must lie within ice.temp_c (the ICE drag of f_EM1 is read there)".into(),
            });
        }
        Ok(MapGenerator {
            factory,
            grids,
            options,
            info,
        })
    }

    /// The plant's facts.
    pub fn plant_info(&self) -> &PlantInfo {
        &self.info
    }

    /// Generates every map: engine-off curves, `f_trn` (which also gives the
    /// gear ratios), `f_ICE`, `f_EM1` (keyed by the ICE drag) and `f_EM2`
    /// (skipped for a plant without EM2).
    pub fn generate(
        &self,
        observer: &dyn GenerationObserver,
    ) -> Result<(MapSet, GenerationReport), QsError> {
        let start = Instant::now();
        let threads = self
            .options
            .threads
            .unwrap_or_else(rayon::current_num_threads)
            .max(1);
        let threads = self
            .factory
            .max_instances()
            .map_or(threads, |m| threads.min(m.max(1)));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| QsError::ThreadPool(e.to_string()))?;
        let g = &self.grids;
        let mut report = GenerationReport::default();

        // Engine-off curves: all sources off, standing still, one point each.
        let off_t = g.engine_off.temp_c.axis("engine_off.temp_c")?;
        let off_soc = g.engine_off.soc.axis("engine_off.soc")?;
        let mut off_lines = Vec::new();
        for (i, t) in off_t.nodes().into_iter().enumerate() {
            off_lines.push(self.idle_line(
                i,
                t,
                g.hold.soc,
                format!("temp = {t} degC, soc = {}", g.hold.soc),
            ));
        }
        for (j, s) in off_soc.nodes().into_iter().enumerate() {
            off_lines.push(self.idle_line(
                off_t.len() + j,
                g.hold.temp_c,
                s,
                format!("temp = {} degC, soc = {s}", g.hold.temp_c),
            ));
        }
        let off = self.run_map(&pool, MapKind::EngineOff, &off_lines, observer, &mut report)?;
        let settled_or_nan = |r: &LineResult| {
            r.points
                .first()
                .filter(|p| p.status == PointStatus::Settled)
                .map_or([f64::NAN; 7], |p| p.signals)
        };
        let cooling: Vec<[f64; 2]> = off[..off_t.len()]
            .iter()
            .map(settled_or_nan)
            .map(|s| [s[6], s[5]])
            .collect();
        let aux_rows: Vec<[f64; 1]> = off[off_t.len()..]
            .iter()
            .map(|r| [settled_or_nan(r)[5]])
            .collect();
        let engine_off = EngineOff {
            cooling: Table1::new(off_t, cooling)?,
            aux: Table1::new(off_soc, aux_rows)?,
        };
        report.engine_off.nodes = off_t.len() + off_soc.len();

        // f_trn: every forward gear × speed, sweeping F_load.
        let gear_axis = Axis::new(1.0, 1.0, usize::from(self.info.gears.max(1)))?;
        let trn_v = g.trn.v_veh_mps.axis("trn.v_veh_mps")?;
        let trn_f = g.trn.f_trn_n.axis("trn.f_trn_n")?;
        let mut lines = Vec::new();
        for gi in 0..gear_axis.len() {
            let gear = (gi + 1) as u8;
            for v in trn_v.nodes() {
                lines.push(LineSpec {
                    map: MapKind::Trn,
                    index: lines.len(),
                    label: format!("gear = {gear}, v_veh = {v} m/s"),
                    enables: Enables::TRN_MAP,
                    gear: Some(gear),
                    v_dem: v,
                    soc: g.hold.soc,
                    temp_c: g.hold.temp_c,
                    load: Load::Wheel,
                    key_offset: 0.0,
                    nodes: trn_f.nodes(),
                    response: Some(2),
                    runnable: true,
                    move_start: false,
                });
            }
        }
        let trn_res = self.run_map(&pool, MapKind::Trn, &lines, observer, &mut report)?;
        let trn = TrnMap(assemble(
            [gear_axis, trn_v, trn_f],
            &lines,
            &trn_res,
            |s| [s[1], s[2]],
        )?);
        // Ratios ω_s / v per gear from the zero-load equilibria.
        let mut ratios = vec![f64::NAN; gear_axis.len()];
        for (gi, ratio) in ratios.iter_mut().enumerate() {
            let mut r: Vec<f64> = trn_res
                .iter()
                .filter(|l| lines[l.spec_index].gear == Some((gi + 1) as u8))
                .filter_map(|l| l.points.first())
                .filter(|p| p.status == PointStatus::Settled && p.signals[0] > 0.5)
                .map(|p| p.signals[1] / p.signals[0])
                .collect();
            r.sort_by(f64::total_cmp);
            if !r.is_empty() {
                *ratio = r[r.len() / 2];
            }
        }
        finish_stats(&mut report, MapKind::Trn, trn.map());

        // f_ICE: shaft speed × temperature, sweeping tau_load.
        let ice_w = g.ice.omega_s_rad_s.axis("ice.omega_s_rad_s")?;
        let ice_t = g.ice.temp_c.axis("ice.temp_c")?;
        let ice_tau = g.ice.tau_s_nm.axis("ice.tau_s_nm")?;
        let mut lines = Vec::new();
        for w in ice_w.nodes() {
            for t in ice_t.nodes() {
                lines.push(self.shaft_line(
                    MapKind::Ice,
                    lines.len(),
                    w,
                    t,
                    g.hold.soc,
                    0.0,
                    &ratios,
                    ice_tau.nodes(),
                ));
            }
        }
        let ice_res = self.run_map(&pool, MapKind::Ice, &lines, observer, &mut report)?;
        let ice = IceMap(assemble([ice_w, ice_t, ice_tau], &lines, &ice_res, |s| {
            [s[4], s[6], s[5]]
        })?);
        finish_stats(&mut report, MapKind::Ice, ice.map());

        // f_EM1: shaft speed × soc, sweeping tau_load, keyed by τ_s − drag.
        let em1_w = g.em1.omega_s_rad_s.axis("em1.omega_s_rad_s")?;
        let em1_soc = g.em1.soc.axis("em1.soc")?;
        let em1_tau = g.em1.tau_em1_nm.axis("em1.tau_em1_nm")?;
        let mut lines = Vec::new();
        for w in em1_w.nodes() {
            let drag = ice.torque_bounds(w, g.hold.temp_c).0;
            for s in em1_soc.nodes() {
                let mut l = self.shaft_line(
                    MapKind::Em1,
                    lines.len(),
                    w,
                    g.hold.temp_c,
                    s,
                    drag,
                    &ratios,
                    em1_tau.nodes(),
                );
                l.runnable &= drag.is_finite();
                lines.push(l);
            }
        }
        let em1_res = self.run_map(&pool, MapKind::Em1, &lines, observer, &mut report)?;
        let em1_socs: Vec<f64> = lines.iter().map(|l| l.soc).collect();
        let em1 = Em1Map(assemble_with(
            [em1_w, em1_soc, em1_tau],
            &lines,
            &em1_res,
            |li, s| [s[5] - engine_off.aux.eval(em1_socs[li])[0]],
        )?);
        finish_stats(&mut report, MapKind::Em1, em1.map());

        // f_EM2: speed × soc, sweeping F_load, neutral, brakes off.
        let em2 = if self.info.has_em2 {
            let em2_v = g.em2.v_veh_mps.axis("em2.v_veh_mps")?;
            let em2_soc = g.em2.soc.axis("em2.soc")?;
            let em2_f = g.em2.f_em2_n.axis("em2.f_em2_n")?;
            let mut lines = Vec::new();
            for v in em2_v.nodes() {
                for s in em2_soc.nodes() {
                    lines.push(LineSpec {
                        map: MapKind::Em2,
                        index: lines.len(),
                        label: format!("v_veh = {v} m/s, soc = {s}"),
                        enables: Enables::EM2_MAP,
                        gear: Some(0),
                        v_dem: v,
                        soc: s,
                        temp_c: g.hold.temp_c,
                        load: Load::Wheel,
                        key_offset: 0.0,
                        nodes: em2_f.nodes(),
                        response: None,
                        runnable: true,
                        move_start: true,
                    });
                }
            }
            let res = self.run_map(&pool, MapKind::Em2, &lines, observer, &mut report)?;
            let socs: Vec<f64> = lines.iter().map(|l| l.soc).collect();
            let map = Em2Map(assemble_with(
                [em2_v, em2_soc, em2_f],
                &lines,
                &res,
                |li, s| [s[5] - engine_off.aux.eval(socs[li])[0]],
            )?);
            finish_stats(&mut report, MapKind::Em2, map.map());
            Some(map)
        } else {
            None
        };

        report.simulated_s_total = MapKind::ALL
            .iter()
            .map(|&k| report.stats(k).simulated_s)
            .sum();
        report.wall_s = start.elapsed().as_secs_f64();
        let mode = match self.options.mode {
            Mode::Adaptive => "adaptive".to_string(),
            Mode::FixedHorizon { horizon_s } => format!("fixed_horizon {horizon_s} s"),
        };
        let info = MapSetInfo {
            plant_name: self.info.name.clone(),
            gears: self.info.gears,
            config_toml: self.grids.to_toml_string()?,
            mode,
            ratios_rad_per_m: ratios,
        };
        Ok((
            MapSet {
                ice,
                em1,
                trn,
                em2,
                engine_off,
                info,
            },
            report,
        ))
    }

    /// A standing-still point with every source off.
    fn idle_line(&self, index: usize, temp_c: f64, soc: f64, label: String) -> LineSpec {
        LineSpec {
            map: MapKind::EngineOff,
            index,
            label,
            enables: Enables {
                ice: false,
                em1: false,
                em2: false,
                brake: true,
            },
            gear: Some(0),
            v_dem: 0.0,
            soc,
            temp_c,
            load: Load::Wheel,
            key_offset: 0.0,
            nodes: Vec::new(),
            response: None,
            runnable: true,
            move_start: false,
        }
    }

    /// A line of `f_ICE` or `f_EM1` at shaft speed `omega`: the gear whose
    /// vehicle speed is closest to the preferred one.
    #[allow(clippy::too_many_arguments)]
    fn shaft_line(
        &self,
        map: MapKind,
        index: usize,
        omega: f64,
        temp_c: f64,
        soc: f64,
        key_offset: f64,
        ratios: &[f64],
        nodes: Vec<f64>,
    ) -> LineSpec {
        let s = &self.grids.shaft_speed;
        let choice = ratios
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite() && **r > 0.0)
            .map(|(i, r)| ((i + 1) as u8, omega / r))
            .filter(|(_, v)| (s.v_min_mps..=s.v_max_mps).contains(v))
            .min_by(|a, b| {
                (a.1 - s.v_pref_mps)
                    .abs()
                    .total_cmp(&(b.1 - s.v_pref_mps).abs())
            });
        let (gear, v) = choice.unwrap_or((1, 0.0));
        let second = if map == MapKind::Ice {
            format!("temp = {temp_c} degC")
        } else {
            format!("soc = {soc}")
        };
        LineSpec {
            map,
            index,
            label: format!("omega_s = {omega} rad/s, {second} (gear {gear}, v_dem = {v:.3} m/s)"),
            enables: if map == MapKind::Ice {
                Enables::ICE_MAP
            } else {
                Enables::EM1_MAP
            },
            gear: Some(gear),
            v_dem: v,
            soc,
            temp_c,
            load: Load::Shaft,
            key_offset,
            nodes,
            response: None,
            runnable: choice.is_some(),
            move_start: map == MapKind::Em1,
        }
    }

    /// Runs the lines of one map in parallel and books the figures.
    fn run_map(
        &self,
        pool: &rayon::ThreadPool,
        map: MapKind,
        lines: &[LineSpec],
        observer: &dyn GenerationObserver,
        report: &mut GenerationReport,
    ) -> Result<Vec<LineResult>, QsError> {
        let start = Instant::now();
        observer.map_started(map, lines.len());
        let results: Result<Vec<LineResult>, QsError> = pool.install(|| {
            lines
                .par_iter()
                .map_init(
                    || None::<Worker<'_>>,
                    |worker, spec| {
                        if worker.is_none() {
                            *worker = Some(Worker::new(
                                self.factory.create()?,
                                &self.grids,
                                self.options.mode,
                                map,
                            ));
                        }
                        let w = worker
                            .as_mut()
                            .ok_or_else(|| QsError::ThreadPool("no worker".into()))?;
                        let r = w.run_line(spec)?;
                        observer.line_done(map, r.points.len());
                        Ok(r)
                    },
                )
                .collect()
        });
        let results = results?;
        let cap = self.grids.detector.max_time_s;
        for r in &results {
            let spec = &lines[r.spec_index];
            for p in &r.points {
                if p.status == PointStatus::Unsettled {
                    let point = format!("{}, load = {:.4}", spec.label, p.load);
                    if self.options.fail_on_unsettled {
                        return Err(QsError::Unsettled {
                            map: map.name(),
                            point,
                            signal: SIGNALS[p.signal],
                            cap_s: cap,
                        });
                    }
                    report.unsettled.push(UnsettledPoint {
                        map: map.name(),
                        point,
                        signal: SIGNALS[p.signal],
                    });
                }
                report.points.push(PointRecord {
                    map: map.name(),
                    line: spec.index,
                    load: p.load,
                    key: p.key,
                    status: p.status,
                    duration_s: p.duration_s,
                    signals: p.signals,
                });
            }
        }
        let stats = report.stats_mut(map);
        stats.lines = lines.len();
        for r in &results {
            stats.points += r.points.len();
            stats.simulated_s += r.simulated_s;
            for p in &r.points {
                match p.status {
                    PointStatus::Settled => stats.settled += 1,
                    PointStatus::Infeasible => stats.infeasible += 1,
                    PointStatus::Unsettled => stats.unsettled += 1,
                }
            }
        }
        stats.wall_s = start.elapsed().as_secs_f64();
        observer.map_done(map, stats);
        Ok(results)
    }
}

/// Books the node counts of a finished map.
fn finish_stats<const N: usize>(report: &mut GenerationReport, map: MapKind, m: &Map3<N>) {
    let s = report.stats_mut(map);
    s.nodes = m.feasible().len();
    s.feasible_nodes = m.feasible().iter().filter(|f| **f).count();
}

/// Resamples the lines onto the regular load axis; `out` maps the watched
/// signals of an equilibrium to the map's outputs.
fn assemble<const N: usize>(
    axes: [Axis; 3],
    lines: &[LineSpec],
    results: &[LineResult],
    out: impl Fn(&[f64; 7]) -> [f64; N],
) -> Result<Map3<N>, QsError> {
    assemble_with(axes, lines, results, |_, s| out(s))
}

/// As [`assemble`], with the line index passed to `out`.
fn assemble_with<const N: usize>(
    axes: [Axis; 3],
    lines: &[LineSpec],
    results: &[LineResult],
    out: impl Fn(usize, &[f64; 7]) -> [f64; N],
) -> Result<Map3<N>, QsError> {
    let (nl, nz) = (axes[0].len() * axes[1].len(), axes[2].len());
    let mut values = vec![[f64::NAN; N]; nl * nz];
    let mut feasible = vec![false; nl * nz];
    let mut lower = vec![f64::NAN; nl];
    let mut upper = vec![f64::NAN; nl];
    let z = axes[2].nodes();
    let merge = 1e-6 * (axes[2].step().abs() + 1.0);
    for r in results {
        let li = lines[r.spec_index].index;
        let mut pts: Vec<(f64, [f64; N])> = r
            .points
            .iter()
            .filter(|p| p.status == PointStatus::Settled)
            .map(|p| (p.key, out(li, &p.signals)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.dedup_by(|b, a| (b.0 - a.0).abs() < merge);
        if pts.is_empty() {
            continue;
        }
        let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        lower[li] = xs[0];
        upper[li] = xs[xs.len() - 1];
        let tol = 1e-6 * axes[2].step();
        for o in 0..N {
            let ys: Vec<f64> = pts.iter().map(|p| p.1[o]).collect();
            for (k, &zk) in z.iter().enumerate() {
                values[li * nz + k][o] =
                    interp_extrapolate_spanned(&xs, &ys, zk, axes[2].step().abs());
            }
        }
        for (k, &zk) in z.iter().enumerate() {
            feasible[li * nz + k] = zk >= lower[li] - tol && zk <= upper[li] + tol;
        }
    }
    Map3::new(axes, values, feasible, lower, upper)
}

/// Whether the response signal of `spec` still follows the load from `prev`
/// to `p` (at least `1 − sat` of the slope seen before); always true for lines
/// whose key is the response.
///
/// Away from a zero key the slope of a smooth map changes little between
/// neighbouring nodes, so a drop by more than [`SLOPE_TOL`] means a limit
/// acted within the step; across a zero key (where a transmission's
/// efficiency makes a kink) only a drop below `1 − sat` counts.
fn follows(spec: &LineSpec, prev: &Point, p: &Point, resp_slope: Option<f64>, sat: f64) -> bool {
    match (spec.response, resp_slope) {
        (Some(r), Some(s)) if p.load != prev.load => {
            let actual = (p.signals[r] - prev.signals[r]) / (p.load - prev.load);
            let step = (p.key - prev.key).abs();
            let near_zero = p.key * prev.key <= 0.0 || p.key.abs().min(prev.key.abs()) < step;
            let tol = if near_zero { sat } else { SLOPE_TOL };
            actual * s.signum() >= (1.0 - tol) * s.abs()
        }
        _ => true,
    }
}

/// Largest relative drop of a response slope between neighbouring points
/// away from a zero key.
const SLOPE_TOL: f64 = 0.03;

/// Load steps a line's first point may move away from zero load when the
/// plant cannot hold the speed there (see `Worker::first_point`).
const START_STEPS: usize = 4;

/// The signals (see [`SIGNALS`]) whose settling matters for a map: its key,
/// its outputs and the vehicle speed. Others may keep moving (e.g. a plant
/// controller cycling the engine's start/stop only moves the coolant rate,
/// which `f_trn` does not record).
pub fn watched(map: MapKind) -> [bool; 7] {
    match map {
        MapKind::Ice => [true, true, true, false, true, true, true],
        MapKind::Em1 => [true, true, true, false, false, true, false],
        MapKind::Trn => [true, true, true, true, false, false, false],
        MapKind::Em2 => [true, false, false, true, false, true, false],
        MapKind::EngineOff => [true, false, false, false, false, true, true],
    }
}

/// A worker: one plant instance and its detector.
struct Worker<'g> {
    plant: Box<dyn Plant>,
    grids: &'g MapGrids,
    mode: Mode,
    detector: EquilibriumDetector,
    inputs: PlantInputs,
    obs: Observation,
    simulated_s: f64,
}

impl<'g> Worker<'g> {
    fn new(plant: Box<dyn Plant>, grids: &'g MapGrids, mode: Mode, map: MapKind) -> Self {
        let watched = watched(map);
        let scales: Vec<f64> = grids
            .scales
            .as_array()
            .iter()
            .zip(watched)
            .map(|(&s, w)| if w { s } else { f64::INFINITY })
            .collect();
        let detector = EquilibriumDetector::new(grids.detector, &scales);
        Worker {
            plant,
            grids,
            mode,
            detector,
            inputs: PlantInputs::default(),
            obs: Observation::default(),
            simulated_s: 0.0,
        }
    }

    fn point_label(spec: &LineSpec, load: f64) -> String {
        let unit = if spec.load == Load::Shaft {
            "tau_load = {load} N*m"
        } else {
            "F_load = {load} N"
        };
        format!(
            "{}, {}",
            spec.label,
            unit.replace("{load}", &format!("{load:.4}"))
        )
    }

    /// Resets the plant for a line.
    fn reset(&mut self, spec: &LineSpec) -> Result<(), QsError> {
        let init = InitialState {
            soc: spec.soc,
            coolant_temp_c: spec.temp_c,
            v_veh_mps: spec.v_dem,
        };
        self.plant.reset(&init).map_err(|source| QsError::PlantAt {
            map: spec.map.name(),
            point: spec.label.clone(),
            source,
        })?;
        self.inputs = PlantInputs {
            enables: spec.enables,
            gear_hold: spec.gear,
            v_dem_mps: spec.v_dem,
            ..PlantInputs::default()
        };
        self.obs = self.plant.observe();
        Ok(())
    }

    fn run_line(&mut self, spec: &LineSpec) -> Result<LineResult, QsError> {
        let start = Instant::now();
        let sim0 = self.simulated_s;
        let mut points = Vec::new();
        if spec.runnable {
            match self.mode {
                Mode::Adaptive => self.sweep_adaptive(spec, &mut points)?,
                Mode::FixedHorizon { horizon_s } => {
                    self.sweep_fixed(spec, horizon_s, &mut points)?
                }
            }
        } else {
            points.push(Point {
                load: 0.0,
                key: f64::NAN,
                status: PointStatus::Infeasible,
                signal: 0,
                duration_s: 0.0,
                signals: [f64::NAN; 7],
            });
        }
        Ok(LineResult {
            spec_index: spec.index,
            points,
            simulated_s: self.simulated_s - sim0,
            _wall_s: start.elapsed().as_secs_f64(),
        })
    }

    fn sweep_fixed(
        &mut self,
        spec: &LineSpec,
        horizon_s: f64,
        points: &mut Vec<Point>,
    ) -> Result<(), QsError> {
        let p0 = self.first_point(spec, Some(horizon_s), points)?;
        points.push(p0);
        if p0.status != PointStatus::Settled {
            return Ok(());
        }
        for &node in &spec.nodes {
            self.reset(spec)?;
            let p = self.run_point(spec, p0.load + node - p0.key, Some(horizon_s))?;
            points.push(p);
        }
        Ok(())
    }

    /// The first point of a line, from a reset: at zero load, or, when the
    /// plant cannot hold the demanded speed there and the line may move its
    /// start (`LineSpec::move_start`), at the nearest load (in steps of the
    /// load axis' spacing, at most [`START_STEPS`], each from a reset,
    /// towards the side that helps: a negative load when the speed fell
    /// short) at which it can. Without this, a machine that cannot carry the
    /// road load alone (EM2 above its battery-limited top speed) would get no
    /// map at all at that speed, although every smaller force is within its
    /// reach. The failed attempts are pushed to `points`; the returned one is
    /// not.
    fn first_point(
        &mut self,
        spec: &LineSpec,
        horizon: Option<f64>,
        points: &mut Vec<Point>,
    ) -> Result<Point, QsError> {
        self.reset(spec)?;
        let mut p = self.run_point(spec, 0.0, horizon)?;
        let step = match spec.nodes.as_slice() {
            [a, b, ..] => (b - a).abs(),
            _ => 0.0,
        };
        let mut dir = 0.0;
        for _ in 0..START_STEPS {
            if !spec.move_start || p.status != PointStatus::Infeasible || step == 0.0 {
                break;
            }
            // Too slow: the sources cannot drive the road load, a negative load helps.
            let d = if self.obs.v_veh_mps < spec.v_dem {
                -1.0
            } else {
                1.0
            };
            if dir != 0.0 && d != dir {
                break; // it fails on both sides
            }
            dir = d;
            points.push(p);
            self.reset(spec)?;
            p = self.run_point(spec, p.load + d * step, horizon)?;
        }
        Ok(p)
    }

    fn sweep_adaptive(&mut self, spec: &LineSpec, points: &mut Vec<Point>) -> Result<(), QsError> {
        let p0 = self.first_point(spec, None, points)?;
        points.push(p0);
        if p0.status != PointStatus::Settled || spec.nodes.is_empty() {
            return Ok(());
        }
        let eps = 1e-6
            * (spec.nodes.last().copied().unwrap_or(0.0) - spec.nodes[0])
                .abs()
                .max(1.0);
        let down: Vec<f64> = spec
            .nodes
            .iter()
            .rev()
            .copied()
            .filter(|&z| z < p0.key - eps)
            .collect();
        let up: Vec<f64> = spec
            .nodes
            .iter()
            .copied()
            .filter(|&z| z > p0.key + eps)
            .collect();
        let sat = self.grids.feasibility.saturation_ratio;
        for dir in [down, up] {
            let mut prev = p0;
            let mut slope = 1.0;
            // Slope of the response signal vs the load between the last two good points.
            let mut resp_slope: Option<f64> = None;
            // Load of the first unsettled point after `prev` (the bound lies between).
            let mut first_unsettled: Option<f64> = None;
            for node in dir {
                let load = prev.load + (node - prev.key) / slope;
                let mut p = self.run_point(spec, load, None)?;
                if p.status == PointStatus::Settled && !follows(spec, &prev, &p, resp_slope, sat) {
                    p.status = PointStatus::Infeasible; // outside this map's region: the brakes act
                }
                points.push(p);
                let moved = (p.key - prev.key).abs();
                let asked = (node - prev.key).abs();
                match p.status {
                    // An unsettled point is not recorded, and the sweep goes on while
                    // its key still follows the load.
                    PointStatus::Unsettled if !(moved < sat * asked) => {
                        first_unsettled.get_or_insert(load);
                        continue;
                    }
                    // An infeasible point ends the sweep, and so does an unsettled one
                    // whose key stopped following the load. The bound (e.g. an engine's
                    // drag torque) lies between the last equilibrium and the first
                    // point that did not settle.
                    PointStatus::Unsettled | PointStatus::Infeasible => {
                        let failed = first_unsettled.take().unwrap_or(load);
                        self.refine_bound(spec, prev, failed, resp_slope, points)?;
                        break;
                    }
                    PointStatus::Settled => {
                        if moved < sat * asked {
                            break; // the key saturated: brakes or a limit took over
                        }
                        if (p.load - prev.load).abs() > 0.0 {
                            slope = ((p.key - prev.key) / (p.load - prev.load)).clamp(0.2, 5.0);
                            if let Some(r) = spec.response {
                                resp_slope =
                                    Some((p.signals[r] - prev.signals[r]) / (p.load - prev.load));
                            }
                        }
                        prev = p;
                        first_unsettled = None;
                    }
                }
            }
            // The nodes ran out beyond an unsettled point: the bound lies between.
            if let Some(failed) = first_unsettled {
                self.refine_bound(spec, prev, failed, resp_slope, points)?;
            }
        }
        Ok(())
    }

    /// Bisects between the last good point and a failed load.
    fn refine_bound(
        &mut self,
        spec: &LineSpec,
        good: Point,
        failed_load: f64,
        resp_slope: Option<f64>,
        points: &mut Vec<Point>,
    ) -> Result<(), QsError> {
        let sat = self.grids.feasibility.saturation_ratio;
        let (mut lg, mut lf) = (good.load, failed_load);
        for _ in 0..self.grids.feasibility.bound_refinements {
            let mid = 0.5 * (lg + lf);
            let mut p = self.run_point(spec, mid, None)?;
            if p.status == PointStatus::Settled && !follows(spec, &good, &p, resp_slope, sat) {
                p.status = PointStatus::Infeasible;
            }
            points.push(p);
            if p.status == PointStatus::Settled {
                lg = mid;
            } else {
                lf = mid;
            }
        }
        Ok(())
    }

    /// Applies `load` and simulates until equilibrium, infeasibility or the cap
    /// (or for `horizon` seconds in fixed-horizon mode).
    fn run_point(
        &mut self,
        spec: &LineSpec,
        load: f64,
        horizon: Option<f64>,
    ) -> Result<Point, QsError> {
        match spec.load {
            Load::Shaft => self.inputs.tau_load_nm = load,
            Load::Wheel => self.inputs.f_load_n = load,
        }
        let g = self.grids;
        let dt = g.detector.dt_s;
        let f = &g.feasibility;
        let tol = f.speed_tol_mps + f.speed_tol_rel * spec.v_dem;
        let lag = ((1.0 / dt).round() as usize).max(1); // growth of the speed error over 1 s
        let t0 = self.obs.t_s;
        self.detector.restart(t0);
        let k = g.hold.gain_per_s;
        let mut signals;
        let status;
        let mut signal = 0;
        loop {
            // Hold soc and temperature: cancel the natural rate, pull back to target.
            let nat_soc = self.obs.dsoc_dt_per_s - self.inputs.soc_ext_per_s;
            let nat_t = self.obs.dcoolant_dt_k_per_s - self.inputs.coolant_ext_k_per_s;
            self.inputs.soc_ext_per_s = -nat_soc - k * (self.obs.soc - spec.soc);
            self.inputs.coolant_ext_k_per_s = -nat_t - k * (self.obs.coolant_temp_c - spec.temp_c);
            let at = |source| QsError::PlantAt {
                map: spec.map.name(),
                point: Self::point_label(spec, load),
                source,
            };
            self.plant.set_inputs(&self.inputs).map_err(at)?;
            self.plant.advance(dt).map_err(at)?;
            self.simulated_s += dt;
            self.obs = self.plant.observe();
            let o = &self.obs;
            signals = [
                o.v_veh_mps,
                o.omega_s_rad_s,
                o.tau_s_nm,
                o.f_veh_n,
                o.fuel_flow_kg_s,
                o.dsoc_dt_per_s - self.inputs.soc_ext_per_s,
                o.dcoolant_dt_k_per_s - self.inputs.coolant_ext_k_per_s,
            ];
            let verdict = self.detector.push(o.t_s, &signals);
            let err = (o.v_veh_mps - spec.v_dem).abs();
            if let Some(h) = horizon {
                if self.detector.elapsed_s() >= h - 1e-9 {
                    status = if err <= f.settled_speed_tol_mps {
                        PointStatus::Settled
                    } else {
                        PointStatus::Infeasible
                    };
                    break;
                }
                continue;
            }
            // Speed error beyond the tolerance and still growing: the plant cannot hold it.
            let growing = self
                .detector
                .past(0, lag)
                .is_some_and(|v| err > (v - spec.v_dem).abs() + 1e-3 * tol);
            if err > tol && growing {
                status = PointStatus::Infeasible;
                break;
            }
            match verdict {
                Verdict::Settled => {
                    status = if err <= f.settled_speed_tol_mps {
                        PointStatus::Settled
                    } else {
                        PointStatus::Infeasible
                    };
                    break;
                }
                Verdict::Capped(i) => {
                    // Still off the demanded speed at the cap: the plant cannot hold it.
                    status = if err > f.settled_speed_tol_mps {
                        PointStatus::Infeasible
                    } else {
                        PointStatus::Unsettled
                    };
                    signal = i;
                    break;
                }
                Verdict::Moving(_) => {}
            }
        }
        let key = match spec.load {
            Load::Shaft => signals[2] - spec.key_offset,
            Load::Wheel => signals[3],
        };
        Ok(Point {
            load,
            key,
            status,
            signal,
            duration_s: self.detector.elapsed_s(),
            signals,
        })
    }
}
