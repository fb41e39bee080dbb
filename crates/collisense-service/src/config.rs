//! `collisense serve --config FILE.toml`: the robot model, the one monitor it runs, its
//! thresholds, and how the service waits and records.
//!
//! ```toml
//! robot = "../robots/lwr4.urdf"      # relative to this file; profile beside it by default
//! service = "collisense"             # prefix of the iceoryx2 service names
//! thresholds_file = "thresholds.toml" # optional, from `collisense calibrate` (with --friction
//!                                    # also the monitor's fitted friction correction)
//! record = "serve.mcap"              # optional: inputs and outputs to MCAP
//!
//! [monitor]                          # one [[monitor]] table of a monitors file
//! method = "momentum_observer"
//! gain = 50.0
//! torque = "joint"
//! thresholds = { fraction_of_torque_limit = 0.05 }
//! isolation = true
//! ```

use std::path::{Path, PathBuf};

use collisense_model::monitors::{CalibrationFile, Method, MonitorConfig};
use collisense_model::{LoadError, Robot};
use serde::Deserialize;

use crate::messages::MAX_DOF;

/// How the service waits for input.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Wait {
    /// Sleep on the `<prefix>/input` event (publishers notify it after sending), and poll
    /// every `poll_us` for publishers that do not: no CPU burnt while idle.
    #[default]
    Event,
    /// Busy-poll the subscriber: lowest latency, one core fully used.
    Spin,
}

/// The service configuration file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServeConfig {
    /// URDF of the robot (relative to the config file).
    pub robot: PathBuf,
    /// Robot profile TOML (default: `name.profile.toml` beside the URDF, if it exists).
    #[serde(default)]
    pub profile: Option<PathBuf>,
    /// Prefix of the service names.
    #[serde(default = "default_prefix")]
    pub service: String,
    /// Calibrated thresholds (`[thresholds]` name = [...]) from `collisense calibrate`.
    #[serde(default)]
    pub thresholds_file: Option<PathBuf>,
    /// Record inputs and outputs to this MCAP file.
    #[serde(default)]
    pub record: Option<PathBuf>,
    /// A step of time longer than this is a jump \[ms\]: the sample after it is held back
    /// (`bad_time`) and the next one, within `max_gap_ms` of it, starts the observer again.
    /// It must exceed the publisher's period, or every sample is refused.
    #[serde(default = "default_max_gap_ms")]
    pub max_gap_ms: f64,
    /// How to wait for input.
    #[serde(default)]
    pub wait: Wait,
    /// Poll period when waiting on the event \[us\].
    #[serde(default = "default_poll_us")]
    pub poll_us: u64,
    /// The monitor.
    pub monitor: MonitorConfig,
}

fn default_prefix() -> String {
    "collisense".into()
}
fn default_max_gap_ms() -> f64 {
    100.0
}
fn default_poll_us() -> u64 {
    1000
}

fn err(file: &str, element: &str, message: impl Into<String>) -> LoadError {
    LoadError::new(file, None, element, message.into())
}

impl ServeConfig {
    /// Parses a configuration; relative paths are resolved against `base` (the file's
    /// directory); `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str, base: &Path) -> Result<Self, LoadError> {
        let mut c: ServeConfig =
            toml::from_str(text).map_err(|e| LoadError::from_toml(file, text, &e))?;
        let abs = |p: &Path| -> PathBuf {
            if p.is_absolute() {
                p.to_owned()
            } else {
                base.join(p)
            }
        };
        let robot = c.robot.clone();
        c.robot = abs(&robot);
        c.profile = c.profile.as_deref().map(abs);
        c.thresholds_file = c.thresholds_file.as_deref().map(abs);
        c.record = c.record.as_deref().map(abs);
        if c.service.is_empty() || c.service.len() > 200 {
            return Err(err(
                file,
                "service",
                "must be a non-empty name of at most 200 characters",
            ));
        }
        if !(c.max_gap_ms.is_finite() && c.max_gap_ms > 0.0) {
            return Err(err(file, "max_gap_ms", "must be > 0"));
        }
        if c.poll_us == 0 || c.poll_us > 1_000_000 {
            return Err(err(file, "poll_us", "must be in 1..=1000000"));
        }
        if c.monitor.method == Method::InverseDynamics {
            return Err(err(
                file,
                "monitor.method",
                "inverse_dynamics needs the desired trajectory, which the joint-state message does not carry; use momentum_observer",
            ));
        }
        Ok(c)
    }

    /// Reads a configuration file.
    pub fn from_file(path: &Path) -> Result<Self, LoadError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&file, "", format!("cannot read: {e}")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_str_named(&text, &file, base)
    }

    /// The monitor's name (its `name`, else the method's).
    pub fn monitor_name(&self) -> String {
        self.monitor.label()
    }

    /// Loads the robot: URDF plus profile (given, or beside the URDF).
    pub fn load_robot(&self) -> Result<Robot<MAX_DOF>, LoadError> {
        let profile = self.profile.clone().or_else(|| {
            let p = Robot::<MAX_DOF>::profile_path_for(&self.robot);
            p.exists().then_some(p)
        });
        Robot::<MAX_DOF>::from_urdf(&self.robot, profile.as_deref())
    }

    /// The robot's URDF and profile as text, for recordings (so that replay needs no `--robot`).
    pub fn robot_source(&self) -> Option<collisense_log::RobotSource> {
        let profile = self.profile.clone().or_else(|| {
            let p = Robot::<MAX_DOF>::profile_path_for(&self.robot);
            p.exists().then_some(p)
        });
        collisense_log::RobotSource::from_files(&self.robot, profile.as_deref())
    }

    /// The monitor configuration with the calibrated thresholds applied (if a file is given)
    /// for a robot of `dof` joints.
    pub fn monitor_config(&self, file: &str, dof: usize) -> Result<MonitorConfig, LoadError> {
        let mut m = self.monitor.clone();
        if let Some(path) = &self.thresholds_file {
            let tf = path.display().to_string();
            let text = std::fs::read_to_string(path)
                .map_err(|e| err(&tf, "", format!("cannot read: {e}")))?;
            let t = CalibrationFile::from_str_named(&text, &tf)?;
            let name = self.monitor_name();
            // The thresholds, and the fitted friction correction if the file has one.
            if !t.apply(&name, &mut m, dof, &tf)? {
                return Err(err(
                    &tf,
                    "thresholds",
                    format!(
                        "no thresholds for monitor \"{name}\" (found: {})",
                        t.thresholds.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        }
        if m.thresholds.is_none() {
            return Err(err(
                file,
                "monitor.thresholds",
                "a detecting service needs thresholds (in [monitor] or a thresholds_file)",
            ));
        }
        Ok(m)
    }
}
