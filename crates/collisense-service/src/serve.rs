//! The service loop: wait for joint states, answer each, fire the detection event, record
//! without blocking, and say what happened, until asked to stop.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use collisense_core::monitor::JointState;
use collisense_log::{EventMsg, RecordOptions, Recorder, Stamp};

use crate::config::{ServeConfig, Wait};
use crate::ipc::{self, Names, ServicePorts};
use crate::messages::{MAX_DOF, MonitorMsg, status};
use crate::processor::{Counters, Processor, Publishers, Source};

/// What the loop answers with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The configured monitor.
    Monitor,
    /// A bare echo (seq and stamp back, no computation): the transport's own latency, for
    /// comparison.
    Echo,
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Counters of the processor.
    pub counters: Counters,
    /// Answers sent.
    pub answered: u64,
    /// Answers that could not be sent (transport errors).
    pub send_errors: u64,
    /// Samples the recorder dropped because it could not keep up.
    pub recording_dropped: u64,
    /// Seconds the loop ran.
    pub seconds: f64,
    /// Where the recording went.
    pub recording: Option<PathBuf>,
    /// Why the recording failed, if it did (the service went on without it).
    pub recording_error: Option<String>,
}

/// A failure that stops the service before or while it runs.
#[derive(Debug)]
pub enum ServeError {
    /// The configuration, robot or monitor could not be loaded.
    Load(collisense_model::LoadError),
    /// The transport failed.
    Ipc(ipc::IpcError),
    /// The recording could not be created or finished.
    Record(String),
}

impl core::fmt::Display for ServeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ServeError::Load(e) => write!(f, "{e}"),
            ServeError::Ipc(e) => write!(f, "{e}"),
            ServeError::Record(e) => write!(f, "recording: {e}"),
        }
    }
}

impl std::error::Error for ServeError {}

impl From<ipc::IpcError> for ServeError {
    fn from(e: ipc::IpcError) -> Self {
        ServeError::Ipc(e)
    }
}

impl From<collisense_model::LoadError> for ServeError {
    fn from(e: collisense_model::LoadError) -> Self {
        ServeError::Load(e)
    }
}

/// Samples the recorder may lag behind before the loop drops (and flags) samples.
pub const RECORD_QUEUE: usize = 16_384;

/// Samples taken from the input in one pass before the loop looks at the stop flag and the
/// reset event again: a publisher faster than the monitor cannot keep them waiting.
pub const INPUT_BATCH: usize = 512;

enum Rec {
    /// A sample the monitor took: the joint state it stepped on, and the answer.
    Sample(Box<(JointState<MAX_DOF>, MonitorMsg)>),
    /// An event at a monotonic stamp [ns] (its `timestamp` is set by the recorder).
    Event(u64, EventMsg),
}

struct RecorderThread {
    tx: SyncSender<Rec>,
    handle: JoinHandle<Result<u64, String>>,
}

/// Moves a recording already at `path` aside to the first free `stem.N.ext` (N = 1, 2, ...),
/// so that a service restarted after an incident does not truncate the file that holds it.
/// Returns where it went; nothing (and no error) when there is no such file.
pub fn keep_previous(path: &std::path::Path) -> std::io::Result<Option<PathBuf>> {
    if !path.is_file() {
        return Ok(None);
    }
    let stem = path
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    for k in 1..=100_000u32 {
        let aside = path.with_file_name(format!("{stem}.{k}{ext}"));
        if !aside.exists() {
            std::fs::rename(path, &aside)?;
            return Ok(Some(aside));
        }
    }
    Err(std::io::Error::other(
        "100000 earlier recordings are kept already",
    ))
}

/// A monitor's event at a monotonic stamp, for the recorder (which sets its `timestamp`).
fn monitor_event(stamp_ns: u64, kind: &str, monitor: &str, text: impl Into<String>) -> Rec {
    Rec::Event(
        stamp_ns,
        EventMsg {
            timestamp: Stamp::default(),
            kind: kind.into(),
            monitor: Some(monitor.to_owned()),
            text: text.into(),
        },
    )
}

