//! # capsimo-py — the Python package `capsimo`
//!
//! A thin PyO3 layer over the root `capsimo` crate: wrapper functions and
//! classes that hold Rust values, one error-mapping module ([`errors`]), no
//! logic of their own. Built by maturin into the native module
//! `capsimo._capsimo`; the pure Python package in `python/capsimo`
//! re-exports it with type stubs. Long calls (a study, map generation, a
//! cycle simulation) run with the GIL released; Python plants
//! ([`pyplant`]) take it back for each call.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use capsimo::plant::error::TomlProblem;
use capsimo::plant::{
    Cycle, CycleRun, GuardedFactory, InitialState, Observation, PlantFactory, PlantInfo,
    SimulateOptions, Species, StopFlag, simulate_cycle,
};
use capsimo::qsmodel::{GeneratorOptions, MapGenerator, MapGrids, MapSet, Mode, QsError};
use capsimo::{FileProblem, RunOptions, Study, StudyError, run_study_with};

mod convert;
mod errors;
mod interrupt;
mod maps;
mod names;
mod performance;
mod progress;
mod pyplant;
mod results;
mod simulation;
mod sweep;

use convert::{json_to_py, owned1, path_arg, require_file, to_toml};
use errors::Raised;
use maps::{Maps, MapsOwner};
use progress::Progress;
use pyplant::{PyPlantFactory, PyResolver};
use results::{PyCaseResult, StudyResult};
use simulation::{PlantCalls, Simulation};

/// Summaries of the shipped driving cycles, as a list of dicts with `name`,
/// `samples`, `duration_s` (s), `distance_km` (km), `max_speed_kmh` (km/h)
/// and `description`.
#[pyfunction]
fn cycles(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let mut out = Vec::new();
    for name in Cycle::shipped_names() {
        let cycle = Cycle::shipped(name).map_err(|e| errors::cycle(&e))?;
        let row = PyDict::new(py);
        row.set_item("name", name)?;
        row.set_item("samples", cycle.len())?;
        row.set_item("duration_s", cycle.duration_s())?;
        row.set_item("distance_km", cycle.distance_m() / 1000.0)?;
        row.set_item("max_speed_kmh", cycle.max_speed_mps() * 3.6)?;
        row.set_item(
            "description",
            Cycle::shipped_description(name).unwrap_or(""),
        )?;
        out.push(row);
    }
    Ok(out)
}

/// A driving cycle (shipped name or CSV path), optionally resampled at step
/// `h` (s): returns `(time_s, speed_mps, grade)` as three numpy arrays.
#[pyfunction]
#[pyo3(signature = (name_or_path, h=None))]
fn load_cycle<'py>(
    py: Python<'py>,
    name_or_path: &Bound<'py, PyAny>,
    h: Option<f64>,
) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
    let cycle = load_cycle_arg(name_or_path)?;
    let cycle = match h {
        Some(h) => cycle.resample(h).map_err(|e| errors::cycle(&e))?,
        None => cycle,
    };
    pyo3::types::PyTuple::new(
        py,
        [
            owned1(py, cycle.time_s().to_vec()),
            owned1(py, cycle.speed_mps().to_vec()),
            owned1(py, cycle.grade().to_vec()),
        ],
    )
}

fn load_cycle_arg(arg: &Bound<'_, PyAny>) -> PyResult<Cycle> {
    let text = match arg.cast::<PyString>() {
        Ok(s) => s.to_str()?.to_string(),
        Err(_) => path_arg(arg)?.display().to_string(),
    };
    Cycle::load(&text).map_err(|e| errors::cycle(&e))
}

/// A study from a path or a dict.
fn study_arg(study: &Bound<'_, PyAny>, base_dir: Option<PathBuf>) -> PyResult<Study> {
    if let Ok(dict) = study.cast::<PyDict>() {
        let base = match base_dir {
            Some(b) => b,
            None => std::env::current_dir()?,
        };
        let source = base.join("<dict>");
        // A dict that has no TOML rendering is a TOML-level problem of the key.
        let toml_problem = |key: Option<String>, message: String| {
            StudyError::new(
                &source,
                FileProblem::Toml(Box::new(TomlProblem {
                    line: None,
                    column: None,
                    table: None,
                    key,
                    message,
                })),
            )
        };
        let value = to_toml(dict.as_any(), "")
            .map_err(|e| errors::dict_study(&toml_problem(Some(e.key), e.message)))?;
        let text = toml::to_string(&value).map_err(|e| {
            errors::dict_study(&toml_problem(None, format!("cannot render as TOML: {e}")))
        })?;
        return Study::from_toml(&text, &source).map_err(|e| errors::dict_study(&e));
    }
    let path = path_arg(study).map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "study must be a path (str or os.PathLike) or a dict, got {}",
            convert::type_name(study)
        ))
    })?;
    require_file(&path)?;
    Study::load(&path).map_err(|e| errors::to_py(&e.into()))
}

