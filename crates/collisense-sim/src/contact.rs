//! Contacts anywhere on the structure: the links' collision shapes (from the URDF) against
//! obstacles (a free head, a hand held by an arm spring, a wall, a payload hanging from a
//! link), with parry3d-f64 for the geometry (contact points, normals, depths) and a compliant
//! normal contact law `f_n = max(0, K delta + D delta_dot)`, a pure force (62) on the robot.

use collisense_core::spatial::{Mat3, Transform, Vec3};
use collisense_core::{JointType, JointVector, Model, Workspace, dynamics};
use collisense_model::{Robot, Shape};
use parry3d_f64::math as pm;
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};

use crate::robot::{ExternalTorque, SimState};

fn to_p(v: &Vec3) -> pm::Vector {
    pm::Vector::new(v.x, v.y, v.z)
}

fn from_p(v: pm::Vector) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

fn pose(x: &Transform) -> pm::Pose {
    let r = &x.rot;
    let m = pm::Mat3::from_cols_array(&[
        r[(0, 0)],
        r[(1, 0)],
        r[(2, 0)],
        r[(0, 1)],
        r[(1, 1)],
        r[(2, 1)],
        r[(0, 2)],
        r[(1, 2)],
        r[(2, 2)],
    ]);
    pm::Pose::from_parts(to_p(&x.trans), pm::Rot3::from_mat3(&m).normalize())
}

/// A collision shape fixed to a robot body.
#[derive(Clone)]
pub struct LinkShape {
    /// The body that carries it.
    pub body: usize,
    /// Pose of the shape in the body frame (parry shapes along their local y are turned).
    pub placement: Transform,
    /// The geometry.
    pub shape: SharedShape,
    /// Radius of a sphere around the shape's origin that holds it (broad phase).
    pub bound: f64,
    /// Per joint that moves the shape, a bound on the distance of its points from that
    /// joint's axis: the lengths of the placements between them plus the shape's offset and
    /// `bound` (a constant while only revolute joints lie between). `None` with a prismatic
    /// joint on the way.
    pub levers: Option<Vec<(usize, f64)>>,
}

/// The lever bounds of [`LinkShape::levers`] for a shape at `placement` on `body`.
fn levers<const N: usize>(
    model: &Model<N>,
    body: usize,
    placement: &Transform,
    bound: f64,
) -> Option<Vec<(usize, f64)>> {
    let mut out = Vec::new();
    let mut reach = placement.trans.norm() + bound;
    let mut j = Some(body);
    while let Some(k) = j {
        if model.kind(k) == JointType::Prismatic {
            return None;
        }
        out.push((k, reach));
        reach += model.placement(k).trans.norm();
        j = model.parent(k);
    }
    Some(out)
}

/// Obstacle dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Fixed in the world (a wall, a table).
    Static,
    /// A free rigid mass (translation only), optionally held by a spring to an anchor point
    /// (a head on a compliant neck, a hand on an arm).
    Free {
        /// Mass \[kg\].
        mass: f64,
        /// Spring anchor, stiffness [N/m] and damping [N s/m] (`None`: unconstrained).
        anchor: Option<(Vec3, f64, f64)>,
        /// Whether gravity acts on it (false for a head or hand held by a body).
        gravity: bool,
    },
    /// A point mass hanging from a point of a robot body on a rope (a spring-damper): the
    /// payload of Fig. 17, swinging.
    Hanging {
        /// Mass \[kg\].
        mass: f64,
        /// Body it hangs from.
        body: usize,
        /// Attachment point in the body frame.
        point: Vec3,
        /// Rope stiffness [N/m] and damping [N s/m].
        stiffness: f64,
        /// Rope damping [N s/m].
        damping: f64,
    },
}

/// An obstacle in the scene.
#[derive(Clone)]
pub struct Obstacle {
    /// Name (for ground truth and logs).
    pub name: String,
    /// Geometry (ignored for a hanging payload).
    pub shape: Option<SharedShape>,
    /// Radius of a sphere around the origin that holds the shape.
    pub bound: f64,
    /// Orientation (world).
    pub rotation: Mat3,
    /// Position of its origin (world).
    pub position: Vec3,
    /// Velocity (world).
    pub velocity: Vec3,
    /// Dynamics.
    pub motion: Motion,
    /// Contact stiffness `K` [N/m] (the head's frontal stiffness, Fig. 9).
    pub stiffness: f64,
    /// Contact damping `D` [N s/m].
    pub damping: f64,
}

