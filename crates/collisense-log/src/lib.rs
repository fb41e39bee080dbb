//! collisense-log: MCAP recording and replay of joint states, monitor outputs, ground truth
//! and events. One channel per stream, JSON messages with JSON schemas (Foxglove shows them
//! without plugins), ROS 2 `sensor_msgs/JointState` and `geometry_msgs/WrenchStamped` in CDR
//! on request; chunked, compressed (zstd or lz4), with a summary and index. A recording
//! finishes a chunk at least every second, so a killed process loses at most that much.

mod chunk_reader;
mod joint_state_json;
mod linear_scan;
pub mod messages;
pub mod ros2;
mod stream;

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;

pub use messages::*;
pub use stream::JointStateStream;

/// Errors of recording and replay: they name the file, the channel and the message index.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// I/O on the file.
    #[error("{file}: {message}")]
    Io {
        /// File.
        file: String,
        /// What failed.
        message: String,
    },
    /// Writing a recording failed (a full disk, a closed pipe): not the input's fault.
    #[error("{file}: {message}")]
    Write {
        /// File.
        file: String,
        /// What failed, with its causes.
        message: String,
    },
    /// The MCAP container is broken.
    #[error("{file}: not a readable MCAP file: {message}")]
    Mcap {
        /// File.
        file: String,
        /// What the MCAP reader said.
        message: String,
    },
    /// A message could not be used.
    #[error("{file}: channel {channel}, message {index}: {message}")]
    Message {
        /// File.
        file: String,
        /// Topic.
        channel: String,
        /// Index of the message on its channel (0-based).
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// The joint-state channel does not have the robot's joints.
    #[error("{file}: channel {channel}: {message}")]
    Joints {
        /// File.
        file: String,
        /// Topic.
        channel: String,
        /// Which joints are missing or doubled.
        message: String,
    },
    /// A needed channel is missing.
    #[error("{file}: no channel {channel}: {message}")]
    MissingChannel {
        /// File.
        file: String,
        /// Topic.
        channel: String,
        /// Details.
        message: String,
    },
}

/// Topics.
pub const JOINT_STATE: &str = "/joint_state";
/// Topic of the simulator's ground truth.
pub const GROUND_TRUTH: &str = "/ground_truth";
/// Topic of the events.
pub const EVENTS: &str = "/events";
/// Prefix of the monitors' topics (`/monitor/<name>`).
pub const MONITOR_PREFIX: &str = "/monitor/";
/// Topic of ROS 2 joint states written on request.
pub const ROS2_JOINT_STATES: &str = "/joint_states";

/// Compression of the chunks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd (default).
    #[default]
    Zstd,
    /// lz4.
    Lz4,
    /// None.
    None,
}

/// How `/joint_state` messages are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum JointStateEncoding {
    /// JSON with a JSON schema (default): readable by anything.
    #[default]
    Json,
    /// CDR as `collisense_msgs/msg/JointState` with its `ros2msg` schema: half the size,
    /// bit-exact without decimal conversion, and the fastest to replay.
    Cdr,
}

/// Recording options.
#[derive(Clone, Debug, Default)]
pub struct RecordOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Encoding of the `/joint_state` channel.
    pub joint_state_encoding: JointStateEncoding,
    /// Also write ROS 2 CDR messages (`/joint_states` JointState, `/wrench/<monitor>` WrenchStamped).
    pub ros2: bool,
    /// The robot the recording is of, kept in the file so that replay needs no `--robot`.
    pub robot: Option<RobotSource>,
}

/// A robot's URDF and profile as text, stored in the joint-state channel's metadata
/// (`robot_name`, `robot_urdf`, `robot_profile`, `robot_scenario`): the channel record comes
/// before the first message, so even a killed recording keeps it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotSource {
    /// Where the URDF came from (a path, or `<builtin lwr4.urdf>`); mesh paths are relative
    /// to its directory.
    pub name: String,
    /// The URDF text.
    pub urdf: String,
    /// The robot profile TOML text, if the robot had one.
    pub profile: Option<String>,
    /// The scenario TOML text of a simulated recording: its `[tool]` and `rigid` are part of
    /// the model the monitors used (`collisense_sim::known_robot`), so replay takes them too.
    pub scenario: Option<String>,
}

impl RobotSource {
    /// A URDF file and, if given, its profile file, as text; `None` if the URDF cannot be
    /// read (an unreadable profile is left out). The name is the URDF's canonical path.
    pub fn from_files(urdf: &Path, profile: Option<&Path>) -> Option<Self> {
        let name = std::fs::canonicalize(urdf).unwrap_or_else(|_| urdf.to_path_buf());
        Some(RobotSource {
            name: name.display().to_string(),
            urdf: std::fs::read_to_string(urdf).ok()?,
            profile: profile.and_then(|p| std::fs::read_to_string(p).ok()),
            scenario: None,
        })
    }
}

/// Uncompressed size at which a chunk is closed [bytes].
const CHUNK_SIZE: usize = 256 * 1024;

/// Uncompressed size of a chunk of joint states [bytes]: smaller, so that a file cut
/// anywhere has its joint states nearly as far as its other streams (about 90 samples of a
/// 7-dof arm behind at most).
const JOINT_STATE_CHUNK_SIZE: usize = 64 * 1024;

