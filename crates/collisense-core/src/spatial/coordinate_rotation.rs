//! Rotations about a coordinate axis (and the identity), applied with their sparsity: a
//! joint about x, y or z. `R v` costs 4 products instead of 9, and `R S R^T` of a symmetric
//! `S` 14 instead of 45 (the rotations of Featherstone's `rotx`, `roty`, `rotz`).

use super::{Mat3, Vec3};

/// The rotation `R` of a frame about one of its coordinate axes by the angle whose sine and
/// cosine are `s`, `c` (right-handed), or no rotation at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CoordinateRotation {
    /// `R = 1`.
    Identity,
    /// About x: `(x, c y - s z, s y + c z)`.
    X {
        /// sin of the angle.
        s: f64,
        /// cos of the angle.
        c: f64,
    },
    /// About y: `(c x + s z, y, c z - s x)`.
    Y {
        /// sin of the angle.
        s: f64,
        /// cos of the angle.
        c: f64,
    },
    /// About z: `(c x - s y, s x + c y, z)`.
    Z {
        /// sin of the angle.
        s: f64,
        /// cos of the angle.
        c: f64,
    },
}

/// `(c u - s w, s u + c w)`: the rotation in the plane of the two other axes.
#[inline(always)]
fn plane(s: f64, c: f64, u: f64, w: f64) -> (f64, f64) {
    (c * u - s * w, s * u + c * w)
}

/// `R S R^T` for `R` rotating the plane of axes `(I, J)` (cyclic, so that `K` is fixed).
#[inline(always)]
fn congruence<const I: usize, const J: usize, const K: usize>(s: f64, c: f64, m: &Mat3) -> Mat3 {
    let (a, b, d) = (m[(I, I)], m[(I, J)], m[(J, J)]);
    let (cc, ss, cs) = (c * c, s * s, c * s);
    let two_cs_b = 2.0 * cs * b;
    let ii = cc * a - two_cs_b + ss * d;
    let jj = ss * a + two_cs_b + cc * d;
    let ij = cs * (a - d) + (cc - ss) * b;
    let (ik, jk) = plane(s, c, m[(I, K)], m[(J, K)]);
    let mut r = Mat3::zeros();
    r[(I, I)] = ii;
    r[(J, J)] = jj;
    r[(K, K)] = m[(K, K)];
    r[(I, J)] = ij;
    r[(J, I)] = ij;
    r[(I, K)] = ik;
    r[(K, I)] = ik;
    r[(J, K)] = jk;
    r[(K, J)] = jk;
    r
}

impl CoordinateRotation {
    /// The rotation by angle (sin `s`, cos `c`) about the unit coordinate axis `axis`
    /// (`+-x`, `+-y`, `+-z`), or `None` for any other axis.
    pub fn about(axis: &Vec3, s: f64, c: f64) -> Option<Self> {
        match (axis.x, axis.y, axis.z) {
            (x, 0.0, 0.0) if x.abs() == 1.0 => Some(CoordinateRotation::X { s: s * x, c }),
            (0.0, y, 0.0) if y.abs() == 1.0 => Some(CoordinateRotation::Y { s: s * y, c }),
            (0.0, 0.0, z) if z.abs() == 1.0 => Some(CoordinateRotation::Z { s: s * z, c }),
            _ => None,
        }
    }

    /// `R v`.
    #[inline(always)]
    pub fn apply(&self, v: &Vec3) -> Vec3 {
        match *self {
            CoordinateRotation::Identity => *v,
            CoordinateRotation::X { s, c } => {
                let (y, z) = plane(s, c, v.y, v.z);
                Vec3::new(v.x, y, z)
            }
            CoordinateRotation::Y { s, c } => {
                let (z, x) = plane(s, c, v.z, v.x);
                Vec3::new(x, v.y, z)
            }
            CoordinateRotation::Z { s, c } => {
                let (x, y) = plane(s, c, v.x, v.y);
                Vec3::new(x, y, v.z)
            }
        }
    }