impl Obstacle {
    /// The 4.5 kg head with 1e5 N/m frontal stiffness of Fig. 9 (a ball of radius 0.1 m, free,
    /// a pure spring contact as in Fig. 9's model).
    pub fn head(position: Vec3) -> Self {
        Obstacle {
            name: "head".into(),
            shape: Some(SharedShape::new(Ball::new(0.1))),
            bound: 0.1,
            rotation: Mat3::identity(),
            position,
            velocity: Vec3::zeros(),
            motion: Motion::Free {
                mass: 4.5,
                anchor: None,
                gravity: false,
            },
            stiffness: 1e5,
            damping: 0.0,
        }
    }

    /// A hand (ball of radius 0.05 m, 0.6 kg) held at `position` by an arm spring.
    pub fn hand(position: Vec3) -> Self {
        Obstacle {
            name: "hand".into(),
            shape: Some(SharedShape::new(Ball::new(0.05))),
            bound: 0.05,
            rotation: Mat3::identity(),
            position,
            velocity: Vec3::zeros(),
            motion: Motion::Free {
                mass: 0.6,
                anchor: Some((position, 3000.0, 60.0)),
                gravity: false,
            },
            stiffness: 2e4,
            damping: 30.0,
        }
    }

    /// A static box with the given centre, orientation and half extents (a wall, a table).
    pub fn wall(position: Vec3, rotation: Mat3, half_extents: Vec3) -> Self {
        Obstacle {
            name: "wall".into(),
            shape: Some(SharedShape::new(Cuboid::new(to_p(&half_extents)))),
            bound: half_extents.norm(),
            rotation,
            position,
            velocity: Vec3::zeros(),
            motion: Motion::Static,
            stiffness: 5e4,
            damping: 100.0,
        }
    }

    /// A payload of `mass` hanging from `point` of `body` on a stiff rope.
    pub fn hanging_payload(mass: f64, body: usize, point: Vec3, start: Vec3) -> Self {
        Obstacle {
            name: "payload".into(),
            shape: None,
            bound: 0.0,
            rotation: Mat3::identity(),
            position: start,
            velocity: Vec3::zeros(),
            motion: Motion::Hanging {
                mass,
                body,
                point,
                stiffness: 2e4,
                damping: 80.0,
            },
            stiffness: 0.0,
            damping: 0.0,
        }
    }
}

/// One active contact (or attachment) and the force it puts on the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactInfo {
    /// Obstacle index.
    pub obstacle: usize,
    /// Robot body.
    pub body: usize,
    /// Application point on the robot (world).
    pub point: Vec3,
    /// The same point in the body frame.
    pub point_local: Vec3,
    /// Force on the robot (world) \[N\].
    pub force: Vec3,
    /// Penetration depth \[m\] (0 for attachments).
    pub depth: f64,
}

/// The link shapes and obstacles of a scene, with the contact forces of the last evaluation.
#[derive(Clone)]
pub struct ContactWorld {
    /// Link collision shapes.
    pub links: Vec<LinkShape>,
    /// Obstacles and their states.
    pub obstacles: Vec<Obstacle>,
    /// Contacts found at the last evaluation.
    pub contacts: Vec<ContactInfo>,
    forces_on_obstacles: Vec<Vec3>,
    gravity: Vec3,
    /// From the last evaluation: how long no contact can begin ([`ContactWorld::free_time`]).
    free_time: f64,
}

/// The gap every link shape and obstacle must keep beyond the motion bound for
/// [`ContactWorld::free_time`] to vouch for contact-free motion \[m\].
pub const FREE_MARGIN: f64 = 5e-3;

fn shape_of(s: &Shape) -> Option<(SharedShape, f64, Transform)> {
    // parry's cylinders and capsules lie along y, URDF's along z: turn them.
    let z_to_y = Transform::new(
        Transform::rotation_about(&Vec3::x(), core::f64::consts::FRAC_PI_2),
        Vec3::zeros(),
    );
    match *s {
        Shape::Sphere { radius } => Some((
            SharedShape::new(Ball::new(radius)),
            radius,
            Transform::IDENTITY,
        )),
        Shape::Box { half_extents } => Some((
            SharedShape::new(Cuboid::new(to_p(&half_extents))),
            half_extents.norm(),
            Transform::IDENTITY,
        )),
        Shape::Cylinder { radius, length } => Some((
            SharedShape::new(Capsule::new_y(0.5 * length, radius)),
            0.5 * length + radius,
            z_to_y,
        )),
        Shape::Capsule { radius, length } => Some((
            SharedShape::new(Capsule::new_y(0.5 * length, radius)),
            0.5 * length + radius,
            z_to_y,
        )),
        Shape::Mesh { .. } => None,
    }
}

