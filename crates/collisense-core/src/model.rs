//! The immutable robot model: a fixed-base kinematic tree of at most `N` movable joints.

use nalgebra::SymmetricEigen;

use crate::canonical_frames::CanonicalFrames;
use crate::error::ModelError;
use crate::spatial::{Force, Inertia, Mat3, Motion, Transform, Vec3};

/// Joint-space vector of capacity `N` (entries `n..N` are unused and kept at zero).
pub type JointVector<const N: usize> = nalgebra::SVector<f64, N>;
/// Joint-space matrix of capacity `N x N` (rows and columns `n..N` are unused).
pub type JointMatrix<const N: usize> = nalgebra::SMatrix<f64, N, N>;
/// A 6 x N Jacobian, linear rows first as the survey's (3).
pub type Jacobian<const N: usize> = nalgebra::SMatrix<f64, 6, N>;

/// The kind of a movable joint. Fixed joints are merged into their parent body before a
/// model is built; continuous joints are revolute joints without position limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about the axis; motion subspace `S = (axis, 0)`.
    Revolute,
    /// Translation along the axis; motion subspace `S = (0, axis)`.
    Prismatic,
}

/// How a revolute joint's rotation is built: about a coordinate axis (sign +-1) only two
/// columns of the placement mix; any other axis takes Rodrigues' formula.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum RotAxis {
    X(f64),
    Y(f64),
    Z(f64),
    General,
}

impl RotAxis {
    pub(crate) fn of(a: &Vec3) -> Self {
        match (a.x, a.y, a.z) {
            (x, 0.0, 0.0) if x.abs() == 1.0 => RotAxis::X(x),
            (0.0, y, 0.0) if y.abs() == 1.0 => RotAxis::Y(y),
            (0.0, 0.0, z) if z.abs() == 1.0 => RotAxis::Z(z),
            _ => RotAxis::General,
        }
    }
}

/// Motion subspace of a joint of kind `kind` about/along `axis` (RBDA Table 4.1).
#[inline(always)]
pub(crate) fn subspace_of(kind: JointType, axis: &Vec3) -> Motion {
    match kind {
        JointType::Revolute => Motion::new(*axis, Vec3::zeros()),
        JointType::Prismatic => Motion::new(Vec3::zeros(), *axis),
    }
}

/// `a . v` for a unit axis `a` of class `rot` (one product for a coordinate axis).
#[inline(always)]
pub(crate) fn axis_dot_with(rot: RotAxis, axis: &Vec3, v: &Vec3) -> f64 {
    match rot {
        RotAxis::X(sg) => sg * v.x,
        RotAxis::Y(sg) => sg * v.y,
        RotAxis::Z(sg) => sg * v.z,
        RotAxis::General => axis.dot(v),
    }
}

/// `a . (u x w)` for a unit axis `a` of class `rot` (one component of the cross product
/// for a coordinate axis).
#[inline(always)]
pub(crate) fn axis_dot_cross_with(rot: RotAxis, axis: &Vec3, u: &Vec3, w: &Vec3) -> f64 {
    match rot {
        RotAxis::X(sg) => sg * (u.y * w.z - u.z * w.y),
        RotAxis::Y(sg) => sg * (u.z * w.x - u.x * w.z),
        RotAxis::Z(sg) => sg * (u.x * w.y - u.y * w.x),
        RotAxis::General => axis.dot(&u.cross(w)),
    }
}

/// `v += a x` for a unit axis `a` of class `rot` (one term for a coordinate axis).
#[inline(always)]
pub(crate) fn add_along_axis_with(rot: RotAxis, axis: &Vec3, v: &mut Vec3, x: f64) {
    match rot {
        RotAxis::X(sg) => v.x += sg * x,
        RotAxis::Y(sg) => v.y += sg * x,
        RotAxis::Z(sg) => v.z += sg * x,
        RotAxis::General => *v += axis * x,
    }
}

/// `S^T f` for the motion subspace of a joint (see [`Model::subspace_dot_force`]).
#[inline(always)]
pub(crate) fn subspace_dot_force_with(
    kind: JointType,
    rot: RotAxis,
    axis: &Vec3,
    f: &Force,
) -> f64 {
    match kind {
        JointType::Revolute => axis_dot_with(rot, axis, &f.n),
        JointType::Prismatic => axis_dot_with(rot, axis, &f.f),
    }
}

