//! Plants written in Python, driven through the black-box contract.
//!
//! A Python plant is a class (or any zero-argument callable returning an
//! object) with the methods of `capsimo.PlantProtocol`: `info()`, `reset(soc,
//! coolant_temp_c, v_veh_mps)`, `set_inputs(inputs)`, `advance(dt_s)` and
//! `observe()`. [`PyPlantFactory`] creates one instance per worker; every call
//! takes the GIL (the pipeline runs with the GIL released, so workers take
//! turns). A Python exception becomes [`PlantError::Backend`] naming the call
//! and the simulation time; the original exception is kept and chained as
//! `__cause__` of the `capsimo.PlantError` raised at the end.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use pyo3::{IntoPyObjectExt, intern};

use capsimo::Study;
use capsimo::plant::{
    InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs, Species,
    check_initial_state, check_inputs, check_observation,
};
use capsimo::study::StudyPlant;
use capsimo::{FileResolver, PlantResolver, PlantSource};

/// The methods a Python plant must have.
pub const METHODS: [&str; 5] = ["info", "reset", "set_inputs", "advance", "observe"];

/// The keys of the dict `observe()` returns (the fields of
/// [`Observation`]), `t_s` optional.
pub const OBSERVATION_KEYS: [&str; 11] = [
    "t_s",
    "soc",
    "dsoc_dt_per_s",
    "coolant_temp_c",
    "dcoolant_dt_k_per_s",
    "gear",
    "fuel_flow_kg_s",
    "v_veh_mps",
    "f_veh_n",
    "tau_s_nm",
    "omega_s_rad_s",
];

/// The `observe()` key of the optional battery power, W (> 0 discharging),
/// read when `info()['battery_power']` is True.
pub const BATTERY_POWER_KEY: &str = "battery_power_w";

/// The `info()` key saying whether `observe()` reports [`BATTERY_POWER_KEY`].
pub const BATTERY_POWER_INFO_KEY: &str = capsimo_plant::BATTERY_POWER_FIELD;

/// Call counts and time spent in Python, shared by a factory's plants.
#[derive(Debug, Default)]
pub struct CallStats {
    calls: AtomicU64,
    nanos: AtomicU64,
}

impl CallStats {
    /// (calls, seconds spent running Python code).
    pub fn get(&self) -> (u64, f64) {
        (
            self.calls.load(Ordering::Relaxed),
            self.nanos.load(Ordering::Relaxed) as f64 * 1e-9,
        )
    }
}

/// Creates Python plant instances from a class.
pub struct PyPlantFactory {
    class: Py<PyAny>,
    class_name: String,
    info: PlantInfo,
    stats: Arc<CallStats>,
    raised: Arc<crate::errors::Raised>,
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.getattr(intern!(obj.py(), "__qualname__"))
        .or_else(|_| obj.getattr(intern!(obj.py(), "__name__")))
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| crate::convert::type_name(obj))
}

fn exception_text(py: Python<'_>, err: &PyErr) -> String {
    let kind = err
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    let value = err
        .value(py)
        .str()
        .map(|s| s.to_string())
        .unwrap_or_default();
    if value.is_empty() {
        kind
    } else {
        format!("{kind}: {value}")
    }
}