impl ContactWorld {
    /// The collision primitives of `robot` (cylinders as capsules, meshes skipped) and no
    /// obstacle yet.
    pub fn new<const N: usize>(robot: &Robot<N>) -> Self {
        let links = robot
            .collisions
            .iter()
            .filter_map(|c| {
                let body = c.body?;
                let (shape, bound, turn) = shape_of(&c.shape)?;
                let placement = c.placement * turn;
                Some(LinkShape {
                    body,
                    placement,
                    shape,
                    bound,
                    levers: levers(&robot.model, body, &placement, bound),
                })
            })
            .collect();
        ContactWorld {
            links,
            obstacles: Vec::new(),
            contacts: Vec::new(),
            forces_on_obstacles: Vec::new(),
            gravity: *robot.model.gravity(),
            free_time: 0.0,
        }
    }

    /// Adds an obstacle, returning its index.
    pub fn add(&mut self, o: Obstacle) -> usize {
        self.obstacles.push(o);
        self.forces_on_obstacles.push(Vec3::zeros());
        self.obstacles.len() - 1
    }

    /// Unused cylinder shape constructor kept for completeness of the primitive set.
    pub fn cylinder(half_height: f64, radius: f64) -> SharedShape {
        SharedShape::new(Cylinder::new(half_height, radius))
    }

    /// How long after the last [`ContactWorld::evaluate`] no contact can begin, if every
    /// point keeps within twice the speed it had then: the smallest gap between a link shape
    /// and an obstacle (their bounding spheres', or the shapes' own distance where the spheres
    /// come within the margin), less [`FREE_MARGIN`], over twice the bound on
    /// their closing speed. A point of a shape moves at most `sum_j |qd_j| L_j` over the joints
    /// `j` that carry it, `L_j` a bound on its distance from joint `j`'s axis (each joint turns
    /// it about an axis through the origin `o_j` of its body): the constant
    /// [`LinkShape::levers`], or `|c - o_j| + r` for the sphere of centre `c` and radius `r`
    /// with a prismatic joint on the way; an obstacle moves at its speed. Zero while a shape is
    /// within the margin of an obstacle, a payload hangs on a rope (its force acts at every
    /// instant) or the speeds are not finite; infinite with no obstacle. Closing the margin alone
    /// within 1 ms would take 1e4 m/s^2, so a caller that re-evaluates at least once per
    /// millisecond (the scenario runner does, at any sample rate) misses no contact.
    pub fn free_time(&self) -> f64 {
        self.free_time
    }

    /// The bound of [`ContactWorld::free_time`] at the poses `poses` and joint speeds `qd`.
    fn contact_free_time<const N: usize>(
        &self,
        model: &Model<N>,
        poses: &[Transform; N],
        qd: &JointVector<N>,
    ) -> f64 {
        let mut free = f64::INFINITY;
        let n = model.dof();
        for o in &self.obstacles {
            let Some(shape) = o
                .shape
                .as_ref()
                .filter(|_| !matches!(o.motion, Motion::Hanging { .. }))
            else {
                return 0.0;
            };
            let obstacle_pose = pose(&Transform::new(o.rotation, o.position));
            for l in &self.links {
                let c = poses[l.body] * l.placement;
                let mut gap = (c.trans - o.position).norm() - l.bound - o.bound;
                if gap <= FREE_MARGIN {
                    // The spheres are near: the distance between the shapes themselves.
                    gap = query::distance(
                        &pose(&c),
                        l.shape.as_ref(),
                        &obstacle_pose,
                        shape.as_ref(),
                    )
                    .map_or(0.0, |d| d.distance);
                }
                let gap = gap - FREE_MARGIN;
                if gap <= 0.0 {
                    return 0.0;
                }
                let mut speed = o.velocity.norm();
                match &l.levers {
                    Some(levers) => {
                        for &(j, lever) in levers {
                            speed += qd[j].abs() * lever;
                        }
                    }
                    None => {
                        for (j, pose) in poses.iter().enumerate().take(n) {
                            let lever = match model.kind(j) {
                                JointType::Revolute => (c.trans - pose.trans).norm() + l.bound,
                                JointType::Prismatic => 1.0,
                            };
                            speed += qd[j].abs() * lever;
                        }
                    }
                }
                if !speed.is_finite() {
                    return 0.0;
                }
                free = free.min(gap / (2.0 * speed));
            }
        }
        free
    }

