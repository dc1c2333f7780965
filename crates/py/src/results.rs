//! Result objects: thin wrappers that hold the Rust values and hand out
//! numpy views of them (no copies) and dicts of their summaries.

use std::path::PathBuf;
use std::sync::Arc;

use ndarray::{ArrayView1, ArrayView2, ArrayView3, ShapeBuilder};
use numpy::{Element, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::{Value, json};

use capsimo::pipeline::{CaseResult as RustCase, StudyResults};
use capsimo::qsmodel::{Em1Map, Em2Map, GenerationReport, IceMap, Map3, MapMeta, MapSet, TrnMap};

use crate::convert::{json_to_py, owned1, readonly, view1};
use crate::errors;
use capsimo::results::LoadedResults;

/// What a [`StudyResult`] holds: a run's results or a file's content.
pub enum Inner {
    /// Results of `capsimo.run`.
    Run(StudyResults),
    /// Results read by `capsimo.load_results`.
    Loaded(LoadedResults),
}

/// Calls into one Python plant during a run.
#[derive(Clone)]
pub struct PlantCalls {
    pub plant: String,
    pub class_name: String,
    pub calls: u64,
    pub python_s: f64,
}

impl Inner {
    fn cases(&self) -> &[RustCase] {
        match self {
            Inner::Run(r) => &r.cases,
            Inner::Loaded(l) => &l.cases,
        }
    }

    fn plant_names(&self) -> Vec<String> {
        match self {
            Inner::Run(r) => r.plants.iter().map(|p| p.name.clone()).collect(),
            Inner::Loaded(l) => l.plants.iter().map(|p| p.name.clone()).collect(),
        }
    }

    fn plant_index(&self, name: &str) -> PyResult<usize> {
        let names = self.plant_names();
        names.iter().position(|n| n == name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no plant \"{name}\" in these results (plants: {})",
                names.join(", ")
            ))
        })
    }

    fn maps(&self, i: usize) -> &MapSet {
        match self {
            Inner::Run(r) => &r.plants[i].maps,
            Inner::Loaded(l) => &l.plants[i].maps,
        }
    }

    /// t, v_veh, f_veh per sample; v_interval, f_interval per interval.
    fn demand(&self, i: usize) -> [&[f64]; 5] {
        match self {
            Inner::Run(r) => {
                let d = &r.plants[i].demand;
                [
                    r.cycle.time_s(),
                    &d.v_samples_mps,
                    &d.f_samples_n,
                    &d.demand.v_mps,
                    &d.demand.f_n,
                ]
            }
            Inner::Loaded(l) => {
                let d = &l.plants[i].demand;
                [&d[0], &d[1], &d[2], &d[3], &d[4]]
            }
        }
    }

    fn cycle(&self) -> (&str, [&[f64]; 3]) {
        match self {
            Inner::Run(r) => (
                r.cycle.name(),
                [r.cycle.time_s(), r.cycle.speed_mps(), r.cycle.grade()],
            ),
            Inner::Loaded(l) => (&l.cycle_name, [&l.cycle[0], &l.cycle[1], &l.cycle[2]]),
        }
    }

    /// The sample times of the cycle the study ran on (N+1 values), s.
    fn sample_times(&self) -> &[f64] {
        self.cycle().1[0]
    }

    fn study_toml(&self) -> &str {
        match self {
            Inner::Run(r) => &r.study.text,
            Inner::Loaded(l) => &l.study_toml,
        }
    }

    fn summary(&self) -> Value {
        match self {
            Inner::Run(r) => capsimo::report::summary_json(r),
            Inner::Loaded(l) => {
                let cases: Vec<Value> = l.cases.iter().map(case_json).collect();
                let plants: Vec<Value> = l
                    .plants
                    .iter()
                    .map(|p| {
                        json!({
                            "plant": p.name,
                            "file": p.file,
                            "own_controller_fuel_g": p.own_controller_fuel_g,
                            "demand_max_speed_error_kmh": Value::Null,
                            "maps_file": p.maps_file,
                            "maps_cached": p.maps_cached,
                            "maps_wall_s": p.maps_wall_s,
                        })
                    })
                    .collect();
                json!({ "study": l.study_name, "cycle": l.cycle_name, "cases": cases, "plants": plants, "wall_s": l.wall_s })
            }
        }
    }
}

