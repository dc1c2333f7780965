//! `capsimo.Simulation` and the accounting of calls into Python plants.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Calls into one Python plant during a run.
#[derive(Clone)]
pub struct PlantCalls {
    pub plant: String,
    pub class_name: String,
    pub calls: u64,
    pub python_s: f64,
}

/// Calls into Python plants per plant name: dict with `class`, `calls`,
/// `python_s` (time spent in Python, s), `calls_per_s` (calls / python_s)
/// and `share_of_wall` (python_s / wall_s).
pub fn calls_dict<'py>(
    py: Python<'py>,
    calls: &[PlantCalls],
    wall_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for c in calls {
        let d = PyDict::new(py);
        d.set_item("class", &c.class_name)?;
        d.set_item("calls", c.calls)?;
        d.set_item("python_s", c.python_s)?;
        d.set_item(
            "calls_per_s",
            if c.python_s > 0.0 {
                c.calls as f64 / c.python_s
            } else {
                f64::NAN
            },
        )?;
        d.set_item(
            "share_of_wall",
            if wall_s > 0.0 {
                c.python_s / wall_s
            } else {
                f64::NAN
            },
        )?;
        out.set_item(&c.plant, d)?;
    }
    Ok(out)
}

/// A plant simulated over a cycle with its own controller
/// (`capsimo.simulate`).
#[pyclass(module = "capsimo", frozen)]
pub struct Simulation {
    /// The figures `capsimo simulate --json` prints: `plant`, `cycle`,
    /// `fuel_g`, `fuel_l_per_100km`, `distance_km`, `soc_final`,
    /// `max_speed_error_kmh`, `max_speed_error_t_s`, `t0_c`, `soc0`, `wall_s`.
    #[pyo3(get)]
    pub summary: Py<PyDict>,
    /// One value per cycle sample (numpy arrays) with the names and units of
    /// `capsimo.SERIES["simulation"]`: `t` [s], the demanded speed `v_dem`
    /// [m/s], the contract's observation fields (`gear` as uint8) and, for a
    /// plant reporting it, the battery power `battery_power` [W, > 0
    /// discharging].
    #[pyo3(get)]
    pub trajectory: Py<PyDict>,
    /// Calls into a Python plant (empty for a plant file).
    pub calls: Vec<PlantCalls>,
    pub wall_s: f64,
}

#[pymethods]
impl Simulation {
    /// Calls into the Python plant, as `StudyResult.python_plants`.
    #[getter]
    fn python_plants<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        calls_dict(py, &self.calls, self.wall_s)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let s = self.summary.bind(py);
        let get = |k: &str| {
            s.get_item(k)
                .ok()
                .flatten()
                .map(|v| v.to_string())
                .unwrap_or_default()
        };
        format!(
            "<capsimo.Simulation {} on {}: {} g>",
            get("plant"),
            get("cycle"),
            get("fuel_g")
        )
    }
}
