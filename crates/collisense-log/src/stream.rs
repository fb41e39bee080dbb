//! Joint states streamed out of a recording in order, decoded ahead on the other cores.
//!
//! A replay through [`crate::read_joint_states`] first builds every sample in memory and only
//! then runs the monitors. Streaming instead decodes chunk k + 1, k + 2, ... on worker threads
//! while the caller runs its monitors on chunk k, so a replay costs about the slower of the
//! two rather than their sum, in memory bounded by a few chunks. A file of ours that its
//! summary cannot index (a killed recording) streams too: read record by record on a worker
//! thread, in memory of about a chunk.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use crate::chunk_reader::ChunkReader;
use crate::linear_scan::{Item, LinearScan, count_messages};
use crate::{
    JOINT_STATE, Kind, LogError, Recording, SharedFile, decode_joint_state_into,
    joint_state_header, kind, open_summary, read_joint_states, second_joint_state_channel,
};
use crate::{JointStateMsg, Stamp};

/// Chunks a worker may decode ahead of the caller.
const AHEAD: usize = 4;

/// Joint states per batch when a file is read record by record.
const LINEAR_BATCH: usize = 1024;

/// A chunk's joint states, flat: the caller refills one message from it, so no sample costs
/// an allocation (or a free on another thread than the one that allocated it).
struct Batch {
    /// Stamp, exact time and the six array lengths of each message.
    heads: Vec<(Stamp, Option<f64>, [u32; 6])>,
    /// Every message's q, qd, theta, theta_dot, tau_m, tau_j, one after the other.
    values: Vec<f64>,
    /// Why the message after the last one could not be decoded.
    bad: Option<String>,
}

impl Batch {
    fn with_capacity((heads, values): (usize, usize)) -> Self {
        Batch {
            heads: Vec::with_capacity(heads),
            values: Vec::with_capacity(values),
            bad: None,
        }
    }

    fn push(&mut self, m: &JointStateMsg) {
        let mut lens = [0u32; 6];
        for (l, v) in lens.iter_mut().zip(m.arrays()) {
            *l = v.len() as u32;
            self.values.extend_from_slice(v);
        }
        self.heads.push((m.timestamp, m.t, lens));
    }

    /// Hands the batch's messages to `take` through `m` (refilled in place), counting them in
    /// `index`; `Some(count)` when `take` asked to stop, an error where the batch's decoding
    /// stopped.
    fn deliver(
        &self,
        m: &mut JointStateMsg,
        index: &mut usize,
        take: &mut dyn FnMut(&JointStateMsg, usize) -> Result<bool, LogError>,
        bad: &dyn Fn(usize, String) -> LogError,
    ) -> Result<Option<usize>, LogError> {
        let mut at = 0;
        for &(timestamp, t, lens) in &self.heads {
            m.timestamp = timestamp;
            m.t = t;
            for (v, n) in m.arrays_mut().into_iter().zip(lens) {
                v.clear();
                v.extend_from_slice(&self.values[at..at + n as usize]);
                at += n as usize;
            }
            let go_on = take(m, *index)?;
            *index += 1;
            if !go_on {
                return Ok(Some(*index));
            }
        }
        match &self.bad {
            Some(e) => Err(bad(*index, e.clone())),
            None => Ok(None),
        }
    }
}

enum Source {
    /// A finished file of ours: its joint-state chunks, read on demand.
    Chunks {
        file: SharedFile,
        chunks: Vec<mcap::records::ChunkIndex>,
        channel: u16,
        kind: Kind,
        expected: usize,
    },
    /// A file of ours without a usable summary (cut short, say): read record by record,
    /// from just after its joint-state channel.
    Linear {
        scan: Box<LinearScan>,
        channel: u16,
        kind: Kind,
    },
    /// Anything else (a ROS 2 file, a foreign one): read whole first.
    Loaded(Vec<JointStateMsg>),
}

/// The joint states of a recording, to be taken in order with [`JointStateStream::for_each`].
pub struct JointStateStream {
    name: String,
    /// Joint names, robot and `truncated` of the recording (no messages in it; for a finished
    /// file its `channels` holds the joint-state channel only).
    pub info: Recording,
    /// How many joint states the recording holds (for a finished file, as its summary and
    /// message indexes count them; for a cut one, as its complete chunks do).
    pub len: usize,
    source: Source,
    /// For [`JointStateStream::select_joints`]: the recording's joint count (every array
    /// must have as many entries, or none) and, unless the selection is the recording's own
    /// order, each selected joint's index in the recording.
    order: Option<(usize, Option<Vec<usize>>)>,
    /// The recording's joint names, as recorded.
    recorded: Vec<String>,
}

