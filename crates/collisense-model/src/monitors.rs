//! Monitor sets from configuration: which methods to run on a robot, with gains, thresholds,
//! detection, isolation and identification (a `[[monitor]]` table each, TOML). Used alike by
//! the simulator's scenarios, `collisense replay` and `collisense serve`.

use collisense_core::detection::{Detection, Detector, ThresholdPolicy};
use collisense_core::identification::{DampingConfig, WrenchEstimate, virtual_wrist_sensor};
use collisense_core::isolation::{Isolation, LinkSurface, isolate};
use collisense_core::monitor::{
    AbsoluteTorque, Acceleration, DirectEstimation, EnergyForm, EnergyObserver, FrictionCorrection,
    Integration, InverseDynamics, MomentumObserver, MotorFrictionObserver, TorqueChange,
    TotalMomentumObserver, VelocityObserver,
};
use collisense_core::spatial::Transform;
use collisense_core::{JointState, JointVector, SampleError, TorqueSource, Workspace};
use serde::Deserialize;

use crate::Robot;
use crate::error::LoadError;

/// A number for every joint or one per joint.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum PerJoint {
    /// The same value on every joint.
    Scalar(f64),
    /// One value per joint (model order).
    List(Vec<f64>),
}

impl PerJoint {
    /// As a joint vector of `n` entries.
    pub fn resolve<const N: usize>(&self, n: usize, what: &str) -> Result<JointVector<N>, String> {
        match self {
            PerJoint::Scalar(x) => Ok(JointVector::from_element(*x)),
            PerJoint::List(v) if v.len() == n => Ok(JointVector::from_fn(|i, _| {
                v.get(i).copied().unwrap_or(0.0)
            })),
            PerJoint::List(v) => Err(format!(
                "`{what}` has {} entries, the robot has {n} joints",
                v.len()
            )),
        }
    }
}

/// Detection thresholds: explicit values, or a fraction of the profile's torque limits
/// (`0.05 tau_J,max` in Sec. VII-E).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ThresholdSpec {
    /// Values [N m].
    Values(PerJoint),
    /// `{ fraction_of_torque_limit = 0.05 }`.
    Fraction {
        /// Fraction of `torque_limit`.
        fraction_of_torque_limit: f64,
    },
}

/// The monitoring methods, by their names in the survey.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Momentum observer (46); with `torque = "joint"` the link momentum observer (67).
    MomentumObserver,
    /// Velocity observer (38).
    VelocityObserver,
    /// Energy observer, kinetic form (28).
    EnergyObserver,
    /// Energy observer, total energy (26).
    EnergyObserverTotal,
    /// Total momentum observer (70).
    TotalMomentumObserver,
    /// Direct estimation (31) with the acceleration differentiated at `cutoff_hz`.
    DirectEstimation,
    /// Inverse dynamics (33)-(34).
    InverseDynamics,
    /// Absolute torque (Table I).
    AbsoluteTorque,
    /// Torque change (Table I).
    TorqueChange,
    /// Motor-side friction residual (ref. \[67\]).
    MotorFrictionObserver,
}

impl Method {
    /// True for the energy observers (26)/(28), whose monitoring signal is one number: one
    /// threshold stands for every joint.
    pub fn is_scalar(self) -> bool {
        matches!(self, Method::EnergyObserver | Method::EnergyObserverTotal)
    }
}

/// One `[[monitor]]` table.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MonitorConfig {
    /// Label (defaults to the method name).
    pub name: Option<String>,
    /// Method.
    pub method: Method,
    /// Gain `K_O` [1/s] (not used by algebraic methods).
    #[serde(default = "default_gain")]
    pub gain: PerJoint,
    /// `"motor"` (tau_m) or `"joint"` (tau_J).
    #[serde(default = "default_torque")]
    pub torque: String,
    /// `"trapezoid"` or `"zoh"` (observers of (46)/(67)/(70)).
    #[serde(default = "default_integration")]
    pub integration: String,
    /// Collision thresholds (upper level).
    pub thresholds: Option<ThresholdSpec>,
    /// Contact thresholds (lower level); default: the collision thresholds.
    pub contact_thresholds: Option<ThresholdSpec>,
    /// Consecutive samples above threshold that confirm a collision.
    #[serde(default = "default_debounce")]
    pub debounce: u32,
    /// Run isolation (58), (61), (63)-(64) on detection.
    #[serde(default)]
    pub isolation: bool,
    /// Link of the virtual wrist sensor (66) to identify the wrench at, if any.
    pub wrench_link: Option<String>,
    /// Filter cut-off for differentiated signals \[Hz\] (direct estimation, torque change).
    #[serde(default)]
    pub cutoff_hz: f64,
    /// A friction model `tau_F^` subtracted from the driving torque (Sec. V), if any.
    pub friction_correction: Option<FrictionCorrectionConfig>,
}

