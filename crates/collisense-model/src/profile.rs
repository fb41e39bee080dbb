//! The robot profile: what a URDF cannot say (joint elasticity, motor inertia, friction,
//! torque limits, sensors), read from a TOML file beside the URDF and validated on load.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::LoadError;

/// Friction on one side of a joint: `tau_F(v) = (F_c + F_s exp(-(v/v_s)^2)) sign(v) + F_v v`
/// (Coulomb, Stribeck, viscous), in N m (N for prismatic joints).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    /// Coulomb level `F_c` [N m].
    pub coulomb: f64,
    /// Viscous coefficient `F_v` [N m s/rad].
    pub viscous: f64,
    /// Stribeck breakaway excess `F_s` above Coulomb [N m].
    pub stribeck_torque: f64,
    /// Stribeck velocity `v_s` [rad/s].
    pub stribeck_velocity: f64,
}

/// A friction table as written: every key optional, `[defaults]` fills the gaps key by key.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFriction {
    coulomb: Option<f64>,
    viscous: Option<f64>,
    stribeck_torque: Option<f64>,
    stribeck_velocity: Option<f64>,
}

impl RawFriction {
    /// This table's keys, then `defaults`' (a joint's `viscous` alone keeps the defaults'
    /// `coulomb`), then zero.
    fn over(specific: Option<RawFriction>, defaults: Option<RawFriction>) -> Friction {
        let (s, d) = (specific.unwrap_or_default(), defaults.unwrap_or_default());
        let pick = |a: Option<f64>, b: Option<f64>| a.or(b).unwrap_or(0.0);
        Friction {
            coulomb: pick(s.coulomb, d.coulomb),
            viscous: pick(s.viscous, d.viscous),
            stribeck_torque: pick(s.stribeck_torque, d.stribeck_torque),
            stribeck_velocity: pick(s.stribeck_velocity, d.stribeck_velocity),
        }
    }
}

/// Per-joint parameters as written (every key optional; `[defaults]` fills the gaps).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    stiffness: Option<f64>,
    damping: Option<f64>,
    motor_inertia: Option<f64>,
    gear_ratio: Option<f64>,
    torque_limit: Option<f64>,
    motor_torque_limit: Option<f64>,
    torque_sensor_range: Option<f64>,
    motor_friction: Option<RawFriction>,
    link_friction: Option<RawFriction>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSource {
    #[allow(dead_code)]
    notes: Option<String>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfile {
    gravity: Option<[f64; 3]>,
    #[allow(dead_code)]
    source: Option<RawSource>,
    #[serde(default)]
    defaults: RawJoint,
    #[serde(default)]
    joints: BTreeMap<String, RawJoint>,
    #[serde(default)]
    sensors: Sensors,
}

/// Resolved parameters of one movable joint (SI units, link side).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointProfile {
    /// Joint stiffness `K_J` [N m/rad]; 0 for a rigid joint (14).
    pub stiffness: f64,
    /// Joint damping `D_J` [N m s/rad] (13).
    pub damping: f64,
    /// Motor inertia reflected to the link side `B` [kg m^2] (15).
    pub motor_inertia: f64,
    /// Gear ratio (motor turns per link turn).
    pub gear_ratio: f64,
    /// Joint torque limit `tau_J,max` [N m] (0: unknown).
    pub torque_limit: f64,
    /// Motor torque limit [N m] (0: unknown). Recorded, not enforced: the simulator does not
    /// clamp its commands to it (the LWR's stop of Fig. 15 asks far more of its drives than
    /// the profile's estimate; see the simulator's `Runner` doc).
    pub motor_torque_limit: f64,
    /// Full scale of the joint torque sensor [N m] (0: unknown).
    pub torque_sensor_range: f64,
    /// Motor-side friction `tau_F,theta` (15).
    pub motor_friction: Friction,
    /// Link-side friction `tau_F,q` (13).
    pub link_friction: Friction,
    /// True if a profile file sets no `link_friction` for this joint (neither in its table
    /// nor in `[defaults]`): [`crate::Robot::apply_profile`] then keeps the URDF's
    /// `<dynamics>`. False for a profile built in code, whose `link_friction` is kept.
    pub link_friction_unset: bool,
}