impl PyPlantFactory {
    /// A factory for `class`: checks the methods and reads `info()` from a probe instance.
    pub fn new(
        py: Python<'_>,
        class: &Bound<'_, PyAny>,
        raised: Arc<crate::errors::Raised>,
    ) -> PyResult<Self> {
        if !class.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "a Python plant must be a class (or a zero-argument callable creating plants), got a {} object",
                crate::convert::type_name(class)
            )));
        }
        let class_name = type_name(class);
        // A failed probe call: `capsimo.PlantError` naming the call, the
        // Python exception as its cause.
        let raised_in = |call: &str, e: PyErr| {
            let err = crate::errors::PlantError::new_err(format!(
                "Python plant: {class_name}{call} raised {}",
                exception_text(py, &e)
            ));
            err.set_cause(py, Some(e));
            err
        };
        let probe = class.call0().map_err(|e| raised_in("()", e))?;
        for method in METHODS {
            if !probe.getattr(method).is_ok_and(|m| m.is_callable()) {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "Python plant {class_name}: no method `{method}` (a plant needs {}; see capsimo.PlantProtocol)",
                    METHODS.join(", ")
                )));
            }
        }
        let info = probe
            .call_method0("info")
            .and_then(|d| parse_info(&d, &class_name))
            .map_err(|e| raised_in(".info()", e))?;
        Ok(PyPlantFactory {
            class: class.clone().unbind(),
            class_name,
            info,
            stats: Arc::default(),
            raised,
        })
    }

    /// The class name.
    pub fn class_name(&self) -> &str {
        &self.class_name
    }

    /// Shared call statistics.
    pub fn stats(&self) -> Arc<CallStats> {
        self.stats.clone()
    }
}

fn parse_info(d: &Bound<'_, PyAny>, class_name: &str) -> PyResult<PlantInfo> {
    let get = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        match d.get_item(key) {
            Ok(v) => Ok(Some(v)),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(d.py()) => Ok(None),
            Err(e) => Err(e),
        }
    };
    let need = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        get(key)?
            .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(format!("info() has no `{key}`")))
    };
    let gears: i64 = need("gears")?.extract()?;
    let gears = u8::try_from(gears).ok().ok_or_else(|| {
        pyo3::exceptions::PyValueError::new_err(format!(
            "info()['gears'] = {gears}: expected 0..=255 forward gears (0: a fixed reduction)"
        ))
    })?;
    // The parts besides has_em2 default to a hybrid's (EM1, battery, stop/start).
    let flag = |key: &str| bool_item(key, get(key)?, true);
    let parts = capsimo_plant::Parts {
        em1: flag("has_em1")?,
        em2: need("has_em2")?.extract()?,
        battery: flag("has_battery")?,
        stop_start: flag("stop_start")?,
    };
    let reports_battery_power = battery_power_of(get(BATTERY_POWER_INFO_KEY)?, parts)?;
    let num = |key: &str, default: Option<f64>| -> PyResult<f64> {
        let v = match get(key)? {
            Some(v) => v.extract::<f64>()?,
            None => default.ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!("info() has no `{key}`"))
            })?,
        };
        if !(v.is_finite() && v > 0.0) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "info()['{key}'] = {v}: expected a finite value > 0"
            )));
        }
        Ok(v)
    };
    Ok(PlantInfo {
        reports_battery_power,
        name: match get("name")? {
            Some(n) => n.extract()?,
            None => class_name.to_string(),
        },
        gears,
        parts,
        split_commands: match get("split_commands")? {
            Some(v) => v.extract()?,
            None => false,
        },
        mass_kg: num("mass_kg", None)?,
        fuel_lhv_j_per_kg: num("fuel_lhv_j_per_kg", Some(42.6e6))?,
        fuel_density_kg_per_m3: num("fuel_density_kg_per_m3", Some(745.0))?,
        battery: match (
            get("battery_capacity_ah")?,
            get("battery_nominal_voltage_v")?,
        ) {
            (None, None) => None,
            (Some(_), Some(_)) => Some(capsimo_plant::BatteryFacts {
                capacity_ah: num("battery_capacity_ah", None)?,
                nominal_voltage_v: num("battery_nominal_voltage_v", None)?,
            }),
            _ => {
                return Err(pyo3::exceptions::PyValueError::new_err(
                    "info(): 'battery_capacity_ah' and 'battery_nominal_voltage_v' go together: give both or neither",
                ));
            }
        },
        emissions: match get("emissions")? {
            None => vec![],
            Some(list) => emissions_of(&list.extract::<Vec<String>>()?)?,
        },
        ratings: {
            let mut ratings = capsimo_plant::Ratings::default();
            for key in capsimo_plant::Ratings::KEYS {
                if get(key)?.is_some() {
                    ratings.set(key, num(key, None)?);
                }
            }
            ratings
        },
        plug_in: match get("plug_in")? {
            Some(v) => v.extract()?,
            None => false,
        },
    })
}

