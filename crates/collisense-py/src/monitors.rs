//! The monitoring methods in Python: one class per method with `step(...)` and `run(...)`
//! (the batch call releases the GIL). `run` is all or nothing: a bad row raises ValueError
//! naming it and leaves the monitor as it was before the call.

use collisense_core::monitor::{
    AbsoluteTorque, Acceleration, DirectEstimation, EnergyForm, EnergyObserver, FrictionCorrection,
    FrictionFit, Integration, InverseDynamics, LinkStateEstimator, MomentumObserver,
    MotorFrictionObserver, TorqueChange, TorqueTube, TotalMomentumObserver, TubeSample,
    VelocityObserver,
};
use collisense_core::{JointState, JointVector, SampleError, TorqueSource};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{MAX, joint_vector, matrix_2d, to_py_vec, to_py_vector, vector_1d};
use crate::model::PyModel;

pub(crate) fn sample_err(e: SampleError) -> PyErr {
    PyValueError::new_err(describe(&e, &[]))
}

/// The error's message with the core's field names replaced by the Python argument names
/// (`tau_m` -> `tau` when `tau` feeds the motor torque) and a non-advancing time named `t`.
pub(crate) fn describe(e: &SampleError, fields: &[(Field, &'static str, bool)]) -> String {
    let arg = |what: &str| {
        fields
            .iter()
            .find(|(f, _, _)| f.state_name() == what)
            .map(|(_, a, _)| *a)
            .unwrap_or(what)
            .to_owned()
    };
    match *e {
        SampleError::NonFinite { what, joint } => format!("{}[{joint}] is not finite", arg(what)),
        SampleError::OutOfRange { what, joint, value } => {
            use collisense_core::monitor::{POSITION_TOLERANCE, TORQUE_FACTOR, VELOCITY_FACTOR};
            let why = match what {
                "q" => {
                    format!("more than {POSITION_TOLERANCE} rad beyond the model's joint limits")
                }
                "qd" | "theta_dot" => {
                    format!("beyond {VELOCITY_FACTOR}x the model's velocity limit")
                }
                _ => format!("beyond {TORQUE_FACTOR}x the model's effort limit"),
            };
            format!("{}[{joint}] = {value} is out of range ({why})", arg(what))
        }
        SampleError::BadTime { dt } => format!("t: the sample time must advance (step {dt})"),
        other => other.to_string(),
    }
}

pub(crate) fn torque_source(s: &str) -> PyResult<TorqueSource> {
    match s {
        "motor" | "tau_m" => Ok(TorqueSource::Motor),
        "joint" | "tau_j" => Ok(TorqueSource::Joint),
        other => Err(PyValueError::new_err(format!(
            "torque: expected 'motor' or 'joint', got '{other}'"
        ))),
    }
}

fn integration(s: &str) -> PyResult<Integration> {
    match s {
        "trapezoid" => Ok(Integration::Trapezoid),
        "zoh" | "zero_order_hold" => Ok(Integration::ZeroOrderHold),
        other => Err(PyValueError::new_err(format!(
            "integration: expected 'trapezoid' or 'zoh', got '{other}'"
        ))),
    }
}

/// A gain given as a float or an (n,) array, finite and > 0.
pub(crate) fn gain_vector(
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: usize,
) -> PyResult<JointVector<MAX>> {
    let v = if let Ok(x) = obj.extract::<f64>() {
        JointVector::<MAX>::from_element(x)
    } else {
        joint_vector(obj, name, n)?
    };
    if (0..n).any(|i| !(v[i].is_finite() && v[i] > 0.0)) {
        return Err(PyValueError::new_err(format!(
            "{name}: must be finite and > 0 on every joint"
        )));
    }
    Ok(v)
}

/// A per-joint value given as a float (every joint) or an (n,) array.
#[derive(FromPyObject)]
pub(crate) enum PerJoint<'py> {
    Scalar(f64),
    Array(Bound<'py, PyAny>),
}

/// A per-joint coefficient, finite and >= 0 (unlike a gain, 0 is allowed: a joint without
/// that friction term).
fn nonneg_vector(obj: &PerJoint<'_>, name: &str, n: usize) -> PyResult<JointVector<MAX>> {
    let v = match obj {
        PerJoint::Scalar(x) => JointVector::<MAX>::from_element(*x),
        PerJoint::Array(a) => joint_vector(a, name, n)?,
    };
    if (0..n).any(|i| !(v[i].is_finite() && v[i] >= 0.0)) {
        return Err(PyValueError::new_err(format!(
            "{name}: must be finite and >= 0 on every joint"
        )));
    }
    Ok(v)
}

fn check_dt(dt: f64) -> PyResult<f64> {
    if dt.is_finite() && dt > 0.0 {
        Ok(dt)
    } else {
        Err(PyValueError::new_err(format!(
            "dt: must be finite and > 0, got {dt}"
        )))
    }
}

/// Sample clock: explicit times, or the nominal `dt` after the last sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Clock {
    pub dt: f64,
    pub last: Option<f64>,
}

impl Clock {
    /// A clock of step `dt` (checked) that has seen no sample.
    pub fn new(dt: f64) -> PyResult<Self> {
        Ok(Clock {
            dt: check_dt(dt)?,
            last: None,
        })
    }

    pub fn next(&self, t: Option<f64>) -> PyResult<f64> {
        match t {
            Some(t) if !t.is_finite() => {
                Err(PyValueError::new_err(format!("t: must be finite, got {t}")))
            }
            Some(t) => Ok(t),
            None => Ok(self.last.map_or(0.0, |l| l + self.dt)),
        }
    }
}

use numpy::PyUntypedArrayMethods;

/// (T, n) inputs as row-major slices: numpy's own memory when C-contiguous float64 (no
/// copy), else a row-major copy.
pub(crate) struct Batch<'py> {
    pub rows: usize,
    arrays: Vec<numpy::PyReadonlyArray2<'py, f64>>,
    copies: Vec<Option<Vec<f64>>>,
    t_array: Option<numpy::PyReadonlyArray1<'py, f64>>,
    t_copy: Option<Vec<f64>>,
}