    /// `R^T v`.
    #[inline(always)]
    pub fn apply_transpose(&self, v: &Vec3) -> Vec3 {
        match *self {
            CoordinateRotation::Identity => *v,
            CoordinateRotation::X { s, c } => CoordinateRotation::X { s: -s, c }.apply(v),
            CoordinateRotation::Y { s, c } => CoordinateRotation::Y { s: -s, c }.apply(v),
            CoordinateRotation::Z { s, c } => CoordinateRotation::Z { s: -s, c }.apply(v),
        }
    }

    /// `R S R^T` for a symmetric `S` (a rotational inertia in the rotated axes).
    #[inline(always)]
    pub fn congruence(&self, m: &Mat3) -> Mat3 {
        match *self {
            CoordinateRotation::Identity => *m,
            CoordinateRotation::X { s, c } => congruence::<1, 2, 0>(s, c, m),
            CoordinateRotation::Y { s, c } => congruence::<2, 0, 1>(s, c, m),
            CoordinateRotation::Z { s, c } => congruence::<0, 1, 2>(s, c, m),
        }
    }

    /// `R M R^T` for any `M` (a coupling block of an articulated inertia).
    #[inline(always)]
    pub fn congruence_general(&self, m: &Mat3) -> Mat3 {
        if let CoordinateRotation::Identity = self {
            return *m;
        }
        // R M, column by column, then (R (R M)^T)^T.
        let rm = Mat3::from_columns(&[
            self.apply(&m.column(0).into_owned()),
            self.apply(&m.column(1).into_owned()),
            self.apply(&m.column(2).into_owned()),
        ]);
        Mat3::from_rows(&[
            self.apply(&rm.row(0).transpose()).transpose(),
            self.apply(&rm.row(1).transpose()).transpose(),
            self.apply(&rm.row(2).transpose()).transpose(),
        ])
    }

    /// The full matrix `R`.
    pub fn matrix(&self) -> Mat3 {
        Mat3::from_columns(&[
            self.apply(&Vec3::x()),
            self.apply(&Vec3::y()),
            self.apply(&Vec3::z()),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(axis: &Vec3, angle: f64) -> Mat3 {
        *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), angle).matrix()
    }

    #[test]
    fn matches_the_full_rotation() {
        let v = Vec3::new(0.3, -1.2, 0.7);
        let sym = Mat3::new(2.0, 0.1, -0.3, 0.1, 1.5, 0.2, -0.3, 0.2, 0.9);
        for axis in [
            Vec3::x(),
            -Vec3::x(),
            Vec3::y(),
            -Vec3::y(),
            Vec3::z(),
            -Vec3::z(),
        ] {
            for angle in [0.0, 0.4, -2.1, core::f64::consts::FRAC_PI_2] {
                let (s, c) = (f64::sin(angle), f64::cos(angle));
                let r = CoordinateRotation::about(&axis, s, c);
                assert!(r.is_some(), "{axis:?} is a coordinate axis");
                let r = r.unwrap_or(CoordinateRotation::Identity);
                let full = rot(&axis, angle);
                assert!((r.matrix() - full).abs().max() < 1e-15);
                assert!((r.apply(&v) - full * v).abs().max() < 1e-15);
                assert!((r.apply_transpose(&v) - full.transpose() * v).abs().max() < 1e-15);
                let any = Mat3::new(0.3, -1.0, 0.2, 0.5, 0.7, -0.4, 1.1, 0.05, -0.6);
                assert!(
                    (r.congruence_general(&any) - full * any * full.transpose())
                        .abs()
                        .max()
                        < 1e-14
                );
                assert!(
                    (r.congruence(&sym) - full * sym * full.transpose())
                        .abs()
                        .max()
                        < 1e-14
                );
            }
        }
        assert_eq!(
            CoordinateRotation::about(&Vec3::new(0.6, 0.8, 0.0), 0.1, 0.9),
            None
        );
    }
}