impl JointStateStream {
    /// Opens a recording for streaming: a finished collisense file through its summary, a
    /// cut one record by record, anything else [`read_joint_states`] reads by reading it
    /// whole.
    pub fn open(path: &Path) -> Result<Self, LogError> {
        let name = path.display().to_string();
        if let Some(s) = Self::open_indexed(path, &name) {
            return Ok(s);
        }
        if let Some(s) = Self::open_linear(path, &name) {
            return Ok(s);
        }
        let mut info = read_joint_states(path)?;
        let states = std::mem::take(&mut info.joint_states);
        Ok(JointStateStream {
            name,
            recorded: info.joint_names.clone(),
            info,
            len: states.len(),
            source: Source::Loaded(states),
            order: None,
        })
    }

    fn open_indexed(path: &Path, name: &str) -> Option<Self> {
        let (file, summary) = open_summary(path)?;
        let stats = summary.stats.as_ref()?;
        let mut ours = summary.channels.values().filter(|c| c.topic == JOINT_STATE);
        let ch = ours.next()?;
        // Two /joint_state channels, or one of the wrong schema: the whole-file reader
        // says what is wrong.
        let k = match kind(ch) {
            Ok(k @ (Kind::JointState | Kind::JointStateCdr)) if ours.next().is_none() => k,
            _ => return None,
        };
        // The chunks holding joint states, by their message indexes. Their counts must add up
        // to the summary's before anything is handed out; a file where they do not (no
        // indexes, messages outside chunks) is read whole instead.
        let mut chunks: Vec<_> = summary
            .chunk_indexes
            .iter()
            .filter(|c| c.message_index_offsets.contains_key(&ch.id))
            .cloned()
            .collect();
        chunks.sort_by_key(|c| c.chunk_start_offset);
        let expected = usize::try_from(*stats.channel_message_counts.get(&ch.id)?).ok()?;
        let mut indexed = 0u64;
        for c in &chunks {
            // Message index record: opcode, u64 length, channel id u16, then a u32 byte
            // length of (log time, offset) pairs of 16 bytes each.
            let mut head = [0u8; 15];
            if !file.read_at(c.message_index_offsets[&ch.id], &mut head)
                || head[0] != mcap::records::op::MESSAGE_INDEX
                || u16::from_le_bytes([head[9], head[10]]) != ch.id
            {
                return None;
            }
            let bytes = u32::from_le_bytes([head[11], head[12], head[13], head[14]]);
            indexed += u64::from(bytes / 16);
        }
        if indexed != expected as u64 {
            return None;
        }
        let mut info = Recording::default();
        joint_state_header(ch, &mut info);
        Some(JointStateStream {
            name: name.to_owned(),
            len: expected,
            source: Source::Chunks {
                file,
                chunks,
                channel: ch.id,
                kind: k,
                expected,
            },
            order: None,
            recorded: info.joint_names.clone(),
            info,
        })
    }

    /// A file that starts as ours but has no summary to index it (a killed recorder's):
    /// scanned up to its joint-state channel, and its joint states counted from its message
    /// indexes. `None` leaves the file to the whole-file reader: no such channel before the
    /// first message (a foreign file), one of another schema (the reader says what is
    /// wrong), or no joint states on it (there may be ROS 2 ones).
    fn open_linear(path: &Path, name: &str) -> Option<Self> {
        let mut scan = LinearScan::open(path)?;
        let (_, finished) = scan.extent();
        let mut found = None;
        scan.run(|item| match item {
            Item::Channel(ch) if ch.topic == JOINT_STATE => {
                found = Some(ch);
                false
            }
            Item::Channel(_) => true,
            Item::Message { .. } => false,
        })
        .ok()?;
        let ch = found?;
        let k = match kind(&ch) {
            Ok(k @ (Kind::JointState | Kind::JointStateCdr)) => k,
            _ => return None,
        };
        let len = count_messages(path, ch.id, scan.extent())?;
        if len == 0 {
            return None;
        }
        let mut info = Recording {
            truncated: !finished,
            ..Default::default()
        };
        joint_state_header(&ch, &mut info);
        Some(JointStateStream {
            name: name.to_owned(),
            len,
            source: Source::Linear {
                scan: Box::new(scan),
                channel: ch.id,
                kind: k,
            },
            order: None,
            recorded: info.joint_names.clone(),
            info,
        })
    }