/// `friction_correction = { coulomb = 0.5, viscous = 0.0, smoothing = 0.02,
/// velocity_filter_hz = 5.0 }`: the parameters of [`FrictionCorrection`], per joint or one
/// for all (from the robot's data sheet, or fitted from a collision-free run with
/// `collisense_core::monitor::FrictionFit`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrictionCorrectionConfig {
    /// Coulomb levels `F_c` [N m].
    pub coulomb: PerJoint,
    /// Viscous coefficients `F_v` [N m s/rad] (default 0).
    #[serde(default = "zero_per_joint")]
    pub viscous: PerJoint,
    /// Smoothing velocity `v_s` of `tanh(v / v_s)` [rad/s].
    #[serde(default = "default_friction_smoothing")]
    pub smoothing: f64,
    /// Low pass on the link velocity the model reads \[Hz\].
    #[serde(default = "default_friction_filter_hz")]
    pub velocity_filter_hz: f64,
}

impl Default for FrictionCorrectionConfig {
    /// No friction (zero law), with the default smoothing and velocity filter.
    fn default() -> Self {
        FrictionCorrectionConfig {
            coulomb: zero_per_joint(),
            viscous: zero_per_joint(),
            smoothing: DEFAULT_FRICTION_SMOOTHING,
            velocity_filter_hz: DEFAULT_FRICTION_FILTER_HZ,
        }
    }
}

fn zero_per_joint() -> PerJoint {
    PerJoint::Scalar(0.0)
}
/// Default smoothing velocity of the friction correction [rad/s]: about twice the noise of a
/// link velocity differentiated from `q^` (25) at 1 kHz and low-passed at 5 Hz.
pub const DEFAULT_FRICTION_SMOOTHING: f64 = 0.02;
/// Default low pass of the friction correction's velocity \[Hz\].
pub const DEFAULT_FRICTION_FILTER_HZ: f64 = 5.0;
fn default_friction_smoothing() -> f64 {
    DEFAULT_FRICTION_SMOOTHING
}
fn default_friction_filter_hz() -> f64 {
    DEFAULT_FRICTION_FILTER_HZ
}

impl MonitorConfig {
    /// The monitor's label: its `name`, else the method's (what outputs and calibration
    /// files are keyed by).
    pub fn label(&self) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| format!("{:?}", self.method))
    }
}

fn default_gain() -> PerJoint {
    PerJoint::Scalar(25.0)
}
fn default_torque() -> String {
    "motor".into()
}
fn default_integration() -> String {
    "trapezoid".into()
}
fn default_debounce() -> u32 {
    1
}

/// What `collisense calibrate` writes: `[thresholds]` (monitor name = per-joint values) and,
/// with `--friction`, one `[friction_correction.<monitor name>]` table per monitor with the
/// fitted link friction. Read back by `collisense replay --thresholds` and by the service's
/// `thresholds_file`; [`CalibrationFile::apply`] puts both into a monitor's configuration.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Collision thresholds by monitor name.
    #[serde(default)]
    pub thresholds: std::collections::BTreeMap<String, Vec<f64>>,
    /// Fitted friction corrections by monitor name.
    #[serde(default)]
    pub friction_correction: std::collections::BTreeMap<String, FrictionCorrectionConfig>,
}

