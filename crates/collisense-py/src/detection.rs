//! Detection (IV-A), isolation (IV-B) and identification (IV-C) in Python.

use collisense_core::JointVector;
use collisense_core::detection::{
    self, Calibration, Detection, Detector, FilterKind, FirstOrderFilter, HighPassResidual,
    ThresholdPolicy,
};
use collisense_core::identification::{
    self as ident, DampingConfig, PayloadEstimator, WrenchEstimate,
};
use collisense_core::isolation::{self, Isolation, LinkSurface};
use collisense_core::spatial::Transform;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{
    MAX, check_finite_2d, joint_vector, matrix_2d, to_py_array2, to_py_vec, to_py_vector, vec3,
    vector_1d,
};
use crate::model::PyModel;
use crate::monitors::{gain_vector, sample_err};

/// A (T, n) float array of any column count (lists accepted), 1 <= n <= 64, finite.
fn matrix_any<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<numpy::PyReadonlyArray2<'py, f64>> {
    let a = crate::convert::as_f64_array(obj, name)?;
    let arr: numpy::PyReadonlyArray2<'py, f64> = a.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: expected a 2-D array (T, n), got shape {}",
            a.getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_default()
        ))
    })?;
    let (rows, cols) = arr.as_array().dim();
    if cols == 0 || cols > MAX {
        return Err(PyValueError::new_err(format!(
            "{name}: expected 1 to {MAX} columns, got {cols}"
        )));
    }
    check_finite_2d(&arr, name)?;
    let _ = rows;
    Ok(arr)
}

fn len_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let n = obj.len().map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: expected a 1-D array, one level per joint (it gives the joint count)"
        ))
    })?;
    if n == 0 || n > MAX {
        return Err(PyValueError::new_err(format!(
            "{name}: length must be 1..={MAX}, got {n}"
        )));
    }
    Ok(n)
}

/// A threshold: a float for every joint or an (n,) array, finite and >= 0.
fn threshold_vector(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<JointVector<MAX>> {
    let v = if let Ok(x) = obj.extract::<f64>() {
        JointVector::<MAX>::from_element(x)
    } else {
        joint_vector(obj, name, n)?
    };
    if (0..n).any(|i| !(v[i].is_finite() && v[i] >= 0.0)) {
        return Err(PyValueError::new_err(format!(
            "{name}: must be finite and >= 0"
        )));
    }
    Ok(v)
}

fn mask<'py>(py: Python<'py>, m: &[bool], n: usize) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let list: Vec<bool> = m[..n].to_vec();
    np.call_method1("array", (list, "bool"))
}

/// cd(mu) (54): True if |mu_i| > threshold_i on some joint.
#[pyfunction]
pub fn detect(mu: &Bound<'_, PyAny>, threshold: &Bound<'_, PyAny>) -> PyResult<bool> {
    let n = len_of(mu, "mu")?;
    let mu = joint_vector(mu, "mu", n)?;
    Ok(detection::detect(
        n,
        &mu,
        &threshold_vector(threshold, "threshold", n)?,
    ))
}