/// `info()[key]` (`value`) as a bool, `default` when absent; a non-bool is
/// an error naming the key.
fn bool_item(key: &str, value: Option<Bound<'_, PyAny>>, default: bool) -> PyResult<bool> {
    match value {
        Some(v) => v.extract::<bool>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "info()['{key}'] = {v}: expected True or False"
            ))
        }),
        None => Ok(default),
    }
}

/// Whether `observe()` reports the battery power: `info()['battery_power']`
/// (`value`, default False), True only for a plant with a traction battery.
fn battery_power_of(
    value: Option<Bound<'_, PyAny>>,
    parts: capsimo_plant::Parts,
) -> PyResult<bool> {
    let reports = bool_item(BATTERY_POWER_INFO_KEY, value, false)?;
    if reports && !parts.battery {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "info()['{BATTERY_POWER_INFO_KEY}'] = True needs a traction battery: expected info()['has_battery'] = True, or no '{BATTERY_POWER_INFO_KEY}'"
        )));
    }
    Ok(reports)
}

/// The species of `info()['emissions']` (keys `nox`, `hc`, `co`), in
/// `Species::ALL` order.
fn emissions_of(keys: &[String]) -> PyResult<Vec<Species>> {
    for k in keys {
        if Species::from_key(k).is_none() {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "info()['emissions'] holds {k:?}: expected a list of 'nox', 'hc', 'co'"
            )));
        }
    }
    Ok(Species::ALL
        .into_iter()
        .filter(|s| keys.iter().any(|k| k == s.key()))
        .collect())
}

/// The `observe()` key of a species' engine-out flow, kg/s.
pub fn engine_out_key(s: Species) -> &'static str {
    match s {
        Species::Nox => "nox_flow_kg_s",
        Species::Hc => "hc_flow_kg_s",
        Species::Co => "co_flow_kg_s",
    }
}

impl PlantFactory for PyPlantFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Python::attach(|py| {
            let start = Instant::now();
            let made = self.class.bind(py).call0();
            self.stats
                .nanos
                .fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
            match made {
                Ok(obj) => Ok(Box::new(PyPlant {
                    obj: obj.unbind(),
                    class_name: self.class_name.clone(),
                    info: self.info.clone(),
                    t_s: 0.0,
                    obs: Observation::default(),
                    ready: false,
                    stats: self.stats.clone(),
                    raised: self.raised.clone(),
                }) as Box<dyn Plant>),
                Err(e) => {
                    let message =
                        format!("{}() raised {}", self.class_name, exception_text(py, &e));
                    Err(PlantError::Backend {
                        backend: "Python".into(),
                        message,
                        cause: self.raised.push(e),
                    })
                }
            }
        })
    }
}

/// One Python plant instance behind the [`Plant`] trait.
pub struct PyPlant {
    obj: Py<PyAny>,
    class_name: String,
    info: PlantInfo,
    /// Simulation time since the last reset, s (counted here).
    t_s: f64,
    obs: Observation,
    ready: bool,
    stats: Arc<CallStats>,
    raised: Arc<crate::errors::Raised>,
}

