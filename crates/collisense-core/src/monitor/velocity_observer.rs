use nalgebra::ComplexField;

use crate::dynamics::{crba, newton_euler};
use crate::error::SampleError;
use crate::linalg::{cholesky, cholesky_solve, symmetric_eigen};
use crate::model::{JointMatrix, JointVector, Model};
use crate::workspace::Workspace;

use super::{JointState, TorqueSource, check_gain, finite_terms, link_fields, time_step, validate};

/// Joint velocity observer (37)-(38): `qdd^ = M^-1 (tau - n + r)`, `rdot = K_O (qdd - qdd^)`,
/// i.e. `r = K_O [qd(t) - int M^-1 (tau - n + r) ds - qd(0)]` with `n = C qd + g`. Its error
/// dynamics `rdot = K_O M^-1(q) (tau_ext - r)` (41) are coupled and configuration dependent.
/// Reads `q`, `qd`, the driving torque and `tau_f`.
///
/// Discretised exactly for `M` frozen over the interval: with `S = K^1/2 M^-1 K^1/2 = V L V^T`
/// and `rho = K^-1/2 r`, `rho_k = V [e^{-L T} V^T rho_{k-1} + L^-1 (1 - e^{-L T}) V^T K^1/2 w]`,
/// `w = (qd_k - qd_{k-1}) / T - M^-1 u`, so it is stable for any gain and sample time. The
/// eigendecomposition makes a step O(n^3) (a fixed number of Jacobi sweeps).
#[derive(Clone, Debug)]
pub struct VelocityObserver<const N: usize> {
    gain: JointVector<N>,
    torque: TorqueSource,
    rho: JointVector<N>,
    r: JointVector<N>,
    qd_prev: JointVector<N>,
    u_prev: JointVector<N>,
    qdd_hat: JointVector<N>,
    t_prev: f64,
    initialized: bool,
}

impl<const N: usize> VelocityObserver<N> {
    /// An observer with per-joint gains `K_O` (> 0) driven by `torque`.
    pub fn new(
        model: &Model<N>,
        gain: JointVector<N>,
        torque: TorqueSource,
    ) -> Result<Self, SampleError> {
        check_gain(&gain, model.dof())?;
        let z = JointVector::zeros();
        Ok(VelocityObserver {
            gain,
            torque,
            rho: z,
            r: z,
            qd_prev: z,
            u_prev: z,
            qdd_hat: z,
            t_prev: 0.0,
            initialized: false,
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.rho = JointVector::zeros();
        self.r = JointVector::zeros();
        self.qdd_hat = JointVector::zeros();
    }

    /// The observer's acceleration estimate at the last sample, `qdd^ = M^-1 (tau - n + r)`
    /// (37): with `r` converged to `tau_ext`, the link acceleration without differentiating
    /// `qd` twice (the survey's remark at the end of Sec. III-D). Zero until the second
    /// sample.
    pub fn acceleration(&self) -> &JointVector<N> {
        &self.qdd_hat
    }

    /// Consumes one sample and returns the residual `r`.
    pub fn step(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        validate(model, s, link_fields(self.torque))?;
        let dt = if self.initialized {
            time_step(self.t_prev, s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        let g0 = *model.gravity();
        let zero = JointVector::<N>::zeros();
        // u = tau - tau_F^ - n(q, qd)
        let bias = *newton_euler(model, ws, &g0, &s.q, &s.qd, &zero);
        let mut u = JointVector::<N>::zeros();
        for i in 0..n {
            u[i] = s.driving_torque(self.torque, i) - bias[i];
        }
        finite_terms(&u, n, "u")?;
        if self.initialized {
            let mut l: JointMatrix<N> = *crba(model, ws, &s.q);
            if !cholesky(&mut l, n) {
                return Err(SampleError::BadParameter {
                    what: "mass matrix is not positive definite",
                });
            }
            // M^-1 column by column, then S = K^1/2 M^-1 K^1/2.
            let mut s_mat = JointMatrix::<N>::zeros();
            let mut minv_u = JointVector::<N>::zeros();
            for i in 0..n {
                minv_u[i] = 0.5 * (self.u_prev[i] + u[i]);
            }
            cholesky_solve(&l, n, &mut minv_u);
            for j in 0..n {
                let mut col = JointVector::<N>::zeros();
                col[j] = 1.0;
                cholesky_solve(&l, n, &mut col);
                for i in 0..n {
                    s_mat[(i, j)] = ComplexField::sqrt(self.gain[i])
                        * col[i]
                        * ComplexField::sqrt(self.gain[j]);
                }
            }
            let (lambda, v) = symmetric_eigen(&mut s_mat, n);
            let inv_dt = 1.0 / dt;
            let mut b = JointVector::<N>::zeros();
            for i in 0..n {
                let w = (s.qd[i] - self.qd_prev[i]) * inv_dt - minv_u[i];
                b[i] = ComplexField::sqrt(self.gain[i]) * w;
            }
            let mut c = JointVector::<N>::zeros();
            for k in 0..n {
                let mut vr = 0.0;
                let mut vb = 0.0;
                for i in 0..n {
                    vr += v[(i, k)] * self.rho[i];
                    vb += v[(i, k)] * b[i];
                }
                let lk = lambda[k].max(0.0);
                let decay = ComplexField::exp(-lk * dt);
                // (1 - e^{-l T}) / l, -> T as l -> 0
                let weight = if lk * dt > 1e-12 {
                    -ComplexField::exp_m1(-lk * dt) / lk
                } else {
                    dt
                };
                c[k] = decay * vr + weight * vb;
            }
            // The new state is committed only when finite (see `finite_terms`).
            let (mut rho, mut r, mut qdd_hat) = (self.rho, self.r, self.qdd_hat);
            for i in 0..n {
                let mut x = 0.0;
                for k in 0..n {
                    x += v[(i, k)] * c[k];
                }
                rho[i] = x;
                r[i] = ComplexField::sqrt(self.gain[i]) * x;
            }
            for i in 0..n {
                qdd_hat[i] = u[i] + r[i];
            }
            cholesky_solve(&l, n, &mut qdd_hat);
            finite_terms(&r, n, "r")?;
            finite_terms(&qdd_hat, n, "qdd_hat")?;
            (self.rho, self.r, self.qdd_hat) = (rho, r, qdd_hat);
        } else {
            self.initialized = true;
            self.rho = JointVector::zeros();
            self.r = JointVector::zeros();
        }
        self.qd_prev = s.qd;
        self.u_prev = u;
        self.t_prev = s.t;
        Ok(&self.r)
    }
}
