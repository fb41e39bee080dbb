//! Decompresses one MCAP chunk and walks its message records without copying them.
//!
//! `mcap::Summary::stream_chunk` makes a zstd context per chunk and copies every message into
//! a fresh allocation; a replay reads thousands of chunks, so this reader keeps one context
//! and one output buffer per reading thread and hands out the messages as slices of it. It
//! follows the MCAP record layout (opcode, u64 length, body; a message body is channel id u16,
//! sequence u32, log and publish time u64, then the data) and checks the chunk's CRC.
//! Anything it does not expect returns `None`, and the caller reads the file the slow way.

use mcap::records::{Record, op};

/// A reading thread's decompression state.
pub(crate) struct ChunkReader {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
    out: Vec<u8>,
}

impl ChunkReader {
    pub(crate) fn new() -> Self {
        ChunkReader {
            zstd: None,
            out: Vec::new(),
        }
    }

    /// Calls `each(channel_id, data)` for every message of the chunk record `record` (opcode
    /// and length included); `None` if the chunk is not well formed, its compression is
    /// unknown or its CRC is wrong.
    pub(crate) fn messages(
        &mut self,
        record: &[u8],
        mut each: impl FnMut(u16, &[u8]),
    ) -> Option<()> {
        if record.first() != Some(&op::CHUNK) {
            return None;
        }
        let (header, data) = match mcap::parse_record(op::CHUNK, record.get(9..)?).ok()? {
            Record::Chunk { header, data } => (header, data),
            _ => return None,
        };
        let size = usize::try_from(header.uncompressed_size).ok()?;
        // The size comes from the file: memory is reserved from it only up to 64 MiB (chunks
        // are far smaller: 256 KiB here, about 1 MiB elsewhere); a bigger chunk decompresses
        // as a stream, growing with what it really holds.
        let bulk = size <= 64 << 20;
        let records: &[u8] = match header.compression.as_str() {
            "" => &data,
            "zstd" => {
                let z = match &mut self.zstd {
                    Some(z) => z,
                    None => self.zstd.insert(zstd::bulk::Decompressor::new().ok()?),
                };
                self.out.clear();
                if bulk {
                    self.out.reserve(size);
                    if z.decompress_to_buffer(&data[..], &mut self.out).ok()? != size {
                        return None;
                    }
                } else {
                    use std::io::Read;
                    zstd::stream::read::Decoder::new(&data[..])
                        .ok()?
                        .take(size as u64 + 1)
                        .read_to_end(&mut self.out)
                        .ok()?;
                }
                &self.out
            }
            "lz4" => {
                use std::io::Read;
                self.out.clear();
                if bulk {
                    self.out.reserve(size);
                }
                lz4::Decoder::new(&data[..])
                    .ok()?
                    .take(size as u64 + 1)
                    .read_to_end(&mut self.out)
                    .ok()?;
                &self.out
            }
            _ => return None,
        };
        if records.len() != size {
            return None;
        }
        if header.uncompressed_crc != 0 && crc32fast::hash(records) != header.uncompressed_crc {
            return None;
        }
        let mut rest = records;
        while !rest.is_empty() {
            let opcode = rest[0];
            let len = u64::from_le_bytes(rest.get(1..9)?.try_into().ok()?);
            let len = usize::try_from(len).ok()?;
            let body = rest.get(9..9usize.checked_add(len)?)?;
            rest = &rest[9 + len..];
            if opcode == op::MESSAGE {
                let channel = u16::from_le_bytes(body.get(0..2)?.try_into().ok()?);
                each(channel, body.get(22..)?);
            }
        }
        Some(())
    }
}