impl PyPlant {
    /// Runs `f` with the GIL, counting the call and its time in Python, and
    /// turns a Python exception into a [`PlantError::Backend`] naming `call`.
    fn call<R>(
        &self,
        call: &dyn Fn() -> String,
        f: impl FnOnce(Python<'_>, &Bound<'_, PyAny>) -> PyResult<R>,
    ) -> Result<R, PlantError> {
        Python::attach(|py| {
            let start = Instant::now();
            let out = f(py, self.obj.bind(py));
            self.stats
                .nanos
                .fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
            self.stats.calls.fetch_add(1, Ordering::Relaxed);
            out.map_err(|e| {
                let message = format!(
                    "{}.{} at t = {:.3} s raised {}",
                    self.class_name,
                    call(),
                    self.t_s,
                    exception_text(py, &e)
                );
                PlantError::Backend {
                    backend: "Python".into(),
                    message,
                    cause: self.raised.push(e),
                }
            })
        })
    }

    /// Calls `observe()` and checks the result against the contract.
    fn refresh(&mut self) -> Result<(), PlantError> {
        let t = self.t_s;
        let mut missing: Option<&'static str> = None;
        let emissions = self.info.emissions.clone();
        let mut engine_out_kg_s = [0.0; 3];
        let mut battery_power_w = 0.0;
        let reports_battery_power = self.info.reports_battery_power;
        let values = self.call(&|| "observe()".to_string(), |py, obj| {
            let d = obj.call_method0(intern!(py, "observe"))?;
            if reports_battery_power {
                match d.get_item(PyString::intern(py, BATTERY_POWER_KEY)) {
                    Ok(v) => battery_power_w = v.extract::<f64>()?,
                    Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(py) => {
                        missing = Some(BATTERY_POWER_KEY);
                    }
                    Err(e) => return Err(e),
                }
            }
            for &s in &emissions {
                match d.get_item(PyString::intern(py, engine_out_key(s))) {
                    Ok(v) => engine_out_kg_s[s.index()] = v.extract::<f64>()?,
                    Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(py) => {
                        missing = Some(engine_out_key(s));
                    }
                    Err(e) => return Err(e),
                }
            }
            let mut out = [f64::NAN; 11];
            for (slot, key) in out.iter_mut().zip(OBSERVATION_KEYS) {
                match d.get_item(PyString::intern(py, key)) {
                    Ok(v) => *slot = v.extract::<f64>()?,
                    Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(py) => {
                        if key == "t_s" {
                            *slot = t;
                        } else {
                            missing = Some(key);
                            return Ok(out);
                        }
                    }
                    Err(e) => return Err(e),
                }
            }
            Ok(out)
        })?;
        if let Some(key) = missing {
            return Err(PlantError::Backend {
                backend: "Python".into(),
                message: format!(
                    "{}.observe() at t = {t:.3} s returned no `{key}` (expected a dict with {})",
                    self.class_name,
                    OBSERVATION_KEYS.join(", ")
                ),
                cause: None,
            });
        }
        let gear = values[5];
        if !(gear.is_finite()
            && gear >= 0.0
            && gear <= f64::from(self.info.gears)
            && gear.fract() == 0.0)
        {
            return Err(PlantError::BadObservation {
                t_s: t,
                field: "gear",
                value: gear,
                expected: format!("an integer gear in 0..={}", self.info.gears),
            });
        }
        let obs = Observation {
            battery_power_w,
            t_s: values[0],
            soc: values[1],
            dsoc_dt_per_s: values[2],
            coolant_temp_c: values[3],
            dcoolant_dt_k_per_s: values[4],
            gear: gear as u8,
            fuel_flow_kg_s: values[6],
            v_veh_mps: values[7],
            f_veh_n: values[8],
            tau_s_nm: values[9],
            omega_s_rad_s: values[10],
            engine_out_kg_s,
        };
        check_observation(&obs, &self.info)?;
        self.obs = obs;
        Ok(())
    }

    fn fail<T>(&mut self, r: Result<T, PlantError>) -> Result<T, PlantError> {
        if r.is_err() {
            self.ready = false;
        }
        r
    }
}