/// An MCAP recorder.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    file: String,
    joint_state: u16,
    joint_state_cdr: bool,
    ground_truth: u16,
    events: u16,
    monitors: HashMap<String, u16>,
    ros2_joint_states: Option<u16>,
    ros2_wrench_schema: Option<u16>,
    ros2_wrenches: HashMap<String, u16>,
    joint_names: Vec<String>,
    sequence: u32,
    /// Joint states wait here and go to the file in chunks of their own, so that a replay
    /// decompresses nothing else.
    pending: Vec<(MessageHeader, Vec<u8>)>,
    pending_bytes: usize,
    last_flush: Instant,
    flush_every: Duration,
    finished: bool,
}

fn io(file: &str, e: impl std::fmt::Display) -> LogError {
    LogError::Io {
        file: file.to_owned(),
        message: e.to_string(),
    }
}

/// A failure to write `file`, with every cause (the MCAP writer's "I/O error from writing"
/// alone hid the "No space left on device" beneath it).
fn written(file: &str, e: impl std::error::Error) -> LogError {
    let mut message = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        message = format!("{message}: {c}");
        cause = c.source();
    }
    LogError::Write {
        file: file.to_owned(),
        message,
    }
}

impl Recorder<BufWriter<File>> {
    /// Creates `path` for a robot with these joint names.
    pub fn create(
        path: &Path,
        joint_names: &[String],
        options: &RecordOptions,
    ) -> Result<Self, LogError> {
        let file = path.display().to_string();
        let f = File::create(path).map_err(|e| LogError::Write {
            file: file.clone(),
            message: format!("cannot create: {e}"),
        })?;
        Recorder::new(BufWriter::new(f), &file, joint_names, options)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// A recorder on any seekable writer (`file` names it in errors).
    pub fn new(
        w: W,
        file: &str,
        joint_names: &[String],
        options: &RecordOptions,
    ) -> Result<Self, LogError> {
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .profile("")
            .library(concat!("collisense ", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(CHUNK_SIZE as u64))
            .create(w)
            .map_err(|e| written(file, e))?;
        let mut meta = BTreeMap::new();
        meta.insert(
            "joint_names".to_owned(),
            serde_json::to_string(joint_names).unwrap_or_default(),
        );
        if let Some(r) = &options.robot {
            meta.insert("robot_name".to_owned(), r.name.clone());
            meta.insert("robot_urdf".to_owned(), r.urdf.clone());
            if let Some(p) = &r.profile {
                meta.insert("robot_profile".to_owned(), p.clone());
            }
            if let Some(sc) = &r.scenario {
                meta.insert("robot_scenario".to_owned(), sc.clone());
            }
        }
        let (js_schema, js_encoding) = match options.joint_state_encoding {
            JointStateEncoding::Json => (("collisense.JointState", "jsonschema"), "json"),
            JointStateEncoding::Cdr => ((ros2::COLLISENSE_JOINT_STATE, "ros2msg"), "cdr"),
        };
        let js_text = match options.joint_state_encoding {
            JointStateEncoding::Json => joint_state_schema(),
            JointStateEncoding::Cdr => ros2::COLLISENSE_JOINT_STATE_SCHEMA.to_owned(),
        };
        let mut add = |(name, schema_encoding): (&str, &str),
                       schema: String,
                       topic: &str,
                       encoding: &str,
                       meta: &BTreeMap<String, String>|
         -> Result<u16, LogError> {
            let s = writer
                .add_schema(name, schema_encoding, schema.as_bytes())
                .map_err(|e| written(file, e))?;
            writer
                .add_channel(s, topic, encoding, meta)
                .map_err(|e| written(file, e))
        };
        let joint_state = add(js_schema, js_text, JOINT_STATE, js_encoding, &meta)?;
        let ground_truth = add(
            ("collisense.GroundTruth", "jsonschema"),
            ground_truth_schema(),
            GROUND_TRUTH,
            "json",
            &meta,
        )?;
        let events = add(
            ("collisense.Event", "jsonschema"),
            event_schema(),
            EVENTS,
            "json",
            &BTreeMap::new(),
        )?;
        let (ros2_joint_states, ros2_wrench_schema) = if options.ros2 {
            let js = writer
                .add_schema(
                    "sensor_msgs/msg/JointState",
                    "ros2msg",
                    ros2::JOINT_STATE_SCHEMA.as_bytes(),
                )
                .map_err(|e| written(file, e))?;
            let ws = writer
                .add_schema(
                    "geometry_msgs/msg/WrenchStamped",
                    "ros2msg",
                    ros2::WRENCH_STAMPED_SCHEMA.as_bytes(),
                )
                .map_err(|e| written(file, e))?;
            (
                Some(
                    writer
                        .add_channel(js, ROS2_JOINT_STATES, "cdr", &BTreeMap::new())
                        .map_err(|e| written(file, e))?,
                ),
                Some(ws),
            )
        } else {
            (None, None)
        };
        Ok(Recorder {
            writer,
            file: file.to_owned(),
            joint_state,
            joint_state_cdr: options.joint_state_encoding == JointStateEncoding::Cdr,
            ground_truth,
            events,
            monitors: HashMap::new(),
            ros2_joint_states,
            ros2_wrench_schema,
            ros2_wrenches: HashMap::new(),
            joint_names: joint_names.to_vec(),
            sequence: 0,
            pending: Vec::new(),
            pending_bytes: 0,
            last_flush: Instant::now(),
            flush_every: Duration::from_secs(1),
            finished: false,
        })
    }

    fn header(&mut self, channel: u16, t: Stamp) -> MessageHeader {
        self.sequence = self.sequence.wrapping_add(1);
        MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t.nanos(),
            publish_time: t.nanos(),
        }
    }

    fn put(&mut self, channel: u16, t: Stamp, data: &[u8]) -> Result<(), LogError> {
        let header = self.header(channel, t);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| written(&self.file, e))?;
        self.flush_if_due()
    }

