//! The study pipeline: plant → demand and maps → QS model → DP → verification
//! → results (paper Fig. 1).

use std::path::{Path, PathBuf};
use std::time::Instant;

use capsimo_dp::{Boundary, ForwardMode, Point, Solver};
use capsimo_plant::reference::ReferencePlantFactory;
use capsimo_plant::simulate::{SimulateOptions, simulate_cycle};
use capsimo_plant::{Cycle, InitialState, PlantFactory, PlantInfo};
use capsimo_qsmodel::{
    GenerationObserver, GenerationReport, GeneratorOptions, MapGenerator, MapSet,
};
use rayon::prelude::*;

use crate::error::Error;
use crate::hev::{Demand, HevProblem, STANDSTILL_MPS};
use crate::study::{Study, StudyPlant};
use crate::verify::{Replay, replay};

/// A plant factory for a plant file: an FMU plant (`kind = "fmu"`,
/// [`capsimo_fmu::FmuPlantFactory`]) or a reference plant (`kind =
/// "combined"` or `"mild"`).
pub fn plant_factory(path: &Path) -> Result<Box<dyn PlantFactory>, Error> {
    let kind = std::fs::read_to_string(path)
        .ok()
        .and_then(|text| capsimo_fmu::peek_kind(&text));
    if kind.as_deref() == Some("fmu") {
        let factory = capsimo_fmu::FmuPlantFactory::from_file(path)
            .map_err(capsimo_plant::PlantError::from)?;
        return Ok(Box::new(factory));
    }
    Ok(Box::new(ReferencePlantFactory::from_file(path)?))
}

/// A plant of a study, ready to be simulated.
pub struct PlantSource {
    /// Creates instances (one per worker).
    pub factory: Box<dyn PlantFactory>,
    /// The file it came from (shown in reports), if any.
    pub file: Option<PathBuf>,
    /// Text identifying the plant's parameters for the map cache (`None`:
    /// never cache its maps).
    pub cache_key: Option<String>,
}

/// Turns the `[[plant]]` entries of a study into plants. The CLI uses
/// [`FileResolver`]; Python adds plants written in Python.
pub trait PlantResolver: Sync {
    /// The plant for one entry.
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, Error>;
}

/// Plants from their files (`file = ...` of each `[[plant]]`).
pub struct FileResolver;

impl PlantResolver for FileResolver {
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, Error> {
        let path = study.plant_path(plant).ok_or_else(|| {
            Error::study(
                &study.path,
                format!(
                    "plant \"{}\": no `file` given (only Python can supply a plant object)",
                    plant.name
                ),
            )
        })?;
        let mut text = std::fs::read_to_string(&path)
            .map_err(|e| Error::study(&path, format!("cannot read: {e}")))?;
        // An FMU plant file names a binary: a rebuilt FMU must not reuse old maps.
        if let Ok(table) = text.parse::<toml::Table>()
            && let Some(fmu) = table.get("fmu").and_then(|v| v.as_str())
        {
            let fmu_path = path.parent().unwrap_or(Path::new(".")).join(fmu);
            let bytes = std::fs::read(&fmu_path).map_err(|e| {
                Error::study(
                    &path,
                    format!("fmu = \"{fmu}\": cannot read {}: {e}", fmu_path.display()),
                )
            })?;
            text.push_str(&format!(
                "\n# fmu content hash {:016x}",
                fnv1a_bytes(&bytes)
            ));
        }
        Ok(PlantSource {
            factory: plant_factory(&path)?,
            file: Some(path),
            cache_key: Some(text),
        })
    }
}

/// Progress hooks of a study run; every hook does nothing by default.
pub trait RunObserver: Sync {
    /// A stage of the pipeline starts (`"demand"`, `"maps"`, `"dp"`, `"verify"`)
    /// for the plant (and case) named.
    fn stage(&self, _stage: &str, _what: &str) {}
    /// The map generator's observer.
    fn maps(&self) -> &dyn GenerationObserver {
        &capsimo_qsmodel::NoObserver
    }
    /// Progress of one case's DP backward pass: `done` of `total` stages.
    /// Cases run in parallel, so this is called from worker threads.
    fn dp_progress(&self, _plant: &str, _case: &str, _done: usize, _total: usize) {}
    /// One case's DP finished after `seconds`.
    fn dp_done(&self, _plant: &str, _case: &str, _seconds: f64) {}
}