/// The inputs as the dict a Python plant receives.
fn inputs_dict<'py>(py: Python<'py>, i: &PlantInputs) -> PyResult<Bound<'py, PyDict>> {
    let enables = PyDict::new(py);
    enables.set_item(intern!(py, "ice"), i.enables.ice)?;
    enables.set_item(intern!(py, "em1"), i.enables.em1)?;
    enables.set_item(intern!(py, "em2"), i.enables.em2)?;
    enables.set_item(intern!(py, "brake"), i.enables.brake)?;
    let split = PyDict::new(py);
    split.set_item(intern!(py, "ice_torque_nm"), i.split.ice_torque_nm)?;
    split.set_item(intern!(py, "em2_force_n"), i.split.em2_force_n)?;
    split.set_item(intern!(py, "shaft_speed_rad_s"), i.split.shaft_speed_rad_s)?;
    split.set_item(intern!(py, "engine_on"), i.split.engine_on)?;
    let d = PyDict::new(py);
    d.set_item(intern!(py, "enables"), enables)?;
    d.set_item(intern!(py, "f_load_n"), i.f_load_n)?;
    d.set_item(intern!(py, "tau_load_nm"), i.tau_load_nm)?;
    d.set_item(intern!(py, "soc_ext_per_s"), i.soc_ext_per_s)?;
    d.set_item(intern!(py, "coolant_ext_k_per_s"), i.coolant_ext_k_per_s)?;
    d.set_item(intern!(py, "gear_hold"), i.gear_hold)?;
    d.set_item(intern!(py, "v_dem_mps"), i.v_dem_mps)?;
    d.set_item(intern!(py, "slope_rad"), i.slope_rad)?;
    d.set_item(intern!(py, "split"), split)?;
    Ok(d)
}

impl Plant for PyPlant {
    fn info(&self) -> PlantInfo {
        self.info.clone()
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        check_initial_state(init)?;
        self.t_s = 0.0;
        self.ready = false;
        let r = self.call(
            &|| {
                format!(
                    "reset(soc={}, coolant_temp_c={}, v_veh_mps={})",
                    init.soc, init.coolant_temp_c, init.v_veh_mps
                )
            },
            |py, obj| {
                obj.call_method1(
                    intern!(py, "reset"),
                    (init.soc, init.coolant_temp_c, init.v_veh_mps),
                )
                .map(|_| ())
            },
        );
        self.fail(r)?;
        let r = self.refresh();
        self.fail(r)?;
        self.ready = true;
        Ok(())
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        check_inputs(inputs, &self.info)?;
        let r = self.call(&|| "set_inputs(...)".to_string(), |py, obj| {
            obj.call_method1(intern!(py, "set_inputs"), (inputs_dict(py, inputs)?,))
                .map(|_| ())
        });
        self.fail(r)
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::invalid_input("dt_s", dt_s, "a step > 0 s"));
        }
        let r = self.call(&|| format!("advance(dt={dt_s})"), |py, obj| {
            obj.call_method1(intern!(py, "advance"), (dt_s.into_py_any(py)?,))
                .map(|_| ())
        });
        self.fail(r)?;
        self.t_s += dt_s;
        let r = self.refresh();
        self.fail(r)
    }

    fn observe(&self) -> Observation {
        self.obs
    }
}

/// Plants supplied from Python by name (`plants={"mine": MyPlant}`), the
/// rest from their files.
pub struct PyResolver {
    /// Python plants by study name.
    pub plants: HashMap<String, Arc<PyPlantFactory>>,
}

struct SharedFactory(Arc<PyPlantFactory>);

impl PlantFactory for SharedFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        self.0.create()
    }
}

impl PlantResolver for PyResolver {
    fn resolve(&self, study: &Study, plant: &StudyPlant) -> Result<PlantSource, capsimo::Error> {
        match self.plants.get(&plant.name) {
            Some(f) => Ok(PlantSource {
                factory: Box::new(SharedFactory(f.clone())),
                file: None,
                cache_key: None,
            }),
            None => FileResolver.resolve(study, plant),
        }
    }
}
