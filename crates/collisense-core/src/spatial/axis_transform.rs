//! A Plücker transform whose rotation is about a coordinate axis (or none): a joint about x,
//! y or z between canonical body frames. Forces and inertias then move to the parent with a
//! fraction of the products of the dense [`Transform`].

use super::{CoordinateRotation, Force, Inertia, Motion, Transform, Vec3};

/// The pose of a body in its parent, `X = (R, p)`, with `R` about a coordinate axis or dense.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisTransform {
    /// Rotation about a coordinate axis (or none), translation `p`.
    Coordinate {
        /// The joint's rotation (identity for a prismatic joint).
        joint: CoordinateRotation,
        /// The body origin in the parent frame.
        trans: Vec3,
    },
    /// Any other pose.
    Dense(Transform),
}

impl AxisTransform {
    /// The identity.
    pub const IDENTITY: AxisTransform = AxisTransform::Dense(Transform::IDENTITY);

    /// `R v` (a vector from child to parent axes).
    #[inline(always)]
    pub fn rotate(&self, v: &Vec3) -> Vec3 {
        match self {
            AxisTransform::Coordinate { joint, .. } => joint.apply(v),
            AxisTransform::Dense(x) => x.rot * v,
        }
    }

    /// `R^T v` (a vector from parent to child axes).
    #[inline(always)]
    pub fn rotate_back(&self, v: &Vec3) -> Vec3 {
        match self {
            AxisTransform::Coordinate { joint, .. } => joint.apply_transpose(v),
            AxisTransform::Dense(x) => x.rot.tr_mul(v),
        }
    }

    /// The body origin `p` in the parent frame.
    #[inline(always)]
    pub fn translation(&self) -> &Vec3 {
        match self {
            AxisTransform::Coordinate { trans, .. } => trans,
            AxisTransform::Dense(x) => &x.trans,
        }
    }

    /// Force from child to parent coordinates (Featherstone's `X^T f`): `f' = R f`,
    /// `n' = R n + p x f'`, as [`Transform::act_force`].
    #[inline(always)]
    pub fn act_force(&self, f: &Force) -> Force {
        match self {
            AxisTransform::Coordinate { joint, trans } => {
                let ff = joint.apply(&f.f);
                let n = joint.apply(&f.n);
                Force {
                    n: n + trans.cross(&ff),
                    f: ff,
                }
            }
            AxisTransform::Dense(x) => x.act_force(f),
        }
    }

    /// Motion from parent to child coordinates (Featherstone's `X m`): `w = R^T w'`,
    /// `v = R^T (v' - p x w')`, as [`Transform::inv_act_motion`].
    #[inline(always)]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        match self {
            AxisTransform::Coordinate { joint, trans } => Motion {
                w: joint.apply_transpose(&m.w),
                v: joint.apply_transpose(&(m.v - trans.cross(&m.w))),
            },
            AxisTransform::Dense(x) => x.inv_act_motion(m),
        }
    }

    /// The body's inertia in the parent frame (Featherstone's `X^T I X`), as
    /// [`Inertia::transformed`].
    #[inline(always)]
    pub fn transform_inertia(&self, inertia: &Inertia) -> Inertia {
        match self {
            AxisTransform::Coordinate { joint, trans } => inertia.rotated(joint).translated(trans),
            AxisTransform::Dense(x) => inertia.transformed(x),
        }
    }
}
