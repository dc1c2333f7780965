//! The DP of a study's cases: grouped by the backward pass they can share
//! (same plant, same cycle, criteria needing the same value function),
//! several groups at once where memory allows.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use capsimo_hev::{Criterion, HevError, HevProblem, solver};
use capsimo_plant::{StopFlag, fuel_l_per_100km};
use rayon::prelude::*;

use crate::check::check_memory;
use crate::cycles::StudyCycles;
use crate::error::{CaseError, Error, InfeasibleHint};
use crate::observer::{DpProgress, RunObserver};
use crate::results::{CaseResult, DemandRun, MetricBasis, Metrics, PlantResults, Replay};
use crate::study::{Case, Study};

/// Each job's outcome (`plant * cases + case`), in study order.
pub type CaseOutcomes = Vec<(usize, Result<CaseResult, Error>)>;

/// What every case's DP needs from the study: the study, the criterion of
/// every (plant, case) (plant-major) and the cycles.
pub struct CaseJobs<'a> {
    /// The study.
    pub study: &'a Study,
    /// The criterion of every (plant, case), index `plant * cases + case`.
    pub criteria: &'a [Criterion],
    /// The study's cycles and each case's.
    pub cycles: &'a StudyCycles,
}

/// The DP of every (plant, case) of the plants that are ready, several at
/// once where memory allows (each also runs in parallel inside); a result
/// per job (`plant * cases + case`), in study order. Cases of a plant whose
/// criteria need the same backward pass (they differ only in the initial
/// state) share one value function.
pub fn solve_cases(
    jobs: &CaseJobs<'_>,
    plants: &[Option<PlantResults>],
    observer: &dyn RunObserver,
    stop: &StopFlag,
) -> Result<CaseOutcomes, Error> {
    let (study, criteria) = (jobs.study, jobs.criteria);
    let f = &study.file;
    let ready: Vec<bool> = plants.iter().map(Option::is_some).collect();
    let groups = backward_groups(criteria, &jobs.cycles.of_case, &ready);
    let alive = || plants.iter().flatten();
    let gears = alive().map(|p| p.info.gears).max().unwrap_or(1);
    let has_em2 = alive().any(|p| p.info.parts.em2);
    // Sized for the longest demand: every lane may get it.
    let samples = alive()
        .flat_map(|p| p.demands.iter().map(|d| d.demand.len()))
        .max()
        .unwrap_or(0);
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
                let demand = plant.demand(jobs.cycles.cycles[group.cycle].name());
                let results = match demand {
                    Some(demand) => solve_group(jobs, plant, demand, group, observer, stop),
                    None => group.cases.iter().map(|_| Err(no_demand(plant))).collect(),
                };
                let jobs = group.cases.iter().map(|&c| group.plant * f.cases.len() + c);
                done.extend(jobs.zip(results));
            }
        })
        .collect();
    solved.sort_by_key(|(j, _)| *j);
    Ok(solved)
}

/// The error of a plant without a demand on a case's cycle (the run makes
/// one for every cycle a case uses).
fn no_demand(plant: &PlantResults) -> Error {
    Error::Internal {
        message: format!("plant \"{}\" has no demand on a case's cycle", plant.name),
    }
}

/// The cases of one plant on one cycle that one backward pass serves
/// (indices into the study's cases, in study order).
#[derive(Debug, PartialEq)]
pub struct BackwardGroup {
    /// The plant's index.
    pub plant: usize,
    /// The cycle's index ([`StudyCycles::cycles`]).
    pub cycle: usize,
    /// The cases' indices.
    pub cases: Vec<usize>,
}

/// Groups the cases of every plant that is `ready` by the backward pass
/// they need: the same cycle (`of_case`: each case's cycle index) and
/// criteria needing the same value function ([`Criterion::same_backward`]),
/// in study order.
pub fn backward_groups(
    criteria: &[Criterion],
    of_case: &[usize],
    ready: &[bool],
) -> Vec<BackwardGroup> {
    let cases = of_case.len();
    let mut groups = Vec::new();
    for plant in (0..ready.len()).filter(|&p| ready[p]) {
        let first = groups.len();
        let of = |c: usize| &criteria[plant * cases + c];
        for (c, &cycle) in of_case.iter().enumerate() {
            let shared = groups[first..].iter_mut().find(|g: &&mut BackwardGroup| {
                g.cycle == cycle && of(g.cases[0]).same_backward(of(c))
            });
            match shared {
                Some(g) => g.cases.push(c),
                None => groups.push(BackwardGroup {
                    plant,
                    cycle,
                    cases: vec![c],
                }),
            }
        }
    }
    groups
}

/// Solves the DP of one plant's cases that share a backward pass: one
/// backward pass, then one forward pass per case; a result per case. The
/// first case's DP wall includes the backward pass, the others' only their
/// forward pass (and name the first in `dp_backward_from`).
fn solve_group(
    jobs: &CaseJobs<'_>,
    plant: &PlantResults,
    demand: &DemandRun,
    group: &BackwardGroup,
    observer: &dyn RunObserver,
    stop: &StopFlag,
) -> Vec<Result<CaseResult, Error>> {
    let (study, criteria) = (jobs.study, jobs.criteria);
    let f = &study.file;
    let cases: Vec<&Case> = group.cases.iter().map(|&c| &f.cases[c]).collect();
    let first = cases[0];
    observer.stage("dp", &format!("{} / {}", plant.name, first.name));
    let of = |n: usize| criteria[group.plant * f.cases.len() + group.cases[n]];
    let criterion = of(0);
    let fail = |case: &Case, e: capsimo_dp::DpError| {
        let hint = infeasible_hint(&e, study, &criterion, demand.demand.h_s);
        Error::from(CaseError {
            plant: plant.name.clone(),
            case: case.name.clone(),
            error: e,
            hint,
        })
    };
    let made = HevProblem::new(&plant.maps, demand.demand.clone(), criterion, f.dp)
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
            let on = (plant, demand.cycle.as_str());
            Ok(case_result(&problem, &solver, &value, on, case, solved))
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
    (plant, cycle): (&PlantResults, &str),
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
        cycle: cycle.to_string(),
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

/// How many groups' DPs run at once: as many as the memory limit holds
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
