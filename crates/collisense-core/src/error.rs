//! Failure as a value: model construction errors and per-sample input errors.

use core::fmt;

/// Why a [`crate::Model`] could not be built. Every variant names the joint (by index in
/// the model's joint order) and what is wrong with it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// No movable joint was given.
    Empty,
    /// More movable joints than the model's capacity `N`.
    TooManyJoints {
        /// Joints given.
        count: usize,
        /// Capacity `N` of `Model<N>`.
        capacity: usize,
    },
    /// `parent` must precede its child (topological order).
    ParentNotBefore {
        /// Joint index.
        joint: usize,
        /// Its parent index.
        parent: usize,
    },
    /// The joints are not in depth-first order (subtrees must be contiguous).
    NotDepthFirst {
        /// First joint that breaks the order.
        joint: usize,
    },
    /// The joint axis is zero or not finite.
    ZeroAxis {
        /// Joint index.
        joint: usize,
    },
    /// A number of the joint placement, inertia, limits or gravity is NaN or infinite.
    NonFinite {
        /// Joint index (`usize::MAX` for the gravity vector).
        joint: usize,
        /// Which quantity.
        what: &'static str,
    },
    /// The placement rotation is not orthonormal, or is a reflection (determinant -1).
    NotARotation {
        /// Joint index.
        joint: usize,
    },
    /// Negative mass, or zero mass with a non-zero rotational inertia.
    NonPhysicalMass {
        /// Joint index.
        joint: usize,
        /// The mass.
        mass: f64,
    },
    /// The rotational inertia about the centre of mass is not symmetric positive semidefinite.
    InertiaNotPositive {
        /// Joint index.
        joint: usize,
    },
    /// The principal moments violate the triangle inequality `I1 + I2 >= I3`.
    TriangleInequality {
        /// Joint index.
        joint: usize,
    },
    /// Lower position limit above the upper one, or non-positive velocity/effort limit.
    BadLimits {
        /// Joint index.
        joint: usize,
    },
    /// A joint index past the model's joints (a builder such as [`crate::Model::with_inertia`]).
    NoSuchJoint {
        /// Joint index asked for.
        joint: usize,
        /// The model's joints.
        dof: usize,
    },
    /// Armatures of the wrong count ([`crate::Model::with_armature`] takes one per joint).
    ArmatureCount {
        /// Values given.
        count: usize,
        /// The model's joints.
        dof: usize,
    },
    /// A negative armature (reflected motor inertia).
    NegativeArmature {
        /// Joint index.
        joint: usize,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ModelError::Empty => write!(f, "the model has no movable joint"),
            ModelError::NoSuchJoint { joint, dof } => {
                write!(f, "no joint {joint}: the model has joints 0..{dof}")
            }
            ModelError::ArmatureCount { count, dof } => {
                write!(f, "{count} armatures for the model's {dof} joints")
            }
            ModelError::NegativeArmature { joint } => {
                write!(f, "joint {joint}: armature must be >= 0")
            }
            ModelError::TooManyJoints { count, capacity } => {
                write!(
                    f,
                    "{count} movable joints exceed the model capacity of {capacity}"
                )
            }
            ModelError::ParentNotBefore { joint, parent } => {
                write!(f, "joint {joint}: parent {parent} does not precede it")
            }
            ModelError::NotDepthFirst { joint } => {
                write!(f, "joint {joint}: joints are not in depth-first order")
            }
            ModelError::ZeroAxis { joint } => {
                write!(f, "joint {joint}: axis is zero or not finite")
            }
            ModelError::NonFinite { joint, what } => {
                if joint == usize::MAX {
                    write!(f, "{what} is not finite")
                } else {
                    write!(f, "joint {joint}: {what} is not finite")
                }
            }
            ModelError::NotARotation { joint } => {
                write!(
                    f,
                    "joint {joint}: placement rotation is not a rotation (orthonormal, determinant +1)"
                )
            }
            ModelError::NonPhysicalMass { joint, mass } => {
                write!(
                    f,
                    "joint {joint}: non-physical mass {mass} (must be > 0, or 0 with zero inertia)"
                )
            }
            ModelError::InertiaNotPositive { joint } => {
                write!(
                    f,
                    "joint {joint}: inertia about the centre of mass is not symmetric positive semidefinite"
                )
            }
            ModelError::TriangleInequality { joint } => {
                write!(
                    f,
                    "joint {joint}: principal moments of inertia violate the triangle inequality"
                )
            }
            ModelError::BadLimits { joint } => write!(f, "joint {joint}: limits are inconsistent"),
        }
    }
}

impl core::error::Error for ModelError {}

/// Why a sample was refused by a monitor or an algorithm that checks its input.
/// The refusing object's state is left exactly as it was.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SampleError {
    /// An input value is NaN or infinite.
    NonFinite {
        /// Which input (`"q"`, `"qd"`, `"tau"`, ...).
        what: &'static str,
        /// Joint index.
        joint: usize,
    },
    /// An input is outside its physical range (joint limits widened by the tolerance).
    OutOfRange {
        /// Which input.
        what: &'static str,
        /// Joint index.
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// The sample time does not advance (dt <= 0) or is not finite.
    BadTime {
        /// The time step that was computed or given.
        dt: f64,
    },
    /// A parameter of the call is invalid (gain <= 0, empty buffer, ...).
    BadParameter {
        /// Which parameter.
        what: &'static str,
    },
    /// The sample's values are finite, but a term the monitor computes from them is not:
    /// values far beyond any physical range, which the range checks let through where a
    /// limit of the model is infinite (a URDF without `effort` or `velocity`).
    Overflow {
        /// Which computed term (`"r"`, `"beta"`, ...).
        what: &'static str,
        /// Joint index (0 for a scalar).
        joint: usize,
    },
}

impl fmt::Display for SampleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            SampleError::NonFinite { what, joint } => write!(f, "{what}[{joint}] is not finite"),
            SampleError::OutOfRange { what, joint, value } => {
                write!(f, "{what}[{joint}] = {value} is out of range")
            }
            SampleError::BadTime { dt } => {
                write!(f, "sample time step {dt} is not positive and finite")
            }
            SampleError::BadParameter { what } => write!(f, "invalid parameter: {what}"),
            SampleError::Overflow { what, joint } => write!(
                f,
                "the sample overflows the monitor's {what}[{joint}]: its values are finite but far beyond any physical range"
            ),
        }
    }
}

impl core::error::Error for SampleError {}
