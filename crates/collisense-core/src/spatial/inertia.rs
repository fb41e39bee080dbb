use core::ops::{Add, AddAssign};

use super::{CoordinateRotation, Force, Mat3, Mat6, Motion, Transform, Vec3, skew};

/// Spatial inertia of a rigid body about the origin of its frame, RBDA (2.62):
/// mass `m`, first moment `h = m c` and rotational inertia `ibar` about the origin
/// (`ibar = I_c - m S(c)^2`). In this form a sum of inertias is the sum of the fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass `m` \[kg\].
    pub mass: f64,
    /// First moment of mass `h = m c` [kg m].
    pub h: Vec3,
    /// Rotational inertia about the frame origin [kg m^2] (symmetric).
    pub ibar: Mat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    /// The massless inertia.
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        h: Vec3::new(0.0, 0.0, 0.0),
        ibar: Mat3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From mass, centre of mass `c` and rotational inertia `i_com` about the centre of
    /// mass (parallel-axis theorem): `ibar = i_com + m (|c|^2 1 - c c^T)`.
    pub fn from_com(mass: f64, c: Vec3, i_com: Mat3) -> Self {
        let ibar = i_com + (Mat3::identity() * c.norm_squared() - c * c.transpose()) * mass;
        Inertia {
            mass,
            h: c * mass,
            ibar,
        }
    }

    /// Centre of mass (the origin for a massless body).
    pub fn com(&self) -> Vec3 {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            Vec3::zeros()
        }
    }

    /// Rotational inertia about the centre of mass.
    pub fn i_com(&self) -> Mat3 {
        let c = self.com();
        self.ibar - (Mat3::identity() * c.norm_squared() - c * c.transpose()) * self.mass
    }

    /// Spatial momentum `I v = (ibar w + h x v, m v - h x w)`, RBDA (2.63).
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            n: self.ibar * m.w + self.h.cross(&m.v),
            f: m.v * self.mass - self.h.cross(&m.w),
        }
    }

    /// `I (0, a)` for a pure linear acceleration `a` (gravity): `(h x a, m a)`.
    #[inline]
    pub fn mul_linear(&self, a: &Vec3) -> Force {
        Force {
            n: self.h.cross(a),
            f: a * self.mass,
        }
    }

    /// The same body in axes rotated by `r` (same origin): `ibar' = R ibar R^T`, `h' = R h`.
    #[inline(always)]
    pub fn rotated(&self, r: &CoordinateRotation) -> Inertia {
        Inertia {
            mass: self.mass,
            h: r.apply(&self.h),
            ibar: r.congruence(&self.ibar),
        }
    }

    /// The same body about an origin at `-p` in its axes (a frame in which this frame's
    /// origin sits at `p`, axes parallel): `h' = h + m p`,
    /// `ibar' = ibar + (2 h . p + m |p|^2) 1 - h p^T - p h^T - m p p^T`
    /// ([`Inertia::transformed`] with `R = 1`).
    #[inline(always)]
    pub fn translated(&self, p: &Vec3) -> Inertia {
        let (h0, h1, h2) = (self.h.x, self.h.y, self.h.z);
        let (p0, p1, p2) = (p.x, p.y, p.z);
        let m = self.mass;
        let (mp0, mp1, mp2) = (m * p0, m * p1, m * p2);
        let d = 2.0 * (h0 * p0 + h1 * p1 + h2 * p2) + mp0 * p0 + mp1 * p1 + mp2 * p2;
        let i = &self.ibar;
        let xx = i.m11 + d - 2.0 * h0 * p0 - mp0 * p0;
        let yy = i.m22 + d - 2.0 * h1 * p1 - mp1 * p1;
        let zz = i.m33 + d - 2.0 * h2 * p2 - mp2 * p2;
        let xy = i.m12 - h0 * p1 - p0 * h1 - mp0 * p1;
        let xz = i.m13 - h0 * p2 - p0 * h2 - mp0 * p2;
        let yz = i.m23 - h1 * p2 - p1 * h2 - mp1 * p2;
        Inertia {
            mass: m,
            h: Vec3::new(h0 + mp0, h1 + mp1, h2 + mp2),
            ibar: Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// The same body expressed in the parent frame of `x` (Featherstone's `X^T I X`):
    /// `h' = R h + m p`,
    /// `ibar' = R ibar R^T + 2 (h'' . p) 1 - h'' p^T - p h''^T + m (|p|^2 1 - p p^T)`, `h'' = R h`:
    /// the rotation, then [`Inertia::translated`] by `p`.
    #[inline(always)]
    pub fn transformed(&self, x: &Transform) -> Inertia {
        self.rotated_dense(&x.rot).translated(&x.trans)
    }

    /// The same body in axes rotated by any rotation `r`: `ibar' = R ibar R^T` (upper
    /// triangle, mirrored), `h' = R h`.
    #[inline(always)]
    fn rotated_dense(&self, r: &Mat3) -> Inertia {
        let (r00, r01, r02) = (r.m11, r.m12, r.m13);
        let (r10, r11, r12) = (r.m21, r.m22, r.m23);
        let (r20, r21, r22) = (r.m31, r.m32, r.m33);
        let i = &self.ibar;
        let (i00, i01, i02, i11, i12, i22) = (i.m11, i.m12, i.m13, i.m22, i.m23, i.m33);
        // A = R ibar (ibar symmetric)
        let a00 = r00 * i00 + r01 * i01 + r02 * i02;
        let a01 = r00 * i01 + r01 * i11 + r02 * i12;
        let a02 = r00 * i02 + r01 * i12 + r02 * i22;
        let a10 = r10 * i00 + r11 * i01 + r12 * i02;
        let a11 = r10 * i01 + r11 * i11 + r12 * i12;
        let a12 = r10 * i02 + r11 * i12 + r12 * i22;
        let a20 = r20 * i00 + r21 * i01 + r22 * i02;
        let a21 = r20 * i01 + r21 * i11 + r22 * i12;
        let a22 = r20 * i02 + r21 * i12 + r22 * i22;
        // A R^T
        let xx = a00 * r00 + a01 * r01 + a02 * r02;
        let yy = a10 * r10 + a11 * r11 + a12 * r12;
        let zz = a20 * r20 + a21 * r21 + a22 * r22;
        let xy = a00 * r10 + a01 * r11 + a02 * r12;
        let xz = a00 * r20 + a01 * r21 + a02 * r22;
        let yz = a10 * r20 + a11 * r21 + a12 * r22;
        Inertia {
            mass: self.mass,
            h: r * self.h,
            ibar: Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// The 6x6 matrix `[[ibar, S(h)], [S(h)^T, m 1]]` in (angular, linear) order.
    pub fn to_matrix(&self) -> Mat6 {
        let mut m = Mat6::zeros();
        let sh = skew(&self.h);
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.ibar);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&sh);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&sh.transpose());
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Mat3::identity() * self.mass));
        m
    }

    /// Kinetic energy `1/2 v . I v` of the body moving with `v`.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// True if every field is finite.
    pub fn is_finite(&self) -> bool {
        self.mass.is_finite() && self.h.iter().chain(self.ibar.iter()).all(|x| x.is_finite())
    }
}

impl Add for Inertia {
    type Output = Inertia;
    #[inline]
    fn add(self, o: Inertia) -> Inertia {
        Inertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            ibar: self.ibar + o.ibar,
        }
    }
}

impl AddAssign for Inertia {
    #[inline]
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}
