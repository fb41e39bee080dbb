use crate::model::{JointVector, Model};
use crate::spatial::{AxisTransform, Force, Mat3, Motion, Vec3, skew};
use crate::workspace::Workspace;

/// Articulated body algorithm: forward dynamics `qdd = (M + diag(armature))^-1 (tau - C qd - g)`
/// (RBDA Table 7.1). Inverts [`crate::dynamics::rnea`].
///
/// The articulated inertias are kept as symmetric 3x3 blocks `IA = [A, B; B^T, C]` (angular,
/// linear), and `X^T IA X` to the parent is a rotation followed by the origin shift
/// `A' = A - B P + P B^T - P C P = A - B P - (B P)^T - P C P`, `B' = B + P C`, `C' = C` with `P = S(p)`.
///
/// Like [`crate::dynamics::crba`] it runs in canonical body frames (`qdd` does not depend on
/// them), where a joint about a coordinate axis rotates the blocks with 4-product rotations.
pub fn aba<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    q: &JointVector<N>,
    qd: &JointVector<N>,
    tau: &JointVector<N>,
) -> &'w JointVector<N> {
    let n = model.dof();
    let frames = model.canonical();
    frames.joint_transforms(n, q.as_slice(), &mut ws.li_x_i);
    for i in 0..n {
        let x = ws.li_x_i[i];
        let mut v = match model.parent(i) {
            Some(p) => x.inv_act_motion(&ws.v[p]),
            None => Motion::ZERO,
        };
        frames.add_subspace(i, &mut v, qd[i]);
        ws.v[i] = v;
        // c_i = v_i x S_i qd_i ; IA_i = I_i ; pA_i = v_i x* I_i v_i
        ws.c[i] = frames.cross_subspace(i, &v) * qd[i];
        let inertia = frames.inertia(i);
        let sh = skew(&inertia.h);
        ws.ia[i] = [inertia.ibar, sh, Mat3::identity() * inertia.mass];
        ws.fg[i] = v.cross_force(&inertia.mul_motion(&v));
    }
    for i in (0..n).rev() {
        let [a, b, c] = ws.ia[i];
        // U_i = IA_i S_i ; D_i = S_i^T U_i + armature ; u_i = tau_i - S_i^T pA_i
        let u6 = frames.blocks_times_subspace(i, &ws.ia[i]);
        let d = frames.subspace_dot_force(i, &u6) + model.armature(i);
        let u = tau[i] - frames.subspace_dot_force(i, &ws.fg[i]);
        ws.u6[i] = u6;
        ws.d[i] = d;
        ws.uu[i] = u;
        if let Some(p) = model.parent(i) {
            // Ia = IA - U U^T / D ; pa = pA + Ia c + U u / D
            let inv_d = 1.0 / d;
            let (un, uf) = (u6.n * inv_d, u6.f * inv_d);
            let a = a - un * u6.n.transpose();
            let b = b - un * u6.f.transpose();
            let c = c - uf * u6.f.transpose();
            let ci = ws.c[i];
            let pa = ws.fg[i]
                + Force::new(a * ci.w + b * ci.v, b.tr_mul(&ci.w) + c * ci.v)
                + u6 * (u * inv_d);
            // X^T Ia X: rotate into the parent's axes, then shift the origin by p.
            let x = &ws.li_x_i[i];
            let (a, b, c, p_i) = match x {
                AxisTransform::Coordinate { joint, trans } => (
                    joint.congruence(&a),
                    joint.congruence_general(&b),
                    joint.congruence(&c),
                    *trans,
                ),
                AxisTransform::Dense(x) => {
                    let (r, rt) = (x.rot, x.rot.transpose());
                    (r * a * rt, r * b * rt, r * c * rt, x.trans)
                }
            };
            let pc = skew_mul(&p_i, &c);
            let bp = mul_skew(&b, &p_i);
            let a_parent = a - bp - bp.transpose() - mul_skew(&pc, &p_i);
            let b_parent = b + pc;
            let pa_parent = x.act_force(&pa);
            let ia = &mut ws.ia[p];
            ia[0] += a_parent;
            ia[1] += b_parent;
            ia[2] += c;
            ws.fg[p] += pa_parent;
        }
    }
    let a0 = Motion::new(Vec3::zeros(), -model.gravity());
    for i in 0..n {
        let x = &ws.li_x_i[i];
        let a_parent = match model.parent(i) {
            Some(p) => x.inv_act_motion(&ws.a[p]),
            None => x.inv_act_motion(&a0),
        };
        // a' = X a_parent + c_i ; qdd_i = (u_i - U_i^T a') / D_i ; a_i = a' + S_i qdd_i
        let a_prime = a_parent + ws.c[i];
        let qdd = (ws.uu[i] - ws.u6[i].dot(&a_prime)) / ws.d[i];
        let mut a = a_prime;
        frames.add_subspace(i, &mut a, qdd);
        ws.a[i] = a;
        ws.qdd[i] = qdd;
    }
    &ws.qdd
}

/// `S(p) M`, column by column: `p x m_k` for the k-th column `m_k` of `M`.
#[inline(always)]
fn skew_mul(p: &Vec3, m: &Mat3) -> Mat3 {
    Mat3::from_columns(&[
        p.cross(&m.column(0).into_owned()),
        p.cross(&m.column(1).into_owned()),
        p.cross(&m.column(2).into_owned()),
    ])
}

/// `M S(p)`, row by row: row k is `-(p x m_k)` for the k-th row `m_k` of `M`.
#[inline(always)]
fn mul_skew(m: &Mat3, p: &Vec3) -> Mat3 {
    Mat3::from_rows(&[
        (m.row(0).transpose().cross(p)).transpose(),
        (m.row(1).transpose().cross(p)).transpose(),
        (m.row(2).transpose().cross(p)).transpose(),
    ])
}
