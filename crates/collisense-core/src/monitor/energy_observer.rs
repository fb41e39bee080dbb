use crate::dynamics::{observer_terms, potential_energy};
use crate::error::SampleError;
use crate::model::{JointVector, Model};
use crate::workspace::Workspace;

use super::residual::{FirstOrderResidual, Integration};
use super::{JointState, TorqueSource, link_fields, time_step, validate};

/// Which energy the observer monitors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum EnergyForm {
    /// Total energy `E = T + U_g` (26).
    Total,
    /// Kinetic energy only, with the gravity vector in the integral (28): cheaper, same dynamics.
    #[default]
    Kinetic,
}

/// Energy observer (26) / (28): a scalar `r` with `rdot = k_O (P_ext - r)` (27), the filtered
/// external power `qd^T tau_ext`. Blind when `qd = 0` and when `F_ext` is orthogonal to the
/// contact velocity (30). Reads `q`, `qd`, the driving torque and `tau_f`.
///
/// (26): `r = k_O [E(t) - int (qd^T tau + r) ds - E(0)]`;
/// (28): `r = k_O [T(t) - int (qd^T (tau - g) + r) ds - T(0)]` (with `T = 1/2 qd^T p`). The
/// gravity power is subtracted, as (26) and (29) give; the survey prints (28) with `+ g`.
#[derive(Clone, Debug)]
pub struct EnergyObserver<const N: usize> {
    gain: JointVector<1>,
    form: EnergyForm,
    torque: TorqueSource,
    integration: Integration,
    residual: FirstOrderResidual<1>,
    power_prev: f64,
    gravity_power_prev: f64,
    tau_prev: JointVector<N>,
    q_prev: JointVector<N>,
}

impl<const N: usize> EnergyObserver<N> {
    /// An observer with scalar gain `k_O > 0`.
    pub fn new(gain: f64, form: EnergyForm, torque: TorqueSource) -> Result<Self, SampleError> {
        if !(gain.is_finite() && gain > 0.0) {
            return Err(SampleError::BadParameter {
                what: "gain must be finite and > 0",
            });
        }
        Ok(EnergyObserver {
            gain: JointVector::<1>::new(gain),
            form,
            torque,
            integration: Integration::Trapezoid,
            residual: FirstOrderResidual::new(),
            power_prev: 0.0,
            gravity_power_prev: 0.0,
            tau_prev: JointVector::zeros(),
            q_prev: JointVector::zeros(),
        })
    }

    /// Chooses how the driving torque is integrated (default: trapezoid; zero-order hold
    /// integrates a held torque's work exactly as `tau_{k-1}^T (q_k - q_{k-1})`).
    pub fn with_integration(mut self, integration: Integration) -> Self {
        self.integration = integration;
        self
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.residual.reset();
    }

    /// Consumes one sample and returns the scalar residual `r`.
    pub fn step(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
    ) -> Result<f64, SampleError> {
        validate(model, s, link_fields(self.torque))?;
        let dt = if self.residual.is_initialized() {
            time_step(self.residual.last_time(), s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        let terms = observer_terms(model, ws, &s.q, &s.qd);
        let mut kinetic = 0.0;
        let mut power = 0.0;
        let mut gravity_power = 0.0;
        let mut held_work = 0.0;
        for i in 0..n {
            kinetic += 0.5 * s.qd[i] * terms.p[i];
            let tau = s.driving_torque(self.torque, i);
            power += s.qd[i] * tau;
            gravity_power += s.qd[i] * terms.g[i];
            // Work of the torque held since the previous sample: tau_{k-1}^T (q_k - q_{k-1}).
            held_work += self.tau_prev[i] * (s.q[i] - self.q_prev[i]);
        }
        let energy = match self.form {
            EnergyForm::Total => kinetic + potential_energy(model, ws, &s.q),
            EnergyForm::Kinetic => kinetic,
        };
        // Average of the known power over the interval: the drive's, minus gravity's for (28).
        let drive = match self.integration {
            Integration::Trapezoid => 0.5 * (self.power_prev + power),
            Integration::ZeroOrderHold => {
                if dt > 0.0 {
                    held_work / dt
                } else {
                    0.0
                }
            }
        };
        let avg = match self.form {
            EnergyForm::Total => drive,
            EnergyForm::Kinetic => drive - 0.5 * (self.gravity_power_prev + gravity_power),
        };
        // Finite inputs far beyond any physical range can overflow the powers; stored, an
        // infinite one would refuse every later sample.
        if !(power.is_finite() && gravity_power.is_finite() && avg.is_finite()) {
            return Err(SampleError::Overflow {
                what: "power",
                joint: 0,
            });
        }
        let r = self.residual.update_average(
            1,
            &self.gain,
            s.t,
            dt,
            &JointVector::<1>::new(energy),
            &JointVector::<1>::new(avg),
        )?[0];
        self.power_prev = power;
        self.gravity_power_prev = gravity_power;
        for i in 0..n {
            self.tau_prev[i] = s.driving_torque(self.torque, i);
        }
        self.q_prev = s.q;
        Ok(r)
    }
}
