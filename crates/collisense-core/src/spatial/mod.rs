//! Spatial (6-D) vector algebra after Featherstone, *Rigid Body Dynamics Algorithms*
//! (RBDA), Ch. 2: motion and force vectors, Plücker transforms, spatial inertia and
//! the two cross products `crm` (motion x motion) and `crf` (motion x* force).
//!
//! Storage order is Featherstone's: angular part first. Jacobians handed to users put
//! the linear rows first, as the survey's (3); that reordering happens only there.

mod axis_transform;
mod coordinate_rotation;
mod force;
mod inertia;
mod motion;
mod sincos;
mod transform;

pub use axis_transform::AxisTransform;
pub use coordinate_rotation::CoordinateRotation;
pub use force::Force;
pub use inertia::Inertia;
pub use motion::Motion;
pub use sincos::{sin_cos, sin_cos_slice};
pub use transform::Transform;
pub(crate) use transform::rodrigues as transform_rodrigues;

/// 3-vector of f64.
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3x3 matrix of f64.
pub type Mat3 = nalgebra::Matrix3<f64>;
/// 6x6 matrix of f64 (spatial operators, articulated inertias).
pub type Mat6 = nalgebra::Matrix6<f64>;

/// Skew-symmetric matrix `S(a)` with `S(a) b = a x b` (the survey's S(.) in (59)).
#[inline]
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}
