//! `collisense.Model`: a URDF robot and its dynamics (names fixed by DESIGN.md).

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, TryLockError};

use collisense_core::spatial::{Transform, Vec3};
use collisense_core::{Workspace, dynamics};
use collisense_model::Robot;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::CollisenseError;
use crate::convert::{MAX, joint_vector, to_py_array2, to_py_matrix, to_py_vector, vec3};

/// A fixed-base robot loaded from URDF (up to 64 movable joints) with its dynamics.
#[pyclass(name = "Model", module = "collisense._native", frozen)]
pub struct PyModel {
    pub(crate) robot: Robot<MAX>,
    ws: Mutex<Box<Workspace<MAX>>>,
}

impl PyModel {
    pub(crate) fn new(robot: Robot<MAX>) -> Self {
        PyModel {
            robot,
            ws: Mutex::new(Box::new(Workspace::new())),
        }
    }

    /// The scratch workspace, for a caller holding the GIL. While another thread's batch
    /// holds it (with the GIL released), the wait happens with the GIL released too, so the
    /// rest of Python goes on. A panic that poisoned it left nothing to trust but nothing
    /// to lose either: every algorithm overwrites the scratch it reads.
    pub(crate) fn ws(&self) -> PyResult<MutexGuard<'_, Box<Workspace<MAX>>>> {
        loop {
            match self.ws.try_lock() {
                Ok(g) => return Ok(g),
                Err(TryLockError::Poisoned(p)) => return Ok(p.into_inner()),
                Err(TryLockError::WouldBlock) => {
                    Python::attach(|py| py.detach(|| drop(self.ws_detached())));
                }
            }
        }
    }

    /// The scratch workspace, for a caller that has released the GIL.
    pub(crate) fn ws_detached(&self) -> MutexGuard<'_, Box<Workspace<MAX>>> {
        self.ws.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub(crate) fn n(&self) -> usize {
        self.robot.model.dof()
    }

    /// (body, point in body frame) of a link name and an optional point in the link frame.
    pub(crate) fn link_point(
        &self,
        link: &str,
        point: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Option<usize>, Vec3)> {
        let frame = self.robot.link(link).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "link '{link}' is not in the model (links: {})",
                self.link_names().join(", ")
            ))
        })?;
        let p = match point {
            Some(p) if !p.is_none() => vec3(p, "point")?,
            _ => Vec3::zeros(),
        };
        Ok((frame.body, frame.placement.act_point(&p)))
    }

    fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }
}

fn pose_to_py<'py>(py: Python<'py>, x: &Transform) -> Bound<'py, PyArray2<f64>> {
    to_py_array2(py, 4, 4, |i, j| match (i, j) {
        (3, 3) => 1.0,
        (3, _) => 0.0,
        (_, 3) => x.trans[i],
        _ => x.rot[(i, j)],
    })
}

#[pymethods]
impl PyModel {
    /// Loads a URDF (and optionally a robot profile TOML). Raises CollisenseError naming the
    /// file, the element and what is wrong.
    #[staticmethod]
    #[pyo3(signature = (path, profile=None))]
    fn from_urdf(path: PathBuf, profile: Option<PathBuf>) -> PyResult<Self> {
        let robot = Robot::<MAX>::from_urdf(&path, profile.as_deref())
            .map_err(|e| CollisenseError::new_err(e.to_string()))?;
        Ok(PyModel::new(robot))
    }

    /// Number of movable joints n.
    #[getter]
    fn dof(&self) -> usize {
        self.n()
    }