/// Thresholds mu_max + margin (54) per joint from collision-free residuals (T, n) (or a list
/// of such arrays, one per recording).
#[pyfunction]
#[pyo3(signature = (mu, margin=None))]
pub fn calibrate_thresholds<'py>(
    py: Python<'py>,
    mu: &Bound<'py, PyAny>,
    margin: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    // A list of runs is a list whose items are themselves 2-D (not a nested list of rows).
    let np = py.import("numpy")?;
    let is_runs = (mu.is_instance_of::<pyo3::types::PyList>()
        || mu.is_instance_of::<pyo3::types::PyTuple>())
        && mu.len().unwrap_or(0) > 0
        && mu
            .get_item(0)
            .and_then(|first| np.call_method1("ndim", (first,)))
            .and_then(|d| d.extract::<usize>())
            .unwrap_or(0)
            == 2;
    let runs: Vec<Bound<'py, PyAny>> = if is_runs {
        mu.try_iter()?.collect::<PyResult<_>>()?
    } else {
        vec![mu.clone()]
    };
    let mut cal: Option<Calibration<MAX>> = None;
    let mut n = 0;
    for (k, r) in runs.iter().enumerate() {
        let name = if runs.len() > 1 {
            format!("mu[{k}]")
        } else {
            "mu".to_owned()
        };
        let arr = matrix_any(r, &name)?;
        let v = arr.as_array();
        let (rows, cols) = v.dim();
        if n != 0 && cols != n {
            return Err(PyValueError::new_err(format!(
                "{name}: has {cols} columns, the first run {n}"
            )));
        }
        n = cols;
        let c = cal.get_or_insert_with(|| Calibration::new(n));
        for t in 0..rows {
            let row = JointVector::<MAX>::from_fn(|i, _| if i < n { v[(t, i)] } else { 0.0 });
            c.add(&row);
        }
    }
    let Some(c) = cal.filter(|c| c.samples() > 0) else {
        // No rows: thresholds of zero would flag every sample.
        return Err(PyValueError::new_err("mu: no data"));
    };
    let m = match margin {
        Some(m) => threshold_vector(m, "margin", n)?,
        None => JointVector::zeros(),
    };
    Ok(to_py_vector(py, &c.thresholds(&m), n))
}

/// The high-pass variant (55) of residuals (T, n) of an observer with gains `gain` sampled at dt.
#[pyfunction]
pub fn high_pass_residual<'py>(
    py: Python<'py>,
    mu: &Bound<'py, PyAny>,
    gain: &Bound<'py, PyAny>,
    dt: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "dt: must be finite and > 0, got {dt}"
        )));
    }
    let arr = matrix_any(mu, "mu")?;
    let v = arr.as_array();
    let (rows, n) = v.dim();
    let g = gain_vector(gain, "gain", n)?;
    // A batch: the GIL is released while it runs.
    let out = py.detach(|| {
        let mut hp = HighPassResidual::<MAX>::new();
        let mut out = vec![0.0; rows * n];
        for t in 0..rows {
            let row = JointVector::<MAX>::from_fn(|i, _| if i < n { v[(t, i)] } else { 0.0 });
            let r = hp.step(n, &row, &g, dt);
            out[t * n..(t + 1) * n].copy_from_slice(&r.as_slice()[..n]);
        }
        out
    });
    Ok(to_py_array2(py, rows, n, |i, j| out[i * n + j]))
}

/// The difference variant (56): tau_ext from inverse dynamics (34) minus the residual.
#[pyfunction]
pub fn difference_residual<'py>(
    py: Python<'py>,
    inverse_dynamics: &Bound<'py, PyAny>,
    mu: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let n = len_of(mu, "mu")?;
    let a = joint_vector(inverse_dynamics, "inverse_dynamics", n)?;
    let b = joint_vector(mu, "mu", n)?;
    Ok(to_py_vector(
        py,
        &detection::difference_residual(n, &a, &b),
        n,
    ))
}

/// First-order low- or high-pass filter per joint over (T, n) signals at sample time dt.
#[pyfunction]
pub fn filter_signal<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    kind: &str,
    cutoff_hz: f64,
    dt: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let kind = match kind {
        "low" | "lowpass" => FilterKind::LowPass,
        "high" | "highpass" => FilterKind::HighPass,
        other => {
            return Err(PyValueError::new_err(format!(
                "kind: expected 'low' or 'high', got '{other}'"
            )));
        }
    };
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
        return Err(PyValueError::new_err(format!(
            "cutoff_hz: must be finite and > 0, got {cutoff_hz}"
        )));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "dt: must be finite and > 0, got {dt}"
        )));
    }
    let arr = matrix_any(x, "x")?;
    let v = arr.as_array();
    let (rows, n) = v.dim();
    // A batch: the GIL is released while it runs.
    let out = py.detach(|| {
        let mut f = FirstOrderFilter::<MAX>::new(kind, cutoff_hz);
        let mut out = vec![0.0; rows * n];
        for t in 0..rows {
            let row = JointVector::<MAX>::from_fn(|i, _| if i < n { v[(t, i)] } else { 0.0 });
            let r = f.step(n, &row, dt);
            out[t * n..(t + 1) * n].copy_from_slice(&r.as_slice()[..n]);
        }
        out
    });
    Ok(to_py_array2(py, rows, n, |i, j| out[i * n + j]))
}