    fn flush_if_due(&mut self) -> Result<(), LogError> {
        if self.last_flush.elapsed() >= self.flush_every {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the waiting joint states as chunks of their own.
    fn write_pending(&mut self) -> Result<(), LogError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        // Close the chunk of other messages, write the joint states, close their chunk.
        self.writer.flush().map_err(|e| written(&self.file, e))?;
        // Taken first: after a failed write nothing is written twice.
        self.pending_bytes = 0;
        for (header, data) in std::mem::take(&mut self.pending) {
            self.writer
                .write_to_known_channel(&header, &data)
                .map_err(|e| written(&self.file, e))?;
        }
        self.writer.flush().map_err(|e| written(&self.file, e))
    }

    fn monitor_channel(&mut self, name: &str) -> Result<u16, LogError> {
        if let Some(&c) = self.monitors.get(name) {
            return Ok(c);
        }
        let s = self
            .writer
            .add_schema(
                "collisense.Monitor",
                "jsonschema",
                monitor_schema().as_bytes(),
            )
            .map_err(|e| written(&self.file, e))?;
        let mut meta = BTreeMap::new();
        meta.insert(
            "joint_names".to_owned(),
            serde_json::to_string(&self.joint_names).unwrap_or_default(),
        );
        let c = self
            .writer
            .add_channel(s, &format!("{MONITOR_PREFIX}{name}"), "json", &meta)
            .map_err(|e| written(&self.file, e))?;
        self.monitors.insert(name.to_owned(), c);
        Ok(c)
    }

    /// Writes a joint state.
    pub fn joint_state(&mut self, m: &JointStateMsg) -> Result<(), LogError> {
        let data = if self.joint_state_cdr {
            ros2::encode_collisense_joint_state(m)
        } else {
            serde_json::to_vec(m).map_err(|e| written(&self.file, e))?
        };
        let header = self.header(self.joint_state, m.timestamp);
        self.pending_bytes += data.len();
        self.pending.push((header, data));
        if self.pending_bytes >= JOINT_STATE_CHUNK_SIZE {
            self.write_pending()?;
        }
        self.flush_if_due()?;
        if let Some(c) = self.ros2_joint_states {
            let data = ros2::encode_joint_state(
                m.timestamp.secs(),
                &self.joint_names,
                &m.q,
                &m.qd,
                // A message with only the motor torque has it as the effort.
                if m.tau_j.is_empty() {
                    &m.tau_m
                } else {
                    &m.tau_j
                },
            );
            self.put(c, m.timestamp, &data)?;
        }
        Ok(())
    }

    /// Writes a monitor output on `/monitor/<name>`.
    pub fn monitor(&mut self, name: &str, m: &MonitorMsg) -> Result<(), LogError> {
        let c = self.monitor_channel(name)?;
        let data = serde_json::to_vec(m).map_err(|e| written(&self.file, e))?;
        self.put(c, m.timestamp, &data)?;
        if let (Some(schema), Some(w)) = (self.ros2_wrench_schema, &m.wrench) {
            let c = match self.ros2_wrenches.get(name) {
                Some(&c) => c,
                None => {
                    let c = self
                        .writer
                        .add_channel(schema, &format!("/wrench/{name}"), "cdr", &BTreeMap::new())
                        .map_err(|e| written(&self.file, e))?;
                    self.ros2_wrenches.insert(name.to_owned(), c);
                    c
                }
            };
            let data = ros2::encode_wrench_stamped(m.timestamp.secs(), &w.link, w.force, w.moment);
            self.put(c, m.timestamp, &data)?;
        }
        Ok(())
    }

    /// Writes the ground truth of a sample.
    pub fn ground_truth(&mut self, m: &GroundTruthMsg) -> Result<(), LogError> {
        let data = serde_json::to_vec(m).map_err(|e| written(&self.file, e))?;
        self.put(self.ground_truth, m.timestamp, &data)
    }

    /// Writes an event.
    pub fn event(&mut self, m: &EventMsg) -> Result<(), LogError> {
        let data = serde_json::to_vec(m).map_err(|e| written(&self.file, e))?;
        self.put(self.events, m.timestamp, &data)
    }

    /// Finishes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.write_pending()?;
        self.writer.flush().map_err(|e| written(&self.file, e))?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Writes the summary and the footer.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.finished = true;
        self.write_pending()?;
        self.writer.finish().map_err(|e| written(&self.file, e))?;
        Ok(())
    }
}

impl<W: Write + Seek> Drop for Recorder<W> {
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.write_pending();
            let _ = self.writer.finish();
        }
    }
}