/// `I S`: the spatial force of the inertia `inertia` moving along a joint's motion subspace
/// at unit rate, RBDA (2.63) with `v = S`: `(ibar a, a x h)` for a revolute joint, `(h x a,
/// m a)` for a prismatic one, a coordinate axis read straight off the inertia.
#[inline(always)]
pub(crate) fn inertia_times_subspace_with(
    kind: JointType,
    rot: RotAxis,
    axis: &Vec3,
    inertia: &Inertia,
) -> Force {
    let (ib, h) = (&inertia.ibar, &inertia.h);
    match (kind, rot) {
        (JointType::Revolute, RotAxis::X(sg)) => Force {
            n: Vec3::new(ib.m11, ib.m21, ib.m31) * sg,
            f: Vec3::new(0.0, -h.z, h.y) * sg,
        },
        (JointType::Revolute, RotAxis::Y(sg)) => Force {
            n: Vec3::new(ib.m12, ib.m22, ib.m32) * sg,
            f: Vec3::new(h.z, 0.0, -h.x) * sg,
        },
        (JointType::Revolute, RotAxis::Z(sg)) => Force {
            n: Vec3::new(ib.m13, ib.m23, ib.m33) * sg,
            f: Vec3::new(-h.y, h.x, 0.0) * sg,
        },
        _ => inertia.mul_motion(&subspace_of(kind, axis)),
    }
}

/// Position, velocity and effort limits of a joint (infinite when unknown).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Lower position limit [rad or m].
    pub lower: f64,
    /// Upper position limit [rad or m].
    pub upper: f64,
    /// Velocity limit (absolute) [rad/s or m/s].
    pub velocity: f64,
    /// Effort limit (absolute) [N m or N].
    pub effort: f64,
}

impl Limits {
    /// No limits at all.
    pub const NONE: Limits = Limits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        velocity: f64::INFINITY,
        effort: f64::INFINITY,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Self::NONE
    }
}

/// Everything that defines one movable joint and the body it moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// Index of the parent joint (its body), `None` for a joint attached to the fixed base.
    pub parent: Option<usize>,
    /// Revolute or prismatic.
    pub kind: JointType,
    /// Joint axis in the joint frame (normalised by [`Model::new`]).
    pub axis: Vec3,
    /// Pose of the joint frame in the parent body frame at `q = 0`.
    pub placement: Transform,
    /// Inertia of the moved body (with every fixed child merged in), in the joint frame.
    pub inertia: Inertia,
    /// Joint limits.
    pub limits: Limits,
}

/// A fixed-base kinematic tree of `n <= N` movable joints, numbered depth first so that
/// each subtree is a contiguous index range (Pinocchio's `Model`, immutable).
#[derive(Clone, Debug)]
pub struct Model<const N: usize> {
    n: usize,
    parent: [Option<usize>; N],
    kind: [JointType; N],
    axis: [Vec3; N],
    placement: [Transform; N],
    inertia: [Inertia; N],
    limits: [Limits; N],
    armature: [f64; N],
    rot_axis: [RotAxis; N],
    canonical: CanonicalFrames<N>,
    subtree_end: [usize; N],
    chain: bool,
    gravity: Vec3,
}

/// Standard gravity along world -z [m/s^2].
pub const STANDARD_GRAVITY: Vec3 = Vec3::new(0.0, 0.0, -9.81);

