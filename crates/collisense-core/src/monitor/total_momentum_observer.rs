use crate::dynamics::observer_terms;
use crate::error::SampleError;
use crate::model::{JointVector, Model};
use crate::workspace::Workspace;

use super::residual::{FirstOrderResidual, Integration};
use super::{Fields, JointState, check_gain, time_step, validate};

/// Total momentum observer for flexible-joint robots (69)-(70):
/// `p_tot = M(q) qd + B theta_dot`, `r = K_O [p_tot - int (tau_m - beta + r) ds - p_tot(0)]`.
/// Needs no joint torque sensor; sensitive to the motor friction `tau_F,theta` (subtract an
/// estimate through `tau_f`). Reads `q`, `qd`, `theta_dot`, `tau_m`, `tau_f`.
#[derive(Clone, Debug)]
pub struct TotalMomentumObserver<const N: usize> {
    gain: JointVector<N>,
    motor_inertia: JointVector<N>,
    integration: Integration,
    residual: FirstOrderResidual<N>,
    y: JointVector<N>,
    u: JointVector<N>,
    beta: JointVector<N>,
}

impl<const N: usize> TotalMomentumObserver<N> {
    /// With gains `K_O` and reflected motor inertias `B` (15) (both > 0).
    pub fn new(
        model: &Model<N>,
        gain: JointVector<N>,
        motor_inertia: JointVector<N>,
    ) -> Result<Self, SampleError> {
        check_gain(&gain, model.dof())?;
        check_gain(&motor_inertia, model.dof()).map_err(|_| SampleError::BadParameter {
            what: "motor inertia must be > 0",
        })?;
        let z = JointVector::zeros();
        Ok(TotalMomentumObserver {
            gain,
            motor_inertia,
            integration: Integration::Trapezoid,
            residual: FirstOrderResidual::new(),
            y: z,
            u: z,
            beta: z,
        })
    }

    /// Chooses how `tau_m` is integrated (default: trapezoid).
    pub fn with_integration(mut self, integration: Integration) -> Self {
        self.integration = integration;
        self
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.residual.reset();
    }

    /// Consumes one sample and returns the residual (70).
    pub fn step(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        let fields = Fields {
            q: true,
            qd: true,
            theta_dot: true,
            tau_m: true,
            ..Fields::default()
        };
        validate(model, s, fields)?;
        let dt = if self.residual.is_initialized() {
            time_step(self.residual.last_time(), s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        let terms = observer_terms(model, ws, &s.q, &s.qd);
        for i in 0..n {
            // p_tot = M qd + B theta_dot (69); input tau_m - tau_F^ and bias beta
            self.y[i] = terms.p[i] + self.motor_inertia[i] * s.theta_dot[i];
            self.u[i] = s.tau_m[i] - s.tau_f[i];
            self.beta[i] = terms.g[i] - terms.ct_qd[i];
        }
        self.residual.update(
            n,
            &self.gain,
            self.integration,
            s.t,
            dt,
            &self.y,
            &self.u,
            &self.beta,
        )
    }
}