    /// The file's name as given to `open`, for messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Hands out each joint state with the joints `names`, in that order, however the
    /// recording orders them; joints of the recording that are not in `names` (a gripper's,
    /// say) are left out. An error names the joints the recording does not have. A recording
    /// without joint names is taken to be in the order of `names`.
    pub fn select_joints(&mut self, names: &[String]) -> Result<(), LogError> {
        let have = &self.recorded;
        let error = |message: String| LogError::Joints {
            file: self.name.clone(),
            channel: self
                .info
                .channels
                .first()
                .map_or_else(|| JOINT_STATE.to_owned(), |(topic, _)| topic.clone()),
            message,
        };
        if let Some(twice) = names
            .iter()
            .find(|n| have.iter().filter(|h| h == n).count() > 1)
        {
            return Err(error(format!(
                "joint {twice:?} appears twice in the recording ({have:?})"
            )));
        }
        if have.is_empty() || have.as_slice() == names {
            self.order = Some((names.len(), None));
            self.info.joint_names = names.to_vec();
            return Ok(());
        }
        let order: Vec<Option<usize>> = names
            .iter()
            .map(|n| have.iter().position(|h| h == n))
            .collect();
        let missing: Vec<&String> = names
            .iter()
            .zip(&order)
            .filter_map(|(n, o)| o.is_none().then_some(n))
            .collect();
        if !missing.is_empty() {
            return Err(error(format!(
                "it has no joint {missing:?} (its joints are {have:?})"
            )));
        }
        self.order = Some((have.len(), Some(order.into_iter().flatten().collect())));
        self.info.joint_names = names.to_vec();
        Ok(())
    }

    /// Calls `each(index, state)` for every joint state in order. Stops at the first bad
    /// message (its error names the channel and index) or when `each` returns `false`;
    /// returns how many states `each` saw.
    pub fn for_each(
        mut self,
        mut each: impl FnMut(usize, &JointStateMsg) -> bool,
    ) -> Result<usize, LogError> {
        let bad = |index: usize, message: String| LogError::Message {
            file: self.name.clone(),
            channel: JOINT_STATE.to_owned(),
            index,
            message,
        };
        let mut last: Option<f64> = None;
        let mut index = 0;
        let mut selected = JointStateMsg::default();
        let order = self.order.as_ref();
        // Checks time order, selects the joints, then hands the state on.
        let mut take = |m: &JointStateMsg, index: usize| -> Result<bool, LogError> {
            let m = match order {
                None => m,
                Some((n, None)) => {
                    check_lengths(m, *n).map_err(|e| bad(index, e))?;
                    m
                }
                Some((n, Some(order))) => {
                    check_lengths(m, *n).map_err(|e| bad(index, e))?;
                    select(m, order, &mut selected);
                    &selected
                }
            };
            let t = m.time();
            if let Some(p) = last {
                if t < p {
                    return Err(bad(
                        index,
                        format!("time goes back from {p:.6} s to {t:.6} s"),
                    ));
                }
            }
            last = Some(t);
            Ok(each(index, m))
        };
        let len = self.len;
        let (file, chunks, channel, joint_state, expected) = match &mut self.source {
            Source::Linear {
                scan,
                channel,
                kind,
            } => return linear(scan, *channel, kind, len, &mut take, &bad),
            Source::Loaded(states) => {
                // Already checked in order by the whole-file reader.
                for (k, m) in states.iter().enumerate() {
                    if !take(m, k)? {
                        return Ok(k + 1);
                    }
                }
                return Ok(states.len());
            }
            Source::Chunks {
                file,
                chunks,
                channel,
                kind,
                expected,
            } => (&*file, &*chunks, *channel, &*kind, *expected),
        };
        let workers = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, chunks.len().max(1));
        std::thread::scope(|s| -> Result<usize, LogError> {
            // Worker w decodes chunks w, w + workers, ...; the caller takes them in turn.
            let mut queues = Vec::with_capacity(workers);
            for w in 0..workers {
                let (tx, rx) = mpsc::sync_channel::<Option<Batch>>(AHEAD);
                queues.push(rx);
                s.spawn(move || {
                    let mut reader = ChunkReader::new();
                    let mut buf = Vec::new();
                    let mut scratch = JointStateMsg::default();
                    let mut size = (0, 0);
                    for c in chunks.iter().skip(w).step_by(workers) {
                        let mut batch = Batch::with_capacity(size);
                        let ok = file.read_chunk(c, &mut buf)
                            && reader
                                .messages(&buf, |id, data| {
                                    if id != channel || batch.bad.is_some() {
                                        return;
                                    }
                                    match decode_joint_state_into(joint_state, data, &mut scratch) {
                                        Ok(()) => batch.push(&scratch),
                                        Err(e) => batch.bad = Some(e),
                                    }
                                })
                                .is_some();
                        size = (batch.heads.len(), batch.values.len());
                        // A send fails when the caller has stopped: stop too.
                        if tx.send(ok.then_some(batch)).is_err() || !ok {
                            return;
                        }
                    }
                });
            }
            let mut m = JointStateMsg::default();
            for (k, c) in chunks.iter().enumerate() {
                let batch = queues[k % workers].recv().ok().flatten().ok_or_else(|| {
                    bad(
                        index,
                        format!(
                            "the chunk at byte {} holding it cannot be read (damaged or cut)",
                            c.chunk_start_offset
                        ),
                    )
                })?;
                if let Some(stopped) = batch.deliver(&mut m, &mut index, &mut take, &bad)? {
                    return Ok(stopped);
                }
            }
            if index != expected {
                return Err(LogError::Mcap {
                    file: self.name.clone(),
                    message: format!(
                        "the summary counts {expected} messages on {JOINT_STATE} but its chunks hold {index}"
                    ),
                });
            }
            Ok(index)
        })
    }
}

