//! External loads on the simulated robot.

use collisense_core::spatial::Vec3;
use collisense_core::{JointVector, Model, Workspace, dynamics};

/// A pure force (62) `force` (world frame) at `point` (body frame) of `body`, producing
/// `tau_ext = J_c^T [f; 0]` (6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointForce {
    /// Body it acts on.
    pub body: usize,
    /// Application point in the body frame.
    pub point: Vec3,
    /// Force in the world frame \[N\].
    pub force: Vec3,
}

impl PointForce {
    /// `tau_ext = J_c(q)^T f` for this force at configuration `q`, and the world point.
    pub fn joint_torque<const N: usize>(
        &self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        q: &JointVector<N>,
    ) -> (JointVector<N>, Vec3) {
        let mut tau = JointVector::<N>::zeros();
        let Ok(j) = dynamics::jacobian(model, ws, q, self.body, &self.point) else {
            return (tau, Vec3::zeros());
        };
        for c in 0..model.dof() {
            tau[c] = j[(0, c)] * self.force.x + j[(1, c)] * self.force.y + j[(2, c)] * self.force.z;
        }
        let x = ws.body_poses()[self.body].act_point(&self.point);
        (tau, x)
    }
}