impl CalibrationFile {
    /// Parses calibration text; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<Self, LoadError> {
        toml::from_str(text).map_err(|e| LoadError::from_toml(file, text, &e))
    }

    /// Sets `m`'s thresholds and friction correction to the file's entries for `name`, where
    /// it has them, for a robot of `dof` joints; returns whether it had thresholds for it.
    /// An entry of the wrong length is an error naming `file` (this file) and its table.
    pub fn apply(
        &self,
        name: &str,
        m: &mut MonitorConfig,
        dof: usize,
        file: &str,
    ) -> Result<bool, LoadError> {
        let per_joint = |table: String, key: &str, p: &PerJoint| match p {
            PerJoint::List(v) if v.len() != dof => Err(LoadError::new(
                file,
                None,
                table,
                format!(
                    "`{key}` has {} entries, the robot has {dof} joints",
                    v.len()
                ),
            )),
            _ => Ok(()),
        };
        let table = |t: &str| format!("[{t}.{}]", toml_key(name));
        if let Some(f) = self.friction_correction.get(name) {
            per_joint(table("friction_correction"), "coulomb", &f.coulomb)?;
            per_joint(table("friction_correction"), "viscous", &f.viscous)?;
            m.friction_correction = Some(f.clone());
        }
        match self.thresholds.get(name) {
            Some(v) if v.iter().any(|x| !(x.is_finite() && *x > 0.0)) => Err(LoadError::new(
                file,
                None,
                "[thresholds]",
                format!(
                    "`{}` = {v:?}: thresholds must be finite and > 0",
                    toml_key(name)
                ),
            )),
            Some(v) => {
                // An energy observer's signal is one number: `calibrate` writes its one
                // threshold, which stands for every joint.
                let v = match v[..] {
                    [x] if m.method.is_scalar() => PerJoint::Scalar(x),
                    _ => PerJoint::List(v.clone()),
                };
                per_joint("[thresholds]".into(), &toml_key(name), &v)?;
                m.thresholds = Some(ThresholdSpec::Values(v));
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// The file's TOML text, under a `# header` comment line.
    pub fn to_toml(&self, header: &str) -> String {
        // Shortest decimals that read back to the same f64.
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let key = toml_key;
        let mut text = format!("# {header}\n[thresholds]\n");
        for (k, v) in &self.thresholds {
            text += &format!("{} = [{}]\n", key(k), list(v));
        }
        for (k, f) in &self.friction_correction {
            let per_joint = |p: &PerJoint| match p {
                PerJoint::Scalar(x) => format!("{x:?}"),
                PerJoint::List(v) => format!("[{}]", list(v)),
            };
            text += &format!(
                "\n[friction_correction.{}]\ncoulomb = {}\nviscous = {}\nsmoothing = {:?}\nvelocity_filter_hz = {:?}\n",
                key(k),
                per_joint(&f.coulomb),
                per_joint(&f.viscous),
                f.smoothing,
                f.velocity_filter_hz
            );
        }
        text
    }
}

/// `k` as a TOML key: bare where the name allows it, else a TOML basic string.
fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_owned()
    } else {
        toml::Value::String(k.to_owned()).to_string()
    }
}

/// A whole monitor file: `[[monitor]]` tables.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MonitorsFile {
    /// The monitors.
    #[serde(default)]
    pub monitor: Vec<MonitorConfig>,
}

impl MonitorsFile {
    /// Parses monitor configuration text; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<Self, LoadError> {
        toml::from_str(text).map_err(|e| LoadError::from_toml(file, text, &e))
    }
}

#[derive(Clone)]
enum Core<const N: usize> {
    Momentum(MomentumObserver<N>),
    Velocity(VelocityObserver<N>),
    Energy(EnergyObserver<N>),
    TotalMomentum(TotalMomentumObserver<N>),
    Direct(DirectEstimation<N>),
    Inverse(InverseDynamics<N>),
    Absolute(AbsoluteTorque<N>),
    Change(TorqueChange<N>),
    MotorFriction(MotorFrictionObserver<N>),
}

/// What one monitor says about one sample.
#[derive(Clone, Copy, Debug)]
pub struct MonitorOutput<const N: usize> {
    /// The monitoring signal (scalar methods fill entry 0).
    pub mu: JointVector<N>,
    /// True for scalar methods (energy observers).
    pub scalar: bool,
    /// Detection state (when thresholds are set).
    pub detection: Option<Detection<N>>,
    /// Isolation at the sample (when enabled and a collision is latched).
    pub isolation: Option<Isolation<N>>,
    /// Identified wrench at the wrench link (when set and a collision is latched).
    pub wrench: Option<WrenchEstimate>,
}

