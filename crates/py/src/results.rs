//! `capsimo.StudyResult` and `capsimo.CaseResult`: thin wrappers that hold
//! the Rust [`StudyResults`] (of a run or read from a file — the same type)
//! and hand out numpy views of them (no copies) and dicts of their summaries.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use capsimo::results::report;
use capsimo::{CaseResult, StudyResults};

use crate::convert::{json_to_py, view1};
use crate::errors;
use crate::maps::{Maps, MapsOwner};
use crate::names;
use crate::simulation::{PlantCalls, calls_dict};

/// The results of a study: per-case figures and trajectories, per-plant
/// demand and maps. Returned by `capsimo.run` and `capsimo.load_results`.
#[pyclass(module = "capsimo", frozen)]
pub struct StudyResult {
    pub inner: Arc<StudyResults>,
    pub calls: Vec<PlantCalls>,
}

impl StudyResult {
    fn plant_index(&self, name: &str) -> PyResult<usize> {
        let r = &self.inner;
        r.plants.iter().position(|p| p.name == name).ok_or_else(|| {
            let names: Vec<&str> = r.plants.iter().map(|p| p.name.as_str()).collect();
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no plant \"{name}\" in these results (plants: {})",
                names.join(", ")
            ))
        })
    }
}

#[pymethods]
impl StudyResult {
    /// The summary as a dict: exactly the object `capsimo run --json` prints
    /// (`study`, `cycle`, `cycles`, `cases`, `plants`, `wall_s`). For loaded results,
    /// values a results file does not store are None.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &report::summary_json(&self.inner))
    }

    /// The cases in study order (plant-major), as `CaseResult` objects.
    #[getter]
    fn cases(&self) -> Vec<PyCaseResult> {
        (0..self.inner.cases.len())
            .map(|index| PyCaseResult {
                owner: self.inner.clone(),
                index,
            })
            .collect()
    }

    /// The result of one (plant, case).
    fn case(&self, plant: &str, case: &str) -> PyResult<PyCaseResult> {
        let index = self
            .inner
            .cases
            .iter()
            .position(|c| c.plant == plant && c.case == case)
            .ok_or_else(|| {
                let why = self.inner.failure(plant, case).map_or(String::new(), |f| {
                    format!(": it failed in {}: {}", f.stage, f.message)
                });
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "no case \"{plant}/{case}\" in these results{why}"
                ))
            })?;
        Ok(PyCaseResult {
            owner: self.inner.clone(),
            index,
        })
    }

    /// The plants and cases that failed while the others went on, in study
    /// order: dicts `{plant, case (None: the whole plant), stage, message}`
    /// (empty when everything succeeded).
    #[getter]
    fn failures<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let list = serde_json::to_value(&self.inner.failures)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &list)
    }

    /// Every plant's assessment (`[performance]`, `[requirements]`,
    /// `[cost]`), in study order: dicts `{plant, ratings, performance,
    /// performance_errors?, performance_wall_s, meets_requirements, missed,
    /// evaluated, component_cost}` (empty when the study asks for none).
    #[getter]
    fn assessments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let list = serde_json::to_value(&self.inner.assessments)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &list)
    }

    /// The pricing of the component costs: `{preset, dollar_year, source,
    /// coefficients}`, or None without `[cost]`.
    #[getter]
    fn cost_basis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let basis = serde_json::to_value(&self.inner.cost_basis)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &basis)
    }

    /// Names of the plants, in study order.
    #[getter]
    fn plants(&self) -> Vec<String> {
        self.inner.plants.iter().map(|p| p.name.clone()).collect()
    }

    /// The study as TOML text (for a dict study, its TOML rendering).
    #[getter]
    fn study_toml(&self) -> &str {
        &self.inner.study.text
    }

    /// Wall time of the run, s.
    #[getter]
    fn wall_s(&self) -> f64 {
        self.inner.wall_s
    }

    /// The QS maps of `plant` (a `Maps` object).
    fn maps(&self, plant: &str) -> PyResult<Maps> {
        let i = self.plant_index(plant)?;
        Ok(Maps {
            owner: MapsOwner::Results(self.inner.clone(), i),
        })
    }

    /// The demand of `plant` on a cycle (by name, default its first: the
    /// study's cycle when a case runs on it): dict of numpy arrays `t` [s],
    /// `v_veh` [m/s], `f_veh` [N] per cycle sample (forward simulation) and
    /// `v_interval` [m/s], `f_interval` [N] per interval (the QS demand).
    #[pyo3(signature = (plant, cycle=None))]
    fn demand<'py>(
        slf: &Bound<'py, Self>,
        plant: &str,
        cycle: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let this = slf.get();
        let i = this.plant_index(plant)?;
        let results = &this.inner;
        let demands = &results.plants[i].demands;
        let found = match cycle {
            Some(name) => demands.iter().find(|d| d.cycle == name),
            None => demands.first(),
        };
        let p = found.ok_or_else(|| {
            let names: Vec<&str> = demands.iter().map(|d| d.cycle.as_str()).collect();
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no demand of plant \"{plant}\" on cycle \"{}\" in these results (its cycles: {})",
                cycle.unwrap_or_default(),
                names.join(", ")
            ))
        })?;
        let times = results
            .cycle_named(&p.cycle)
            .map_or(&[][..], |c| c.time_s());
        let d: [&[f64]; 5] = [
            times,
            &p.v_samples_mps,
            &p.f_samples_n,
            &p.demand.v_mps,
            &p.demand.f_n,
        ];
        let out = PyDict::new(slf.py());
        let owner = slf.as_any();
        for (name, data) in ["t", "v_veh", "f_veh", "v_interval", "f_interval"]
            .into_iter()
            .zip(d)
        {
            // SAFETY: the data live in `self.inner` (an immutable Arc) that `owner` keeps alive.
            out.set_item(name, unsafe { view1(owner, data)? })?;
        }
        Ok(out)
    }

    /// The study's cycle (its `cycle` key) resampled at the study's step:
    /// dict with `name` and numpy arrays `t` [s], `v_dem` [m/s], `grade` [1].
    #[getter]
    fn cycle<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        cycle_dict(slf, 0)
    }

    /// Every cycle of the study (its own first, then each other one a case
    /// names), each a dict as `cycle`.
    #[getter]
    fn cycles<'py>(slf: &Bound<'py, Self>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        (0..slf.get().inner.cycles.len())
            .map(|k| cycle_dict(slf, k))
            .collect()
    }

    /// Writes the results to an HDF5 file (the layout of `capsimo run -o`),
    /// atomically: on error nothing is left behind.
    fn to_hdf5(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let inner = self.inner.clone();
        py.detach(move || capsimo::results::write_hdf5(&inner, &path))
            .map_err(|e| errors::to_py(&e))
    }

    /// The paper's Table 1 as text (normalised fuel per plant and case and
    /// the improvement in %), as `capsimo run` prints it.
    fn table(&self) -> String {
        report::table1(&self.inner)
    }

    /// Per-case details as text (fuel, soc, switching, replay, DP time), as
    /// `capsimo run` prints them.
    fn details(&self) -> String {
        report::details(&self.inner)
    }

    /// Calls into Python plants during the run, per plant name: dict with
    /// `class`, `calls`, `python_s` (time spent in Python, s), `calls_per_s`
    /// (calls / python_s) and `share_of_wall` (python_s / wall_s).
    #[getter]
    fn python_plants<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        calls_dict(py, &self.calls, self.wall_s())
    }

    fn __repr__(&self) -> String {
        let cases = &self.inner.cases;
        let fuel: Vec<String> = cases
            .iter()
            .map(|c| format!("{}/{}: {:.1} g", c.plant, c.case, c.fuel_g))
            .collect();
        format!(
            "<capsimo.StudyResult {} cases: {}>",
            cases.len(),
            fuel.join(", ")
        )
    }
}