/// One case as in `summary_json` (NaN becomes null).
fn case_json(c: &RustCase) -> Value {
    capsimo::report::case_json(c)
}

/// The results of a study: per-case figures and trajectories, per-plant
/// demand and maps. Returned by `capsimo.run` and `capsimo.load_results`.
#[pyclass(module = "capsimo", frozen)]
pub struct StudyResult {
    pub inner: Arc<Inner>,
    pub calls: Vec<PlantCalls>,
}

#[pymethods]
impl StudyResult {
    /// The summary as a dict: exactly the object `capsimo run --json` prints
    /// (`study`, `cycle`, `cases`, `plants`, `wall_s`). For loaded results,
    /// values a results file does not store are None.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.summary())
    }

    /// The cases in study order (plant-major), as `CaseResult` objects.
    #[getter]
    fn cases(&self) -> Vec<CaseResult> {
        (0..self.inner.cases().len())
            .map(|index| CaseResult {
                owner: self.inner.clone(),
                index,
            })
            .collect()
    }

    /// The result of one (plant, case).
    fn case(&self, plant: &str, case: &str) -> PyResult<CaseResult> {
        let index = self
            .inner
            .cases()
            .iter()
            .position(|c| c.plant == plant && c.case == case)
            .ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "no case \"{plant}/{case}\" in these results"
                ))
            })?;
        Ok(CaseResult {
            owner: self.inner.clone(),
            index,
        })
    }

    /// Names of the plants, in study order.
    #[getter]
    fn plants(&self) -> Vec<String> {
        self.inner.plant_names()
    }

    /// The study as TOML text (for a dict study, its TOML rendering).
    #[getter]
    fn study_toml(&self) -> &str {
        self.inner.study_toml()
    }

    /// Wall time of the run, s.
    #[getter]
    fn wall_s(&self) -> f64 {
        match &*self.inner {
            Inner::Run(r) => r.wall_s,
            Inner::Loaded(l) => l.wall_s,
        }
    }

    /// The QS maps of `plant` (a `Maps` object).
    fn maps(&self, plant: &str) -> PyResult<Maps> {
        let i = self.inner.plant_index(plant)?;
        Ok(Maps {
            owner: MapsOwner::Results(self.inner.clone(), i),
        })
    }

    /// The demand of `plant` on the cycle: dict of numpy arrays `t` [s],
    /// `v_veh` [m/s], `f_veh` [N] per cycle sample (forward simulation) and
    /// `v_interval` [m/s], `f_interval` [N] per interval (the QS demand).
    fn demand<'py>(slf: &Bound<'py, Self>, plant: &str) -> PyResult<Bound<'py, PyDict>> {
        let this = slf.get();
        let i = this.inner.plant_index(plant)?;
        let d = this.inner.demand(i);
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

    /// The cycle resampled at the study's step: dict with `name` and numpy
    /// arrays `t` [s], `v_dem` [m/s], `grade` [1].
    #[getter]
    fn cycle<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let (name, [t, v, g]) = slf.get().inner.cycle();
        let out = PyDict::new(slf.py());
        out.set_item("name", name)?;
        let owner = slf.as_any();
        // SAFETY: as in `demand`.
        unsafe {
            out.set_item("t", view1(owner, t)?)?;
            out.set_item("v_dem", view1(owner, v)?)?;
            out.set_item("grade", view1(owner, g)?)?;
        }
        Ok(out)
    }

    /// Writes the results to an HDF5 file (the layout of `capsimo run -o`),
    /// atomically: on error nothing is left behind. Loaded results are
    /// copied from their file.
    fn to_hdf5(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let inner = self.inner.clone();
        py.detach(move || match &*inner {
            Inner::Run(r) => capsimo::results::write_hdf5(r, &path),
            Inner::Loaded(l) => copy_atomically(&l.path, &path),
        })
        .map_err(|e| errors::to_py(&e))
    }

    /// The paper's Table 1 as text (normalised fuel per plant and case and
    /// the improvement in %), as `capsimo run` prints it.
    fn table(&self) -> PyResult<String> {
        match &*self.inner {
            Inner::Run(r) => Ok(capsimo::report::table1(r)),
            Inner::Loaded(_) => Err(errors::CapsimoError::new_err(
                "table() needs the results of a run (capsimo.run), not of a file",
            )),
        }
    }

    /// Per-case details as text (fuel, soc, switching, replay, DP time), as
    /// `capsimo run` prints them.
    fn details(&self) -> PyResult<String> {
        match &*self.inner {
            Inner::Run(r) => Ok(capsimo::report::details(r)),
            Inner::Loaded(_) => Err(errors::CapsimoError::new_err(
                "details() needs the results of a run (capsimo.run), not of a file",
            )),
        }
    }

    /// Calls into Python plants during the run, per plant name: dict with
    /// `class`, `calls`, `python_s` (time spent in Python, s), `calls_per_s`
    /// (calls / python_s) and `share_of_wall` (python_s / wall_s).
    #[getter]
    fn python_plants<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        calls_dict(py, &self.calls, self.wall_s())
    }

    fn __repr__(&self) -> String {
        let cases = self.inner.cases();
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

fn copy_atomically(from: &std::path::Path, to: &std::path::Path) -> Result<(), capsimo::Error> {
    let fail = |message: String| capsimo::Error::Output {
        path: to.to_path_buf(),
        message,
    };
    let name = to
        .file_name()
        .map_or_else(|| "results".into(), |n| n.to_string_lossy().into_owned());
    let tmp = to.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::copy(from, &tmp).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(format!("cannot copy {}: {e}", from.display()))
    })?;
    std::fs::rename(&tmp, to).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(format!("cannot move the finished file into place: {e}"))
    })
}

