//! `Model::new` accepts every physical body and refuses what is not one, and the numerical
//! beta estimator leaves its state alone on a sample it refuses.

use collisense_core::dynamics::NumericalBeta;
use collisense_core::spatial::{Inertia, Mat3, Transform, Vec3};
use collisense_core::{Joint, JointType, JointVector, Limits, Model, ModelError, Workspace};

const N: usize = 2;

fn joint(parent: Option<usize>, inertia: Inertia, placement: Transform) -> Joint {
    Joint {
        parent,
        kind: JointType::Revolute,
        axis: Vec3::z(),
        placement,
        inertia,
        limits: Limits::NONE,
    }
}

fn model(b: Inertia, placement: Transform) -> Result<Model<N>, ModelError> {
    let arm = Inertia::from_com(1.0, Vec3::new(0.2, 0.0, 0.0), Mat3::identity() * 0.01);
    Model::new(
        &[
            joint(None, arm, Transform::IDENTITY),
            joint(Some(0), b, placement),
        ],
        Vec3::new(0.0, 0.0, -9.81),
    )
}

fn offset() -> Transform {
    Transform {
        rot: Mat3::identity(),
        trans: Vec3::new(0.4, 0.0, 0.0),
    }
}

/// A point mass (zero inertia about its centre) away from the joint is a body: its
/// `I_c = Ibar - m S(c) S(c)^T` is zero up to the rounding of `Ibar`, which used to be
/// judged against `|I_c|` itself (about 1e-317) and refused about a quarter of them.
#[test]
fn point_masses_anywhere_are_bodies() {
    let mut refused = Vec::new();
    let mut x = 0.123_456_789f64;
    let mut next = || {
        x = (x * 7919.0 + 0.31).fract();
        2.0 * x - 1.0
    };
    for _ in 0..2000 {
        let m = 0.05 + 2.0 * next().abs();
        let c = Vec3::new(next(), next(), next());
        let b = Inertia::from_com(m, c, Mat3::zeros());
        if let Err(e) = model(b, offset()) {
            refused.push((m, c, e));
        }
    }
    assert!(
        refused.is_empty(),
        "{} refused, first {:?}",
        refused.len(),
        refused.first()
    );
}

/// A centre of mass so far out that `m |c|^2` overflows is not finite, and is refused (its
/// NaN `I_c` used to pass every comparison).
#[test]
fn an_overflowing_inertia_is_refused() {
    let b = Inertia {
        mass: 1.0,
        h: Vec3::new(1e200, 0.0, 0.0),
        ibar: Mat3::identity(),
    };
    assert!(
        matches!(
            model(b, offset()),
            Err(ModelError::NonFinite { joint: 1, .. })
        ),
        "{:?}",
        model(b, offset()).err()
    );
}

/// A reflection is orthonormal but not a rotation: it would flip every cross product.
#[test]
fn a_reflected_placement_is_refused() {
    let b = Inertia::from_com(1.0, Vec3::new(0.1, 0.0, 0.0), Mat3::identity() * 0.01);
    let mirror = Transform {
        rot: Mat3::from_diagonal(&Vec3::new(1.0, 1.0, -1.0)),
        trans: Vec3::new(0.4, 0.0, 0.0),
    };
    let e = model(b, mirror).unwrap_err();
    assert!(matches!(e, ModelError::NotARotation { joint: 1 }), "{e:?}");
    assert!(e.to_string().contains("determinant +1"), "{e}");
}

/// A sample `NumericalBeta` refuses (a NaN position, a repeated time) leaves it as it was:
/// the next good sample gives what it gives without the refused one.
#[test]
fn numerical_beta_skips_what_it_refuses() {
    let b = Inertia::from_com(1.0, Vec3::new(0.1, 0.0, 0.0), Mat3::identity() * 0.01);
    let m = model(b, offset()).unwrap();
    let mut ws = Workspace::<N>::new();
    let q = |t: f64| JointVector::<N>::new(0.3 + t, -0.2 + 2.0 * t);
    let qd = JointVector::<N>::new(1.0, 2.0);
    let (mut plain, mut twin) = (NumericalBeta::<N>::new(), NumericalBeta::<N>::new());
    for beta in [&mut plain, &mut twin] {
        assert!(beta.update(&m, &mut ws, &q(0.0), &qd, 1e-3).is_none());
    }
    let nan = JointVector::<N>::new(f64::NAN, 0.0);
    assert!(twin.update(&m, &mut ws, &nan, &qd, 1e-3).is_none());
    assert!(twin.update(&m, &mut ws, &q(0.5), &qd, 0.0).is_none());
    let a = *plain.update(&m, &mut ws, &q(1e-3), &qd, 1e-3).unwrap();
    let b = *twin.update(&m, &mut ws, &q(1e-3), &qd, 1e-3).unwrap();
    assert!(a.iter().all(|x| x.is_finite()));
    assert_eq!(a, b);
}

/// The builders say what is wrong: a joint past the model (it used to read as too many
/// joints for the capacity), a negative armature (it used to read as not finite), and
/// armatures of the wrong count (a short list used to pad with zeros).
#[test]
fn the_builders_name_what_is_wrong() {
    let b = Inertia::from_com(1.0, Vec3::new(0.1, 0.0, 0.0), Mat3::identity() * 0.01);
    let m = model(b, offset()).unwrap();
    let e = m.with_inertia(2, b).unwrap_err();
    assert_eq!(e, ModelError::NoSuchJoint { joint: 2, dof: 2 });
    assert_eq!(e.to_string(), "no joint 2: the model has joints 0..2");
    let e = m.with_armature(&[1.0, -0.5]).unwrap_err();
    assert_eq!(e.to_string(), "joint 1: armature must be >= 0");
    let e = m.with_armature(&[1.0]).unwrap_err();
    assert_eq!(e.to_string(), "1 armatures for the model's 2 joints");
    let e = m.with_armature(&[1.0, f64::NAN]).unwrap_err();
    assert!(matches!(e, ModelError::NonFinite { joint: 1, .. }), "{e:?}");
    assert_eq!(m.with_armature(&[1.0, 0.5]).unwrap().armature(1), 0.5);
}