/// A running monitor: method, detector, isolation and identification settings.
pub struct Monitor<const N: usize> {
    /// Label.
    pub name: String,
    /// Method.
    pub method: Method,
    core: Core<N>,
    detector: Option<Detector<N>>,
    thresholds: Option<JointVector<N>>,
    isolation: bool,
    wrench: Option<(usize, Transform)>,
    gain: JointVector<N>,
    friction: Option<FrictionCorrection<N>>,
}

impl<const N: usize> Monitor<N> {
    /// Builds a monitor for `robot` from its configuration.
    pub fn new(
        robot: &Robot<N>,
        c: &MonitorConfig,
        file: &str,
        index: usize,
    ) -> Result<Self, LoadError> {
        let n = robot.model.dof();
        let el = format!("[[monitor]] #{}", index + 1);
        let err = |m: String| LoadError::new(file, None, &el, m);
        // A scalar method (an energy observer) has one gain and a threshold on its power-like
        // signal: a per-joint list or a fraction of a torque limit would be dropped or
        // meaningless.
        if c.method.is_scalar() {
            if let PerJoint::List(v) = &c.gain {
                if v.len() != 1 {
                    return Err(err(format!(
                        "`gain` of an energy observer is one number, not {} entries",
                        v.len()
                    )));
                }
            }
            for (key, t) in [
                ("thresholds", &c.thresholds),
                ("contact_thresholds", &c.contact_thresholds),
            ] {
                if let Some(ThresholdSpec::Fraction { .. }) = t {
                    return Err(err(format!(
                        "`{key}` of an energy observer is a power [W], not a fraction of a torque limit"
                    )));
                }
                if let Some(ThresholdSpec::Values(PerJoint::List(v))) = t {
                    if v.len() != 1 {
                        // Only the first entry was used.
                        return Err(err(format!(
                            "`{key}` of an energy observer is one power [W], not {} entries",
                            v.len()
                        )));
                    }
                }
            }
        }
        // Observers whose driving torques are fixed by their law read no `torque`.
        if matches!(
            c.method,
            Method::TotalMomentumObserver | Method::MotorFrictionObserver
        ) && c.torque != default_torque()
        {
            let why = if c.method == Method::TotalMomentumObserver {
                "total momentum observer (70): it is driven by the motor torque tau_m"
            } else {
                "motor friction observer: it reads both tau_m and tau_J"
            };
            return Err(err(format!("`torque` does not apply to the {why}")));
        }
        let gain: JointVector<N> = match (&c.gain, c.method.is_scalar()) {
            (PerJoint::List(v), true) => JointVector::from_element(v[0]),
            (g, _) => g.resolve(n, "gain").map_err(err)?,
        };
        let torque = match c.torque.as_str() {
            "motor" => TorqueSource::Motor,
            "joint" => TorqueSource::Joint,
            other => {
                return Err(err(format!(
                    "`torque` must be \"motor\" or \"joint\", got \"{other}\""
                )));
            }
        };
        let integration = match c.integration.as_str() {
            "trapezoid" => Integration::Trapezoid,
            "zoh" => Integration::ZeroOrderHold,
            other => {
                return Err(err(format!(
                    "`integration` must be \"trapezoid\" or \"zoh\", got \"{other}\""
                )));
            }
        };
        let profile = robot.profile_or_rigid();
        let motor_inertia = JointVector::<N>::from_fn(|i, _| {
            profile.joints.get(i).map_or(0.0, |j| j.motor_inertia)
        });
        let m = &robot.model;
        let se = |e: SampleError| err(e.to_string());
        // The motor-side observers' error: the profile's missing B, or else what the observer
        // says (a bad gain used to be reported as a missing B too).
        let needs_motor_inertia = |e: SampleError| {
            if (0..n).any(|i| !(motor_inertia[i] > 0.0)) {
                err("needs motor_inertia > 0 in the profile".into())
            } else {
                se(e)
            }
        };
        // The motor-side observers add B theta_dot to the link momentum: on a model that already
        // carries B as armature (a rigid geared robot, (M + B) qdd + ... = tau) they would
        // count it twice.
        if matches!(
            c.method,
            Method::TotalMomentumObserver | Method::MotorFrictionObserver
        ) && (0..n).any(|i| robot.model.armature(i) > 0.0)
        {
            return Err(err(
                "needs a flexible-joint robot: this one is rigid and its model carries the motor \
                 inertia B as armature, so there is no motor side to observe apart from the link \
                 (use momentum_observer with torque = \"motor\")"
                    .into(),
            ));
        }
        let core = match c.method {
            Method::MomentumObserver => Core::Momentum(
                MomentumObserver::new(m, gain, torque)
                    .map_err(se)?
                    .with_integration(integration),
            ),
            Method::VelocityObserver => {
                Core::Velocity(VelocityObserver::new(m, gain, torque).map_err(se)?)
            }
            Method::EnergyObserver => Core::Energy(
                EnergyObserver::new(gain[0], EnergyForm::Kinetic, torque)
                    .map_err(se)?
                    .with_integration(integration),
            ),
            Method::EnergyObserverTotal => Core::Energy(
                EnergyObserver::new(gain[0], EnergyForm::Total, torque)
                    .map_err(se)?
                    .with_integration(integration),
            ),
            Method::TotalMomentumObserver => Core::TotalMomentum(
                TotalMomentumObserver::new(m, gain, motor_inertia)
                    .map_err(needs_motor_inertia)?
                    .with_integration(integration),
            ),
            Method::DirectEstimation => Core::Direct(
                DirectEstimation::new(
                    torque,
                    Acceleration::Differentiated {
                        cutoff_hz: c.cutoff_hz,
                    },
                )
                .map_err(se)?,
            ),
            Method::InverseDynamics => Core::Inverse(InverseDynamics::new(torque)),
            Method::AbsoluteTorque => Core::Absolute(AbsoluteTorque::new(torque)),
            Method::TorqueChange => {
                Core::Change(TorqueChange::new(torque, c.cutoff_hz).map_err(se)?)
            }
            Method::MotorFrictionObserver => Core::MotorFriction(
                MotorFrictionObserver::new(m, gain, motor_inertia)
                    .map_err(needs_motor_inertia)?
                    .with_integration(integration),
            ),
        };
        // A scalar method's threshold is one number (on its "joint" 0).
        let dof = if c.method.is_scalar() { 1 } else { n };
        let resolve = |t: &ThresholdSpec, what: &str| -> Result<JointVector<N>, LoadError> {
            match t {
                ThresholdSpec::Values(v) => v.resolve(dof, what).map_err(err),
                ThresholdSpec::Fraction {
                    fraction_of_torque_limit,
                } => {
                    let mut out = JointVector::<N>::zeros();
                    for i in 0..n {
                        let lim = profile.joints.get(i).map_or(0.0, |j| j.torque_limit);
                        if lim <= 0.0 {
                            return Err(err(format!(
                                "`{what}` as a fraction of the torque limit needs `torque_limit` for joint {} in the profile",
                                robot.joint_names[i]
                            )));
                        }
                        out[i] = fraction_of_torque_limit * lim;
                    }
                    Ok(out)
                }
            }
        };
        // A threshold that is not a positive number would flag a collision on every sample
        // (the detector's test is `!(|mu| <= threshold)`).
        let positive = |v: JointVector<N>, what: &str| match (0..dof)
            .find(|&i| !(v[i].is_finite() && v[i] > 0.0))
        {
            Some(i) => Err(err(format!(
                "`{what}` must be finite and > 0: {} on joint {}",
                v[i], robot.joint_names[i]
            ))),
            None => Ok(v),
        };
        let thresholds = c
            .thresholds
            .as_ref()
            .map(|t| resolve(t, "thresholds").and_then(|v| positive(v, "thresholds")))
            .transpose()?;
        let contact = c
            .contact_thresholds
            .as_ref()
            .map(|t| {
                resolve(t, "contact_thresholds").and_then(|v| positive(v, "contact_thresholds"))
            })
            .transpose()?;
        if let (Some(hi), Some(lo)) = (&thresholds, &contact) {
            if let Some(i) = (0..dof).find(|&i| hi[i] < lo[i]) {
                return Err(err(format!(
                    "`contact_thresholds` must not exceed `thresholds`: {} > {} on joint {}",
                    lo[i], hi[i], robot.joint_names[i]
                )));
            }
        }
        let detector = thresholds.map(|hi| {
            let lo = contact.unwrap_or(hi);
            Detector::new(dof, ThresholdPolicy::two_level(lo, hi), c.debounce)
        });
        let wrench = match &c.wrench_link {
            Some(l) => {
                let f = robot.link(l).ok_or_else(|| {
                    err(format!("`wrench_link` \"{l}\" is not a link of the robot"))
                })?;
                let b = f
                    .body
                    .ok_or_else(|| err(format!("`wrench_link` \"{l}\" is on the fixed base")))?;
                Some((b, f.placement))
            }
            None => None,
        };
        let friction = match &c.friction_correction {
            Some(_) if c.method == Method::MotorFrictionObserver => {
                return Err(err(
                    "`friction_correction` does not apply to the motor friction observer, which estimates the motor friction itself and reads no tau_f".into(),
                ));
            }
            Some(f) => Some(
                FrictionCorrection::new(
                    n,
                    f.coulomb
                        .resolve(n, "friction_correction.coulomb")
                        .map_err(err)?,
                    f.viscous
                        .resolve(n, "friction_correction.viscous")
                        .map_err(err)?,
                    f.smoothing,
                    f.velocity_filter_hz,
                )
                .map_err(|e| err(format!("`friction_correction`: {e}")))?,
            ),
            None => None,
        };
        Ok(Monitor {
            name: c.label(),
            method: c.method,
            core,
            detector,
            thresholds,
            isolation: c.isolation,
            wrench,
            gain,
            friction,
        })
    }

