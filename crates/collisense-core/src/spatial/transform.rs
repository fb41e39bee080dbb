use core::ops::Mul;

use nalgebra::ComplexField;

use super::{Force, Mat3, Mat6, Motion, Vec3};

/// A rigid transform (pose) of a child frame in a parent frame: `x_parent = rot * x_child + trans`.
///
/// As a Plücker transform it maps child coordinates to parent coordinates
/// (RBDA (2.25)-(2.27) with `E = rot^T`, `r = trans`); [`Transform::inv_act_motion`] is
/// Featherstone's `X` from parent to child. Pinocchio calls the same object `SE3`
/// (`act` / `actInv`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation: the child axes expressed in the parent frame.
    pub rot: Mat3,
    /// Position of the child origin in the parent frame.
    pub trans: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        rot: Mat3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        trans: Vec3::new(0.0, 0.0, 0.0),
    };

    /// Builds a transform from rotation and translation.
    #[inline]
    pub const fn new(rot: Mat3, trans: Vec3) -> Self {
        Transform { rot, trans }
    }

    /// A pure translation.
    #[inline]
    pub fn from_translation(trans: Vec3) -> Self {
        Transform {
            rot: Mat3::identity(),
            trans,
        }
    }

    /// Rotation `angle` about the unit `axis` (Rodrigues' formula).
    #[inline]
    pub fn rotation_about(axis: &Vec3, angle: f64) -> Mat3 {
        let (s, c) = ComplexField::sin_cos(angle);
        rodrigues(axis, s, c)
    }

    /// URDF `rpy` convention: `R = Rz(yaw) * Ry(pitch) * Rx(roll)` (fixed axes x, y, z).
    ///
    /// An angle within 1e-12 rad of a multiple of pi/2 is taken as that exact quarter turn:
    /// URDFs print pi/2 with 13 to 17 digits (`1.5707963267949` is 3.4e-15 above pi/2), and an
    /// exact quarter turn keeps the rotation a signed permutation, whose zeros the dynamics
    /// exploit (see `canonical_frames`). The change is below the file's own precision.
    pub fn from_xyz_rpy(xyz: Vec3, rpy: Vec3) -> Self {
        let (sr, cr) = quarter_turn_sin_cos(rpy.x);
        let (sp, cp) = quarter_turn_sin_cos(rpy.y);
        let (sy, cy) = quarter_turn_sin_cos(rpy.z);
        let rot = Mat3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        );
        Transform { rot, trans: xyz }
    }

    /// The inverse transform (parent pose in the child frame).
    #[inline]
    pub fn inverse(&self) -> Transform {
        let rt = self.rot.transpose();
        Transform {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// Maps a point from child to parent coordinates.
    #[inline]
    pub fn act_point(&self, x: &Vec3) -> Vec3 {
        self.rot * x + self.trans
    }

    /// Maps a point from parent to child coordinates.
    #[inline]
    pub fn inv_act_point(&self, x: &Vec3) -> Vec3 {
        self.rot.tr_mul(&(x - self.trans))
    }

    /// Motion from child to parent coordinates: `w' = R w`, `v' = R v + p x R w`.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rot * m.w;
        Motion {
            w,
            v: self.rot * m.v + self.trans.cross(&w),
        }
    }

    /// Motion from parent to child coordinates (Featherstone's `X m`):
    /// `w = R^T w'`, `v = R^T (v' - p x w')`.
    #[inline]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.rot.tr_mul(&m.w),
            v: self.rot.tr_mul(&(m.v - self.trans.cross(&m.w))),
        }
    }

    /// Force from child to parent coordinates (Featherstone's `X^T f`):
    /// `f' = R f`, `n' = R n + p x f'`.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let ff = self.rot * f.f;
        Force {
            n: self.rot * f.n + self.trans.cross(&ff),
            f: ff,
        }
    }

    /// Force from parent to child coordinates: `f = R^T f'`, `n = R^T (n' - p x f')`.
    #[inline]
    pub fn inv_act_force(&self, f: &Force) -> Force {
        Force {
            n: self.rot.tr_mul(&(f.n - self.trans.cross(&f.f))),
            f: self.rot.tr_mul(&f.f),
        }
    }

    /// The 6x6 Plücker matrix of [`Transform::inv_act_motion`] (parent to child), RBDA (2.24).
    pub fn inv_motion_matrix(&self) -> Mat6 {
        let rt = self.rot.transpose();
        let mut x = Mat6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-(rt * super::skew(&self.trans))));
        x
    }

    /// True if every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.rot
            .iter()
            .chain(self.trans.iter())
            .all(|x| x.is_finite())
    }
}

impl Mul for Transform {
    type Output = Transform;
    /// Composition: `(a * b).act_point(x) == a.act_point(&b.act_point(x))`.
    #[inline]
    fn mul(self, b: Transform) -> Transform {
        Transform {
            rot: self.rot * b.rot,
            trans: self.rot * b.trans + self.trans,
        }
    }
}

/// Rodrigues' rotation for a unit axis, from the sine and cosine of the angle.
#[inline]
pub(crate) fn rodrigues(a: &Vec3, s: f64, c: f64) -> Mat3 {
    let t = 1.0 - c;
    let (x, y, z) = (a.x, a.y, a.z);
    Mat3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// `(sin a, cos a)`, exact (0 and +-1) when `a` is within 1e-12 rad of a multiple of pi/2.
fn quarter_turn_sin_cos(a: f64) -> (f64, f64) {
    let k = ComplexField::round(a / core::f64::consts::FRAC_PI_2);
    if (a - k * core::f64::consts::FRAC_PI_2).abs() <= 1e-12 && k.abs() < 1e6 {
        match (k as i64).rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        ComplexField::sin_cos(a)
    }
}
