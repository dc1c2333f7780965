//! Sweeps from Python: the plan (every variant's folder written, which are
//! finished), one variant's run (what an executor's task calls), a local run
//! of all, and the table. `capsimo.sweep` (Python) puts them together.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use capsimo_sweep::{
    QuietSweep, Sweep, SweepOptions, Values, columns, run_sweep, run_variant, variant_dir,
    write_tables,
};

use crate::convert::{json_to_py, path_arg, require_file};
use crate::errors;

/// The sweep of study file `study` with output folder `out`.
fn load(py: Python<'_>, study: &Bound<'_, PyAny>, out: &Path) -> PyResult<Sweep> {
    let path = path_arg(study)?;
    require_file(&path)?;
    py.detach(|| Sweep::load(&path, out))
        .map_err(|e| errors::sweep_to_py(&e))
}

/// The sweep's variants, each folder written: a list of dicts `id`,
/// `index`, `parameters` (sweep key -> value), `added_mass_kg` [kg],
/// `folder` and `done` (a previous run finished it; never with `fresh`).
#[pyfunction]
#[pyo3(signature = (study, out, *, fresh=false))]
pub fn sweep_plan<'py>(
    py: Python<'py>,
    study: &Bound<'py, PyAny>,
    out: PathBuf,
    fresh: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let sweep = load(py, study, &out)?;
    let mut rows = Vec::new();
    for v in &sweep.variants {
        let d = PyDict::new(py);
        d.set_item("id", &v.id)?;
        d.set_item("index", v.index)?;
        d.set_item(
            "parameters",
            json_to_py(py, &to_json(&v.parameter_values())?)?,
        )?;
        d.set_item("added_mass_kg", v.added_mass_kg)?;
        d.set_item("folder", variant_dir(&out, &v.id))?;
        d.set_item("done", !fresh && sweep.record_of(v).is_some())?;
        rows.push(d);
    }
    Ok(rows)
}

/// Runs the variant in `folder` (a folder of `sweep_plan`) and writes its
/// `result.json`; returns the record (a dict; a failed variant has its
/// message in `error`). The GIL is released meanwhile.
#[pyfunction]
#[pyo3(signature = (folder, *, cache_dir=None))]
pub fn sweep_variant<'py>(
    py: Python<'py>,
    folder: PathBuf,
    cache_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let options = SweepOptions {
        jobs: 1,
        fresh: true,
        cache_dir,
        write_h5: true,
        stop: capsimo_plant::StopFlag::new(),
    };
    let record = crate::interrupt::detach_interruptible(py, &options.stop, || {
        run_variant(&folder, &options, &capsimo::QuietRun)
    })?
    .map_err(|e| errors::sweep_to_py(&e))?;
    json_to_py(py, &to_json(&record)?)
}

/// A typed record as JSON (for [`json_to_py`]).
fn to_json<T: serde::Serialize>(value: &T) -> PyResult<serde_json::Value> {
    serde_json::to_value(value)
        .map_err(|e| errors::CapsimoError::new_err(format!("cannot encode a sweep record: {e}")))
}

/// Runs every unfinished variant here, `jobs` at a time (what `capsimo
/// sweep` does), and writes the tables; returns `(skipped, failed, wall_s)`.
#[pyfunction]
#[pyo3(signature = (study, out, *, jobs=1, fresh=false, cache_dir=None))]
pub fn sweep_run(
    py: Python<'_>,
    study: &Bound<'_, PyAny>,
    out: PathBuf,
    jobs: usize,
    fresh: bool,
    cache_dir: Option<PathBuf>,
) -> PyResult<(usize, usize, f64)> {
    let sweep = load(py, study, &out)?;
    let options = SweepOptions {
        jobs,
        fresh,
        cache_dir,
        write_h5: true,
        stop: capsimo_plant::StopFlag::new(),
    };
    let outcome = crate::interrupt::detach_interruptible(py, &options.stop, || {
        run_sweep(&sweep, &options, &QuietSweep)
    })?
    .map_err(|e| errors::sweep_to_py(&e))?;
    Ok((outcome.skipped, outcome.failed, outcome.wall_s))
}

/// Writes `sweep.csv` and `sweep.h5` from the finished variants and returns
/// the table as a dict of columns (lists; the columns of `sweep.csv`).
#[pyfunction]
pub fn sweep_table<'py>(
    py: Python<'py>,
    study: &Bound<'py, PyAny>,
    out: PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let sweep = load(py, study, &out)?;
    let records = py
        .detach(|| write_tables(&sweep))
        .map_err(|e| errors::sweep_to_py(&e))?;
    let d = PyDict::new(py);
    for c in columns(&sweep, &records) {
        match c.values {
            Values::Number(v) => d.set_item(&c.name, v)?,
            Values::Text(v) => d.set_item(&c.name, v)?,
        }
    }
    Ok(d)
}
