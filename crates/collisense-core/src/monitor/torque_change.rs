use nalgebra::ComplexField;

use crate::error::SampleError;
use crate::model::{JointVector, Model};

use super::{Fields, JointState, TorqueSource, finite_terms, time_step, validate};

/// Motor (or joint) torque change of Table I (Table II for the joint torque): `mu = d tau / dt`
/// by differences of
/// consecutive samples, optionally low-pass filtered, compared as `|tau_dot| >= tau_dot_max`.
#[derive(Clone, Debug)]
pub struct TorqueChange<const N: usize> {
    torque: TorqueSource,
    cutoff_hz: f64,
    tau_prev: JointVector<N>,
    rate: JointVector<N>,
    t_prev: f64,
    initialized: bool,
}

impl<const N: usize> TorqueChange<N> {
    /// Differentiates `torque`, filtered at `cutoff_hz` (0: unfiltered).
    pub fn new(torque: TorqueSource, cutoff_hz: f64) -> Result<Self, SampleError> {
        if !(cutoff_hz.is_finite() && cutoff_hz >= 0.0) {
            return Err(SampleError::BadParameter {
                what: "cutoff_hz must be finite and >= 0",
            });
        }
        let z = JointVector::zeros();
        Ok(TorqueChange {
            torque,
            cutoff_hz,
            tau_prev: z,
            rate: z,
            t_prev: 0.0,
            initialized: false,
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.rate = JointVector::zeros();
    }

    /// Returns `mu = tau_dot`.
    pub fn step(
        &mut self,
        model: &Model<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        let fields = Fields {
            tau_m: self.torque == TorqueSource::Motor,
            tau_j: self.torque == TorqueSource::Joint,
            ..Fields::default()
        };
        validate(model, s, fields)?;
        let n = model.dof();
        let mut tau = JointVector::<N>::zeros();
        for i in 0..n {
            tau[i] = s.driving_torque(self.torque, i);
        }
        // Computed first and committed only when finite (see `finite_terms`).
        finite_terms(&tau, n, "tau")?;
        if self.initialized {
            let dt = time_step(self.t_prev, s.t)?;
            let a = if self.cutoff_hz > 0.0 {
                ComplexField::exp(-core::f64::consts::TAU * self.cutoff_hz * dt)
            } else {
                0.0
            };
            let mut rate = self.rate;
            for i in 0..n {
                let raw = (tau[i] - self.tau_prev[i]) / dt;
                rate[i] = a * self.rate[i] + (1.0 - a) * raw;
            }
            finite_terms(&rate, n, "rate")?;
            self.rate = rate;
        }
        self.tau_prev = tau;
        self.t_prev = s.t;
        self.initialized = true;
        Ok(&self.rate)
    }
}
