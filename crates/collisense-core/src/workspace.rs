//! Scratch memory for every algorithm (Pinocchio's `Data`): allocated once, reused by
//! every call, so that the algorithms themselves never allocate.

use crate::model::{Jacobian, JointMatrix, JointVector};
use crate::spatial::{AxisTransform, Force, Inertia, Mat3, Mat6, Motion, Transform, Vec3};

/// All temporaries and outputs of the dynamics algorithms for a `Model<N>`.
///
/// Outputs are returned as borrows into the workspace and stay valid until the next
/// call that writes them. Entries beyond the model's `n` are never written.
#[derive(Clone, Debug)]
pub struct Workspace<const N: usize> {
    /// Pose of body i in its parent body (`liMi`).
    pub(crate) li_m_i: [Transform; N],
    /// The joint transforms between canonical body frames (crba, aba, the fused pass).
    pub(crate) li_x_i: [AxisTransform; N],
    /// For a joint on a root: the root's motion subspace in the joint's frame (crba).
    pub(crate) root_axis: [Motion; N],
    /// Pose of body i in the world (`oMi`).
    pub(crate) o_m_i: [Transform; N],
    /// Body spatial velocities (local frames, or world frame in world-frame algorithms).
    pub(crate) v: [Motion; N],
    /// Body spatial accelerations.
    pub(crate) a: [Motion; N],
    /// Auxiliary velocities of the modified Newton-Euler algorithm / velocity-product terms.
    pub(crate) c: [Motion; N],
    /// World-frame motion subspaces.
    pub(crate) s_o: [Motion; N],
    /// World-frame motion subspace derivatives `v_i x S_i`.
    pub(crate) sdot: [Motion; N],
    /// Body forces / subtree momenta.
    pub(crate) f: [Force; N],
    /// Bias forces of ABA.
    pub(crate) fg: [Force; N],
    /// Subtree first moments of mass `sum m_j c_j` (in body i's frame) of the fused pass.
    pub(crate) h_sub: [Vec3; N],
    /// Subtree masses of the fused pass.
    pub(crate) m_sub: [f64; N],
    /// Composite rigid-body inertias.
    pub(crate) ic: [Inertia; N],
    /// 6x6 composite inertias / articulated inertias.
    pub(crate) m6a: [Mat6; N],
    /// 6x6 composite Coriolis operators.
    pub(crate) m6b: [Mat6; N],
    /// ABA: articulated inertias as 3x3 blocks `[A, B; B^T, C]` (angular, linear).
    pub(crate) ia: [[Mat3; 3]; N],
    /// ABA: `U_i = IA_i S_i`.
    pub(crate) u6: [Force; N],
    /// ABA: `D_i = S_i^T U_i` and `u_i = tau_i - S_i^T pA_i`.
    pub(crate) d: [f64; N],
    pub(crate) uu: [f64; N],
    /// Joint torques (rnea, mne, gravity, coriolis).
    pub(crate) tau: JointVector<N>,
    /// Joint accelerations (aba).
    pub(crate) qdd: JointVector<N>,
    /// Generalized momentum `p = M qd`.
    pub(crate) p: JointVector<N>,
    /// `C(q, qd)^T qd`.
    pub(crate) ct_qd: JointVector<N>,
    /// Gravity torques `g(q)`.
    pub(crate) g: JointVector<N>,
    /// `beta = g - C^T qd`.
    pub(crate) beta: JointVector<N>,
    /// Mass matrix `M(q)`.
    pub(crate) mass_matrix: JointMatrix<N>,
    /// Coriolis matrix `C(q, qd)`.
    pub(crate) coriolis_matrix: JointMatrix<N>,
    /// Jacobian output.
    pub(crate) jacobian: Jacobian<N>,
}

impl<const N: usize> Default for Workspace<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Workspace<N> {
    /// A zeroed workspace for any `Model<N>`.
    pub fn new() -> Self {
        Workspace {
            li_m_i: [Transform::IDENTITY; N],
            li_x_i: [AxisTransform::IDENTITY; N],
            root_axis: [Motion::ZERO; N],
            o_m_i: [Transform::IDENTITY; N],
            v: [Motion::ZERO; N],
            a: [Motion::ZERO; N],
            c: [Motion::ZERO; N],
            s_o: [Motion::ZERO; N],
            sdot: [Motion::ZERO; N],
            f: [Force::ZERO; N],
            fg: [Force::ZERO; N],
            h_sub: [Vec3::new(0.0, 0.0, 0.0); N],
            m_sub: [0.0; N],
            ic: [Inertia::ZERO; N],
            m6a: [Mat6::zeros(); N],
            m6b: [Mat6::zeros(); N],
            ia: [[Mat3::zeros(); 3]; N],
            u6: [Force::ZERO; N],
            d: [0.0; N],
            uu: [0.0; N],
            tau: JointVector::zeros(),
            qdd: JointVector::zeros(),
            p: JointVector::zeros(),
            ct_qd: JointVector::zeros(),
            g: JointVector::zeros(),
            beta: JointVector::zeros(),
            mass_matrix: JointMatrix::zeros(),
            coriolis_matrix: JointMatrix::zeros(),
            jacobian: Jacobian::zeros(),
        }
    }

    /// World poses of the bodies from the last forward-kinematics pass.
    pub fn body_poses(&self) -> &[Transform; N] {
        &self.o_m_i
    }
}
