//! A recording read record by record from disk, for a file its summary cannot index (a cut
//! recording, one without a summary): memory stays at about one chunk, whatever the file's
//! size, where reading it whole costs the file and every message decoded.
//!
//! Chunk CRCs are checked before any record of a chunk is handed out, so a damaged chunk is
//! an error, never data. A file that is not finished (no magic at its end) is read up to its
//! last complete record; zeros after the cut (a crashed recorder's preallocated tail) are no
//! records.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::chunk_reader::ChunkReader;
use crate::{MAGIC, SharedFile};

/// What a scan hands out, in file order.
pub(crate) enum Item<'a> {
    /// A channel, each time its record appears (a writer may repeat it).
    Channel(mcap::Channel<'static>),
    /// A message: its channel id and its data.
    Message { channel: u16, data: &'a [u8] },
}

/// How a scan ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum End {
    /// The data section ended (or the file, between two records).
    Done,
    /// The file ended inside a record: everything before it was handed out.
    Cut,
    /// The caller asked to stop.
    Stopped,
}

/// A file (or its bytes, `R = &[u8]`) being read from its start.
pub(crate) struct LinearScan<R = std::io::Take<File>> {
    reader: LinearReader,
    file: R,
    schemas: HashMap<u16, Arc<mcap::Schema<'static>>>,
    /// The bytes read: the file's, less the zeros after a cut.
    end: u64,
    /// Ends in the magic: a record ending early is damage, not a cut.
    finished: bool,
}

/// The file's length once zeros after a cut are left off; `true` if it is finished (ends in
/// the magic, so nothing is left off).
fn data_end(file: &mut File) -> std::io::Result<(u64, bool)> {
    let len = file.metadata()?.len();
    let mut tail = [0u8; 8];
    if len >= 2 * MAGIC.len() as u64 {
        file.seek(SeekFrom::Start(len - 8))?;
        file.read_exact(&mut tail)?;
        if tail == MAGIC {
            return Ok((len, true));
        }
    }
    // Backwards a block at a time to the last byte that is not zero.
    let mut block = vec![0u8; 64 << 10];
    let mut end = len;
    while end > 0 {
        let start = end.saturating_sub(block.len() as u64);
        let part = &mut block[..(end - start) as usize];
        file.seek(SeekFrom::Start(start))?;
        file.read_exact(part)?;
        if let Some(i) = part.iter().rposition(|&b| b != 0) {
            return Ok((start + i as u64 + 1, false));
        }
        end = start;
    }
    Ok((0, false))
}

/// The reader for a file of `end` bytes (after the zeros of a cut).
fn reader(end: u64) -> LinearReader {
    // A length from the file is believed only up to the file's size (at least 64 MiB, as a
    // compressed chunk may hold more than the file): a damaged one is an error, not an
    // allocation of whatever it says.
    let limit = usize::try_from(end.max(64 << 20)).unwrap_or(usize::MAX);
    LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(limit),
    )
}

impl LinearScan {
    /// Opens `path` at its start; `None` if it cannot be read or has no MCAP magic (the
    /// whole-file reader says which).
    pub(crate) fn open(path: &Path) -> Option<Self> {
        let mut file = File::open(path).ok()?;
        let (end, finished) = data_end(&mut file).ok()?;
        let mut head = [0u8; 8];
        file.seek(SeekFrom::Start(0)).ok()?;
        file.read_exact(&mut head).ok()?;
        if head != MAGIC {
            return None;
        }
        file.seek(SeekFrom::Start(0)).ok()?;
        Some(LinearScan {
            reader: reader(end),
            file: file.take(end),
            schemas: HashMap::new(),
            end,
            finished,
        })
    }
}

impl<'a> LinearScan<&'a [u8]> {
    /// Reads `data` (starting with the magic) from its start; an unfinished file's zeros
    /// after the cut are left off.
    pub(crate) fn from_bytes(data: &'a [u8], finished: bool) -> Self {
        let end = if finished {
            data.len()
        } else {
            data.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1)
        };
        LinearScan {
            reader: reader(end as u64),
            file: &data[..end],
            schemas: HashMap::new(),
            end: end as u64,
            finished,
        }
    }
}

impl<R: Read> LinearScan<R> {
    /// The bytes it reads (the zeros after a cut left off), and whether the file is finished.
    pub(crate) fn extent(&self) -> (u64, bool) {
        (self.end, self.finished)
    }

