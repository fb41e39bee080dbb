//! MCAP recordings in Python: `read_mcap` returns numpy arrays per stream, `write_mcap` writes
//! joint states (and residuals) that every collisense tool and Foxglove read.

use std::path::PathBuf;

use collisense_log::{JointStateMsg, MonitorMsg, RecordOptions, Recorder, Stamp};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::CollisenseError;
use crate::convert::{check_finite_2d, matrix_2d, to_py_array2, to_py_vec, vector_1d};

/// Rows as a (T, n) array, `n` the longest row's length or `empty_cols` if every row is
/// empty; what a row lacks is NaN (an array a sample did not record, such as a bag's efforts).
fn rows<'py>(py: Python<'py>, v: &[Vec<f64>], empty_cols: usize) -> Bound<'py, PyAny> {
    let cols = v
        .iter()
        .map(Vec::len)
        .max()
        .filter(|&c| c > 0)
        .unwrap_or(empty_cols);
    to_py_array2(py, v.len(), cols, |i, j| {
        v[i].get(j).copied().unwrap_or(f64::NAN)
    })
    .into_any()
}

fn bools<'py>(py: Python<'py>, v: Vec<bool>) -> PyResult<Bound<'py, PyAny>> {
    py.import("numpy")?.call_method1("array", (v, "bool"))
}

/// Reads a recording into numpy arrays: `joint_state` (t, q, qd, theta, theta_dot, tau_m,
/// tau_j), `monitors` {name: t, residual ((T, n), or (T,) for a scalar monitor), contact,
/// collision, contact_link}, `ground_truth`
/// (t, tau_ext, q, qd, contacts), `events`, `joint_names`, `channels`, `truncated`.
#[pyfunction]
pub fn read_mcap<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let rec = py
        .detach(|| collisense_log::read(&path))
        .map_err(|e| CollisenseError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    let n = rec.joint_names.len();
    out.set_item("joint_names", rec.joint_names.clone())?;
    out.set_item("truncated", rec.truncated)?;
    out.set_item("channels", rec.channels.clone())?;
    let js = PyDict::new(py);
    let j = &rec.joint_states;
    js.set_item("t", to_py_vec(py, j.iter().map(|m| m.time()).collect()))?;
    js.set_item(
        "q",
        rows(py, &j.iter().map(|m| m.q.clone()).collect::<Vec<_>>(), n),
    )?;
    js.set_item(
        "qd",
        rows(py, &j.iter().map(|m| m.qd.clone()).collect::<Vec<_>>(), n),
    )?;
    js.set_item(
        "theta",
        rows(
            py,
            &j.iter().map(|m| m.theta.clone()).collect::<Vec<_>>(),
            n,
        ),
    )?;
    js.set_item(
        "theta_dot",
        rows(
            py,
            &j.iter().map(|m| m.theta_dot.clone()).collect::<Vec<_>>(),
            n,
        ),
    )?;
    js.set_item(
        "tau_m",
        rows(
            py,
            &j.iter().map(|m| m.tau_m.clone()).collect::<Vec<_>>(),
            n,
        ),
    )?;
    js.set_item(
        "tau_j",
        rows(
            py,
            &j.iter().map(|m| m.tau_j.clone()).collect::<Vec<_>>(),
            n,
        ),
    )?;
    out.set_item("joint_state", js)?;
    let mons = PyDict::new(py);
    for (name, msgs) in &rec.monitors {
        let d = PyDict::new(py);
        d.set_item(
            "t",
            to_py_vec(py, msgs.iter().map(|m| m.timestamp.secs()).collect()),
        )?;
        // A scalar monitor's (an energy observer's) residual is (T,), as its run() gives it.
        let scalar = n != 1 && !msgs.is_empty() && msgs.iter().all(|m| m.residual.len() == 1);
        let residual = if scalar {
            to_py_vec(py, msgs.iter().map(|m| m.residual[0]).collect()).into_any()
        } else {
            let r: Vec<Vec<f64>> = msgs.iter().map(|m| m.residual.clone()).collect();
            rows(py, &r, n)
        };
        d.set_item("residual", residual)?;
        d.set_item(
            "contact",
            bools(py, msgs.iter().map(|m| m.contact).collect())?,
        )?;
        d.set_item(
            "collision",
            bools(py, msgs.iter().map(|m| m.collision).collect())?,
        )?;
        d.set_item(
            "contact_link",
            msgs.iter()
                .map(|m| m.contact_link.clone())
                .collect::<Vec<_>>(),
        )?;
        d.set_item("collision_time", msgs.iter().find_map(|m| m.collision_time))?;
        mons.set_item(name, d)?;
    }
    out.set_item("monitors", mons)?;
    let gt = PyDict::new(py);
    let g = &rec.ground_truth;
    gt.set_item(
        "t",
        to_py_vec(py, g.iter().map(|m| m.timestamp.secs()).collect()),
    )?;
    gt.set_item(
        "tau_ext",
        rows(
            py,
            &g.iter().map(|m| m.tau_ext.clone()).collect::<Vec<_>>(),
            n,
        ),
    )?;
    gt.set_item(
        "q",
        rows(py, &g.iter().map(|m| m.q.clone()).collect::<Vec<_>>(), n),
    )?;
    gt.set_item(
        "qd",
        rows(py, &g.iter().map(|m| m.qd.clone()).collect::<Vec<_>>(), n),
    )?;
    let contacts = PyList::empty(py);
    for m in g {
        contacts.append(
            m.contacts
                .iter()
                .map(|c| (c.link.clone(), c.point.to_vec(), c.force.to_vec()))
                .collect::<Vec<_>>(),
        )?;
    }
    gt.set_item("contacts", contacts)?;
    out.set_item("ground_truth", gt)?;
    let ev = PyList::empty(py);
    for e in &rec.events {
        let d = PyDict::new(py);
        d.set_item("t", e.timestamp.secs())?;
        d.set_item("kind", &e.kind)?;
        d.set_item("monitor", &e.monitor)?;
        d.set_item("text", &e.text)?;
        ev.append(d)?;
    }
    out.set_item("events", ev)?;
    Ok(out)
}