impl Batch<'_> {
    /// Input `c`, row-major (rows x n).
    pub fn data(&self, c: usize) -> &[f64] {
        match &self.copies[c] {
            Some(v) => v,
            None => self.arrays[c].as_slice().unwrap_or(&[]),
        }
    }

    /// The sample times, if given.
    pub fn times(&self) -> Option<&[f64]> {
        match (&self.t_copy, &self.t_array) {
            (Some(v), _) => Some(v),
            (None, Some(a)) => a.as_slice().ok(),
            (None, None) => None,
        }
    }
}

pub(crate) fn batch<'py>(
    arrays: &[(&Bound<'py, PyAny>, &str)],
    cols: usize,
    t: Option<&Bound<'py, PyAny>>,
) -> PyResult<Batch<'py>> {
    let mut held = Vec::with_capacity(arrays.len());
    let mut copies = Vec::with_capacity(arrays.len());
    let mut rows = None;
    for (a, name) in arrays {
        let arr = matrix_2d(a, name, rows, cols)?;
        rows = Some(arr.as_array().dim().0);
        // as_slice() also accepts Fortran order: only C order can be read in place.
        copies.push(if arr.is_c_contiguous() && arr.as_slice().is_ok() {
            None
        } else {
            Some(arr.as_array().iter().copied().collect::<Vec<f64>>())
        });
        held.push(arr);
    }
    let rows = rows.unwrap_or(0);
    let (t_array, t_copy) = match t {
        Some(t) if !t.is_none() => {
            let a = vector_1d(t, "t", rows)?;
            if a.is_c_contiguous() && a.as_slice().is_ok() {
                (Some(a), None)
            } else {
                let v = a.as_array().iter().copied().collect();
                (None, Some(v))
            }
        }
        _ => (None, None),
    };
    Ok(Batch {
        rows,
        arrays: held,
        copies,
        t_array,
        t_copy,
    })
}

/// The JointState fields a Python monitor takes, in argument order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Field {
    Q,
    Qd,
    Qdd,
    ThetaDot,
    TauM,
    TauJ,
    TauF,
    QDes,
    QdDes,
    QddDes,
}

impl Field {
    /// The JointState field's name, as the core names it in errors.
    fn state_name(self) -> &'static str {
        match self {
            Field::Q => "q",
            Field::Qd => "qd",
            Field::Qdd => "qdd",
            Field::ThetaDot => "theta_dot",
            Field::TauM => "tau_m",
            Field::TauJ => "tau_j",
            Field::TauF => "tau_f",
            Field::QDes => "q_des",
            Field::QdDes => "qd_des",
            Field::QddDes => "qdd_des",
        }
    }
}

/// The field `f` of `s`, to write in place.
fn field_mut(s: &mut JointState<MAX>, f: Field) -> &mut JointVector<MAX> {
    match f {
        Field::Q => &mut s.q,
        Field::Qd => &mut s.qd,
        Field::Qdd => &mut s.qdd,
        Field::ThetaDot => &mut s.theta_dot,
        Field::TauM => &mut s.tau_m,
        Field::TauJ => &mut s.tau_j,
        Field::TauF => &mut s.tau_f,
        Field::QDes => &mut s.q_des,
        Field::QdDes => &mut s.qd_des,
        Field::QddDes => &mut s.qdd_des,
    }
}

/// Row `k` of `data` (rows of `n`) into the first `n` entries of `v` (the core refuses
/// non-finite values and names the field).
#[inline]
fn fill_row(v: &mut JointVector<MAX>, data: &[f64], k: usize, n: usize) {
    v.as_mut_slice()[..n].copy_from_slice(&data[k * n..(k + 1) * n]);
}

pub(crate) fn set_field(s: &mut JointState<MAX>, f: Field, v: JointVector<MAX>) {
    match f {
        Field::Q => s.q = v,
        Field::Qd => s.qd = v,
        Field::Qdd => s.qdd = v,
        Field::ThetaDot => s.theta_dot = v,
        Field::TauM => s.tau_m = v,
        Field::TauJ => s.tau_j = v,
        Field::TauF => s.tau_f = v,
        Field::QDes => s.q_des = v,
        Field::QdDes => s.qd_des = v,
        Field::QddDes => s.qdd_des = v,
    }
}

/// What every monitor class wraps: a core method stepped on a JointState.
pub(crate) trait StepCore: Clone + Send {
    /// The monitoring signal of one sample into `out` (its first `out.len()` entries).
    fn step_into(
        &mut self,
        model: &collisense_core::Model<MAX>,
        ws: &mut collisense_core::Workspace<MAX>,
        s: &JointState<MAX>,
        out: &mut [f64],
    ) -> Result<(), SampleError>;
    fn reset_core(&mut self);
    /// The monitoring signal of one sample, by value.
    fn step_core(
        &mut self,
        model: &collisense_core::Model<MAX>,
        ws: &mut collisense_core::Workspace<MAX>,
        s: &JointState<MAX>,
    ) -> Result<JointVector<MAX>, SampleError> {
        let mut v = JointVector::<MAX>::zeros();
        self.step_into(model, ws, s, v.as_mut_slice())?;
        Ok(v)
    }
}

