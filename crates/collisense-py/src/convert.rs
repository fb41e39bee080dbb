//! numpy <-> core conversions with argument-naming errors. Nothing a caller passes can panic:
//! every shape and value is checked before it reaches the core.

use collisense_core::{JointMatrix, JointVector};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Capacity of the Python models (any fixed-base URDF with up to 64 movable joints).
pub const MAX: usize = 64;

fn shape_of(obj: &Bound<'_, PyAny>) -> String {
    obj.getattr("shape")
        .and_then(|s| s.str().map(|s| s.to_string()))
        .unwrap_or_else(|_| "?".to_owned())
}

/// `obj` as an aligned, C-ordered float64 array (`numpy.require(x, float64, "AC")`): a copy
/// unless it is one already. `numpy.asarray` is not enough: it hands back an unaligned
/// view, or a field of a packed record whose strides are not whole elements, as it is.
pub fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("require", (obj, "float64", ["A", "C"]))
        .map_err(|e| {
            PyValueError::new_err(format!(
                "{name}: cannot be read as an array of floats ({e})"
            ))
        })
}

/// A float64 array `obj` already is, if it can be read in place: aligned to 8 bytes with
/// every stride a whole number of elements (what `ndarray` views assume). Anything else,
/// including a packed record's field or a buffer at an odd offset, is `None`.
fn in_place<'py, D: numpy::ndarray::Dimension>(
    obj: &Bound<'py, PyAny>,
) -> Option<numpy::PyReadonlyArray<'py, f64, D>> {
    use numpy::PyUntypedArrayMethods;
    let a: numpy::PyReadonlyArray<'py, f64, D> = obj.extract().ok()?;
    let size = core::mem::size_of::<f64>();
    let aligned = (a.as_array().as_ptr() as usize) % core::mem::align_of::<f64>() == 0;
    let whole = a.strides().iter().all(|&s| s % size as isize == 0);
    (aligned && whole).then_some(a)
}

/// A 1-D float array of length `n`, as given (when it can be read in place) or converted by
/// [`as_f64_array`].
pub fn vector_1d<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    n: usize,
) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let arr: PyReadonlyArray1<'py, f64> = match in_place(obj) {
        Some(a) => a,
        None => {
            let c = as_f64_array(obj, name)?;
            c.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "{name}: expected a 1-D array of shape ({n},), got shape {}",
                    shape_of(&c)
                ))
            })?
        }
    };
    let len = arr.as_array().len();
    if len != n {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape ({n},), got ({len},)"
        )));
    }
    Ok(arr)
}

/// A joint vector of length `n` with finite entries.
pub fn joint_vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<JointVector<MAX>> {
    let arr = vector_1d(obj, name, n)?;
    let mut v = JointVector::<MAX>::zeros();
    for (i, &x) in arr.as_array().iter().enumerate() {
        if !x.is_finite() {
            return Err(PyValueError::new_err(format!(
                "{name}[{i}] is not finite ({x})"
            )));
        }
        v[i] = x;
    }
    Ok(v)
}

/// A 3-vector with finite entries.
pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<collisense_core::spatial::Vec3> {
    let arr = vector_1d(obj, name, 3)?;
    let a = arr.as_array();
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}] is not finite ({})",
            a[i]
        )));
    }
    Ok(collisense_core::spatial::Vec3::new(a[0], a[1], a[2]))
}

/// A 2-D float array of shape (rows, cols) (cols fixed, rows free when `rows` is `None`).
pub fn matrix_2d<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    rows: Option<usize>,
    cols: usize,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let arr: PyReadonlyArray2<'py, f64> = match in_place(obj) {
        Some(a) => a,
        None => {
            let c = as_f64_array(obj, name)?;
            c.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "{name}: expected a 2-D array of shape (T, {cols}), got shape {}",
                    shape_of(&c)
                ))
            })?
        }
    };
    let shape = arr.as_array().dim();
    if shape.1 != cols || rows.is_some_and(|r| r != shape.0) {
        let want = rows
            .map(|r| r.to_string())
            .unwrap_or_else(|| "T".to_owned());
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape ({want}, {cols}), got {shape:?}"
        )));
    }
    Ok(arr)
}

/// Refuses a (T, n) array with a nan or an infinity, naming its row and column.
pub fn check_finite_2d(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<()> {
    match a.as_array().indexed_iter().find(|(_, x)| !x.is_finite()) {
        Some(((r, c), x)) => Err(PyValueError::new_err(format!(
            "{name}: row {r} column {c} is not finite ({x})"
        ))),
        None => Ok(()),
    }
}

/// The first `n` entries of a joint vector as a numpy array.
pub fn to_py_vector<'py>(
    py: Python<'py>,
    v: &JointVector<MAX>,
    n: usize,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &v.as_slice()[..n])
}

/// The leading `n x n` block as a numpy array.
pub fn to_py_matrix<'py>(
    py: Python<'py>,
    m: &JointMatrix<MAX>,
    n: usize,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A (rows, cols) array from a row-major closure.
pub fn to_py_array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    f: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows, cols), |(i, j)| f(i, j)).into_pyarray(py)
}

/// A (rows, cols) array taking over a row-major Vec (no copy).
pub fn vec_to_py_array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    v: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    Array2::from_shape_vec((rows, cols), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A 1-D array from a Vec.
pub fn to_py_vec<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}
