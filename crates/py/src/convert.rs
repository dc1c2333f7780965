//! Conversions between Python values and TOML / JSON values, and numpy views
//! of Rust data.

use std::path::{Path, PathBuf};

use numpy::{Element, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// Why a Python value is not a TOML value: the dotted key and the reason.
pub struct TomlValueError {
    pub key: String,
    pub message: String,
}

fn join(key: &str, sub: &str) -> String {
    if key.is_empty() {
        sub.to_string()
    } else {
        format!("{key}.{sub}")
    }
}

/// A Python value as a TOML value (str, int, float, bool, os.PathLike, list
/// or tuple, dict with str keys); anything else is an error naming `key`.
pub fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> Result<toml::Value, TomlValueError> {
    let bad = |message: String| TomlValueError {
        key: key.to_string(),
        message,
    };
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(
            value.extract::<bool>().map_err(|e| bad(e.to_string()))?,
        ));
    }
    if value.is_instance_of::<PyInt>()
        || (!value.is_instance_of::<PyFloat>() && value.hasattr("__index__").unwrap_or(false))
    {
        return value
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| bad(format!("the integer {value} does not fit 64 bits")));
    }
    if value.is_instance_of::<PyFloat>() || value.hasattr("__float__").unwrap_or(false) {
        if let Ok(x) = value.extract::<f64>() {
            return Ok(toml::Value::Float(x));
        }
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(
            s.to_str().map_err(|e| bad(e.to_string()))?.to_string(),
        ));
    }
    if value.is_none() {
        return Err(bad(
            "None has no TOML equivalent (leave the key out for its default)".into(),
        ));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let Ok(name) = k.extract::<String>() else {
                return Err(bad(format!("keys must be strings, got {}", type_name(&k))));
            };
            let sub = join(key, &name);
            table.insert(name, to_toml(&v, &sub)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, v) in value
            .try_iter()
            .map_err(|e| bad(e.to_string()))?
            .enumerate()
        {
            let v = v.map_err(|e| bad(e.to_string()))?;
            items.push(to_toml(&v, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    if value.hasattr("__fspath__").unwrap_or(false) {
        let path: PathBuf = value.extract().map_err(|e: PyErr| bad(e.to_string()))?;
        return Ok(toml::Value::String(path.display().to_string()));
    }
    Err(bad(format!(
        "a value of type {} has no TOML equivalent (use str, int, float, bool, list or dict)",
        type_name(value)
    )))
}

/// The name of a value's type, for messages.
pub fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A JSON value as a Python object (objects become dicts, null None).
pub fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, json_to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A read-only numpy view of `data` kept alive by `owner` (no copy).
///
/// # Safety
/// `data` must live inside `owner` and never move or change while `owner` lives.
pub unsafe fn view1<'py, T: Element>(
    owner: &Bound<'py, PyAny>,
    data: &[T],
) -> PyResult<Bound<'py, PyAny>> {
    let view = ndarray::ArrayView1::from(data);
    // SAFETY: guaranteed by the caller.
    let array = unsafe { PyArray1::borrow_from_array(&view, owner.clone()) };
    readonly(array.into_any())
}

/// Marks a numpy array read-only (it views data capsimo owns).
pub fn readonly(array: Bound<'_, PyAny>) -> PyResult<Bound<'_, PyAny>> {
    array.getattr("flags")?.setattr("writeable", false)?;
    Ok(array)
}

/// A numpy array that takes over `data` (no copy).
pub fn owned1<'py, T: Element>(py: Python<'py>, data: Vec<T>) -> Bound<'py, PyAny> {
    PyArray1::from_vec(py, data).into_any()
}

/// A path argument (str or os.PathLike).
pub fn path_arg(value: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    value.extract::<PathBuf>()
}

/// `FileNotFoundError` for a missing input file.
pub fn require_file(path: &Path) -> PyResult<()> {
    if path.exists() {
        return Ok(());
    }
    Err(pyo3::exceptions::PyFileNotFoundError::new_err((
        2,
        "No such file or directory",
        path.display().to_string(),
    )))
}