/// Everything read back from a recording.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// Joint names (from the channel metadata, or the ROS 2 message).
    pub joint_names: Vec<String>,
    /// Joint states in time order.
    pub joint_states: Vec<JointStateMsg>,
    /// Monitor outputs per monitor name.
    pub monitors: BTreeMap<String, Vec<MonitorMsg>>,
    /// Ground truth.
    pub ground_truth: Vec<GroundTruthMsg>,
    /// Events.
    pub events: Vec<EventMsg>,
    /// Topics and schema names of the channels with messages, in the order their first
    /// messages come (from [`read_joint_states`] on a finished file: the chunks read first,
    /// then the other channels by id).
    pub channels: Vec<(String, String)>,
    /// True if the file ended early (a killed recording, possibly padded with zeros after the
    /// cut): everything before is kept.
    pub truncated: bool,
    /// The robot stored with the joint states, if the recorder was given one.
    pub robot: Option<RobotSource>,
}

/// Reads a recording: our channels, and any `sensor_msgs/msg/JointState` channel (CDR) as joint
/// states when there is no `/joint_state` channel. A file cut short (a killed recorder) is read
/// up to its last complete chunk and flagged `truncated`.
pub fn read(path: &Path) -> Result<Recording, LogError> {
    read_path(path, Streams::All)
}

/// What to decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Streams {
    /// Every channel.
    #[default]
    All,
    /// Only the joint states (what a replay needs): the other channels are skipped undecoded.
    JointStates,
}

/// [`read`] from bytes; `file` names them in errors.
pub fn read_bytes(data: &[u8], file: &str) -> Result<Recording, LogError> {
    read_bytes_with(data, file, Streams::All)
}

/// Reads only the joint states of a recording (fast: the other channels are not decoded).
pub fn read_joint_states(path: &Path) -> Result<Recording, LogError> {
    read_path(path, Streams::JointStates)
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A finished file is read in place: its summary from the end, then only the chunks wanted.
/// Anything else is read from disk record by record (a file that cannot be opened, or has
/// no MCAP magic, from its bytes, whose reader says what is wrong).
fn read_path(path: &Path, streams: Streams) -> Result<Recording, LogError> {
    let file = path.display().to_string();
    if let Some(rec) = read_file_indexed(path, &file, streams) {
        return rec;
    }
    if let Some(scan) = linear_scan::LinearScan::open(path) {
        return read_linear(scan, &file, streams, Some(path));
    }
    let data = std::fs::read(path).map_err(|e| io(&file, format!("cannot read: {e}")))?;
    read_bytes_with(&data, &file, streams)
}

/// A recording on disk that several reading threads read at offsets.
pub(crate) struct SharedFile {
    #[cfg(unix)]
    file: File,
    // Elsewhere a duplicated handle shares its cursor: one seek-and-read at a time.
    #[cfg(not(unix))]
    file: std::sync::Mutex<File>,
    len: u64,
}

impl SharedFile {
    pub(crate) fn new(file: File, len: u64) -> Self {
        SharedFile {
            #[cfg(unix)]
            file,
            #[cfg(not(unix))]
            file: std::sync::Mutex::new(file),
            len,
        }
    }

    /// Fills `buf` from `offset`; `false` if that is not all inside the file.
    #[cfg(unix)]
    pub(crate) fn read_at(&self, offset: u64, buf: &mut [u8]) -> bool {
        use std::os::unix::fs::FileExt;
        offset.saturating_add(buf.len() as u64) <= self.len
            && self.file.read_exact_at(buf, offset).is_ok()
    }

    /// Fills `buf` from `offset`; `false` if that is not all inside the file.
    #[cfg(not(unix))]
    pub(crate) fn read_at(&self, offset: u64, buf: &mut [u8]) -> bool {
        use std::io::{Read, SeekFrom};
        if offset.saturating_add(buf.len() as u64) > self.len {
            return false;
        }
        let Ok(mut f) = self.file.lock() else {
            return false;
        };
        f.seek(SeekFrom::Start(offset)).is_ok() && f.read_exact(buf).is_ok()
    }

    /// A chunk record's bytes into `buf`; `false` (and nothing allocated) if the index points
    /// outside the file.
    pub(crate) fn read_chunk(&self, c: &mcap::records::ChunkIndex, buf: &mut Vec<u8>) -> bool {
        if c.chunk_start_offset.saturating_add(c.chunk_length) > self.len {
            return false;
        }
        buf.resize(c.chunk_length as usize, 0);
        self.read_at(c.chunk_start_offset, buf)
    }
}

/// A finished file's summary, read from its end, and the file to read its chunks from;
/// `None` for a cut file or one without a summary.
pub(crate) fn open_summary(path: &Path) -> Option<(SharedFile, mcap::Summary)> {
    use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    use std::io::Read;
    let mut f = File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    if len < 2 * MAGIC.len() as u64 {
        return None;
    }
    let shared = SharedFile::new(f.try_clone().ok()?, len);
    let mut head = [0u8; 8];
    let mut tail = [0u8; 8];
    if !shared.read_at(0, &mut head) || !shared.read_at(len - 8, &mut tail) {
        return None;
    }
    if head != MAGIC || tail != MAGIC {
        return None;
    }
    let mut reader =
        SummaryReader::new_with_options(SummaryReaderOptions::default().with_file_size(len));
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(n) => {
                let got = f.read(reader.insert(n)).ok()?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = f.seek(to).ok()?;
                reader.notify_seeked(pos);
            }
        }
    }
    Some((shared, reader.finish()?))
}

fn read_file_indexed(
    path: &Path,
    file: &str,
    streams: Streams,
) -> Option<Result<Recording, LogError>> {
    let (shared, summary) = open_summary(path)?;
    read_indexed(&summary, file, streams, &|c, buf| shared.read_chunk(c, buf))
}

