//! `collisense`: the command line of the collisense library.
//!
//! `demo` (the main job, built-in defaults), `simulate`, `replay`, `calibrate`, `figures`.
//! Long runs show a progress bar; `--quiet` and `--json` serve scripts; bad input exits with
//! status 2 and a one-line error, a failure while running with status 1.

// The argument types' doc comments are clap's `--help` text, printed as written: `[Hz]` and
// `<prefix>` are meant literally there, not as rustdoc links or HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use collisense_log::{RecordOptions, Recorder, RobotSource};
use collisense_model::monitors::{
    CalibrationFile, FrictionCorrectionConfig, MonitorsFile, PerJoint, ThresholdSpec,
};
use collisense_model::{LoadError, Robot};
use collisense_sim::experiments;
use collisense_sim::{RunSample, Runner, Scenario};
use indicatif::{ProgressBar, ProgressStyle};

mod assets;
mod plot;
mod record;
mod service;

use record::N;

#[derive(Parser)]
#[command(
    name = "collisense",
    version,
    about = "Robot collision detection, isolation and identification from proprioceptive signals"
)]
struct Cli {
    /// No progress bars, no tables.
    #[arg(long, global = true)]
    quiet: bool,
    /// Print the result as JSON on stdout.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

/// Encoding of the `/joint_state` channel.
#[derive(Clone, Copy, ValueEnum)]
enum JointStatesArg {
    /// JSON (any tool reads it).
    Json,
    /// CDR as collisense_msgs/msg/JointState: half the bytes of JSON per message, the fastest replay.
    Cdr,
}

impl JointStatesArg {
    fn encoding(self) -> collisense_log::JointStateEncoding {
        match self {
            JointStatesArg::Json => collisense_log::JointStateEncoding::Json,
            JointStatesArg::Cdr => collisense_log::JointStateEncoding::Cdr,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum CompressionArg {
    Zstd,
    Lz4,
    None,
}

#[derive(Subcommand)]
enum Command {
    /// The main job on built-in defaults: the flexible-joint LWR-like arm hits a head with
    /// link 4, every nonideality on, every monitor runs; prints a table, writes demo.mcap and
    /// demo.png.
    Demo {
        /// Output directory.
        #[arg(long, default_value = ".")]
        out: PathBuf,
    },
    /// Plays a scenario (a file, or a built-in name such as fig10_head_impact) into an MCAP file.
    Simulate {
        /// Scenario TOML file or built-in scenario name.
        #[arg(long)]
        scenario: String,
        /// Output MCAP file.
        #[arg(long)]
        out: PathBuf,
        /// Also write ROS 2 sensor_msgs/JointState and, for monitors that estimate a wrench,
        /// geometry_msgs/WrenchStamped (CDR).
        #[arg(long)]
        ros2: bool,
        /// Chunk compression.
        #[arg(long, value_enum, default_value = "zstd")]
        compression: CompressionArg,
        /// Encoding of the /joint_state channel.
        #[arg(long, value_enum, default_value = "json")]
        joint_states: JointStatesArg,
    },
    /// Runs monitors over a recording (ours, or any sensor_msgs/JointState MCAP).
    Replay {
        /// Input MCAP file.
        input: PathBuf,
        /// Monitor configuration ([[monitor]] tables).
        #[arg(long)]
        monitors: PathBuf,
        /// Thresholds (and fitted friction corrections) from `collisense calibrate`, by
        /// monitor name.
        #[arg(long)]
        thresholds: Option<PathBuf>,
        /// Robot URDF (default: the one stored in the recording).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Robot profile TOML (default: beside the URDF, or the stored one).
        #[arg(long)]
        profile: Option<PathBuf>,
        /// Output MCAP file with the monitor outputs.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Encoding of the /joint_state channel in --out.
        #[arg(long, value_enum, default_value = "json", requires = "out")]
        joint_states: JointStatesArg,
    },
    /// Thresholds mu_max + margin per joint from collision-free recordings.
    Calibrate {
        /// Collision-free recordings.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Monitors to replay (default: the monitor channels already in the recordings).
        #[arg(long)]
        monitors: Option<PathBuf>,
        /// Robot URDF for --monitors (default: the one stored in the recordings).
        #[arg(long, requires = "monitors")]
        robot: Option<PathBuf>,
        /// Margin added to mu_max (N m, or W for energy observers).
        #[arg(long, default_value_t = 0.5)]
        margin: f64,
        /// Also fit the link friction (Coulomb and viscous, least squares on the residual
        /// without correction) of each observer and model-based estimation (not the torque
        /// heuristics, energy or motor friction observers), and take their thresholds with
        /// that correction on. Needs --monitors.
        #[arg(long)]
        friction: bool,
        /// Output TOML.
        #[arg(long, default_value = "thresholds.toml")]
        out: PathBuf,
    },
    /// Answers every joint state on <prefix>/joint_state with the monitor's output on
    /// <prefix>/monitor (iceoryx2 shared memory), until SIGINT/SIGTERM.
    Serve {
        /// Service configuration (robot, monitor, thresholds, recording).
        #[arg(long)]
        config: PathBuf,
        /// Service name prefix (overrides the config's `service`).
        #[arg(long)]
        service: Option<String>,
        /// Record inputs and outputs to this MCAP file (overrides the config's `record`).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Record nothing, whatever the config's `record` says.
        #[arg(long, conflicts_with = "record")]
        no_record: bool,
        /// Answer with a bare echo (no computation): the transport's own latency.
        #[arg(long)]
        echo: bool,
    },
    /// Plays a scenario in real time and publishes its measured joint states on
    /// <prefix>/joint_state, as a controller would.
    Robot {
        /// Scenario TOML file or built-in scenario name.
        #[arg(long)]
        scenario: String,
        /// Service name prefix.
        #[arg(long, default_value = "collisense")]
        service: String,
        /// Real-time factor (2 = twice as fast as real time). The stamps stay the simulated
        /// times from the start on CLOCK_MONOTONIC, so at a speed above 1 they run ahead of
        /// the clock (the observers still integrate over the simulated time).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Seconds to wait for a service to subscribe before starting.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
    },
    /// Round trip of `serve` beside a bare iceoryx2 echo, then the rates it holds with zero loss.
    Latency {
        /// Service configuration.
        #[arg(long)]
        config: PathBuf,
        /// Seconds of each latency run.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Rate of the latency runs [Hz].
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// Rates of the zero-loss ramp [Hz] (`--rates 1000 2000` or `--rates 1000,2000`).
        #[arg(long, num_args = 1.., value_delimiter = ',', default_values_t = service::default_rates())]
        rates: Vec<f64>,
        /// Seconds at each rate of the ramp.
        #[arg(long, default_value_t = 5.0)]
        rate_seconds: f64,
        /// Directory for latency.md and latency.png.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Runs the survey's experiments: one PNG each and a Markdown report, paper beside ours.
    Figures {
        /// Output directory.
        #[arg(long, default_value = "figures")]
        out: PathBuf,
        /// Only these experiments (fig06, fig07, fig08, fig10, fig13, fig15_16, fig17, fig19).
        #[arg(long)]
        only: Vec<String>,
    },
}

/// An error and the exit status it deserves.
struct Failure {
    code: u8,
    message: String,
}

impl From<LoadError> for Failure {
    fn from(e: LoadError) -> Self {
        Failure {
            code: 2,
            message: e.to_string(),
        }
    }
}

impl From<collisense_log::LogError> for Failure {
    fn from(e: collisense_log::LogError) -> Self {
        Failure {
            // A recording that cannot be written is a runtime failure; the rest is the input.
            code: match e {
                collisense_log::LogError::Write { .. } => 1,
                _ => 2,
            },
            message: e.to_string(),
        }
    }
}

fn runtime(message: impl Into<String>) -> Failure {
    Failure {
        code: 1,
        message: message.into(),
    }
}

fn usage(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

struct Ui {
    quiet: bool,
    json: bool,
}

impl Ui {
    fn bar(&self, total: usize, what: &str) -> ProgressBar {
        if self.quiet || self.json {
            return ProgressBar::hidden();
        }
        let b = ProgressBar::new(total as u64);
        b.set_style(
            ProgressStyle::with_template("{msg:>24} [{bar:40}] {pos}/{len} ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_message(what.to_owned());
        b
    }
    fn say(&self, s: &str) {
        if !self.quiet && !self.json {
            out(s);
        }
    }
}

/// A line on stdout; a closed pipe (`| head -1`) is not an error.
fn out(s: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{s}");
}

/// The result as JSON on stdout.
fn print_json(v: &serde_json::Value) {
    out(&v.to_string());
}

/// SIGINT / SIGTERM: finish the recording, then stop.
fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, flag.clone());
    }
    flag
}

/// A scenario file or a built-in name, with its robot.
fn load_scenario(arg: &str) -> Result<(Scenario, Robot<N>, String), Failure> {
    let path = Path::new(arg);
    if path.is_file() {
        let sc = Scenario::from_file(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let (urdf, profile) = sc.robot_paths(base);
        if !urdf.is_file() {
            // Relative to the scenario's directory: a copied scenario loses its robot.
            return Err(usage(format!(
                "{}: robot = \"{}\": no file {}",
                path.display(),
                sc.robot,
                urdf.display()
            )));
        }
        sc.check_profile(base, &path.display().to_string())?;
        let robot = Robot::<N>::from_urdf(&urdf, profile.as_deref())?;
        Ok((sc, robot, path.display().to_string()))
    } else if arg.ends_with(".toml") {
        Err(usage(format!("{arg}: no such scenario file")))
    } else {
        let sc = assets::scenario(arg)?;
        let robot = assets::scenario_robot::<N>(&sc)?;
        Ok((sc, robot, format!("<builtin {arg}.toml>")))
    }
}

/// The URDF, profile and scenario text behind `load_scenario(arg)`, stored in recordings so
/// that `replay` needs no `--robot` and rebuilds the model the monitors used (tool, `rigid`).
fn scenario_robot_source(arg: &str, sc: &Scenario) -> Option<RobotSource> {
    let path = Path::new(arg);
    if path.is_file() {
        let (urdf, profile) = sc.robot_paths(path.parent().unwrap_or(Path::new(".")));
        let mut r = RobotSource::from_files(&urdf, profile.as_deref())?;
        r.scenario = std::fs::read_to_string(path).ok();
        Some(r)
    } else {
        assets::scenario_robot_source(arg, sc)
    }
}

/// `--profile`, or the profile beside the URDF if there is one.
fn profile_for(urdf: &Path, given: Option<&Path>) -> Option<PathBuf> {
    given
        .map(Path::to_path_buf)
        .or_else(|| Some(Robot::<N>::profile_path_for(urdf)).filter(|p| p.exists()))
}

/// What [`play`] played.
struct Played {
    /// The samples, if asked to keep them.
    samples: Vec<RunSample<N>>,
    /// Stopped by SIGINT / SIGTERM before the end.
    interrupted: bool,
    /// The time of the last sample played [s].
    simulated_s: f64,
}

/// Plays a runner, recording every stream; on a signal the simulation stops at the next
/// sample (the file is still finished).
fn play(
    ui: &Ui,
    runner: &mut Runner<N>,
    rec: Option<&mut Recorder<std::io::BufWriter<std::fs::File>>>,
    keep: bool,
    what: &str,
) -> Result<Played, Failure> {
    let stop = stop_flag();
    let bar = ui.bar(runner.samples(), what);
    let mut kept = Vec::new();
    let mut error: Option<String> = None;
    let mut stopped = false;
    let robot = runner.monitor_robot.clone();
    let names: Vec<String> = runner.monitors.iter().map(|m| m.name.clone()).collect();
    let n = robot.model.dof();
    let mut rec = rec;
    let mut latched = vec![false; names.len()];
    let mut last_t = 0.0;
    runner.run_while(
        |s| {
            if stop.load(Ordering::Relaxed) {
                stopped = true;
                return false;
            }
            last_t = s.measured.t;
            if let Some(r) = rec.as_deref_mut() {
                let t = s.measured.t;
                let mut res = r.joint_state(&record::joint_state(&s.measured, n));
                if res.is_ok() {
                    res = r.ground_truth(&record::truth(t, &s.truth, &robot));
                }
                for (k, o) in s.outputs.iter().enumerate() {
                    if res.is_ok() {
                        res = r.monitor(&names[k], &record::monitor(t, o, &robot));
                    }
                    if let Some(d) = o.detection {
                        if d.new_collision && !latched[k] {
                            latched[k] = true;
                            if res.is_ok() {
                                let joints: Vec<usize> = (0..n)
                                    .filter(|&i| d.collision_joints[i])
                                    .map(|i| i + 1)
                                    .collect();
                                res = r.event(&record::event(
                                    t,
                                    "collision",
                                    Some(&names[k]),
                                    format!("collision at joints {joints:?}"),
                                ));
                            }
                        }
                    }
                }
                if let Err(e) = res {
                    error = Some(e.to_string());
                    return false;
                }
            }
            if keep {
                kept.push(s.clone());
            }
            true
        },
        |k, _| {
            if k % 200 == 0 {
                bar.set_position(k as u64);
            }
        },
    );
    bar.finish_and_clear();
    if let Some(e) = error {
        return Err(runtime(e));
    }
    Ok(Played {
        samples: kept,
        interrupted: stopped,
        simulated_s: last_t,
    })
}

/// The exit status of a run stopped by SIGINT / SIGTERM (128 + SIGINT).
const INTERRUPTED: u8 = 130;

/// Refuses, before any work, an output directory that cannot be one: an existing file, or a
/// path under a file (`run.mcap/x`).
pub(crate) fn output_dir(dir: &Path) -> Result<(), Failure> {
    match dir.ancestors().find(|a| a.exists()) {
        Some(a) if !a.is_dir() && a == dir => Err(usage(format!(
            "{}: is a file, not a directory",
            dir.display()
        ))),
        Some(a) if !a.is_dir() => Err(usage(format!(
            "{}: {} is a file, not a directory",
            dir.display(),
            a.display()
        ))),
        _ => Ok(()),
    }
}

/// Refuses, before any work, an output file that cannot be written where it is asked: a
/// directory, or a file in a directory that does not exist.
fn output_file(path: &Path) -> Result<(), Failure> {
    if path.is_dir() {
        return Err(usage(format!("{}: is a directory", path.display())));
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(usage(format!(
            "{}: no directory {} to write it in",
            path.display(),
            parent.display()
        )));
    }
    Ok(())
}

/// Refuses an output that is one of the inputs: it would be truncated before it is read.
fn distinct_output(out: &Path, inputs: &[&Path]) -> Result<(), Failure> {
    let Ok(o) = out.canonicalize() else {
        return Ok(()); // not there yet: no input is it
    };
    for i in inputs {
        if i.canonicalize().is_ok_and(|i| i == o) {
            return Err(usage(format!(
                "{}: the output is also an input; write it elsewhere",
                out.display()
            )));
        }
    }
    Ok(())
}

fn simulate(
    ui: &Ui,
    scenario: &str,
    out: &Path,
    ros2: bool,
    compression: CompressionArg,
    joint_states: JointStatesArg,
) -> Result<serde_json::Value, Failure> {
    output_file(out)?;
    let (sc, robot, file) = load_scenario(scenario)?;
    let mut runner = Runner::new(&sc, robot.clone(), &file)?;
    let options = RecordOptions {
        compression: match compression {
            CompressionArg::Zstd => collisense_log::Compression::Zstd,
            CompressionArg::Lz4 => collisense_log::Compression::Lz4,
            CompressionArg::None => collisense_log::Compression::None,
        },
        ros2,
        robot: scenario_robot_source(scenario, &sc),
        joint_state_encoding: joint_states.encoding(),
    };
    if Path::new(scenario).is_file() {
        distinct_output(out, &[Path::new(scenario)])?;
    }
    let mut rec = Recorder::create(out, &robot.joint_names, &options)?;
    let t0 = Instant::now();
    let played = play(ui, &mut runner, Some(&mut rec), false, &sc.name)?;
    rec.finish()?;
    let wall = t0.elapsed().as_secs_f64();
    let (stopped, simulated) = (played.interrupted, played.simulated_s);
    if stopped {
        return Err(Failure {
            code: INTERRUPTED,
            message: format!(
                "simulate interrupted: {} holds the first {simulated:.3} of {} s (file finished)",
                out.display(),
                sc.duration
            ),
        });
    }
    ui.say(&format!(
        "{}: {simulated:.2} s simulated in {wall:.2} s ({:.0}x real time) -> {}",
        sc.name,
        simulated / wall,
        out.display(),
    ));
    Ok(
        serde_json::json!({"scenario": sc.name, "out": out.display().to_string(), "simulated_s": simulated, "wall_s": wall}),
    )
}

fn calibration_file(path: &Path) -> Result<CalibrationFile, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| usage(format!("{}: cannot read: {e}", path.display())))?;
    Ok(CalibrationFile::from_str_named(
        &text,
        &path.display().to_string(),
    )?)
}

fn monitors_config(path: &Path) -> Result<MonitorsFile, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| usage(format!("{}: cannot read: {e}", path.display())))?;
    Ok(MonitorsFile::from_str_named(
        &text,
        &path.display().to_string(),
    )?)
}

fn replay_robot(
    input: &Path,
    robot: Option<&Path>,
    profile: Option<&Path>,
    rec: &collisense_log::Recording,
) -> Result<Robot<N>, Failure> {
    let r = match (robot, &rec.robot) {
        (Some(urdf), _) => Robot::<N>::from_urdf(urdf, profile_for(urdf, profile).as_deref())?,
        // The robot stored in the recording (and --profile, if given, over its profile).
        (None, Some(src)) => {
            let base = Path::new(&src.name).parent().filter(|d| d.is_dir());
            let mut r = collisense_model::robot_from_urdf_str::<N>(&src.urdf, &src.name, base)?;
            let stored = src
                .profile
                .as_ref()
                .map(|text| (text.clone(), format!("{} (profile)", src.name)));
            let given = match profile {
                Some(p) => Some((
                    std::fs::read_to_string(p)
                        .map_err(|e| usage(format!("{}: cannot read: {e}", p.display())))?,
                    p.display().to_string(),
                )),
                None => None,
            };
            if let Some((text, file)) = given.or(stored) {
                let prof = collisense_model::Profile::from_str_named(&text, &file, &r.joint_names)?;
                r.apply_profile(prof, &file)?;
            }
            // A simulated recording's monitors knew the robot with the scenario's tool (and
            // as a rigid one, if it says so): without them the replayed residuals differed.
            match &src.scenario {
                Some(text) => {
                    let file = format!("{} (scenario)", src.name);
                    let sc = Scenario::from_str_named(text, &file)?;
                    collisense_sim::known_robot(&sc, &r, &file)?
                }
                None => r,
            }
        }
        (None, None) => {
            return Err(usage(format!(
                "{}: this recording does not carry its robot: pass --robot URDF",
                input.display()
            )));
        }
    };
    Ok(r)
}

/// Runs `monitors` over every joint state of `states` as they are decoded; calls `each` for
/// every monitor and sample (sample index, the joint state, monitor index, its output or
/// `None` if it refused the sample), which returns whether to go on. Returns how many samples
/// some monitor refused. A sample without an array the monitors need (no `q`, `qd` or torque:
/// a ROS bag without efforts, say) is refused by all of them, never read as zeros; `input`
/// names the file in the warning that says so, and when no sample is complete that is an error.
fn replay_into(
    robot: &Robot<N>,
    states: collisense_log::JointStateStream,
    monitors: &mut [collisense_model::monitors::Monitor<N>],
    bar: &ProgressBar,
    mut each: impl FnMut(
        usize,
        &collisense_log::JointStateMsg,
        usize,
        Option<&collisense_model::monitors::MonitorOutput<N>>,
    ) -> bool,
) -> Result<usize, Failure> {
    let n = robot.model.dof();
    let mut ws = collisense_core::Workspace::<N>::new();
    let surfaces = robot.link_surfaces(true);
    let mut refused = 0;
    let (mut incomplete, mut first_incomplete) = (0usize, None);
    let file = states.name().to_owned();
    let total = states.len;
    states.for_each(|k, m| {
        let s = match m.to_joint_state::<N>(n) {
            Ok(s) => s,
            Err(why) => {
                incomplete += 1;
                first_incomplete.get_or_insert(why);
                refused += 1;
                return (0..monitors.len()).fold(true, |go_on, i| go_on & each(k, m, i, None));
            }
        };
        let mut go_on = true;
        let mut any_refused = false;
        for (i, mon) in monitors.iter_mut().enumerate() {
            match mon.step(robot, &mut ws, &s, &surfaces) {
                Ok(o) => go_on &= each(k, m, i, Some(&o)),
                Err(_) => {
                    any_refused = true;
                    go_on &= each(k, m, i, None);
                }
            }
        }
        refused += usize::from(any_refused);
        if k % 1000 == 0 {
            bar.set_position(k as u64);
        }
        go_on
    })?;
    if let Some(why) = first_incomplete {
        if incomplete == total {
            return Err(usage(format!(
                "{file}: {why}, and so does every sample: the monitors need q, qd and a torque"
            )));
        }
        eprintln!(
            "collisense: warning: {file}: {incomplete} of {total} samples refused for missing arrays (first: {why})"
        );
    }
    Ok(refused)
}

#[allow(clippy::too_many_arguments)]
fn replay(
    ui: &Ui,
    input: &Path,
    monitors: &Path,
    thresholds: Option<&Path>,
    robot: Option<&Path>,
    profile: Option<&Path>,
    out: Option<&Path>,
    joint_states: JointStatesArg,
) -> Result<serde_json::Value, Failure> {
    if let Some(o) = out {
        output_file(o)?;
    }
    let t0 = Instant::now();
    let mut states = collisense_log::JointStateStream::open(input)?;
    let rec = states.info.clone();
    let samples = states.len;
    if samples == 0 {
        return Err(usage(format!(
            "{}: no joint states (/joint_state or sensor_msgs/JointState)",
            input.display()
        )));
    }
    let robot_arg = robot;
    let robot = replay_robot(input, robot, profile, &rec)?;
    // The robot's joints, in its order, whatever order the recording keeps them in.
    states.select_joints(&robot.joint_names)?;
    let mut cfg = monitors_config(monitors)?;
    if let Some(t) = thresholds {
        let cal = calibration_file(t)?;
        let mut applied = false;
        for m in &mut cfg.monitor {
            applied |= cal.apply(&m.label(), m, robot.model.dof(), &t.display().to_string())?;
        }
        if !applied && !cfg.monitor.is_empty() {
            return Err(usage(format!(
                "{}: no thresholds for any monitor of {} (it has: {})",
                t.display(),
                monitors.display(),
                cal.thresholds
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        // A calibration of more monitors than replayed is fine; a name that is none of them
        // may be a typo that leaves a monitor without its thresholds, so it is said.
        let labels: Vec<String> = cfg.monitor.iter().map(|m| m.label()).collect();
        for k in cal.thresholds.keys().chain(cal.friction_correction.keys()) {
            if !labels.contains(k) {
                eprintln!(
                    "collisense: warning: {}: \"{k}\" is no monitor of {} ({}); not used",
                    t.display(),
                    monitors.display(),
                    labels.join(", ")
                );
            }
        }
    }
    let mut mons = collisense_model::monitors::monitors_from_file(
        &robot,
        &cfg,
        &monitors.display().to_string(),
    )?;
    let names: Vec<String> = mons.iter().map(|m| m.name.clone()).collect();
    let detecting: Vec<bool> = mons.iter().map(|m| m.thresholds().is_some()).collect();
    if let Some(o) = out {
        let mut inputs = vec![input, monitors];
        inputs.extend(thresholds);
        distinct_output(o, &inputs)?;
    }
    let mut writer = match out {
        Some(o) => Some(Recorder::create(
            o,
            &robot.joint_names,
            &RecordOptions {
                robot: match robot_arg {
                    Some(u) => RobotSource::from_files(u, profile_for(u, profile).as_deref()),
                    None => rec.robot.clone(),
                },
                joint_state_encoding: joint_states.encoding(),
                ..Default::default()
            },
        )?),
        None => None,
    };
    let bar = ui.bar(samples, "replay");
    let t_monitors = Instant::now();
    let mut detections: BTreeMap<String, Option<f64>> =
        names.iter().map(|n| (n.clone(), None)).collect();
    let mut error = None;
    let refused = replay_into(&robot, states, &mut mons, &bar, |_, m, i, o| {
        // Every joint state goes to the output, with the outputs of the monitors that took it.
        if let Some(w) = writer.as_mut() {
            let mut res = Ok(());
            if i == 0 {
                res = w.joint_state(m);
            }
            if let (true, Some(o)) = (res.is_ok(), o) {
                res = w.monitor(&names[i], &record::monitor(m.time(), o, &robot));
            }
            if let Err(e) = res {
                error.get_or_insert(e.to_string());
            }
        }
        let Some(o) = o else {
            return error.is_none();
        };
        if let Some(d) = o.detection {
            let e = detections.entry(names[i].clone()).or_insert(None);
            if d.collision && e.is_none() {
                *e = d.collision_time;
            }
        }
        error.is_none()
    });
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let setup_s = t_monitors.duration_since(t0).as_secs_f64();
    if refused.is_err() || error.is_some() {
        // A replay that stopped half way leaves no file that looks finished.
        drop(writer.take());
        if let Some(o) = out {
            let _ = std::fs::remove_file(o);
        }
    }
    let refused = refused?;
    if let Some(e) = error {
        return Err(runtime(e));
    }
    if let Some(w) = writer {
        w.finish()?;
    }
    let rate = samples as f64 / wall;
    ui.say(&format!(
        "{samples} joint states read, decoded and through {} monitors in {wall:.3} s: {rate:.3e} samples/s (decoding runs ahead on {} threads; opening and setup {setup_s:.3} s of it){}",
        names.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        if refused > 0 { format!(", {refused} samples refused") } else { String::new() }
    ));
    if rec.truncated {
        eprintln!(
            "collisense: warning: {} is cut short (not finished); replayed what it holds",
            input.display()
        );
    }
    for (i, n) in names.iter().enumerate() {
        let verdict = match detections.get(n).copied().flatten() {
            Some(t) => format!("collision at {t:.3} s"),
            None if detecting[i] => "no collision".to_owned(),
            None => "detection off (no thresholds)".to_owned(),
        };
        ui.say(&format!("  {n:<28} {verdict}"));
    }
    Ok(
        serde_json::json!({"samples": samples, "monitors": names, "detecting": detecting, "setup_s": setup_s, "wall_s": wall, "samples_per_s": rate, "refused": refused, "detections": detections, "truncated": rec.truncated}),
    )
}

/// For `calibrate`: a recording's joint states, its robot, and the monitors of `cfg_path`
/// built without thresholds after `configure` has seen each configuration, with their names.
#[allow(clippy::type_complexity)]
fn monitors_for(
    input: &Path,
    cfg_path: &Path,
    robot: Option<&Path>,
    mut configure: impl FnMut(&mut collisense_model::monitors::MonitorConfig),
) -> Result<
    (
        collisense_log::JointStateStream,
        Robot<N>,
        Vec<collisense_model::monitors::Monitor<N>>,
        Vec<String>,
    ),
    Failure,
> {
    let mut states = collisense_log::JointStateStream::open(input)?;
    let robot = replay_robot(input, robot, None, &states.info)?;
    states.select_joints(&robot.joint_names)?;
    let mut cfg = monitors_config(cfg_path)?;
    for m in &mut cfg.monitor {
        m.thresholds = None;
        configure(m);
    }
    let mons = collisense_model::monitors::monitors_from_file(
        &robot,
        &cfg,
        &cfg_path.display().to_string(),
    )?;
    let names = mons.iter().map(|m| m.name.clone()).collect();
    Ok((states, robot, mons, names))
}

/// The slowest low-passed link speed the friction fit of `calibrate --friction` uses [rad/s].
const FRICTION_FIT_MIN_SPEED: f64 = 0.05;

/// `calibrate --friction`, pass 1: replays every recording through the monitors with no
/// friction correction and fits the link friction of each monitor whose residual tends to
/// minus the friction (`Monitor::residual_is_minus_friction`) to that residual,
/// from 5 / min(K_O) after each recording's start (the observer's transient). Returns the
/// corrections by monitor name, with each monitor's own smoothing and filter kept.
fn fit_friction(
    ui: &Ui,
    inputs: &[PathBuf],
    cfg_path: &Path,
    robot: Option<&Path>,
) -> Result<BTreeMap<String, (FrictionCorrectionConfig, Vec<usize>)>, Failure> {
    use collisense_core::monitor::FrictionFit;
    let mut fits: BTreeMap<String, (FrictionCorrectionConfig, FrictionFit<N>)> = BTreeMap::new();
    let mut dof = 0;
    for input in inputs {
        // Each monitor's own smoothing and filter, its correction taken out for the fit.
        let mut settings: Vec<FrictionCorrectionConfig> = Vec::new();
        let (states, robot, mut mons, names) = monitors_for(input, cfg_path, robot, |m| {
            settings.push(m.friction_correction.take().unwrap_or_default());
        })?;
        let n = robot.model.dof();
        dof = n;
        let settle: Vec<f64> = mons
            .iter()
            .map(|m| {
                5.0 / m
                    .gain()
                    .iter()
                    .take(n)
                    .copied()
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        for (i, m) in mons.iter().enumerate() {
            if !m.residual_is_minus_friction() {
                continue;
            }
            match fits.get_mut(&names[i]) {
                Some((_, f)) => f.new_run(),
                None => {
                    let f = FrictionFit::<N>::new(
                        n,
                        FRICTION_FIT_MIN_SPEED,
                        settings[i].velocity_filter_hz,
                    )
                    .map_err(|e| usage(format!("{}: {}: {e}", cfg_path.display(), names[i])))?;
                    fits.insert(names[i].clone(), (settings[i].clone(), f));
                }
            }
        }
        let bar = ui.bar(states.len, "fit friction");
        let mut start: Option<f64> = None;
        replay_into(&robot, states, &mut mons, &bar, |_, msg, i, o| {
            let Some(o) = o else {
                return true;
            };
            // The monitor took it, so it is complete.
            let Ok(s) = msg.to_joint_state::<N>(n) else {
                return true;
            };
            let t0 = *start.get_or_insert(s.t);
            if let Some((_, f)) = fits.get_mut(&names[i]) {
                if s.t - t0 >= settle[i] {
                    // A sample the fit refuses (non-finite) is one the monitor refused too.
                    let _ = f.push(s.t, &s.qd, &o.mu);
                }
            }
            true
        })?;
        bar.finish_and_clear();
    }
    Ok(fits
        .into_iter()
        .map(|(name, (setting, fit))| {
            let p = fit.solve();
            let list = |v: &collisense_core::JointVector<N>| {
                PerJoint::List(v.iter().take(dof).copied().collect())
            };
            (
                name,
                (
                    FrictionCorrectionConfig {
                        coulomb: list(&p.coulomb),
                        viscous: list(&p.viscous),
                        ..setting
                    },
                    p.samples[..dof].to_vec(),
                ),
            )
        })
        .collect())
}

fn calibrate(
    ui: &Ui,
    inputs: &[PathBuf],
    monitors: Option<&Path>,
    robot: Option<&Path>,
    margin: f64,
    friction: bool,
    out: &Path,
) -> Result<serde_json::Value, Failure> {
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(usage(format!(
            "--margin must be finite and >= 0, got {margin}"
        )));
    }
    output_file(out)?;
    let mut all_inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    all_inputs.extend(monitors);
    distinct_output(out, &all_inputs)?;
    let fitted = match (friction, monitors) {
        (false, _) => BTreeMap::new(),
        (true, None) => {
            return Err(usage(
                "--friction needs --monitors: the residual is recomputed without correction",
            ));
        }
        (true, Some(cfg_path)) => fit_friction(ui, inputs, cfg_path, robot)?,
    };
    let mut max: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut samples = 0usize;
    // One robot's thresholds: every recording must have the first one's joints.
    let mut joints: Option<(Vec<String>, PathBuf)> = None;
    let mut same_robot = |names: &[String], input: &Path| -> Result<(), Failure> {
        match &joints {
            Some((first, at)) if first.as_slice() != names => Err(usage(format!(
                "{}: joints {names:?} are not those of {} ({first:?}): calibrate one robot at a time",
                input.display(),
                at.display()
            ))),
            Some(_) => Ok(()),
            None => {
                joints = Some((names.to_vec(), input.to_path_buf()));
                Ok(())
            }
        }
    };
    let cut_short = |truncated: bool, input: &Path| {
        if truncated {
            eprintln!(
                "collisense: warning: {} is cut short (not finished); calibrating on what it holds",
                input.display()
            );
        }
    };
    // Thresholds are the largest residual seen: one calibrated on a contact would not flag it.
    let in_contact = |truth: &[collisense_log::GroundTruthMsg], input: &Path| {
        let touching: Vec<&collisense_log::GroundTruthMsg> =
            truth.iter().filter(|g| !g.contacts.is_empty()).collect();
        if let Some(first) = touching.first() {
            let mut links: Vec<&str> = touching
                .iter()
                .flat_map(|g| g.contacts.iter().map(|c| c.link.as_str()))
                .collect();
            links.sort_unstable();
            links.dedup();
            eprintln!(
                "collisense: warning: {} has contact in its ground truth ({} samples from t = {:.3} s, on {}): thresholds calibrated on it will not flag such a contact; calibrate on collision-free runs",
                input.display(),
                touching.len(),
                first.timestamp.secs(),
                links.join(", ")
            );
        }
    };
    for input in inputs {
        match monitors {
            None => {
                let rec = collisense_log::read(input)?;
                same_robot(&rec.joint_names, input)?;
                cut_short(rec.truncated, input);
                in_contact(&rec.ground_truth, input);
                if rec.monitors.is_empty() {
                    return Err(usage(format!(
                        "{}: no monitor channels; give --monitors to replay",
                        input.display()
                    )));
                }
                for (name, msgs) in &rec.monitors {
                    let m = max.entry(name.clone()).or_default();
                    for msg in msgs {
                        if m.len() < msg.residual.len() {
                            m.resize(msg.residual.len(), 0.0);
                        }
                        for (a, b) in m.iter_mut().zip(&msg.residual) {
                            *a = a.max(b.abs());
                        }
                        samples += 1;
                    }
                }
            }
            Some(cfg_path) => {
                let (states, robot, mut mons, names) = monitors_for(input, cfg_path, robot, |m| {
                    // With --friction, the thresholds are those of the corrected residual.
                    if let Some((f, _)) = fitted.get(&m.label()) {
                        m.friction_correction = Some(f.clone());
                    }
                })?;
                same_robot(&robot.joint_names, input)?;
                cut_short(states.info.truncated, input);
                in_contact(&collisense_log::read(input)?.ground_truth, input);
                let n = robot.model.dof();
                let bar = ui.bar(states.len, "calibrate");
                replay_into(&robot, states, &mut mons, &bar, |_, _, i, o| {
                    let Some(o) = o else {
                        return true;
                    };
                    let dims = if o.scalar { 1 } else { n };
                    let m = max
                        .entry(names[i].clone())
                        .or_insert_with(|| vec![0.0; dims]);
                    for (j, a) in m.iter_mut().enumerate() {
                        *a = a.max(o.mu[j].abs());
                    }
                    samples += 1;
                    true
                })?;
                bar.finish_and_clear();
            }
        }
    }
    let thresholds: BTreeMap<String, Vec<f64>> = max
        .iter()
        .map(|(k, v)| (k.clone(), v.iter().map(|x| x + margin).collect()))
        .collect();
    let file = CalibrationFile {
        thresholds: thresholds.clone(),
        friction_correction: fitted
            .iter()
            .map(|(k, (f, _))| (k.clone(), f.clone()))
            .collect(),
    };
    let text = file.to_toml(&format!(
        "collisense calibrate: mu_max + {margin} per joint from {} recording(s), {samples} monitor samples{}",
        inputs.len(),
        if friction {
            "; link friction fitted per joint and corrected before the maximum"
        } else {
            ""
        }
    ));
    std::fs::write(out, &text).map_err(|e| runtime(format!("{}: {e}", out.display())))?;
    ui.say(&format!(
        "thresholds (mu_max + {margin}) -> {}",
        out.display()
    ));
    for (k, v) in &max {
        ui.say(&format!(
            "  {k:<28} mu_max = [{}]  (margin to the largest collision-free value: {margin})",
            v.iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let per_joint = |p: &PerJoint| match p {
        PerJoint::Scalar(x) => vec![*x],
        PerJoint::List(v) => v.clone(),
    };
    for (k, (f, used)) in &fitted {
        ui.say(&format!(
            "  {k:<28} friction F_c = [{}] N m, F_v = [{}] N m s/rad ({} samples per joint)",
            per_joint(&f.coulomb)
                .iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            per_joint(&f.viscous)
                .iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            used.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join("/")
        ));
    }
    let friction_json: BTreeMap<String, serde_json::Value> = fitted
        .iter()
        .map(|(k, (f, used))| {
            (
                k.clone(),
                serde_json::json!({"coulomb": per_joint(&f.coulomb), "viscous": per_joint(&f.viscous), "samples": used}),
            )
        })
        .collect();
    Ok(
        serde_json::json!({"mu_max": max, "thresholds": thresholds, "margin": margin, "friction_correction": friction_json, "out": out.display().to_string()}),
    )
}

fn figures(ui: &Ui, out: &Path, only: &[String]) -> Result<serde_json::Value, Failure> {
    // Every name checked (`--only fig10,fig13` is two names), before anything is written.
    let only: Vec<&str> = only
        .iter()
        .flat_map(|o| o.split(','))
        .map(str::trim)
        .collect();
    if let Some(bad) = only
        .iter()
        .find(|o| !experiments::ALL.iter().any(|(id, _)| id == *o))
    {
        return Err(usage(format!(
            "--only: no experiment \"{bad}\" (known: {})",
            experiments::ALL
                .iter()
                .map(|e| e.0)
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    output_dir(out)?;
    let todo: Vec<_> = experiments::ALL
        .iter()
        .filter(|(id, _)| only.is_empty() || only.contains(id))
        .collect();
    std::fs::create_dir_all(out).map_err(|e| runtime(format!("{}: {e}", out.display())))?;
    let bar = ui.bar(todo.len(), "experiments");
    let mut md = String::from(
        "# The survey's experiments, reproduced\n\nGenerated by `collisense figures`. Each section sets the survey's claim (Haddadin, De Luca, Albu-Schaeffer, IEEE T-RO 2017, Section VII) beside what this simulation gives; the scenario files are in `assets/scenarios`.\n\n| experiment | survey | here | reproduced |\n|---|---|---|---|\n",
    );
    let mut sections = String::new();
    let mut results = Vec::new();
    for (k, (id, f)) in todo.iter().enumerate() {
        bar.set_message(id.to_string());
        bar.set_position(k as u64);
        let r = f(&assets::Embedded)?;
        let png = out.join(format!("{id}.png"));
        plot::write_png(&png, &r.title, &r.panels)
            .map_err(|e| runtime(format!("{}: {e}", png.display())))?;
        md += &format!(
            "| [{}](#{}) | {} | {} | {} |\n",
            r.id,
            r.id,
            r.paper,
            r.ours,
            if r.reproduced { "yes" } else { "no" }
        );
        sections += &format!(
            "## {}\n<a id=\"{}\"></a>\n\n**Survey:** {}\n\n**Here:** {}\n\n{}\n![{}]({}.png)\n\n",
            r.title,
            r.id,
            r.paper,
            r.ours,
            r.markdown_table(),
            r.id,
            r.id
        );
        results.push(
            serde_json::json!({"id": r.id, "reproduced": r.reproduced, "metrics": r.metrics}),
        );
    }
    bar.finish_and_clear();
    md += "\n";
    md += &sections;
    let report = out.join("report.md");
    std::fs::write(&report, md).map_err(|e| runtime(format!("{}: {e}", report.display())))?;
    ui.say(&format!(
        "{} experiments -> {} (PNG per experiment)",
        todo.len(),
        report.display()
    ));
    Ok(serde_json::json!({"out": out.display().to_string(), "experiments": results}))
}

/// The demo: calibrate on the collision-free motion, then the head hit, every monitor.
fn demo(ui: &Ui, out: &Path) -> Result<serde_json::Value, Failure> {
    output_dir(out)?;
    std::fs::create_dir_all(out).map_err(|e| runtime(format!("{}: {e}", out.display())))?;
    let mut sc = assets::scenario("demo")?;
    let robot = assets::scenario_robot::<N>(&sc)?;
    let file = "<builtin demo.toml>".to_owned();
    // 1. Thresholds from the same motion without the head: mu_max x 1.25 + 0.1.
    let mut free = sc.clone();
    free.obstacles.clear();
    let mut runner = Runner::new(&free, robot.clone(), &file)?;
    let played = play(ui, &mut runner, None, true, "calibration run")?;
    if played.interrupted {
        return Err(Failure {
            code: INTERRUPTED,
            message: "demo interrupted during the calibration run: nothing written".into(),
        });
    }
    let calib = played.samples;
    let n = robot.model.dof();
    for (i, m) in sc.monitor.iter_mut().enumerate() {
        let dims = if m.method.is_scalar() { 1 } else { n };
        let mut mx = vec![0.0f64; n];
        for s in &calib {
            for (m, mu) in mx.iter_mut().zip(s.outputs[i].mu.iter()).take(dims) {
                if mu.is_finite() {
                    *m = m.max(mu.abs());
                }
            }
        }
        let level = |x: f64| 1.25 * x + 0.1;
        // An energy observer's signal is one number, and so is its threshold.
        m.thresholds = Some(ThresholdSpec::Values(if dims == 1 {
            PerJoint::Scalar(level(mx[0]))
        } else {
            PerJoint::List(mx.iter().map(|x| level(*x)).collect())
        }));
    }
    // 2. The collision, recorded.
    let mut runner = Runner::new(&sc, robot.clone(), &file)?;
    let names: Vec<String> = runner.monitors.iter().map(|m| m.name.clone()).collect();
    let mcap = out.join("demo.mcap");
    let mut rec = Recorder::create(
        &mcap,
        &robot.joint_names,
        &RecordOptions {
            robot: assets::scenario_robot_source("demo", &sc),
            ..Default::default()
        },
    )?;
    let t0 = Instant::now();
    let played = play(ui, &mut runner, Some(&mut rec), true, "collision run")?;
    rec.finish()?;
    if played.interrupted {
        return Err(Failure {
            code: INTERRUPTED,
            message: format!(
                "demo interrupted: {} holds the first {:.3} s of the collision run; no table or plot",
                mcap.display(),
                played.simulated_s
            ),
        });
    }
    let s = played.samples;
    let wall = t0.elapsed().as_secs_f64();
    let first_contact = s
        .iter()
        .find(|x| !x.truth.contacts.is_empty())
        .map(|x| x.measured.t);
    let contact_link = s.iter().find_map(|x| {
        x.truth
            .contacts
            .first()
            .map(|c| robot.body_links[c.body].clone())
    });
    let mut rows = Vec::new();
    let gains: Vec<f64> = runner.monitors.iter().map(|m| m.gain()[0]).collect();
    for (i, name) in names.iter().enumerate() {
        let fc = first_contact.unwrap_or(f64::INFINITY);
        let det_time = s
            .iter()
            .find_map(|x| x.outputs[i].detection.and_then(|d| d.collision_time));
        let detected = det_time.is_some_and(|t| t >= fc);
        let false_positives = s
            .iter()
            .filter(|x| {
                x.measured.t < fc && x.outputs[i].detection.is_some_and(|d| d.new_collision)
            })
            .count();
        let mut votes = vec![0usize; n];
        if let Some(td) = det_time {
            for x in s
                .iter()
                .filter(|x| x.measured.t >= td && x.measured.t < td + 0.05)
            {
                if let Some(b) = x.outputs[i].isolation.and_then(|iso| iso.link.body) {
                    votes[b] += 1;
                }
            }
        }
        let isolated = (0..n)
            .max_by_key(|&b| votes[b])
            .filter(|&b| votes[b] > 0)
            .map(|b| robot.body_links[b].clone());
        // Identification error: the estimated force against the true contact force passed
        // through the monitor's own first-order filter (what mu can follow), at that
        // filtered force's peak.
        let phi = (-gains[i] * 1e-3f64).exp();
        let mut filtered = collisense_core::spatial::Vec3::zeros();
        let mut best: Option<(f64, f64)> = None;
        for x in &s {
            let f: collisense_core::spatial::Vec3 = x.truth.contacts.iter().map(|c| c.force).sum();
            filtered = filtered * phi + f * (1.0 - phi);
            if let Some(w) = x.outputs[i].isolation.and_then(|iso| iso.wrench) {
                let e = (w.force - filtered).norm();
                if best.is_none_or(|(m, _)| filtered.norm() > m) {
                    best = Some((filtered.norm(), e));
                }
            }
        }
        let wrench_error = best.map(|b| b.1);
        rows.push(serde_json::json!({
            "method": name,
            "detected": detected,
            "delay_ms": det_time.map(|t| (t - fc) * 1e3).filter(|_| detected),
            "isolated_link": isolated,
            "wrench_error_n": wrench_error,
            "false_positives": false_positives,
        }));
    }
    // 3. The picture: residuals against ground truth, thresholds, detection timeline.
    let m0 = 0;
    let mut panels = Vec::new();
    for (j, label) in [(1usize, "joint 2"), (3, "joint 4")] {
        panels.push(experiments::Panel {
            title: format!("{label}: link momentum observer residual vs ground truth"),
            x_label: "t [s]".into(),
            y_label: "[N m]".into(),
            series: vec![
                experiments::Series {
                    name: "tau_ext (truth)".into(),
                    points: s
                        .iter()
                        .map(|x| (x.measured.t, x.truth.tau_ext[j]))
                        .collect(),
                },
                experiments::Series {
                    name: "mu (momentum observer)".into(),
                    points: s
                        .iter()
                        .map(|x| (x.measured.t, x.outputs[m0].mu[j]))
                        .collect(),
                },
                experiments::Series {
                    name: "threshold".into(),
                    points: s
                        .iter()
                        .map(|x| {
                            (
                                x.measured.t,
                                x.outputs[m0]
                                    .detection
                                    .map_or(0.0, |d| d.collision_level[j]),
                            )
                        })
                        .collect(),
                },
                experiments::Series {
                    name: "-threshold".into(),
                    points: s
                        .iter()
                        .map(|x| {
                            (
                                x.measured.t,
                                -x.outputs[m0]
                                    .detection
                                    .map_or(0.0, |d| d.collision_level[j]),
                            )
                        })
                        .collect(),
                },
            ],
        });
    }
    panels.push(experiments::Panel {
        title: "detection timeline (each monitor's latch, offset by its index)".into(),
        x_label: "t [s]".into(),
        y_label: "monitor".into(),
        series: names
            .iter()
            .enumerate()
            .map(|(i, name)| experiments::Series {
                name: name.clone(),
                points: s
                    .iter()
                    .map(|x| {
                        (
                            x.measured.t,
                            i as f64
                                + if x.outputs[i].detection.is_some_and(|d| d.collision) {
                                    0.8
                                } else {
                                    0.0
                                },
                        )
                    })
                    .collect(),
            })
            .collect(),
    });
    let png = out.join("demo.png");
    plot::write_png(
        &png,
        "collisense demo: link 4 hits a 4.5 kg head, every Sec. VII-B effect on",
        &panels,
    )
    .map_err(|e| runtime(format!("{}: {e}", png.display())))?;
    if !ui.quiet && !ui.json {
        ui.say(&format!(
            "collisense demo: {} ({} joints, flexible), every Sec. VII-B effect on; first contact {} on {}, {:.2} s simulated in {wall:.2} s",
            robot.name,
            n,
            first_contact.map_or("none".into(), |t| format!("{t:.3} s")),
            contact_link.clone().unwrap_or_else(|| "-".into()),
            sc.duration
        ));
        ui.say(
            "| method | detected | delay [ms] | isolated link | wrench error [N] | false positives |",
        );
        ui.say("|---|---|---|---|---|---|");
        for r in &rows {
            let f =
                |k: &str, p: usize| r[k].as_f64().map_or("-".to_owned(), |v| format!("{v:.p$}"));
            ui.say(&format!(
                "| {} | {} | {} | {} | {} | {} |",
                r["method"].as_str().unwrap_or(""),
                if r["detected"].as_bool().unwrap_or(false) {
                    "yes"
                } else {
                    "no"
                },
                f("delay_ms", 0),
                r["isolated_link"].as_str().unwrap_or("-"),
                f("wrench_error_n", 1),
                r["false_positives"]
            ));
        }
        ui.say(&format!("wrote {} and {}", mcap.display(), png.display()));
    }
    Ok(
        serde_json::json!({"robot": robot.name, "first_contact_s": first_contact, "contact_link": contact_link, "monitors": rows, "mcap": mcap.display().to_string(), "png": png.display().to_string(), "wall_s": wall}),
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let ui = Ui {
        quiet: cli.quiet,
        json: cli.json,
    };
    let result = match &cli.command {
        Command::Demo { out } => demo(&ui, out),
        Command::Simulate {
            scenario,
            out,
            ros2,
            compression,
            joint_states,
        } => simulate(&ui, scenario, out, *ros2, *compression, *joint_states),
        Command::Replay {
            input,
            monitors,
            thresholds,
            robot,
            profile,
            out,
            joint_states,
        } => replay(
            &ui,
            input,
            monitors,
            thresholds.as_deref(),
            robot.as_deref(),
            profile.as_deref(),
            out.as_deref(),
            *joint_states,
        ),
        Command::Calibrate {
            inputs,
            monitors,
            robot,
            margin,
            friction,
            out,
        } => calibrate(
            &ui,
            inputs,
            monitors.as_deref(),
            robot.as_deref(),
            *margin,
            *friction,
            out,
        ),
        Command::Serve {
            config,
            service,
            record,
            no_record,
            echo,
        } => service::serve(
            &ui,
            config,
            service.as_deref(),
            service::Recording::from_args(record.as_deref(), *no_record),
            *echo,
        ),
        Command::Robot {
            scenario,
            service,
            speed,
            wait,
        } => service::robot(&ui, scenario, service, *speed, *wait),
        Command::Latency {
            config,
            seconds,
            rate,
            rates,
            rate_seconds,
            out,
        } => service::latency(
            &ui,
            config,
            *seconds,
            *rate,
            rates,
            *rate_seconds,
            out.as_deref(),
        ),
        Command::Figures { out, only } => figures(&ui, out, only),
    };
    match result {
        Ok(v) => {
            if cli.json {
                print_json(&v);
            }
            ExitCode::SUCCESS
        }
        Err(f) => {
            eprintln!("collisense: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