/// Cycle `k` of the results as a dict: `name` and numpy views `t` [s],
/// `v_dem` [m/s], `grade` [1].
fn cycle_dict<'py>(slf: &Bound<'py, StudyResult>, k: usize) -> PyResult<Bound<'py, PyDict>> {
    let cycle = &slf.get().inner.cycles[k];
    let out = PyDict::new(slf.py());
    out.set_item("name", cycle.name())?;
    let owner = slf.as_any();
    // SAFETY: the cycle lives in `self.inner` (an immutable Arc) that `owner` keeps alive.
    unsafe {
        out.set_item("t", view1(owner, cycle.time_s())?)?;
        out.set_item("v_dem", view1(owner, cycle.speed_mps())?)?;
        out.set_item("grade", view1(owner, cycle.grade())?)?;
    }
    Ok(out)
}

/// One (plant, case) of a study: figures as attributes, the optimal
/// trajectory as numpy arrays.
#[pyclass(module = "capsimo", name = "CaseResult", frozen)]
pub struct PyCaseResult {
    owner: Arc<StudyResults>,
    index: usize,
}

impl PyCaseResult {
    fn get(&self) -> &CaseResult {
        &self.owner.cases[self.index]
    }
}

#[pymethods]
impl PyCaseResult {
    /// Plant name.
    #[getter]
    fn plant(&self) -> &str {
        &self.get().plant
    }
    /// Case name.
    #[getter]
    fn case(&self) -> &str {
        &self.get().case
    }
    /// The name of the case's cycle (one of `StudyResult.cycles`).
    #[getter]
    fn cycle(&self) -> &str {
        &self.get().cycle
    }
    /// Initial coolant temperature, degC.
    #[getter]
    fn t0_c(&self) -> f64 {
        self.get().t0_c
    }
    /// Optimal fuel, g.
    #[getter]
    fn fuel_g(&self) -> f64 {
        self.get().fuel_g
    }
    /// Optimal fuel per distance, L/100 km.
    #[getter]
    fn fuel_l_per_100km(&self) -> f64 {
        self.get().fuel_l_per_100km
    }
    /// Fuel relative to the case's baseline on its cycle (NaN when the
    /// baseline did not run).
    #[getter]
    fn normalized(&self) -> f64 {
        self.get().normalized
    }
    /// Final soc of the optimal trajectory.
    #[getter]
    fn soc_final(&self) -> f64 {
        self.get().soc_final
    }
    /// Engine starts of the optimal trajectory.
    #[getter]
    fn engine_starts(&self) -> usize {
        self.get().engine_starts
    }
    /// Gear shifts of the optimal trajectory.
    #[getter]
    fn gear_shifts(&self) -> usize {
        self.get().gear_shifts
    }
    /// Total DP cost (criterion eq. 6 plus the terminal cost).
    #[getter]
    fn cost(&self) -> f64 {
        self.get().cost
    }
    /// DP wall time, s: backward and forward pass, or only the forward pass
    /// when the value function came from another case (`dp_backward_from`).
    #[getter]
    fn dp_wall_s(&self) -> f64 {
        self.get().dp_wall_s
    }
    /// The case of the same plant whose backward pass this case reused (its
    /// criterion needs the same value function), or None.
    #[getter]
    fn dp_backward_from(&self) -> Option<String> {
        self.get().dp_backward_from.clone()
    }
    /// Marginal value of charge from the DP, g of fuel per unit soc (NaN
    /// when unknown, e.g. for a results file without it).
    #[getter]
    fn soc_value_g(&self) -> f64 {
        self.get().soc_value_g
    }
    /// The replay of the optimal control in the dynamic plant: dict with
    /// `fuel_g` [g], `discrepancy_pct` [%], `soc_final` [1],
    /// `soc_difference` [1] (replay - QS), `fuel_soc_corrected_g` [g]
    /// (`fuel_g - soc_value_g * soc_difference`),
    /// `corrected_discrepancy_pct` [%], `max_speed_error_kmh` [km/h],
    /// `split_forced` (bool), `metrics` (as [`metrics`], measured in the
    /// replay). NaN figures are None.
    #[getter]
    fn verify<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &report::case_json(&self.owner, self.get())["verify"])
    }
    /// Every metric of the optimum, whatever the criterion optimised: dict
    /// with the names of `capsimo.METRICS` (fuel g and L/100 km, CO2 g and
    /// g/km, engine-out NOx, HC, CO g and g/km, battery throughput A·h, net
    /// electricity kWh drawn from the battery, energy cost in money units);
    /// a key is absent where the plant lacks what it needs (its battery
    /// facts, an engine-out flow). The replay's are in `verify["metrics"]`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &report::case_json(&self.owner, self.get())["metrics"])
    }
    /// This case's entry of the study summary (a dict).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &report::case_json(&self.owner, self.get()))
    }

    /// The optimal trajectory: dict of read-only numpy arrays (views, no
    /// copy), one value per interval of the cycle (`soc` and `coolant_temp`:
    /// N+1), with the names and units of `capsimo.SERIES["trajectory"]`;
    /// `gear` is uint8 (0 = neutral), `engine_on` bool.
    #[getter]
    fn trajectory<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let t = &slf.get().get().trajectory;
        let owner = slf.as_any();
        let out = PyDict::new(slf.py());
        // SAFETY: the trajectory lives in the immutable Arc that `owner` holds.
        unsafe {
            for (name, _, data) in t.real_series() {
                out.set_item(name, view1(owner, data)?)?;
            }
            let [(gear, _), (engine_on, _)] = names::TRAJECTORY_DISCRETE;
            out.set_item(gear, view1(owner, &t.gear)?)?;
            out.set_item(engine_on, view1(owner, &t.engine_on)?)?;
        }
        Ok(out)
    }

    /// The replay of the optimal control in the dynamic plant, sample by
    /// sample: dict of read-only numpy arrays (views, no copy), one value
    /// per sample time (N+1, like the trajectory's `soc`), with the names
    /// and units of `capsimo.SERIES["replay"]`: `t` is the cycle's sample
    /// times (the trajectory's `t` and the final time), `fuel` is cumulative
    /// since the start (`fuel[-1]` is `verify["fuel_g"]`). All arrays are
    /// empty when the replay was not recorded (older results files).
    #[getter]
    fn replay<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let this = slf.get();
        let trace = &this.get().verify.trace;
        let n = trace.soc.len();
        let case = this.get();
        let times = this
            .owner
            .cycle_named(&case.cycle)
            .unwrap_or_else(|| this.owner.cycle())
            .time_s();
        let t = times.get(..n).ok_or_else(|| {
            errors::CapsimoError::new_err(format!(
                "the replay of {}/{} has {n} samples, the cycle only {}",
                this.get().plant,
                this.get().case,
                times.len()
            ))
        })?;
        let owner = slf.as_any();
        let out = PyDict::new(slf.py());
        // SAFETY: the trace and the cycle live in the immutable Arc that
        // `owner` holds.
        unsafe {
            out.set_item(names::TIME.0, view1(owner, t)?)?;
            for (name, _, data) in trace.series() {
                out.set_item(name, view1(owner, data)?)?;
            }
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let c = self.get();
        format!(
            "<capsimo.CaseResult {}/{}: {:.2} g, normalized {:.3}, soc end {:.3}>",
            c.plant, c.case, c.fuel_g, c.normalized, c.soc_final
        )
    }
}