/// Forwards the solver's stage counts to [`RunObserver::dp_progress`],
/// about every 1 % of the stages.
struct DpProgress<'a> {
    observer: &'a dyn RunObserver,
    plant: &'a str,
    case: &'a str,
    every: usize,
}

impl capsimo_dp::Observer for DpProgress<'_> {
    fn backward_started(&mut self, stages: usize, _states: usize) {
        self.every = (stages / 100).max(1);
        self.observer.dp_progress(self.plant, self.case, 0, stages);
    }
    fn stage_done(&mut self, _stage: usize, done: usize, total: usize) {
        if done % self.every == 0 || done == total {
            self.observer
                .dp_progress(self.plant, self.case, done, total);
        }
    }
}

/// An observer that does nothing.
pub struct QuietRun;

impl RunObserver for QuietRun {}

/// Options of a run that are not part of the study.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Folder of the map cache (`None`: `.capsimo-cache` beside the study file).
    pub cache_dir: Option<PathBuf>,
    /// Regenerate maps even when a cached set matches.
    pub no_cache: bool,
}

/// The demand of one plant on the study's cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantDemand {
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

/// One optimal trajectory, per interval `k = 0..N` (states at the interval start).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Interval start times, s.
    pub t_s: Vec<f64>,
    /// Vehicle speed, m/s.
    pub v_mps: Vec<f64>,
    /// Traction force demand, N.
    pub f_veh_n: Vec<f64>,
    /// State of charge at the interval start, 1 (N + 1 values: includes the end).
    pub soc: Vec<f64>,
    /// Coolant temperature at the interval start, °C (N + 1 values).
    pub coolant_c: Vec<f64>,
    /// Gear used in the interval, 0 = neutral.
    pub gear: Vec<u8>,
    /// Engine on in the interval.
    pub engine_on: Vec<bool>,
    /// Engine torque, N·m.
    pub tau_ice_nm: Vec<f64>,
    /// EM1 torque, N·m.
    pub tau_em1_nm: Vec<f64>,
    /// Shaft torque, N·m.
    pub tau_s_nm: Vec<f64>,
    /// Shaft speed, rad/s.
    pub omega_s_rad_s: Vec<f64>,
    /// EM2 force, N.
    pub f_em2_n: Vec<f64>,
    /// Transmission output force, N.
    pub f_trn_n: Vec<f64>,
    /// Friction brake force, N (≤ 0).
    pub f_brk_n: Vec<f64>,
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: Vec<f64>,
}

impl Trajectory {
    /// Engine starts (off → on transitions, the initial state counts as off).
    pub fn engine_starts(&self) -> usize {
        let mut previous = false;
        let mut starts = 0;
        for &on in &self.engine_on {
            starts += usize::from(on && !previous);
            previous = on;
        }
        starts
    }

    /// Gear changes between consecutive intervals (the initial gear is neutral).
    pub fn gear_shifts(&self) -> usize {
        let mut previous = 0;
        let mut shifts = 0;
        for &g in &self.gear {
            shifts += usize::from(g != previous);
            previous = g;
        }
        shifts
    }
}

/// The result of one (plant, case).
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// Plant name.
    pub plant: String,
    /// Case name.
    pub case: String,
    /// Initial coolant temperature, °C.
    pub t0_c: f64,
    /// Optimal fuel, g.
    pub fuel_g: f64,
    /// Optimal fuel per distance, L/100 km.
    pub fuel_l_per_100km: f64,
    /// Fuel relative to the baseline case.
    pub normalized: f64,
    /// Final soc of the optimal trajectory.
    pub soc_final: f64,
    /// Engine starts of the optimal trajectory.
    pub engine_starts: usize,
    /// Gear shifts of the optimal trajectory.
    pub gear_shifts: usize,
    /// Total DP cost (criterion eq. 6 + terminal).
    pub cost: f64,
    /// Marginal value of charge at the start, g of fuel per unit soc: the
    /// slope of the DP's cost-to-go in soc at the initial state, divided by
    /// the fuel weight c1 (NaN when c1 = 0 or the slope is not finite). It
    /// prices the replay's soc difference in fuel.
    pub soc_value_g: f64,
    /// Replay of the optimal control in the dynamic plant.
    pub verify: Replay,
    /// DP wall time, s.
    pub dp_wall_s: f64,
    /// DP memory estimate, bytes.
    pub dp_memory_bytes: u64,
    /// State-control evaluations per second of the backward pass.
    pub dp_evaluations_per_s: f64,
    /// The optimal trajectory.
    pub trajectory: Trajectory,
}

