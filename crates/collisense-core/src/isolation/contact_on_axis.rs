use nalgebra::{ComplexField, Matrix2, Matrix3x2};

use super::LineOfAction;
use crate::spatial::Vec3;

/// The contact point on a known axis of a link (75)-(77): where the line of action of the
/// contact force comes closest to the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisContact {
    /// `lambda*` of (76): the point of the line of action is `r_d + lambda* f^` (`f^` the
    /// line's unit direction).
    pub lambda: f64,
    /// `nu*` of (76): the contact point is `nu* e` from the axis' origin (`e` the unit axis),
    /// the survey's distance `x_6,c` from the joint axis in Fig. 19.
    pub nu: f64,
    /// The estimation error (77): `|r_d + lambda* f^ - nu* e|`, the distance between the
    /// line of action and the axis at their closest points.
    pub error: f64,
}

/// Parallel within this, `1 - (f^ . e)^2`, the line of action meets the axis nowhere in
/// particular.
const MIN_SIN2: f64 = 1e-12;

/// The contact point on the axis `nu e` through the origin the wrench was taken about (the
/// link frame's origin for [`super::wrench_at_link`]): the least-squares `(lambda*, nu*)` of
/// `r_d + lambda f^ = nu e` (75) from its 2 x 2 normal equations (76), and the error (77). `axis` need
/// not be of unit length. `None` when the line is parallel to the axis, the axis is zero, or
/// an input is not finite.
pub fn contact_on_axis(line: &LineOfAction, axis: &Vec3) -> Option<AxisContact> {
    let n2 = axis.norm_squared();
    let finite = line
        .point
        .iter()
        .chain(line.direction.iter())
        .all(|x| x.is_finite());
    if !(finite && n2 > 0.0 && n2.is_finite()) {
        return None;
    }
    let e = if (n2 - 1.0).abs() > 1e-12 {
        axis / ComplexField::sqrt(n2)
    } else {
        *axis
    };
    let c = line.direction.dot(&e);
    if !(1.0 - c * c > MIN_SIN2) {
        return None;
    }
    let a = Matrix3x2::from_columns(&[line.direction, -e]);
    let ata: Matrix2<f64> = a.transpose() * a;
    let sol = ata.try_inverse()? * a.transpose() * (-line.point);
    let (lambda, nu) = (sol[0], sol[1]);
    let error = (line.point + line.direction * lambda - e * nu).norm();
    Some(AxisContact { lambda, nu, error })
}
