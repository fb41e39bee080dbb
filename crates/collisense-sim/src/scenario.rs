//! Scenarios: one TOML file describes a whole experiment (robot, controller, trajectory,
//! sensor effects, obstacles, scripted loads, monitors, reaction); [`Runner`] plays it,
//! streaming every sample with its ground truth and monitor outputs. Unknown keys are
//! refused with an error that names them.

use std::path::{Path, PathBuf};

use collisense_core::isolation::LinkSurface;
use collisense_core::spatial::{Mat3, Vec3};
use collisense_core::{JointState, JointType, JointVector, Model, Workspace, dynamics};
use collisense_model::monitors::{Monitor, MonitorConfig, MonitorOutput};
use collisense_model::{LoadError, Robot};
use serde::Deserialize;

use crate::contact::{ContactInfo, ContactWorld, Obstacle};
use crate::controller::{
    CartesianImpedance, ComputedTorque, Controller, Desired, JointImpedance, PdGravity,
};
use crate::friction::FrictionModel;
use crate::robot::{ExternalTorque, JointParams, SimState, Simulator};
use crate::sensors::{Effects, SensorChain};
use crate::trajectory::{Quintic, Sinusoid, Trajectory, Waypoints, WaypointsError};

/// `[controller]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `pd_gravity`, `joint_impedance`, `computed_torque` or `cartesian_impedance`.
    pub kind: String,
    /// Bandwidth for inertia-scaled gains [rad/s] (when `kp`/`kd` are not given): `K_p =
    /// (M_ii(q0) + B_i) omega^2` and `K_d = 2 zeta omega (M_ii(q0) + B_i)`. With joint torque
    /// feedback `s` the motor inertia appears as `B_i / s`, so the joint loops are faster
    /// than `omega` (1.75-2x on the LWR with `s = 4`).
    #[serde(default = "default_omega")]
    pub omega: f64,
    /// Damping ratio for inertia-scaled gains.
    #[serde(default = "default_zeta")]
    pub zeta: f64,
    /// Explicit proportional gains [N m/rad; for `computed_torque`, 1/s^2 on the error].
    pub kp: Option<Vec<f64>>,
    /// Explicit derivative gains [N m s/rad; for `computed_torque`, 1/s].
    pub kd: Option<Vec<f64>>,
    /// Cartesian impedance: the controlled link.
    pub link: Option<String>,
    /// Cartesian impedance: translational stiffness [N/m].
    pub stiffness: Option<[f64; 3]>,
    /// Cartesian impedance: translational damping [N s/m]; default `2 zeta sqrt(K_i
    /// Lambda_ii(q0))` per axis on the Cartesian inertia `Lambda = (J M^-1 J^T)^-1` at `q0`,
    /// capped where the sampled loop would go unstable at `q0` (near a singularity); an axis
    /// that cannot move at `q0` takes the least of the others. Fixed for the run.
    pub damping: Option<[f64; 3]>,
    /// Cartesian impedance: rotational stiffness and damping; default stiffness 100 N m/rad
    /// and damping `2 zeta sqrt(K_r max_i Lambda_ii)` over the rotational axes, capped as
    /// `damping` for the lightest of them.
    pub rotational: Option<[f64; 2]>,
    /// Cartesian impedance: joint damping `-D qd` added to the task torque (on every joint: it
    /// also damps the Cartesian motion, it is not projected into the null space).
    #[serde(default)]
    pub null_damping: f64,
    /// Flexible joints, `pd_gravity`, `joint_impedance` and `cartesian_impedance`: joint
    /// torque feedback ratio `s` (>= 1; 1 = none).
    #[serde(default = "one")]
    pub torque_feedback: f64,
    /// Flexible joints, `pd_gravity`, `joint_impedance` and `cartesian_impedance`: joint
    /// torque rate damping `D_s` \[s\].
    #[serde(default)]
    pub torque_damping: f64,
}

fn one() -> f64 {
    1.0
}

fn default_omega() -> f64 {
    40.0
}
fn default_zeta() -> f64 {
    0.8
}

/// `[trajectory]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// `hold`, `quintic`, `sinusoid`, `waypoints` or `cartesian` (for the Cartesian impedance).
    #[serde(default = "default_traj")]
    pub kind: String,
    /// Quintic: goal.
    pub q1: Option<Vec<f64>>,
    /// Quintic: start time.
    #[serde(default)]
    pub t0: f64,
    /// Quintic: duration.
    pub duration: Option<f64>,
    /// Sinusoid: amplitudes.
    pub amplitude: Option<Vec<f64>>,
    /// Sinusoid: angular frequencies.
    pub omega: Option<Vec<f64>>,
    /// Sinusoid: phases.
    pub phase: Option<Vec<f64>>,
    /// Waypoints `[t, q_1, ..., q_n]`; cartesian: segments `[t_start, t_end, dx, dy, dz]`.
    pub points: Option<Vec<Vec<f64>>>,
    /// Waypoints: blend time \[s\] of the velocity steps between straight segments, at most the
    /// shortest segment; 0 (default) joins the points by rest-to-rest quintics.
    #[serde(default)]
    pub blend: f64,
}

fn default_traj() -> String {
    "hold".into()
}

impl Default for TrajectorySpec {
    fn default() -> Self {
        TrajectorySpec {
            kind: default_traj(),
            q1: None,
            t0: 0.0,
            duration: None,
            amplitude: None,
            omega: None,
            phase: None,
            points: None,
            blend: 0.0,
        }
    }
}

/// `[effects]`: `all = true` and/or single effects by name (Sec. VII-B); unknown names are
/// refused by [`Scenario::effects`]. `all` switches on what the robot's profile defines; an
/// effect named on its own that would change nothing (a zero profile parameter, a tau_J effect
/// on a rigid robot, a delay under half a sample: [`crate::Effects::inert`]) is refused by
/// [`Runner::new`].
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
pub struct EffectsSpec {
    /// Every effect.
    #[serde(default)]
    pub all: bool,
    /// `[start, end]`: the effects act only inside this time window (Fig. 7).
    pub window: Option<[f64; 2]>,
    /// Overrides by effect name.
    #[serde(flatten)]
    pub each: std::collections::BTreeMap<String, toml::Value>,
}

/// The longest the simulator goes without a contact query, however far the obstacles are
/// \[s\]: see [`crate::contact::ContactWorld::free_time`].
pub const MAX_CONTACT_FREE_TIME: f64 = 1e-3;

/// The link-side Coulomb friction of the `link_friction` effect [N m] (Sec. VII-B 6).
pub const LINK_COULOMB_FRICTION: f64 = 0.5;

/// The highest sensor and control rate a scenario may ask for \[Hz\] (8x the fastest joint
/// torque loops in use; the sensor delays are held as lines of samples at this rate).
pub const MAX_SAMPLE_RATE: f64 = 64_000.0;

/// `[effects]` window: the effects act only for `start < t < end` (Fig. 7).
fn in_window(window: Option<(f64, f64)>, t: f64) -> bool {
    window.is_none_or(|(a, b)| t > a && t < b)
}

/// `[[obstacles]]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// `head`, `hand`, `wall` or `payload`.
    pub kind: String,
    /// Position (world) \[m\] (not of a payload: it starts hanging from its link). A key a
    /// kind does not use is refused.
    #[serde(default)]
    pub position: [f64; 3],
    /// Initial velocity (world) [m/s] of a head or a hand.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Wall: half extents \[m\].
    pub half_extents: Option<[f64; 3]>,
    /// Mass override \[kg\].
    pub mass: Option<f64>,
    /// Contact stiffness override [N/m] (of a payload: its rope's, default 2e4).
    pub stiffness: Option<f64>,
    /// Contact damping override [N s/m] (of a payload: its rope's, default 80).
    pub damping: Option<f64>,
    /// Free obstacles: stiffness and damping of the spring that holds them (a hand's arm).
    pub anchor: Option<[f64; 2]>,
    /// Payload: the link it hangs from.
    pub link: Option<String>,
    /// Payload: attachment point in the link frame.
    #[serde(default)]
    pub point: [f64; 3],
}

/// `[[loads]]`: a known force at a known point of a link, or known external joint torques,
/// over `[start, end)`, optionally ramped up over `ramp` seconds.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// Link name (for a force).
    pub link: Option<String>,
    /// Point in the link frame \[m\].
    #[serde(default)]
    pub point: [f64; 3],
    /// Force (world) \[N\].
    pub force: Option<[f64; 3]>,
    /// External joint torques [N m] (instead of a force).
    pub torque: Option<Vec<f64>>,
    /// Start time \[s\].
    pub start: f64,
    /// End time \[s\].
    pub end: f64,
    /// Linear ramp-up time \[s\] (0: a step).
    #[serde(default)]
    pub ramp: f64,
}

/// `[tool]`: a known tool mounted on a link (part of both the true and the monitors' model).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// Link it is mounted on.
    pub link: String,
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the link frame \[m\].
    #[serde(default)]
    pub com: [f64; 3],
    /// Radius of gyration \[m\] (a solid sphere of this radius).
    #[serde(default = "default_tool_radius")]
    pub radius: f64,
}