    /// Contact forces at robot state `x` with the obstacles where they are now: fills
    /// `contacts` and returns `tau_ext = sum_c J_c^T f_c` (6).
    pub fn evaluate<const N: usize>(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        x: &SimState<N>,
    ) -> JointVector<N> {
        self.contacts.clear();
        let mut tau = JointVector::<N>::zeros();
        if self.obstacles.is_empty() {
            self.free_time = f64::INFINITY;
            return tau;
        }
        for f in &mut self.forces_on_obstacles {
            *f = Vec3::zeros();
        }
        dynamics::forward_kinematics(model, ws, &x.q);
        let poses = *ws.body_poses();
        self.free_time = self.contact_free_time(model, &poses, &x.qd);
        for (k, o) in self.obstacles.iter().enumerate() {
            match o.motion {
                Motion::Hanging {
                    body,
                    point,
                    stiffness,
                    damping,
                    ..
                } => {
                    let xa = poses[body].act_point(&point);
                    let Ok(j) = dynamics::jacobian_from_poses(model, ws, body, &point) else {
                        continue;
                    };
                    let j = *j;
                    let twist = j * x.qd;
                    let va = Vec3::new(twist[0], twist[1], twist[2]);
                    // Rope: tension only.
                    let d = o.position - xa;
                    let f_rope = d * stiffness + (o.velocity - va) * damping;
                    let f = if d.norm() > 0.0 && f_rope.dot(&d) > 0.0 {
                        f_rope
                    } else {
                        Vec3::zeros()
                    };
                    for c in 0..model.dof() {
                        tau[c] += j[(0, c)] * f.x + j[(1, c)] * f.y + j[(2, c)] * f.z;
                    }
                    self.contacts.push(ContactInfo {
                        obstacle: k,
                        body,
                        point: xa,
                        point_local: point,
                        force: f,
                        depth: 0.0,
                    });
                    self.forces_on_obstacles[k] -= f;
                }
                _ => {
                    let Some(shape) = &o.shape else { continue };
                    let obstacle_pose = pose(&Transform::new(o.rotation, o.position));
                    for l in &self.links {
                        let body_pose = poses[l.body];
                        let xl = body_pose * l.placement;
                        if (xl.trans - o.position).norm() > l.bound + o.bound {
                            continue;
                        }
                        let Ok(Some(c)) = query::contact(
                            &pose(&xl),
                            l.shape.as_ref(),
                            &obstacle_pose,
                            shape.as_ref(),
                            0.0,
                        ) else {
                            continue;
                        };
                        if c.dist >= 0.0 {
                            continue;
                        }
                        let depth = -c.dist;
                        let n = from_p(c.normal1);
                        let p_world = (from_p(c.point1) + from_p(c.point2)) * 0.5;
                        let p_local = body_pose.inv_act_point(&p_world);
                        let Ok(j) = dynamics::jacobian_from_poses(model, ws, l.body, &p_local)
                        else {
                            continue;
                        };
                        let j = *j;
                        let twist = j * x.qd;
                        let v = Vec3::new(twist[0], twist[1], twist[2]);
                        let depth_rate = (v - o.velocity).dot(&n);
                        let fn_ = (o.stiffness * depth + o.damping * depth_rate).max(0.0);
                        let f = -n * fn_;
                        for c in 0..model.dof() {
                            tau[c] += j[(0, c)] * f.x + j[(1, c)] * f.y + j[(2, c)] * f.z;
                        }
                        self.contacts.push(ContactInfo {
                            obstacle: k,
                            body: l.body,
                            point: p_world,
                            point_local: p_local,
                            force: f,
                            depth,
                        });
                        self.forces_on_obstacles[k] -= f;
                    }
                }
            }
        }
        tau
    }

    /// No contact, as [`ContactWorld::evaluate`] would find while [`ContactWorld::free_time`]
    /// vouches for it, at the cost of clearing the last evaluation's forces only.
    pub fn clear(&mut self) {
        self.contacts.clear();
        for f in &mut self.forces_on_obstacles {
            *f = Vec3::zeros();
        }
    }

    /// Advances the obstacles by `dt` (semi-implicit Euler) under the reaction forces of the
    /// last evaluation, their springs and gravity.
    pub fn advance(&mut self, dt: f64) {
        for (o, f) in self.obstacles.iter_mut().zip(&self.forces_on_obstacles) {
            let (mass, extra) = match o.motion {
                Motion::Static => continue,
                Motion::Free {
                    mass,
                    anchor,
                    gravity,
                } => {
                    let mut extra = if gravity {
                        self.gravity * mass
                    } else {
                        Vec3::zeros()
                    };
                    if let Some((a, k, d)) = anchor {
                        extra += (a - o.position) * k - o.velocity * d;
                    }
                    (mass, extra)
                }
                Motion::Hanging { mass, .. } => (mass, self.gravity * mass),
            };
            o.velocity += (f + extra) / mass * dt;
            o.position += o.velocity * dt;
        }
    }

    /// The total external wrench on each body from the last evaluation: `(body, point_world,
    /// force)` per contact.
    pub fn ground_truth(&self) -> &[ContactInfo] {
        &self.contacts
    }
}

/// A [`ContactWorld`] plus scripted point forces as the external torque of the simulator
/// (evaluated at every RK4 stage with the obstacles held).
impl<const N: usize> ExternalTorque<N> for ContactWorld {
    fn tau_ext(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        _t: f64,
        x: &SimState<N>,
    ) -> JointVector<N> {
        self.evaluate(model, ws, x)
    }
}