/// Python plants by study name.
fn plants_arg(
    py: Python<'_>,
    plants: Option<&Bound<'_, PyDict>>,
    raised: &Arc<Raised>,
) -> PyResult<HashMap<String, Arc<PyPlantFactory>>> {
    let mut out = HashMap::new();
    if let Some(plants) = plants {
        for (name, class) in plants.iter() {
            let name: String = name.extract()?;
            out.insert(
                name,
                Arc::new(PyPlantFactory::new(py, &class, raised.clone())?),
            );
        }
    }
    Ok(out)
}

/// Runs a whole study: demand, maps (cached), DP per case, verification.
///
/// `study` is a study file path or a dict with the schema of the TOML file
/// (relative paths resolve against `base_dir`, default the current folder).
/// `plants` maps study plant names to Python plant classes (see
/// `capsimo.PlantProtocol`); such entries may omit `file`. `output` writes
/// the HDF5 results file (atomically; nothing is written on error).
/// `progress=True` prints stage lines to stderr; a callable gets
/// `(stage, what)`. A plant or case that fails is recorded in
/// `StudyResult.failures` and the others go on; the run raises only when
/// nothing succeeded, or at the first failure with `strict=True`.
#[pyfunction]
#[pyo3(signature = (study, *, plants=None, base_dir=None, output=None, cache_dir=None, no_cache=false, progress=None, strict=false))]
// One parameter per Python keyword argument (a struct would change the Python API).
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    study: &Bound<'_, PyAny>,
    plants: Option<&Bound<'_, PyDict>>,
    base_dir: Option<PathBuf>,
    output: Option<PathBuf>,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    progress: Option<&Bound<'_, PyAny>>,
    strict: bool,
) -> PyResult<StudyResult> {
    let study = study_arg(study, base_dir)?;
    // Fail before the run, not after it, when the results cannot be written.
    if let Some(path) = &output {
        capsimo::results::check_output(path).map_err(|e| errors::to_py(&e))?;
    }
    let raised = Arc::new(Raised::default());
    let factories = plants_arg(py, plants, &raised)?;
    for name in factories.keys() {
        if !study.file.plants.iter().any(|p| &p.name == name) {
            let names: Vec<&str> = study.file.plants.iter().map(|p| p.name.as_str()).collect();
            return Err(errors::to_py(
                &StudyError::key(
                    &study.path,
                    "plants",
                    format!(
                        "\"{name}\" is not a [[plant]] of the study (plants: {})",
                        names.join(", ")
                    ),
                )
                .into(),
            ));
        }
    }
    let calls_of: Vec<(String, String, Arc<pyplant::CallStats>)> = factories
        .iter()
        .map(|(n, f)| (n.clone(), f.class_name().to_string(), f.stats()))
        .collect();
    let resolver = PyResolver { plants: factories };
    let options = RunOptions {
        cache_dir,
        no_cache,
        stop: StopFlag::new(),
        strict,
    };
    let observer = Progress::new(progress)?;
    let outcome = interrupt::detach_interruptible(py, &options.stop, || {
        let results = run_study_with(&study, &options, &observer, &resolver)?;
        if let Some(path) = &output {
            capsimo::results::write_hdf5(&results, path)?;
        }
        Ok::<_, capsimo::Error>(results)
    })?;
    let results = outcome
        .map_err(|e| errors::chain_plant_cause(py, errors::to_py(&e), e.plant_error(), &raised))?;
    let mut calls: Vec<PlantCalls> = calls_of
        .into_iter()
        .map(|(plant, class_name, stats)| {
            let (calls, python_s) = stats.get();
            PlantCalls {
                plant,
                class_name,
                calls,
                python_s,
            }
        })
        .collect();
    calls.sort_by(|a, b| a.plant.cmp(&b.plant));
    Ok(StudyResult {
        inner: Arc::new(results),
        calls,
    })
}

