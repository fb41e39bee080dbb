//! collisense-model: robots from URDF (through urdf-rs) plus a robot profile (TOML beside
//! the URDF) into a [`collisense_core::Model`], keeping names, link frames and collision
//! geometry for isolation and simulation.
//!
//! ```no_run
//! let robot = collisense_model::Robot::<64>::from_urdf("assets/robots/panda.urdf", None)?;
//! assert_eq!(robot.model.dof(), 7);
//! # Ok::<(), collisense_model::LoadError>(())
//! ```

mod error;
mod geometry;
pub mod monitors;
mod profile;
mod urdf;

use std::path::{Path, PathBuf};

use collisense_core::Model;
use collisense_core::isolation::{LinkSurface, Surface};
use collisense_core::spatial::{Inertia, Transform, Vec3};

pub use error::LoadError;
pub use geometry::{CollisionShape, Shape};
pub use profile::{Friction, JointProfile, Profile, Sensors};
pub use urdf::robot_from_urdf_str;

/// A URDF link as a frame on a movable body.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFrame {
    /// The URDF link name.
    pub name: String,
    /// The movable body it belongs to (`None`: the fixed base).
    pub body: Option<usize>,
    /// Pose of the link frame in the body frame.
    pub placement: Transform,
}

/// A robot: the core model plus what the files said about names, frames, geometry and
/// the profile.
#[derive(Clone, Debug)]
pub struct Robot<const N: usize> {
    /// The `<robot name>`.
    pub name: String,
    /// The dynamics model (gravity from the profile when it sets one).
    pub model: Model<N>,
    /// Movable joint names in model order.
    pub joint_names: Vec<String>,
    /// The URDF link that each movable joint moves (the body's own frame), model order.
    pub body_links: Vec<String>,
    /// Every URDF link, in depth-first order.
    pub links: Vec<LinkFrame>,
    /// Every `<collision>` element, placed in its body frame.
    pub collisions: Vec<CollisionShape>,
    /// Mass carried by the fixed base (not part of the dynamics).
    pub base_inertia: Inertia,
    /// Each movable joint's URDF `<dynamics friction damping>` as link-side Coulomb and
    /// viscous friction (zero without one), model order. The friction of
    /// [`Robot::profile_or_rigid`] when no profile is loaded, and of a profile's joint that
    /// sets no `link_friction` (one that does replaces it).
    pub urdf_friction: Vec<Friction>,
    /// The robot profile, if one was loaded.
    pub profile: Option<Profile>,
}

