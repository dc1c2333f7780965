//! Running a study: plant → demand and maps → QS model → DP → verification
//! → results (paper Fig. 1).

use std::path::PathBuf;
use std::time::Instant;

use capsimo_hev::Criterion;
use capsimo_plant::{Cycle, GuardedFactory, PlantInfo, StopFlag};

use crate::assess::{asks_assessment, assess_plant};
use crate::cache::MapCache;
use crate::check::check_memory;
use crate::cycles::StudyCycles;
use crate::demand::simulate_demand;
use crate::error::Error;
use crate::observer::RunObserver;
use crate::plants::{FileResolver, PlantResolver, PlantSource};
use crate::results::{
    CaseResult, DemandRun, Failure, MetricBasis, Metrics, PlantAssessment, PlantResults,
    StudyResults,
};
use crate::solve::{CaseJobs, solve_cases};
use crate::study::Study;
use crate::verify::replay;

/// Forward gears of the largest powertrain the DP handles, 1.
const LARGEST_GEARBOX: u8 = 6;
/// Whether the largest powertrain the DP handles has an EM2.
const WITH_EM2: bool = true;

/// Options of a run that are not part of the study.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Folder of the map cache (`None`: `.capsimo-cache` beside the study file).
    pub cache_dir: Option<PathBuf>,
    /// Regenerate maps even when a cached set matches.
    pub no_cache: bool,
    /// Raised to stop the run (e.g. on Ctrl-C): plants stop at their next
    /// call, the DP after its current stage, and the run returns an error
    /// having written nothing (the map cache keeps only complete entries).
    pub stop: StopFlag,
    /// Stop at the first plant or case that fails, with its error. By
    /// default a failed plant or case is recorded in
    /// [`StudyResults::failures`] and the others go on; the run is an error
    /// only when nothing succeeded.
    pub strict: bool,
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
    let result = run_guarded(study, options, observer, resolver);
    // Whatever a stopped plant or DP said, the cause is the stop.
    match result {
        Err(_) if options.stop.is_raised() => Err(Error::Interrupted { stage: "run" }),
        other => other,
    }
}

/// [`run_study_with`] with every plant behind the contract's guard.
fn run_guarded(
    study: &Study,
    options: &RunOptions,
    observer: &dyn RunObserver,
    resolver: &dyn PlantResolver,
) -> Result<StudyResults, Error> {
    let start = Instant::now();
    let f = &study.file;
    let cycles = StudyCycles::load(study)?;
    // Refuse a DP that cannot fit before any simulation starts, sized for
    // the longest cycle and the largest powertrain the DP handles (the
    // plants are not known yet).
    check_memory(study, cycles.longest_intervals(), LARGEST_GEARBOX, WITH_EM2)?;
    let cache = MapCache {
        dir: options
            .cache_dir
            .clone()
            .unwrap_or_else(|| study.base_dir().join(".capsimo-cache")),
        refresh: options.no_cache,
    };
    // The layers of every case's criterion, applied once.
    let criteria = f.criteria();
    let mut failures = Failures::new(options, f.cases.len());
    let mut plants = Vec::with_capacity(f.plants.len());
    let mut sources = Vec::with_capacity(f.plants.len());
    let mut assessments = Vec::new();
    for p in 0..f.plants.len() {
        let (mut assessment, prepared) = prepare_plant(
            study, p, &criteria, &cycles, &cache, options, observer, resolver,
        );
        match prepared {
            Ok(Some((plant, source))) => {
                plants.push(Some(plant));
                sources.push(Some(source));
            }
            // Missed a requirement: reported in its assessment, no DP.
            Ok(None) => {
                plants.push(None);
                sources.push(None);
            }
            Err(f) => {
                failures.record(p, None, f.0, f.1)?;
                if let Some(a) = &mut assessment {
                    a.evaluated = false;
                }
                plants.push(None);
                sources.push(None);
            }
        }
        assessments.extend(assessment);
    }
    let mut cases = Vec::new();
    let jobs = CaseJobs {
        study,
        criteria: &criteria,
        cycles: &cycles,
    };
    for (j, solved) in solve_cases(&jobs, &plants, observer, &options.stop)? {
        let (p, c) = (j / f.cases.len(), j % f.cases.len());
        let (Some(plant), Some(source)) = (&plants[p], &sources[p]) else {
            continue;
        };
        let verified = solved.map_err(|e| failed("dp", e)).and_then(|mut result| {
            verify_case(
                &criteria[j],
                cycles.of(c),
                plant,
                source,
                &mut result,
                observer,
            )
            .map(|()| result)
            .map_err(|e| failed("verify", e))
        });
        match verified {
            Ok(result) => cases.push(result),
            Err(f) => failures.record(p, Some(c), f.0, f.1)?,
        }
    }
    // Plants skipped for their requirements are results, not failures.
    let failures = failures.into_list(study, cases.is_empty() && assessments.is_empty())?;
    let case_cycles = cycles.case_names();
    crate::results::normalise(study, &case_cycles, &mut cases);
    Ok(StudyResults {
        study: study.clone(),
        cycles: cycles.cycles,
        case_cycles,
        plants: plants.into_iter().flatten().collect(),
        cases,
        failures,
        assessments,
        // The study's validation resolved the same [cost] already.
        cost_basis: crate::assess::cost_basis(f).ok().flatten(),
        wall_s: start.elapsed().as_secs_f64(),
        capsimo_version: env!("CARGO_PKG_VERSION").to_string(),
    })
}