    /// Hands `each` the channels and messages that follow, in file order, until the data
    /// section or the file ends, or `each` returns `false`. `Err` is why the file cannot be
    /// read on (a damaged chunk, a channel naming a schema never defined).
    pub(crate) fn run(&mut self, mut each: impl FnMut(Item<'_>) -> bool) -> Result<End, String> {
        while let Some(event) = self.reader.next_event() {
            let (opcode, data) = match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let buf = self.reader.insert(n);
                    let got = loop {
                        match self.file.read(buf) {
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                            r => break r.map_err(|e| format!("cannot read: {e}"))?,
                        }
                    };
                    self.reader.notify_read(got);
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
                // A cut inside a chunk may also end the chunk's records early. A finished file
                // (its magic at the end) cannot end inside a record: that is damage.
                Err(mcap::McapError::UnexpectedEof) if !self.finished => return Ok(End::Cut),
                Err(mcap::McapError::UnexpectedEoc) if !self.finished => return Ok(End::Cut),
                Err(e) => return Err(e.to_string()),
            };
            let go_on = match opcode {
                op::SCHEMA => {
                    if let Ok(Record::Schema { header, data }) = mcap::parse_record(opcode, data) {
                        let schema = mcap::Schema {
                            id: header.id,
                            name: header.name,
                            encoding: header.encoding,
                            data: std::borrow::Cow::Owned(data.into_owned()),
                        };
                        self.schemas.insert(header.id, Arc::new(schema));
                    }
                    true
                }
                op::CHANNEL => {
                    let Ok(Record::Channel(c)) = mcap::parse_record(opcode, data) else {
                        return Err("a channel record cannot be parsed".into());
                    };
                    let schema = match c.schema_id {
                        0 => None,
                        id => Some(self.schemas.get(&id).cloned().ok_or_else(|| {
                            format!(
                                "channel {:?} names schema {id}, not defined before it",
                                c.topic
                            )
                        })?),
                    };
                    each(Item::Channel(mcap::Channel {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                    }))
                }
                // Channel id u16, sequence u32, log and publish time u64, then the data.
                op::MESSAGE => match (data.get(0..2), data.get(22..)) {
                    (Some(id), Some(body)) => each(Item::Message {
                        channel: u16::from_le_bytes([id[0], id[1]]),
                        data: body,
                    }),
                    _ => return Err("a message record is too short".into()),
                },
                op::DATA_END | op::FOOTER => return Ok(End::Done),
                _ => true,
            };
            if !go_on {
                return Ok(End::Stopped);
            }
        }
        Ok(End::Done)
    }
}

/// How many messages of `channel` a recording's complete records hold, without decoding
/// them: from the message index after each chunk, and by decompressing a chunk only where
/// its index is missing (a foreign writer's file) or may be cut (the last chunk before a
/// cut). `(end, finished)` is the file's [`LinearScan::extent`]. `None` if the file cannot
/// be read.
pub(crate) fn count_messages(
    path: &Path,
    channel: u16,
    (end, finished): (u64, bool),
) -> Option<usize> {
    let file = SharedFile::new(File::open(path).ok()?, end);
    let mut reader = ChunkReader::new();
    let mut count = 0usize;
    let mut at = MAGIC.len() as u64;
    // The last chunk seen: where it starts, its length, and how many messages of `channel`
    // its index gave (`None` while no index record has followed it).
    let mut chunk: Option<(u64, u64, Option<usize>)> = None;
    let mut buf = Vec::new();
    let mut count_chunk = |(start, len): (u64, u64)| -> Option<usize> {
        buf.resize(usize::try_from(len).ok()?, 0);
        if !file.read_at(start, &mut buf) {
            return None;
        }
        let mut n = 0;
        reader.messages(&buf, |id, _| n += usize::from(id == channel))?;
        Some(n)
    };
    // Unfinished: the index after the last chunk may be incomplete.
    let mut cut = !finished;
    loop {
        let mut head = [0u8; 9];
        if !file.read_at(at, &mut head) {
            break;
        }
        let len = u64::from_le_bytes(head[1..9].try_into().ok()?);
        // A record past the end: the cut one (a writer's chunk in progress has length
        // u64::MAX until it is finished).
        match at.checked_add(9).and_then(|x| x.checked_add(len)) {
            Some(next) if next <= end => {}
            _ => break,
        }
        let next = at + 9 + len;
        match head[0] {
            op::CHUNK => {
                if let Some((start, len, indexed)) = chunk.take() {
                    count += match indexed {
                        Some(n) => n,
                        // A damaged chunk counts nothing: reading it is an error anyway.
                        None => count_chunk((start, len)).unwrap_or(0),
                    };
                }
                chunk = Some((at, next - at, None));
            }
            op::MESSAGE_INDEX => {
                // Channel id u16, then a u32 byte length of (log time, offset) pairs.
                let mut index = [0u8; 6];
                if len >= 6 && file.read_at(at + 9, &mut index) {
                    if let Some((_, _, indexed)) = &mut chunk {
                        let n = if u16::from_le_bytes([index[0], index[1]]) == channel {
                            u32::from_le_bytes(index[2..6].try_into().ok()?) as usize / 16
                        } else {
                            0
                        };
                        *indexed = Some(indexed.unwrap_or(0) + n);
                    }
                }
            }
            op::MESSAGE => {
                let mut id = [0u8; 2];
                if len >= 2 && file.read_at(at + 9, &mut id) {
                    count += usize::from(u16::from_le_bytes(id) == channel);
                }
            }
            op::DATA_END | op::FOOTER => {
                cut = false;
                break;
            }
            _ => {}
        }
        at = next;
    }
    if let Some((start, len, indexed)) = chunk {
        count += match (indexed, cut) {
            (Some(n), false) => n,
            _ => count_chunk((start, len)).unwrap_or(0),
        };
    }
    Some(count)
}
