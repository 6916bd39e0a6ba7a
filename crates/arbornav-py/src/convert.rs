//! Between Python objects and the Rust vocabulary: the Python types (`arbornav._types`, dataclasses) give
//! and take plain values shaped as the vocabulary's serde form, which this module turns into
//! `serde_json::Value`s and back, in memory. No JSON text is involved, and the user never sees these dicts.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Number, Value};

/// The plain Python value `obj` (None, bool, int, float, str, list, tuple, dict with str keys) as a
/// `Value`; `path` names the place in errors.
pub fn to_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::Number(i.into()));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::Number(u.into()));
        }
        return Err(PyValueError::new_err(format!(
            "{path}: the integer {obj} is out of range"
        )));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        return Number::from_f64(v).map(Value::Number).ok_or_else(|| {
            PyValueError::new_err(format!("{path}: expected a finite number, got {v}"))
        });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{path}: a key is not a string")))?;
            let value = to_value(&v, &format!("{path}.{key}"))?;
            map.insert(key, value);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            items.push(to_value(&item?, &format!("{path}[{i}]"))?);
        }
        return Ok(Value::Array(items));
    }
    Err(PyTypeError::new_err(format!(
        "{path}: unexpected {}",
        obj.get_type().name()?
    )))
}

/// `value` as plain Python objects (dict, list, str, int, float, bool, None).
pub fn to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// Any serializable Rust value as plain Python objects.
pub fn serialize<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(value)
        .map_err(|e| PyValueError::new_err(format!("cannot convert to Python: {e}")))?;
    to_py(py, &v)
}

/// The Python class `arbornav.<class>` (its module imported once).
fn python_class<'py>(py: Python<'py>, class: &str) -> PyResult<Bound<'py, PyAny>> {
    static TYPES: PyOnceLock<Py<PyModule>> = PyOnceLock::new();
    TYPES
        .get_or_try_init(py, || py.import("arbornav._types").map(Bound::unbind))?
        .bind(py)
        .getattr(class)
}

/// The vocabulary object `obj`, an instance of the Python class `arbornav.<class>`, as its Rust type:
/// a `TypeError` names `what` (where the object came from) when it is something else.
pub fn vocabulary<T: DeserializeOwned>(
    obj: &Bound<'_, PyAny>,
    class: &str,
    what: &str,
) -> PyResult<T> {
    let py = obj.py();
    let cls = python_class(py, class)?;
    if !obj.is_instance(&cls)? {
        return Err(PyTypeError::new_err(format!(
            "{what} must be an arbornav.{class}, got {}",
            obj.get_type().name()?
        )));
    }
    let plain = obj.call_method0("_to_native")?;
    let value = to_value(&plain, what)?;
    serde_json::from_value(value)
        .map_err(|e| PyValueError::new_err(format!("{what}: not a valid {class}: {e}")))
}

/// The Rust vocabulary value `value` as an instance of the Python class `arbornav.<class>`.
pub fn to_vocabulary<'py, T: Serialize>(
    py: Python<'py>,
    value: &T,
    class: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let plain = serialize(py, value)?;
    python_class(py, class)?.call_method1("_from_native", (plain,))
}
