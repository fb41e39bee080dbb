//! Canonical body frames for the joint-space algorithms (crba, aba, the fused pass of the
//! momentum observer): body `i`'s axes turned by
//! its cumulative placement rotation `Q_i = Q_parent(i) R_placement,i`, so that every joint
//! sits on a pure translation `Q_parent(i) p_i` and turns about `Q_i a_i`. Joint-space
//! results (`M(q)`, `qdd`, `p`, `C^T qd`, `g`) do not depend on the choice of body frames; these frames
//! make them cheaper: behind URDF placements of zero and quarter turns, `Q_i` is a signed
//! permutation, `Q_i a_i` stays a coordinate axis, and no placement rotation is left.

use crate::model::{
    JointType, RotAxis, add_along_axis_with, axis_dot_cross_with, axis_dot_with,
    inertia_times_subspace_with, subspace_dot_force_with, subspace_of,
};
use crate::spatial::{
    AxisTransform, CoordinateRotation, Force, Inertia, Mat3, Motion, Transform, Vec3,
};

/// The model's joints in canonical body frames.
#[derive(Clone, Debug)]
pub(crate) struct CanonicalFrames<const N: usize> {
    kind: [JointType; N],
    /// `Q_i a_i`.
    axis: [Vec3; N],
    rot_axis: [RotAxis; N],
    /// `Q_parent(i) p_i`.
    trans: [Vec3; N],
    /// Its class: zero, along a coordinate axis, or any (always any for a prismatic joint,
    /// whose displacement adds to it).
    trans_axis: [TransAxis; N],
    /// Body `i`'s inertia in its canonical frame: `ibar' = Q_i ibar Q_i^T`, `h' = Q_i h`.
    inertia: [Inertia; N],
}

impl<const N: usize> CanonicalFrames<N> {
    /// No joints.
    pub(crate) const EMPTY: Self = CanonicalFrames {
        kind: [JointType::Revolute; N],
        axis: [Vec3::new(0.0, 0.0, 1.0); N],
        rot_axis: [RotAxis::General; N],
        trans: [Vec3::new(0.0, 0.0, 0.0); N],
        trans_axis: [TransAxis::Zero; N],
        inertia: [Inertia::ZERO; N],
    };

    /// The canonical frames of the first `n` joints (parents before children).
    pub(crate) fn of(
        n: usize,
        parent: &[Option<usize>; N],
        kind: &[JointType; N],
        axis: &[Vec3; N],
        placement: &[Transform; N],
        inertia: &[Inertia; N],
    ) -> Self {
        let mut c = Self::EMPTY;
        let mut q = [Mat3::identity(); N];
        for i in 0..n.min(N) {
            let qp = match parent[i] {
                Some(p) if p < i => q[p],
                _ => Mat3::identity(),
            };
            q[i] = qp * placement[i].rot;
            c.kind[i] = kind[i];
            c.axis[i] = q[i] * axis[i];
            c.rot_axis[i] = RotAxis::of(&c.axis[i]);
            c.trans[i] = qp * placement[i].trans;
            // A prismatic joint adds its displacement to the translation at every q.
            c.trans_axis[i] = match kind[i] {
                JointType::Revolute => TransAxis::of(&c.trans[i]),
                JointType::Prismatic => TransAxis::General,
            };
            c.inertia[i] = Inertia {
                mass: inertia[i].mass,
                h: q[i] * inertia[i].h,
                ibar: q[i] * inertia[i].ibar * q[i].transpose(),
            };
        }
        c
    }

    /// `a_i . v` for joint `i`'s canonical axis.
    #[inline(always)]
    pub(crate) fn axis_dot(&self, i: usize, v: &Vec3) -> f64 {
        axis_dot_with(self.rot_axis[i], &self.axis[i], v)
    }

    /// `a_i . (u x w)` for joint `i`'s canonical axis.
    #[inline(always)]
    pub(crate) fn axis_dot_cross(&self, i: usize, u: &Vec3, w: &Vec3) -> f64 {
        axis_dot_cross_with(self.rot_axis[i], &self.axis[i], u, w)
    }