/// `StepCore` for a method whose `step` takes the workspace (`with_ws`) or not (`no_ws`).
macro_rules! step_core {
    ($t:ty, with_ws) => {
        step_core!($t, |me, m, ws, s| me.step(m, ws, s));
    };
    ($t:ty, no_ws) => {
        step_core!($t, |me, m, _ws, s| me.step(m, s));
    };
    ($t:ty, |$me:ident, $m:ident, $ws:ident, $s:ident| $call:expr) => {
        impl StepCore for $t {
            fn step_into(
                &mut self,
                $m: &collisense_core::Model<MAX>,
                $ws: &mut collisense_core::Workspace<MAX>,
                $s: &JointState<MAX>,
                out: &mut [f64],
            ) -> Result<(), SampleError> {
                let $me = self;
                let r = $call?;
                out.copy_from_slice(&r.as_slice()[..out.len()]);
                Ok(())
            }
            fn reset_core(&mut self) {
                self.reset()
            }
        }
    };
}

step_core!(MomentumObserver<MAX>, with_ws);
step_core!(VelocityObserver<MAX>, with_ws);
step_core!(TotalMomentumObserver<MAX>, with_ws);
step_core!(DirectEstimation<MAX>, with_ws);
step_core!(InverseDynamics<MAX>, with_ws);
step_core!(MotorFrictionObserver<MAX>, no_ws);
step_core!(AbsoluteTorque<MAX>, no_ws);
step_core!(TorqueChange<MAX>, no_ws);

impl StepCore for EnergyObserver<MAX> {
    fn step_into(
        &mut self,
        m: &collisense_core::Model<MAX>,
        ws: &mut collisense_core::Workspace<MAX>,
        s: &JointState<MAX>,
        out: &mut [f64],
    ) -> Result<(), SampleError> {
        let e = self.step(m, ws, s)?;
        out.fill(e);
        Ok(())
    }
    fn reset_core(&mut self) {
        self.reset()
    }
}