fn default_tool_radius() -> f64 {
    0.04
}

/// `[reaction]`: what the robot does when a monitor detects a collision (Fig. 15). It acts
/// from the sample after the detection, as in a control cycle that runs the monitors on the
/// command it has just sent.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReactionSpec {
    /// `stop` (desired velocity to zero) or `retract` (move along the estimated force).
    pub kind: String,
    /// The monitor (by name) whose detection triggers it.
    pub monitor: String,
    /// Retract: distance \[m\] (default 0.05; refused for the other kinds).
    pub distance: Option<f64>,
    /// Retract: duration \[s\] (default 0.5; refused for the other kinds).
    pub duration: Option<f64>,
}

fn default_retract() -> f64 {
    0.05
}
fn default_retract_t() -> f64 {
    0.5
}

/// A scenario file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// URDF path (relative to the scenario file) or built-in robot name.
    pub robot: String,
    /// Profile path (default: beside the URDF).
    pub profile: Option<String>,
    /// Ignore the profile's joint elasticity.
    #[serde(default)]
    pub rigid: bool,
    /// Ignore the profile's friction.
    #[serde(default)]
    pub frictionless: bool,
    /// Duration \[s\].
    pub duration: f64,
    /// Simulation step \[s\] (default: chosen from the joint and contact stiffness). The
    /// sample is cut into the fewest equal steps no longer than it; refused if those do not
    /// resolve the stiffest joint spring mode (`omega_J h <= 2`), are past RK4's stability for
    /// the joint damping (`(D_J / M) h <= 2`) or the stiffest contact on the lightest link
    /// (`omega_c h <= 2`).
    pub dt: Option<f64>,
    /// Sensor and control rate \[Hz\].
    #[serde(default = "default_rate")]
    pub sample_rate: f64,
    /// Seed of the sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Initial configuration.
    pub q0: Vec<f64>,
    /// Controller.
    pub controller: ControllerSpec,
    /// Trajectory.
    #[serde(default)]
    pub trajectory: TrajectorySpec,
    /// Sensor effects.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Scripted loads.
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Monitors.
    #[serde(default)]
    pub monitor: Vec<MonitorConfig>,
    /// Reaction on detection.
    pub reaction: Option<ReactionSpec>,
    /// A known tool on a link.
    pub tool: Option<ToolSpec>,
    /// A payload rigidly attached to a link and unknown to the monitors (Fig. 17).
    pub payload: Option<ToolSpec>,
}

fn default_rate() -> f64 {
    1000.0
}

impl Scenario {
    /// Parses scenario text; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<Self, LoadError> {
        toml::from_str(text).map_err(|e| LoadError::from_toml(file, text, &e))
    }

    /// Reads a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, LoadError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LoadError {
            file: file.clone(),
            line: None,
            element: String::new(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_str_named(&text, &file)
    }

    /// The URDF and the profile to load, relative to the scenario's directory `base`: the
    /// `profile` the scenario names (whether or not it exists: a missing one is an error, not
    /// a robot without joint stiffness, friction and sensors), else the profile beside the
    /// URDF if there is one.
    pub fn robot_paths(&self, base: &Path) -> (PathBuf, Option<PathBuf>) {
        let urdf = base.join(&self.robot);
        let profile = match &self.profile {
            Some(p) => Some(base.join(p)),
            None => Some(Robot::<1>::profile_path_for(&urdf)).filter(|p| p.exists()),
        };
        (urdf, profile)
    }

    /// An error naming the scenario's `profile` key if it names a file that is not there.
    pub fn check_profile(&self, base: &Path, file: &str) -> Result<(), LoadError> {
        match (&self.profile, self.robot_paths(base).1) {
            (Some(named), Some(path)) if !path.is_file() => Err(err(
                file,
                &format!("profile = \"{named}\""),
                format!("no file {}", path.display()),
            )),
            _ => Ok(()),
        }
    }

    /// The effects it switches on.
    pub fn effects(&self, file: &str) -> Result<Effects, LoadError> {
        let mut e = if self.effects.all {
            Effects::all()
        } else {
            Effects::default()
        };
        for (k, v) in &self.effects.each {
            let on = v
                .as_bool()
                .ok_or_else(|| err(file, "[effects]", format!("`{k}` must be true or false")))?;
            if !e.set(k, on) {
                return Err(err(
                    file,
                    "[effects]",
                    format!(
                        "unknown effect `{k}` (known: all, {}, {}, delays)",
                        Effects::NAMES.join(", "),
                        Effects::EXTRA_NAMES.join(", ")
                    ),
                ));
            }
        }
        Ok(e)
    }
}

/// Refuses a nan or an infinity among `values` (TOML has both), naming `element`.
fn finite(file: &str, element: &str, values: &[f64]) -> Result<(), LoadError> {
    if values.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(err(file, element, "must be finite (not nan or inf)".into()))
    }
}

fn err(file: &str, element: &str, message: String) -> LoadError {
    LoadError {
        file: file.to_owned(),
        line: None,
        element: element.to_owned(),
        message,
    }
}