fn start_recorder(
    path: PathBuf,
    joint_names: Vec<String>,
    monitor: String,
    robot: Option<collisense_log::RobotSource>,
) -> Result<RecorderThread, ServeError> {
    let options = RecordOptions {
        robot,
        ..Default::default()
    };
    let mut rec = Recorder::create(&path, &joint_names, &options)
        .map_err(|e| ServeError::Record(e.to_string()))?;
    let (tx, rx): (SyncSender<Rec>, Receiver<Rec>) = sync_channel(RECORD_QUEUE);
    let handle = std::thread::Builder::new()
        .name("collisense-record".into())
        .spawn(move || -> Result<u64, String> {
            let mut n = 0u64;
            // Times are from the first sample recorded (its monotonic stamp is in a note), as
            // the stream's are from its first sample, so that they keep full precision and
            // replay computes what the stream computed. Events before it are at 0.
            let mut origin: Option<u64> = None;
            // A recording's time only advances (readers refuse one that goes back): samples
            // older than the last recorded one (from a publisher whose clock is behind) are
            // counted and noted, not written.
            let mut last = 0u64;
            let mut skipped = 0u64;
            for item in rx {
                match item {
                    Rec::Sample(b) => {
                        let (js, mo) = *b;
                        let o = match origin {
                            Some(o) => o,
                            None => {
                                rec.event(&EventMsg {
                                    timestamp: Stamp::default(),
                                    kind: "note".into(),
                                    monitor: None,
                                    text: format!("time 0 is CLOCK_MONOTONIC {} ns", mo.stamp_ns),
                                })
                                .map_err(|e| e.to_string())?;
                                *origin.insert(mo.stamp_ns)
                            }
                        };
                        let Some(rel) = mo.stamp_ns.checked_sub(o).filter(|&r| r >= last) else {
                            skipped += 1;
                            continue;
                        };
                        last = rel;
                        let (a, b) = to_log(&js, &mo, rel, o);
                        rec.joint_state(&a).map_err(|e| e.to_string())?;
                        rec.monitor(&monitor, &b).map_err(|e| e.to_string())?;
                        n += 1;
                    }
                    Rec::Event(stamp_ns, mut e) => {
                        let rel = origin.and_then(|o| stamp_ns.checked_sub(o)).unwrap_or(0);
                        e.timestamp = Stamp::from_nanos(rel);
                        rec.event(&e).map_err(|e| e.to_string())?
                    }
                }
            }
            if skipped > 0 {
                rec.event(&EventMsg {
                    timestamp: Stamp::from_nanos(last),
                    kind: "note".into(),
                    monitor: None,
                    text: if skipped == 1 {
                        "1 sample older than the last recorded one was not recorded".into()
                    } else {
                        format!(
                            "{skipped} samples older than the last recorded one were not recorded"
                        )
                    },
                })
                .map_err(|e| e.to_string())?;
            }
            rec.finish().map_err(|e| e.to_string())?;
            Ok(n)
        })
        .map_err(|e| ServeError::Record(e.to_string()))?;
    Ok(RecorderThread { tx, handle })
}