/// One (plant, case) of a study: figures as attributes, the optimal
/// trajectory as numpy arrays.
#[pyclass(module = "capsimo", frozen)]
pub struct CaseResult {
    owner: Arc<Inner>,
    index: usize,
}

impl CaseResult {
    fn get(&self) -> &RustCase {
        &self.owner.cases()[self.index]
    }
}

#[pymethods]
impl CaseResult {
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
    /// Fuel relative to the study's baseline case.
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
    /// DP wall time, s.
    #[getter]
    fn dp_wall_s(&self) -> f64 {
        self.get().dp_wall_s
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
    /// `split_forced` (bool). NaN figures are None.
    #[getter]
    fn verify<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &case_json(self.get())["verify"])
    }
    /// This case's entry of the study summary (a dict).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &case_json(self.get()))
    }

    /// The optimal trajectory: dict of read-only numpy arrays (views, no
    /// copy), one value per interval of the cycle unless noted: `t` [s],
    /// `v_veh` [m/s], `f_veh` [N], `soc` [1] (N+1), `coolant_temp` [degC]
    /// (N+1), `gear` (uint8, 0 = neutral), `engine_on` (bool), `tau_ice`,
    /// `tau_em1`, `tau_s` [N*m], `omega_s` [rad/s], `f_em2`, `f_trn`,
    /// `f_brk` [N], `fuel_flow` [kg/s].
    #[getter]
    fn trajectory<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let t = &slf.get().get().trajectory;
        let owner = slf.as_any();
        let out = PyDict::new(slf.py());
        // SAFETY: the trajectory lives in the immutable Arc that `owner` holds.
        unsafe {
            for (name, data) in [
                ("t", &t.t_s),
                ("v_veh", &t.v_mps),
                ("f_veh", &t.f_veh_n),
                ("soc", &t.soc),
                ("coolant_temp", &t.coolant_c),
            ] {
                out.set_item(name, view1(owner, data)?)?;
            }
            out.set_item("gear", view1(owner, &t.gear)?)?;
            out.set_item("engine_on", view1(owner, &t.engine_on)?)?;
            for (name, data) in [
                ("tau_ice", &t.tau_ice_nm),
                ("tau_em1", &t.tau_em1_nm),
                ("tau_s", &t.tau_s_nm),
                ("omega_s", &t.omega_s_rad_s),
                ("f_em2", &t.f_em2_n),
                ("f_trn", &t.f_trn_n),
                ("f_brk", &t.f_brk_n),
                ("fuel_flow", &t.fuel_kg_s),
            ] {
                out.set_item(name, view1(owner, data)?)?;
            }
        }
        Ok(out)
    }

    /// The replay of the optimal control in the dynamic plant, sample by
    /// sample: dict of read-only numpy arrays (views, no copy), one value
    /// per sample time (N+1, like the trajectory's `soc`): `t` [s] (the
    /// cycle's sample times: the trajectory's `t` and the final time),
    /// `soc` [1], `coolant_temp` [degC], `fuel` [g] (cumulative since the
    /// start; `fuel[-1]` is `verify["fuel_g"]`), `v_veh` [m/s]. All arrays
    /// are empty when the replay was not recorded (older results files).
    #[getter]
    fn replay<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let this = slf.get();
        let trace = &this.get().verify.trace;
        let n = trace.soc.len();
        let times = this.owner.sample_times();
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
            for (name, data) in [
                ("t", t),
                ("soc", &trace.soc[..]),
                ("coolant_temp", &trace.coolant_temp_c[..]),
                ("fuel", &trace.fuel_g[..]),
                ("v_veh", &trace.v_veh_mps[..]),
            ] {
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

/// Where a [`Maps`] object's map set lives.
pub enum MapsOwner {
    /// A plant of a study's results.
    Results(Arc<Inner>, usize),
    /// Generated or loaded on its own.
    Own(MapSet, Option<GenerationReport>),
}

/// The quasi-static maps of one plant (paper Section 2.4). `maps["ice"]`
/// (or `maps.ice`) is a dict: `title`, `axes` (the three axis names),
/// `units` (name -> unit), each axis as a 1-D array, each output as a
/// read-only array of shape (nx, ny, nz), `feasible` (bool, same shape) and
/// the load-axis bounds `<z>_min`, `<z>_max` of shape (nx, ny). The names
/// are those of the HDF5 map layout.
#[pyclass(module = "capsimo", frozen)]
pub struct Maps {
    pub owner: MapsOwner,
}

impl Maps {
    fn set(&self) -> &MapSet {
        match &self.owner {
            MapsOwner::Results(inner, i) => inner.maps(*i),
            MapsOwner::Own(m, _) => m,
        }
    }
}

fn shape_err(e: ndarray::ShapeError) -> PyErr {
    errors::MapError::new_err(format!("invalid map data: {e}"))
}

fn map_dict<'py, const N: usize>(
    owner: &Bound<'py, PyAny>,
    meta: &MapMeta,
    map: &Map3<N>,
) -> PyResult<Bound<'py, PyDict>> {
    let py = owner.py();
    let out = PyDict::new(py);
    let axes = map.axes();
    let (nx, ny, nz) = (axes[0].len(), axes[1].len(), axes[2].len());
    out.set_item("title", meta.title)?;
    out.set_item("axes", meta.axes.iter().map(|a| a.0).collect::<Vec<_>>())?;
    let units = PyDict::new(py);
    for (name, unit) in meta.axes.iter().chain(meta.outputs) {
        units.set_item(*name, *unit)?;
    }
    let (zname, zunit) = meta.axes[2];
    units.set_item("feasible", "1")?;
    units.set_item(format!("{zname}_min"), zunit)?;
    units.set_item(format!("{zname}_max"), zunit)?;
    out.set_item("units", units)?;
    for (axis, (name, _)) in axes.iter().zip(meta.axes) {
        out.set_item(name, readonly(owned1(py, axis.nodes()))?)?;
    }
    let flat = map.values().as_flattened();
    for (o, (name, _)) in meta.outputs.iter().enumerate() {
        let view =
            ArrayView3::from_shape((nx, ny, nz).strides((ny * nz * N, nz * N, N)), &flat[o..])
                .map_err(shape_err)?;
        // SAFETY: the map lives in the immutable storage `owner` keeps alive.
        out.set_item(
            *name,
            readonly(unsafe { PyArray3::borrow_from_array(&view, owner.clone()) }.into_any())?,
        )?;
    }
    let feasible = ArrayView3::from_shape((nx, ny, nz), map.feasible()).map_err(shape_err)?;
    // SAFETY: as above.
    out.set_item(
        "feasible",
        readonly(unsafe { PyArray3::borrow_from_array(&feasible, owner.clone()) }.into_any())?,
    )?;
    for (suffix, data) in [("min", map.lower()), ("max", map.upper())] {
        let view = ArrayView2::from_shape((nx, ny), data).map_err(shape_err)?;
        // SAFETY: as above.
        out.set_item(
            format!("{zname}_{suffix}"),
            readonly(unsafe { PyArray2::borrow_from_array(&view, owner.clone()) }.into_any())?,
        )?;
    }
    Ok(out)
}

