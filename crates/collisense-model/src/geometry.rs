//! Collision geometry kept from the URDF for isolation and simulation.

use std::path::PathBuf;

use collisense_core::spatial::{Transform, Vec3};

/// A URDF collision primitive, in the frame given by its placement.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Box with the given half extents.
    Box {
        /// Half extents along x, y, z \[m\].
        half_extents: Vec3,
    },
    /// Cylinder along the local z axis, centred at the origin.
    Cylinder {
        /// Radius \[m\].
        radius: f64,
        /// Length \[m\].
        length: f64,
    },
    /// Capsule along the local z axis (cylinder of `length` plus two hemispheres).
    Capsule {
        /// Radius \[m\].
        radius: f64,
        /// Length of the cylindrical part \[m\].
        length: f64,
    },
    /// Sphere centred at the origin.
    Sphere {
        /// Radius \[m\].
        radius: f64,
    },
    /// A mesh file (not loaded here).
    Mesh {
        /// The file name as written in the URDF.
        filename: String,
        /// The resolved path, when the file was found.
        path: Option<PathBuf>,
        /// Scale along x, y, z.
        scale: Vec3,
    },
}

/// One `<collision>` element of a link, placed in the frame of the body that carries it.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionShape {
    /// The URDF link it belongs to.
    pub link: String,
    /// The movable body that carries it (`None`: the fixed base).
    pub body: Option<usize>,
    /// Pose of the shape in the body frame.
    pub placement: Transform,
    /// The primitive.
    pub shape: Shape,
}