/// The shared state of a Python monitor: model, core method, field map, clock.
pub(crate) struct Core<M> {
    pub model: Py<PyModel>,
    pub inner: M,
    /// (field, argument name, optional)
    pub fields: Vec<(Field, &'static str, bool)>,
    /// An argument (by field index) this configuration does not read, with why: given, it is
    /// refused rather than silently dropped.
    pub unread: Option<(usize, &'static str)>,
    pub clock: Clock,
}

impl<M: StepCore> Core<M> {
    pub fn n(&self) -> usize {
        self.model.get().n()
    }

    pub fn reset(&mut self) {
        self.inner.reset_core();
        self.clock.last = None;
    }

    /// Refuses the argument this configuration does not read, if it is given.
    fn refuse_unread(&self, args: &[Option<&Bound<'_, PyAny>>]) -> PyResult<()> {
        match self.unread {
            Some((i, why)) if args.get(i).copied().flatten().is_some_and(|a| !a.is_none()) => Err(
                PyValueError::new_err(format!("{}: {why}", self.fields[i].1)),
            ),
            _ => Ok(()),
        }
    }

    pub fn step(
        &mut self,
        args: &[Option<&Bound<'_, PyAny>>],
        t: Option<f64>,
    ) -> PyResult<JointVector<MAX>> {
        let pm = self.model.get();
        let n = pm.n();
        self.refuse_unread(args)?;
        let t = self.clock.next(t)?;
        let mut s = JointState {
            t,
            ..Default::default()
        };
        for (&(f, name, optional), a) in self.fields.iter().zip(args) {
            match a.filter(|a| !a.is_none()) {
                Some(a) => set_field(&mut s, f, joint_vector(a, name, n)?),
                None if optional => {}
                None => return Err(PyValueError::new_err(format!("{name}: required"))),
            }
        }
        let mut ws = pm.ws()?;
        let r = self
            .inner
            .step_core(&pm.robot.model, &mut ws, &s)
            .map_err(|e| PyValueError::new_err(describe(&e, &self.fields)))?;
        self.clock.last = Some(t);
        Ok(r)
    }

    /// Rows of (T, n) inputs through the method with the GIL released; all or nothing.
    pub fn run(
        &mut self,
        py: Python<'_>,
        args: &[Option<&Bound<'_, PyAny>>],
        t: Option<&Bound<'_, PyAny>>,
        out_cols: usize,
    ) -> PyResult<(usize, Vec<f64>)> {
        self.refuse_unread(args)?;
        let pm = self.model.get();
        let n = pm.n();
        let mut inputs = Vec::new();
        let mut used = Vec::new();
        for (&(f, name, optional), a) in self.fields.iter().zip(args) {
            match a.filter(|a| !a.is_none()) {
                Some(a) => {
                    inputs.push((a, name));
                    used.push(f);
                }
                None if optional => {}
                None => return Err(PyValueError::new_err(format!("{name}: required"))),
            }
        }
        let b = batch(&inputs, n, t)?;
        let rows = b.rows;
        let data: Vec<&[f64]> = (0..used.len()).map(|c| b.data(c)).collect();
        let times = b.times();
        let saved = (self.inner.clone(), self.clock);
        let fields = self.fields.clone();
        let (inner, clock) = (&mut self.inner, &mut self.clock);
        let out = py.detach(|| -> Result<Vec<f64>, String> {
            let mut ws = pm.ws_detached();
            let mut out = vec![0.0; rows * out_cols];
            // One state for the whole batch; each row overwrites the first n entries of the
            // fields it uses, so a row costs what n joints cost at any capacity.
            let mut s = JointState::<MAX>::default();
            for k in 0..rows {
                s.t = match times {
                    Some(ts) => ts[k],
                    None => clock.last.map_or(0.0, |l| l + clock.dt),
                };
                for (c, &f) in used.iter().enumerate() {
                    fill_row(field_mut(&mut s, f), data[c], k, n);
                }
                inner
                    .step_into(
                        &pm.robot.model,
                        &mut ws,
                        &s,
                        &mut out[k * out_cols..(k + 1) * out_cols],
                    )
                    .map_err(|e| format!("row {k}: {}", describe(&e, &fields)))?;
                clock.last = Some(s.t);
            }
            Ok(out)
        });
        match out {
            Ok(v) => Ok((rows, v)),
            Err(e) => {
                (self.inner, self.clock) = saved;
                Err(PyValueError::new_err(e))
            }
        }
    }
}

/// Generates a monitor class with `step(<fields>, t=None)`, `run(<FIELDS>, t=None)` and
/// `reset()`; the constructor is written per class.
macro_rules! monitor_class {
    ($py:ident, $pyname:literal, $doc:literal, $core:ty, [$($arg:ident),*], [$($opt:ident),*]) => {
        #[doc = $doc]
        #[pyclass(name = $pyname, module = "collisense._native")]
        pub struct $py {
            core: Core<$core>,
        }

        #[pymethods]
        impl $py {
            /// Forgets the state, if the method has one (an algebraic method has nothing to
            /// forget); the next sample starts afresh.
            fn reset(&mut self) {
                self.core.reset();
            }

            /// Consumes one sample (time `t`, or the last time + dt) and returns the monitoring
            /// signal (n,).
            #[pyo3(signature = ($($arg),*, t=None $(, $opt=None)*))]
            fn step<'py>(&mut self, py: Python<'py>, $($arg: Option<&Bound<'py, PyAny>>),*, t: Option<f64> $(, $opt: Option<&Bound<'py, PyAny>>)*) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let r = self.core.step(&[$($arg),* $(, $opt)*], t)?;
                Ok(to_py_vector(py, &r, self.core.n()))
            }

            /// The monitoring signal (T, n) for (T, n) inputs, with optional timestamps t (T,);
            /// equal to a loop of step(). The GIL is released.
            #[pyo3(signature = ($($arg),*, t=None $(, $opt=None)*))]
            fn run<'py>(&mut self, py: Python<'py>, $($arg: Option<&Bound<'py, PyAny>>),*, t: Option<&Bound<'py, PyAny>> $(, $opt: Option<&Bound<'py, PyAny>>)*) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let n = self.core.n();
                let (rows, out) = self.core.run(py, &[$($arg),* $(, $opt)*], t, n)?;
                crate::convert::vec_to_py_array2(py, rows, n, out)
            }

            /// Nominal sample time used when no time is given.
            #[getter]
            fn dt(&self) -> f64 {
                self.core.clock.dt
            }
        }
    };
}

fn core<M>(
    model: Py<PyModel>,
    inner: M,
    fields: Vec<(Field, &'static str, bool)>,
    dt: f64,
) -> PyResult<Core<M>> {
    Ok(Core {
        model,
        inner,
        fields,
        unread: None,
        clock: Clock::new(dt)?,
    })
}

fn tau_field(torque: TorqueSource) -> Field {
    match torque {
        TorqueSource::Motor => Field::TauM,
        TorqueSource::Joint => Field::TauJ,
    }
}

monitor_class!(
    PyMomentumObserver,
    "MomentumObserver",
    "Generalized momentum observer (44)-(46): rdot = K_O (tau_ext - r) (47). With torque='joint' it is the link momentum observer (67) of flexible-joint robots (tau = tau_J).",
    MomentumObserver<MAX>,
    [q, qd, tau],
    [tau_f]
);

#[pymethods]
impl PyMomentumObserver {
    #[new]
    #[pyo3(signature = (model, gain, dt, torque="motor", integration="trapezoid"))]
    fn new(
        model: Py<PyModel>,
        gain: &Bound<'_, PyAny>,
        dt: f64,
        torque: &str,
        integration: &str,
    ) -> PyResult<Self> {
        let pm = model.get();
        let gain = gain_vector(gain, "gain", pm.n())?;
        let src = torque_source(torque)?;
        let inner = MomentumObserver::new(&pm.robot.model, gain, src)
            .map_err(sample_err)?
            .with_integration(self::integration(integration)?);
        let fields = vec![
            (Field::Q, "q", false),
            (Field::Qd, "qd", false),
            (tau_field(src), "tau", false),
            (Field::TauF, "tau_f", true),
        ];
        Ok(Self {
            core: core(model, inner, fields, dt)?,
        })
    }

    /// The gains K_O (n,).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.core.inner.gain(), self.core.n())
    }

    /// The last residual r (n,).
    #[getter]
    fn residual<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.core.inner.residual(), self.core.n())
    }
}

monitor_class!(
    PyVelocityObserver,
    "VelocityObserver",
    "Joint velocity observer (37)-(38): rdot = K_O M^-1(q) (tau_ext - r) (41), configuration dependent.",
    VelocityObserver<MAX>,
    [q, qd, tau],
    [tau_f]
);

#[pymethods]
impl PyVelocityObserver {
    #[new]
    #[pyo3(signature = (model, gain, dt, torque="motor"))]
    fn new(model: Py<PyModel>, gain: &Bound<'_, PyAny>, dt: f64, torque: &str) -> PyResult<Self> {
        let pm = model.get();
        let gain = gain_vector(gain, "gain", pm.n())?;
        let src = torque_source(torque)?;
        let inner = VelocityObserver::new(&pm.robot.model, gain, src).map_err(sample_err)?;
        let fields = vec![
            (Field::Q, "q", false),
            (Field::Qd, "qd", false),
            (tau_field(src), "tau", false),
            (Field::TauF, "tau_f", true),
        ];
        Ok(Self {
            core: core(model, inner, fields, dt)?,
        })
    }

    /// The acceleration estimate qdd = M^-1 (tau - n + r) (37) at the last sample (n,); zero
    /// until the second sample.
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.core.inner.acceleration(), self.core.n())
    }
}

