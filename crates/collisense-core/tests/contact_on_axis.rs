//! The contact point on a known axis (75)-(77): a force through a point of the axis is found
//! there with no error; a force whose line passes the axis at a distance gives that distance
//! as the error (77) and the foot of the common perpendicular as the point; a line parallel
//! to the axis, a zero axis and non-finite input give None.

use collisense_core::isolation::{contact_on_axis, line_of_action};
use collisense_core::spatial::Vec3;

#[test]
fn a_force_through_the_axis_is_found_where_it_acts() {
    for (x, f) in [
        (0.187, Vec3::new(0.0, 0.0, -9.81)),
        (0.437, Vec3::new(3.0, -2.0, 5.0)),
        (-0.2, Vec3::new(0.0, 7.0, 0.1)),
    ] {
        let p = Vec3::new(x, 0.0, 0.0);
        let line = line_of_action(&f, &p.cross(&f)).unwrap();
        let c = contact_on_axis(&line, &Vec3::x()).unwrap();
        assert!((c.nu - x).abs() < 1e-12, "{} against {x}", c.nu);
        assert!(c.error < 1e-12, "{}", c.error);
        // the point of the line at lambda* is the contact point
        let on_line = line.point + line.direction * c.lambda;
        assert!((on_line - p).norm() < 1e-12);
    }
}

#[test]
fn a_line_that_misses_the_axis_gives_its_distance_as_the_error() {
    // The force acts along y through (0.3, 0, 0.02): 2 cm from the x axis, closest at x = 0.3.
    let p = Vec3::new(0.3, 0.0, 0.02);
    let f = Vec3::new(0.0, 4.0, 0.0);
    let line = line_of_action(&f, &p.cross(&f)).unwrap();
    // the axis need not be of unit length
    let c = contact_on_axis(&line, &Vec3::new(2.0, 0.0, 0.0)).unwrap();
    assert!((c.nu - 0.3).abs() < 1e-12, "{}", c.nu);
    assert!((c.error - 0.02).abs() < 1e-12, "{}", c.error);
    // an oblique axis: the distance is that between the skew lines
    let axis = Vec3::new(1.0, 1.0, 0.0);
    let c = contact_on_axis(&line, &axis).unwrap();
    let n = f.cross(&axis).normalize();
    assert!((c.error - p.dot(&n).abs()).abs() < 1e-12, "{}", c.error);
}

#[test]
fn no_point_without_a_crossing() {
    let f = Vec3::new(5.0, 0.0, 0.0);
    let p = Vec3::new(0.0, 0.1, 0.0);
    let line = line_of_action(&f, &p.cross(&f)).unwrap();
    assert_eq!(contact_on_axis(&line, &Vec3::x()), None, "parallel");
    assert_eq!(contact_on_axis(&line, &Vec3::zeros()), None, "zero axis");
    assert_eq!(
        contact_on_axis(&line, &Vec3::new(f64::NAN, 0.0, 1.0)),
        None,
        "NaN axis"
    );
    let mut bad = line;
    bad.point.x = f64::INFINITY;
    assert_eq!(contact_on_axis(&bad, &Vec3::z()), None, "infinite line");
}