/// Everything a study run produces.
#[derive(Clone, Debug)]
pub struct StudyResults {
    /// The study as run.
    pub study: Study,
    /// The cycle resampled at the study's step.
    pub cycle: Cycle,
    /// Per plant (study order): name, facts, demand, maps and the map
    /// generation report (`None` when loaded from the cache).
    pub plants: Vec<PlantResults>,
    /// Per (plant, case) in study order (plant-major).
    pub cases: Vec<CaseResult>,
    /// Wall time of the run, s.
    pub wall_s: f64,
}

/// The per-plant part of the results.
#[derive(Clone, Debug)]
pub struct PlantResults {
    /// Name in the study.
    pub name: String,
    /// The plant's parameter file.
    pub file: PathBuf,
    /// Static facts.
    pub info: PlantInfo,
    /// Demand on the cycle.
    pub demand: PlantDemand,
    /// The QS maps.
    pub maps: MapSet,
    /// Where the maps came from: the cache file path.
    pub maps_file: PathBuf,
    /// Whether the maps were reused from the cache.
    pub maps_cached: bool,
    /// Map generation wall time, s (0 when cached).
    pub maps_wall_s: f64,
}

/// Runs a whole study with plants from their files.
pub fn run_study(
    study: &Study,
    options: &RunOptions,
    observer: &dyn RunObserver,
) -> Result<StudyResults, Error> {
    run_study_with(study, options, observer, &FileResolver)
}