monitor_class!(
    PyTotalMomentumObserver,
    "TotalMomentumObserver",
    "Total momentum observer (69)-(70) of flexible-joint robots: needs theta_dot and tau_m, no joint torque sensor.",
    TotalMomentumObserver<MAX>,
    [q, qd, theta_dot, tau_m],
    [tau_f]
);

#[pymethods]
impl PyTotalMomentumObserver {
    #[new]
    #[pyo3(signature = (model, gain, dt, motor_inertia))]
    fn new(
        model: Py<PyModel>,
        gain: &Bound<'_, PyAny>,
        dt: f64,
        motor_inertia: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let pm = model.get();
        let gain = gain_vector(gain, "gain", pm.n())?;
        let b = gain_vector(motor_inertia, "motor_inertia", pm.n())?;
        let inner = TotalMomentumObserver::new(&pm.robot.model, gain, b).map_err(sample_err)?;
        let fields = vec![
            (Field::Q, "q", false),
            (Field::Qd, "qd", false),
            (Field::ThetaDot, "theta_dot", false),
            (Field::TauM, "tau_m", false),
            (Field::TauF, "tau_f", true),
        ];
        Ok(Self {
            core: core(model, inner, fields, dt)?,
        })
    }
}

monitor_class!(
    PyMotorFrictionObserver,
    "MotorFrictionObserver",
    "Motor-side residual estimating the motor friction tau_F,theta (ref. [67]); step returns the friction estimate.",
    MotorFrictionObserver<MAX>,
    [theta_dot, tau_m, tau_j],
    []
);

#[pymethods]
impl PyMotorFrictionObserver {
    #[new]
    #[pyo3(signature = (model, gain, dt, motor_inertia))]
    fn new(
        model: Py<PyModel>,
        gain: &Bound<'_, PyAny>,
        dt: f64,
        motor_inertia: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let pm = model.get();
        let gain = gain_vector(gain, "gain", pm.n())?;
        let b = gain_vector(motor_inertia, "motor_inertia", pm.n())?;
        let inner = MotorFrictionObserver::new(&pm.robot.model, gain, b).map_err(sample_err)?;
        let fields = vec![
            (Field::ThetaDot, "theta_dot", false),
            (Field::TauM, "tau_m", false),
            (Field::TauJ, "tau_j", false),
        ];
        Ok(Self {
            core: core(model, inner, fields, dt)?,
        })
    }
}

monitor_class!(
    PyDirectEstimation,
    "DirectEstimation",
    "Direct estimation (31): tau_ext = M qdd + C qd + g - tau, qdd measured or numerically differentiated (cutoff_hz).",
    DirectEstimation<MAX>,
    [q, qd, tau],
    [qdd, tau_f]
);

#[pymethods]
impl PyDirectEstimation {
    #[new]
    #[pyo3(signature = (model, dt, torque="motor", cutoff_hz=None))]
    fn new(model: Py<PyModel>, dt: f64, torque: &str, cutoff_hz: Option<f64>) -> PyResult<Self> {
        let src = torque_source(torque)?;
        let acc = match cutoff_hz {
            Some(c) => Acceleration::Differentiated { cutoff_hz: c },
            None => Acceleration::Measured,
        };
        let inner = DirectEstimation::new(src, acc).map_err(sample_err)?;
        let fields = vec![
            (Field::Q, "q", false),
            (Field::Qd, "qd", false),
            (tau_field(src), "tau", false),
            (Field::Qdd, "qdd", cutoff_hz.is_some()),
            (Field::TauF, "tau_f", true),
        ];
        let mut core = core(model, inner, fields, dt)?;
        if cutoff_hz.is_some() {
            core.unread = Some((
                3,
                "this DirectEstimation differentiates qd (cutoff_hz is set) and reads no qdd; \
                 leave qdd out, or use cutoff_hz=None to take the measured one",
            ));
        }
        Ok(Self { core })
    }

    /// True when qdd is measured (an input of step and run), False when qd is differentiated.
    #[getter]
    fn measured_qdd(&self) -> bool {
        self.core
            .fields
            .iter()
            .any(|&(f, _, optional)| f == Field::Qdd && !optional)
    }
}

monitor_class!(
    PyInverseDynamics,
    "InverseDynamics",
    "Inverse dynamics method (33)-(34): tau_ext = NE(q_d, qd_d, qdd_d) - tau on the desired trajectory.",
    InverseDynamics<MAX>,
    [q_des, qd_des, qdd_des, tau],
    [tau_f]
);

#[pymethods]
impl PyInverseDynamics {
    #[new]
    #[pyo3(signature = (model, dt, torque="motor"))]
    fn new(model: Py<PyModel>, dt: f64, torque: &str) -> PyResult<Self> {
        let src = torque_source(torque)?;
        let fields = vec![
            (Field::QDes, "q_des", false),
            (Field::QdDes, "qd_des", false),
            (Field::QddDes, "qdd_des", false),
            (tau_field(src), "tau", false),
            (Field::TauF, "tau_f", true),
        ];
        Ok(Self {
            core: core(model, InverseDynamics::new(src), fields, dt)?,
        })
    }
}

monitor_class!(
    PyAbsoluteTorque,
    "AbsoluteTorque",
    "Absolute motor (or joint) torque of Tables I and II: mu = tau.",
    AbsoluteTorque<MAX>,
    [tau],
    []
);

#[pymethods]
impl PyAbsoluteTorque {
    #[new]
    #[pyo3(signature = (model, dt, torque="motor"))]
    fn new(model: Py<PyModel>, dt: f64, torque: &str) -> PyResult<Self> {
        let src = torque_source(torque)?;
        Ok(Self {
            core: core(
                model,
                AbsoluteTorque::new(src),
                vec![(tau_field(src), "tau", false)],
                dt,
            )?,
        })
    }
}