    /// Movable joint names in model order (depth-first URDF tree order, as Pinocchio).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.robot.joint_names.clone()
    }

    /// Every URDF link name (depth-first order).
    #[getter(link_names)]
    fn py_link_names(&self) -> Vec<String> {
        self.link_names()
    }

    /// The URDF robot name.
    #[getter]
    fn name(&self) -> String {
        self.robot.name.clone()
    }

    /// Total mass of the moving bodies [kg].
    #[getter]
    fn total_mass(&self) -> f64 {
        self.robot.model.total_mass()
    }

    /// Gravity vector in the world frame.
    #[getter]
    fn gravity_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.robot.model.gravity().as_slice())
    }

    /// Lower and upper position limits, shape (n, 2) (infinite for continuous joints).
    #[getter]
    fn position_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = &self.robot.model;
        to_py_array2(py, self.n(), 2, |i, j| {
            if j == 0 {
                m.limits(i).lower
            } else {
                m.limits(i).upper
            }
        })
    }

    /// Inverse dynamics tau = M(q) qdd + C(q, qd) qd + g(q) (NE_g0, Sec. III-F).
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd, qdd) = (
            joint_vector(q, "q", n)?,
            joint_vector(qd, "qd", n)?,
            joint_vector(qdd, "qdd", n)?,
        );
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::rnea(&self.robot.model, &mut ws, &q, &qd, &qdd),
            n,
        ))
    }

    /// Gravity torques g(q).
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let q = joint_vector(q, "q", n)?;
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::gravity(&self.robot.model, &mut ws, &q),
            n,
        ))
    }

    /// Joint-space inertia M(q) (CRBA), full and symmetric (+ diag(B) for a rigid profile's motor inertias).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let q = joint_vector(q, "q", n)?;
        let mut ws = self.ws()?;
        Ok(to_py_matrix(
            py,
            dynamics::crba(&self.robot.model, &mut ws, &q),
            n,
        ))
    }

    /// Christoffel-consistent Coriolis matrix C(q, qd) with Mdot = C + C^T (2).
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(to_py_matrix(
            py,
            dynamics::coriolis_matrix(&self.robot.model, &mut ws, &q, &qd),
            n,
        ))
    }

    /// Coriolis and centrifugal torques C(q, qd) qd.
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::coriolis(&self.robot.model, &mut ws, &q, &qd),
            n,
        ))
    }

    /// C(q, qd)^T qd (12), by the fused O(n) pass.
    fn coriolis_transpose_qd<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::coriolis_transpose_qd(&self.robot.model, &mut ws, &q, &qd),
            n,
        ))
    }

    /// Generalized momentum p = M(q) qd (9).
    fn momentum<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::momentum(&self.robot.model, &mut ws, &q, &qd),
            n,
        ))
    }

    /// beta = g(q) - C(q, qd)^T qd (43).
    fn beta<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::beta(&self.robot.model, &mut ws, &q, &qd),
            n,
        ))
    }

    /// Forward dynamics qdd = M^-1 (tau - C qd - g) (ABA).
    fn aba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n();
        let (q, qd, tau) = (
            joint_vector(q, "q", n)?,
            joint_vector(qd, "qd", n)?,
            joint_vector(tau, "tau", n)?,
        );
        let mut ws = self.ws()?;
        Ok(to_py_vector(
            py,
            dynamics::aba(&self.robot.model, &mut ws, &q, &qd, &tau),
            n,
        ))
    }

    /// Geometric Jacobian (6, n) of link `link` at its origin or at `point` (link frame),
    /// world-aligned, linear rows first (3).
    #[pyo3(signature = (q, link, point=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &str,
        point: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let q = joint_vector(q, "q", n)?;
        let (body, p) = self.link_point(link, point)?;
        let Some(body) = body else {
            return Ok(to_py_array2(py, 6, n, |_, _| 0.0));
        };
        let mut ws = self.ws()?;
        let j = dynamics::jacobian(&self.robot.model, &mut ws, &q, body, &p)
            .map_err(|e| CollisenseError::new_err(e.to_string()))?;
        Ok(to_py_array2(py, 6, n, |r, c| j[(r, c)]))
    }

    /// Kinetic energy T = 1/2 qd^T M qd (7).
    fn kinetic_energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        let n = self.n();
        let (q, qd) = (joint_vector(q, "q", n)?, joint_vector(qd, "qd", n)?);
        let mut ws = self.ws()?;
        Ok(dynamics::kinetic_energy(
            &self.robot.model,
            &mut ws,
            &q,
            &qd,
        ))
    }

    /// Potential energy of gravity U_g(q) of the moving bodies (7).
    fn potential_energy(&self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let n = self.n();
        let q = joint_vector(q, "q", n)?;
        let mut ws = self.ws()?;
        Ok(dynamics::potential_energy(&self.robot.model, &mut ws, &q))
    }

    /// World poses (4x4) of every link, as a dict keyed by link name.
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n();
        let q = joint_vector(q, "q", n)?;
        let mut ws = self.ws()?;
        let poses = dynamics::forward_kinematics(&self.robot.model, &mut ws, &q);
        let out = PyDict::new(py);
        for l in &self.robot.links {
            let x = match l.body {
                Some(b) => poses[b] * l.placement,
                None => l.placement,
            };
            out.set_item(&l.name, pose_to_py(py, &x))?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name='{}', dof={}, mass={:.3} kg)",
            self.robot.name,
            self.n(),
            self.robot.model.total_mass()
        )
    }
}