/// Sensor specifications and nonidealities (the survey's Sec. VII-B list).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensors {
    /// Motor encoder increments per motor revolution (0: ideal).
    pub motor_encoder_increments: u32,
    /// Cut-off of the first-order filter on theta \[Hz\] (0: none).
    pub position_filter_hz: f64,
    /// Uniform joint torque noise amplitude +- [N m].
    pub joint_torque_noise: f64,
    /// Joint torque sensor hysteresis width [N m].
    pub joint_torque_hysteresis: f64,
    /// Joint torque quantisation bits over +- the sensor range (0: ideal).
    pub joint_torque_bits: u32,
    /// Cut-off of the first-order filter on tau_J \[Hz\] (0: none).
    pub joint_torque_filter_hz: f64,
    /// Cut-off of the filter on the differentiated link velocity \[Hz\] (0: none).
    pub velocity_filter_hz: f64,
    /// Harmonic-drive ripple amplitude at twice motor speed [N m].
    pub harmonic_drive_ripple: f64,
    /// Delay of theta \[s\].
    pub position_delay: f64,
    /// Delay of tau_J \[s\].
    pub joint_torque_delay: f64,
    /// Uniform motor torque noise amplitude +- [N m].
    pub motor_torque_noise: f64,
}

/// The longest measurement delay a profile may give [s].
pub const MAX_SENSOR_DELAY: f64 = 1.0;

impl Sensors {
    fn validate(&self, file: &str) -> Result<(), LoadError> {
        for (k, v) in [
            ("position_filter_hz", self.position_filter_hz),
            ("joint_torque_noise", self.joint_torque_noise),
            ("joint_torque_hysteresis", self.joint_torque_hysteresis),
            ("joint_torque_filter_hz", self.joint_torque_filter_hz),
            ("velocity_filter_hz", self.velocity_filter_hz),
            ("harmonic_drive_ripple", self.harmonic_drive_ripple),
            ("position_delay", self.position_delay),
            ("joint_torque_delay", self.joint_torque_delay),
            ("motor_torque_noise", self.motor_torque_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(LoadError::new(
                    file,
                    None,
                    "[sensors]",
                    format!("`{k}` must be finite and >= 0, got {v}"),
                ));
            }
        }
        // The simulator holds a delay as a line of samples; beyond a second it is no sensor.
        for (k, v) in [
            ("position_delay", self.position_delay),
            ("joint_torque_delay", self.joint_torque_delay),
        ] {
            if v > MAX_SENSOR_DELAY {
                return Err(LoadError::new(
                    file,
                    None,
                    "[sensors]",
                    format!("`{k}` must be at most {MAX_SENSOR_DELAY} s, got {v}"),
                ));
            }
        }
        if self.joint_torque_bits > 32 {
            return Err(LoadError::new(
                file,
                None,
                "[sensors]",
                "`joint_torque_bits` must be at most 32",
            ));
        }
        Ok(())
    }
}

/// A validated robot profile, resolved per movable joint in model order.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Gravity override (world frame), if the profile sets one.
    pub gravity: Option<[f64; 3]>,
    /// Per joint, in model order.
    pub joints: Vec<JointProfile>,
    /// Sensor specifications.
    pub sensors: Sensors,
}

impl Profile {
    /// A rigid profile with every parameter zero (what a URDF alone implies).
    pub fn rigid(n: usize) -> Self {
        Profile {
            gravity: None,
            joints: vec![
                JointProfile {
                    gear_ratio: 1.0,
                    ..Default::default()
                };
                n
            ],
            sensors: Sensors::default(),
        }
    }

    /// True if any joint has a finite stiffness (a flexible-joint robot, (13)-(17)).
    pub fn is_flexible(&self) -> bool {
        self.joints.iter().any(|j| j.stiffness > 0.0)
    }