monitor_class!(
    PyTorqueChange,
    "TorqueChange",
    "Motor (or joint) torque change of Tables I and II: mu = d tau/dt, optionally low-pass filtered.",
    TorqueChange<MAX>,
    [tau],
    []
);

#[pymethods]
impl PyTorqueChange {
    #[new]
    #[pyo3(signature = (model, dt, torque="motor", cutoff_hz=0.0))]
    fn new(model: Py<PyModel>, dt: f64, torque: &str, cutoff_hz: f64) -> PyResult<Self> {
        let src = torque_source(torque)?;
        let inner = TorqueChange::new(src, cutoff_hz).map_err(sample_err)?;
        Ok(Self {
            core: core(model, inner, vec![(tau_field(src), "tau", false)], dt)?,
        })
    }
}

/// Energy observer (26) (form='total') or its kinetic form (28) (form='kinetic'): a scalar
/// residual, the filtered external power (27).
#[pyclass(name = "EnergyObserver", module = "collisense._native")]
pub struct PyEnergyObserver {
    core: Core<EnergyObserver<MAX>>,
}

#[pymethods]
impl PyEnergyObserver {
    #[new]
    #[pyo3(signature = (model, gain, dt, form="kinetic", torque="motor", integration="trapezoid"))]
    fn new(
        model: Py<PyModel>,
        gain: f64,
        dt: f64,
        form: &str,
        torque: &str,
        integration: &str,
    ) -> PyResult<Self> {
        let form = match form {
            "total" => EnergyForm::Total,
            "kinetic" => EnergyForm::Kinetic,
            other => {
                return Err(PyValueError::new_err(format!(
                    "form: expected 'total' or 'kinetic', got '{other}'"
                )));
            }
        };
        let src = torque_source(torque)?;
        let inner = EnergyObserver::new(gain, form, src)
            .map_err(sample_err)?
            .with_integration(self::integration(integration)?);
        Ok(Self {
            core: core(
                model,
                inner,
                vec![
                    (Field::Q, "q", false),
                    (Field::Qd, "qd", false),
                    (tau_field(src), "tau", false),
                    (Field::TauF, "tau_f", true),
                ],
                dt,
            )?,
        })
    }

    /// Forgets the state.
    fn reset(&mut self) {
        self.core.reset();
    }

    /// One sample -> the scalar residual r.
    #[pyo3(signature = (q, qd, tau, t=None, tau_f=None))]
    fn step(
        &mut self,
        q: Option<&Bound<'_, PyAny>>,
        qd: Option<&Bound<'_, PyAny>>,
        tau: Option<&Bound<'_, PyAny>>,
        t: Option<f64>,
        tau_f: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        Ok(self.core.step(&[q, qd, tau, tau_f], t)?[0])
    }

    /// Nominal sample time used when no time is given.
    #[getter]
    fn dt(&self) -> f64 {
        self.core.clock.dt
    }

    /// Residuals (T,) for (T, n) inputs; equal to a loop of step(). The GIL is released.
    #[pyo3(signature = (q, qd, tau, t=None, tau_f=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        q: Option<&Bound<'py, PyAny>>,
        qd: Option<&Bound<'py, PyAny>>,
        tau: Option<&Bound<'py, PyAny>>,
        t: Option<&Bound<'py, PyAny>>,
        tau_f: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (_, out) = self.core.run(py, &[q, qd, tau, tau_f], t, 1)?;
        Ok(to_py_vec(py, out))
    }
}

/// Link state of elastic joints (25): q = theta - K_J^-1 tau_J, qd = theta_dot - K_J^-1 d tau_J/dt.
#[pyclass(name = "LinkStateEstimator", module = "collisense._native")]
pub struct PyLinkStateEstimator {
    n: usize,
    inner: LinkStateEstimator<MAX>,
    clock: Clock,
}

#[pymethods]
impl PyLinkStateEstimator {
    #[new]
    #[pyo3(signature = (model, stiffness, dt, cutoff_hz=0.0))]
    fn new(
        model: &PyModel,
        stiffness: &Bound<'_, PyAny>,
        dt: f64,
        cutoff_hz: f64,
    ) -> PyResult<Self> {
        let n = model.n();
        let k = gain_vector(stiffness, "stiffness", n)?;
        let inner = LinkStateEstimator::new(n, k, cutoff_hz).map_err(sample_err)?;
        Ok(Self {
            n,
            inner,
            clock: Clock::new(dt)?,
        })
    }

    /// Forgets the state.
    fn reset(&mut self) {
        self.inner.reset();
        self.clock.last = None;
    }

    /// (q, qd) from theta, theta_dot, tau_j.
    #[pyo3(signature = (theta, theta_dot, tau_j, t=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        theta_dot: &Bound<'py, PyAny>,
        tau_j: &Bound<'py, PyAny>,
        t: Option<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let n = self.n;
        let (a, b, c) = (
            joint_vector(theta, "theta", n)?,
            joint_vector(theta_dot, "theta_dot", n)?,
            joint_vector(tau_j, "tau_j", n)?,
        );
        let t = self.clock.next(t)?;
        let (q, qd) = self.inner.step(t, &a, &b, &c).map_err(sample_err)?;
        self.clock.last = Some(t);
        Ok((to_py_vector(py, &q, n), to_py_vector(py, &qd, n)))
    }

    /// Joint torque of a series elastic joint from its two encoders: tau_J = K_J (theta - q).
    fn joint_torque<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n;
        let tau = self
            .inner
            .joint_torque(&joint_vector(theta, "theta", n)?, &joint_vector(q, "q", n)?);
        Ok(to_py_vector(py, &tau, n))
    }
}

