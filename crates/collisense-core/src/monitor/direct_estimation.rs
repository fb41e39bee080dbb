use nalgebra::ComplexField;

use crate::dynamics::rnea;
use crate::error::SampleError;
use crate::model::{JointVector, Model};
use crate::workspace::Workspace;

use super::{JointState, TorqueSource, finite_terms, link_fields, time_step, validate};

/// Where the direct estimation takes the joint acceleration from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Acceleration {
    /// The sample's `qdd` (measured or estimated elsewhere).
    Measured,
    /// Numerical differentiation of `qd`, low-pass filtered at `cutoff_hz` (0: unfiltered).
    Differentiated {
        /// First-order filter cut-off \[Hz\].
        cutoff_hz: f64,
    },
}

/// Direct estimation (31): `tau_ext^ = M(q) qdd + C(q, qd) qd + g(q) - tau`, algebraic, from
/// a measured or numerically differentiated acceleration. Reads `q`, `qd`, (`qdd`), the driving
/// torque and `tau_f`. Differentiated, the first sample gives zero (no acceleration is known
/// yet) and the filter starts at the first difference.
#[derive(Clone, Debug)]
pub struct DirectEstimation<const N: usize> {
    torque: TorqueSource,
    acceleration: Acceleration,
    qd_prev: JointVector<N>,
    qdd: JointVector<N>,
    t_prev: f64,
    initialized: bool,
    /// The acceleration filter holds a difference.
    differenced: bool,
    out: JointVector<N>,
}

impl<const N: usize> DirectEstimation<N> {
    /// A direct estimator; `cutoff_hz` must be finite and >= 0.
    pub fn new(torque: TorqueSource, acceleration: Acceleration) -> Result<Self, SampleError> {
        if let Acceleration::Differentiated { cutoff_hz } = acceleration {
            if !(cutoff_hz.is_finite() && cutoff_hz >= 0.0) {
                return Err(SampleError::BadParameter {
                    what: "cutoff_hz must be finite and >= 0",
                });
            }
        }
        let z = JointVector::zeros();
        Ok(DirectEstimation {
            torque,
            acceleration,
            qd_prev: z,
            qdd: z,
            t_prev: 0.0,
            initialized: false,
            differenced: false,
            out: z,
        })
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.differenced = false;
        self.qdd = JointVector::zeros();
    }

    /// Consumes one sample and returns `tau_ext^`.
    pub fn step(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
    ) -> Result<&JointVector<N>, SampleError> {
        let mut fields = link_fields(self.torque);
        fields.qdd = self.acceleration == Acceleration::Measured;
        validate(model, s, fields)?;
        let dt = if self.initialized {
            time_step(self.t_prev, s.t)?
        } else {
            0.0
        };
        let n = model.dof();
        let qdd = match self.acceleration {
            Acceleration::Measured => s.qdd,
            Acceleration::Differentiated { cutoff_hz } => {
                if self.initialized {
                    // The filter starts at the first difference, not at zero.
                    let a = if !self.differenced {
                        0.0
                    } else if cutoff_hz > 0.0 {
                        ComplexField::exp(-core::f64::consts::TAU * cutoff_hz * dt)
                    } else {
                        0.0
                    };
                    let mut qdd = self.qdd;
                    for i in 0..n {
                        let raw = (s.qd[i] - self.qd_prev[i]) / dt;
                        qdd[i] = a * self.qdd[i] + (1.0 - a) * raw;
                    }
                    finite_terms(&qdd, n, "qdd")?;
                    qdd
                } else {
                    self.qdd
                }
            }
        };
        if !self.initialized && matches!(self.acceleration, Acceleration::Differentiated { .. }) {
            // No acceleration is known at the first sample: no estimate, rather than the
            // model torque of qdd = 0 (-M qdd off for an arm already accelerating).
            self.out = JointVector::zeros();
        } else {
            let tau_model = rnea(model, ws, &s.q, &s.qd, &qdd);
            let mut out = JointVector::<N>::zeros();
            for i in 0..n {
                out[i] = tau_model[i] - s.driving_torque(self.torque, i);
            }
            finite_terms(&out, n, "tau_ext")?;
            self.out = out;
        }
        if self.initialized && matches!(self.acceleration, Acceleration::Differentiated { .. }) {
            self.qdd = qdd;
            self.differenced = true;
        }
        self.qd_prev = s.qd;
        self.t_prev = s.t;
        self.initialized = true;
        Ok(&self.out)
    }
}