/// Two-level latched collision detection (IV-A): a contact level and a collision level per
/// joint, optional thresholds for accelerating motion and a speed-proportional term, a
/// debounce of consecutive samples.
#[pyclass(name = "Detector", module = "collisense._native")]
pub struct PyDetector {
    n: usize,
    inner: Detector<MAX>,
    /// The last sample's time: the detector refuses time going back (its latch keeps the
    /// time of the first crossing).
    last_t: Option<f64>,
}

/// Refuses a collision level below the contact level on some joint: the contact flag would
/// then miss what the collision flag saw.
fn check_levels(
    lo: &JointVector<MAX>,
    hi: &JointVector<MAX>,
    n: usize,
    what: &str,
) -> PyResult<()> {
    match (0..n).find(|&i| hi[i] < lo[i]) {
        Some(i) => Err(PyValueError::new_err(format!(
            "{what}: the collision level {} is below the contact level {} on joint {i}",
            hi[i], lo[i]
        ))),
        None => Ok(()),
    }
}

impl PyDetector {
    /// `t` if it does not go back from the last sample's.
    fn check_time(&self, t: f64, what: &str) -> PyResult<()> {
        match self.last_t {
            Some(last) if t < last => Err(PyValueError::new_err(format!(
                "{what}: goes back from {last:?} to {t:?}"
            ))),
            _ => Ok(()),
        }
    }
}

fn detection_dict<'py>(
    py: Python<'py>,
    d: &Detection<MAX>,
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("contact", d.contact)?;
    out.set_item("contact_joints", mask(py, &d.contact_joints, n)?)?;
    out.set_item("contact_since", d.contact_since)?;
    out.set_item("collision", d.collision)?;
    out.set_item("new_collision", d.new_collision)?;
    out.set_item("collision_joints", mask(py, &d.collision_joints, n)?)?;
    out.set_item("collision_time", d.collision_time)?;
    Ok(out)
}

#[pymethods]
impl PyDetector {
    #[new]
    #[pyo3(signature = (contact, collision=None, debounce=1, accelerating=None, acceleration_level=None, speed_gain=None))]
    fn new(
        contact: &Bound<'_, PyAny>,
        collision: Option<&Bound<'_, PyAny>>,
        debounce: i64,
        accelerating: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        acceleration_level: Option<&Bound<'_, PyAny>>,
        speed_gain: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // Taken as i64 so that a negative one is this ValueError, not pyo3's OverflowError.
        let debounce = u32::try_from(debounce).map_err(|_| {
            PyValueError::new_err(format!(
                "debounce: a number of samples from 0 (as 1) to {}, got {debounce}",
                u32::MAX
            ))
        })?;
        let n = len_of(contact, "contact")?;
        let lo = threshold_vector(contact, "contact", n)?;
        let hi = match collision {
            Some(c) => threshold_vector(c, "collision", n)?,
            None => lo,
        };
        check_levels(&lo, &hi, n, "collision")?;
        let mut policy = ThresholdPolicy::two_level(lo, hi);
        if let Some((a, b)) = accelerating {
            let (a, b) = (
                threshold_vector(&a, "accelerating[0]", n)?,
                threshold_vector(&b, "accelerating[1]", n)?,
            );
            check_levels(&a, &b, n, "accelerating")?;
            policy.accelerating = Some((a, b));
            let level = acceleration_level.ok_or_else(|| {
                PyValueError::new_err("acceleration_level: required with accelerating")
            })?;
            policy.acceleration_level = threshold_vector(level, "acceleration_level", n)?;
        }
        if let Some(g) = speed_gain {
            policy.speed_gain = threshold_vector(g, "speed_gain", n)?;
        }
        if let (None, Some(_)) = (&policy.accelerating, acceleration_level) {
            return Err(PyValueError::new_err(
                "acceleration_level: only with accelerating (the levels it switches to)",
            ));
        }
        Ok(Self {
            n,
            inner: Detector::new(n, policy, debounce),
            last_t: None,
        })
    }