    /// The collision thresholds, if set.
    pub fn thresholds(&self) -> Option<&JointVector<N>> {
        self.thresholds.as_ref()
    }

    /// The observer gains.
    pub fn gain(&self) -> &JointVector<N> {
        &self.gain
    }

    /// True if the method's residual tends to minus the unmodelled friction in free motion
    /// (`mu -> tau_ext - tau_F`): the observers and the model-based estimations, whose link
    /// friction `collisense calibrate --friction` can fit. Not the torque heuristics (their
    /// signal is the torque or its rate), the energy observers (scalar) or the motor friction
    /// observer (its output is the motor friction itself).
    pub fn residual_is_minus_friction(&self) -> bool {
        matches!(
            self.method,
            Method::MomentumObserver
                | Method::VelocityObserver
                | Method::TotalMomentumObserver
                | Method::DirectEstimation
                | Method::InverseDynamics
        )
    }

    /// True for scalar monitoring signals.
    pub fn is_scalar(&self) -> bool {
        matches!(self.core, Core::Energy(_))
    }

    /// Forgets the state and clears the detection latch.
    pub fn reset(&mut self) {
        self.reset_observer();
        if let Some(d) = &mut self.detector {
            d.reset();
        }
    }

    /// The friction correction, if configured.
    pub fn friction_correction(&self) -> Option<&FrictionCorrection<N>> {
        self.friction.as_ref()
    }