/// Runs a whole study, taking the plants from `resolver`.
pub fn run_study_with(
    study: &Study,
    options: &RunOptions,
    observer: &dyn RunObserver,
    resolver: &dyn PlantResolver,
) -> Result<StudyResults, Error> {
    let start = Instant::now();
    let f = &study.file;
    let cycle = Cycle::load(&study.cycle_arg())?.resample(f.step_s)?;
    // Refuse a DP that cannot fit before any simulation starts.
    check_memory(study, cycle.len() - 1, 6)?;
    let mut plants = Vec::with_capacity(f.plants.len());
    let mut sources = Vec::with_capacity(f.plants.len());
    for plant in &f.plants {
        let source = resolver.resolve(study, plant)?;
        observer.stage("demand", &plant.name);
        let (info, demand) = plant_demand(
            source.factory.as_ref(),
            &cycle,
            f.criterion.soc0,
            f.max_speed_error_kmh,
            &plant.name,
        )?;
        observer.stage("maps", &plant.name);
        let (maps, maps_file, cached, maps_wall_s) =
            maps_for(study, &plant.name, &source, options, observer)?;
        plants.push(PlantResults {
            name: plant.name.clone(),
            file: source.file.clone().unwrap_or_default(),
            info,
            demand,
            maps,
            maps_file,
            maps_cached: cached,
            maps_wall_s,
        });
        sources.push(source);
    }
    // The DP of every case, several at once where memory allows (each also
    // runs in parallel inside); then the replays one after another, since a
    // plant factory may hand out a single instance at a time.
    let jobs: Vec<(usize, &crate::study::Case)> = (0..plants.len())
        .flat_map(|p| f.cases.iter().map(move |c| (p, c)))
        .collect();
    let gears = plants.iter().map(|p| p.info.gears).max().unwrap_or(1);
    let lanes = parallel_cases(study, cycle.len() - 1, gears, jobs.len())?;
    // Lane `l` solves jobs l, l + lanes, … one after another.
    let mut solved: Vec<(usize, Result<CaseResult, Error>)> = (0..lanes)
        .into_par_iter()
        .flat_map_iter(|lane| {
            jobs.iter()
                .enumerate()
                .skip(lane)
                .step_by(lanes)
                .map(|(j, &(p, case))| {
                    let plant = &plants[p];
                    observer.stage("dp", &format!("{} / {}", plant.name, case.name));
                    (j, solve_case(study, plant, case, observer))
                })
        })
        .collect();
    // The first error in study order, before any replay.
    solved.sort_by_key(|(j, _)| *j);
    let solved: Vec<CaseResult> = solved
        .into_iter()
        .map(|(_, r)| r)
        .collect::<Result<_, _>>()?;
    let mut cases = Vec::with_capacity(jobs.len());
    for (mut result, &(p, case)) in solved.into_iter().zip(&jobs) {
        let (plant, source) = (&plants[p], &sources[p]);
        observer.stage("verify", &format!("{} / {}", plant.name, case.name));
        let soc0 = case.criterion(&f.criterion).soc0;
        result.verify = replay(
            source.factory.as_ref(),
            &cycle,
            &result.trajectory,
            &plant.info,
            case.t0_c,
            soc0,
        )?;
        result
            .verify
            .set_reference(result.fuel_g, result.soc_final, result.soc_value_g);
        cases.push(result);
    }
    let (bp, bc) = study.baseline()?;
    let base = cases[bp * f.cases.len() + bc].fuel_g;
    for c in &mut cases {
        c.normalized = c.fuel_g / base;
    }
    Ok(StudyResults {
        study: study.clone(),
        cycle,
        plants,
        cases,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Forward simulation of a plant with its own controller for the demand.
fn plant_demand(
    factory: &dyn PlantFactory,
    cycle: &Cycle,
    soc0: f64,
    tolerance_kmh: f64,
    name: &str,
) -> Result<(PlantInfo, PlantDemand), Error> {
    let mut plant = factory.create()?;
    let info = plant.info();
    let init = InitialState {
        soc: soc0,
        coolant_temp_c: 90.0,
        v_veh_mps: 0.0,
    };
    let run = simulate_cycle(plant.as_mut(), cycle, &init, &SimulateOptions::default())?;
    let max_err_kmh = run.max_speed_error_mps * 3.6;
    if max_err_kmh > tolerance_kmh {
        let k = cycle
            .time_s()
            .iter()
            .position(|&t| t == run.max_speed_error_t_s)
            .unwrap_or(0);
        return Err(Error::CannotFollow {
            plant: name.to_string(),
            cycle: cycle.name().to_string(),
            t_s: run.max_speed_error_t_s,
            sample: k,
            v_dem_kmh: cycle.speed_mps()[k] * 3.6,
            v_kmh: run.samples[k].v_veh_mps * 3.6,
            tolerance_kmh,
        });
    }
    let v: Vec<f64> = run.samples.iter().map(|o| o.v_veh_mps).collect();
    let force: Vec<f64> = run.samples.iter().map(|o| o.f_veh_n).collect();
    let n = v.len() - 1;
    let mut demand = Demand {
        v_mps: Vec::with_capacity(n),
        f_n: Vec::with_capacity(n),
        h_s: cycle.time_s()[1] - cycle.time_s()[0],
    };
    for k in 0..n {
        // Interval means (trapezoid) of the true output of the dynamic model.
        let vm = 0.5 * (v[k] + v[k + 1]);
        let standing = cycle.speed_mps()[k] == 0.0 && cycle.speed_mps()[k + 1] == 0.0;
        demand.v_mps.push(if standing { 0.0 } else { vm });
        demand.f_n.push(if standing || vm < STANDSTILL_MPS {
            0.0
        } else {
            0.5 * (force[k] + force[k + 1])
        });
    }
    Ok((
        info,
        PlantDemand {
            demand,
            v_samples_mps: v,
            f_samples_n: force,
            own_controller_fuel_g: run.fuel_kg * 1000.0,
            max_speed_error_kmh: max_err_kmh,
        },
    ))
}

/// The maps of a plant: from the cache when the plant and the map
/// configuration are unchanged, else generated (and cached when the plant
/// has a cache key). Returns the maps, their file, whether cached, wall s.
fn maps_for(
    study: &Study,
    name: &str,
    source: &PlantSource,
    options: &RunOptions,
    observer: &dyn RunObserver,
) -> Result<(MapSet, PathBuf, bool, f64), Error> {
    let grids = &study.file.maps;
    let config = grids.to_toml_string()?;
    let dir = options
        .cache_dir
        .clone()
        .unwrap_or_else(|| study.base_dir().join(".capsimo-cache"));
    let stem = source
        .file
        .as_ref()
        .and_then(|f| f.file_stem())
        .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned());
    let file = source.cache_key.as_ref().map(|key| {
        dir.join(format!(
            "{stem}-{:016x}.h5",
            fnv1a(&[
                env!("CARGO_PKG_VERSION"),
                &capsimo_qsmodel::io::FORMAT_VERSION.to_string(),
                &capsimo_qsmodel::GENERATOR_REVISION.to_string(),
                key,
                &config
            ])
        ))
    });
    if let Some(file) = &file
        && !options.no_cache
        && file.is_file()
    {
        match MapSet::load(file) {
            Ok(maps) if maps.info.config_toml == config => {
                return Ok((maps, file.clone(), true, 0.0));
            }
            // A cache file from another version or a damaged one: regenerate.
            _ => {}
        }
    }
    let start = Instant::now();
    let generator = MapGenerator::new(
        source.factory.as_ref(),
        grids.clone(),
        GeneratorOptions::default(),
    )?;
    let (maps, report): (MapSet, GenerationReport) = generator.generate(observer.maps())?;
    let wall = start.elapsed().as_secs_f64();
    match file {
        Some(file) => {
            std::fs::create_dir_all(&dir).map_err(|e| {
                Error::study(&dir, format!("cannot create the map cache folder: {e}"))
            })?;
            maps.save(&file, Some(&report))?;
            Ok((maps, file, false, wall))
        }
        None => Ok((maps, PathBuf::new(), false, wall)),
    }
}

/// 64-bit FNV-1a over bytes.
fn fnv1a_bytes(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// 64-bit FNV-1a over several strings (a stable cache key, not security).
fn fnv1a(parts: &[&str]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for b in part.bytes().chain(std::iter::once(0xff)) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Solves the DP of one (plant, case) and decodes its trajectory.
fn solve_case(
    study: &Study,
    plant: &PlantResults,
    case: &crate::study::Case,
    observer: &dyn RunObserver,
) -> Result<CaseResult, Error> {
    let f = &study.file;
    let criterion = case.criterion(&f.criterion);
    let problem = HevProblem::new(&plant.maps, plant.demand.demand.clone(), criterion, f.dp)?;
    let solver = Solver::builder()
        .boundary(Boundary::LevelSet)
        .forward(ForwardMode::Reoptimize)
        .memory_limit_bytes((f.dp.memory_limit_gib * (1u64 << 30) as f64) as u64)
        .build()?;
    let memory = solver.estimate_memory(&problem);
    let start = Instant::now();
    let initial = Point::new(vec![case.t0_c, criterion.soc0], vec![0, 0]);
    let mut progress = DpProgress {
        observer,
        plant: &plant.name,
        case: &case.name,
        every: 1,
    };
    let (value, dp) = solver
        .backward_observed(&problem, &mut progress)
        .and_then(|value| value.forward(&problem, &initial).map(|dp| (value, dp)))
        .map_err(|e| {
            let hint = infeasible_hint(&e, study, &criterion, problem.demand().h_s);
            Error::case(&plant.name, &case.name, e, hint)
        })?;
    let dp_wall_s = start.elapsed().as_secs_f64();
    observer.dp_done(&plant.name, &case.name, dp_wall_s);
    let soc_value_g = soc_value(&value, &f.dp, &criterion, case.t0_c);
    let trajectory = decode(
        &problem,
        &dp,
        study.cycle_times(problem.samples()).as_slice(),
    )?;
    let fuel_g: f64 = trajectory.fuel_kg_s.iter().sum::<f64>() * problem.demand().h_s * 1000.0;
    let distance_m: f64 = problem.demand().v_mps.iter().sum::<f64>() * problem.demand().h_s;
    let density = plant.info.fuel_density_kg_per_m3;
    Ok(CaseResult {
        plant: plant.name.clone(),
        case: case.name.clone(),
        t0_c: case.t0_c,
        fuel_g,
        fuel_l_per_100km: fuel_g / 1000.0 / density * 1000.0 / (distance_m / 1e5),
        normalized: f64::NAN,
        soc_final: *trajectory.soc.last().unwrap_or(&criterion.soc0),
        engine_starts: trajectory.engine_starts(),
        gear_shifts: trajectory.gear_shifts(),
        cost: dp.total_cost,
        soc_value_g,
        verify: Replay::default(),
        dp_wall_s,
        dp_memory_bytes: memory.bytes,
        dp_evaluations_per_s: value.stats().evaluations_per_second(),
        trajectory,
    })
}

/// The marginal value of charge at the initial state (see
/// [`CaseResult::soc_value_g`]): a central difference of the cost-to-go over
/// one soc grid step, in grams of fuel per unit soc.
fn soc_value(
    value: &capsimo_dp::ValueFunction,
    grids: &crate::study::DpGrids,
    criterion: &crate::study::Criterion,
    t0_c: f64,
) -> f64 {
    if criterion.c1_fuel_per_kg <= 0.0 {
        return f64::NAN;
    }
    let step = grids.soc_step();
    let at = |soc: f64| value.value_at(0, &Point::new(vec![t0_c, soc], vec![0, 0]));
    match (at(criterion.soc0 - step), at(criterion.soc0 + step)) {
        (Some(lo), Some(hi)) => (lo - hi) / (2.0 * step) / criterion.c1_fuel_per_kg * 1000.0,
        _ => f64::NAN,
    }
}

/// The optimal trajectory per sample from the DP's (switch, flow) stages.
fn decode<M: crate::hev::PowertrainMaps>(
    problem: &HevProblem<'_, M>,
    dp: &capsimo_dp::Trajectory,
    t: &[f64],
) -> Result<Trajectory, Error> {
    let n = problem.samples();
    let d = problem.demand();
    let mut out = Trajectory::default();
    for k in 0..n {
        let state = &dp.states[2 * k + 1]; // after the switch stage: gear and on of interval k
        let flow = problem
            .decode(k, &state.as_state(), dp.controls[2 * k + 1])
            .ok_or_else(|| Error::Internal {
                message: format!(
                    "the optimal control of sample {k} does not decode (this is a bug)"
                ),
            })?;
        let x = &dp.states[2 * k].continuous;
        out.t_s.push(t.get(k).copied().unwrap_or(k as f64 * d.h_s));
        out.v_mps.push(d.v_mps[k]);
        out.f_veh_n.push(d.f_n[k]);
        out.coolant_c.push(x[0]);
        out.soc.push(x[1]);
        out.gear.push(state.discrete[0] as u8);
        out.engine_on.push(state.discrete[1] == 1);
        out.tau_ice_nm.push(flow.tau_ice);
        out.tau_em1_nm.push(flow.tau_em1);
        out.tau_s_nm.push(flow.tau_s);
        out.omega_s_rad_s.push(flow.omega_s);
        out.f_em2_n.push(flow.f_em2);
        out.f_trn_n.push(flow.f_trn);
        out.f_brk_n.push(flow.f_brk);
        out.fuel_kg_s.push(flow.fuel_kg_s);
    }
    let last = &dp.states[2 * n].continuous;
    out.coolant_c.push(last[0]);
    out.soc.push(last[1]);
    Ok(out)
}

/// What `capsimo check` reports: sizes, memory and a time estimate of the DP
/// per case, without generating maps. JSON object with `dp_states`,
/// `dp_stages`, `dp_memory_bytes`, `dp_evaluations`, `dp_seconds_estimate`,
/// `cases`, `plants`.
pub fn estimate(study: &Study) -> Result<serde_json::Value, Error> {
    let f = &study.file;
    let mut gears = 0u8;
    let mut has_em2 = false;
    for plant in &f.plants {
        let Some(path) = study.plant_path(plant) else {
            continue;
        };
        let info = plant_factory(&path)?.create()?.info();
        gears = gears.max(info.gears);
        has_em2 |= info.has_em2;
    }
    let cycle = Cycle::load(&study.cycle_arg())?.resample(f.step_s)?;
    let samples = cycle.len() - 1;
    let d = &f.dp;
    let (states, stages, memory, limit) = check_memory(study, samples, gears)?;
    // Options per flow-stage state: running engine in gear (EM2 values x torques),
    // stopped engine, series mode; the switch stage tries up to 18 (gear, on) pairs.
    let em2 = if has_em2 { d.em2_force_points } else { 1 };
    let running = (em2 * d.ice_torque_points) as f64;
    let series = (d.series_speed_points * d.ice_torque_points) as f64 / (f64::from(gears) + 1.0);
    let per_state = 0.5 * (running + series) + 0.5 * em2 as f64 + 18.0 / 2.0;
    let evaluations = states as f64 * samples as f64 * per_state;
    // Measured on the reference study: ~1e8 state-control evaluations/s on 2 cores.
    let seconds = evaluations / EVALUATIONS_PER_SECOND;
    Ok(serde_json::json!({
        "study": f.name,
        "plants": f.plants.len(),
        "cases": f.cases.len(),
        "samples": samples,
        "dp_states": states,
        "dp_stages": stages,
        "dp_memory_bytes": memory,
        "dp_memory_limit_bytes": limit,
        "dp_evaluations": evaluations,
        "dp_seconds_estimate": seconds,
    }))
}

/// The DP's memory per case against the study's limit, before allocating:
/// (states, stages, estimated bytes, limit bytes) or [`capsimo_dp::DpError::MemoryLimit`].
fn check_memory(
    study: &Study,
    samples: usize,
    gears: u8,
) -> Result<(usize, usize, u64, u64), Error> {
    let d = &study.file.dp;
    let states = d.coolant_points * d.soc_points * (usize::from(gears) + 1) * 2;
    let stages = 2 * samples;
    let policy_bytes = 2; // u16 control ids
    let memory = (states as u64)
        .saturating_mul(stages as u64 + 1)
        .saturating_mul(8 + 8 + policy_bytes)
        .saturating_add(states as u64 * 12);
    let limit = (d.memory_limit_gib * f64::from(1u32 << 30)) as u64;
    if memory > limit {
        return Err(Error::Dp(capsimo_dp::DpError::MemoryLimit {
            grid: format!(
                "{stages} stages x coolant_temp_c {} x soc {} x gear {} x engine_on 2 (dp.memory_limit_gib = {})",
                d.coolant_points,
                d.soc_points,
                usize::from(gears) + 1,
                d.memory_limit_gib
            ),
            estimate_bytes: memory,
            limit_bytes: limit,
        }));
    }
    Ok((states, stages, memory, limit))
}

/// Says what an infeasible DP means for the study: the sample and time of
/// the stage, and which study keys set the constraint that failed.
fn infeasible_hint(
    error: &capsimo_dp::DpError,
    study: &Study,
    criterion: &crate::study::Criterion,
    h_s: f64,
) -> String {
    use capsimo_dp::Infeasibility;
    let capsimo_dp::DpError::Infeasible {
        stage, constraint, ..
    } = error
    else {
        return String::new();
    };
    let d = &study.file.dp;
    let sample = stage / 2;
    let when = format!(
        "; stage {stage} is sample {sample} (t = {:.1} s)",
        sample as f64 * h_s
    );
    let soc_step = d.soc_step();
    match constraint {
        Infeasibility::FinalSet => {
            format!(
                "{when}: the charge-sustaining window |soc(N) - soc_final| <= criterion.final_soc_tolerance = {} around {} cannot be met on a soc grid of step {soc_step:.4} (dp.soc_points = {}); widen the tolerance or refine the grid",
                criterion.final_soc_tolerance,
                criterion.soc_target(),
                d.soc_points
            )
        }
        Infeasibility::NoAdmissibleControl => {
            format!(
                "{when}: no gear, engine state and torque split meets the demand there within the maps' operating regions and the DP grid (dp.soc_min = {}, dp.soc_max = {}, dp.coolant_min_c = {}, dp.coolant_max_c = {})",
                d.soc_min, d.soc_max, d.coolant_min_c, d.coolant_max_c
            )
        }
        Infeasibility::Penalty => when,
    }
}

/// How many cases' DPs run at once: as many as the memory limit holds
/// (each holds its whole value function and policy), at most one per worker
/// thread and per case.
fn parallel_cases(study: &Study, samples: usize, gears: u8, cases: usize) -> Result<usize, Error> {
    let (_, _, per_case, limit) = check_memory(study, samples, gears)?;
    let by_memory = usize::try_from(limit / per_case.max(1)).unwrap_or(usize::MAX);
    Ok(by_memory
        .min(rayon::current_num_threads())
        .min(cases)
        .max(1))
}

/// Throughput assumed by [`estimate`], state-control evaluations per second.
pub const EVALUATIONS_PER_SECOND: f64 = 1.0e8;
