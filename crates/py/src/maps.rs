//! `capsimo.Maps`: a plant's quasi-static maps as numpy views.

use std::path::PathBuf;
use std::sync::Arc;

use ndarray::{ArrayView1, ArrayView2, ArrayView3, ShapeBuilder};
use numpy::{Element, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use capsimo::StudyResults;
use capsimo::qsmodel::{
    Em1Map, Em2Map, GenerationReport, IceMap, Map3, MapKind, MapMeta, MapSet, TrnMap,
};

use crate::convert::{json_to_py, owned1, readonly};
use crate::errors;

/// Where a [`Maps`] object's map set lives.
pub enum MapsOwner {
    /// A plant of a study's results.
    Results(Arc<StudyResults>, usize),
    /// Generated or loaded on its own.
    Own(Box<MapSet>, Option<Box<GenerationReport>>),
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
            MapsOwner::Results(results, i) => &results.plants[*i].maps,
            MapsOwner::Own(m, _) => m,
        }
    }
}

impl Maps {
    /// One map as a dict (see the class docs and `__getitem__`).
    fn map_of<'py>(slf: &Bound<'py, Self>, kind: MapKind) -> PyResult<Bound<'py, PyDict>> {
        let set = slf.get().set();
        let owner = slf.as_any();
        match kind {
            MapKind::Ice => map_dict(owner, &IceMap::META, set.ice.map()),
            MapKind::Em1 => match &set.em1 {
                Some(m) => map_dict(owner, &Em1Map::META, m.map()),
                None => Err(pyo3::exceptions::PyKeyError::new_err(
                    "em1: this plant has no EM1",
                )),
            },
            MapKind::Trn => match &set.trn {
                Some(m) => map_dict(owner, &TrnMap::META, m.map()),
                None => Err(pyo3::exceptions::PyKeyError::new_err(
                    "trn: this plant has no gearbox (gears = 0)",
                )),
            },
            MapKind::Em2 => match &set.em2 {
                Some(m) => map_dict(owner, &Em2Map::META, m.map()),
                None => Err(pyo3::exceptions::PyKeyError::new_err(
                    "em2: this plant has no EM2",
                )),
            },
            MapKind::EngineOff => engine_off_dict(owner, set),
        }
    }
}

/// The engine-off curves as a dict (the names of the HDF5 map layout).
fn engine_off_dict<'py>(owner: &Bound<'py, PyAny>, set: &MapSet) -> PyResult<Bound<'py, PyDict>> {
    let py = owner.py();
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
        let array = unsafe { PyArray3::borrow_from_array(&view, owner.clone()) };
        out.set_item(*name, readonly(array.into_any())?)?;
    }
    let feasible = ArrayView3::from_shape((nx, ny, nz), map.feasible()).map_err(shape_err)?;
    // SAFETY: as above.
    let array = unsafe { PyArray3::borrow_from_array(&feasible, owner.clone()) };
    out.set_item("feasible", readonly(array.into_any())?)?;
    for (suffix, data) in [("min", map.lower()), ("max", map.upper())] {
        let view = ArrayView2::from_shape((nx, ny), data).map_err(shape_err)?;
        // SAFETY: as above.
        let array = unsafe { PyArray2::borrow_from_array(&view, owner.clone()) };
        out.set_item(format!("{zname}_{suffix}"), readonly(array.into_any())?)?;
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

/// The maps in the order Python lists them (their names are [`MapKind::name`]).
const KINDS: [MapKind; 5] = [
    MapKind::Ice,
    MapKind::Em1,
    MapKind::Trn,
    MapKind::Em2,
    MapKind::EngineOff,
];

#[pymethods]
impl Maps {
    /// Names of the maps present (`em2` only for a plant with EM2).
    fn names(&self) -> Vec<&'static str> {
        KINDS
            .into_iter()
            .filter(|k| *k != MapKind::Em2 || self.set().em2.is_some())
            .map(MapKind::name)
            .collect()
    }

    fn __contains__(&self, name: &str) -> bool {
        self.names().contains(&name)
    }

    /// One map as a dict (see the class docs); `engine_off` has `temp`
    /// [degC], `dtemp_dt` [K/s], `dsoc_aux_dt` [1/s], `soc` [1],
    /// `dsoc_aux_dt_vs_soc` [1/s].
    fn __getitem__<'py>(slf: &Bound<'py, Self>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let Some(kind) = KINDS.into_iter().find(|k| k.name() == name) else {
            let names: Vec<&str> = KINDS.map(MapKind::name).to_vec();
            return Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "no map `{name}` (maps: {})",
                names.join(", ")
            )));
        };
        Self::map_of(slf, kind)
    }

    /// `f_ICE(omega_s, temp, tau_s) -> fuel_flow, dtemp_dt, dsoc_aux_dt`.
    #[getter]
    fn ice<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::map_of(slf, MapKind::Ice)
    }
    /// `f_EM1(omega_s, soc, tau_em1) -> dsoc_em1_dt`.
    #[getter]
    fn em1<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::map_of(slf, MapKind::Em1)
    }
    /// `f_trn(gear, v_veh, f_trn) -> omega_s, tau_s`.
    #[getter]
    fn trn<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::map_of(slf, MapKind::Trn)
    }
    /// `f_EM2(v_veh, soc, f_em2) -> dsoc_em2_dt`, or None without EM2.
    #[getter]
    fn em2<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if slf.get().set().em2.is_none() {
            return Ok(None);
        }
        Self::map_of(slf, MapKind::Em2).map(Some)
    }
    /// The engine-off curves.
    #[getter]
    fn engine_off<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        Self::map_of(slf, MapKind::EngineOff)
    }

    /// Provenance: `plant_name`, `gears`, `has_em1`, `has_em2`, `has_battery`, `stop_start`, `mode`, `config_toml`,
    /// `ratios_rad_per_m` (list, rad/m per gear), `emissions` (list of the
    /// engine-out flows the plant reports: `nox`, `hc`, `co`).
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let set = self.set();
        let d = PyDict::new(py);
        d.set_item("plant_name", &set.info.plant_name)?;
        d.set_item("gears", set.info.gears)?;
        for (key, flag) in capsimo_plant::Parts::KEYS
            .iter()
            .zip(set.info.parts.flags())
        {
            d.set_item(*key, flag)?;
        }
        d.set_item("mode", &set.info.mode)?;
        d.set_item("config_toml", &set.info.config_toml)?;
        d.set_item(
            "ratios_rad_per_m",
            PyList::new(py, &set.info.ratios_rad_per_m)?,
        )?;
        let emissions: Vec<&str> = set.info.emissions.iter().map(|s| s.key()).collect();
        d.set_item("emissions", PyList::new(py, emissions)?)?;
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
            MapsOwner::Own(_, r) => r.as_deref(),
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
