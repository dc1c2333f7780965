//! The one place where Rust errors become Python exceptions.
//!
//! Every exception is a subclass of `capsimo.CapsimoError`; each variant of
//! [`capsimo::Error`] has its class, and the message is exactly what the CLI
//! prints after `error: ` (the error, then one `  caused by: …` line per
//! source). An exception raised inside a Python plant is chained as the
//! `__cause__` of the `capsimo.PlantError` that reports it.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

use capsimo::plant::{CycleError as RustCycleError, PlantError as RustPlantError};
use capsimo::qsmodel::QsError;
use capsimo::{Error, FileProblem, StudyError as RustStudyError};
use std::sync::Mutex;

pyo3::create_exception!(
    capsimo,
    CapsimoError,
    PyException,
    "Base class of every capsimo error."
);
pyo3::create_exception!(
    capsimo,
    StudyError,
    CapsimoError,
    "A study (file or dict) is unreadable or invalid; the message names the key."
);
pyo3::create_exception!(
    capsimo,
    PlantError,
    CapsimoError,
    "A plant failed: bad parameters, a failed step, a broken contract, a Python plant that raised, or a plant that cannot follow the cycle."
);
pyo3::create_exception!(
    capsimo,
    CycleError,
    CapsimoError,
    "A driving cycle name or file is invalid."
);
pyo3::create_exception!(
    capsimo,
    MapError,
    CapsimoError,
    "Map generation, a map configuration or a map file failed."
);
pyo3::create_exception!(
    capsimo,
    DpError,
    CapsimoError,
    "The dynamic programme failed: infeasible, too large for the memory limit, or a bad solver setting."
);
pyo3::create_exception!(
    capsimo,
    OutputError,
    CapsimoError,
    "Writing (or reading back) a results file failed."
);

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CapsimoError", py.get_type::<CapsimoError>())?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add("PlantError", py.get_type::<PlantError>())?;
    m.add("CycleError", py.get_type::<CycleError>())?;
    m.add("MapError", py.get_type::<MapError>())?;
    m.add("DpError", py.get_type::<DpError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    Ok(())
}

/// The CLI's rendering of an error: the error, then `  caused by: …` lines.
pub fn message(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        text.push_str("\n  caused by: ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

fn plant_error(e: &RustPlantError, text: String) -> PyErr {
    match e {
        RustPlantError::Cycle(_) => CycleError::new_err(text),
        _ => PlantError::new_err(text),
    }
}

/// The Python exception of a study-pipeline error.
pub fn to_py(error: &Error) -> PyErr {
    let text = message(error);
    match error {
        Error::Study(_) => StudyError::new_err(text),
        Error::Plant(e) | Error::PlantFailed { source: e, .. } => plant_error(e, text),
        Error::CannotFollow { .. } | Error::MissingPlantOutput { .. } => PlantError::new_err(text),
        Error::Cycle(_) => CycleError::new_err(text),
        Error::Maps(e) => qs_to_py(e, text),
        Error::Dp(_) | Error::Case(_) => DpError::new_err(text),
        Error::Output { .. } | Error::Damaged(_) | Error::DiskFull { .. } => {
            OutputError::new_err(text)
        }
        _ => CapsimoError::new_err(text),
    }
}

/// The Python exception of a sweep's error: a refused sweep value is a
/// `StudyError`, the pipeline's own errors map as [`to_py`] maps them.
pub fn sweep_to_py(error: &capsimo_sweep::SweepError) -> PyErr {
    match error {
        capsimo_sweep::SweepError::Run(e) => to_py(e),
        other => StudyError::new_err(message(other)),
    }
}

fn qs_to_py(e: &QsError, text: String) -> PyErr {
    match e {
        QsError::Plant(p) | QsError::PlantAt { source: p, .. } => plant_error(p, text),
        _ => MapError::new_err(text),
    }
}

/// The Python exception of a study error in a study given as a dict: the
/// place is named by its key path (`key `dp.soc_points`: …`), since the
/// lines of the dict's TOML rendering mean nothing to its author.
pub fn dict_study(error: &RustStudyError) -> PyErr {
    let problem = match &error.problem {
        FileProblem::Toml(p) => {
            let missing = p.message.starts_with("missing field");
            let path = if missing {
                p.table.clone()
            } else {
                p.key_path()
            };
            match path {
                None => p.message.clone(),
                Some(path) if missing => format!("in `{path}`: {}", p.message),
                Some(path) => format!("key `{path}`: {}", p.message),
            }
        }
        other => other.to_string(),
    };
    StudyError::new_err(format!("{}: {problem}", error.file.display()))
}

/// Chains the Python exception a Python plant raised (found through the
/// plant error's `cause` handle) as the `__cause__` of `err`.
pub fn chain_plant_cause(
    py: Python<'_>,
    err: PyErr,
    plant: Option<&RustPlantError>,
    raised: &Raised,
) -> PyErr {
    if let Some(RustPlantError::Backend {
        cause: Some(id), ..
    }) = plant
        && let Some(cause) = raised.get(py, *id)
    {
        err.set_cause(py, Some(cause));
    }
    err
}

/// The Python exception of a map-generation error.
pub fn qs(error: &QsError) -> PyErr {
    qs_to_py(error, message(error))
}

/// The Python exception of a plant error.
pub fn plant(error: &RustPlantError) -> PyErr {
    plant_error(error, message(error))
}

/// The Python exception of a cycle error.
pub fn cycle(error: &RustCycleError) -> PyErr {
    CycleError::new_err(message(error))
}

/// The first Python exceptions raised by plants, so that the final exception
/// can chain them: a plant error carries the index of its exception here as
/// its [`PlantError::Backend`] `cause`.
#[derive(Debug, Default)]
pub struct Raised(Mutex<Vec<PyErr>>);

impl Raised {
    /// Keeps `err` and returns its handle (`None` once 16 are kept).
    pub fn push(&self, err: PyErr) -> Option<u64> {
        let mut v = self.0.lock().ok()?;
        (v.len() < 16).then(|| {
            v.push(err);
            (v.len() - 1) as u64
        })
    }

    /// The exception with handle `id`.
    pub fn get(&self, py: Python<'_>, id: u64) -> Option<PyErr> {
        let v = self.0.lock().ok()?;
        v.get(usize::try_from(id).ok()?).map(|e| e.clone_ref(py))
    }
}
