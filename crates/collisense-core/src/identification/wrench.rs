use nalgebra::{ComplexField, Matrix6, SMatrix, Vector6};

use crate::dynamics::jacobian;
use crate::error::SampleError;
use crate::linalg::symmetric_eigen;
use crate::model::{Jacobian, JointVector, Model};
use crate::spatial::{Mat3, Transform, Vec3};
use crate::workspace::Workspace;

/// Damped least squares settings for `(J^T)^#` (65): singular values below `rank_tolerance`
/// times the largest are dropped (rank deficiency, e.g. a contact on a proximal link); when
/// the smallest kept one falls below `epsilon` the damping `lambda^2 = (1 - (s_min/eps)^2)
/// max_damping^2` is added (Maciejewski-Klein style), so the estimate stays bounded near
/// singularities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampingConfig {
    /// Relative tolerance on singular values for the rank.
    pub rank_tolerance: f64,
    /// Singular value below which damping starts.
    pub epsilon: f64,
    /// Largest damping factor `lambda`.
    pub max_damping: f64,
}

impl Default for DampingConfig {
    fn default() -> Self {
        DampingConfig {
            rank_tolerance: 1e-6,
            epsilon: 1e-3,
            max_damping: 1e-2,
        }
    }
}

/// A wrench identified from the residual, world-aligned, at `point` (world coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchEstimate {
    /// Force \[N\].
    pub force: Vec3,
    /// Moment about `point` [N m].
    pub moment: Vec3,
    /// The point where the wrench is expressed (world coordinates).
    pub point: Vec3,
    /// Rank of the Jacobian (number of identifiable wrench directions).
    pub rank: usize,
    /// Condition number of the kept part of the Jacobian, `s_max / s_min`.
    pub condition: f64,
    /// Damping factor `lambda` that was applied (0 when well conditioned).
    pub damping: f64,
    /// Per-axis bound on the force error given the residual error bound \[N\].
    pub force_bound: Vec3,
    /// Per-axis bound on the moment error [N m].
    pub moment_bound: Vec3,
}

/// `F = (J^T)^# mu` for a 6 x n Jacobian (linear rows first) by damped least squares, with
/// the per-axis bound `sum_j |P_kj| mu_bar_j` for `|mu - tau_ext| <= mu_bar` (the detection
/// thresholds). Fixed cost: a 6x6 eigendecomposition by a fixed number of Jacobi sweeps.
pub fn wrench_from_jacobian<const N: usize>(
    n: usize,
    jac: &Jacobian<N>,
    mu: &JointVector<N>,
    mu_bound: Option<&JointVector<N>>,
    point: Vec3,
    cfg: &DampingConfig,
) -> WrenchEstimate {
    let n = n.min(N);
    let mut jjt = Matrix6::<f64>::zeros();
    for r in 0..6 {
        for c in 0..6 {
            let mut s = 0.0;
            for k in 0..n {
                s += jac[(r, k)] * jac[(c, k)];
            }
            jjt[(r, c)] = s;
        }
    }
    let (lambda, v) = symmetric_eigen(&mut jjt, 6);
    let lmax = lambda.iter().fold(0.0f64, |a, &b| a.max(b));
    let tol = cfg.rank_tolerance * cfg.rank_tolerance * lmax;
    let mut rank = 0;
    let mut lmin = f64::INFINITY;
    for &l in lambda.iter() {
        if l > tol && l > 0.0 {
            rank += 1;
            lmin = lmin.min(l);
        }
    }
    let (smax, smin) = (ComplexField::sqrt(lmax), ComplexField::sqrt(lmin));
    let condition = if rank > 0 { smax / smin } else { f64::INFINITY };
    let damping2 = if rank > 0 && smin < cfg.epsilon {
        let x = smin / cfg.epsilon;
        (1.0 - x * x) * cfg.max_damping * cfg.max_damping
    } else {
        0.0
    };
    // (J J^T)^#_damped = V diag(1 / (l_i + lambda^2)) V^T over the kept directions
    let mut inv = Matrix6::<f64>::zeros();
    for k in 0..6 {
        let l = lambda[k];
        if l > tol && l > 0.0 {
            let w = 1.0 / (l + damping2);
            for r in 0..6 {
                for c in 0..6 {
                    inv[(r, c)] += v[(r, k)] * w * v[(c, k)];
                }
            }
        }
    }
    // P = (J J^T)^# J  (6 x n); F = P mu
    let mut p = SMatrix::<f64, 6, N>::zeros();
    for r in 0..6 {
        for k in 0..n {
            let mut s = 0.0;
            for c in 0..6 {
                s += inv[(r, c)] * jac[(c, k)];
            }
            p[(r, k)] = s;
        }
    }
    let mut f = Vector6::<f64>::zeros();
    let mut bound = Vector6::<f64>::zeros();
    for r in 0..6 {
        for k in 0..n {
            f[r] += p[(r, k)] * mu[k];
            if let Some(b) = mu_bound {
                bound[r] += p[(r, k)].abs() * b[k].abs();
            }
        }
    }
    WrenchEstimate {
        force: Vec3::new(f[0], f[1], f[2]),
        moment: Vec3::new(f[3], f[4], f[5]),
        point,
        rank,
        condition,
        damping: ComplexField::sqrt(damping2),
        force_bound: Vec3::new(bound[0], bound[1], bound[2]),
        moment_bound: Vec3::new(bound[3], bound[4], bound[5]),
    }
}

/// External wrench at a known contact point (65): `F_ext^ = (J_c^T)^# mu`, with `J_c` the
/// Jacobian of `point` (body frame) on `body`. `mu_bound` (the thresholds) gives the bound.
#[allow(clippy::too_many_arguments)]
pub fn external_wrench<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    q: &JointVector<N>,
    body: usize,
    point: &Vec3,
    mu: &JointVector<N>,
    mu_bound: Option<&JointVector<N>>,
    cfg: &DampingConfig,
) -> Result<WrenchEstimate, SampleError> {
    let j = *jacobian(model, ws, q, body, point)?;
    let x = ws.o_m_i[body].act_point(point);
    Ok(wrench_from_jacobian(model.dof(), &j, mu, mu_bound, x, cfg))
}

/// Virtual wrist force/torque sensor (66): the external wrench at the sensor frame `sensor`
/// (pose in the frame of `body`, e.g. the flange), returned world-aligned and expressed in
/// the sensor frame `(world_aligned, in_sensor_frame)`.
#[allow(clippy::too_many_arguments)]
pub fn virtual_wrist_sensor<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    q: &JointVector<N>,
    body: usize,
    sensor: &Transform,
    mu: &JointVector<N>,
    mu_bound: Option<&JointVector<N>>,
    cfg: &DampingConfig,
) -> Result<(WrenchEstimate, WrenchEstimate), SampleError> {
    let w = external_wrench(model, ws, q, body, &sensor.trans, mu, mu_bound, cfg)?;
    let rot: Mat3 = ws.o_m_i[body].rot * sensor.rot;
    let rt = rot.transpose();
    let abs_rt = rt.abs();
    let local = WrenchEstimate {
        force: rt * w.force,
        moment: rt * w.moment,
        force_bound: abs_rt * w.force_bound,
        moment_bound: abs_rt * w.moment_bound,
        ..w
    };
    Ok((w, local))
}