/// [`read_bytes`] decoding only `streams`.
///
/// A finished file is read through its summary: the chunk index says which chunks hold the
/// wanted channels (a recorder keeps joint states in chunks of their own), and the chunks are
/// decompressed and decoded on every core. The result is checked against the summary's
/// message counts; a cut file, or one whose summary does not add up, is read linearly.
pub fn read_bytes_with(data: &[u8], file: &str, streams: Streams) -> Result<Recording, LogError> {
    if !data.starts_with(MAGIC) {
        return Err(LogError::Mcap {
            file: file.to_owned(),
            message: if data.is_empty() {
                "the file is empty".into()
            } else {
                "no MCAP magic at the start".into()
            },
        });
    }
    let finished = data.len() >= 2 * MAGIC.len() && data.ends_with(MAGIC);
    if finished {
        let summary = mcap::Summary::read(data).ok().flatten();
        let rec = summary.and_then(|summary| {
            read_indexed(&summary, file, streams, &|c, buf| {
                let start = c.chunk_start_offset as usize;
                let Some(bytes) = data.get(start..start.saturating_add(c.chunk_length as usize))
                else {
                    return false;
                };
                buf.clear();
                buf.extend_from_slice(bytes);
                true
            })
        });
        if let Some(rec) = rec {
            return rec;
        }
    }
    let scan = linear_scan::LinearScan::from_bytes(data, finished);
    read_linear(scan, file, streams, None)
}

/// What a channel's messages are, from its topic, schema and encoding; `Err` is the reason
/// its messages cannot be read.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Kind {
    JointState,
    JointStateCdr,
    GroundTruth,
    Event,
    Monitor(String),
    Ros,
    Other,
}

/// Records a joint-state channel `ch` in `rec`: the channel, and the joint names and robot its
/// metadata carries.
pub(crate) fn joint_state_header(ch: &mcap::Channel, rec: &mut Recording) {
    let schema = ch.schema.as_ref().map_or("", |s| s.name.as_str());
    rec.channels.push((ch.topic.clone(), schema.to_owned()));
    if let Some(names) = ch.metadata.get("joint_names") {
        rec.joint_names = serde_json::from_str(names).unwrap_or_default();
    }
    if let (Some(name), Some(urdf)) = (ch.metadata.get("robot_name"), ch.metadata.get("robot_urdf"))
    {
        rec.robot = Some(RobotSource {
            name: name.clone(),
            urdf: urdf.clone(),
            profile: ch.metadata.get("robot_profile").cloned(),
            scenario: ch.metadata.get("robot_scenario").cloned(),
        });
    }
}

/// Why a message on a second joint-state channel beside `topic` is refused.
pub(crate) fn second_joint_state_channel(topic: &str) -> String {
    format!(
        "a second joint-state channel beside {topic}: collisense reads one series; write the other to another file"
    )
}

pub(crate) fn kind(ch: &mcap::Channel) -> Result<Kind, String> {
    let schema = ch.schema.as_ref().map_or("", |s| s.name.as_str());
    let expect = |want: &str, k: Kind| {
        if schema == want {
            Ok(k)
        } else {
            Err(format!("schema is \"{schema}\", expected \"{want}\""))
        }
    };
    if ch.topic == JOINT_STATE && schema == ros2::COLLISENSE_JOINT_STATE {
        if ch.message_encoding != "cdr" {
            return Err(format!(
                "{schema} in encoding \"{}\": only cdr is read",
                ch.message_encoding
            ));
        }
        Ok(Kind::JointStateCdr)
    } else if ch.topic == JOINT_STATE {
        expect("collisense.JointState", Kind::JointState)
    } else if ch.topic == GROUND_TRUTH {
        expect("collisense.GroundTruth", Kind::GroundTruth)
    } else if ch.topic == EVENTS {
        expect("collisense.Event", Kind::Event)
    } else if let Some(name) = ch.topic.strip_prefix(MONITOR_PREFIX) {
        expect("collisense.Monitor", Kind::Monitor(name.to_owned()))
    } else if schema == "sensor_msgs/msg/JointState" || schema == "sensor_msgs/JointState" {
        if ch.message_encoding != "cdr" {
            return Err(format!(
                "JointState in encoding \"{}\": only cdr is read",
                ch.message_encoding
            ));
        }
        Ok(Kind::Ros)
    } else {
        Ok(Kind::Other)
    }
}

/// Whether `streams` wants a channel when nothing else is known (linear reading).
fn wanted(streams: Streams, ch: &mcap::Channel) -> bool {
    streams == Streams::All
        || ch.topic == JOINT_STATE
        || ch
            .schema
            .as_ref()
            .is_some_and(|s| s.name.ends_with("JointState"))
}

/// One message, decoded.
pub(crate) enum Decoded {
    JointState(JointStateMsg),
    GroundTruth(GroundTruthMsg),
    Event(EventMsg),
    Monitor(MonitorMsg),
    Ros(ros2::RosJointState),
    Other,
    Bad(String),
}

/// Decodes a joint state of either encoding into `m`, reusing its vectors.
pub(crate) fn decode_joint_state_into(
    kind: &Kind,
    data: &[u8],
    m: &mut JointStateMsg,
) -> Result<(), String> {
    match kind {
        Kind::JointState => {
            if !joint_state_json::parse_into(data, m) {
                *m = serde_json::from_slice(data)
                    .map_err(|e| format!("not a collisense.JointState: {e}"))?;
            }
            Ok(())
        }
        Kind::JointStateCdr => ros2::decode_collisense_joint_state_into(data, m)
            .map_err(|e| format!("not a CDR {}: {e}", ros2::COLLISENSE_JOINT_STATE)),
        _ => Err("not a joint state".into()),
    }
}

