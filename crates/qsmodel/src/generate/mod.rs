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
//!
//! # Layout
//! This file holds [`MapGenerator`] and the order in which the maps are made;
//! `lines` defines each map's sweep lines, `worker` simulates one point,
//! `sweep` one line (equilibrium to equilibrium, bound bisection), `driver`
//! runs a map's lines in parallel and books their points, `assemble`
//! resamples them onto the map's grid. `signals` names the watched signals,
//! `options` and `report` hold the public option and report types.

mod assemble;
mod battery;
mod driver;
mod lines;
mod options;
mod report;
mod signals;
mod sweep;
mod worker;

use std::time::Instant;

use capsimo_plant::{PlantFactory, PlantInfo};

pub use driver::{MAX_UNSETTLED_INSIDE_SHARE, MAX_UNSETTLED_SHARE};
pub use options::{GeneratorOptions, Mode};
pub use report::{
    GenerationObserver, GenerationReport, MapStats, NoObserver, PointRecord, PointStatus,
    UnsettledPoint,
};
pub use signals::{SIGNALS, watched};

use crate::config::MapGrids;
use crate::error::QsError;
use crate::grid::{Axis, Table1};
use crate::maps::{Em1Map, Em2Map, EngineOff, IceMap, MapKind, MapSet, MapSetInfo, TrnMap};
use driver::Run;
use lines::LineSpec;
use signals::{
    BATTERY_POWER, DSOC_NATURAL, DTEMP_NATURAL, ENGINE_OUT, FUEL_FLOW, N_SIGNALS, OMEGA_S, Signals,
    TAU_S, V_VEH,
};
use sweep::LineResult;

