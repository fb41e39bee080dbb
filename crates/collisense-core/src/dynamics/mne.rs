use crate::model::{JointVector, Model};
use crate::spatial::{Motion, Vec3};
use crate::workspace::Workspace;

/// Modified Newton-Euler of De Luca and Ferrajoli (the survey's ref. \[59\]):
/// `MNE_g0(q, qd, qd_aux, qdd) = M(q) qdd + C(q, qd) qd_aux + g(q)`, where `C` is the
/// Christoffel-consistent factorization (`Mdot = C + C^T`, `C(q, x) y = C(q, y) x`).
///
/// `MNE_0(q, qd, e_i, 0)` is the i-th column of `C(q, qd)` (Sec. III-F). The body-level
/// force is `f = I a + 1/2 [v x* I w + w x* I v - I (v x w)]` with `w` the auxiliary
/// velocity built from `qd_aux` (Echeandia and Wensing's bilinear form); with
/// `qd_aux = qd` it reduces to [`crate::dynamics::newton_euler`].
pub fn modified_newton_euler<'w, const N: usize>(
    model: &Model<N>,
    ws: &'w mut Workspace<N>,
    g0: &Vec3,
    q: &JointVector<N>,
    qd: &JointVector<N>,
    qd_aux: &JointVector<N>,
    qdd: &JointVector<N>,
) -> &'w JointVector<N> {
    let n = model.dof();
    let a0 = Motion::new(Vec3::zeros(), -g0);
    model.joint_transforms(q, &mut ws.li_m_i);
    for i in 0..n {
        let x = ws.li_m_i[i];
        let s = model.motion_subspace(i);
        let (v_parent, w_parent, a_parent) = match model.parent(i) {
            Some(p) => (
                x.inv_act_motion(&ws.v[p]),
                x.inv_act_motion(&ws.c[p]),
                x.inv_act_motion(&ws.a[p]),
            ),
            None => (Motion::ZERO, Motion::ZERO, x.inv_act_motion(&a0)),
        };
        let v = v_parent + s * qd[i];
        let w = w_parent + s * qd_aux[i];
        // a_i = X a_parent + S qdd_i + v_i x S qd_aux_i
        let a = a_parent + s * qdd[i] + v.cross(&s) * qd_aux[i];
        let inertia = model.inertia(i);
        let iv = inertia.mul_motion(&v);
        let iw = inertia.mul_motion(&w);
        let bilinear =
            (v.cross_force(&iw) + w.cross_force(&iv) - inertia.mul_motion(&v.cross(&w))) * 0.5;
        ws.f[i] = inertia.mul_motion(&a) + bilinear;
        ws.v[i] = v;
        ws.c[i] = w;
        ws.a[i] = a;
    }
    for i in (0..n).rev() {
        ws.tau[i] = model.subspace_dot_force(i, &ws.f[i]) + model.armature(i) * qdd[i];
        if let Some(p) = model.parent(i) {
            let fp = ws.li_m_i[i].act_force(&ws.f[i]);
            ws.f[p] += fp;
        }
    }
    &ws.tau
}
