//! The JSON messages of every channel and their JSON schemas (Foxglove reads both as they
//! are: schema encoding `jsonschema`, message encoding `json`, times as `{sec, nsec}`).

use collisense_core::{JointState, JointVector};
use serde::{Deserialize, Serialize};

/// JSON has no NaN or infinity: non-finite numbers are written as `null` and read back as
/// NaN, so a monitor that outputs NaN for a rejected sample still makes a readable file.
mod nonfinite {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    fn opt(x: f64) -> Option<f64> {
        x.is_finite().then_some(x)
    }

    pub fn f64_ser<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        opt(*x).serialize(s)
    }
    pub fn f64_de<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    pub mod vec {
        use super::*;
        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(v.iter().map(|&x| opt(x)))
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            Ok(Vec::<Option<f64>>::deserialize(d)?
                .into_iter()
                .map(|x| x.unwrap_or(f64::NAN))
                .collect())
        }
    }

    pub mod arr3 {
        use super::*;
        pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
            v.map(opt).serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
            Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|x| x.unwrap_or(f64::NAN)))
        }
    }

    pub mod opt_arr3 {
        use super::*;
        pub fn serialize<S: Serializer>(v: &Option<[f64; 3]>, s: S) -> Result<S::Ok, S::Error> {
            v.map(|a| a.map(opt)).serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
            Ok(Option::<[Option<f64>; 3]>::deserialize(d)?
                .map(|a| a.map(|x| x.unwrap_or(f64::NAN))))
        }
    }
}

/// A time stamp as Foxglove expects it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stamp {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds.
    pub nsec: u32,
}

impl JointStateMsg {
    /// The six arrays (q, qd, theta, theta_dot, tau_m, tau_j), in message order.
    pub fn arrays(&self) -> [&Vec<f64>; 6] {
        [
            &self.q,
            &self.qd,
            &self.theta,
            &self.theta_dot,
            &self.tau_m,
            &self.tau_j,
        ]
    }

    /// The names of [`JointStateMsg::arrays`], in their order.
    pub const ARRAY_NAMES: [&'static str; 6] = ["q", "qd", "theta", "theta_dot", "tau_m", "tau_j"];

    /// [`JointStateMsg::arrays`], to fill in place.
    pub fn arrays_mut(&mut self) -> [&mut Vec<f64>; 6] {
        [
            &mut self.q,
            &mut self.qd,
            &mut self.theta,
            &mut self.theta_dot,
            &mut self.tau_m,
            &mut self.tau_j,
        ]
    }

    /// The sample time \[s\]: the exact one when recorded, else the stamp.
    pub fn time(&self) -> f64 {
        self.t.unwrap_or_else(|| self.timestamp.secs())
    }

    /// The first `n` joints as a core [`JointState`], with the service's rule for arrays a
    /// message leaves empty (a ROS `sensor_msgs/JointState` without efforts, say): `q` and
    /// `qd` are needed and so is one of the torques; a missing `theta` is `q`, `theta_dot`
    /// is `qd`, and each torque stands in for the other. What is missing is named, never
    /// read as zeros (a zero torque against a moving arm is a collision that is not there).
    pub fn to_joint_state<const N: usize>(&self, n: usize) -> Result<JointState<N>, String> {
        let no_torque = self.tau_m.is_empty() && self.tau_j.is_empty();
        let missing: Vec<&str> = [
            (self.q.is_empty(), "q"),
            (self.qd.is_empty(), "qd (ROS velocity)"),
            (no_torque, "a torque (tau_m or tau_j; ROS effort)"),
        ]
        .into_iter()
        .filter_map(|(gone, what)| gone.then_some(what))
        .collect();
        if !missing.is_empty() {
            return Err(format!(
                "the sample at {:.6} s lacks {}",
                self.time(),
                missing.join(" and ")
            ));
        }
        let v = |x: &Vec<f64>| {
            JointVector::<N>::from_fn(|i, _| {
                if i < n {
                    x.get(i).copied().unwrap_or(0.0)
                } else {
                    0.0
                }
            })
        };
        let or = |a: &Vec<f64>, b: &Vec<f64>| if a.is_empty() { v(b) } else { v(a) };
        Ok(JointState {
            t: self.time(),
            q: v(&self.q),
            qd: v(&self.qd),
            theta: or(&self.theta, &self.q),
            theta_dot: or(&self.theta_dot, &self.qd),
            tau_m: or(&self.tau_m, &self.tau_j),
            tau_j: or(&self.tau_j, &self.tau_m),
            ..JointState::default()
        })
    }
}

impl Stamp {
    /// From seconds (clamped at 0).
    pub fn from_secs(t: f64) -> Self {
        let t = if t.is_finite() && t > 0.0 { t } else { 0.0 };
        Stamp::from_nanos((t * 1e9).round() as u64)
    }