pub(crate) fn decode(kind: &Result<Kind, String>, data: &[u8]) -> Decoded {
    fn json<T: serde::de::DeserializeOwned>(
        data: &[u8],
        what: &str,
        f: impl FnOnce(T) -> Decoded,
    ) -> Decoded {
        match serde_json::from_slice(data) {
            Ok(m) => f(m),
            Err(e) => Decoded::Bad(format!("not a {what}: {e}")),
        }
    }
    match kind {
        Err(e) => Decoded::Bad(e.clone()),
        Ok(k @ (Kind::JointState | Kind::JointStateCdr)) => {
            let mut m = JointStateMsg::default();
            match decode_joint_state_into(k, data, &mut m) {
                Ok(()) => Decoded::JointState(m),
                Err(e) => Decoded::Bad(e),
            }
        }
        Ok(Kind::GroundTruth) => json(data, "collisense.GroundTruth", Decoded::GroundTruth),
        Ok(Kind::Event) => json(data, "collisense.Event", Decoded::Event),
        Ok(Kind::Monitor(_)) => json(data, "collisense.Monitor", Decoded::Monitor),
        Ok(Kind::Ros) => match ros2::decode_joint_state(data) {
            Ok(m) => Decoded::Ros(m),
            Err(e) => Decoded::Bad(format!("not a CDR sensor_msgs/JointState: {e}")),
        },
        Ok(Kind::Other) => Decoded::Other,
    }
}

struct ChannelState {
    topic: String,
    kind: Result<Kind, String>,
    count: usize,
    last_time: Option<f64>,
}

/// Puts decoded messages, in file order, into a [`Recording`]: counts each channel's
/// messages, checks that time never goes back, and turns a bad message into its error.
struct Collector<'f> {
    file: &'f str,
    rec: Recording,
    ros_states: Vec<ros2::RosJointState>,
    channels: HashMap<u16, ChannelState>,
    /// The channel the joint states come from, and the one the ROS 2 joint states do.
    joint_state_channel: Option<(u16, String)>,
    ros_channel: Option<(u16, String)>,
}

impl<'f> Collector<'f> {
    fn new(file: &'f str) -> Self {
        Collector {
            file,
            rec: Recording::default(),
            ros_states: Vec::new(),
            channels: HashMap::new(),
            joint_state_channel: None,
            ros_channel: None,
        }
    }

    /// Registers a channel the first time one of its messages is seen.
    fn see(&mut self, ch: &mcap::Channel) {
        if self.channels.contains_key(&ch.id) {
            return;
        }
        let schema = ch
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        if ch.topic == JOINT_STATE {
            joint_state_header(ch, &mut self.rec);
        } else {
            self.rec.channels.push((ch.topic.clone(), schema));
        }
        self.channels.insert(
            ch.id,
            ChannelState {
                topic: ch.topic.clone(),
                kind: kind(ch),
                count: 0,
                last_time: None,
            },
        );
    }

    /// Takes the next message of channel `id` (already [`Collector::see`]n).
    fn take(&mut self, id: u16, m: Decoded) -> Result<(), LogError> {
        let Some(c) = self.channels.get_mut(&id) else {
            return Ok(());
        };
        let index = c.count;
        c.count += 1;
        let time = match &m {
            Decoded::JointState(s) => Some(s.time()),
            Decoded::GroundTruth(g) => Some(g.timestamp.secs()),
            Decoded::Monitor(o) => Some(o.timestamp.secs()),
            Decoded::Ros(r) => Some(r.t),
            _ => None,
        };
        let bad = |message: String| LogError::Message {
            file: self.file.to_owned(),
            channel: c.topic.clone(),
            index,
            message,
        };
        if let Decoded::Bad(e) = m {
            return Err(bad(e));
        }
        // One series of each: two channels (a robot's states and a controller's desired
        // ones, say) would interleave into one.
        let first = match m {
            Decoded::JointState(_) => Some(&mut self.joint_state_channel),
            Decoded::Ros(_) => Some(&mut self.ros_channel),
            _ => None,
        };
        if let Some(first) = first {
            match first {
                Some((k, topic)) if *k != id => {
                    return Err(bad(second_joint_state_channel(topic)));
                }
                Some(_) => {}
                None => *first = Some((id, c.topic.clone())),
            }
        }
        if let Some(t) = time {
            if let Some(p) = c.last_time {
                if t < p {
                    return Err(bad(format!("time goes back from {p:.6} s to {t:.6} s")));
                }
            }
            c.last_time = Some(t);
        }
        match m {
            Decoded::JointState(s) => self.rec.joint_states.push(s),
            Decoded::GroundTruth(g) => self.rec.ground_truth.push(g),
            Decoded::Event(e) => self.rec.events.push(e),
            Decoded::Monitor(o) => {
                if let Ok(Kind::Monitor(name)) = &c.kind {
                    match self.rec.monitors.get_mut(name) {
                        Some(v) => v.push(o),
                        None => {
                            self.rec.monitors.insert(name.clone(), vec![o]);
                        }
                    }
                }
            }
            Decoded::Ros(r) => self.ros_states.push(r),
            Decoded::Other | Decoded::Bad(_) => {}
        }
        Ok(())
    }