    /// Forgets the method's state (the next sample initialises it); keeps the latch.
    pub fn reset_observer(&mut self) {
        if let Some(f) = &mut self.friction {
            f.reset();
        }
        match &mut self.core {
            Core::Momentum(o) => o.reset(),
            Core::Velocity(o) => o.reset(),
            Core::Energy(o) => o.reset(),
            Core::TotalMomentum(o) => o.reset(),
            Core::Direct(o) => o.reset(),
            Core::Inverse(o) => o.reset(),
            Core::Absolute(o) => o.reset(),
            Core::Change(o) => o.reset(),
            Core::MotorFriction(o) => o.reset(),
        }
    }

    /// [`Monitor::reset_observer`], then [`Monitor::step`] on `s`, as one: a refused `s` leaves
    /// the method as it was before, so a refused sample starts nothing. The method's state is
    /// copied for this (fixed-size, no allocation).
    pub fn restart_step(
        &mut self,
        robot: &Robot<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
        surfaces: &[LinkSurface],
    ) -> Result<MonitorOutput<N>, SampleError> {
        let before = (self.core.clone(), self.friction.clone());
        self.reset_observer();
        let out = self.step(robot, ws, s, surfaces);
        if out.is_err() {
            (self.core, self.friction) = before;
        }
        out
    }

