use crate::canonical_frames::TransAxis;
use crate::model::{JointType, JointVector, Model};
use crate::spatial::{AxisTransform, CoordinateRotation, Force, Mat3, Motion, Vec3, skew};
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
/// At such a revolute joint with no armature, `Ia S = 0` leaves `A` a 2x2 block and `B` two
/// rows (`zero_armature_step`); an offset along one axis (or none) shifts the origin with
/// the two entries of `S(p)` (`shift_origin`).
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
            Some(p) => inv_act_motion(&x, frames.trans_axis(i), &ws.v[p]),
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
        // U_i = IA_i S_i ; D_i = S_i^T U_i + armature ; u_i = tau_i - S_i^T pA_i
        let u6 = frames.blocks_times_subspace(i, &ws.ia[i]);
        let d = frames.subspace_dot_force(i, &u6) + model.armature(i);
        let u = tau[i] - frames.subspace_dot_force(i, &ws.fg[i]);
        ws.u6[i] = u6;
        ws.d[i] = d;
        ws.uu[i] = u;
        if let Some(p) = model.parent(i) {
            let inv_d = 1.0 / d;
            let ci = ws.c[i];
            let t = JointTerms {
                ia: &ws.ia[i],
                fg: &ws.fg[i],
                ci: &ci,
                u6: &u6,
                u,
                inv_d,
            };
            // Ia = IA - U U^T / D and pa = pA + Ia c + U u / D; X^T Ia X: the blocks rotated
            // into the parent's axes here, the origin shifted by p below.
            let x = &ws.li_x_i[i];
            let ta = frames.trans_axis(i);
            let zero_armature = model.armature(i) == 0.0 && model.kind(i) == JointType::Revolute;
            let ([a, b, c], pa) = match (x, zero_armature) {
                (AxisTransform::Coordinate { joint, .. }, true) => match *joint {
                    CoordinateRotation::X { s, c } => {
                        zero_armature_step::<1, 2, 0>(joint, s, c, &t)
                    }
                    CoordinateRotation::Y { s, c } => {
                        zero_armature_step::<2, 0, 1>(joint, s, c, &t)
                    }
                    CoordinateRotation::Z { s, c } => {
                        zero_armature_step::<0, 1, 2>(joint, s, c, &t)
                    }
                    CoordinateRotation::Identity => articulated(&t),
                },
                (AxisTransform::Coordinate { joint, .. }, false) => {
                    let ([a, b, c], pa) = articulated(&t);
                    let r = [
                        joint.congruence(&a),
                        joint.congruence_general(&b),
                        joint.congruence(&c),
                    ];
                    (r, pa)
                }
                (AxisTransform::Dense(x), _) => {
                    let ([a, b, c], pa) = articulated(&t);
                    let (r, rt) = (x.rot, x.rot.transpose());
                    ([r * a * rt, r * b * rt, r * c * rt], pa)
                }
            };
            let pa_parent = match x {
                AxisTransform::Coordinate { joint, trans } => {
                    let f = joint.apply(&pa.f);
                    let n = joint.apply(&pa.n) + ta.cross(trans, &f);
                    Force { n, f }
                }
                AxisTransform::Dense(x) => x.act_force(&pa),
            };
            let (a_parent, b_parent) = shift_origin(ta, x.translation(), &a, &b, &c);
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
            Some(p) => inv_act_motion(x, frames.trans_axis(i), &ws.a[p]),
            None => inv_act_motion(x, frames.trans_axis(i), &a0),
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

/// What pass 2 has at joint `i` before the update: `IA_i` in blocks, `pA_i`, the bias `c_i`,
/// `U_i`, `u_i` and `1 / D_i`.
#[derive(Clone, Copy)]
struct JointTerms<'a> {
    ia: &'a [Mat3; 3],
    fg: &'a Force,
    ci: &'a Motion,
    u6: &'a Force,
    u: f64,
    inv_d: f64,
}