/// The recorded joint state is the one the monitor stepped on (arrays the sender left out
/// filled in as the monitor filled them), at `rel_ns` after the recording's `origin_ns`, so
/// that a replay of the recording computes what the service answered (to the bit, up to the
/// first restart, which the recording notes as an event).
fn to_log(
    js: &JointState<MAX_DOF>,
    mo: &MonitorMsg,
    rel_ns: u64,
    origin_ns: u64,
) -> (collisense_log::JointStateMsg, collisense_log::MonitorMsg) {
    // A sample the monitor took has the model's joint count, which the answer carries.
    let n = (mo.dof as usize).min(MAX_DOF);
    // As the processor computes its times: an integer difference of stamps, then seconds.
    let t = rel_ns as i64 as f64 * 1e-9;
    let v = |x: &collisense_core::JointVector<MAX_DOF>| x.as_slice()[..n].to_vec();
    let a = collisense_log::JointStateMsg {
        timestamp: Stamp::from_nanos(rel_ns),
        t: Some(t),
        q: v(&js.q),
        qd: v(&js.qd),
        theta: v(&js.theta),
        theta_dot: v(&js.theta_dot),
        tau_m: v(&js.tau_m),
        tau_j: v(&js.tau_j),
    };
    let k = if mo.scalar != 0 { 1 } else { n };
    let link = mo.contact_link_name();
    let b = collisense_log::MonitorMsg {
        timestamp: Stamp::from_nanos(rel_ns),
        residual: mo.residual[..k].to_vec(),
        contact: mo.contact != 0,
        collision: mo.collision != 0,
        collision_joints: (0..n)
            .map(|i| mo.collision_joints & (1 << i) != 0)
            .collect(),
        collision_time: (mo.collision_stamp_ns != 0)
            .then(|| mo.collision_stamp_ns.wrapping_sub(origin_ns) as i64 as f64 * 1e-9),
        contact_link: (!link.is_empty()).then(|| link.to_owned()),
        consistent: mo.consistent != 0,
        wrench: (mo.has_wrench != 0).then(|| collisense_log::WrenchMsg {
            link: link.to_owned(),
            force: mo.force,
            moment: mo.moment,
            ..Default::default()
        }),
        push: (mo.has_point != 0).then_some(mo.point),
        pull: None,
    };
    (a, b)
}

/// Rate-limited report of the status bits: the first of each kind at once, then at most one
/// line per kind and second with the count since. The lines go to the log, and those of
/// refusals to the recording too.
struct StatusLog {
    last: BTreeMap<u32, (Instant, u64)>,
}

impl StatusLog {
    /// Calls `report(bit, line)` for each bit of `bits` that is due.
    fn note(&mut self, bits: u32, seq: u64, detail: &str, mut report: impl FnMut(u32, &str)) {
        let now = Instant::now();
        let mut b = bits;
        while b != 0 {
            let bit = b & b.wrapping_neg();
            b &= !bit;
            let e = self
                .last
                .entry(bit)
                .or_insert((now - Duration::from_secs(10), 0));
            e.1 += 1;
            if now.duration_since(e.0) >= Duration::from_secs(1) {
                let more = if e.1 > 1 {
                    format!(" ({} since the last report)", e.1)
                } else {
                    String::new()
                };
                let line = format!(
                    "seq {seq}: {}{}{more}",
                    status::names(bit).join(","),
                    if detail.is_empty() {
                        String::new()
                    } else {
                        format!(": {detail}")
                    }
                );
                report(bit, &line);
                *e = (now, 0);
            }
        }
    }
}