    /// `v += a_i x` for joint `i`'s canonical axis.
    #[inline(always)]
    pub(crate) fn add_along_axis(&self, i: usize, v: &mut Vec3, x: f64) {
        add_along_axis_with(self.rot_axis[i], &self.axis[i], v, x)
    }

    /// `m += S_i x` for joint `i`'s canonical motion subspace.
    #[inline(always)]
    pub(crate) fn add_subspace(&self, i: usize, m: &mut Motion, x: f64) {
        match self.kind[i] {
            JointType::Revolute => self.add_along_axis(i, &mut m.w, x),
            JointType::Prismatic => self.add_along_axis(i, &mut m.v, x),
        }
    }

    /// `v x S_i` (motion cross product, RBDA (2.31)) for joint `i`'s canonical subspace:
    /// `(w x a, v x a)` for a revolute joint, `(0, w x a)` for a prismatic one.
    #[inline(always)]
    pub(crate) fn cross_subspace(&self, i: usize, v: &Motion) -> Motion {
        let (rot, a) = (self.rot_axis[i], &self.axis[i]);
        match self.kind[i] {
            JointType::Revolute => Motion::new(cross_axis(rot, a, &v.w), cross_axis(rot, a, &v.v)),
            JointType::Prismatic => Motion::new(Vec3::zeros(), cross_axis(rot, a, &v.w)),
        }
    }

    /// `IA S_i` for a spatial inertia in blocks `[A, B; B^T, C]` (angular, linear): `(A a,
    /// B^T a)` for a revolute joint, `(B a, C a)` for a prismatic one; a column (or row) of
    /// the blocks for a coordinate axis.
    #[inline(always)]
    pub(crate) fn blocks_times_subspace(&self, i: usize, ia: &[Mat3; 3]) -> Force {
        let (rot, a) = (self.rot_axis[i], &self.axis[i]);
        let [aa, bb, cc] = ia;
        match self.kind[i] {
            JointType::Revolute => Force::new(
                mat_times_axis(rot, a, aa),
                mat_times_axis(rot, a, &bb.transpose()),
            ),
            JointType::Prismatic => {
                Force::new(mat_times_axis(rot, a, bb), mat_times_axis(rot, a, cc))
            }
        }
    }

    /// The class of joint `i`'s canonical translation `Q_parent(i) p_i`.
    #[inline(always)]
    pub(crate) fn trans_axis(&self, i: usize) -> TransAxis {
        self.trans_axis[i]
    }

    /// Body `i`'s inertia in its canonical frame.
    #[inline(always)]
    pub(crate) fn inertia(&self, i: usize) -> &Inertia {
        &self.inertia[i]
    }

    /// Joint `i`'s motion subspace in its canonical frame.
    #[inline(always)]
    pub(crate) fn motion_subspace(&self, i: usize) -> Motion {
        subspace_of(self.kind[i], &self.axis[i])
    }

    /// `S_i^T f` in canonical frames.
    #[inline(always)]
    pub(crate) fn subspace_dot_force(&self, i: usize, f: &Force) -> f64 {
        subspace_dot_force_with(self.kind[i], self.rot_axis[i], &self.axis[i], f)
    }

    /// `I S_i` in canonical frames.
    #[inline(always)]
    pub(crate) fn inertia_times_subspace(&self, i: usize, inertia: &Inertia) -> Force {
        inertia_times_subspace_with(self.kind[i], self.rot_axis[i], &self.axis[i], inertia)
    }