/// `Ia = IA - U U^T / D` and `pa = pA + Ia c + U u / D` (RBDA Table 7.1), in the body's axes.
#[inline(always)]
fn articulated(t: &JointTerms) -> ([Mat3; 3], Force) {
    let ([a, b, c], u6, ci) = (*t.ia, t.u6, t.ci);
    let (un, uf) = (u6.n * t.inv_d, u6.f * t.inv_d);
    let a = a - un * u6.n.transpose();
    let b = b - un * u6.f.transpose();
    let c = c - uf * u6.f.transpose();
    let pa =
        *t.fg + Force::new(a * ci.w + b * ci.v, b.tr_mul(&ci.w) + c * ci.v) + *u6 * (t.u * t.inv_d);
    ([a, b, c], pa)
}

/// [`articulated`] and the rotation of `Ia` into the parent's axes for a revolute joint
/// about `+-e_K` with no armature (`(I, J, K)` cyclic, `joint` the rotation about `e_K` by
/// sine `s`, cosine `co`). Then `D = A_KK` and `Ia S = 0`: row and column `K` of `A` and row
/// `K` of `B` vanish, so `A` keeps a 2x2 block in `(I, J)` and `B` two rows, and the rotation
/// about `e_K` keeps them so. The bias `c = v x S qd` is normal to `e_K` in both halves.
#[inline(always)]
fn zero_armature_step<const I: usize, const J: usize, const K: usize>(
    joint: &CoordinateRotation,
    s: f64,
    co: f64,
    t: &JointTerms,
) -> ([Mat3; 3], Force) {
    let (ci, u6, inv_d) = (t.ci, t.u6, t.inv_d);
    let [a, b, c] = t.ia;
    let (aik, ajk) = (a[(I, K)], a[(J, K)]);
    let (ai, aj) = (aik * inv_d, ajk * inv_d);
    let row = |m: &Mat3, r: usize| Vec3::new(m[(r, 0)], m[(r, 1)], m[(r, 2)]);
    let bk = row(b, K);
    // Ia: A in (I, J), B in rows I and J, C = C - b_K b_K^T / D.
    let (a_ii, a_ij, a_jj) = (
        a[(I, I)] - ai * aik,
        a[(I, J)] - ai * ajk,
        a[(J, J)] - aj * ajk,
    );
    let (bi, bj) = (row(b, I) - bk * ai, row(b, J) - bk * aj);
    let c2 = c - (bk * inv_d) * bk.transpose();
    // pa = pA + Ia c + U u / D with c_K = 0.
    let (wi, wj, vi, vj) = (ci.w[I], ci.w[J], ci.v[I], ci.v[J]);
    let mut n = Vec3::zeros();
    n[I] = a_ii * wi + a_ij * wj + bi[I] * vi + bi[J] * vj;
    n[J] = a_ij * wi + a_jj * wj + bj[I] * vi + bj[J] * vj;
    let f = bi * wi + bj * wj + c2.column(I) * vi + c2.column(J) * vj;
    let pa = *t.fg + Force::new(n, f) + *u6 * (t.u * inv_d);
    // R A R^T on the 2x2 block, R B R^T on the two rows (rows mixed, then each row turned).
    let (cc, ss, cs) = (co * co, s * s, co * s);
    let two_cs_b = 2.0 * cs * a_ij;
    let mut a2 = Mat3::zeros();
    a2[(I, I)] = cc * a_ii - two_cs_b + ss * a_jj;
    a2[(J, J)] = ss * a_ii + two_cs_b + cc * a_jj;
    a2[(I, J)] = cs * (a_ii - a_jj) + (cc - ss) * a_ij;
    a2[(J, I)] = a2[(I, J)];
    let (ri, rj) = (bi * co - bj * s, bi * s + bj * co);
    let mut b2 = Mat3::zeros();
    for (r, v) in [(I, ri), (J, rj)] {
        let turned = joint.apply(&v);
        for col in 0..3 {
            b2[(r, col)] = turned[col];
        }
    }
    ([a2, b2, joint.congruence(&c2)], pa)
}