    /// Reads and validates a profile for the movable joints `joint_names` (model order).
    pub fn from_file(path: &Path, joint_names: &[String]) -> Result<Self, LoadError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| LoadError::new(&file, None, "", format!("cannot read: {e}")))?;
        Self::from_str_named(&text, &file, joint_names)
    }

    /// Parses and validates profile text; `file` names it in errors.
    pub fn from_str_named(
        text: &str,
        file: &str,
        joint_names: &[String],
    ) -> Result<Self, LoadError> {
        let raw: RawProfile =
            toml::from_str(text).map_err(|e| LoadError::from_toml(file, text, &e))?;
        if let Some(g) = raw.gravity {
            if !g.iter().all(|x| x.is_finite()) {
                return Err(LoadError::new(
                    file,
                    None,
                    "gravity",
                    "must be three finite numbers",
                ));
            }
        }
        raw.sensors.validate(file)?;
        for name in raw.joints.keys() {
            if !joint_names.iter().any(|j| j == name) {
                return Err(LoadError::new(
                    file,
                    line_of(text, &format!("[joints.{name}")),
                    format!("[joints.{name}]"),
                    format!(
                        "'{name}' is not a movable joint of the URDF (movable joints: {})",
                        joint_names.join(", ")
                    ),
                ));
            }
        }
        let mut joints = Vec::with_capacity(joint_names.len());
        for name in joint_names {
            let specific = raw.joints.get(name).cloned().unwrap_or_default();
            let d = &raw.defaults;
            let pick = |a: Option<f64>, b: Option<f64>, default: f64| a.or(b).unwrap_or(default);
            let jp = JointProfile {
                stiffness: pick(specific.stiffness, d.stiffness, 0.0),
                damping: pick(specific.damping, d.damping, 0.0),
                motor_inertia: pick(specific.motor_inertia, d.motor_inertia, 0.0),
                gear_ratio: pick(specific.gear_ratio, d.gear_ratio, 1.0),
                torque_limit: pick(specific.torque_limit, d.torque_limit, 0.0),
                motor_torque_limit: pick(specific.motor_torque_limit, d.motor_torque_limit, 0.0),
                torque_sensor_range: pick(specific.torque_sensor_range, d.torque_sensor_range, 0.0),
                motor_friction: RawFriction::over(specific.motor_friction, d.motor_friction),
                link_friction: RawFriction::over(specific.link_friction, d.link_friction),
                link_friction_unset: specific.link_friction.is_none() && d.link_friction.is_none(),
            };
            // Where a value came from: the joint's own table when it sets the key, else
            // [defaults] (a bad default is named there, with its line, not under the joint).
            let whence = |key: &str, own: bool| -> (String, Option<u32>) {
                let table = if own {
                    format!("[joints.{name}]")
                } else {
                    "[defaults]".to_owned()
                };
                let line = key_line(text, &table, key);
                (table, line)
            };
            let for_joint = |own: bool| {
                if own {
                    String::new()
                } else {
                    format!(" (for joint '{name}')")
                }
            };
            let sp = &specific;
            for (k, v, own) in [
                ("stiffness", jp.stiffness, sp.stiffness),
                ("damping", jp.damping, sp.damping),
                ("motor_inertia", jp.motor_inertia, sp.motor_inertia),
                ("torque_limit", jp.torque_limit, sp.torque_limit),
                (
                    "motor_torque_limit",
                    jp.motor_torque_limit,
                    sp.motor_torque_limit,
                ),
                (
                    "torque_sensor_range",
                    jp.torque_sensor_range,
                    sp.torque_sensor_range,
                ),
            ]
            .map(|(k, v, own)| (k, v, own.is_some()))
            {
                if !(v.is_finite() && v >= 0.0) {
                    let (element, line) = whence(k, own);
                    return Err(LoadError::new(
                        file,
                        line,
                        &element,
                        format!("`{k}` must be finite and >= 0, got {v}{}", for_joint(own)),
                    ));
                }
            }
            if !(jp.gear_ratio.is_finite() && jp.gear_ratio > 0.0) {
                let own = specific.gear_ratio.is_some();
                let (element, line) = whence("gear_ratio", own);
                return Err(LoadError::new(
                    file,
                    line,
                    &element,
                    format!(
                        "`gear_ratio` must be > 0, got {}{}",
                        jp.gear_ratio,
                        for_joint(own)
                    ),
                ));
            }
            if jp.damping > 0.0 && jp.stiffness == 0.0 {
                // D_J acts between motor and link (13); a rigid joint has no such spring.
                let own = specific.damping.is_some();
                let (element, line) = whence("damping", own);
                return Err(LoadError::new(
                    file,
                    line,
                    &element,
                    format!(
                        "`damping` is the joint damping D_J of an elastic joint (13) and needs \
                         `stiffness` > 0; for a rigid joint use `link_friction.viscous`{}",
                        for_joint(own)
                    ),
                ));
            }
            if jp.stiffness > 0.0 && jp.motor_inertia <= 0.0 {
                // Named where the stiffness is set: that is what asks for a motor inertia.
                let own = specific.stiffness.is_some();
                let (element, line) = whence("stiffness", own);
                return Err(LoadError::new(
                    file,
                    line,
                    &element,
                    format!(
                        "a flexible joint (stiffness > 0) needs `motor_inertia` > 0 (15){}",
                        for_joint(own)
                    ),
                ));
            }
            // Friction fills key by key from [defaults]: each value is named where it is set.
            for (key, merged, raw_own) in [
                (
                    "motor_friction",
                    &jp.motor_friction,
                    specific.motor_friction,
                ),
                ("link_friction", &jp.link_friction, specific.link_friction),
            ] {
                let own =
                    |f: fn(&RawFriction) -> Option<f64>| raw_own.as_ref().and_then(f).is_some();
                let fields: [(&str, f64, bool); 4] = [
                    ("coulomb", merged.coulomb, own(|f| f.coulomb)),
                    ("viscous", merged.viscous, own(|f| f.viscous)),
                    (
                        "stribeck_torque",
                        merged.stribeck_torque,
                        own(|f| f.stribeck_torque),
                    ),
                    (
                        "stribeck_velocity",
                        merged.stribeck_velocity,
                        own(|f| f.stribeck_velocity),
                    ),
                ];
                for (k, v, own) in fields {
                    if !(v.is_finite() && v >= 0.0) {
                        let (table, line) = whence(key, own);
                        return Err(LoadError::new(
                            file,
                            line,
                            format!("{table}.{key}"),
                            format!("`{k}` must be finite and >= 0, got {v}{}", for_joint(own)),
                        ));
                    }
                }
                if merged.stribeck_torque > 0.0 && merged.stribeck_velocity <= 0.0 {
                    // Named where the Stribeck torque is set: that is what asks for a velocity.
                    let own = fields[2].2;
                    let (table, line) = whence(key, own);
                    return Err(LoadError::new(
                        file,
                        line,
                        format!("{table}.{key}"),
                        format!(
                            "`stribeck_velocity` must be > 0 when `stribeck_torque` is set{}",
                            for_joint(own)
                        ),
                    ));
                }
            }
            joints.push(jp);
        }
        // Elastic joints (13)-(17) or rigid ones (5), not both: a stiffness forgotten on one
        // joint made the robot elastic and dropped the motor inertia of the rest.
        let elastic = joints.iter().filter(|j| j.stiffness > 0.0).count();
        if elastic > 0 && elastic < joints.len() {
            let k = joints.iter().position(|j| j.stiffness == 0.0).unwrap_or(0);
            let name = joint_names.get(k).map_or("", String::as_str);
            let table = format!("[joints.{name}]");
            return Err(LoadError::new(
                file,
                key_line(text, &table, "stiffness"),
                &table,
                format!(
                    "{elastic} of {} joints have a `stiffness` and '{name}' has none: a \
                     profile's joints are all elastic or all rigid",
                    joints.len()
                ),
            ));
        }
        Ok(Profile {
            gravity: raw.gravity,
            joints,
            sensors: raw.sensors,
        })
    }
}

/// The line of `key` in the TOML table `table` (`[joints.j1]`): the key's own line inside the
/// table, or a sub-table `[joints.j1.key]`, else the table's header (1-based).
fn key_line(text: &str, table: &str, key: &str) -> Option<u32> {
    let inner = table.trim_start_matches('[').trim_end_matches(']');
    let lines: Vec<&str> = text.lines().map(str::trim_start).collect();
    let is_key = |l: &str| {
        l.strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    };
    let header = lines.iter().position(|l| l.starts_with(table));
    if let Some(h) = header {
        if let Some(k) = lines[h + 1..]
            .iter()
            .take_while(|l| !l.starts_with('['))
            .position(|l| is_key(l))
        {
            return Some((h + 1 + k) as u32 + 1);
        }
    }
    let sub = format!("[{inner}.{key}]");
    lines
        .iter()
        .position(|l| l.starts_with(&sub))
        .or(header)
        .map(|i| i as u32 + 1)
}

fn line_of(text: &str, needle: &str) -> Option<u32> {
    text.lines()
        .position(|l| l.trim_start().starts_with(needle))
        .map(|i| i as u32 + 1)
}