impl<const N: usize> Model<N> {
    /// Validates `joints` (depth-first order, parents first) and builds the model with
    /// gravity `gravity` (world frame, e.g. [`STANDARD_GRAVITY`]).
    pub fn new(joints: &[Joint], gravity: Vec3) -> Result<Self, ModelError> {
        let n = joints.len();
        if n == 0 {
            return Err(ModelError::Empty);
        }
        if n > N {
            return Err(ModelError::TooManyJoints {
                count: n,
                capacity: N,
            });
        }
        if !gravity.iter().all(|x| x.is_finite()) {
            return Err(ModelError::NonFinite {
                joint: usize::MAX,
                what: "gravity",
            });
        }
        let mut m = Model {
            n,
            parent: [None; N],
            kind: [JointType::Revolute; N],
            axis: [Vec3::z(); N],
            placement: [Transform::IDENTITY; N],
            inertia: [Inertia::ZERO; N],
            limits: [Limits::NONE; N],
            armature: [0.0; N],
            rot_axis: [RotAxis::General; N],
            canonical: CanonicalFrames::EMPTY,
            subtree_end: [0; N],
            chain: false,
            gravity,
        };
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(ModelError::ParentNotBefore {
                        joint: i,
                        parent: p,
                    });
                }
            }
            let norm = j.axis.norm();
            if !(norm.is_finite() && norm > 1e-12) {
                return Err(ModelError::ZeroAxis { joint: i });
            }
            if !j.placement.is_finite() {
                return Err(ModelError::NonFinite {
                    joint: i,
                    what: "placement",
                });
            }
            // Orthonormal and proper: a reflection (det -1) would flip every cross product.
            if (j.placement.rot.transpose() * j.placement.rot - Mat3::identity())
                .abs()
                .max()
                > 1e-9
                || j.placement.rot.determinant() < 0.0
            {
                return Err(ModelError::NotARotation { joint: i });
            }
            check_inertia(i, &j.inertia)?;
            let l = &j.limits;
            if l.lower.is_nan() || l.upper.is_nan() || l.velocity.is_nan() || l.effort.is_nan() {
                return Err(ModelError::NonFinite {
                    joint: i,
                    what: "limits",
                });
            }
            if l.lower > l.upper || l.velocity <= 0.0 || l.effort <= 0.0 {
                return Err(ModelError::BadLimits { joint: i });
            }
            m.parent[i] = j.parent;
            m.kind[i] = j.kind;
            m.axis[i] = j.axis / norm;
            m.rot_axis[i] = RotAxis::of(&m.axis[i]);
            m.placement[i] = j.placement;
            m.inertia[i] = j.inertia;
            m.limits[i] = j.limits;
            m.subtree_end[i] = i + 1;
        }
        for i in (0..n).rev() {
            if let Some(p) = m.parent[i] {
                m.subtree_end[p] = m.subtree_end[p].max(m.subtree_end[i]);
            }
        }
        m.chain = (0..n).all(|i| m.parent[i] == i.checked_sub(1));
        m.canonical = m.canonical_frames();
        // Depth-first: every index inside i's range must descend from i.
        for i in 0..n {
            for k in i + 1..m.subtree_end[i] {
                if !m.chain_contains(k, i) {
                    return Err(ModelError::NotDepthFirst { joint: k });
                }
            }
        }
        Ok(m)
    }

    fn chain_contains(&self, mut k: usize, i: usize) -> bool {
        loop {
            if k == i {
                return true;
            }
            match self.parent[k] {
                Some(p) => k = p,
                None => return false,
            }
        }
    }

    /// Number of movable joints `n` (degrees of freedom).
    #[inline]
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Parent of joint `i`, `None` at the base (and for `i >= n`).
    #[inline]
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.parent.get(i).copied().flatten()
    }

    /// True for a serial chain: joint `i`'s parent is `i - 1` (joint 0 on the base).
    #[inline]
    pub fn is_chain(&self) -> bool {
        self.chain
    }

    /// Kind of joint `i`.
    #[inline]
    pub fn kind(&self, i: usize) -> JointType {
        self.kind[i]
    }

    /// Unit axis of joint `i` in its joint frame.
    #[inline]
    pub fn axis(&self, i: usize) -> &Vec3 {
        &self.axis[i]
    }

    /// Pose of joint frame `i` in its parent body frame at `q = 0`.
    #[inline]
    pub fn placement(&self, i: usize) -> &Transform {
        &self.placement[i]
    }

    /// Inertia of body `i` in its own frame.
    #[inline]
    pub fn inertia(&self, i: usize) -> &Inertia {
        &self.inertia[i]
    }

    /// Limits of joint `i`.
    #[inline]
    pub fn limits(&self, i: usize) -> &Limits {
        &self.limits[i]
    }

    /// Gravity vector in the world frame (the paper's `g0`).
    #[inline]
    pub fn gravity(&self) -> &Vec3 {
        &self.gravity
    }

    /// One past the last joint of the subtree rooted at `i` (subtree = `i..subtree_end(i)`).
    #[inline]
    pub fn subtree_end(&self, i: usize) -> usize {
        self.subtree_end[i]
    }

    /// True if joint `j` is `i` or one of its ancestors (`j` in the support of `i`).
    #[inline]
    pub fn supports(&self, j: usize, i: usize) -> bool {
        j <= i && i < self.subtree_end[j]
    }

    /// Total mass of all moving bodies \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.inertia[..self.n].iter().map(|b| b.mass).sum()
    }

    /// Motion subspace `S_i` of joint `i` in its joint frame (RBDA Table 4.1).
    #[inline]
    pub fn motion_subspace(&self, i: usize) -> Motion {
        subspace_of(self.kind[i], &self.axis[i])
    }

    /// `a_i . v` for joint `i`'s unit axis `a_i` (one product for a coordinate axis).
    #[inline(always)]
    pub fn axis_dot(&self, i: usize, v: &Vec3) -> f64 {
        axis_dot_with(self.rot_axis[i], &self.axis[i], v)
    }

    /// `v += a_i x` for joint `i`'s unit axis `a_i` (one term for a coordinate axis).
    #[inline(always)]
    pub fn add_along_axis(&self, i: usize, v: &mut Vec3, x: f64) {
        add_along_axis_with(self.rot_axis[i], &self.axis[i], v, x)
    }

    /// `S_i^T f`: the component of the spatial force `f` (in body `i`'s frame) along joint
    /// `i`'s motion subspace, RBDA (2.36), with the coordinate-axis case taken directly.
    #[inline(always)]
    pub fn subspace_dot_force(&self, i: usize, f: &Force) -> f64 {
        subspace_dot_force_with(self.kind[i], self.rot_axis[i], &self.axis[i], f)
    }

    /// Pose of body `i` in its parent body at joint position `q_i`: placement * joint motion.
    #[inline]
    pub fn joint_transform(&self, i: usize, q_i: f64) -> Transform {
        let (s, c) = crate::spatial::sin_cos(q_i);
        self.joint_transform_sc(i, q_i, s, c)
    }

    /// [`Model::joint_transform`] from `q_i` and its sine and cosine.
    #[inline(always)]
    fn joint_transform_sc(&self, i: usize, q_i: f64, s: f64, c: f64) -> Transform {
        let pl = &self.placement[i];
        match self.kind[i] {
            JointType::Revolute => {
                let (r0, r1, r2) = (
                    pl.rot.column(0).into_owned(),
                    pl.rot.column(1).into_owned(),
                    pl.rot.column(2).into_owned(),
                );
                // placement * R(axis, q): for a coordinate axis only two columns mix.
                let rot = match self.rot_axis[i] {
                    RotAxis::X(sg) => {
                        let s = s * sg;
                        Mat3::from_columns(&[r0, r1 * c + r2 * s, r2 * c - r1 * s])
                    }
                    RotAxis::Y(sg) => {
                        let s = s * sg;
                        Mat3::from_columns(&[r0 * c - r2 * s, r1, r0 * s + r2 * c])
                    }
                    RotAxis::Z(sg) => {
                        let s = s * sg;
                        Mat3::from_columns(&[r0 * c + r1 * s, r1 * c - r0 * s, r2])
                    }
                    RotAxis::General => {
                        pl.rot * crate::spatial::transform_rodrigues(&self.axis[i], s, c)
                    }
                };
                Transform::new(rot, pl.trans)
            }
            JointType::Prismatic => {
                Transform::new(pl.rot, pl.trans + pl.rot * (self.axis[i] * q_i))
            }
        }
    }

    /// Every joint transform `liMi(q_i)` into `out` (the sines and cosines in one batch).
    #[inline]
    pub fn joint_transforms(&self, q: &JointVector<N>, out: &mut [Transform; N]) {
        const CHUNK: usize = 8;
        let n = self.n;
        let mut i = 0;
        while i < n {
            let m = (n - i).min(CHUNK);
            let mut s = [0.0; CHUNK];
            let mut c = [0.0; CHUNK];
            crate::spatial::sin_cos_slice(&q.as_slice()[i..i + m], &mut s[..m], &mut c[..m]);
            for k in 0..m {
                out[i + k] = self.joint_transform_sc(i + k, q[i + k], s[k], c[k]);
            }
            i += m;
        }
    }

    /// The joints in canonical body frames (for crba, aba and the fused pass).
    #[inline]
    pub(crate) fn canonical(&self) -> &CanonicalFrames<N> {
        &self.canonical
    }

    fn canonical_frames(&self) -> CanonicalFrames<N> {
        CanonicalFrames::of(
            self.n,
            &self.parent,
            &self.kind,
            &self.axis,
            &self.placement,
            &self.inertia,
        )
    }

    /// A copy of the model with body `i`'s inertia replaced (for payload or model-error studies).
    pub fn with_inertia(&self, i: usize, inertia: Inertia) -> Result<Self, ModelError> {
        if i >= self.n {
            return Err(ModelError::NoSuchJoint {
                joint: i,
                dof: self.n,
            });
        }
        check_inertia(i, &inertia)?;
        let mut m = self.clone();
        m.inertia[i] = inertia;
        m.canonical = m.canonical_frames();
        Ok(m)
    }

    /// Armature of joint `i`: the motor rotor inertia reflected through the gear, `B_i`
    /// of (15), added to `M_ii` (0 unless set by [`Model::with_armature`]).
    #[inline]
    pub fn armature(&self, i: usize) -> f64 {
        self.armature[i]
    }

    /// A copy of the model with joint armatures `b` (>= 0): the rigid-robot model of a
    /// geared arm, `(M(q) + diag(b)) qdd + C qd + g = tau` (the stiff limit of (13)-(15)).
    pub fn with_armature(&self, b: &[f64]) -> Result<Self, ModelError> {
        if b.len() != self.n {
            return Err(ModelError::ArmatureCount {
                count: b.len(),
                dof: self.n,
            });
        }
        let mut m = self.clone();
        for (i, &x) in b.iter().enumerate() {
            if !x.is_finite() {
                return Err(ModelError::NonFinite {
                    joint: i,
                    what: "armature",
                });
            }
            if x < 0.0 {
                return Err(ModelError::NegativeArmature { joint: i });
            }
            m.armature[i] = x;
        }
        Ok(m)
    }

    /// A copy of the model with another gravity vector.
    pub fn with_gravity(&self, gravity: Vec3) -> Result<Self, ModelError> {
        if !gravity.iter().all(|x| x.is_finite()) {
            return Err(ModelError::NonFinite {
                joint: usize::MAX,
                what: "gravity",
            });
        }
        let mut m = self.clone();
        m.gravity = gravity;
        Ok(m)
    }
}