impl<const N: usize> Robot<N> {
    /// Loads a URDF file and, optionally, a profile TOML for it.
    pub fn from_urdf(urdf: impl AsRef<Path>, profile: Option<&Path>) -> Result<Self, LoadError> {
        let path = urdf.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| LoadError::new(&file, None, "", format!("cannot read: {e}")))?;
        let mut robot = robot_from_urdf_str::<N>(&text, &file, path.parent())?;
        if let Some(p) = profile {
            let prof = Profile::from_file(p, &robot.joint_names)?;
            robot.apply_profile(prof, &p.display().to_string())?;
        }
        Ok(robot)
    }

    /// The conventional profile path beside a URDF: `name.urdf` -> `name.profile.toml`.
    pub fn profile_path_for(urdf: &Path) -> PathBuf {
        urdf.with_extension("profile.toml")
    }

    /// Attaches a validated profile (its gravity, if any, replaces the model's).
    pub fn apply_profile(&mut self, profile: Profile, file: &str) -> Result<(), LoadError> {
        if profile.joints.len() != self.model.dof() {
            return Err(LoadError::new(
                file,
                None,
                "",
                "profile does not match the robot's joints",
            ));
        }
        // A torque limit the profile leaves unknown (0) is the URDF's effort limit, if any, and
        // a link friction it does not set is the URDF's `<dynamics>`.
        let mut profile = profile;
        for (i, j) in profile.joints.iter_mut().enumerate() {
            let effort = self.model.limits(i).effort;
            if j.torque_limit == 0.0 && effort.is_finite() {
                j.torque_limit = effort;
            }
            if j.link_friction_unset {
                if let Some(f) = self.urdf_friction.get(i) {
                    j.link_friction = *f;
                }
            }
        }
        if let Some(g) = profile.gravity {
            self.model = self
                .model
                .with_gravity(Vec3::from(g))
                .map_err(|e| LoadError::new(file, None, "gravity", e.to_string()))?;
        }
        // A rigid geared robot's model carries the reflected motor inertia B as armature,
        // `(M(q) + B) qdd + C qd + g = tau` (the stiff limit of (13)-(15)), as the simulator's
        // does; a flexible one's B is the motor side's, apart from M(q).
        // A profile applied over another replaces its armature.
        let rigid = profile.joints.iter().all(|j| j.stiffness == 0.0);
        let b: Vec<f64> = profile
            .joints
            .iter()
            .map(|j| if rigid { j.motor_inertia } else { 0.0 })
            .collect();
        let n = self.model.dof();
        if b.iter().any(|&b| b != 0.0) || (0..n).any(|i| self.model.armature(i) != 0.0) {
            self.model = self
                .model
                .with_armature(&b)
                .map_err(|e| LoadError::new(file, None, "motor_inertia", e.to_string()))?;
        }
        self.profile = Some(profile);
        Ok(())
    }

    /// Index of the movable joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }

    /// The frame of the URDF link named `name`.
    pub fn link(&self, name: &str) -> Option<&LinkFrame> {
        self.links.iter().find(|l| l.name == name)
    }

    /// The URDF links on moving bodies whose `<collision>` elements are all meshes: the
    /// simulator's contacts and the isolation surfaces use primitives only (box, cylinder,
    /// sphere, capsule), so nothing can touch these links.
    pub fn mesh_only_links(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in &self.collisions {
            let on_body = c.body.is_some();
            let all_mesh = self
                .collisions
                .iter()
                .filter(|d| d.link == c.link)
                .all(|d| matches!(d.shape, Shape::Mesh { .. }));
            if on_body && all_mesh && !out.contains(&c.link) {
                out.push(c.link.clone());
            }
        }
        out
    }

    /// The collision primitives of the movable bodies as isolation surfaces (body frame),
    /// for the push/pull candidates of Fig. 5. Meshes are skipped; with
    /// `cylinders_as_capsules` a URDF cylinder becomes the capsule of the same axis, length
    /// and radius (rounded ends, as link hulls usually are).
    pub fn link_surfaces(&self, cylinders_as_capsules: bool) -> Vec<LinkSurface> {
        let mut out = Vec::new();
        for c in &self.collisions {
            let Some(body) = c.body else { continue };
            let x = &c.placement;
            let surface = match c.shape {
                Shape::Sphere { radius } => Surface::Sphere {
                    center: x.trans,
                    radius,
                },
                Shape::Box { half_extents } => Surface::Box {
                    pose: *x,
                    half_extents,
                },
                Shape::Cylinder { radius, length } | Shape::Capsule { radius, length }
                    if cylinders_as_capsules || matches!(c.shape, Shape::Capsule { .. }) =>
                {
                    let half = x.rot * Vec3::new(0.0, 0.0, 0.5 * length);
                    Surface::Capsule {
                        a: x.trans - half,
                        b: x.trans + half,
                        radius,
                    }
                }
                Shape::Cylinder { radius, length } => Surface::Cylinder {
                    center: x.trans,
                    axis: x.rot * Vec3::z(),
                    half_length: 0.5 * length,
                    radius,
                },
                Shape::Capsule { .. } | Shape::Mesh { .. } => continue,
            };
            out.push(LinkSurface { body, surface });
        }
        out
    }

    /// The profile, or when none was loaded a rigid one from what the URDF says: each joint's
    /// effort limit as its `torque_limit` and its `<dynamics>` as link-side friction
    /// ([`Robot::urdf_friction`]); everything else zero.
    pub fn profile_or_rigid(&self) -> Profile {
        self.profile.clone().unwrap_or_else(|| {
            let mut p = Profile::rigid(self.model.dof());
            for (i, j) in p.joints.iter_mut().enumerate() {
                let effort = self.model.limits(i).effort;
                if effort.is_finite() {
                    j.torque_limit = effort;
                }
                if let Some(f) = self.urdf_friction.get(i) {
                    j.link_friction = *f;
                }
            }
            p
        })
    }
}
