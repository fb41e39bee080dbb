//! Shared sample models (Pinocchio's `sample-models`, RBDL's `Fixtures.h`): a planar 2R arm
//! with closed-form dynamics, a 7-dof LWR-like arm and random trees from a seed. Used by the
//! tests and benches of every crate. Enabled by the `fixtures` feature.

use nalgebra::ComplexField;

use crate::error::ModelError;
use crate::model::{Joint, JointType, JointVector, Limits, Model, STANDARD_GRAVITY};
use crate::spatial::{Inertia, Mat3, Transform, Vec3};

/// A small deterministic generator (SplitMix64), so fixtures need no `std`.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// Seeds the generator.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// Next raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform01(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform01()
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform01();
        let u2 = self.uniform01();
        ComplexField::sqrt(-2.0 * ComplexField::ln(u1))
            * ComplexField::cos(core::f64::consts::TAU * u2)
    }

    /// Uniformly distributed unit vector.
    pub fn unit_vector(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.normal(), self.normal(), self.normal());
            let n = v.norm();
            if n > 1e-3 {
                return v / n;
            }
        }
    }

    /// A random rotation matrix.
    pub fn rotation(&mut self) -> Mat3 {
        let axis = self.unit_vector();
        Transform::rotation_about(
            &axis,
            self.uniform(-core::f64::consts::PI, core::f64::consts::PI),
        )
    }

    /// A joint vector with the first `n` entries standard normal.
    pub fn joint_vector<const N: usize>(&mut self, n: usize) -> JointVector<N> {
        let mut v = JointVector::<N>::zeros();
        for i in 0..n.min(N) {
            v[i] = self.normal();
        }
        v
    }

    /// A physically valid random inertia: mass in [0.1, 5] kg, centre of mass within 0.2 m,
    /// principal moments obeying the triangle inequality, random principal axes.
    pub fn inertia(&mut self) -> Inertia {
        let mass = self.uniform(0.1, 5.0);
        let c = Vec3::new(
            self.uniform(-0.2, 0.2),
            self.uniform(-0.2, 0.2),
            self.uniform(-0.2, 0.2),
        );
        let a = self.uniform(0.01, 0.3);
        let b = self.uniform(0.01, 0.3);
        let z = self.uniform((a - b).abs() + 1e-3, a + b);
        let r = self.rotation();
        let i_com = r * Mat3::from_diagonal(&Vec3::new(a, b, z)) * r.transpose();
        Inertia::from_com(mass, c, i_com)
    }
}

fn uniform_rod(mass: f64, length: f64, radius: f64) -> Inertia {
    // Solid cylinder along x from 0 to `length`.
    let ix = 0.5 * mass * radius * radius;
    let iyz = mass * (3.0 * radius * radius + length * length) / 12.0;
    Inertia::from_com(
        mass,
        Vec3::new(0.5 * length, 0.0, 0.0),
        Mat3::from_diagonal(&Vec3::new(ix, iyz, iyz)),
    )
}

/// Planar 2R arm moving in the vertical x-z plane (joints about y), links of 1.0 m along x,
/// uniform rods of 2.0 kg and 1.5 kg (radius 0.03 m); gravity -9.81 z. With
/// `m1 = 2, m2 = 1.5, l1 = 1, lc1 = lc2 = 0.5, I1 = m1 (3 r^2 + l1^2)/12, I2 likewise`:
/// `M11 = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2)`, `M12 = I2 + m2 (lc2^2 + l1 lc2 cos q2)`,
/// `M22 = I2 + m2 lc2^2`; joints about +y rotate x towards -z, so link height is `-l sin q`.
pub fn planar_2r<const N: usize>() -> Result<Model<N>, ModelError> {
    let y = Vec3::y();
    let joints = [
        Joint {
            parent: None,
            kind: JointType::Revolute,
            axis: y,
            placement: Transform::IDENTITY,
            inertia: uniform_rod(2.0, 1.0, 0.03),
            limits: Limits::NONE,
        },
        Joint {
            parent: Some(0),
            kind: JointType::Revolute,
            axis: y,
            placement: Transform::from_translation(Vec3::new(1.0, 0.0, 0.0)),
            inertia: uniform_rod(1.5, 1.0, 0.03),
            limits: Limits::NONE,
        },
    ];
    Model::new(&joints, STANDARD_GRAVITY)
}

/// A 7-dof arm shaped like the KUKA LWR4 (axes z, -y, z, y, z, -y, z; link offsets 0.31,
/// 0.2, 0.2, 0.2, 0.19, 0.078 m; about 15 kg), stretched upright at `q = 0`.
pub fn seven_dof_arm<const N: usize>() -> Result<Model<N>, ModelError> {
    let z = Vec3::z();
    let y = Vec3::y();
    let axes = [z, -y, z, y, z, -y, z];
    let offsets: [f64; 7] = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081];
    let masses = [2.7, 2.7, 2.5, 2.5, 1.7, 1.6, 0.4];
    let mut joints = [Joint {
        parent: None,
        kind: JointType::Revolute,
        axis: z,
        placement: Transform::IDENTITY,
        inertia: Inertia::ZERO,
        limits: Limits::NONE,
    }; 7];
    for i in 0..7 {
        let m = masses[i];
        let l = offsets[(i + 1) % 7].max(0.08);
        let r = 0.06;
        let i_com = Mat3::from_diagonal(&Vec3::new(
            m * (3.0 * r * r + l * l) / 12.0,
            m * (3.0 * r * r + l * l) / 12.0,
            0.5 * m * r * r,
        ));
        joints[i] = Joint {
            parent: if i == 0 { None } else { Some(i - 1) },
            kind: JointType::Revolute,
            axis: axes[i],
            placement: Transform::from_translation(Vec3::new(0.0, 0.0, offsets[i])),
            inertia: Inertia::from_com(m, Vec3::new(0.0, 0.01 * (i as f64 - 3.0), 0.5 * l), i_com),
            limits: Limits {
                lower: -2.96,
                upper: 2.96,
                velocity: 2.0,
                effort: 200.0,
            },
        };
    }
    let n = 7.min(N);
    Model::new(&joints[..n], STANDARD_GRAVITY)
}