/// The joint states of channel `channel`, read on by `scan` on a worker thread and handed
/// to `take` in batches.
fn linear(
    scan: &mut LinearScan,
    channel: u16,
    kind: &Kind,
    expected: usize,
    take: &mut dyn FnMut(&JointStateMsg, usize) -> Result<bool, LogError>,
    bad: &dyn Fn(usize, String) -> LogError,
) -> Result<usize, LogError> {
    // Set when the caller leaves: the worker stops at its next record rather than reading on
    // to its next full batch (the rest of the file, where joint states are sparse).
    let left = AtomicBool::new(false);
    let left = &left;
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::sync_channel::<Batch>(AHEAD);
        s.spawn(move || {
            let mut scratch = JointStateMsg::default();
            let mut batch = Batch::with_capacity((0, 0));
            // Further /joint_state channels: a message on one is an error, as when read whole.
            let mut others = Vec::new();
            let end = scan.run(|item| match item {
                _ if left.load(Ordering::Relaxed) => false,
                Item::Channel(ch) => {
                    if ch.topic == JOINT_STATE && ch.id != channel && !others.contains(&ch.id) {
                        others.push(ch.id);
                    }
                    true
                }
                Item::Message { channel: id, data } => {
                    if id == channel {
                        if let Err(e) = decode_joint_state_into(kind, data, &mut scratch) {
                            batch.bad = Some(e);
                            return false;
                        }
                        batch.push(&scratch);
                    } else if others.contains(&id) {
                        batch.bad = Some(second_joint_state_channel(JOINT_STATE));
                        return false;
                    }
                    if batch.heads.len() < LINEAR_BATCH {
                        return true;
                    }
                    let size = (batch.heads.len(), batch.values.len());
                    let full = std::mem::replace(&mut batch, Batch::with_capacity(size));
                    // A send fails when the caller has stopped: stop too.
                    tx.send(full).is_ok()
                }
            });
            if let Err(e) = end {
                batch
                    .bad
                    .get_or_insert(format!("the file cannot be read on: {e}"));
            }
            let _ = tx.send(batch);
        });
        let delivered = (|| {
            let mut m = JointStateMsg::default();
            let mut index = 0;
            for batch in rx {
                if let Some(stopped) = batch.deliver(&mut m, &mut index, take, bad)? {
                    return Ok(stopped);
                }
            }
            // The message indexes count the joint states of every complete chunk: fewer read
            // means a chunk before the cut could not be (its header damaged, say), not a cut.
            if index < expected {
                return Err(bad(
                    index,
                    format!(
                        "the file's message indexes count {expected} joint states and only \
                         {index} could be read: it is damaged after them"
                    ),
                ));
            }
            Ok(index)
        })();
        left.store(true, Ordering::Relaxed);
        delivered
    })
}

/// Every array of `m` has `n` entries or none (a ROS message without efforts, say).
fn check_lengths(m: &JointStateMsg, n: usize) -> Result<(), String> {
    for (k, v) in m.arrays().into_iter().enumerate() {
        if !v.is_empty() && v.len() != n {
            return Err(format!(
                "{} has {} values for the recording's {n} joints",
                JointStateMsg::ARRAY_NAMES[k],
                v.len()
            ));
        }
    }
    Ok(())
}

/// Fills `out` with the joints `order` of `m`; an empty array stays empty.
fn select(m: &JointStateMsg, order: &[usize], out: &mut JointStateMsg) {
    out.timestamp = m.timestamp;
    out.t = m.t;
    for (v, o) in m.arrays().into_iter().zip(out.arrays_mut()) {
        o.clear();
        if !v.is_empty() {
            o.extend(order.iter().map(|&i| v[i]));
        }
    }
}
