use nalgebra::ComplexField;

use crate::error::SampleError;
use crate::model::JointVector;

/// Link position from motor position and joint torque (25): `q^ = theta - K_J^-1 tau_J`.
pub fn estimate_link_position<const N: usize>(
    n: usize,
    theta: &JointVector<N>,
    tau_j: &JointVector<N>,
    stiffness: &JointVector<N>,
) -> JointVector<N> {
    let mut q = JointVector::<N>::zeros();
    for i in 0..n.min(N) {
        q[i] = theta[i] - tau_j[i] / stiffness[i];
    }
    q
}

/// Joint torque of an intrinsically elastic joint from its two encoders (Sec. VI, Table II):
/// `tau_J^ = K_J (theta - q)`, series elastic actuation. Feeds the flexible-joint monitors in
/// place of a torque sensor's `tau_J`.
pub fn estimate_joint_torque<const N: usize>(
    n: usize,
    theta: &JointVector<N>,
    q: &JointVector<N>,
    stiffness: &JointVector<N>,
) -> JointVector<N> {
    let mut tau = JointVector::<N>::zeros();
    for i in 0..n.min(N) {
        tau[i] = stiffness[i] * (theta[i] - q[i]);
    }
    tau
}

/// Link state estimate of elastic-joint robots (25) and Table II: `q^ = theta - K_J^-1 tau_J`,
/// `qd^ = theta_dot - K_J^-1 tau_J_dot`, with `tau_J_dot` by differences of consecutive
/// samples, low-pass filtered at `cutoff_hz` (0: unfiltered).
#[derive(Clone, Debug)]
pub struct LinkStateEstimator<const N: usize> {
    n: usize,
    stiffness: JointVector<N>,
    cutoff_hz: f64,
    tau_prev: JointVector<N>,
    tau_rate: JointVector<N>,
    t_prev: f64,
    initialized: bool,
}

impl<const N: usize> LinkStateEstimator<N> {
    /// For `n` joints of stiffness `K_J` (> 0).
    pub fn new(n: usize, stiffness: JointVector<N>, cutoff_hz: f64) -> Result<Self, SampleError> {
        if n > N || (0..n).any(|i| !(stiffness[i].is_finite() && stiffness[i] > 0.0)) {
            return Err(SampleError::BadParameter {
                what: "stiffness must be finite and > 0 on every joint",
            });
        }
        if !(cutoff_hz.is_finite() && cutoff_hz >= 0.0) {
            return Err(SampleError::BadParameter {
                what: "cutoff_hz must be finite and >= 0",
            });
        }
        let z = JointVector::zeros();
        Ok(LinkStateEstimator {
            n,
            stiffness,
            cutoff_hz,
            tau_prev: z,
            tau_rate: z,
            t_prev: 0.0,
            initialized: false,
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.tau_rate = JointVector::zeros();
    }

    /// [`estimate_joint_torque`] with this estimator's stiffness: `tau_J^ = K_J (theta - q)`
    /// for a joint whose link position is measured too.
    pub fn joint_torque(&self, theta: &JointVector<N>, q: &JointVector<N>) -> JointVector<N> {
        estimate_joint_torque(self.n, theta, q, &self.stiffness)
    }

    /// `(q^, qd^)` from `theta`, `theta_dot`, `tau_J` at time `t`.
    pub fn step(
        &mut self,
        t: f64,
        theta: &JointVector<N>,
        theta_dot: &JointVector<N>,
        tau_j: &JointVector<N>,
    ) -> Result<(JointVector<N>, JointVector<N>), SampleError> {
        let n = self.n;
        for (v, what) in [(theta, "theta"), (theta_dot, "theta_dot"), (tau_j, "tau_j")] {
            if let Some(i) = (0..n).find(|&i| !v[i].is_finite()) {
                return Err(SampleError::NonFinite { what, joint: i });
            }
        }
        if self.initialized {
            let dt = super::time_step(self.t_prev, t)?;
            let a = if self.cutoff_hz > 0.0 {
                ComplexField::exp(-core::f64::consts::TAU * self.cutoff_hz * dt)
            } else {
                0.0
            };
            let mut rate = self.tau_rate;
            for i in 0..n {
                rate[i] = a * self.tau_rate[i] + (1.0 - a) * (tau_j[i] - self.tau_prev[i]) / dt;
            }
            super::finite_terms(&rate, n, "tau_rate")?;
            self.tau_rate = rate;
        } else if !t.is_finite() {
            return Err(SampleError::BadTime { dt: t });
        }
        self.initialized = true;
        self.t_prev = t;
        self.tau_prev = *tau_j;
        let q = estimate_link_position(n, theta, tau_j, &self.stiffness);
        let mut qd = JointVector::<N>::zeros();
        for i in 0..n {
            qd[i] = theta_dot[i] - self.tau_rate[i] / self.stiffness[i];
        }
        Ok((q, qd))
    }
}