/// Validates a study and estimates the DP's size, memory and time per case
/// without running it (what `capsimo check --json` prints), as a dict.
#[pyfunction]
#[pyo3(signature = (study, *, base_dir=None))]
fn check<'py>(
    py: Python<'py>,
    study: &Bound<'py, PyAny>,
    base_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let study = study_arg(study, base_dir)?;
    let estimate = py
        .detach(|| capsimo::estimate_study(&study))
        .map_err(|e| errors::to_py(&e))?;
    json_to_py(py, &estimate)
}

/// A plant argument: a plant file (str / os.PathLike) or a Python plant
/// class, behind the contract's guard with its own stop flag.
struct PlantArg {
    guarded: GuardedFactory,
    python: Option<Arc<PyPlantFactory>>,
    /// Raised on `KeyboardInterrupt` (see [`interrupt`]).
    stop: StopFlag,
}

/// A shared Python plant factory as a boxed one.
struct SharedPyFactory(Arc<PyPlantFactory>);

impl PlantFactory for SharedPyFactory {
    fn create(&self) -> Result<Box<dyn capsimo_plant::Plant>, capsimo_plant::PlantError> {
        self.0.create()
    }
    fn max_instances(&self) -> Option<usize> {
        self.0.max_instances()
    }
}

impl PlantArg {
    fn new(py: Python<'_>, plant: &Bound<'_, PyAny>, raised: &Arc<Raised>) -> PyResult<Self> {
        let stop = StopFlag::new();
        if plant.is_instance_of::<PyString>() || plant.hasattr("__fspath__")? {
            let path = path_arg(plant)?;
            require_file(&path)?;
            let factory = py
                .detach(|| capsimo::plant_factory(&path))
                .map_err(|e| errors::to_py(&e))?;
            return Ok(PlantArg {
                guarded: GuardedFactory::new(factory, stop.clone()),
                python: None,
                stop,
            });
        }
        let python = Arc::new(PyPlantFactory::new(py, plant, raised.clone())?);
        Ok(PlantArg {
            guarded: GuardedFactory::new(Box::new(SharedPyFactory(python.clone())), stop.clone()),
            python: Some(python),
            stop,
        })
    }

    fn factory(&self) -> &dyn PlantFactory {
        &self.guarded
    }

    fn calls(&self, plant: &str) -> Vec<PlantCalls> {
        match &self.python {
            None => Vec::new(),
            Some(f) => {
                let (calls, python_s) = f.stats().get();
                vec![PlantCalls {
                    plant: plant.to_string(),
                    class_name: f.class_name().to_string(),
                    calls,
                    python_s,
                }]
            }
        }
    }
}