    /// Clears the latch; time may start again.
    fn reset(&mut self) {
        self.inner.reset();
        self.last_t = None;
    }

    /// One sample of mu at time t (qd, qdd for motion-dependent thresholds) -> dict.
    #[pyo3(signature = (mu, t, qd=None, qdd=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        mu: &Bound<'py, PyAny>,
        t: f64,
        qd: Option<&Bound<'py, PyAny>>,
        qdd: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n;
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t: must be finite, got {t}")));
        }
        self.check_time(t, "t")?;
        let mu = joint_vector(mu, "mu", n)?;
        let qd = match qd {
            Some(x) => joint_vector(x, "qd", n)?,
            None => JointVector::zeros(),
        };
        let qdd = match qdd {
            Some(x) => joint_vector(x, "qdd", n)?,
            None => JointVector::zeros(),
        };
        let d = *self.inner.step(t, &mu, &qd, &qdd);
        self.last_t = Some(t);
        detection_dict(py, &d, n)
    }

    /// A whole recording: mu (T, n) at times t (T,) -> dict with per-sample `contact` and
    /// `collision` (T,) flags, the `collision_time`, and the `collision_joints` (n,).
    #[pyo3(signature = (mu, t, qd=None, qdd=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        mu: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
        qdd: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n;
        let m = matrix_2d(mu, "mu", None, n)?;
        let mv = m.as_array();
        let rows = mv.dim().0;
        let times = vector_1d(t, "t", rows)?;
        let tv = times.as_array();
        if let Some(k) = tv.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!("t: row {k} is not finite")));
        }
        if let Some(&t0) = tv.first() {
            self.check_time(t0, "t: row 0")?;
        }
        if let Some(k) = (1..rows).find(|&k| tv[k] < tv[k - 1]) {
            return Err(PyValueError::new_err(format!(
                "t: row {k} goes back from {:?} to {:?}",
                tv[k - 1],
                tv[k]
            )));
        }
        check_finite_2d(&m, "mu")?;
        // As step() refuses them: a nan speed would make the levels nan, which count as
        // crossings, and latch a collision no joint saw.
        let checked = |a: &Bound<'py, PyAny>, name: &str| {
            let m = matrix_2d(a, name, Some(rows), n)?;
            check_finite_2d(&m, name)?;
            Ok::<_, PyErr>(m)
        };
        let qd = qd.map(|a| checked(a, "qd")).transpose()?;
        let qdd = qdd.map(|a| checked(a, "qdd")).transpose()?;
        let (qd, qdd) = (
            qd.as_ref().map(|a| a.as_array()),
            qdd.as_ref().map(|a| a.as_array()),
        );
        let get = |a: &Option<numpy::ndarray::ArrayView2<'_, f64>>, k: usize| -> JointVector<MAX> {
            match a {
                Some(a) => JointVector::from_fn(|i, _| if i < n { a[(k, i)] } else { 0.0 }),
                None => JointVector::zeros(),
            }
        };
        // A batch: the GIL is released while it runs.
        let inner = &mut self.inner;
        let (contact, collision) = py.detach(|| {
            let mut contact = Vec::with_capacity(rows);
            let mut collision = Vec::with_capacity(rows);
            for k in 0..rows {
                let row = JointVector::<MAX>::from_fn(|i, _| if i < n { mv[(k, i)] } else { 0.0 });
                let d = inner.step(tv[k], &row, &get(&qd, k), &get(&qdd, k));
                contact.push(d.contact);
                collision.push(d.collision);
            }
            (contact, collision)
        });
        if let Some(&t) = tv.last() {
            self.last_t = Some(t);
        }
        let d = *self.inner.state();
        let out = detection_dict(py, &d, n)?;
        let np = py.import("numpy")?;
        out.set_item("contact", np.call_method1("array", (contact, "bool"))?)?;
        out.set_item("collision", np.call_method1("array", (collision, "bool"))?)?;
        Ok(out)
    }
}

