//! # capsimo-py — the Python package `capsimo`
//!
//! A thin PyO3 layer over the root `capsimo` crate: wrapper functions and
//! classes that hold Rust values, one error-mapping place, no logic of their
//! own. Built by maturin into the native module `capsimo._capsimo`; the pure
//! Python package in `python/capsimo` re-exports it with type stubs.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use capsimo::plant::Cycle;

pyo3::create_exception!(_capsimo, CapsimoError, PyException, "Base class of every capsimo error.");
pyo3::create_exception!(_capsimo, CycleError, CapsimoError, "A driving cycle name or file is invalid.");

/// Maps a cycle error to `capsimo.CycleError` with the CLI's message.
fn cycle_error(error: capsimo::plant::CycleError) -> PyErr {
    CycleError::new_err(error.to_string())
}

/// Summaries of the shipped driving cycles, as a list of dicts with `name`,
/// `samples`, `duration_s` (s), `distance_km` (km), `max_speed_kmh` (km/h)
/// and `description`.
#[pyfunction]
fn cycles(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let mut out = Vec::new();
    for name in Cycle::shipped_names() {
        let cycle = Cycle::shipped(name).map_err(cycle_error)?;
        let row = PyDict::new(py);
        row.set_item("name", name)?;
        row.set_item("samples", cycle.len())?;
        row.set_item("duration_s", cycle.duration_s())?;
        row.set_item("distance_km", cycle.distance_m() / 1000.0)?;
        row.set_item("max_speed_kmh", cycle.max_speed_mps() * 3.6)?;
        row.set_item("description", Cycle::shipped_description(name).unwrap_or(""))?;
        out.push(row);
    }
    Ok(out)
}

/// A driving cycle (shipped name or CSV path), optionally resampled at step
/// `h` (s): returns `(time_s, speed_mps, grade)` as three lists of floats.
#[pyfunction]
#[pyo3(signature = (name_or_path, h=None))]
fn load_cycle(name_or_path: &str, h: Option<f64>) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut cycle = Cycle::load(name_or_path).map_err(cycle_error)?;
    if let Some(h) = h {
        cycle = cycle.resample(h).map_err(cycle_error)?;
    }
    Ok((cycle.time_s().to_vec(), cycle.speed_mps().to_vec(), cycle.grade().to_vec()))
}

/// The native module `capsimo._capsimo`.
#[pymodule]
fn _capsimo(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CapsimoError", m.py().get_type::<CapsimoError>())?;
    m.add("CycleError", m.py().get_type::<CycleError>())?;
    m.add_function(wrap_pyfunction!(cycles, m)?)?;
    m.add_function(wrap_pyfunction!(load_cycle, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