/// Simulates a plant over a cycle with the plant's own controller (what
/// `capsimo simulate` does). `plant` is a plant file or a Python plant
/// class; `cycle` a shipped name or a CSV path; `t0` the initial coolant
/// temperature (degC), `soc0` the initial soc, `substep_s` the longest
/// `advance` step (s).
#[pyfunction]
#[pyo3(signature = (plant, cycle, *, t0=20.0, soc0=0.5, substep_s=0.05))]
fn simulate(
    py: Python<'_>,
    plant: &Bound<'_, PyAny>,
    cycle: &Bound<'_, PyAny>,
    t0: f64,
    soc0: f64,
    substep_s: f64,
) -> PyResult<Simulation> {
    let raised = Arc::new(Raised::default());
    let arg = PlantArg::new(py, plant, &raised)?;
    let cycle = load_cycle_arg(cycle)?;
    let init = InitialState {
        soc: soc0,
        coolant_temp_c: t0,
        v_veh_mps: 0.0,
    };
    let options = SimulateOptions {
        substep_s,
        ..Default::default()
    };
    let start = Instant::now();
    let outcome = interrupt::detach_interruptible(py, &arg.stop, || {
        let mut p = arg.factory().create()?;
        let info = p.info();
        simulate_cycle(p.as_mut(), &cycle, &init, &options).map(|r| (r, info))
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    let (
        run,
        PlantInfo {
            name,
            reports_battery_power,
            ..
        },
    ) = outcome.map_err(|e| errors::chain_plant_cause(py, errors::plant(&e), Some(&e), &raised))?;
    let summary = PyDict::new(py);
    summary.set_item("plant", &name)?;
    summary.set_item("cycle", cycle.name())?;
    summary.set_item("fuel_g", run.fuel_kg * 1000.0)?;
    summary.set_item("fuel_l_per_100km", run.fuel_l_per_100km())?;
    summary.set_item("distance_km", run.distance_m / 1000.0)?;
    summary.set_item("soc_final", run.soc_final())?;
    summary.set_item("max_speed_error_kmh", run.max_speed_error_mps * 3.6)?;
    summary.set_item("max_speed_error_t_s", run.max_speed_error_t_s)?;
    summary.set_item("t0_c", t0)?;
    summary.set_item("soc0", soc0)?;
    summary.set_item("wall_s", wall_s)?;
    let trajectory = PyDict::new(py);
    for (name, _) in names::simulation() {
        if name == names::BATTERY_POWER.0 && !reports_battery_power {
            continue;
        }
        trajectory.set_item(name, simulation_column(py, &run, name)?)?;
    }
    Ok(Simulation {
        summary: summary.unbind(),
        trajectory: trajectory.unbind(),
        calls: arg.calls(&name),
        wall_s,
    })
}

/// One column of `Simulation.trajectory` by its name in
/// [`names::simulation`]: the demanded speed (m/s), the gear (uint8), the
/// battery power (W) or an observation field (its unit in
/// [`Observation::FIELDS`]).
fn simulation_column<'py>(
    py: Python<'py>,
    run: &CycleRun,
    name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    if name == names::V_DEM.0 {
        return Ok(owned1(py, run.v_dem_mps.clone()));
    }
    if name == names::GEAR {
        let gears: Vec<u8> = run.samples.iter().map(|o| o.gear).collect();
        return Ok(owned1(py, gears));
    }
    if name == names::BATTERY_POWER.0 {
        let power: Vec<f64> = run.samples.iter().map(|o| o.battery_power_w).collect();
        return Ok(owned1(py, power));
    }
    let k = Observation::FIELDS
        .iter()
        .position(|(field, _)| *field == name)
        .ok_or_else(|| errors::CapsimoError::new_err(format!("no observation field `{name}`")))?;
    let values: Vec<f64> = run.samples.iter().map(|o| o.values()[k]).collect();
    Ok(owned1(py, values))
}

/// Generates the quasi-static maps of a plant (what `capsimo maps` does).
///
/// `plant` is a plant file or a Python plant class; `grids` the `[maps]`
/// table of a study as a dict (default grids when None); `threads` the
/// worker count (default: all cores); `fixed_horizon_s` the baseline mode
/// (every point from a reset for that many seconds); `strict` fails on the
/// first point that never settles; `output` saves the maps to HDF5.
#[pyfunction]
#[pyo3(signature = (plant, *, grids=None, threads=None, fixed_horizon_s=None, strict=false, output=None, progress=None))]
// One parameter per Python keyword argument (a struct would change the Python API).
#[allow(clippy::too_many_arguments)]
fn generate_maps(
    py: Python<'_>,
    plant: &Bound<'_, PyAny>,
    grids: Option<&Bound<'_, PyDict>>,
    threads: Option<usize>,
    fixed_horizon_s: Option<f64>,
    strict: bool,
    output: Option<PathBuf>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Maps> {
    let grids = match grids {
        None => MapGrids::default(),
        Some(d) => {
            let value = to_toml(d.as_any(), "").map_err(|e| {
                errors::qs(&QsError::Config {
                    key: e.key,
                    message: e.message,
                })
            })?;
            let text =
                toml::to_string(&value).map_err(|e| errors::MapError::new_err(e.to_string()))?;
            MapGrids::from_toml_str(&text).map_err(|e| errors::qs(&e))?
        }
    };
    let raised = Arc::new(Raised::default());
    let arg = PlantArg::new(py, plant, &raised)?;
    let mode = match fixed_horizon_s {
        Some(horizon_s) => Mode::FixedHorizon { horizon_s },
        None => Mode::Adaptive,
    };
    let options = GeneratorOptions {
        mode,
        threads,
        fail_on_unsettled: strict,
    };
    let observer = Progress::new(progress)?;
    let outcome = interrupt::detach_interruptible(py, &arg.stop, || {
        let generator = MapGenerator::new(arg.factory(), grids, options)?;
        let (maps, report) = generator.generate(&observer)?;
        if let Some(path) = &output {
            maps.save(path, Some(&report))?;
        }
        Ok::<_, QsError>((maps, report))
    })?;
    let (maps, report) = outcome.map_err(|e| {
        let plant = match &e {
            QsError::Plant(p) | QsError::PlantAt { source: p, .. } => Some(&**p),
            _ => None,
        };
        errors::chain_plant_cause(py, errors::qs(&e), plant, &raised)
    })?;
    Ok(Maps {
        owner: MapsOwner::Own(Box::new(maps), Some(Box::new(report))),
    })
}

/// The checksum check of `verify` (true: check; false: skip).
fn verify_of(verify: bool) -> capsimo::results::Verify {
    if verify {
        capsimo::results::Verify::Checksum
    } else {
        capsimo::results::Verify::Skip
    }
}

/// Loads a map file written by `capsimo maps` or `Maps.save`. Its checksum
/// is checked before the file is opened unless `verify` is false (a file
/// edited on purpose); its values are checked either way.
#[pyfunction]
#[pyo3(signature = (path, verify = true))]
fn load_maps(py: Python<'_>, path: PathBuf, verify: bool) -> PyResult<Maps> {
    require_file(&path)?;
    let maps = py
        .detach(|| MapSet::load_with(&path, verify_of(verify)))
        .map_err(|e| match e {
            QsError::Checksum(c) => errors::MapError::new_err(format!(
                "{c}. If the file was edited on purpose, read it unchecked: load_maps(path, verify=False)"
            )),
            e => errors::qs(&e),
        })?;
    Ok(Maps {
        owner: MapsOwner::Own(Box::new(maps), None),
    })
}

/// Reads a results file written by `capsimo run -o` or
/// `StudyResult.to_hdf5` back into a `StudyResult` (figures, trajectories,
/// demand, maps). Values a results file does not store are NaN / None. Its
/// checksum is checked before the file is opened unless `verify` is false
/// (a file edited on purpose).
#[pyfunction]
#[pyo3(signature = (path, verify = true))]
fn load_results(py: Python<'_>, path: PathBuf, verify: bool) -> PyResult<StudyResult> {
    require_file(&path)?;
    let loaded = py
        .detach(|| capsimo::results::read_hdf5_with(&path, verify_of(verify)))
        .map_err(|e| errors::to_py(&e))?;
    Ok(StudyResult {
        inner: Arc::new(loaded),
        calls: Vec::new(),
    })
}

/// The protocol keys, for the Python side's documentation and checks.
fn protocol(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("methods", pyplant::METHODS.to_vec())?;
    d.set_item("observation_keys", pyplant::OBSERVATION_KEYS.to_vec())?;
    d.set_item(
        "engine_out_keys",
        Species::ALL.map(pyplant::engine_out_key).to_vec(),
    )?;
    d.set_item("battery_power_keys", vec![pyplant::BATTERY_POWER_KEY])?;
    Ok(d)
}

/// Sets the command that starts FMU hosts for isolated FMU plants
/// (`capsimo/__init__.py` sets `[sys.executable, "-m", "capsimo._fmu_host"]`).
#[pyfunction]
fn _set_fmu_host_command(program: PathBuf, args: Vec<String>) {
    capsimo::fmu::host::set_host_command(program, args);
}

/// Serves one isolated FMU instance on stdin/stdout until the parent shuts
/// it down (`python -m capsimo._fmu_host`); returns the exit status.
#[pyfunction]
fn _fmu_host_serve(py: Python<'_>) -> i32 {
    #[cfg(unix)]
    let result = py.detach(capsimo::fmu::host::serve_stdio);
    #[cfg(not(unix))]
    let result: Result<(), String> = {
        let _ = py;
        Err("FMU host processes need a Unix system".to_string())
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("capsimo FMU host: {e}");
            1
        }
    }
}

/// The native module `capsimo._capsimo`.
#[pymodule]
fn _capsimo(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<StudyResult>()?;
    m.add_class::<PyCaseResult>()?;
    m.add_class::<Maps>()?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(cycles, m)?)?;
    m.add_function(wrap_pyfunction!(load_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(performance::performance, m)?)?;
    m.add_function(wrap_pyfunction!(generate_maps, m)?)?;
    m.add_function(wrap_pyfunction!(load_maps, m)?)?;
    m.add_function(wrap_pyfunction!(load_results, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_variant, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_table, m)?)?;
    m.add_function(wrap_pyfunction!(_set_fmu_host_command, m)?)?;
    m.add_function(wrap_pyfunction!(_fmu_host_serve, m)?)?;
    m.add("PROTOCOL", protocol(m.py())?)?;
    m.add("SERIES", names::series_dict(m.py())?)?;
    m.add("METRICS", names::metrics())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