    /// From nanoseconds, exactly (the inverse of [`Stamp::nanos`]).
    pub fn from_nanos(ns: u64) -> Self {
        Stamp {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// In seconds.
    pub fn secs(&self) -> f64 {
        self.sec as f64 + self.nsec as f64 * 1e-9
    }

    /// In nanoseconds (the MCAP log time).
    pub fn nanos(&self) -> u64 {
        self.sec as u64 * 1_000_000_000 + self.nsec as u64
    }
}

/// `/joint_state`: one proprioceptive sample (joint names in the channel metadata).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointStateMsg {
    /// Sample time.
    pub timestamp: Stamp,
    /// The sample time in seconds as the monitors saw it (`timestamp` rounds to ns).
    #[serde(default)]
    pub t: Option<f64>,
    /// Link position q \[rad\].
    #[serde(with = "nonfinite::vec")]
    pub q: Vec<f64>,
    /// Link velocity qd [rad/s].
    #[serde(with = "nonfinite::vec")]
    pub qd: Vec<f64>,
    /// Motor position theta (link side) \[rad\].
    #[serde(with = "nonfinite::vec")]
    pub theta: Vec<f64>,
    /// Motor velocity [rad/s].
    #[serde(with = "nonfinite::vec")]
    pub theta_dot: Vec<f64>,
    /// Motor torque tau_m [N m].
    #[serde(with = "nonfinite::vec")]
    pub tau_m: Vec<f64>,
    /// Joint torque tau_J [N m].
    #[serde(with = "nonfinite::vec")]
    pub tau_j: Vec<f64>,
}

/// A wrench with its per-axis bounds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchMsg {
    /// Link whose frame it is expressed at.
    pub link: String,
    /// Force \[N\] (world-aligned).
    #[serde(with = "nonfinite::arr3")]
    pub force: [f64; 3],
    /// Moment [N m].
    #[serde(with = "nonfinite::arr3")]
    pub moment: [f64; 3],
    /// Per-axis force bound \[N\].
    #[serde(with = "nonfinite::arr3")]
    pub force_bound: [f64; 3],
    /// Per-axis moment bound [N m].
    #[serde(with = "nonfinite::arr3")]
    pub moment_bound: [f64; 3],
    /// Jacobian rank.
    pub rank: u32,
    /// Condition number.
    #[serde(
        serialize_with = "nonfinite::f64_ser",
        deserialize_with = "nonfinite::f64_de"
    )]
    pub condition: f64,
}

/// `/monitor/<name>`: one monitor's output.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MonitorMsg {
    /// Sample time.
    pub timestamp: Stamp,
    /// The monitoring signal mu (one entry for scalar methods).
    #[serde(with = "nonfinite::vec")]
    pub residual: Vec<f64>,
    /// Some joint above its contact level.
    pub contact: bool,
    /// Collision latched.
    pub collision: bool,
    /// Joints that crossed the collision level.
    pub collision_joints: Vec<bool>,
    /// Time of the first crossing \[s\].
    pub collision_time: Option<f64>,
    /// The isolated contact link (58).
    pub contact_link: Option<String>,
    /// Whether the flagged joints were consistent with one contact.
    pub consistent: bool,
    /// Wrench at the contact link (61) or at the wrench link (66).
    pub wrench: Option<WrenchMsg>,
    /// Push candidate A (world) \[m\].
    #[serde(default, with = "nonfinite::opt_arr3")]
    pub push: Option<[f64; 3]>,
    /// Pull candidate B (world) \[m\].
    #[serde(default, with = "nonfinite::opt_arr3")]
    pub pull: Option<[f64; 3]>,
}

/// One contact of the simulator's ground truth.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactMsg {
    /// Link in contact.
    pub link: String,
    /// Point (world) \[m\].
    #[serde(with = "nonfinite::arr3")]
    pub point: [f64; 3],
    /// Force on the robot (world) \[N\].
    #[serde(with = "nonfinite::arr3")]
    pub force: [f64; 3],
}

