//! Running a study: plant → demand and maps → QS model → DP → verification
//! → results (paper Fig. 1).

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use capsimo_hev::{Criterion, HevError, HevProblem, solver};
use capsimo_plant::{Cycle, GuardedFactory, PlantInfo, StopFlag, fuel_l_per_100km};
use rayon::prelude::*;

use crate::assess::{asks_assessment, assess_plant};
use crate::cache::MapCache;
use crate::check::check_memory;
use crate::demand::simulate_demand;
use crate::error::{CaseError, Error, InfeasibleHint};
use crate::observer::{DpProgress, RunObserver};
use crate::plants::{FileResolver, PlantResolver, PlantSource};
use crate::results::{
    CaseResult, Failure, MetricBasis, Metrics, PlantAssessment, PlantResults, Replay, StudyResults,
};
use crate::study::{Case, Study};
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
    let cycle = Cycle::load(&study.cycle_arg())?.resample(f.step_s)?;
    // Refuse a DP that cannot fit before any simulation starts, sized for
    // the largest powertrain the DP handles (the plants are not known yet).
    check_memory(study, cycle.len() - 1, LARGEST_GEARBOX, WITH_EM2)?;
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
            study, p, &criteria, &cycle, &cache, options, observer, resolver,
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
    for (j, solved) in solve_cases(study, &criteria, &plants, observer, &options.stop)? {
        let (p, c) = (j / f.cases.len(), j % f.cases.len());
        let (Some(plant), Some(source)) = (&plants[p], &sources[p]) else {
            continue;
        };
        let verified = solved.map_err(|e| failed("dp", e)).and_then(|mut result| {
            verify_case(&criteria[j], &cycle, plant, source, &mut result, observer)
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
    normalise(study, &mut cases)?;
    Ok(StudyResults {
        study: study.clone(),
        cycle,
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

/// Each job's outcome (`plant * cases + case`), in study order.
type CaseOutcomes = Vec<(usize, Result<CaseResult, Error>)>;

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
    cycle: &Cycle,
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
    let prepared = demand_and_maps(study, p, criteria, cycle, cache, observer, source);
    (assessment, prepared.map(Some))
}

/// Plant `p`'s demand run and maps.
fn demand_and_maps(
    study: &Study,
    p: usize,
    criteria: &[Criterion],
    cycle: &Cycle,
    cache: &MapCache,
    observer: &dyn RunObserver,
    source: PlantSource,
) -> Result<(PlantResults, PlantSource), StageFailure> {
    let f = &study.file;
    let plant = &f.plants[p];
    observer.stage("demand", &plant.name);
    let (info, demand) = simulate_demand(
        source.factory.as_ref(),
        cycle,
        f.plant_criterion(p).soc0,
        f.max_speed_error_kmh,
        &plant.name,
    )
    .map_err(|e| failed("demand", e))?;
    check_plant_outputs(study, criteria, p, &info).map_err(|e| failed("criterion", e))?;
    observer.stage("maps", &plant.name);
    let maps = cache
        .maps(&plant.name, &source, &f.maps, observer.maps())
        .map_err(|e| failed("maps", e))?;
    let results = PlantResults {
        name: plant.name.clone(),
        file: source.file.clone().unwrap_or_default(),
        info,
        demand,
        maps: maps.maps,
        maps_file: maps.file,
        maps_cached: maps.cached,
        maps_wall_s: maps.wall_s,
    };
    Ok((results, source))
}

/// Fuel relative to the baseline case; NaN for every case when the
/// baseline failed (the report says so, [`StudyResults::baseline_failed`]).
fn normalise(study: &Study, cases: &mut [CaseResult]) -> Result<(), Error> {
    let f = &study.file;
    let (bp, bc) = study.baseline()?;
    let (plant, case) = (&f.plants[bp].name, &f.cases[bc].name);
    let base = cases
        .iter()
        .find(|c| &c.plant == plant && &c.case == case)
        .map_or(f64::NAN, |c| c.fuel_g);
    for c in cases {
        c.normalized = c.fuel_g / base;
    }
    Ok(())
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

/// The DP of every (plant, case) of the plants that are ready, several at
/// once where memory allows (each also runs in parallel inside); a result
/// per job (`plant * cases + case`), in study order. Cases of a plant whose
/// criteria need the same backward pass (they differ only in the initial
/// state) share one value function.
fn solve_cases(
    study: &Study,
    criteria: &[Criterion],
    plants: &[Option<PlantResults>],
    observer: &dyn RunObserver,
    stop: &StopFlag,
) -> Result<CaseOutcomes, Error> {
    let f = &study.file;
    let ready: Vec<bool> = plants.iter().map(Option::is_some).collect();
    let groups = backward_groups(criteria, f.cases.len(), &ready);
    let alive = || plants.iter().flatten();
    let gears = alive().map(|p| p.info.gears).max().unwrap_or(1);
    let has_em2 = alive().any(|p| p.info.parts.em2);
    let samples = alive().next().map_or(0, |p| p.demand.demand.len());
    let lanes = parallel_cases(study, samples, gears, has_em2, groups.len())?;
    // Each lane takes the next group as it gets free (groups differ in cost).
    let next = AtomicUsize::new(0);
    let mut solved: CaseOutcomes = (0..lanes)
        .into_par_iter()
        .flat_map_iter(|_| {
            let mut done = Vec::new();
            loop {
                let g = next.fetch_add(1, Ordering::Relaxed);
                let Some(group) = groups.get(g) else {
                    break done;
                };
                let Some(plant) = &plants[group.plant] else {
                    continue;
                };
                let results = solve_group(study, criteria, plant, group, observer, stop);
                let jobs = group.cases.iter().map(|&c| group.plant * f.cases.len() + c);
                done.extend(jobs.zip(results));
            }
        })
        .collect();
    solved.sort_by_key(|(j, _)| *j);
    Ok(solved)
}

/// The cases of one plant that one backward pass serves (indices into the
/// study's cases, in study order).
struct BackwardGroup {
    plant: usize,
    cases: Vec<usize>,
}

/// Groups the cases of every plant that is `ready` by the backward pass
/// they need ([`Criterion::same_backward`]), in study order.
fn backward_groups(criteria: &[Criterion], cases: usize, ready: &[bool]) -> Vec<BackwardGroup> {
    let mut groups = Vec::new();
    for plant in (0..ready.len()).filter(|&p| ready[p]) {
        let first = groups.len();
        let of = |c: usize| &criteria[plant * cases + c];
        for c in 0..cases {
            let shared = groups[first..]
                .iter_mut()
                .find(|g: &&mut BackwardGroup| of(g.cases[0]).same_backward(of(c)));
            match shared {
                Some(g) => g.cases.push(c),
                None => groups.push(BackwardGroup {
                    plant,
                    cases: vec![c],
                }),
            }
        }
    }
    groups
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
    let basis = MetricBasis {
        plant: &plant.info,
        criterion,
        distance_m: plant.demand.demand.distance_m(),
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
/// engine-out flow, for an emission term).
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
        if let (Some(key), None) = (criterion.needs_battery(), info.battery) {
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

/// Solves the DP of one plant's cases that share a backward pass: one
/// backward pass, then one forward pass per case; a result per case. The
/// first case's DP wall includes the backward pass, the others' only their
/// forward pass (and name the first in `dp_backward_from`).
fn solve_group(
    study: &Study,
    criteria: &[Criterion],
    plant: &PlantResults,
    group: &BackwardGroup,
    observer: &dyn RunObserver,
    stop: &StopFlag,
) -> Vec<Result<CaseResult, Error>> {
    let f = &study.file;
    let cases: Vec<&Case> = group.cases.iter().map(|&c| &f.cases[c]).collect();
    let first = cases[0];
    observer.stage("dp", &format!("{} / {}", plant.name, first.name));
    let of = |n: usize| criteria[group.plant * f.cases.len() + group.cases[n]];
    let criterion = of(0);
    let fail = |case: &Case, e: capsimo_dp::DpError| {
        let hint = infeasible_hint(&e, study, &criterion, plant.demand.demand.h_s);
        Error::from(CaseError {
            plant: plant.name.clone(),
            case: case.name.clone(),
            error: e,
            hint,
        })
    };
    let made = HevProblem::new(&plant.maps, plant.demand.demand.clone(), criterion, f.dp)
        .map(|p| p.with_plant_facts(plant.info.fuel_density_kg_per_m3, plant.info.battery))
        .and_then(|p| Ok((p, solver(&f.dp)?)));
    let problem = match made {
        Ok(p) => p,
        Err(e) => return cases.iter().map(|_| Err(Error::from(e.clone()))).collect(),
    };
    let (problem, solver) = problem;
    let start = Instant::now();
    let mut progress = DpProgress {
        observer,
        plant: &plant.name,
        case: &first.name,
        every: 1,
        stop,
    };
    let value = match problem.backward(&solver, &mut progress) {
        Ok(v) => v,
        Err(e) => {
            return cases
                .iter()
                .map(|case| Err(fail(case, e.clone())))
                .collect();
        }
    };
    let mut clock = start;
    cases
        .iter()
        .enumerate()
        .map(|(n, case)| {
            if n > 0 {
                observer.stage("dp", &format!("{} / {}", plant.name, case.name));
                clock = Instant::now();
            }
            let soc0 = of(n).soc0;
            let optimum = problem
                .optimum_from(&value, case.t0_c, soc0)
                .map_err(|e| match e {
                    HevError::Dp(e) => fail(case, e),
                    other => Error::Internal {
                        message: other.to_string(),
                    },
                })?;
            let dp_wall_s = clock.elapsed().as_secs_f64();
            observer.dp_done(&plant.name, &case.name, dp_wall_s);
            let solved = Solved {
                optimum,
                dp_wall_s,
                dp_backward_from: (n > 0).then(|| first.name.clone()),
            };
            Ok(case_result(&problem, &solver, &value, plant, case, solved))
        })
        .collect()
}

/// One case's optimum as the DP left it.
struct Solved {
    optimum: capsimo_hev::Optimum,
    /// The case's DP wall time, s.
    dp_wall_s: f64,
    /// The case whose backward pass it reused, if any.
    dp_backward_from: Option<String>,
}

/// The result of one case from its optimum.
fn case_result<M: capsimo_qsmodel::PowertrainMaps>(
    problem: &HevProblem<'_, M>,
    solver: &capsimo_dp::Solver,
    value: &capsimo_dp::ValueFunction,
    plant: &PlantResults,
    case: &Case,
    solved: Solved,
) -> CaseResult {
    let Solved {
        optimum,
        dp_wall_s,
        dp_backward_from,
    } = solved;
    let trajectory = optimum.trajectory;
    let demand = problem.demand();
    let fuel_g = trajectory.fuel_g(demand.h_s);
    CaseResult {
        plant: plant.name.clone(),
        case: case.name.clone(),
        t0_c: case.t0_c,
        fuel_g,
        fuel_l_per_100km: fuel_l_per_100km(
            fuel_g / 1000.0,
            plant.info.fuel_density_kg_per_m3,
            demand.distance_m(),
        ),
        normalized: f64::NAN,
        soc_final: *trajectory.soc.last().unwrap_or(&problem.criterion().soc0),
        engine_starts: trajectory.engine_starts(),
        gear_shifts: trajectory.gear_shifts(),
        cost: optimum.cost,
        soc_value_g: optimum.soc_value_g,
        metrics: Metrics::of(
            MetricBasis {
                plant: &plant.info,
                criterion: problem.criterion(),
                distance_m: demand.distance_m(),
            },
            fuel_g,
            trajectory.engine_out_g(demand.h_s),
            &trajectory.soc,
        ),
        verify: Replay::default(),
        dp_wall_s,
        dp_backward_from,
        dp_memory_bytes: solver.estimate_memory(problem).bytes,
        dp_evaluations_per_s: value.stats().evaluations_per_second(),
        trajectory,
    }
}

/// Says what an infeasible DP means for the study: the sample and time of
/// the stage, and which study keys set the constraint that failed.
fn infeasible_hint(
    error: &capsimo_dp::DpError,
    study: &Study,
    criterion: &Criterion,
    h_s: f64,
) -> Option<InfeasibleHint> {
    use capsimo_dp::Infeasibility;
    let capsimo_dp::DpError::Infeasible {
        stage, constraint, ..
    } = error
    else {
        return None;
    };
    let d = &study.file.dp;
    let (stage, sample) = (*stage, stage / 2);
    let t_s = sample as f64 * h_s;
    Some(match constraint {
        Infeasibility::FinalSet => {
            let (lo, hi) = criterion.final_window();
            InfeasibleHint::FinalWindow {
                stage,
                sample,
                t_s,
                mode: criterion.final_soc,
                lo,
                hi,
                tolerance: criterion.final_soc_tolerance,
                soc_step: d.soc_step(),
                soc_points: d.soc_points,
            }
        }
        Infeasibility::NoAdmissibleControl => InfeasibleHint::NoControl {
            stage,
            sample,
            t_s,
            soc_min: d.soc_min,
            soc_max: d.soc_max,
            coolant_min_c: d.coolant_min_c,
            coolant_max_c: d.coolant_max_c,
        },
        Infeasibility::Penalty => InfeasibleHint::Penalty { stage, sample, t_s },
    })
}

/// How many cases' DPs run at once: as many as the memory limit holds
/// (each holds its whole value function and policy), at most one per worker
/// thread and per case.
fn parallel_cases(
    study: &Study,
    samples: usize,
    gears: u8,
    has_em2: bool,
    cases: usize,
) -> Result<usize, Error> {
    let per_case = check_memory(study, samples, gears, has_em2)?.memory.bytes;
    let limit = study.file.dp.memory_limit_bytes();
    let by_memory = usize::try_from(limit / per_case.max(1)).unwrap_or(usize::MAX);
    Ok(by_memory
        .min(rayon::current_num_threads())
        .min(cases)
        .max(1))
}