/// Builds the maps of a plant from nothing but the [`Plant`](capsimo_plant::Plant) contract.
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
        info.topology()?;
        if info.gears == 0 && !info.split_commands {
            return Err(QsError::Config {
                key: "split_commands".into(),
                message: format!(
                    "plant `{}` has no gearbox (gears = 0), so its f_ICE and f_EM1 are measured \
                     with the shaft speed held by the split command shaft_speed_rad_s at \
                     standstill; it must take split commands",
                    info.name
                ),
            });
        }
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

    /// Generates the maps of the parts the plant has: engine-off curves,
    /// `f_trn` (which also gives the gear ratios; skipped without a gearbox),
    /// `f_ICE`, `f_EM1` (keyed by the ICE drag; skipped without EM1) and
    /// `f_EM2` (skipped without EM2).
    pub fn generate(
        &self,
        observer: &dyn GenerationObserver,
    ) -> Result<(MapSet, GenerationReport), QsError> {
        let start = Instant::now();
        let mut run = Run {
            pool: self.pool()?,
            observer,
            report: GenerationReport::default(),
        };
        let engine_off = self.engine_off_map(&mut run)?;
        let parts = self.info.parts;
        let (trn, ratios) = if self.info.gears > 0 {
            let (trn, ratios) = self.trn_map(&mut run)?;
            (Some(trn), ratios)
        } else {
            (None, Vec::new())
        };
        let ice = self.ice_map(&mut run, &ratios)?;
        let em1 = if parts.em1 {
            Some(self.em1_map(&mut run, &ratios, &ice, &engine_off)?)
        } else {
            None
        };
        let em2 = if parts.em2 {
            Some(self.em2_map(&mut run, &engine_off)?)
        } else {
            None
        };
        let battery = if self.info.reports_battery_power {
            Some(battery::battery_map(
                &self.info.name,
                &engine_off,
                em1.as_ref(),
                em2.as_ref(),
            )?)
        } else {
            None
        };
        let mut report = run.report;
        report.simulated_s_total = MapKind::ALL
            .iter()
            .map(|&k| report.stats(k).simulated_s)
            .sum();
        report.wall_s = start.elapsed().as_secs_f64();
        let info = MapSetInfo {
            plant_name: self.info.name.clone(),
            gears: self.info.gears,
            parts,
            config_toml: self.grids.to_toml_string()?,
            mode: self.options.mode.describe(),
            ratios_rad_per_m: ratios,
            emissions: self.info.emissions.clone(),
        };
        let maps = MapSet {
            ice,
            em1,
            trn,
            em2,
            engine_off,
            battery,
            info,
        };
        Ok((maps, report))
    }

    /// Engine-off curves: all sources off, standing still, one point each.
    fn engine_off_map(&self, run: &mut Run<'_>) -> Result<EngineOff, QsError> {
        let g = &self.grids.engine_off;
        let temps = g.temp_c.axis("engine_off.temp_c")?;
        let socs = g.soc.axis("engine_off.soc")?;
        let lines = self.engine_off_lines(&temps, &socs);
        let off = self.run_map(run, MapKind::EngineOff, &lines)?;
        let settled_or_nan = |r: &LineResult| {
            r.points
                .first()
                .filter(|p| p.status == PointStatus::Settled)
                .map_or([f64::NAN; N_SIGNALS], |p| p.signals)
        };
        let (by_temp, by_soc) = off.split_at(temps.len());
        let cooling: Vec<[f64; 2]> = by_temp
            .iter()
            .map(settled_or_nan)
            .map(|s| [s[DTEMP_NATURAL], s[DSOC_NATURAL]])
            .collect();
        let aux: Vec<[f64; 2]> = by_soc
            .iter()
            .map(settled_or_nan)
            .map(|s| [s[DSOC_NATURAL], s[BATTERY_POWER]])
            .collect();
        let engine_off = EngineOff {
            cooling: Table1::new(temps, cooling)?,
            aux: Table1::new(socs, aux)?,
        };
        run.report.engine_off.nodes = temps.len() + socs.len();
        Ok(engine_off)
    }

    /// `f_trn` and the overall ratio `ω_s / v` of each gear.
    fn trn_map(&self, run: &mut Run<'_>) -> Result<(TrnMap, Vec<f64>), QsError> {
        let g = &self.grids.trn;
        let axes = [
            Axis::new(1.0, 1.0, usize::from(self.info.gears.max(1)))?,
            g.v_veh_mps.axis("trn.v_veh_mps")?,
            g.f_trn_n.axis("trn.f_trn_n")?,
        ];
        let lines = self.trn_lines(&axes[0], &axes[1], &axes[2]);
        let out = |_: &LineSpec, s: &Signals| [s[OMEGA_S], s[TAU_S]];
        let (m, res) = self.sweep_map(run, MapKind::Trn, axes, &lines, out)?;
        Ok((TrnMap(m), gear_ratios(axes[0].len(), &lines, &res)))
    }

    /// `f_ICE` over the gears realising each shaft speed.
    fn ice_map(&self, run: &mut Run<'_>, ratios: &[f64]) -> Result<IceMap, QsError> {
        let g = &self.grids.ice;
        let axes = [
            g.omega_s_rad_s.axis("ice.omega_s_rad_s")?,
            g.temp_c.axis("ice.temp_c")?,
            g.tau_s_nm.axis("ice.tau_s_nm")?,
        ];
        let lines = self.ice_lines(&axes, ratios);
        let out = |_: &LineSpec, s: &Signals| {
            let [nox, hc, co] = ENGINE_OUT.map(|i| s[i]);
            [
                s[FUEL_FLOW],
                s[DTEMP_NATURAL],
                s[DSOC_NATURAL],
                nox,
                hc,
                co,
                s[BATTERY_POWER],
            ]
        };
        let (m, _) = self.sweep_map(run, MapKind::Ice, axes, &lines, out)?;
        Ok(IceMap(m))
    }

    /// `f_EM1`, keyed by `τ_s` less the ICE drag (the lower torque bound of
    /// `f_ICE` at the held temperature).
    fn em1_map(
        &self,
        run: &mut Run<'_>,
        ratios: &[f64],
        ice: &IceMap,
        engine_off: &EngineOff,
    ) -> Result<Em1Map, QsError> {
        let g = &self.grids.em1;
        let axes = [
            g.omega_s_rad_s.axis("em1.omega_s_rad_s")?,
            g.soc.axis("em1.soc")?,
            g.tau_em1_nm.axis("em1.tau_em1_nm")?,
        ];
        let temp_c = self.grids.hold.temp_c;
        let lines = self.em1_lines(&axes, ratios, |w| ice.torque_bounds(w, temp_c).0);
        let out = |l: &LineSpec, s: &Signals| machine_dsoc(l, s, engine_off);
        let (m, _) = self.sweep_map(run, MapKind::Em1, axes, &lines, out)?;
        Ok(Em1Map(m))
    }

    /// `f_EM2`.
    fn em2_map(&self, run: &mut Run<'_>, engine_off: &EngineOff) -> Result<Em2Map, QsError> {
        let g = &self.grids.em2;
        let axes = [
            g.v_veh_mps.axis("em2.v_veh_mps")?,
            g.soc.axis("em2.soc")?,
            g.f_em2_n.axis("em2.f_em2_n")?,
        ];
        let lines = self.em2_lines(&axes);
        let out = |l: &LineSpec, s: &Signals| machine_dsoc(l, s, engine_off);
        let (m, _) = self.sweep_map(run, MapKind::Em2, axes, &lines, out)?;
        Ok(Em2Map(m))
    }
}

/// The outputs of `f_EM1` and `f_EM2`: the natural `d soc/dt` and the
/// battery power less the auxiliary load's at the line's soc (so that the
/// sums of eq. 4 and of `f_bat` do not count the load twice).
fn machine_dsoc(line: &LineSpec, s: &Signals, engine_off: &EngineOff) -> [f64; 2] {
    let [aux_dsoc, aux_w] = engine_off.aux.eval(line.hold.soc);
    [s[DSOC_NATURAL] - aux_dsoc, s[BATTERY_POWER] - aux_w]
}

/// The overall ratio `ω_s / v` of each of `gears` gears: the median over the
/// speeds of the zero-load equilibria of `f_trn` (NaN when none settled).
fn gear_ratios(gears: usize, lines: &[LineSpec], results: &[LineResult]) -> Vec<f64> {
    let ratio = |gear: u8| {
        let mut r: Vec<f64> = results
            .iter()
            .filter(|l| lines[l.spec_index].hold.gear == gear)
            .filter_map(|l| l.points.first())
            .filter(|p| p.status == PointStatus::Settled && p.signals[V_VEH] > 0.5)
            .map(|p| p.signals[OMEGA_S] / p.signals[V_VEH])
            .collect();
        r.sort_by(f64::total_cmp);
        r.get(r.len() / 2).copied().unwrap_or(f64::NAN)
    };
    (0..gears).map(|gi| ratio((gi + 1) as u8)).collect()
}