/// `/ground_truth`: what the simulation knows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthMsg {
    /// Sample time.
    pub timestamp: Stamp,
    /// External joint torque tau_ext [N m].
    #[serde(with = "nonfinite::vec")]
    pub tau_ext: Vec<f64>,
    /// True link position.
    #[serde(with = "nonfinite::vec")]
    pub q: Vec<f64>,
    /// True link velocity.
    #[serde(with = "nonfinite::vec")]
    pub qd: Vec<f64>,
    /// Active contacts.
    pub contacts: Vec<ContactMsg>,
}

/// `/events`: detections, resets, reactions, notes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EventMsg {
    /// Time.
    pub timestamp: Stamp,
    /// `collision`, `reset`, `reaction`, `note`.
    pub kind: String,
    /// Monitor concerned, if any.
    pub monitor: Option<String>,
    /// Free text.
    pub text: String,
}

const STAMP: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}},"required":["sec","nsec"]}"#;

fn array(desc: &str) -> String {
    format!(
        r#"{{"type":"array","items":{{"type":["number","null"]}},"description":"{desc} (null: not a number)"}}"#
    )
}

/// JSON schema of [`JointStateMsg`].
pub fn joint_state_schema() -> String {
    format!(
        r#"{{"title":"collisense.JointState","type":"object","properties":{{"timestamp":{STAMP},"t":{{"type":["number","null"],"description":"sample time [s]"}},"q":{},"qd":{},"theta":{},"theta_dot":{},"tau_m":{},"tau_j":{}}},"required":["timestamp","q","qd","theta","theta_dot","tau_m","tau_j"]}}"#,
        array("link position [rad]"),
        array("link velocity [rad/s]"),
        array("motor position, link side [rad]"),
        array("motor velocity [rad/s]"),
        array("motor torque [N m]"),
        array("joint torque [N m]")
    )
}

fn vec3() -> &'static str {
    r#"{"type":"array","items":{"type":["number","null"]},"minItems":3,"maxItems":3}"#
}

/// JSON schema of [`MonitorMsg`].
pub fn monitor_schema() -> String {
    let v3 = vec3();
    let wrench = format!(
        r#"{{"type":["object","null"],"properties":{{"link":{{"type":"string"}},"force":{v3},"moment":{v3},"force_bound":{v3},"moment_bound":{v3},"rank":{{"type":"integer"}},"condition":{{"type":["number","null"]}}}}}}"#
    );
    format!(
        r#"{{"title":"collisense.Monitor","type":"object","properties":{{"timestamp":{STAMP},"residual":{},"contact":{{"type":"boolean"}},"collision":{{"type":"boolean"}},"collision_joints":{{"type":"array","items":{{"type":"boolean"}}}},"collision_time":{{"type":["number","null"]}},"contact_link":{{"type":["string","null"]}},"consistent":{{"type":"boolean"}},"wrench":{wrench},"push":{{"type":["array","null"],"items":{{"type":["number","null"]}}}},"pull":{{"type":["array","null"],"items":{{"type":["number","null"]}}}}}},"required":["timestamp","residual","contact","collision"]}}"#,
        array("monitoring signal mu")
    )
}

/// JSON schema of [`GroundTruthMsg`].
pub fn ground_truth_schema() -> String {
    let v3 = vec3();
    format!(
        r#"{{"title":"collisense.GroundTruth","type":"object","properties":{{"timestamp":{STAMP},"tau_ext":{},"q":{},"qd":{},"contacts":{{"type":"array","items":{{"type":"object","properties":{{"link":{{"type":"string"}},"point":{v3},"force":{v3}}}}}}}}},"required":["timestamp","tau_ext","contacts"]}}"#,
        array("external joint torque [N m]"),
        array("true link position [rad]"),
        array("true link velocity [rad/s]")
    )
}

/// JSON schema of [`EventMsg`].
pub fn event_schema() -> String {
    format!(
        r#"{{"title":"collisense.Event","type":"object","properties":{{"timestamp":{STAMP},"kind":{{"type":"string"}},"monitor":{{"type":["string","null"]}},"text":{{"type":"string"}}}},"required":["timestamp","kind","text"]}}"#
    )
}