/// A random kinematic tree of `n` joints from `seed`: branching (a joint attaches to the
/// previous one with probability 0.6, else to a random earlier one or the base), revolute
/// (80 %) or prismatic joints about random unit axes, random placements and inertias.
/// Joints are renumbered depth first.
pub fn random_tree<const N: usize>(seed: u64, n: usize) -> Result<Model<N>, ModelError> {
    let n = n.clamp(1, N);
    let mut rng = Rng::new(seed);
    let mut raw = [Joint {
        parent: None,
        kind: JointType::Revolute,
        axis: Vec3::z(),
        placement: Transform::IDENTITY,
        inertia: Inertia::ZERO,
        limits: Limits::NONE,
    }; N];
    for i in 0..n {
        let parent = if i == 0 {
            None
        } else if rng.uniform01() < 0.6 {
            Some(i - 1)
        } else {
            let k = (rng.uniform01() * (i as f64 + 1.0)) as usize;
            if k >= i { None } else { Some(k) }
        };
        raw[i] = Joint {
            parent,
            kind: if rng.uniform01() < 0.8 {
                JointType::Revolute
            } else {
                JointType::Prismatic
            },
            // Half the joints as URDFs usually have them: about a coordinate axis, placed
            // by an rpy of multiples of pi/2 (the X/Y/Z joint transforms); the others
            // about any axis under any rotation.
            axis: if rng.uniform01() < 0.5 {
                let k = (rng.uniform01() * 3.0) as usize % 3;
                let sign = if rng.uniform01() < 0.5 { -1.0 } else { 1.0 };
                Vec3::ith(k, sign)
            } else {
                rng.unit_vector()
            },
            placement: Transform::new(
                if rng.uniform01() < 0.5 {
                    let quarter = |r: &mut Rng| ((r.uniform01() * 4.0) as i32 - 1) as f64;
                    let rpy = Vec3::new(quarter(&mut rng), quarter(&mut rng), quarter(&mut rng))
                        * core::f64::consts::FRAC_PI_2;
                    Transform::from_xyz_rpy(Vec3::zeros(), rpy).rot
                } else {
                    rng.rotation()
                },
                {
                    // Offsets as URDFs often have them too: none, or along one axis.
                    let p = Vec3::new(
                        rng.uniform(-0.4, 0.4),
                        rng.uniform(-0.4, 0.4),
                        rng.uniform(-0.4, 0.4),
                    );
                    let pick = rng.uniform01();
                    if pick < 0.1 {
                        Vec3::zeros()
                    } else if pick < 0.4 {
                        let k = (rng.uniform01() * 3.0) as usize % 3;
                        Vec3::ith(k, p[k])
                    } else {
                        p
                    }
                },
            ),
            inertia: rng.inertia(),
            limits: Limits::NONE,
        };
    }
    // Depth-first renumbering (parents are earlier, so an explicit stack over children works).
    let mut order = [0usize; N];
    let mut new_index = [0usize; N];
    let mut stack = [0usize; N];
    let mut count = 0;
    let mut top = 0;
    for r in (0..n).rev() {
        if raw[r].parent.is_none() {
            stack[top] = r;
            top += 1;
        }
    }
    while top > 0 {
        top -= 1;
        let k = stack[top];
        order[count] = k;
        new_index[k] = count;
        count += 1;
        for c in (0..n).rev() {
            if raw[c].parent == Some(k) {
                stack[top] = c;
                top += 1;
            }
        }
    }
    let mut joints = raw;
    for (new, &old) in order[..n].iter().enumerate() {
        let mut j = raw[old];
        j.parent = j.parent.map(|p| new_index[p]);
        joints[new] = j;
    }
    Model::new(&joints[..n], STANDARD_GRAVITY)
}

/// A random serial chain of `n` joints (every parent is the previous joint).
pub fn random_chain<const N: usize>(seed: u64, n: usize) -> Result<Model<N>, ModelError> {
    let n = n.clamp(1, N);
    let mut rng = Rng::new(seed);
    let mut joints = [Joint {
        parent: None,
        kind: JointType::Revolute,
        axis: Vec3::z(),
        placement: Transform::IDENTITY,
        inertia: Inertia::ZERO,
        limits: Limits::NONE,
    }; N];
    for i in 0..n {
        joints[i] = Joint {
            parent: if i == 0 { None } else { Some(i - 1) },
            kind: JointType::Revolute,
            axis: rng.unit_vector(),
            placement: Transform::new(rng.rotation(), Vec3::new(0.0, 0.0, rng.uniform(0.05, 0.3))),
            inertia: rng.inertia(),
            limits: Limits::NONE,
        };
    }
    Model::new(&joints[..n], STANDARD_GRAVITY)
}