/// The torque tube's first storage, in points (1 MB); it doubles as a first run fills it.
const TUBE_FIRST_STORAGE: usize = 1024;

/// Storage for `len` tube points, or a MemoryError if there is not that much memory.
fn tube_storage(len: usize) -> PyResult<Vec<TubeSample<MAX>>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "torque tube: no memory for {len} points of {} bytes",
            core::mem::size_of::<TubeSample<MAX>>()
        ))
    })?;
    v.resize(len, TubeSample::default());
    Ok(v)
}

/// Motor (or joint) torque tube of Tables I and II: record reference runs, then mu = tau_ref(t) - tau.
#[pyclass(name = "TorqueTube", module = "collisense._native")]
pub struct PyTorqueTube {
    model: Py<PyModel>,
    inner: TorqueTube<MAX, Vec<TubeSample<MAX>>>,
    /// The most points the tube may hold; its storage grows towards it as it records (a
    /// point holds 64 joints' band, 1 kB).
    capacity: usize,
    clock: Clock,
    torque: TorqueSource,
}

#[pymethods]
impl PyTorqueTube {
    #[new]
    #[pyo3(signature = (model, dt, capacity=100_000, torque="motor"))]
    fn new(model: Py<PyModel>, dt: f64, capacity: i64, torque: &str) -> PyResult<Self> {
        let src = torque_source(torque)?;
        // Taken as i64 so that a negative one is this ValueError, not pyo3's OverflowError.
        if !(1..=10_000_000).contains(&capacity) {
            return Err(PyValueError::new_err(format!(
                "capacity: must be between 1 and 10_000_000, got {capacity}"
            )));
        }
        let capacity = capacity as usize;
        let inner = TorqueTube::new(src, tube_storage(capacity.min(TUBE_FIRST_STORAGE))?);
        Ok(Self {
            model,
            inner,
            capacity,
            clock: Clock::new(dt)?,
            torque: src,
        })
    }

    /// Starts a run (recording or monitoring); time restarts at the next sample.
    fn start_run(&mut self) {
        self.inner.start_run();
        self.clock.last = None;
    }

    /// Ends a recorded run.
    fn finish_run(&mut self) {
        self.inner.finish_run();
        self.clock.last = None;
    }

    /// Records a reference sample.
    #[pyo3(signature = (tau, t=None))]
    fn record(&mut self, tau: &Bound<'_, PyAny>, t: Option<f64>) -> PyResult<()> {
        // A first run that fills the storage: double it, up to the capacity.
        let held = self.inner.capacity();
        if self.inner.runs() == 0 && self.inner.len() == held && held < self.capacity {
            let grown = tube_storage((2 * held).min(self.capacity))?;
            if self.inner.replace_buffer(grown).is_err() {
                return Err(PyValueError::new_err("torque tube: storage could not grow"));
            }
        }
        let pm = self.model.get();
        let t = self.clock.next(t)?;
        let mut s = JointState {
            t,
            ..Default::default()
        };
        set_field(
            &mut s,
            tau_field(self.torque),
            joint_vector(tau, "tau", pm.n())?,
        );
        self.inner.record(&pm.robot.model, &s).map_err(|e| {
            PyValueError::new_err(describe(&e, &[(tau_field(self.torque), "tau", false)]))
        })?;
        self.clock.last = Some(t);
        Ok(())
    }

    /// Monitors a sample: mu = tau_ref(t) - tau (n,).
    #[pyo3(signature = (tau, t=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        t: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pm = self.model.get();
        let t = self.clock.next(t)?;
        let mut s = JointState {
            t,
            ..Default::default()
        };
        set_field(
            &mut s,
            tau_field(self.torque),
            joint_vector(tau, "tau", pm.n())?,
        );
        let r = *self.inner.step(&pm.robot.model, &s).map_err(|e| {
            PyValueError::new_err(describe(&e, &[(tau_field(self.torque), "tau", false)]))
        })?;
        self.clock.last = Some(t);
        Ok(to_py_vector(py, &r, pm.n()))
    }

    /// Half width of the recorded band at the last monitored sample (n,).
    #[getter]
    fn half_width<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.inner.half_width(), self.model.get().n())
    }

    /// Number of recorded reference points.
    fn __len__(&self) -> usize {
        self.inner.len()
    }
}

/// Friction correction tau_F^ = F_c tanh(v / v_s) + F_v v (Sec. V) on the link velocity
/// low-passed at `velocity_filter_hz`; pass its output as `tau_f` to a monitor.
#[pyclass(name = "FrictionCorrection", module = "collisense._native")]
pub struct PyFrictionCorrection {
    n: usize,
    inner: FrictionCorrection<MAX>,
    clock: Clock,
}

