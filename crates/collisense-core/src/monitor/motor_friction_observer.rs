use crate::error::SampleError;
use crate::model::{JointVector, Model};

use super::residual::{FirstOrderResidual, Integration};
use super::{Fields, JointState, check_gain, time_step, validate};

/// Motor-side residual that estimates the motor friction `tau_F,theta` without a model of it
/// (the survey's ref. \[67\], applied to the motor dynamics (17)):
/// `p_theta = B theta_dot`, `r = K_O [p_theta - int (tau_m - tau_J + r) ds - p_theta(0)]`, so
/// `rdot = K_O (-tau_F,theta - r)`. [`MotorFrictionObserver::step`] returns the friction
/// estimate `tau_F,theta^ = -r`. Reads `theta_dot`, `tau_m`, `tau_j`.
#[derive(Clone, Debug)]
pub struct MotorFrictionObserver<const N: usize> {
    gain: JointVector<N>,
    motor_inertia: JointVector<N>,
    integration: Integration,
    residual: FirstOrderResidual<N>,
    y: JointVector<N>,
    u: JointVector<N>,
    friction: JointVector<N>,
}

impl<const N: usize> MotorFrictionObserver<N> {
    /// With gains `K_O` and reflected motor inertias `B` (both > 0).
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
        Ok(MotorFrictionObserver {
            gain,
            motor_inertia,
            integration: Integration::Trapezoid,
            residual: FirstOrderResidual::new(),
            y: z,
            u: z,
            friction: z,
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

    /// Consumes one sample and returns the motor friction estimate `tau_F,theta^`.
    pub fn step(
        &mut self,
        model: &Model<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        let fields = Fields {
            theta_dot: true,
            tau_m: true,
            tau_j: true,
            ignores_tau_f: true,
            ..Fields::default()
        };
        validate(model, s, fields)?;
        let dt = if self.residual.is_initialized() {
            time_step(self.residual.last_time(), s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        for i in 0..n {
            self.y[i] = self.motor_inertia[i] * s.theta_dot[i];
            self.u[i] = s.tau_m[i];
        }
        // Input tau_m (integrated as it is held), bias tau_J (continuous).
        let r = self.residual.update(
            n,
            &self.gain,
            self.integration,
            s.t,
            dt,
            &self.y,
            &self.u,
            &s.tau_j,
        )?;
        for i in 0..n {
            self.friction[i] = -r[i];
        }
        Ok(&self.friction)
    }
}
