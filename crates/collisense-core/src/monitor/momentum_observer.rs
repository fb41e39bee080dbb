use crate::dynamics::observer_terms;
use crate::error::SampleError;
use crate::model::{JointVector, Model};
use crate::workspace::Workspace;

use super::residual::{FirstOrderResidual, Integration};
use super::{JointState, TorqueSource, check_gain, link_fields, time_step, validate};

/// Generalized momentum observer (44)-(46): `r = K_O [p(t) - int (tau - beta + r) ds - p(0)]`,
/// `p = M(q) qd`, `beta = g - C^T qd` (43), so that `rdot = K_O (tau_ext - r)` (47), a
/// decoupled first-order filter of the external joint torque per joint (48).
///
/// With `TorqueSource::Joint` it is the link momentum observer of flexible-joint robots
/// (67)-(68). Reads `q`, `qd`, the driving torque and `tau_f` (a friction estimate that is
/// subtracted). `p`, `C^T qd` and `g` come from the fused O(n) pass
/// ([`crate::dynamics::observer_terms`]); the update is the exact discretisation of (47).
#[derive(Clone, Debug)]
pub struct MomentumObserver<const N: usize> {
    gain: JointVector<N>,
    torque: TorqueSource,
    integration: Integration,
    residual: FirstOrderResidual<N>,
    u: JointVector<N>,
    beta: JointVector<N>,
}

impl<const N: usize> MomentumObserver<N> {
    /// An observer with per-joint gains `K_O` [1/s] (finite, > 0) on the first `n` joints of
    /// `model`, driven by `torque`.
    pub fn new(
        model: &Model<N>,
        gain: JointVector<N>,
        torque: TorqueSource,
    ) -> Result<Self, SampleError> {
        check_gain(&gain, model.dof())?;
        Ok(MomentumObserver {
            gain,
            torque,
            integration: Integration::Trapezoid,
            residual: FirstOrderResidual::new(),
            u: JointVector::zeros(),
            beta: JointVector::zeros(),
        })
    }

    /// Chooses how the driving torque is integrated (default: trapezoid).
    pub fn with_integration(mut self, integration: Integration) -> Self {
        self.integration = integration;
        self
    }

    /// Forgets the state; the next sample initialises (`r = 0`).
    pub fn reset(&mut self) {
        self.residual.reset();
    }

    /// Replaces the gains (state kept).
    pub fn set_gain(&mut self, model: &Model<N>, gain: JointVector<N>) -> Result<(), SampleError> {
        check_gain(&gain, model.dof())?;
        // The residual recomputes its phi = exp(-K T) for a gain it has not seen.
        self.gain = gain;
        Ok(())
    }

    /// The gains `K_O`.
    pub fn gain(&self) -> &JointVector<N> {
        &self.gain
    }

    /// The last residual `r` (the estimate of `tau_ext`).
    pub fn residual(&self) -> &JointVector<N> {
        self.residual.residual()
    }

    /// Consumes one sample and returns the residual `r` (46).
    pub fn step(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        validate(model, s, link_fields(self.torque))?;
        let dt = if self.residual.is_initialized() {
            time_step(self.residual.last_time(), s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        let terms = observer_terms(model, ws, &s.q, &s.qd);
        // The known input of (46): tau - tau_F^ (integrated as the torque is held) minus
        // beta = g - C^T qd (43) (continuous, trapezoid).
        for i in 0..n {
            self.u[i] = s.driving_torque(self.torque, i);
            self.beta[i] = terms.g[i] - terms.ct_qd[i];
        }
        self.residual.update(
            n,
            &self.gain,
            self.integration,
            s.t,
            dt,
            terms.p,
            &self.u,
            &self.beta,
        )
    }
}