/// A strided view of column `o` of `N`-wide rows.
fn column<'py, const N: usize, T: Element>(
    owner: &Bound<'py, PyAny>,
    rows: &[[T; N]],
    o: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let flat = rows.as_flattened();
    let view =
        ArrayView1::from_shape((rows.len(),).strides((N,)), &flat[o..]).map_err(shape_err)?;
    // SAFETY: the rows live in the immutable storage `owner` keeps alive.
    readonly(unsafe { PyArray1::borrow_from_array(&view, owner.clone()) }.into_any())
}

const NAMES: [&str; 5] = ["ice", "em1", "trn", "em2", "engine_off"];

#[pymethods]
impl Maps {
    /// Names of the maps present (`em2` only for a plant with EM2).
    fn names(&self) -> Vec<&'static str> {
        NAMES
            .into_iter()
            .filter(|n| *n != "em2" || self.set().em2.is_some())
            .collect()
    }

    fn __contains__(&self, name: &str) -> bool {
        self.names().contains(&name)
    }

    /// One map as a dict (see the class docs); `engine_off` has `temp`
    /// [degC], `dtemp_dt` [K/s], `dsoc_aux_dt` [1/s], `soc` [1],
    /// `dsoc_aux_dt_vs_soc` [1/s].
    fn __getitem__<'py>(slf: &Bound<'py, Self>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let set = slf.get().set();
        let owner = slf.as_any();
        match name {
            "ice" => map_dict(owner, &IceMap::META, set.ice.map()),
            "em1" => map_dict(owner, &Em1Map::META, set.em1.map()),
            "trn" => map_dict(owner, &TrnMap::META, set.trn.map()),
            "em2" => match &set.em2 {
                Some(m) => map_dict(owner, &Em2Map::META, m.map()),
                None => Err(pyo3::exceptions::PyKeyError::new_err(
                    "em2: this plant has no EM2",
                )),
            },
            "engine_off" => {
                let py = slf.py();
                let out = PyDict::new(py);
                let c = &set.engine_off.cooling;
                let a = &set.engine_off.aux;
                out.set_item("temp", readonly(owned1(py, c.axis().nodes()))?)?;
                out.set_item("dtemp_dt", column(owner, c.values(), 0)?)?;
                out.set_item("dsoc_aux_dt", column(owner, c.values(), 1)?)?;
                out.set_item("soc", readonly(owned1(py, a.axis().nodes()))?)?;
                out.set_item("dsoc_aux_dt_vs_soc", column(owner, a.values(), 0)?)?;
                let units = PyDict::new(py);
                for (k, u) in [
                    ("temp", "degC"),
                    ("dtemp_dt", "K/s"),
                    ("dsoc_aux_dt", "1/s"),
                    ("soc", "1"),
                    ("dsoc_aux_dt_vs_soc", "1/s"),
                ] {
                    units.set_item(k, u)?;
                }
                out.set_item("units", units)?;
                Ok(out)
            }
            _ => Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "no map `{name}` (maps: {})",
                NAMES.join(", ")
            ))),
        }
    }

    /// `f_ICE(omega_s, temp, tau_s) -> fuel_flow, dtemp_dt, dsoc_aux_dt`.
    #[getter]
    fn ice<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::__getitem__(slf, "ice")
    }
    /// `f_EM1(omega_s, soc, tau_em1) -> dsoc_em1_dt`.
    #[getter]
    fn em1<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::__getitem__(slf, "em1")
    }
    /// `f_trn(gear, v_veh, f_trn) -> omega_s, tau_s`.
    #[getter]
    fn trn<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::__getitem__(slf, "trn")
    }
    /// `f_EM2(v_veh, soc, f_em2) -> dsoc_em2_dt`, or None without EM2.
    #[getter]
    fn em2<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if slf.get().set().em2.is_none() {
            return Ok(None);
        }
        Self::__getitem__(slf, "em2").map(Some)
    }
    /// The engine-off curves.
    #[getter]
    fn engine_off<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::__getitem__(slf, "engine_off")
    }

    /// Provenance: `plant_name`, `gears`, `has_em2`, `mode`, `config_toml`,
    /// `ratios_rad_per_m` (list, rad/m per gear).
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let set = self.set();
        let d = PyDict::new(py);
        d.set_item("plant_name", &set.info.plant_name)?;
        d.set_item("gears", set.info.gears)?;
        d.set_item("has_em2", set.em2.is_some())?;
        d.set_item("mode", &set.info.mode)?;
        d.set_item("config_toml", &set.info.config_toml)?;
        d.set_item(
            "ratios_rad_per_m",
            PyList::new(py, &set.info.ratios_rad_per_m)?,
        )?;
        Ok(d)
    }

    /// The generation report (per-map points, settled, infeasible,
    /// unsettled, simulated and wall seconds; unsettled points), when these
    /// maps were generated by `capsimo.generate_maps`; else None.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.owner {
            MapsOwner::Own(_, Some(r)) => {
                let v = serde_json::to_value(r)
                    .map_err(|e| errors::CapsimoError::new_err(e.to_string()))?;
                json_to_py(py, &v).map(Some)
            }
            _ => Ok(None),
        }
    }

    /// Saves the maps to an HDF5 map file (the layout of `capsimo maps`),
    /// atomically; the report is included when there is one.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let report = match &self.owner {
            MapsOwner::Own(_, r) => r.as_ref(),
            MapsOwner::Results(..) => None,
        };
        let set = self.set();
        py.detach(|| set.save(&path, report))
            .map_err(|e| errors::qs(&e))
    }

    fn __repr__(&self) -> String {
        format!(
            "<capsimo.Maps of {}: {}>",
            self.set().info.plant_name,
            self.names().join(", ")
        )
    }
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
    /// One value per cycle sample (numpy arrays): `t` [s], `v_dem` [m/s] and
    /// the observations `soc`, `dsoc_dt` [1/s], `coolant_temp` [degC],
    /// `dcoolant_dt` [K/s], `gear`, `fuel_flow` [kg/s], `v_veh` [m/s],
    /// `f_veh` [N], `tau_s` [N*m], `omega_s` [rad/s].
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