fn wrench_dict<'py>(py: Python<'py>, w: &WrenchEstimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("force", PyArray1::from_slice(py, w.force.as_slice()))?;
    d.set_item("moment", PyArray1::from_slice(py, w.moment.as_slice()))?;
    d.set_item("point", PyArray1::from_slice(py, w.point.as_slice()))?;
    d.set_item("rank", w.rank)?;
    d.set_item("condition", w.condition)?;
    d.set_item("damping", w.damping)?;
    d.set_item(
        "force_bound",
        PyArray1::from_slice(py, w.force_bound.as_slice()),
    )?;
    d.set_item(
        "moment_bound",
        PyArray1::from_slice(py, w.moment_bound.as_slice()),
    )?;
    Ok(d)
}

fn damping(on: bool) -> DampingConfig {
    if on {
        DampingConfig::default()
    } else {
        DampingConfig {
            max_damping: 0.0,
            ..DampingConfig::default()
        }
    }
}

/// Contact link (58) on trees: (link name or None, consistent, flagged joints).
#[pyfunction]
pub fn contact_link<'py>(
    py: Python<'py>,
    model: &PyModel,
    mu: &Bound<'py, PyAny>,
    threshold: &Bound<'py, PyAny>,
) -> PyResult<(Option<String>, bool, Bound<'py, PyAny>)> {
    let n = model.n();
    let mu = joint_vector(mu, "mu", n)?;
    let th = threshold_vector(threshold, "threshold", n)?;
    let c = isolation::contact_link(&model.robot.model, &mu, &th);
    Ok((
        c.body.map(|b| model.robot.body_links[b].clone()),
        c.consistent,
        mask(py, &c.joints, n)?,
    ))
}

/// Line of action (63)-(64) of a pure force from a wrench (f, m about an origin):
/// (closest point r_d, unit direction), or None for a zero force.
#[pyfunction]
pub fn line_of_action<'py>(
    py: Python<'py>,
    force: &Bound<'py, PyAny>,
    moment: &Bound<'py, PyAny>,
) -> PyResult<Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)>> {
    let f = vec3(force, "force")?;
    let m = vec3(moment, "moment")?;
    Ok(isolation::line_of_action(&f, &m).map(|l| {
        (
            PyArray1::from_slice(py, l.point.as_slice()),
            PyArray1::from_slice(py, l.direction.as_slice()),
        )
    }))
}

/// The contact point on a known axis of a link (75)-(77), from a wrench (f, m about a point
/// of the axis, the link frame's origin for external_wrench) and the axis direction:
/// {"nu": distance along the unit axis, "point": nu * axis/|axis|, "lambda": the parameter
/// along the line of action, "error": (77)}, or None for a zero force or a line parallel to
/// the axis.
#[pyfunction]
pub fn contact_on_axis<'py>(
    py: Python<'py>,
    force: &Bound<'py, PyAny>,
    moment: &Bound<'py, PyAny>,
    axis: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let f = vec3(force, "force")?;
    let m = vec3(moment, "moment")?;
    let e = vec3(axis, "axis")?;
    let Some(c) =
        isolation::line_of_action(&f, &m).and_then(|l| isolation::contact_on_axis(&l, &e))
    else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("nu", c.nu)?;
    d.set_item(
        "point",
        PyArray1::from_slice(py, (e.normalize() * c.nu).as_slice()),
    )?;
    d.set_item("lambda", c.lambda)?;
    d.set_item("error", c.error)?;
    Ok(Some(d))
}

