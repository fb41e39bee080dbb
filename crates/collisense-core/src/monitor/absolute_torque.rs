use crate::error::SampleError;
use crate::model::{JointVector, Model};

use super::{Fields, JointState, TorqueSource, validate};

/// Absolute motor (or joint) torque, the simplest industrial scheme of Table I (Table II for
/// the joint torque): `mu = tau - tau_F^` (the friction estimate, zero if unknown),
/// compared as `|tau| >= tau_max`. Heuristic and friction dependent; no isolation.
#[derive(Clone, Debug)]
pub struct AbsoluteTorque<const N: usize> {
    torque: TorqueSource,
    out: JointVector<N>,
}

impl<const N: usize> AbsoluteTorque<N> {
    /// Monitors `torque`.
    pub fn new(torque: TorqueSource) -> Self {
        AbsoluteTorque {
            torque,
            out: JointVector::zeros(),
        }
    }

    /// Nothing to forget.
    pub fn reset(&mut self) {}

    /// Returns `mu = tau - tau_F^`.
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
        for i in 0..model.dof() {
            self.out[i] = s.driving_torque(self.torque, i);
        }
        Ok(&self.out)
    }
}