    /// Clears only the detection latch.
    pub fn reset_detection(&mut self) {
        if let Some(d) = &mut self.detector {
            d.reset();
        }
    }

    /// One sample through the method, the detector and (on a latched collision) isolation and
    /// identification. `surfaces` are the link surfaces for the push/pull candidates.
    pub fn step(
        &mut self,
        robot: &Robot<N>,
        ws: &mut Workspace<N>,
        s: &JointState<N>,
        surfaces: &[LinkSurface],
    ) -> Result<MonitorOutput<N>, SampleError> {
        let m = &robot.model;
        // The friction correction adds to any tau_F^ the sample brings; it advances only when
        // the method accepts the sample, so a refused sample leaves the monitor untouched.
        let mut friction = self.friction.clone();
        let corrected;
        let s = match &mut friction {
            Some(f) => {
                let tau_f = f.step(s.t, &s.qd)?;
                corrected = JointState {
                    tau_f: s.tau_f + tau_f,
                    ..*s
                };
                &corrected
            }
            None => s,
        };
        let (mu, scalar) = match &mut self.core {
            Core::Momentum(o) => (*o.step(m, ws, s)?, false),
            Core::Velocity(o) => (*o.step(m, ws, s)?, false),
            Core::Energy(o) => (JointVector::from_element(o.step(m, ws, s)?), true),
            Core::TotalMomentum(o) => (*o.step(m, ws, s)?, false),
            Core::Direct(o) => (*o.step(m, ws, s)?, false),
            Core::Inverse(o) => (*o.step(m, ws, s)?, false),
            Core::Absolute(o) => (*o.step(m, s)?, false),
            Core::Change(o) => (*o.step(m, s)?, false),
            Core::MotorFriction(o) => (*o.step(m, s)?, false),
        };
        self.friction = friction;
        let mut out = MonitorOutput {
            mu,
            scalar,
            detection: None,
            isolation: None,
            wrench: None,
        };
        if let Some(d) = &mut self.detector {
            let det = *d.step(s.t, &mu, &s.qd, &s.qdd);
            out.detection = Some(det);
            if det.collision && !scalar {
                let cfg = DampingConfig::default();
                if self.isolation {
                    if let Some(th) = &self.thresholds {
                        out.isolation = Some(isolate(m, ws, &s.q, &mu, th, surfaces, &cfg)?);
                    }
                }
                if let Some((b, x)) = &self.wrench {
                    out.wrench = Some(
                        virtual_wrist_sensor(
                            m,
                            ws,
                            &s.q,
                            *b,
                            x,
                            &mu,
                            self.thresholds.as_ref(),
                            &cfg,
                        )?
                        .0,
                    );
                }
            }
        }
        Ok(out)
    }
}

/// Refuses two monitors of one name: outputs, recordings and calibration files are keyed by
/// name, so they would overwrite (or interleave with) each other.
pub fn distinct_names(monitors: &[MonitorConfig], file: &str) -> Result<(), LoadError> {
    for (i, c) in monitors.iter().enumerate() {
        let name = c.label();
        if monitors[..i].iter().any(|d| d.label() == name) {
            return Err(LoadError::new(
                file,
                None,
                format!("[[monitor]] #{}", i + 1),
                format!("a second monitor named \"{name}\" (give each its own `name`)"),
            ));
        }
    }
    Ok(())
}

/// Builds every monitor of a file for `robot`.
pub fn monitors_from_file<const N: usize>(
    robot: &Robot<N>,
    f: &MonitorsFile,
    file: &str,
) -> Result<Vec<Monitor<N>>, LoadError> {
    if f.monitor.is_empty() {
        return Err(LoadError::new(file, None, "", "no [[monitor]] table"));
    }
    distinct_names(&f.monitor, file)?;
    f.monitor
        .iter()
        .enumerate()
        .map(|(i, c)| Monitor::new(robot, c, file, i))
        .collect()
}