/// The isolation pipeline (58), (61), (63)-(64), Fig. 5 on the link surfaces from the URDF
/// collision primitives (cylinders as capsules unless capsules=False) -> dict.
#[pyfunction]
#[pyo3(signature = (model, q, mu, threshold, capsules=true, damping_on=true))]
pub fn isolate<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    mu: &Bound<'py, PyAny>,
    threshold: &Bound<'py, PyAny>,
    capsules: bool,
    damping_on: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = model.n();
    let q = joint_vector(q, "q", n)?;
    let mu = joint_vector(mu, "mu", n)?;
    let th = threshold_vector(threshold, "threshold", n)?;
    let surfaces: Vec<LinkSurface> = model.robot.link_surfaces(capsules);
    let mut ws = model.ws()?;
    let iso: Isolation<MAX> = isolation::isolate(
        &model.robot.model,
        &mut ws,
        &q,
        &mu,
        &th,
        &surfaces,
        &damping(damping_on),
    )
    .map_err(sample_err)?;
    let d = PyDict::new(py);
    d.set_item(
        "link",
        iso.link.body.map(|b| model.robot.body_links[b].clone()),
    )?;
    d.set_item("consistent", iso.link.consistent)?;
    d.set_item("joints", mask(py, &iso.link.joints, n)?)?;
    d.set_item(
        "wrench",
        iso.wrench.map(|w| wrench_dict(py, &w)).transpose()?,
    )?;
    d.set_item(
        "line_point",
        iso.line
            .map(|l| PyArray1::from_slice(py, l.point.as_slice())),
    )?;
    d.set_item(
        "line_direction",
        iso.line
            .map(|l| PyArray1::from_slice(py, l.direction.as_slice())),
    )?;
    d.set_item(
        "push",
        iso.push.map(|p| PyArray1::from_slice(py, p.as_slice())),
    )?;
    d.set_item(
        "pull",
        iso.pull.map(|p| PyArray1::from_slice(py, p.as_slice())),
    )?;
    Ok(d)
}

fn body_of(model: &PyModel, link: &str) -> PyResult<(usize, Transform)> {
    let f = model
        .robot
        .link(link)
        .ok_or_else(|| PyKeyError::new_err(format!("link '{link}' is not in the model")))?;
    let b = f.body.ok_or_else(|| {
        PyValueError::new_err(format!(
            "link '{link}' is on the fixed base: no wrench can be identified there"
        ))
    })?;
    Ok((b, f.placement))
}

/// External wrench at a known contact point (65): (J_c^T)^# mu by damped least squares at the
/// origin of `link` or at `point` (link frame), world-aligned, with rank, condition number
/// and the per-axis bound from `threshold`.
#[pyfunction]
#[pyo3(signature = (model, q, link, mu, point=None, threshold=None, damping_on=true))]
#[allow(clippy::too_many_arguments)]
pub fn external_wrench<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    link: &str,
    mu: &Bound<'py, PyAny>,
    point: Option<&Bound<'py, PyAny>>,
    threshold: Option<&Bound<'py, PyAny>>,
    damping_on: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = model.n();
    let q = joint_vector(q, "q", n)?;
    let mu = joint_vector(mu, "mu", n)?;
    let (body, p) = model.link_point(link, point)?;
    let body =
        body.ok_or_else(|| PyValueError::new_err(format!("link '{link}' is on the fixed base")))?;
    let th = threshold
        .map(|t| threshold_vector(t, "threshold", n))
        .transpose()?;
    let mut ws = model.ws()?;
    let w = ident::external_wrench(
        &model.robot.model,
        &mut ws,
        &q,
        body,
        &p,
        &mu,
        th.as_ref(),
        &damping(damping_on),
    )
    .map_err(sample_err)?;
    wrench_dict(py, &w)
}