    fn finish(self) -> Result<Recording, LogError> {
        ros_into_joint_states(self.file, self.rec, self.ros_states)
    }
}

/// What one worker made of its chunks: the channels in the order their first messages came,
/// and the wanted messages decoded, in file order.
#[derive(Default)]
struct Part {
    first_seen: Vec<u16>,
    messages: Vec<(u16, Decoded)>,
}

/// Fills a buffer with a chunk record's bytes (`chunk_length` from `chunk_start_offset`).
type LoadChunk<'l> = dyn Fn(&mcap::records::ChunkIndex, &mut Vec<u8>) -> bool + Sync + 'l;

/// Reads a finished file through its summary, in parallel; `None` if the summary is missing,
/// unreadable or does not add up (the caller then reads linearly).
fn read_indexed(
    summary: &mcap::Summary,
    file: &str,
    streams: Streams,
    load: &LoadChunk,
) -> Option<Result<Recording, LogError>> {
    let stats = summary.stats.as_ref()?;
    // The channels to decode: in joint-state mode the /joint_state channel, or failing that
    // every JointState-schema channel.
    let ids: Vec<u16> = match streams {
        Streams::All => summary.channels.keys().copied().collect(),
        Streams::JointStates => {
            // An empty /joint_state channel leaves the ROS 2 states to stand in, as in the
            // linear reading.
            let ours: Vec<u16> = summary
                .channels
                .values()
                .filter(|c| c.topic == JOINT_STATE)
                .filter(|c| {
                    stats
                        .channel_message_counts
                        .get(&c.id)
                        .is_some_and(|&n| n > 0)
                })
                .map(|c| c.id)
                .collect();
            if ours.is_empty() {
                summary
                    .channels
                    .values()
                    .filter(|c| wanted(Streams::JointStates, c))
                    .map(|c| c.id)
                    .collect()
            } else {
                ours
            }
        }
    };
    let kinds: HashMap<u16, Result<Kind, String>> = ids
        .iter()
        .filter_map(|id| summary.channels.get(id).map(|c| (*id, kind(c))))
        .collect();
    let mut chunks: Vec<&mcap::records::ChunkIndex> = summary
        .chunk_indexes
        .iter()
        .filter(|c| {
            c.message_index_offsets.is_empty()
                || c.message_index_offsets
                    .keys()
                    .any(|id| kinds.contains_key(id))
        })
        .collect();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    // Contiguous runs of chunks of about equal uncompressed size, one per core.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let total = chunks
        .iter()
        .fold(0u64, |a, c| a.saturating_add(c.uncompressed_size));
    let per = total / cores.max(1) as u64 + 1;
    let mut runs: Vec<&[&mcap::records::ChunkIndex]> = Vec::new();
    let (mut start, mut acc) = (0, 0u64);
    for (k, c) in chunks.iter().enumerate() {
        acc = acc.saturating_add(c.uncompressed_size);
        if (acc >= per && runs.len() + 1 < cores) || k + 1 == chunks.len() {
            runs.push(&chunks[start..=k]);
            start = k + 1;
            acc = 0;
        }
    }
    let work = |run: &[&mcap::records::ChunkIndex]| -> Option<Part> {
        let mut part = Part::default();
        let mut seen: Vec<u16> = Vec::new();
        let mut buf = Vec::new();
        let mut reader = chunk_reader::ChunkReader::new();
        for c in run {
            if !load(c, &mut buf) {
                return None;
            }
            reader.messages(&buf, |id, data| {
                if !seen.contains(&id) {
                    seen.push(id);
                    part.first_seen.push(id);
                }
                if let Some(k) = kinds.get(&id) {
                    part.messages.push((id, decode(k, data)));
                }
            })?;
        }
        Some(part)
    };
    let parts: Vec<Option<Part>> = if runs.len() <= 1 {
        runs.iter().map(|r| work(r)).collect()
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = runs.iter().map(|r| s.spawn(|| work(r))).collect();
            handles
                .into_iter()
                .map(|h| h.join().ok().flatten())
                .collect()
        })
    };
    let mut col = Collector::new(file);
    col.rec.truncated = false;
    let mut counts: HashMap<u16, u64> = HashMap::new();
    for part in parts {
        let part = part?;
        for id in &part.first_seen {
            col.see(summary.channels.get(id)?);
        }
        for (id, m) in part.messages {
            *counts.entry(id).or_insert(0) += 1;
            if let Err(e) = col.take(id, m) {
                return Some(Err(e));
            }
        }
    }
    // Every message the summary counts on a decoded channel must have been found in a chunk
    // (a writer may also put messages outside chunks).
    for id in kinds.keys() {
        let want = stats.channel_message_counts.get(id).copied().unwrap_or(0);
        if counts.get(id).copied().unwrap_or(0) != want {
            return None;
        }
    }
    if streams == Streams::JointStates {
        // The channels the summary counts messages on, though their chunks were not read.
        let mut rest: Vec<&Arc<mcap::Channel>> = summary
            .channels
            .values()
            .filter(|c| {
                stats
                    .channel_message_counts
                    .get(&c.id)
                    .is_some_and(|&n| n > 0)
            })
            .filter(|c| !col.channels.contains_key(&c.id))
            .collect();
        rest.sort_by_key(|c| c.id);
        for c in rest {
            col.see(c);
        }
    }
    // A recording without a joint state still names its joints on the /joint_state channel.
    if col.rec.joint_names.is_empty() {
        if let Some(c) = summary.channels.values().find(|c| c.topic == JOINT_STATE) {
            col.see(c);
        }
    }
    Some(col.finish())
}