/// The stage that failed and its error (boxed: errors are large).
type StageFailure = Box<(&'static str, Error)>;

fn failed(stage: &'static str, error: Error) -> StageFailure {
    Box::new((stage, error))
}

/// A plant's demand run and maps, or `None` when it missed a requirement
/// and is not evaluated (the stage that failed, if one did).
type Prepared = Result<Option<(PlantResults, PlantSource)>, StageFailure>;

/// One plant's assessment (when the study asks for one) and its demand run
/// and maps: everything its cases' DPs need.
#[allow(clippy::too_many_arguments)] // the run's parts, each used once
fn prepare_plant(
    study: &Study,
    p: usize,
    criteria: &[Criterion],
    cycles: &StudyCycles,
    cache: &MapCache,
    options: &RunOptions,
    observer: &dyn RunObserver,
    resolver: &dyn PlantResolver,
) -> (Option<PlantAssessment>, Prepared) {
    let plant = &study.file.plants[p];
    let source = match resolver.resolve(study, plant) {
        Ok(source) => source,
        Err(e) => return (None, Err(failed("plant", e))),
    };
    let source = PlantSource {
        factory: Box::new(
            GuardedFactory::new(source.factory, options.stop.clone())
                .with_call_limit(plant.call_timeout_s),
        ),
        ..source
    };
    // A topology capsimo cannot optimise is refused before any simulation.
    let topology = source.factory.create().and_then(|p| p.info().topology());
    if let Err(e) = topology {
        return (None, Err(failed("plant", e.into())));
    }
    if asks_assessment(&study.file) {
        observer.stage("assessment", &plant.name);
    }
    let assessed = match assess_plant(study, p, source.factory.as_ref()) {
        Ok(assessed) => assessed,
        Err(e) => return (None, Err(failed("assessment", e))),
    };
    let (assessment, skip) = match assessed {
        Some(a) => (Some(a.assessment), a.skip_dp),
        None => (None, false),
    };
    if skip {
        return (assessment, Ok(None));
    }
    let prepared = demand_and_maps(study, p, criteria, cycles, cache, observer, source);
    (assessment, prepared.map(Some))
}

/// Plant `p`'s demand run on each cycle its cases use, and its maps (once:
/// they do not depend on the cycle).
fn demand_and_maps(
    study: &Study,
    p: usize,
    criteria: &[Criterion],
    cycles: &StudyCycles,
    cache: &MapCache,
    observer: &dyn RunObserver,
    source: PlantSource,
) -> Result<(PlantResults, PlantSource), StageFailure> {
    let f = &study.file;
    let plant = &f.plants[p];
    let used = cycles.used();
    let mut demands: Vec<DemandRun> = Vec::with_capacity(used.len());
    let mut info = None;
    for &k in &used {
        let cycle = &cycles.cycles[k];
        // One cycle: the stage names the plant, as before cases had cycles.
        let what = if used.len() > 1 {
            format!("{} / {}", plant.name, cycle.name())
        } else {
            plant.name.clone()
        };
        observer.stage("demand", &what);
        let (facts, demand) = simulate_demand(
            source.factory.as_ref(),
            cycle,
            f.plant_criterion(p).soc0,
            f.max_speed_error_kmh,
            &plant.name,
        )
        .map_err(|e| failed("demand", e))?;
        if info.is_none() {
            check_plant_outputs(study, criteria, p, &facts).map_err(|e| failed("criterion", e))?;
            info = Some(facts);
        }
        demands.push(demand);
    }
    let info = info.ok_or_else(|| {
        failed(
            "demand",
            Error::Internal {
                message: "a study without cases".to_string(),
            },
        )
    })?;
    observer.stage("maps", &plant.name);
    let maps = cache
        .maps(
            &plant.name,
            &source,
            &f.maps_of(p).map_err(|e| failed("maps", e.into()))?,
            observer.maps(),
        )
        .map_err(|e| failed("maps", e))?;
    let results = PlantResults {
        name: plant.name.clone(),
        file: source.file.clone().unwrap_or_default(),
        info,
        demands,
        maps: maps.maps,
        maps_file: maps.file,
        maps_cached: maps.cached,
        maps_wall_s: maps.wall_s,
    };
    Ok((results, source))
}

/// The plants and cases that failed while the rest went on, in study order.
struct Failures {
    /// Stop at the first failure instead ([`RunOptions::strict`]), or the
    /// run was stopped.
    strict: bool,
    stop: StopFlag,
    cases: usize,
    /// (order key, the error, the plant and case indices, the stage).
    failed: Vec<(usize, Error, usize, Option<usize>, &'static str)>,
}

impl Failures {
    fn new(options: &RunOptions, cases: usize) -> Failures {
        Failures {
            strict: options.strict,
            stop: options.stop.clone(),
            cases,
            failed: Vec::new(),
        }
    }

    /// Records that plant `p` (case `c`, or all its cases) failed in `stage`;
    /// the error itself when the run is strict or was stopped.
    fn record(
        &mut self,
        p: usize,
        c: Option<usize>,
        stage: &'static str,
        error: Error,
    ) -> Result<(), Error> {
        // A full disk is nobody's failure, and would fail the rest too.
        if self.strict || self.stop.is_raised() || error.is_disk_full() {
            return Err(error);
        }
        let key = p * (self.cases + 1) + c.map_or(0, |c| c + 1);
        self.failed.push((key, error, p, c, stage));
        Ok(())
    }

    /// The failures in study order; the first one's error when nothing
    /// succeeded (`none_succeeded`).
    fn into_list(mut self, study: &Study, none_succeeded: bool) -> Result<Vec<Failure>, Error> {
        self.failed.sort_by_key(|f| f.0);
        if none_succeeded && !self.failed.is_empty() {
            return Err(self.failed.swap_remove(0).1);
        }
        let f = &study.file;
        Ok(self
            .failed
            .into_iter()
            .map(|(_, error, p, c, stage)| Failure {
                plant: f.plants[p].name.clone(),
                case: c.map(|c| f.cases[c].name.clone()),
                stage: stage.to_string(),
                message: error.to_string(),
            })
            .collect())
    }
}

/// The replay of one case's optimal control in the dynamic plant, and its
/// metrics. Cases are replayed one after another, since a plant factory may
/// hand out a single instance at a time.
fn verify_case(
    criterion: &Criterion,
    cycle: &Cycle,
    plant: &PlantResults,
    source: &PlantSource,
    result: &mut CaseResult,
    observer: &dyn RunObserver,
) -> Result<(), Error> {
    observer.stage("verify", &format!("{} / {}", plant.name, result.case));
    result.verify = replay(
        source.factory.as_ref(),
        cycle,
        &result.trajectory,
        &plant.info,
        result.t0_c,
        criterion.soc0,
    )
    .map_err(|e| match e {
        Error::Plant(source) => Error::PlantFailed {
            plant: plant.name.clone(),
            stage: "verify",
            source,
        },
        other => other,
    })?;
    result
        .verify
        .set_reference(result.fuel_g, result.soc_final, result.soc_value_g);
    let distance_m = plant
        .demand(cycle.name())
        .map_or_else(|| cycle.distance_m(), |d| d.demand.distance_m());
    let basis = MetricBasis {
        plant: &plant.info,
        criterion,
        distance_m,
    };
    result.verify.metrics = Metrics::of(
        basis,
        result.verify.fuel_g,
        result.verify.engine_out_g,
        &result.verify.trace.soc,
    );
    Ok(())
}

/// Refuses, before any map is made, a case whose criterion needs what the
/// plant does not tell (its battery, for electricity and wear terms; an
/// engine-out flow, for an emission term). A plant without a traction
/// battery needs none: it draws no electricity and wears no battery.
fn check_plant_outputs(
    study: &Study,
    criteria: &[Criterion],
    p: usize,
    info: &PlantInfo,
) -> Result<(), Error> {
    let f = &study.file;
    for (c, case) in f.cases.iter().enumerate() {
        let missing = |key, output| Error::MissingPlantOutput {
            plant: f.plants[p].name.clone(),
            case: case.name.clone(),
            key,
            output,
        };
        let criterion = &criteria[p * f.cases.len() + c];
        let battery_unknown = info.parts.battery && info.battery.is_none();
        if let (Some(key), true) = (criterion.needs_battery(), battery_unknown) {
            return Err(missing(
                key,
                "its battery (battery_capacity_ah, battery_nominal_voltage_v)",
            ));
        }
        for (key, species) in criterion.needs_emissions() {
            if !info.emissions.contains(&species) {
                return Err(missing(key, ENGINE_OUT_OUTPUTS[species.index()]));
            }
        }
    }
    Ok(())
}

/// What a plant lacks when it does not report a species, as its plant file
/// or `info()` would name it.
const ENGINE_OUT_OUTPUTS: [&str; 3] = [
    "the engine-out NOx flow (output `nox_flow`; [engine.emissions] of a reference plant)",
    "the engine-out HC flow (output `hc_flow`; [engine.emissions] of a reference plant)",
    "the engine-out CO flow (output `co_flow`; [engine.emissions] of a reference plant)",
];