/// Virtual wrist force/torque sensor (66) at the frame of `link`: dict with the world-aligned
/// wrench and `local` (in the link frame).
#[pyfunction]
#[pyo3(signature = (model, q, link, mu, threshold=None, damping_on=true))]
pub fn virtual_wrist_sensor<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    link: &str,
    mu: &Bound<'py, PyAny>,
    threshold: Option<&Bound<'py, PyAny>>,
    damping_on: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = model.n();
    let q = joint_vector(q, "q", n)?;
    let mu = joint_vector(mu, "mu", n)?;
    let (body, sensor) = body_of(model, link)?;
    let th = threshold
        .map(|t| threshold_vector(t, "threshold", n))
        .transpose()?;
    let mut ws = model.ws()?;
    let (w, local) = ident::virtual_wrist_sensor(
        &model.robot.model,
        &mut ws,
        &q,
        body,
        &sensor,
        &mu,
        th.as_ref(),
        &damping(damping_on),
    )
    .map_err(sample_err)?;
    let d = wrench_dict(py, &w)?;
    d.set_item("local", wrench_dict(py, &local)?)?;
    Ok(d)
}

/// Payload at the frame of `link` from residuals (T, n) at configurations (T, n) while the
/// payload is the only external load: dict(mass, com (link frame), com_rank, samples).
#[pyfunction]
pub fn estimate_payload<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    mu: &Bound<'py, PyAny>,
    link: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let n = model.n();
    let qa = matrix_2d(q, "q", None, n)?;
    let rows = qa.as_array().dim().0;
    let ma = matrix_2d(mu, "mu", Some(rows), n)?;
    let (body, sensor) = body_of(model, link)?;
    let (qv, mv) = (qa.as_array(), ma.as_array());
    // A batch: the GIL is released while it runs.
    let est = py.detach(|| -> PyResult<PayloadEstimator> {
        let mut est = PayloadEstimator::new(*model.robot.model.gravity());
        let mut ws = model.ws_detached();
        let cfg = DampingConfig::default();
        for k in 0..rows {
            let qk = JointVector::<MAX>::from_fn(|i, _| if i < n { qv[(k, i)] } else { 0.0 });
            let mk = JointVector::<MAX>::from_fn(|i, _| if i < n { mv[(k, i)] } else { 0.0 });
            if (0..n).any(|i| !qk[i].is_finite() || !mk[i].is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "row {k}: q and mu must be finite"
                )));
            }
            let (w, _) = ident::virtual_wrist_sensor(
                &model.robot.model,
                &mut ws,
                &qk,
                body,
                &sensor,
                &mk,
                None,
                &cfg,
            )
            .map_err(sample_err)?;
            let rot = ws.body_poses()[body].rot * sensor.rot;
            est.add(&w, &rot);
        }
        Ok(est)
    })?;
    let e = est
        .estimate()
        .ok_or_else(|| PyValueError::new_err("q: no samples"))?;
    let d = PyDict::new(py);
    d.set_item("mass", e.mass)?;
    d.set_item("com", PyArray1::from_slice(py, e.com.as_slice()))?;
    d.set_item("com_rank", e.com_rank)?;
    d.set_item("samples", e.samples)?;
    Ok(d)
}

/// Per-joint max |mu| of a (T, n) array (the mu_max of IV-A).
#[pyfunction]
pub fn max_abs<'py>(
    py: Python<'py>,
    mu: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = matrix_any(mu, "mu")?;
    let v = a.as_array();
    let out: Vec<f64> = (0..v.dim().1)
        .map(|j| v.column(j).iter().fold(0.0f64, |m, x| m.max(x.abs())))
        .collect();
    Ok(to_py_vec(py, out))
}