    /// Every joint's pose between canonical frames at `q` into `out`: a rotation about a
    /// coordinate axis (or none, for a prismatic joint) and a translation where the
    /// canonical axis is a coordinate axis, dense otherwise.
    pub(crate) fn joint_transforms(&self, n: usize, q: &[f64], out: &mut [AxisTransform; N]) {
        const CHUNK: usize = 8;
        let n = n.min(N).min(q.len());
        let mut i = 0;
        while i < n {
            let m = (n - i).min(CHUNK);
            let mut s = [0.0; CHUNK];
            let mut c = [0.0; CHUNK];
            crate::spatial::sin_cos_slice(&q[i..i + m], &mut s[..m], &mut c[..m]);
            for k in 0..m {
                let j = i + k;
                let trans = self.trans[j];
                let (sk, ck) = (s[k], c[k]);
                out[j] = match (self.kind[j], joint_rotation(self.rot_axis[j], sk, ck)) {
                    (JointType::Revolute, Some(joint)) => {
                        AxisTransform::Coordinate { joint, trans }
                    }
                    (JointType::Revolute, None) => AxisTransform::Dense(Transform::new(
                        crate::spatial::transform_rodrigues(&self.axis[j], sk, ck),
                        trans,
                    )),
                    (JointType::Prismatic, _) => AxisTransform::Coordinate {
                        joint: CoordinateRotation::Identity,
                        trans: trans + self.axis[j] * q[j],
                    },
                };
            }
            i += m;
        }
    }
}

/// The rotation by (sin `s`, cos `c`) about an axis of class `rot`, if it is a coordinate
/// axis (its sign folded into `s`).
#[inline(always)]
fn joint_rotation(rot: RotAxis, s: f64, c: f64) -> Option<CoordinateRotation> {
    match rot {
        RotAxis::X(sg) => Some(CoordinateRotation::X { s: s * sg, c }),
        RotAxis::Y(sg) => Some(CoordinateRotation::Y { s: s * sg, c }),
        RotAxis::Z(sg) => Some(CoordinateRotation::Z { s: s * sg, c }),
        RotAxis::General => None,
    }
}

/// `u x a` for a unit axis `a` of class `rot` (two terms for a coordinate axis).
#[inline(always)]
fn cross_axis(rot: RotAxis, a: &Vec3, u: &Vec3) -> Vec3 {
    match rot {
        RotAxis::X(sg) => Vec3::new(0.0, u.z * sg, -u.y * sg),
        RotAxis::Y(sg) => Vec3::new(-u.z * sg, 0.0, u.x * sg),
        RotAxis::Z(sg) => Vec3::new(u.y * sg, -u.x * sg, 0.0),
        RotAxis::General => u.cross(a),
    }
}

/// `m a` for a unit axis `a` of class `rot` (a column of `m` for a coordinate axis).
#[inline(always)]
fn mat_times_axis(rot: RotAxis, a: &Vec3, m: &Mat3) -> Vec3 {
    match rot {
        RotAxis::X(sg) => Vec3::new(m.m11, m.m21, m.m31) * sg,
        RotAxis::Y(sg) => Vec3::new(m.m12, m.m22, m.m32) * sg,
        RotAxis::Z(sg) => Vec3::new(m.m13, m.m23, m.m33) * sg,
        RotAxis::General => m * a,
    }
}

/// A translation `p` by its class: zero, `t e_k` along a coordinate axis, or any. URDF
/// offsets along one axis stay so in canonical frames, and `S(p)` then has two entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum TransAxis {
    Zero,
    X(f64),
    Y(f64),
    Z(f64),
    General,
}

impl TransAxis {
    fn of(p: &Vec3) -> Self {
        match (p.x, p.y, p.z) {
            (0.0, 0.0, 0.0) => TransAxis::Zero,
            (x, 0.0, 0.0) => TransAxis::X(x),
            (0.0, y, 0.0) => TransAxis::Y(y),
            (0.0, 0.0, z) => TransAxis::Z(z),
            _ => TransAxis::General,
        }
    }

    /// `p x w`.
    #[inline(always)]
    pub(crate) fn cross(self, p: &Vec3, w: &Vec3) -> Vec3 {
        match self {
            TransAxis::Zero => Vec3::zeros(),
            TransAxis::X(t) => Vec3::new(0.0, -w.z * t, w.y * t),
            TransAxis::Y(t) => Vec3::new(w.z * t, 0.0, -w.x * t),
            TransAxis::Z(t) => Vec3::new(-w.y * t, w.x * t, 0.0),
            TransAxis::General => p.cross(w),
        }
    }
}