/// Writes joint states (t (T,), q, qd (T, n), optional theta, theta_dot, tau_m, tau_j; with
/// no torque given none is recorded, not zeros) and optional residuals {name: (T, n) or (T,)} to an MCAP file that `collisense replay`,
/// `read_mcap` and Foxglove read. `joint_states` is the `/joint_state` encoding: "json"
/// (default) or "cdr" (collisense_msgs/msg/JointState: half the size, the fastest replay).
#[pyfunction]
#[pyo3(signature = (path, joint_names, t, q, qd, tau_m=None, tau_j=None, theta=None, theta_dot=None, residuals=None, ros2=false, joint_states="json"))]
#[allow(clippy::too_many_arguments)]
pub fn write_mcap(
    py: Python<'_>,
    path: PathBuf,
    joint_names: Vec<String>,
    t: &Bound<'_, PyAny>,
    q: &Bound<'_, PyAny>,
    qd: &Bound<'_, PyAny>,
    tau_m: Option<&Bound<'_, PyAny>>,
    tau_j: Option<&Bound<'_, PyAny>>,
    theta: Option<&Bound<'_, PyAny>>,
    theta_dot: Option<&Bound<'_, PyAny>>,
    residuals: Option<&Bound<'_, PyDict>>,
    ros2: bool,
    joint_states: &str,
) -> PyResult<()> {
    let joint_state_encoding = match joint_states {
        "json" => collisense_log::JointStateEncoding::Json,
        "cdr" => collisense_log::JointStateEncoding::Cdr,
        other => {
            return Err(PyValueError::new_err(format!(
                "joint_states: \"json\" or \"cdr\", got {other:?}"
            )));
        }
    };
    let n = joint_names.len();
    if n == 0 {
        return Err(PyValueError::new_err("joint_names: at least one joint"));
    }
    let qa = matrix_2d(q, "q", None, n)?;
    check_finite_2d(&qa, "q")?;
    let rows_n = qa.as_array().dim().0;
    let ta = vector_1d(t, "t", rows_n)?;
    let times: Vec<f64> = ta.as_array().iter().copied().collect();
    // The stamps are unsigned seconds and nanoseconds: what they cannot hold is refused
    // rather than written as another time.
    if let Some(k) = times
        .iter()
        .position(|x| !(x.is_finite() && (0.0..=f64::from(u32::MAX)).contains(x)))
    {
        return Err(PyValueError::new_err(format!(
            "t: row {k} is {}, outside the recordings' stamps (0 to {} s)",
            times[k],
            u32::MAX
        )));
    }
    if let Some(k) = times.windows(2).position(|w| !(w[1] > w[0])) {
        return Err(PyValueError::new_err(format!(
            "t: must increase (row {})",
            k + 1
        )));
    }
    let get = |a: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<Option<Vec<Vec<f64>>>> {
        match a {
            Some(a) if !a.is_none() => {
                let m = matrix_2d(a, name, Some(rows_n), n)?;
                check_finite_2d(&m, name)?;
                Ok(Some(
                    m.as_array()
                        .rows()
                        .into_iter()
                        .map(|r| r.to_vec())
                        .collect(),
                ))
            }
            _ => Ok(None),
        }
    };
    let q_rows: Vec<Vec<f64>> = qa
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    let qd_rows = get(Some(qd), "qd")?.ok_or_else(|| PyValueError::new_err("qd: required"))?;
    let tau_m = get(tau_m, "tau_m")?;
    let tau_j = get(tau_j, "tau_j")?;
    let theta = get(theta, "theta")?;
    let theta_dot = get(theta_dot, "theta_dot")?;
    let mut res: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    if let Some(d) = residuals {
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let what = format!("residuals[{name}]");
            let arr = py
                .import("numpy")?
                .call_method1("asarray", (v, "float64"))
                .map_err(|e| {
                    PyValueError::new_err(format!("{what}: cannot be read as floats ({e})"))
                })?;
            let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
            let arr = match shape[..] {
                [len] if len == rows_n => arr.call_method1("reshape", ((rows_n, 1usize),))?,
                [len, cols] if len == rows_n && cols > 0 => arr,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "{what}: expected shape ({rows_n},) or ({rows_n}, n >= 1), got {shape:?}"
                    )));
                }
            };
            let cols: usize = arr.getattr("shape")?.get_item(1)?.extract()?;
            let m = matrix_2d(&arr, &what, Some(rows_n), cols)?;
            check_finite_2d(&m, &what)?;
            res.push((
                name,
                m.as_array()
                    .rows()
                    .into_iter()
                    .map(|r| r.to_vec())
                    .collect(),
            ));
        }
    }
    let row = |a: Option<&Vec<Vec<f64>>>, k: usize| a.map_or_else(Vec::new, |a| a[k].clone());
    py.detach(|| -> Result<(), String> {
        let mut rec = Recorder::create(
            &path,
            &joint_names,
            &RecordOptions {
                ros2,
                joint_state_encoding,
                ..Default::default()
            },
        )
        .map_err(|e| e.to_string())?;
        for k in 0..rows_n {
            let m = JointStateMsg {
                timestamp: Stamp::from_secs(times[k]),
                t: Some(times[k]),
                q: q_rows[k].clone(),
                qd: qd_rows[k].clone(),
                // The motor side stands in for the link side and each torque for the
                // other, as replay would take them. With no torque at all none is recorded
                // (empty arrays, read back as NaN): zeros would replay as a collision.
                theta: theta.as_ref().unwrap_or(&q_rows)[k].clone(),
                theta_dot: theta_dot.as_ref().unwrap_or(&qd_rows)[k].clone(),
                tau_m: row(tau_m.as_ref().or(tau_j.as_ref()), k),
                tau_j: row(tau_j.as_ref().or(tau_m.as_ref()), k),
            };
            rec.joint_state(&m).map_err(|e| e.to_string())?;
            for (name, r) in &res {
                let msg = MonitorMsg {
                    timestamp: Stamp::from_secs(times[k]),
                    residual: r[k].clone(),
                    consistent: true,
                    ..Default::default()
                };
                rec.monitor(name, &msg).map_err(|e| e.to_string())?;
            }
        }
        rec.finish().map_err(|e| e.to_string())
    })
    .map_err(CollisenseError::new_err)
}