/// Runs the service until `stop` is set. `ready` is called once every service is open (a
/// peer may start publishing then); `log` gets one line per notable event.
pub fn run(
    cfg: &ServeConfig,
    file: &str,
    mode: Mode,
    stop: &AtomicBool,
    ready: &mut dyn FnMut(&Names),
    log: &mut dyn FnMut(&str),
) -> Result<Summary, ServeError> {
    let robot = cfg.load_robot()?;
    let mcfg = cfg.monitor_config(file, robot.model.dof())?;
    let joint_names = robot.joint_names.clone();
    let monitor_name = cfg.monitor_name();
    let mut processor = Processor::new(robot, &mcfg, file, cfg.max_gap_ms)?;
    let names = Names::new(&cfg.service);
    let node = ipc::node(&format!("collisense-serve-{}", std::process::id()))?;
    let ports = ServicePorts::open(&node, &names)?;
    if let (Some(p), Mode::Monitor) = (&cfg.record, mode) {
        match keep_previous(p) {
            Ok(Some(aside)) => log(&format!(
                "{} exists: kept it as {}",
                p.display(),
                aside.display()
            )),
            Ok(None) => {}
            Err(e) => {
                return Err(ServeError::Record(format!(
                    "{}: exists and cannot be kept aside: {e}",
                    p.display()
                )));
            }
        }
    }
    let recorder = match &cfg.record {
        Some(p) if mode == Mode::Monitor => Some(start_recorder(
            p.clone(),
            joint_names,
            monitor_name.clone(),
            cfg.robot_source(),
        )?),
        _ => None,
    };
    let poll = Duration::from_micros(cfg.poll_us);
    let mut summary = Summary {
        recording: cfg.record.clone().filter(|_| mode == Mode::Monitor),
        ..Default::default()
    };
    let mut publishers = Publishers::new(cfg.max_gap_ms);
    // Set when the recorder has gone (its error comes at the end).
    let mut recorder_gone = false;
    let mut slog = StatusLog {
        last: BTreeMap::new(),
    };
    let mut pending_drop = false;
    // Samples and events dropped since the last `recording_dropped` event that said so.
    let (mut unrecorded, mut unrecorded_events) = (0u64, 0u64);
    let started = Instant::now();
    ready(&names);
    log(&format!(
        "serving {} ({:?}) on {}: {} joints, waiting by {:?}",
        monitor_name,
        mode,
        names.joint_state,
        processor.robot().model.dof(),
        cfg.wait
    ));
    while !stop.load(Ordering::Relaxed) {
        let mut taken = 0;
        for _ in 0..INPUT_BATCH {
            let sample = match ports.input.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(e) => {
                    log(&format!("receive failed: {e:?}"));
                    break;
                }
            };
            taken += 1;
            let m = *sample.payload();
            let publisher = sample.header().publisher_id();
            drop(sample);
            let (mut out, error, state) = match mode {
                Mode::Monitor => {
                    let a = match publishers.classify(publisher, m.stamp_ns) {
                        Source::Replaced => processor.replaced(&m),
                        s => processor.process(&m, s == Source::New),
                    };
                    if a.state.is_some() {
                        publishers.took(publisher, m.stamp_ns);
                    }
                    (a.msg, a.error, a.state)
                }
                Mode::Echo => {
                    processor.counters.received += 1;
                    (
                        MonitorMsg {
                            seq: m.seq,
                            stamp_ns: m.stamp_ns,
                            dof: m.dof,
                            received: processor.counters.received,
                            ..Default::default()
                        },
                        None,
                        None,
                    )
                }
            };
            if pending_drop {
                out.status |= status::RECORDING_DROPPED;
            }
            let live = recorder.as_ref().filter(|_| !recorder_gone);
            if recorder.is_some() && recorder_gone {
                // Nothing is recorded any more: every answer says so.
                summary.recording_dropped += 1;
                out.status |= status::RECORDING_DROPPED;
            }
            if let Some(r) = live {
                if out.status & status::RESTARTED != 0 {
                    let sent = r.tx.try_send(monitor_event(
                        m.stamp_ns,
                        "restart",
                        &monitor_name,
                        format!(
                            "seq {}: the stream started again (observer re-initialised)",
                            m.seq
                        ),
                    ));
                    unrecorded_events += u64::from(sent.is_err());
                }
                // The samples the monitor took, as it took them (refusals are reported
                // with the status below).
                let sent = match state {
                    Some(s) => r.tx.try_send(Rec::Sample(Box::new((s, out)))),
                    None => Ok(()),
                };
                match sent {
                    Ok(()) => {
                        pending_drop = false;
                        // Say in the file what it lacks: replay integrates across the gap.
                        if unrecorded > 0 || unrecorded_events > 0 {
                            let text = format!(
                                "{unrecorded} samples and {unrecorded_events} events before seq {} \
                                 were not recorded: the recorder fell behind (a replay integrates \
                                 across the samples)",
                                m.seq
                            );
                            let said = r.tx.try_send(monitor_event(
                                m.stamp_ns,
                                "recording_dropped",
                                &monitor_name,
                                text,
                            ));
                            if said.is_ok() {
                                (unrecorded, unrecorded_events) = (0, 0);
                            }
                        }
                    }
                    Err(e) => {
                        if matches!(e, TrySendError::Disconnected(_)) {
                            recorder_gone = true;
                            log(
                                "the recorder stopped; the service goes on without it (its error comes at the end)",
                            );
                        }
                        summary.recording_dropped += 1;
                        out.status |= status::RECORDING_DROPPED;
                        pending_drop = true;
                        unrecorded += 1;
                    }
                }
            }
            out.sent_ns = ipc::monotonic_ns();
            match ports.answer(out) {
                Ok(_) => summary.answered += 1,
                Err(e) => {
                    summary.send_errors += 1;
                    log(&format!("seq {}: {e}", out.seq));
                }
            }
            if out.new_collision != 0 {
                if let Err(e) = ports.detection.notify() {
                    log(&format!("detection event failed: {e:?}"));
                }
                let joints: Vec<usize> = (0..out.dof as usize)
                    .filter(|&i| out.collision_joints & (1 << i) != 0)
                    .map(|i| i + 1)
                    .collect();
                let text = format!(
                    "collision at seq {}: joints {:?}, link {}",
                    out.seq,
                    joints,
                    if out.contact_link_name().is_empty() {
                        "-"
                    } else {
                        out.contact_link_name()
                    }
                );
                log(&text);
                if let Some(r) = live {
                    let sent = r.tx.try_send(monitor_event(
                        out.stamp_ns,
                        "collision",
                        &monitor_name,
                        text,
                    ));
                    unrecorded_events += u64::from(sent.is_err());
                }
            }
            if out.status != 0 {
                let detail = match (&error, out.status) {
                    (Some(e), _) => e.to_string(),
                    (None, s) if s & status::WRONG_DOF != 0 => format!(
                        "dof {} (the model has {})",
                        m.dof,
                        processor.robot().model.dof()
                    ),
                    (None, s) if s & status::GAP != 0 => format!("{} cycles missed", out.gap),
                    (None, s) if s & status::MISSING_FIELDS != 0 => {
                        format!("fields {:#x}", m.fields)
                    }
                    (None, s) if s & status::BAD_TIME != 0 => format!(
                        "its time is more than max_gap_ms = {} from the last sample taken: held \
                         back until the next sample, within max_gap_ms of it, confirms the jump \
                         (a publisher slower than max_gap_ms is refused throughout)",
                        cfg.max_gap_ms
                    ),
                    _ => String::new(),
                };
                slog.note(out.status, out.seq, &detail, |bit, line| {
                    log(line);
                    if let (Some(r), true) = (live, bit & status::REFUSED != 0) {
                        let sent = r.tx.try_send(monitor_event(
                            m.stamp_ns,
                            "refused",
                            &monitor_name,
                            line.to_owned(),
                        ));
                        unrecorded_events += u64::from(sent.is_err());
                    }
                });
            }
        }
        match ports.reset.try_wait(|_| {}) {
            Ok(n) if n > 0 => {
                processor.reset_detection();
                log("reset: the latched collision is cleared");
            }
            Ok(_) => {}
            Err(e) => log(&format!("reset listener: {e:?}")),
        }
        match cfg.wait {
            // Samples are waiting: take them at once.
            _ if taken == INPUT_BATCH => {}
            Wait::Event => {
                // Wakes on a publisher's notification, a signal, or after `poll` (publishers
                // that do not notify are served within `poll`).
                let _ = ports.input_event.timed_wait(|_| {}, poll);
            }
            Wait::Spin => std::hint::spin_loop(),
        }
    }
    summary.counters = processor.counters;
    summary.seconds = started.elapsed().as_secs_f64();
    if let Some(r) = recorder {
        drop(r.tx);
        summary.recording_error = match r.handle.join() {
            Ok(Ok(_)) => None,
            Ok(Err(e)) => Some(e),
            Err(_) => Some("the recorder thread panicked".into()),
        };
    }
    log(&format!(
        "stopped after {:.1} s: {} received, {} answered, {} refused, {} missed, {} restarts, {} detections",
        summary.seconds,
        summary.counters.received,
        summary.answered,
        summary.counters.refused,
        summary.counters.missed,
        summary.counters.restarts,
        summary.counters.detections
    ));
    Ok(summary)
}
