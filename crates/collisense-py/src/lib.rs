//! Thin pyo3 bindings of collisense: `collisense._native`, re-exported by the pure-Python
//! package `collisense`. Every argument is checked here; errors become `ValueError` (bad
//! shapes or values, naming the argument) or `CollisenseError` (model errors, with the Rust
//! message).

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

mod convert;
mod detection;
mod log;
mod model;
mod monitors;

create_exception!(
    _native,
    CollisenseError,
    PyException,
    "A collisense model or input error (the Rust message)."
);

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CollisenseError", m.py().get_type::<CollisenseError>())?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<monitors::PyMomentumObserver>()?;
    m.add_class::<monitors::PyVelocityObserver>()?;
    m.add_class::<monitors::PyTotalMomentumObserver>()?;
    m.add_class::<monitors::PyMotorFrictionObserver>()?;
    m.add_class::<monitors::PyEnergyObserver>()?;
    m.add_class::<monitors::PyDirectEstimation>()?;
    m.add_class::<monitors::PyInverseDynamics>()?;
    m.add_class::<monitors::PyAbsoluteTorque>()?;
    m.add_class::<monitors::PyTorqueChange>()?;
    m.add_class::<monitors::PyTorqueTube>()?;
    m.add_class::<monitors::PyLinkStateEstimator>()?;
    m.add_class::<monitors::PyFrictionCorrection>()?;
    m.add_class::<monitors::PyFrictionFit>()?;
    m.add_class::<detection::PyDetector>()?;
    m.add_function(wrap_pyfunction!(detection::detect, m)?)?;
    m.add_function(wrap_pyfunction!(detection::calibrate_thresholds, m)?)?;
    m.add_function(wrap_pyfunction!(detection::high_pass_residual, m)?)?;
    m.add_function(wrap_pyfunction!(detection::difference_residual, m)?)?;
    m.add_function(wrap_pyfunction!(detection::filter_signal, m)?)?;
    m.add_function(wrap_pyfunction!(detection::max_abs, m)?)?;
    m.add_function(wrap_pyfunction!(detection::contact_link, m)?)?;
    m.add_function(wrap_pyfunction!(detection::line_of_action, m)?)?;
    m.add_function(wrap_pyfunction!(detection::contact_on_axis, m)?)?;
    m.add_function(wrap_pyfunction!(detection::isolate, m)?)?;
    m.add_function(wrap_pyfunction!(detection::external_wrench, m)?)?;
    m.add_function(wrap_pyfunction!(detection::virtual_wrist_sensor, m)?)?;
    m.add_function(wrap_pyfunction!(detection::estimate_payload, m)?)?;
    m.add_function(wrap_pyfunction!(log::read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(log::write_mcap, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
