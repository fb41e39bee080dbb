use crate::model::{JointMatrix, JointVector, Model};
use crate::workspace::Workspace;

/// Composite rigid body algorithm: the joint-space inertia matrix `M(q)` (RBDA Table 6.2),
/// full and symmetric. Column i equals `rnea(q, 0, e_i) - g(q)`.
///
/// It runs in canonical body frames (each body's axes turned by its cumulative placement
/// rotation, so that placements are pure translations and joints about coordinate axes stay
/// so; `M` does not depend on the frames), and the last step of each column onto a root
/// joint is one scalar product with that root's axis expressed in the column's frame.
pub fn crba<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
) -> &'w JointMatrix<N> {
    let n = model.dof();
    // In canonical body frames (the same M, cheaper transforms).
    let frames = model.canonical();
    frames.joint_transforms(n, q.as_slice(), &mut ws.li_x_i);
    for i in 0..n {
        ws.ic[i] = *frames.inertia(i);
    }
    for i in (0..n).rev() {
        // Ic_parent += X^T Ic_i X
        if let Some(p) = model.parent(i) {
            let ic = ws.li_x_i[i].transform_inertia(&ws.ic[i]);
            ws.ic[p] += ic;
        }
    }
    // For a joint j on a root p: U_j = X_j S_p, the root's axis in j's frame, so that the
    // last step of each column needs one scalar product instead of a force transform.
    for j in 0..n {
        if let Some(p) = model.parent(j)
            && model.parent(p).is_none()
        {
            ws.root_axis[j] = ws.li_x_i[j].inv_act_motion(&frames.motion_subspace(p));
        }
    }
    let m = &mut ws.mass_matrix;
    if !model.is_chain() {
        // A chain writes every entry below.
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = 0.0;
            }
        }
    }
    for i in 0..n {
        // F = Ic_i S_i ; M_ii = S_i^T F
        let mut f = frames.inertia_times_subspace(i, &ws.ic[i]);
        m[(i, i)] = frames.subspace_dot_force(i, &f) + model.armature(i);
        let mut j = i;
        while let Some(p) = model.parent(j) {
            // M_ij = M_ji = S_p^T X_j^T F = (X_j S_p)^T F on the root, else F = X_j^T F first
            let mij = if model.parent(p).is_none() {
                ws.root_axis[j].dot(&f)
            } else {
                f = ws.li_x_i[j].act_force(&f);
                frames.subspace_dot_force(p, &f)
            };
            j = p;
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
    &ws.mass_matrix
}