#[pymethods]
impl PyFrictionCorrection {
    // The default of `viscous` is not a literal, so the signature Python sees is spelled out.
    #[new]
    #[pyo3(
        signature = (model, coulomb, dt, viscous=PerJoint::Scalar(0.0), smoothing=0.02, velocity_filter_hz=5.0),
        text_signature = "(model, coulomb, dt, viscous=0.0, smoothing=0.02, velocity_filter_hz=5.0)"
    )]
    fn new(
        model: &PyModel,
        coulomb: PerJoint<'_>,
        dt: f64,
        viscous: PerJoint<'_>,
        smoothing: f64,
        velocity_filter_hz: f64,
    ) -> PyResult<Self> {
        let n = model.n();
        let fc = nonneg_vector(&coulomb, "coulomb", n)?;
        let fv = nonneg_vector(&viscous, "viscous", n)?;
        let inner = FrictionCorrection::new(n, fc, fv, smoothing, velocity_filter_hz)
            .map_err(sample_err)?;
        Ok(Self {
            n,
            inner,
            clock: Clock::new(dt)?,
        })
    }

    /// Forgets the velocity filter; the next sample initialises it.
    fn reset(&mut self) {
        self.inner.reset();
        self.clock.last = None;
    }

    /// One link velocity qd (time t, or the last time + dt) -> tau_F^ (n,).
    #[pyo3(signature = (qd, t=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        qd: &Bound<'py, PyAny>,
        t: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n;
        let v = joint_vector(qd, "qd", n)?;
        let t = self.clock.next(t)?;
        let r = *self.inner.step(t, &v).map_err(sample_err)?;
        self.clock.last = Some(t);
        Ok(to_py_vector(py, &r, n))
    }

    /// tau_F^ (T, n) for velocities (T, n), with optional timestamps t (T,); equal to a loop
    /// of step(). The GIL is released; all or nothing.
    #[pyo3(signature = (qd, t=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        qd: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n;
        let b = batch(&[(qd, "qd")], n, t)?;
        let rows = b.rows;
        let (data, times) = (b.data(0), b.times());
        // Work on copies and keep them only if every row went through.
        let (mut inner, mut clock) = (self.inner.clone(), self.clock);
        let out = py.detach(|| -> Result<Vec<f64>, String> {
            let mut out = vec![0.0; rows * n];
            let mut v = JointVector::<MAX>::zeros();
            for k in 0..rows {
                let t = match times {
                    Some(ts) => ts[k],
                    None => clock.last.map_or(0.0, |l| l + clock.dt),
                };
                fill_row(&mut v, data, k, n);
                let r = inner
                    .step(t, &v)
                    .map_err(|e| format!("row {k}: {}", describe(&e, &[])))?;
                out[k * n..(k + 1) * n].copy_from_slice(&r.as_slice()[..n]);
                clock.last = Some(t);
            }
            Ok(out)
        });
        let out = out.map_err(PyValueError::new_err)?;
        (self.inner, self.clock) = (inner, clock);
        crate::convert::vec_to_py_array2(py, rows, n, out)
    }

    /// The Coulomb levels F_c [N m] (n,).
    #[getter]
    fn coulomb<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.inner.coulomb(), self.n)
    }

    /// The viscous coefficients F_v [N m s/rad] (n,).
    #[getter]
    fn viscous<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py_vector(py, self.inner.viscous(), self.n)
    }

    /// Nominal sample time used when no time is given.
    #[getter]
    fn dt(&self) -> f64 {
        self.clock.dt
    }
}

/// Least-squares fit of -mu = F_c sgn(v) + F_v v per joint from a collision-free run's
/// residual mu (no friction correction), over samples with |v| >= `min_speed`.
#[pyclass(name = "FrictionFit", module = "collisense._native")]
pub struct PyFrictionFit {
    n: usize,
    inner: FrictionFit<MAX>,
    clock: Clock,
}

#[pymethods]
impl PyFrictionFit {
    #[new]
    #[pyo3(signature = (model, dt, min_speed=0.05, velocity_filter_hz=5.0))]
    fn new(model: &PyModel, dt: f64, min_speed: f64, velocity_filter_hz: f64) -> PyResult<Self> {
        let n = model.n();
        let inner = FrictionFit::new(n, min_speed, velocity_filter_hz).map_err(sample_err)?;
        Ok(Self {
            n,
            inner,
            clock: Clock::new(dt)?,
        })
    }

    /// Starts another run (a new recording, its time from anywhere): forgets the velocity
    /// filter and the last time, keeps the sums.
    fn new_run(&mut self) {
        self.inner.new_run();
        self.clock.last = None;
    }

    /// Adds samples: velocities qd and residuals mu (T, n), optional timestamps t (T,) (else
    /// the last time + dt). Equal to a loop of single samples; the GIL is released. All or
    /// nothing: the batch is pushed into a copy of the fit, kept only if every row is
    /// accepted, so a refused batch leaves the fit as it was.
    #[pyo3(signature = (qd, mu, t=None))]
    fn add<'py>(
        &mut self,
        py: Python<'py>,
        qd: &Bound<'py, PyAny>,
        mu: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<()> {
        let n = self.n;
        let b = batch(&[(qd, "qd"), (mu, "mu")], n, t)?;
        let rows = b.rows;
        let (dq, dm, times) = (b.data(0), b.data(1), b.times());
        let (mut inner, mut clock) = (self.inner.clone(), self.clock);
        py.detach(|| -> Result<(), String> {
            let (mut v, mut m) = (JointVector::<MAX>::zeros(), JointVector::<MAX>::zeros());
            for k in 0..rows {
                let t = match times {
                    Some(ts) => ts[k],
                    None => clock.last.map_or(0.0, |l| l + clock.dt),
                };
                fill_row(&mut v, dq, k, n);
                fill_row(&mut m, dm, k, n);
                inner
                    .push(t, &v, &m)
                    .map_err(|e| format!("row {k}: {}", describe(&e, &[])))?;
                clock.last = Some(t);
            }
            Ok(())
        })
        .map_err(PyValueError::new_err)?;
        (self.inner, self.clock) = (inner, clock);
        Ok(())
    }

    /// The fit so far: {"coulomb", "viscous", "samples", "rms"}, each (n,).
    fn solve<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n;
        let p = self.inner.solve();
        let d = PyDict::new(py);
        d.set_item("coulomb", to_py_vector(py, &p.coulomb, n))?;
        d.set_item("viscous", to_py_vector(py, &p.viscous, n))?;
        let samples: Vec<i64> = p.samples[..n].iter().map(|&c| c as i64).collect();
        d.set_item("samples", PyArray1::from_vec(py, samples))?;
        d.set_item("rms", to_py_vector(py, &p.rms, n))?;
        Ok(d)
    }
}