/// `X m` (parent to child), as [`AxisTransform::inv_act_motion`], with `p x w` by the class
/// of the translation.
#[inline(always)]
fn inv_act_motion(x: &AxisTransform, ta: TransAxis, m: &Motion) -> Motion {
    match x {
        AxisTransform::Coordinate { joint, trans } => Motion {
            w: joint.apply_transpose(&m.w),
            v: joint.apply_transpose(&(m.v - ta.cross(trans, &m.w))),
        },
        AxisTransform::Dense(x) => x.inv_act_motion(m),
    }
}

/// The origin shift of an articulated inertia `[A, B; B^T, C]` by `p` (blocks already in the
/// parent's axes): `A' = A - B P - (B P)^T - P C P`, `B' = B + P C` with `P = S(p)`. Nothing for
/// `p = 0`; for `p = t e_k`, `P` has the two entries `P_ij = -t`, `P_ji = t` ((i, j, k) cyclic).
#[inline(always)]
fn shift_origin(ta: TransAxis, p: &Vec3, a: &Mat3, b: &Mat3, c: &Mat3) -> (Mat3, Mat3) {
    match ta {
        TransAxis::Zero => (*a, *b),
        TransAxis::X(t) => shift_along::<1, 2>(t, a, b, c),
        TransAxis::Y(t) => shift_along::<2, 0>(t, a, b, c),
        TransAxis::Z(t) => shift_along::<0, 1>(t, a, b, c),
        TransAxis::General => {
            let pc = skew_mul(p, c);
            let bp = mul_skew(b, p);
            (a - bp - bp.transpose() - mul_skew(&pc, p), b + pc)
        }
    }
}

/// [`shift_origin`] for `p = t e_k`, `(I, J, k)` cyclic: `(B P)_{rI} = t B_{rJ}`, `(B P)_{rJ} = -t B_{rI}`; `P C P`
/// has `-t^2 C_JJ`, `t^2 C_JI`, `t^2 C_IJ`, `-t^2 C_II` at `II`, `IJ`, `JI`, `JJ`; `P C` has rows
/// `-t C_J.` and `t C_I.` at `I` and `J`.
#[inline(always)]
fn shift_along<const I: usize, const J: usize>(
    t: f64,
    a: &Mat3,
    b: &Mat3,
    c: &Mat3,
) -> (Mat3, Mat3) {
    let bp = |r: usize, col: usize| -> f64 {
        if col == I {
            t * b[(r, J)]
        } else if col == J {
            -t * b[(r, I)]
        } else {
            0.0
        }
    };
    let mut a2 = *a;
    for r in 0..3 {
        for col in 0..3 {
            a2[(r, col)] -= bp(r, col) + bp(col, r);
        }
    }
    let t2 = t * t;
    a2[(I, I)] += t2 * c[(J, J)];
    a2[(J, J)] += t2 * c[(I, I)];
    a2[(I, J)] -= t2 * c[(J, I)];
    a2[(J, I)] -= t2 * c[(I, J)];
    let mut b2 = *b;
    for col in 0..3 {
        b2[(I, col)] -= t * c[(J, col)];
        b2[(J, col)] += t * c[(I, col)];
    }
    (a2, b2)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_along_an_axis_is_the_general_shift() {
        let m = |k: f64| Mat3::from_fn(|r, c| ((r * 3 + c) as f64 * 0.37 + k).sin());
        let sym = |x: Mat3| x + x.transpose();
        let (a, b, c) = (sym(m(0.1)), m(0.7), sym(m(1.3)));
        for k in 0..3 {
            let p = Vec3::ith(k, 0.3);
            let ta = [TransAxis::X(0.3), TransAxis::Y(0.3), TransAxis::Z(0.3)][k];
            let (a1, b1) = shift_origin(ta, &p, &a, &b, &c);
            let (a2, b2) = shift_origin(TransAxis::General, &p, &a, &b, &c);
            assert!(
                (a1 - a2).amax() < 1e-14 && (b1 - b2).amax() < 1e-14,
                "axis {k}: {a1} {a2} {b1} {b2}"
            );
        }
    }
}