/// A per-joint list from a scenario: `n` entries, or one that stands for every joint.
fn vector<const N: usize>(
    v: &[f64],
    n: usize,
    file: &str,
    what: &str,
) -> Result<JointVector<N>, LoadError> {
    if v.len() != n && v.len() != 1 {
        return Err(err(
            file,
            what,
            format!("has {} entries, the robot has {n} joints", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(err(file, what, "must be finite".into()));
    }
    // The capacity's unused joints stay at zero.
    Ok(JointVector::from_fn(|i, _| {
        if i >= n {
            0.0
        } else if v.len() == 1 {
            v[0]
        } else {
            v[i]
        }
    }))
}

/// Ground truth of one sample.
#[derive(Clone, Debug)]
pub struct Truth<const N: usize> {
    /// True state.
    pub state: SimState<N>,
    /// True joint torque `K_J (theta - q)` (flexible joints), or for a rigid robot the motor
    /// torque commanded at this sample (held until the next).
    pub tau_j: JointVector<N>,
    /// External joint torque at the sample.
    pub tau_ext: JointVector<N>,
    /// Active contacts and attachments.
    pub contacts: Vec<ContactInfo>,
}

/// One sample as the runner streams it.
#[derive(Clone, Debug)]
pub struct RunSample<const N: usize> {
    /// What the monitors saw.
    pub measured: JointState<N>,
    /// What really happened.
    pub truth: Truth<N>,
    /// Each monitor's output (in scenario order).
    pub outputs: Vec<MonitorOutput<N>>,
}

enum LoadKind<const N: usize> {
    Force {
        body: usize,
        point: Vec3,
        force: Vec3,
    },
    Torque(JointVector<N>),
}

struct ScriptedLoad<const N: usize> {
    kind: LoadKind<N>,
    start: f64,
    end: f64,
    ramp: f64,
}

struct Environment<const N: usize> {
    world: ContactWorld,
    loads: Vec<ScriptedLoad<N>>,
    t: f64,
    /// Stage times before this need no contact query ([`ContactWorld::free_time`], at most
    /// one sample ahead of the last query).
    quiet_until: f64,
    sample_period: f64,
}

impl<const N: usize> ExternalTorque<N> for Environment<N> {
    fn tau_ext(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        stage_t: f64,
        x: &SimState<N>,
    ) -> JointVector<N> {
        let mut tau = if stage_t < self.quiet_until {
            self.world.clear();
            JointVector::zeros()
        } else {
            let tau = self.world.evaluate(model, ws, x);
            // Re-queried at least once per sample and per millisecond: the bound holds while
            // the speeds at most double, which says nothing from rest. Closing the margin
            // from rest takes 1e4 m/s^2 within 1 ms, but only 4 m/s^2 within a 50 ms sample.
            let free = self
                .world
                .free_time()
                .min(self.sample_period)
                .min(MAX_CONTACT_FREE_TIME);
            self.quiet_until = if free > 0.0 {
                stage_t + free * (1.0 - 1e-9)
            } else {
                f64::NEG_INFINITY
            };
            tau
        };
        for l in &self.loads {
            // Switch on the step grid (the step's start time), with the optional ramp.
            if self.t >= l.start - 1e-12 && self.t < l.end - 1e-12 {
                let scale = if l.ramp > 0.0 {
                    ((self.t - l.start) / l.ramp).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                match &l.kind {
                    LoadKind::Torque(t) => tau += t * scale,
                    LoadKind::Force { body, point, force } => {
                        if let Ok(j) = dynamics::jacobian(model, ws, &x.q, *body, point) {
                            let f = force * scale;
                            for c in 0..model.dof() {
                                tau[c] += j[(0, c)] * f.x + j[(1, c)] * f.y + j[(2, c)] * f.z;
                            }
                        }
                    }
                }
            }
        }
        tau
    }
}

enum Reaction {
    None,
    Stop,
    Retract { distance: f64, duration: f64 },
}

/// A scenario ready to run.
///
/// Motor torques are not limited: the profile's `motor_torque_limit` is not applied. On the
/// LWR with every effect on, the controllers' commands carry the differentiated 400-increment
/// encoder through their damping (spikes of tens of N m), and the stop of Figs. 15-16 asks
/// up to about 4.0 kN m of joint 2 (a limit of 180 N m). Clamped to the profile's limits the
/// arm comes to rest in about 400 ms there, not the survey's 200 ms.
pub struct Runner<const N: usize> {
    /// The robot (true model).
    pub robot: Robot<N>,
    /// The model the monitors use (with the payload model error when that effect is on).
    pub monitor_robot: Robot<N>,
    /// What is known of the robot, the robot and its tool without the payload: the
    /// controller's model, and the monitors' outside the effects window.
    nominal_robot: Robot<N>,
    /// The simulator.
    pub sim: Simulator<N>,
    /// Monitors.
    pub monitors: Vec<Monitor<N>>,
    /// Sample period \[s\].
    pub sample_period: f64,
    /// Simulation sub-steps per sample.
    pub substeps: usize,
    /// Duration \[s\].
    pub duration: f64,
    controller: Box<dyn Controller<N>>,
    trajectory: Box<dyn Trajectory<N>>,
    sensors: SensorChain<N>,
    ideal_sensors: SensorChain<N>,
    window: Option<(f64, f64)>,
    link_friction: ([FrictionModel; N], [FrictionModel; N]),
    env: Environment<N>,
    surfaces: Vec<LinkSurface>,
    reaction: Reaction,
    reaction_monitor: Option<usize>,
    /// Time the reaction fired.
    pub reaction_time: Option<f64>,
    ws: Workspace<N>,
}

/// `model` with the mass of `t` added to the body of its link (a tool or a payload).
fn add_mass<const N: usize>(
    robot: &Robot<N>,
    model: &Model<N>,
    t: &ToolSpec,
    what: &str,
    file: &str,
) -> Result<Model<N>, LoadError> {
    let f = robot.link(&t.link).ok_or_else(|| {
        err(
            file,
            &format!("[{what}] link"),
            format!("no link \"{}\"", t.link),
        )
    })?;
    let body = f
        .body
        .ok_or_else(|| err(file, &format!("[{what}] link"), "is on the base".into()))?;
    if !(t.mass.is_finite() && t.mass > 0.0 && t.radius.is_finite() && t.radius > 0.0) {
        return Err(err(
            file,
            &format!("[{what}]"),
            "`mass` and `radius` must be > 0".into(),
        ));
    }
    let i = 0.4 * t.mass * t.radius * t.radius;
    let extra = collisense_core::spatial::Inertia::from_com(
        t.mass,
        f.placement.act_point(&Vec3::from(t.com)),
        Mat3::identity() * i,
    );
    model
        .with_inertia(body, *model.inertia(body) + extra)
        .map_err(|e| err(file, &format!("[{what}]"), e.to_string()))
}

/// Default Cartesian damping per world axis (linear axes first) for the stiffness `k` of
/// `point` on `body` at `q`: critical-like `2 zeta sqrt(k_i Lambda_ii)` on the Cartesian
/// inertia `Lambda = (J M^-1 J^T)^-1`, with the motor inertia that the motor-side law of
/// flexible joints also moves (scaled down by the joint torque feedback's `s`). At a singular
/// pose, or with fewer than six joints, `Lambda_ii` grows without bound, so each axis is
/// capped where the sampled loop would damp faster than it samples: `D_i / m_i <= 1 / (6
/// ts)` with `m_i = 1 / (J M^-1 J^T)_ii` the mass a force along that axis alone moves (the
/// six axes together then stay below one sample's rate). Returns `(critical, cap)` per
/// axis, `(0, 0)` for an axis the joints cannot move at `q`, or `None` when `M` or `J`
/// cannot be had there. All of it holds at `q`; the gains then stay fixed as the arm moves.
#[allow(clippy::too_many_arguments)]
fn default_cartesian_damping<const N: usize>(
    model: &Model<N>,
    params: &JointParams<N>,
    torque_feedback: f64,
    q: &JointVector<N>,
    body: usize,
    point: &Vec3,
    k: &[f64; 6],
    zeta: f64,
    ts: f64,
) -> Option<[(f64, f64); 6]> {
    let n = model.dof();
    let mut ws = Workspace::<N>::new();
    let mut m = *dynamics::crba(model, &mut ws, q);
    for i in 0..N {
        if i >= n {
            // The capacity's unused joints: a unit inertia keeps M invertible; J is zero there.
            m[(i, i)] = 1.0;
        } else if params.is_flexible(n) {
            m[(i, i)] += params.motor_inertia[i] / torque_feedback.max(1.0);
        }
    }
    let m_inv = m.cholesky()?.inverse();
    let j = *dynamics::jacobian(model, &mut ws, q, body, point).ok()?;
    let a = j * m_inv * j.transpose();
    let scale = (0..6).map(|i| a[(i, i)]).fold(0.0f64, f64::max);
    let lambda = (a + nalgebra::Matrix6::<f64>::identity() * (1e-12 * scale)).try_inverse();
    Some(core::array::from_fn(|i| {
        let (Some(l), true) = (lambda, a[(i, i)] > 1e-9 * scale) else {
            return (0.0, 0.0);
        };
        let critical = 2.0 * zeta * (k[i].max(0.0) * l[(i, i)].max(0.0)).sqrt();
        (critical, 1.0 / (6.0 * ts * a[(i, i)]))
    }))
}

/// The stiffest joint spring mode `max_i sqrt(K_i (1/B_i + (M^-1)_ii))` [rad/s] and the
/// fastest joint damping rate `max_i D_i (1/B_i + (M^-1)_ii)` [1/s] at `q0`. `(M^-1)_ii`, the
/// inverse of the inertia the joint's torque meets with the other joints free, is at least
/// `1 / M_ii` (much more for a light link beside heavy ones).
fn joint_mode_rates<const N: usize>(
    model: &Model<N>,
    params: &JointParams<N>,
    q0: &JointVector<N>,
) -> (f64, f64) {
    let n = model.dof();
    let mut m = *dynamics::crba(model, &mut Workspace::<N>::new(), q0);
    for i in n..N {
        m[(i, i)] = 1.0;
    }
    let minv = m.try_inverse();
    let mut omega_joint: f64 = 0.0;
    let mut damping_rate: f64 = 0.0;
    for i in 0..n {
        let inv = match &minv {
            Some(mi) => mi[(i, i)].max(0.0),
            None => 1.0 / m[(i, i)].max(1e-6),
        };
        if params.stiffness[i] > 0.0 {
            let b = params.motor_inertia[i].max(1e-9);
            omega_joint = omega_joint.max((params.stiffness[i] * (1.0 / b + inv)).sqrt());
            damping_rate = damping_rate.max(params.damping[i] * (1.0 / b + inv));
        }
    }
    (omega_joint, damping_rate)
}

/// The contact mode of stiffness `k` [N/m] on the lightest link a contact can meet, which
/// reflects about 0.3 kg \[rad/s\].
fn contact_rate(k: f64) -> f64 {
    if k > 0.0 { (k / 0.3).sqrt() } else { 0.0 }
}

/// Chooses the simulation step from the joint and contact stiffness, with a whole number of
/// steps per sample: `omega_J h <= 2` and `(D_J / M) h <= 2` for the stiffest joint mode (inside RK4's stability
/// limit of 2.83; a mode that fast, e.g. a light wrist on its spring at several hundred Hz,
/// is damped numerically but stays bounded) and `omega_c h <= 0.3` for contacts (accurate
/// impacts).
fn choose_substeps<const N: usize>(
    model: &Model<N>,
    params: &JointParams<N>,
    q0: &JointVector<N>,
    contact_stiffness: f64,
    ts: f64,
) -> usize {
    let (omega_joint, damping_rate) = joint_mode_rates(model, params, q0);
    let omega_contact = contact_rate(contact_stiffness);
    // RK4 is stable for real eigenvalues down to -2.78 / h: the joint damping rate too.
    let h = (2.0 / omega_joint.max(1e-9))
        .min(2.0 / damping_rate.max(1e-9))
        .min(0.3 / omega_contact.max(1e-9))
        .min(ts);
    ((ts / h).ceil() as usize).max(1)
}

/// What is known of `robot` (its profile loaded) in `scenario`: the robot and its `[tool]`,
/// not the payload, and for a rigid robot (`rigid = true`, or a profile without joint
/// stiffness) the reflected motor inertia B as armature, `(M(q) + B) qdd + C qd + g = tau`.
/// The controller's model, the monitors' outside the effects window, and the model
/// `collisense replay` rebuilds for a recording that carries its scenario.
pub fn known_robot<const N: usize>(
    scenario: &Scenario,
    robot: &Robot<N>,
    file: &str,
) -> Result<Robot<N>, LoadError> {
    let n = robot.model.dof();
    let mut known = robot.clone();
    if let Some(t) = &scenario.tool {
        known.model = add_mass(robot, &robot.model, t, "tool", file)?;
    }
    let params = JointParams::<N>::from_profile(&robot.profile_or_rigid());
    if scenario.rigid || !params.is_flexible(n) {
        let b: Vec<f64> = (0..n).map(|i| params.motor_inertia[i]).collect();
        known.model = known
            .model
            .with_armature(&b)
            .map_err(|e| err(file, "robot", e.to_string()))?;
    }
    Ok(known)
}

impl<const N: usize> Runner<N> {
    /// Prepares `scenario` for `robot` (its profile loaded); `file` names the scenario in errors.
    pub fn new(scenario: &Scenario, robot: Robot<N>, file: &str) -> Result<Self, LoadError> {
        let n = robot.model.dof();
        let effects = scenario.effects(file)?;
        // What is known: the robot and its tool, not the payload. The controller's model, and
        // outside the effects window the monitors' (it used to be the true model, payload
        // included, for both).
        let nominal_robot = known_robot(scenario, &robot, file)?;
        let mut robot = robot;
        let with_tool = match &scenario.tool {
            Some(t) => Some(add_mass(&robot, &robot.model, t, "tool", file)?),
            None => None,
        };
        if let Some(m) = with_tool {
            robot.model = m;
        }
        // The payload is part of the true robot only.
        let payload_model = match &scenario.payload {
            Some(p) => Some(add_mass(&robot, &robot.model, p, "payload", file)?),
            None => None,
        };
        let profile = robot.profile_or_rigid();
        let mut params = JointParams::<N>::from_profile(&profile);
        let elastic = (0..n).filter(|&i| params.stiffness[i] > 0.0).count();
        if !scenario.rigid && elastic != 0 && elastic != n {
            return Err(err(
                file,
                "robot",
                format!(
                    "{elastic} of {n} joints have a joint stiffness: the reduced model (13)-(17) \
                     needs all or none"
                ),
            ));
        }
        if scenario.rigid {
            params = params.rigidified();
        }
        if scenario.frictionless {
            params = params.without_friction();
        }
        if effects.link_friction {
            for i in 0..n {
                params.link_friction[i] = FrictionModel {
                    coulomb: LINK_COULOMB_FRICTION,
                    ..params.link_friction[i]
                };
            }
        }
        // The rigid model of a geared robot carries the reflected motor inertia as armature.
        let mut true_model = payload_model.unwrap_or_else(|| robot.model.clone());
        if !params.is_flexible(n) {
            let b: Vec<f64> = (0..n).map(|i| params.motor_inertia[i]).collect();
            true_model = true_model
                .with_armature(&b)
                .map_err(|e| err(file, "robot", e.to_string()))?;
        }
        robot.model = true_model.clone();
        // The monitors know the robot (and its tool), not the payload.
        let mut monitor_robot = nominal_robot.clone();
        if effects.payload_model_error {
            let last = n - 1;
            let b = *monitor_robot.model.inertia(last);
            let half = collisense_core::spatial::Inertia {
                mass: 0.5 * b.mass,
                h: b.h * 0.5,
                ibar: b.ibar * 0.5,
            };
            monitor_robot.model = monitor_robot
                .model
                .with_inertia(last, half)
                .map_err(|e| err(file, "effects", e.to_string()))?;
        }
        let q0 = vector::<N>(&scenario.q0, n, file, "q0")?;
        let mut sim = Simulator::new(true_model.clone(), params.clone(), q0);
        sim.settle_at(q0);
        if !(scenario.sample_rate.is_finite()
            && scenario.sample_rate > 0.0
            && scenario.sample_rate <= MAX_SAMPLE_RATE)
        {
            return Err(err(
                file,
                "sample_rate",
                format!("must be > 0 and at most {MAX_SAMPLE_RATE} Hz"),
            ));
        }
        if !(scenario.duration.is_finite() && scenario.duration > 0.0) {
            return Err(err(file, "duration", "must be > 0".into()));
        }
        let ts = 1.0 / scenario.sample_rate;
        // Controller.
        let c = &scenario.controller;
        if !(c.torque_feedback.is_finite() && c.torque_feedback >= 1.0) {
            return Err(err(
                file,
                "[controller] torque_feedback",
                "must be >= 1 (1: no joint torque feedback)".into(),
            ));
        }
        // Every other gain of any controller: finite and >= 0 (zeta = nan or a negative
        // stiffness would give NaN or pushing gains).
        let none = [0.0; 0];
        for (key, v) in [
            ("omega", &[c.omega][..]),
            ("zeta", &[c.zeta]),
            ("null_damping", &[c.null_damping]),
            ("torque_damping", &[c.torque_damping]),
            ("stiffness", c.stiffness.as_ref().map_or(&none[..], |v| v)),
            ("damping", c.damping.as_ref().map_or(&none[..], |v| v)),
            ("rotational", c.rotational.as_ref().map_or(&none[..], |v| v)),
        ] {
            if v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(err(
                    file,
                    &format!("[controller] {key}"),
                    "must be finite and >= 0".into(),
                ));
            }
        }
        // The inertia each joint's gains are scaled by: the link side's diagonal of M(q0)
        // plus the motor's B, which the rigid model already carries as armature; of the model
        // the controller knows (the robot and its tool, not the payload).
        let m0 = *dynamics::crba(&nominal_robot.model, &mut Workspace::<N>::new(), &q0);
        let motor_side = params.is_flexible(n);
        let scaled = |factor: f64| {
            JointVector::<N>::from_fn(|i, _| {
                if i < n {
                    let b = if motor_side {
                        params.motor_inertia[i]
                    } else {
                        0.0
                    };
                    (m0[(i, i)] + b) * factor
                } else {
                    0.0
                }
            })
        };
        // The gains given, or `default`.
        let gains = |v: &Option<Vec<f64>>, key: &str, default: JointVector<N>| match v {
            Some(v) if v.iter().any(|x| *x < 0.0) => Err(err(file, key, "must be >= 0".into())),
            Some(v) => vector::<N>(v, n, file, key),
            None => Ok(default),
        };
        let (wp, wd) = (c.omega * c.omega, 2.0 * c.zeta * c.omega);
        let kp = gains(&c.kp, "[controller] kp", scaled(wp))?;
        let kd = gains(&c.kd, "[controller] kd", scaled(wd))?;
        let flexible = params.is_flexible(n).then_some(params.stiffness);
        // Keys the controller does not use are refused, not ignored (kp = [1e9] on the
        // Cartesian impedance changed nothing, bit for bit).
        let known = [
            "pd_gravity",
            "joint_impedance",
            "computed_torque",
            "cartesian_impedance",
        ];
        if known.contains(&c.kind.as_str()) {
            let cartesian = c.kind == "cartesian_impedance";
            let feedback = flexible.is_some() && c.kind != "computed_torque";
            for (key, given, used, why) in [
                ("kp", c.kp.is_some(), !cartesian, ""),
                ("kd", c.kd.is_some(), !cartesian, ""),
                ("omega", c.omega != default_omega(), !cartesian, ""),
                ("link", c.link.is_some(), cartesian, ""),
                ("stiffness", c.stiffness.is_some(), cartesian, ""),
                ("damping", c.damping.is_some(), cartesian, ""),
                ("rotational", c.rotational.is_some(), cartesian, ""),
                ("null_damping", c.null_damping != 0.0, cartesian, ""),
                (
                    "torque_feedback",
                    c.torque_feedback != 1.0,
                    feedback,
                    " (joint torque feedback acts on elastic joints)",
                ),
                (
                    "torque_damping",
                    c.torque_damping != 0.0,
                    feedback,
                    " (joint torque feedback acts on elastic joints)",
                ),
            ] {
                if given && !used {
                    let on = if why.is_empty() {
                        ""
                    } else {
                        " on this rigid robot"
                    };
                    return Err(err(
                        file,
                        &format!("[controller] {key}"),
                        format!("{}{on} does not use `{key}`{why}", c.kind),
                    ));
                }
            }
        }
        let controller: Box<dyn Controller<N>> = match c.kind.as_str() {
            "pd_gravity" => Box::new(PdGravity {
                kp,
                kd,
                flexible,
                torque_feedback: (c.torque_feedback, c.torque_damping),
            }),
            "joint_impedance" => Box::new(JointImpedance {
                stiffness: kp,
                damping: kd,
                flexible,
                motor_inertia: params.motor_inertia,
                torque_feedback: (c.torque_feedback, c.torque_damping),
            }),
            "computed_torque" => {
                if flexible.is_some() {
                    return Err(err(
                        file,
                        "[controller] kind",
                        "computed_torque is the rigid law (5) and the robot has elastic joints: \
                         use pd_gravity or joint_impedance, or set `rigid = true`"
                            .into(),
                    ));
                }
                // Gains on the error's acceleration [1/s^2, 1/s], not torques: given, or from
                // the bandwidth, the same for every joint.
                let same = JointVector::<N>::from_element;
                Box::new(ComputedTorque {
                    kp: gains(&c.kp, "[controller] kp", same(wp))?,
                    kd: gains(&c.kd, "[controller] kd", same(wd))?,
                })
            }
            "cartesian_impedance" => {
                let link = c.link.as_ref().ok_or_else(|| {
                    err(
                        file,
                        "[controller]",
                        "cartesian_impedance needs `link`".into(),
                    )
                })?;
                let f = robot
                    .link(link)
                    .ok_or_else(|| err(file, "[controller] link", format!("no link \"{link}\"")))?;
                let body = f
                    .body
                    .ok_or_else(|| err(file, "[controller] link", "is on the base".into()))?;
                let point = f.placement.trans;
                let mut ws = Workspace::<N>::new();
                dynamics::forward_kinematics(&true_model, &mut ws, &q0);
                let x0 = ws.body_poses()[body].act_point(&point);
                let rotation = ws.body_poses()[body].rot;
                let segments = scenario.trajectory.points.clone().unwrap_or_default();
                for s in &segments {
                    finite(file, "[trajectory] points", s)?;
                    if s.len() != 5 || !(s[1] > s[0]) {
                        return Err(err(file, "[trajectory] points", "cartesian segments are [t_start, t_end, dx, dy, dz] with t_end > t_start".into()));
                    }
                }
                let target = move |t: f64| -> (Vec3, Vec3) {
                    let mut x = x0;
                    let mut v = Vec3::zeros();
                    for s in &segments {
                        let d = Vec3::new(s[2], s[3], s[4]);
                        let u = ((t - s[0]) / (s[1] - s[0])).clamp(0.0, 1.0);
                        let sv = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                        x += d * sv;
                        if t > s[0] && t < s[1] {
                            v += d * (30.0 * u * u * (1.0 - u) * (1.0 - u) / (s[1] - s[0]));
                        }
                    }
                    (x, v)
                };
                let k = c.stiffness.unwrap_or([1500.0; 3]);
                let kr = c.rotational.map_or(100.0, |r| r[0]);
                let defaults = default_cartesian_damping(
                    &nominal_robot.model,
                    &params,
                    c.torque_feedback,
                    &q0,
                    body,
                    &point,
                    &[k[0], k[1], k[2], kr, kr, kr],
                    c.zeta,
                    ts,
                );
                let needs_default = c.damping.is_none() || c.rotational.is_none();
                let defaults = match defaults {
                    Some(d) => d,
                    None if !needs_default => [(0.0, 0.0); 6],
                    None => {
                        return Err(err(
                            file,
                            "[controller] damping",
                            "no default at q0 (no inertia or Jacobian there): give `damping` \
                             and `rotational`"
                                .into(),
                        ));
                    }
                };
                // An axis the joints cannot move at q0 (an arm stretched to a singularity)
                // takes the least default of the other translational axes: it may move once
                // the arm bends.
                let moving: Vec<f64> = (0..3)
                    .filter(|&i| defaults[i].1 > 0.0)
                    .map(|i| defaults[i].0.min(defaults[i].1))
                    .collect();
                let fallback = moving.iter().copied().fold(f64::INFINITY, f64::min);
                let d = c.damping.unwrap_or_else(|| {
                    [0, 1, 2].map(|i| {
                        if defaults[i].1 > 0.0 {
                            defaults[i].0.min(defaults[i].1)
                        } else if fallback.is_finite() {
                            fallback
                        } else {
                            0.0
                        }
                    })
                });
                // One rotational damping for the three axes: critical for the heaviest, within
                // the cap of the lightest, which keeps the sampled loop stable.
                let r = c.rotational.unwrap_or_else(|| {
                    let critical = defaults[3..].iter().map(|d| d.0).fold(0.0, f64::max);
                    let cap = defaults[3..]
                        .iter()
                        .filter(|d| d.1 > 0.0)
                        .map(|d| d.1)
                        .fold(f64::INFINITY, f64::min);
                    [kr, critical.min(cap)]
                });
                Box::new(CartesianImpedance {
                    body,
                    point,
                    stiffness: Vec3::from(k),
                    damping: Vec3::from(d),
                    rotational: (r[0], r[1]),
                    rotation,
                    null_damping: c.null_damping,
                    target: Box::new(target),
                    flexible,
                    torque_feedback: (c.torque_feedback, c.torque_damping),
                })
            }
            other => {
                return Err(err(
                    file,
                    "[controller] kind",
                    format!(
                        "unknown controller \"{other}\" (pd_gravity, joint_impedance, computed_torque, cartesian_impedance)"
                    ),
                ));
            }
        };
        // Trajectory.
        let t = &scenario.trajectory;
        finite(file, "[trajectory] t0", &[t.t0])?;
        finite(file, "[trajectory] duration", t.duration.as_slice())?;
        if let Some(w) = &scenario.effects.window {
            finite(file, "[effects] window", &w[..1])?;
            if w[1].is_nan() {
                return Err(err(file, "[effects] window", "must not be nan".into()));
            }
            if !(w[1] > w[0]) {
                // An empty window: the effects would never act.
                return Err(err(
                    file,
                    "[effects] window",
                    format!("[{}, {}]: the end must be after the start", w[0], w[1]),
                ));
            }
            if !(w[0] < scenario.duration && w[1] > 0.0) {
                return Err(err(
                    file,
                    "[effects] window",
                    format!(
                        "[{}, {}] lies outside the run [0, {}]: the effects would never act",
                        w[0], w[1], scenario.duration
                    ),
                ));
            }
        }
        // A Cartesian path is only followed by the Cartesian controller, which follows
        // nothing else: either without the other would silently hold q0.
        let cartesian_path = t.kind == "cartesian";
        let cartesian_controller = c.kind == "cartesian_impedance";
        if (cartesian_path && !cartesian_controller)
            || (cartesian_controller && !cartesian_path && t.kind != "hold")
        {
            return Err(err(
                file,
                "[trajectory] kind",
                format!(
                    "\"{}\" with controller \"{}\": a cartesian trajectory needs \
                     cartesian_impedance, which follows only a cartesian one (or a hold)",
                    t.kind, c.kind
                ),
            ));
        }
        // Each kind takes its keys and needs some of them; the others are refused, not
        // ignored (a sinusoid without amplitudes, or waypoints without points, held q0).
        let used: Option<(&[&str], &[&str])> = match t.kind.as_str() {
            "hold" => Some((&[], &[])),
            "quintic" => Some((&["q1", "t0", "duration"], &[])),
            "sinusoid" => Some((&["amplitude", "omega", "phase"], &["amplitude", "omega"])),
            "waypoints" => Some((&["points", "blend"], &["points"])),
            "cartesian" => Some((&["points"], &["points"])),
            _ => None,
        };
        if let Some((takes, needs)) = used {
            let given = [
                ("q1", t.q1.is_some()),
                ("t0", t.t0 != 0.0),
                ("duration", t.duration.is_some()),
                ("amplitude", t.amplitude.is_some()),
                ("omega", t.omega.is_some()),
                ("phase", t.phase.is_some()),
                ("points", t.points.as_ref().is_some_and(|p| !p.is_empty())),
                ("blend", t.blend != 0.0),
            ];
            for (key, g) in given {
                if g && !takes.contains(&key) {
                    return Err(err(
                        file,
                        &format!("[trajectory] {key}"),
                        format!("a {} trajectory does not use `{key}`", t.kind),
                    ));
                }
                if !g && needs.contains(&key) {
                    return Err(err(
                        file,
                        "[trajectory]",
                        format!("a {} trajectory needs `{key}` (non-empty)", t.kind),
                    ));
                }
            }
            if t.t0 < 0.0 {
                // The quintic would start before the run, a step in q_d at t = 0.
                return Err(err(
                    file,
                    "[trajectory] t0",
                    format!("must be >= 0 (is {})", t.t0),
                ));
            }
        }
        let trajectory: Box<dyn Trajectory<N>> = match t.kind.as_str() {
            "hold" | "cartesian" => Box::new(Quintic {
                q0,
                q1: q0,
                t0: 0.0,
                duration: 1.0,
            }),
            "quintic" => {
                let q1 = vector::<N>(
                    t.q1.as_deref()
                        .ok_or_else(|| err(file, "[trajectory]", "quintic needs `q1`".into()))?,
                    n,
                    file,
                    "[trajectory] q1",
                )?;
                let duration = t.duration.filter(|d| *d > 0.0).ok_or_else(|| {
                    err(file, "[trajectory]", "quintic needs `duration` > 0".into())
                })?;
                Box::new(Quintic {
                    q0,
                    q1,
                    t0: t.t0,
                    duration,
                })
            }
            "sinusoid" => Box::new(Sinusoid {
                q0,
                amplitude: vector::<N>(
                    t.amplitude.as_deref().unwrap_or(&[0.0]),
                    n,
                    file,
                    "[trajectory] amplitude",
                )?,
                omega: vector::<N>(
                    t.omega.as_deref().unwrap_or(&[0.0]),
                    n,
                    file,
                    "[trajectory] omega",
                )?,
                phase: vector::<N>(
                    t.phase.as_deref().unwrap_or(&[0.0]),
                    n,
                    file,
                    "[trajectory] phase",
                )?,
            }),
            "waypoints" => {
                let mut points = vec![(0.0, q0)];
                for p in t.points.as_deref().unwrap_or(&[]) {
                    if p.len() != n + 1 {
                        return Err(err(
                            file,
                            "[trajectory] points",
                            format!("each waypoint is [t, q_1..q_{n}]"),
                        ));
                    }
                    finite(file, "[trajectory] points", &p[..1])?;
                    points.push((p[0], vector::<N>(&p[1..], n, file, "[trajectory] points")?));
                }
                // The list starts with q0 at t = 0: its point k is the file's k-th (from 1).
                let w = Waypoints::new(points, t.blend).map_err(|e| match e {
                    WaypointsError::Blend { .. } => err(file, "[trajectory] blend", e.to_string()),
                    WaypointsError::TimesNotIncreasing { index } => err(
                        file,
                        "[trajectory] points",
                        format!(
                            "times must increase: point {index} is not after the one before \
                             (the first, after t = 0)"
                        ),
                    ),
                    _ => err(file, "[trajectory] points", e.to_string()),
                })?;
                Box::new(w)
            }
            other => {
                return Err(err(
                    file,
                    "[trajectory] kind",
                    format!(
                        "unknown trajectory \"{other}\" (hold, quintic, sinusoid, waypoints, cartesian)"
                    ),
                ));
            }
        };
        // Obstacles and loads. An obstacle meets the links' primitives only: on a link whose
        // collision geometry is all meshes it would pass through, without a word.
        let touching = scenario.obstacles.iter().any(|o| o.kind != "payload");
        let meshes = robot.mesh_only_links();
        if touching && !meshes.is_empty() {
            return Err(err(
                file,
                "[[obstacles]]",
                format!(
                    "links {} have only mesh collision geometry, which the simulator does not \
                     load (no contact could be found on them): give them a box, cylinder, sphere \
                     or capsule <collision> in the URDF",
                    meshes.join(", ")
                ),
            ));
        }
        let mut world = ContactWorld::new(&robot);
        let mut max_k: f64 = 0.0;
        for (k, o) in scenario.obstacles.iter().enumerate() {
            let el = format!("[[obstacles]] #{}", k + 1);
            // A massless obstacle would divide by zero, a negative spring or damper feed
            // energy into the contact, and a flat wall has no inside.
            let refuse = |key: &str, ok: bool, what: &str| {
                if ok {
                    Ok(())
                } else {
                    Err(err(file, &format!("{el} {key}"), what.into()))
                }
            };
            for (key, v) in [
                ("position", &o.position[..]),
                ("velocity", &o.velocity[..]),
                ("point", &o.point[..]),
                (
                    "half_extents",
                    o.half_extents.as_ref().map_or(&[][..], |h| &h[..]),
                ),
                ("mass", o.mass.as_slice()),
                ("stiffness", o.stiffness.as_slice()),
                ("damping", o.damping.as_slice()),
                ("anchor", o.anchor.as_ref().map_or(&[][..], |a| &a[..])),
            ] {
                finite(file, &format!("{el} {key}"), v)?;
            }
            refuse("mass", o.mass.is_none_or(|m| m > 0.0), "must be > 0")?;
            refuse(
                "stiffness",
                o.stiffness.is_none_or(|x| x >= 0.0),
                "must be >= 0",
            )?;
            refuse(
                "damping",
                o.damping.is_none_or(|x| x >= 0.0),
                "must be >= 0",
            )?;
            refuse(
                "anchor",
                o.anchor.is_none_or(|a| a.iter().all(|x| *x >= 0.0)),
                "stiffness and damping must be >= 0",
            )?;
            refuse(
                "half_extents",
                o.half_extents.is_none_or(|h| h.iter().all(|x| *x > 0.0)),
                "must be > 0",
            )?;
            // Keys the kind does not use are refused, not ignored: a wall's `velocity` only
            // fed the contact damping while the wall stayed put, and a payload's `stiffness`
            // never reached its rope.
            let given = [
                ("position", o.position != [0.0; 3]),
                ("velocity", o.velocity != [0.0; 3]),
                ("half_extents", o.half_extents.is_some()),
                ("mass", o.mass.is_some()),
                ("anchor", o.anchor.is_some()),
                ("link", o.link.is_some()),
                ("point", o.point != [0.0; 3]),
            ];
            let unused: &[&str] = match o.kind.as_str() {
                "head" | "hand" => &["half_extents", "link", "point"],
                "wall" => &["velocity", "mass", "anchor", "link", "point"],
                "payload" => &["position", "velocity", "half_extents", "anchor"],
                _ => &[],
            };
            if let Some((key, _)) = given.iter().find(|(k, g)| *g && unused.contains(k)) {
                return Err(err(
                    file,
                    &format!("{el} {key}"),
                    format!(
                        "a {} does not use `{key}` (it takes {})",
                        o.kind,
                        match o.kind.as_str() {
                            "wall" => "position, half_extents, stiffness, damping",
                            "payload" =>
                                "link, point, mass, and stiffness and damping for its rope",
                            _ => "position, velocity, mass, stiffness, damping, anchor",
                        }
                    ),
                ));
            }
            let p = Vec3::from(o.position);
            let mut obstacle = match o.kind.as_str() {
                "head" => Obstacle::head(p),
                "hand" => Obstacle::hand(p),
                "wall" => Obstacle::wall(
                    p,
                    Mat3::identity(),
                    Vec3::from(o.half_extents.unwrap_or([0.5, 0.5, 0.02])),
                ),
                "payload" => {
                    let link = o
                        .link
                        .as_ref()
                        .ok_or_else(|| err(file, &el, "payload needs `link`".into()))?;
                    let f = robot
                        .link(link)
                        .ok_or_else(|| err(file, &el, format!("no link \"{link}\"")))?;
                    let body = f
                        .body
                        .ok_or_else(|| err(file, &el, "payload link is on the base".into()))?;
                    let point = f.placement.act_point(&Vec3::from(o.point));
                    let mut ws = Workspace::<N>::new();
                    dynamics::forward_kinematics(&true_model, &mut ws, &q0);
                    let start = ws.body_poses()[body].act_point(&point);
                    let mass = o.mass.unwrap_or(1.0);
                    let mut payload = Obstacle::hanging_payload(mass, body, point, start);
                    // The rope's spring and damper (the payload has no surface to touch).
                    let rope = if let crate::contact::Motion::Hanging {
                        stiffness, damping, ..
                    } = &mut payload.motion
                    {
                        if let Some(k) = o.stiffness {
                            *stiffness = k;
                        }
                        if let Some(d) = o.damping {
                            *damping = d;
                        }
                        *stiffness
                    } else {
                        0.0
                    };
                    if !(rope > 0.0) {
                        return Err(err(
                            file,
                            &format!("{el} stiffness"),
                            "a payload's rope needs a stiffness > 0".into(),
                        ));
                    }
                    // Start with the rope stretched by the payload's weight.
                    payload.position = start + true_model.gravity() * (mass / rope);
                    max_k = max_k.max(rope);
                    payload
                }
                other => {
                    return Err(err(
                        file,
                        &el,
                        format!("unknown obstacle kind \"{other}\" (head, hand, wall, payload)"),
                    ));
                }
            };
            obstacle.velocity = Vec3::from(o.velocity);
            if let crate::contact::Motion::Free { mass, anchor, .. } = &mut obstacle.motion {
                if let Some(m) = o.mass {
                    *mass = m;
                }
                if let Some([k, d]) = o.anchor {
                    *anchor = Some((p, k, d));
                }
            }
            if o.kind != "payload" {
                if let Some(s) = o.stiffness {
                    obstacle.stiffness = s;
                }
                if let Some(d) = o.damping {
                    obstacle.damping = d;
                }
            }
            max_k = max_k.max(obstacle.stiffness);
            world.add(obstacle);
        }
        let mut loads = Vec::new();
        for (k, l) in scenario.loads.iter().enumerate() {
            let el = format!("[[loads]] #{}", k + 1);
            // `end` may be infinite: the load then stays on.
            for (key, v) in [
                ("point", &l.point[..]),
                ("force", l.force.as_ref().map_or(&[][..], |f| &f[..])),
                ("start", &[l.start][..]),
                ("ramp", &[l.ramp][..]),
            ] {
                finite(file, &format!("{el} {key}"), v)?;
            }
            let kind = match (&l.force, &l.torque, &l.link) {
                (Some(force), None, Some(link)) => {
                    let f = robot
                        .link(link)
                        .ok_or_else(|| err(file, &el, format!("no link \"{link}\"")))?;
                    let body = f
                        .body
                        .ok_or_else(|| err(file, &el, "load link is on the base".into()))?;
                    LoadKind::Force {
                        body,
                        point: f.placement.act_point(&Vec3::from(l.point)),
                        force: Vec3::from(*force),
                    }
                }
                (None, Some(_), None) if l.point != [0.0; 3] => {
                    return Err(err(
                        file,
                        &format!("{el} point"),
                        "a `torque` load acts on the joints and has no point".into(),
                    ));
                }
                (None, Some(t), None) => LoadKind::Torque(vector::<N>(t, n, file, &el)?),
                _ => {
                    return Err(err(
                        file,
                        &el,
                        "give either `force` with `link`, or `torque`".into(),
                    ));
                }
            };
            if !(l.end > l.start) || l.ramp < 0.0 {
                return Err(err(file, &el, "needs end > start and ramp >= 0".into()));
            }
            loads.push(ScriptedLoad {
                kind,
                start: l.start,
                end: l.end,
                ramp: l.ramp,
            });
        }
        let substeps = match scenario.dt {
            Some(dt) if dt > 0.0 && dt <= ts => {
                // A step that does not resolve the joint spring mode is refused: beyond
                // omega_J dt = 2 RK4 distorts the mode, and the friction impulse on a stuck link
                // pumps energy into its motor (tests/components.rs). The steps are never longer
                // than asked (a sample of 1 ms at dt = 0.45 ms takes 3, not 2 of 0.5 ms); the
                // 1e-9 keeps an exact divisor from taking one more.
                let k = ((ts / dt - 1e-9).ceil() as usize).max(1);
                let (omega, damping_rate) = joint_mode_rates(&true_model, &params, &q0);
                let omega_contact = contact_rate(max_k);
                let h = ts / k as f64;
                let steps = format!("{dt} s ({k} steps per sample, {h:.3e} s each)");
                if omega * h > 2.0 {
                    return Err(err(
                        file,
                        "dt",
                        format!(
                            "{steps} does not resolve the stiffest joint mode ({omega:.0} rad/s): omega_J dt must be <= 2, so dt <= {:.3e} s",
                            2.0 / omega
                        ),
                    ));
                }
                if damping_rate * h > 2.0 {
                    return Err(err(
                        file,
                        "dt",
                        format!(
                            "{steps} is past RK4's stability for the joint damping ({damping_rate:.0} 1/s): (D_J / M) dt must be <= 2, so dt <= {:.3e} s",
                            2.0 / damping_rate
                        ),
                    ));
                }
                if omega_contact * h > 2.0 {
                    return Err(err(
                        file,
                        "dt",
                        format!(
                            "{steps} does not resolve the stiffest contact ({max_k:.3e} N/m on a 0.3 kg link, {omega_contact:.0} rad/s): omega_c dt must be <= 2, so dt <= {:.3e} s",
                            2.0 / omega_contact
                        ),
                    ));
                }
                k
            }
            Some(_) => {
                return Err(err(
                    file,
                    "dt",
                    "must be > 0 and at most the sample period".into(),
                ));
            }
            None => choose_substeps(&true_model, &params, &q0, max_k, ts),
        };
        collisense_model::monitors::distinct_names(&scenario.monitor, file)?;
        let monitors = scenario
            .monitor
            .iter()
            .enumerate()
            .map(|(i, c)| Monitor::new(&monitor_robot, c, file, i))
            .collect::<Result<Vec<_>, _>>()?;
        let (reaction, reaction_monitor) = match &scenario.reaction {
            None => (Reaction::None, None),
            Some(r) => {
                let idx = monitors
                    .iter()
                    .position(|m| m.name == r.monitor)
                    .ok_or_else(|| {
                        err(
                            file,
                            "[reaction] monitor",
                            format!("no monitor named \"{}\"", r.monitor),
                        )
                    })?;
                // A monitor without thresholds never detects: the reaction would never fire.
                let config = &scenario.monitor[idx];
                if r.kind != "none" && config.thresholds.is_none() {
                    return Err(err(
                        file,
                        "[reaction] monitor",
                        format!(
                            "monitor \"{}\" has no `thresholds`, so it never detects and the \
                             reaction would never fire",
                            r.monitor
                        ),
                    ));
                }
                if r.kind == "retract" && !config.isolation {
                    return Err(err(
                        file,
                        "[reaction] monitor",
                        format!(
                            "retract moves along the force monitor \"{}\" estimates: it needs \
                             `isolation = true` (without it the retract is a plain hold)",
                            r.monitor
                        ),
                    ));
                }
                if r.kind != "none" && scenario.controller.kind == "cartesian_impedance" {
                    // It follows its Cartesian target, not the joint trajectory a reaction
                    // replaces: the reaction would be reported and never happen.
                    return Err(err(
                        file,
                        "[reaction] kind",
                        format!(
                            "\"{}\" needs a joint-space controller (pd_gravity, joint_impedance, \
                             computed_torque); cartesian_impedance follows its own target",
                            r.kind
                        ),
                    ));
                }
                if r.kind != "retract" {
                    for (key, given) in [
                        ("distance", r.distance.is_some()),
                        ("duration", r.duration.is_some()),
                    ] {
                        if given {
                            return Err(err(
                                file,
                                &format!("[reaction] {key}"),
                                format!(
                                    "a {} reaction does not use `{key}` (retract does)",
                                    r.kind
                                ),
                            ));
                        }
                    }
                }
                let kind = match r.kind.as_str() {
                    "stop" => Reaction::Stop,
                    "retract" => {
                        let distance = r.distance.unwrap_or_else(default_retract);
                        let duration = r.duration.unwrap_or_else(default_retract_t);
                        for (key, v) in [("distance", distance), ("duration", duration)] {
                            if !(v.is_finite() && v > 0.0) {
                                return Err(err(
                                    file,
                                    &format!("[reaction] {key}"),
                                    format!("must be finite and > 0 (is {v})"),
                                ));
                            }
                        }
                        Reaction::Retract { distance, duration }
                    }
                    "none" => Reaction::None,
                    other => {
                        return Err(err(
                            file,
                            "[reaction] kind",
                            format!("unknown reaction \"{other}\" (stop, retract, none)"),
                        ));
                    }
                };
                (kind, Some(idx))
            }
        };
        let spec = profile.sensors;
        let range = JointVector::<N>::from_fn(|i, _| {
            profile.joints.get(i).map_or(0.0, |j| {
                if j.torque_sensor_range > 0.0 {
                    j.torque_sensor_range
                } else {
                    2.0 * j.torque_limit
                }
            })
        });
        // An effect named on its own that would change nothing is a mistake to report, not a
        // run to make (`all = true` takes what the profile defines).
        for (name, on) in &scenario.effects.each {
            if on.as_bool() == Some(true) {
                let flexible = params.is_flexible(n);
                if let Some(why) = Effects::inert(name, &spec, flexible, &range.as_slice()[..n], ts)
                {
                    return Err(err(
                        file,
                        &format!("[effects] {name}"),
                        format!("is on but would change nothing: {why}"),
                    ));
                }
            }
        }
        let sensors = SensorChain::new(
            n,
            effects,
            spec,
            params.stiffness,
            params.gear_ratio,
            range,
            ts,
            scenario.seed,
        );
        let ideal_sensors = SensorChain::new(
            n,
            Effects::default(),
            spec,
            params.stiffness,
            params.gear_ratio,
            range,
            ts,
            scenario.seed,
        );
        let window = scenario.effects.window.map(|[a, b]| (a, b));
        let nominal_friction = JointParams::<N>::from_profile(&profile);
        let link_friction = (
            if scenario.frictionless {
                [FrictionModel::default(); N]
            } else {
                nominal_friction.link_friction
            },
            params.link_friction,
        );
        let surfaces = monitor_robot.link_surfaces(true);
        Ok(Runner {
            robot,
            monitor_robot,
            nominal_robot,
            sim,
            monitors,
            sample_period: ts,
            substeps,
            duration: scenario.duration,
            controller,
            trajectory,
            sensors,
            ideal_sensors,
            window,
            link_friction,
            env: Environment {
                world,
                loads,
                t: 0.0,
                quiet_until: f64::NEG_INFINITY,
                sample_period: ts,
            },
            surfaces,
            reaction,
            reaction_monitor,
            reaction_time: None,
            ws: Workspace::new(),
        })
    }

    /// Number of samples the run produces.
    pub fn samples(&self) -> usize {
        (self.duration / self.sample_period).round() as usize + 1
    }

    /// The contact world (obstacles and their states).
    pub fn world(&self) -> &ContactWorld {
        &self.env.world
    }

    /// The reaction to a detection at `t`, planned from the measured link positions `q`.
    fn react(&mut self, t: f64, q: &JointVector<N>, desired: &Desired<N>, out: &MonitorOutput<N>) {
        let n = self.robot.model.dof();
        match self.reaction {
            Reaction::None => {}
            Reaction::Stop => {
                // Desired velocity to zero: hold the desired position reached at detection.
                self.trajectory = Box::new(Quintic {
                    q0: desired.0,
                    q1: desired.0,
                    t0: t,
                    duration: 1.0,
                });
            }
            Reaction::Retract { distance, duration } => {
                let q = *q;
                let dq = self.retraction(&q, out, distance);
                let q1 = JointVector::<N>::from_fn(|i, _| if i < n { q[i] + dq[i] } else { 0.0 });
                self.trajectory = Box::new(Quintic {
                    q0: q,
                    q1,
                    t0: t,
                    duration,
                });
            }
        }
    }

    /// The joint step of the retract reflex: the isolated link's origin moved by `distance`
    /// along the force estimated there (61), `dq = J^T (J J^T + l^2)^-1 dx` on its linear
    /// Jacobian. Where that cannot move it (a link whose origin lies on the axes of the
    /// joints that carry it, e.g. links 1 and 2 of an arm, has a zero linear Jacobian and no
    /// force estimate), the step goes along the residual `mu` over the joints that carry the
    /// link: the contact point then moves along `J_c mu = J_c J_c^T F_ext`, which has a
    /// positive component along the force, i.e. away from the obstacle, and the step is
    /// scaled so no point of the collision shapes (the contact may lie on any link beyond the
    /// isolated one) and no body origin moves more than `distance`.
    fn retraction(
        &mut self,
        q: &JointVector<N>,
        out: &MonitorOutput<N>,
        distance: f64,
    ) -> JointVector<N> {
        let zero = JointVector::<N>::zeros();
        let Some(b) = out.isolation.as_ref().and_then(|iso| iso.link.body) else {
            return zero;
        };
        let model = &self.robot.model;
        let force = out
            .isolation
            .as_ref()
            .and_then(|iso| iso.wrench)
            .map(|w| w.force);
        if let (Some(f), Ok(j)) = (
            force,
            dynamics::jacobian(model, &mut self.ws, q, b, &Vec3::zeros()),
        ) {
            if f.norm() > 1e-9 {
                let dx = f / f.norm() * distance;
                let jl = j.fixed_rows::<3>(0).into_owned();
                let a = jl * jl.transpose() + Mat3::identity() * 1e-4;
                if let Some(inv) = a.try_inverse() {
                    let dq = jl.transpose() * (inv * dx);
                    // Taken when it moves the origin by most of the distance.
                    if (jl * dq).norm() >= 0.5 * distance {
                        return dq;
                    }
                }
            }
        }
        // Along mu over the joints that carry body b. The contact is on b or beyond it (58),
        // and the step moves all of that rigidly: scaled so that no point of any collision
        // shape, nor any body origin, travels more than `distance` along the joint-space line.
        let mut dq = zero;
        let mut k = Some(b);
        while let Some(i) = k {
            dq[i] = out.mu[i];
            k = model.parent(i);
        }
        dynamics::forward_kinematics(model, &mut self.ws, q);
        let poses = self.ws.body_poses();
        // Bound on the speed of a ball (centre c, radius r) on `body` per unit step: a revolute
        // joint moves it by at most |c - o_i| + r per radian, a prismatic one 1 m per m.
        let travel = |c: Vec3, r: f64, body: usize| {
            let mut sum = 0.0;
            let mut k = Some(body);
            while let Some(i) = k {
                let lever = if model.kind(i) == JointType::Prismatic {
                    1.0
                } else {
                    (c - poses[i].trans).norm() + r
                };
                sum += dq[i].abs() * lever;
                k = model.parent(i);
            }
            sum
        };
        let shapes = self.env.world.links.iter().map(|l| {
            let c = poses[l.body].act_point(&l.placement.trans);
            travel(c, l.bound, l.body)
        });
        let origins = (0..model.dof()).map(|k| travel(poses[k].trans, 0.0, k));
        let reach = shapes.chain(origins).fold(0.0f64, f64::max);
        if !(reach > 0.0 && reach.is_finite()) {
            return zero;
        }
        dq * (distance / reach)
    }

    /// The controller's motor torque for the measured state `mx`, from the model it knows: the
    /// robot and its tool, not the payload (which it carries as an unknown load, as the
    /// monitors do). The profile's `motor_torque_limit` is not applied (see its doc).
    fn command(&mut self, t: f64, mx: &SimState<N>, desired: &Desired<N>) -> JointVector<N> {
        self.controller
            .torque(&self.nominal_robot.model, &mut self.ws, t, mx, desired)
    }

    /// Plays the whole scenario, calling `on_sample` for every sample (and `progress(k, total)`).
    pub fn run(
        &mut self,
        mut on_sample: impl FnMut(&RunSample<N>),
        progress: impl FnMut(usize, usize),
    ) {
        self.run_while(
            |s| {
                on_sample(s);
                true
            },
            progress,
        );
    }

    /// [`Runner::run`] until `on_sample` returns false (an interrupt, say): the simulation
    /// stops at that sample. Returns the number of samples played.
    pub fn run_while(
        &mut self,
        mut on_sample: impl FnMut(&RunSample<N>) -> bool,
        mut progress: impl FnMut(usize, usize),
    ) -> usize {
        let total = self.samples();
        let h = self.sample_period / self.substeps as f64;
        let mut tau_m = JointVector::<N>::zeros();
        let mut outputs = Vec::with_capacity(self.monitors.len());
        for k in 0..total {
            let t = k as f64 * self.sample_period;
            let x = self.sim.state;
            let tau_j = if self.sim.is_flexible() {
                self.sim.joint_torque(&x)
            } else {
                tau_m
            };
            // Ground truth at the sample: contacts at the current state.
            self.env.t = t;
            let tau_ext =
                ExternalTorque::<N>::tau_ext(&mut self.env, &self.sim.model, &mut self.ws, t, &x);
            let contacts = self.env.world.contacts.clone();
            let desired = self.trajectory.sample(t);
            // Controller on the measured state with the model it knows; outside the effects
            // window the ideal chain and the nominal link friction are used (and the monitors
            // get that model too).
            let inside = in_window(self.window, t);
            // The nonideal chain samples every time (its delays and filters run on); the ideal
            // one, stateless, only when it is used.
            let nonideal = self.sensors.measure(t, &x, &tau_j, &tau_m);
            let mut measured = if inside {
                nonideal
            } else {
                self.ideal_sensors.measure(t, &x, &tau_j, &tau_m)
            };
            self.sim.params.link_friction = if inside {
                self.link_friction.1
            } else {
                self.link_friction.0
            };
            let mx = SimState {
                q: measured.q,
                qd: measured.qd,
                theta: measured.theta,
                theta_dot: measured.theta_dot,
            };
            tau_m = self.command(t, &mx, &desired);
            // The motor torque as measured: the command, with the chain's noise inside the
            // effects window (drawn on every sample, so the window moves no other draw).
            let noisy = self.sensors.motor_torque(&tau_m);
            measured.tau_m = if inside { noisy } else { tau_m };
            if !self.sim.is_flexible() {
                measured.tau_j = measured.tau_m;
            }
            measured.q_des = desired.0;
            measured.qd_des = desired.1;
            measured.qdd_des = desired.2;
            outputs.clear();
            let monitor_robot = if inside {
                &self.monitor_robot
            } else {
                &self.nominal_robot
            };
            let mut fire = None;
            for (i, m) in self.monitors.iter_mut().enumerate() {
                match m.step(monitor_robot, &mut self.ws, &measured, &self.surfaces) {
                    Ok(o) => {
                        if Some(i) == self.reaction_monitor
                            && self.reaction_time.is_none()
                            && o.detection.is_some_and(|d| d.collision)
                        {
                            fire = Some(o);
                        }
                        outputs.push(o);
                    }
                    Err(_) => outputs.push(MonitorOutput {
                        mu: JointVector::from_element(f64::NAN),
                        scalar: m.is_scalar(),
                        detection: None,
                        isolation: None,
                        wrench: None,
                    }),
                }
            }
            // The reaction acts from the next sample: this sample's command is the one the
            // monitors have just stepped with (recomputing it here, as the runner used to,
            // drove the next interval with a torque no monitor saw).
            if let Some(o) = fire {
                self.reaction_time = Some(t);
                self.react(t, &mx.q, &desired, &o);
            }
            let go_on = on_sample(&RunSample {
                measured,
                truth: Truth {
                    state: x,
                    // A rigid robot's joint torque is the command that acts from this sample
                    // on (it used to be the previous sample's).
                    tau_j: if self.sim.is_flexible() { tau_j } else { tau_m },
                    tau_ext,
                    contacts,
                },
                outputs: outputs.clone(),
            });
            progress(k, total);
            if !go_on {
                return k + 1;
            }
            if k + 1 == total {
                break;
            }
            for s in 0..self.substeps {
                self.env.t = t + s as f64 * h;
                // One clock for the sample and its stages (not a sum of substeps).
                self.sim.t = self.env.t;
                self.sim.step(h, &tau_m, &mut self.env);
                self.env.world.advance(h);
                let x = self.sim.state;
                let tau_j = if self.sim.is_flexible() {
                    self.sim.joint_torque(&x)
                } else {
                    tau_m
                };
                self.sensors.advance(h, &x, &tau_j);
            }
        }
        total
    }

    /// Plays the scenario and keeps every sample.
    pub fn collect(&mut self) -> Vec<RunSample<N>> {
        let mut out = Vec::with_capacity(self.samples());
        self.run(|s| out.push(s.clone()), |_, _| {});
        out
    }
}