/// Reads a file record by record with `scan`, from the start: for cut files and files without
/// a usable summary; truncated if it is not finished. With the file's `path`, the joint
/// states read are checked against the count of its message indexes.
fn read_linear<R: std::io::Read>(
    mut scan: linear_scan::LinearScan<R>,
    file: &str,
    streams: Streams,
    path: Option<&Path>,
) -> Result<Recording, LogError> {
    let mut col = Collector::new(file);
    // A finished file ends with the footer and the magic; anything else was cut short.
    let extent = scan.extent();
    col.rec.truncated = !extent.1;
    let mut channels: HashMap<u16, mcap::Channel<'static>> = HashMap::new();
    let mut failed = None;
    let end = scan.run(|item| {
        let (id, data) = match item {
            linear_scan::Item::Channel(ch) => {
                channels.entry(ch.id).or_insert(ch);
                return true;
            }
            linear_scan::Item::Message { channel, data } => (channel, data),
        };
        let Some(ch) = channels.get(&id) else {
            failed = Some(LogError::Mcap {
                file: file.to_owned(),
                message: format!("a message on channel {id}, which no channel record defines"),
            });
            return false;
        };
        col.see(ch);
        if !wanted(streams, ch) {
            return true;
        }
        let m = decode(&col.channels[&id].kind, data);
        match col.take(id, m) {
            Ok(()) => true,
            Err(e) => {
                failed = Some(e);
                false
            }
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    match end {
        // A killed recording ends inside a chunk or the summary: keep what was read.
        Ok(linear_scan::End::Cut) => col.rec.truncated = true,
        Ok(_) => {}
        Err(message) => {
            return Err(LogError::Mcap {
                file: file.to_owned(),
                message,
            });
        }
    }
    // Every complete chunk's joint states must have been read: fewer means a chunk before
    // the cut could not be (its header damaged, say), which the scan takes for the cut.
    let ours = col
        .channels
        .iter()
        .find(|(_, c)| {
            c.topic == JOINT_STATE && matches!(c.kind, Ok(Kind::JointState | Kind::JointStateCdr))
        })
        .map(|(id, _)| *id);
    if let (Some(path), Some(id)) = (path, ours) {
        let read = col.rec.joint_states.len();
        if let Some(expected) = linear_scan::count_messages(path, id, extent) {
            if read < expected {
                return Err(LogError::Mcap {
                    file: file.to_owned(),
                    message: format!(
                        "the file's message indexes count {expected} joint states and only \
                         {read} could be read: it is damaged after them"
                    ),
                });
            }
        }
    }
    col.finish()
}

/// A file with only ROS 2 joint states reads them as joint states (theta = q, tau_J = effort).
fn ros_into_joint_states(
    file: &str,
    mut rec: Recording,
    ros_states: Vec<ros2::RosJointState>,
) -> Result<Recording, LogError> {
    if rec.joint_states.is_empty() && !ros_states.is_empty() {
        rec.joint_names = ros_states[0].name.clone();
        let n = rec.joint_names.len();
        for (k, mut s) in ros_states.into_iter().enumerate() {
            // Each message names its joints: one that lists them in another order is put in
            // the first message's (its values used to land on the wrong joints).
            if s.name != rec.joint_names {
                let order: Option<Vec<usize>> = (s.name.len() == n)
                    .then(|| {
                        rec.joint_names
                            .iter()
                            .map(|j| s.name.iter().position(|x| x == j))
                            .collect()
                    })
                    .flatten();
                let Some(order) = order else {
                    return Err(LogError::Message {
                        file: file.to_owned(),
                        channel: "sensor_msgs/JointState".into(),
                        index: k,
                        message: format!(
                            "joints {:?} are not those of the first message, {:?}",
                            s.name, rec.joint_names
                        ),
                    });
                };
                let permute = |v: &[f64]| -> Vec<f64> {
                    if v.len() == n {
                        order.iter().map(|&i| v[i]).collect()
                    } else {
                        v.to_vec()
                    }
                };
                s.position = permute(&s.position);
                s.velocity = permute(&s.velocity);
                s.effort = permute(&s.effort);
            }
            if s.position.len() != n
                || (!s.velocity.is_empty() && s.velocity.len() != n)
                || (!s.effort.is_empty() && s.effort.len() != n)
            {
                return Err(LogError::Message {
                    file: file.to_owned(),
                    channel: "sensor_msgs/JointState".into(),
                    index: k,
                    message: format!(
                        "{} names but {} positions, {} velocities, {} efforts",
                        n,
                        s.position.len(),
                        s.velocity.len(),
                        s.effort.len()
                    ),
                });
            }
            // Missing velocities or efforts stay empty: `JointStateMsg::to_joint_state` names
            // them (read as zeros they made a still arm's residual a collision).
            let (velocity, effort) = (s.velocity, s.effort);
            rec.joint_states.push(JointStateMsg {
                timestamp: Stamp::from_secs(s.t),
                t: Some(s.t),
                theta: s.position.clone(),
                q: s.position,
                qd: velocity.clone(),
                theta_dot: velocity,
                tau_m: effort.clone(),
                tau_j: effort,
            });
        }
    }
    Ok(rec)
}
