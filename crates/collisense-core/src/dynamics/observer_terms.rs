use crate::model::{JointType, JointVector, Model};
use crate::spatial::{Force, Motion, Vec3};
use crate::workspace::Workspace;

/// The three inputs of the momentum observer (46), borrowed from the workspace.
#[derive(Clone, Copy, Debug)]
pub struct ObserverTerms<'w, const N: usize> {
    /// Generalized momentum `p = M(q) qd` (9).
    pub p: &'w JointVector<N>,
    /// `C(q, qd)^T qd = 1/2 qd^T dM/dq_i qd` (12).
    pub ct_qd: &'w JointVector<N>,
    /// Gravity torques `g(q)`.
    pub g: &'w JointVector<N>,
}

/// The fused pass: `p`, `C^T qd` and `g` from one forward and one backward pass, exact and
/// O(n) (where the survey, in Sec. V, offers O(n^2) exact or O(n) with a numerical Mdot).
///
/// With body velocities `v_i`, subtree momenta `H_i = sum_{j in subtree(i)} I_j v_j`:
/// `p_i = S_i^T H_i`, `(C^T qd)_i = (v_i x S_i)^T H_i`. Gravity needs only the subtree mass
/// `m_i` and first moment `h_i = sum m_j c_j`: the subtree's gravity wrench is
/// `(h_i x a_g, m_i a_g)` with `a_g` the (negated) gravity in frame i, so
/// `g_i = S_i^T (h_i x a_g, m_i a_g)`. `beta = g - C^T qd` (43) follows.
///
/// All three are joint-space quantities, so the pass runs in canonical body frames (see
/// [`crate::dynamics::crba`]), where joints about coordinate axes rotate vectors with 4
/// products instead of 9.
pub fn observer_terms<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
    qd: &JointVector<N>,
) -> ObserverTerms<'w, N> {
    let n = model.dof();
    let frames = model.canonical();
    frames.joint_transforms(n, q.as_slice(), &mut ws.li_x_i);
    let a0 = -model.gravity();
    let zero = Vec3::zeros();
    for i in 0..n {
        let x = &ws.li_x_i[i];
        let (w_p, v_p, ag_p) = match model.parent(i) {
            Some(p) => (ws.v[p].w, ws.v[p].v, ws.a[p].v),
            None => (zero, zero, a0),
        };
        // v_i = X_i v_parent + S_i qd_i, X_i: w = R^T w', v = R^T (v' - p x w')
        let mut w = x.rotate_back(&w_p);
        let mut v = x.rotate_back(&(v_p - x.translation().cross(&w_p)));
        match model.kind(i) {
            JointType::Revolute => frames.add_along_axis(i, &mut w, qd[i]),
            JointType::Prismatic => frames.add_along_axis(i, &mut v, qd[i]),
        }
        ws.v[i] = Motion { w, v };
        ws.a[i].v = x.rotate_back(&ag_p);
        // H_i starts as I_i v_i = (ibar w + h x v, m v - h x w)
        let b = frames.inertia(i);
        ws.f[i] = Force {
            n: b.ibar * w + b.h.cross(&v),
            f: v * b.mass - b.h.cross(&w),
        };
        ws.h_sub[i] = b.h;
        ws.m_sub[i] = b.mass;
    }
    for i in (0..n).rev() {
        let h = ws.f[i];
        let Motion { w, v } = ws.v[i];
        let ag = ws.a[i].v;
        let (hs, ms) = (ws.h_sub[i], ws.m_sub[i]);
        let (p, ct, g) = match model.kind(i) {
            // S = (a, 0): v x S = (w x a, v x a); (v x S) . H = a . (n x w + f x v)
            JointType::Revolute => (
                frames.axis_dot(i, &h.n),
                frames.axis_dot_cross(i, &h.n, &w) + frames.axis_dot_cross(i, &h.f, &v),
                frames.axis_dot_cross(i, &hs, &ag),
            ),
            // S = (0, a): v x S = (0, w x a); (v x S) . H = a . (f x w)
            JointType::Prismatic => (
                frames.axis_dot(i, &h.f),
                frames.axis_dot_cross(i, &h.f, &w),
                ms * frames.axis_dot(i, &ag),
            ),
        };
        ws.p[i] = p + model.armature(i) * qd[i];
        ws.ct_qd[i] = ct;
        ws.g[i] = g;
        if let Some(pa) = model.parent(i) {
            // Into the parent's frame: f' = R f, n' = R n + p x f'; h' = R h + m p.
            let x = &ws.li_x_i[i];
            let (r_p, f) = (x.translation(), x.rotate(&h.f));
            let nn = x.rotate(&h.n) + r_p.cross(&f);
            ws.f[pa].f += f;
            ws.f[pa].n += nn;
            ws.h_sub[pa] += x.rotate(&hs) + r_p * ms;
            ws.m_sub[pa] += ms;
        }
    }
    ObserverTerms {
        p: &ws.p,
        ct_qd: &ws.ct_qd,
        g: &ws.g,
    }
}

/// `C(q, qd)^T qd` alone (the fused pass of [`observer_terms`]).
pub fn coriolis_transpose_qd<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
    qd: &JointVector<N>,
) -> &'w JointVector<N> {
    observer_terms(model, ws, q, qd).ct_qd
}