/// Physical validity of a body inertia: finite, `m >= 0`, `I_c` symmetric PSD with the
/// triangle inequality on its principal moments (relative tolerance 1e-9).
fn check_inertia(joint: usize, b: &Inertia) -> Result<(), ModelError> {
    if !b.is_finite() {
        return Err(ModelError::NonFinite {
            joint,
            what: "inertia",
        });
    }
    let ic = b.i_com();
    // `I_c = Ibar - m S(c) S(c)^T` is a difference: its rounding is relative to `Ibar`, not to
    // `I_c` itself, which is zero for a point mass (it used to fail on rounding noise).
    let scale = b.ibar.abs().max().max(f64::MIN_POSITIVE);
    if !ic.iter().all(|x| x.is_finite()) {
        // A centre of mass so far out that `m |c|^2` overflows.
        return Err(ModelError::NonFinite {
            joint,
            what: "inertia",
        });
    }
    if b.mass < 0.0 || (b.mass == 0.0 && (b.ibar.abs().max() > 0.0 || b.h.abs().max() > 0.0)) {
        return Err(ModelError::NonPhysicalMass {
            joint,
            mass: b.mass,
        });
    }
    if b.mass == 0.0 {
        return Ok(());
    }
    if (ic - ic.transpose()).abs().max() > 1e-9 * scale {
        return Err(ModelError::InertiaNotPositive { joint });
    }
    let e = SymmetricEigen::new(ic).eigenvalues;
    let tol = 1e-9 * scale;
    if e.iter().any(|&x| x < -tol) {
        return Err(ModelError::InertiaNotPositive { joint });
    }
    let (a, b2, c) = (e[0], e[1], e[2]);
    if a + b2 < c - tol || a + c < b2 - tol || b2 + c < a - tol {
        return Err(ModelError::TriangleInequality { joint });
    }
    Ok(())
}
