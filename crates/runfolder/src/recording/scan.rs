//! Reading a recording that may be damaged (bit flips, a cut, a corrupt chunk) without ever
//! trusting a length from the file.
//!
//! The mcap crate's message stream sizes its buffers from the file (a chunk's records are
//! read with no length limit: a flipped bit in a record length asked for 3.3e18 bytes and
//! aborted the process). Here the top-level records come from mcap's linear reader with its
//! record-length limit at the file's size; each chunk is checked (its declared uncompressed
//! size against a cap, its compression, its decompressed length and CRC) and decompressed
//! with that cap as a hard limit; its records are walked with every length checked against
//! what is left of the chunk. A chunk that fails is counted as corrupt and skipped, and the
//! reading goes on with the next one (the top-level lengths are intact); a top-level record
//! that cannot be read ends the reading there (a cut file).

use crate::recording::RecordingError;
use mcap::records::Record;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

/// The largest decompressed chunk accepted, bytes (the recorder writes 256 KiB chunks; a
/// chunk declaring more than this is corrupt, not large).
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// What a scan found besides the messages.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scanned {
    /// The file ends with its data-end record, summary and footer.
    pub footer: bool,
    /// Chunks that could not be read, with why (which chunk of the file, its time span, the
    /// cause).
    pub corrupt_chunks: Vec<String>,
    /// Why the reading stopped before the end (a cut or damaged top-level record).
    pub stopped_by: Option<String>,
    /// The metadata records met, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Scanned {
    /// Nothing is wrong: a footer, no corrupt chunk, read to the end.
    pub fn intact(&self) -> bool {
        self.footer && self.corrupt_chunks.is_empty() && self.stopped_by.is_none()
    }

    /// What is wrong, in words (`None`: intact).
    pub fn damage(&self) -> Option<String> {
        let mut what = Vec::new();
        if !self.corrupt_chunks.is_empty() {
            what.push(format!(
                "{} corrupt chunk{} skipped (the first: {})",
                self.corrupt_chunks.len(),
                if self.corrupt_chunks.len() == 1 {
                    ""
                } else {
                    "s"
                },
                self.corrupt_chunks[0]
            ));
        }
        if let Some(s) = &self.stopped_by {
            what.push(format!("cut short ({s})"));
        } else if !self.footer {
            what.push("cut short (no footer)".to_string());
        }
        (!what.is_empty()).then(|| what.join("; "))
    }
}

struct Channels {
    schemas: HashMap<u16, Arc<mcap::Schema<'static>>>,
    channels: HashMap<u16, Arc<mcap::Channel<'static>>>,
}

impl Channels {
    /// A schema, channel or message record (at top level or inside a chunk); messages go to `f`.
    fn see(
        &mut self,
        r: Record<'static>,
        f: &mut impl FnMut(mcap::Message<'static>) -> Result<(), RecordingError>,
    ) -> Result<(), RecordingError> {
        match r {
            Record::Schema { header, data } => {
                self.schemas.insert(
                    header.id,
                    Arc::new(mcap::Schema {
                        id: header.id,
                        name: header.name,
                        encoding: header.encoding,
                        data,
                    }),
                );
            }
            Record::Channel(c) => {
                let schema = self.schemas.get(&c.schema_id).cloned();
                self.channels.insert(
                    c.id,
                    Arc::new(mcap::Channel {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                    }),
                );
            }
            Record::Message { header, data } => {
                // a message of a channel never declared is damage of its own kind: skipped
                if let Some(channel) = self.channels.get(&header.channel_id) {
                    f(mcap::Message {
                        channel: channel.clone(),
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data,
                    })?;
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// The decompressed records of a chunk, every length checked.
fn chunk_records(header: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    let cap = MAX_CHUNK_BYTES.min(
        (data.len() as u64)
            .saturating_mul(1000)
            .saturating_add(1 << 20),
    );
    if header.uncompressed_size > cap {
        return Err(format!(
            "declares {} bytes uncompressed from {} compressed",
            header.uncompressed_size,
            data.len()
        ));
    }
    let out = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, header.uncompressed_size as usize)
            .map_err(|e| format!("zstd: {e}"))?,
        other => return Err(format!("compression {other:?} not supported here")),
    };
    if out.len() as u64 != header.uncompressed_size {
        return Err(format!(
            "{} bytes decompressed, {} declared",
            out.len(),
            header.uncompressed_size
        ));
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(format!(
                "CRC {crc:08x}, {:08x} declared",
                header.uncompressed_crc
            ));
        }
    }
    Ok(out)
}

/// Walk the records of a decompressed chunk (opcode, u64 length, body), each length checked
/// against what is left; a record that fails to parse is an error of the chunk.
fn each_record<'b>(
    mut bytes: &'b [u8],
    mut f: impl FnMut(Record<'b>) -> Result<(), RecordingError>,
) -> Result<Result<(), String>, RecordingError> {
    while !bytes.is_empty() {
        if bytes.len() < 9 {
            return Ok(Err(format!("{} stray bytes at its end", bytes.len())));
        }
        let op = bytes[0];
        let len = u64::from_le_bytes(bytes[1..9].try_into().expect("8 bytes"));
        let rest = &bytes[9..];
        if len > rest.len() as u64 {
            return Ok(Err(format!(
                "a record of {len} bytes with {} left",
                rest.len()
            )));
        }
        let (body, next) = rest.split_at(len as usize);
        match mcap::parse_record(op, body) {
            Ok(r) => f(r)?,
            Err(e) => return Ok(Err(format!("a record: {e}"))),
        }
        bytes = next;
    }
    Ok(Ok(()))
}

/// Every readable message of the recording `bytes`, in file order, to `f` (which may stop the
/// scan with an error of its own); corrupt chunks are skipped and said.
pub fn scan(
    bytes: &[u8],
    mut f: impl FnMut(mcap::Message<'static>) -> Result<(), RecordingError>,
) -> Result<Scanned, RecordingError> {
    let mut out = Scanned::default();
    let reader = match mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    ) {
        Ok(r) => r,
        Err(e) => {
            out.stopped_by = Some(e.to_string());
            return Ok(out);
        }
    };
    let mut channels = Channels {
        schemas: HashMap::new(),
        channels: HashMap::new(),
    };
    let mut chunks = 0u64;
    for r in reader {
        let r = match r {
            Ok(r) => r,
            Err(e) => {
                out.stopped_by = Some(e.to_string());
                break;
            }
        };
        match r {
            Record::Chunk { header, data } => {
                chunks += 1;
                let at = format!(
                    "chunk {chunks} (log time {} to {} ns)",
                    header.message_start_time, header.message_end_time
                );
                let records = match chunk_records(&header, &data) {
                    Ok(v) => v,
                    Err(why) => {
                        out.corrupt_chunks.push(format!("{at}: {why}"));
                        continue;
                    }
                };
                // records of a chunk are parsed into a scratch table first: a chunk that turns
                // out corrupt half-way leaves nothing of it behind
                let mut pending: Vec<Record<'static>> = Vec::new();
                let walked = each_record(&records, |r| {
                    pending.push(owned(r));
                    Ok(())
                })?;
                match walked {
                    Ok(()) => {
                        for r in pending {
                            channels.see(r, &mut f)?;
                        }
                    }
                    Err(why) => out.corrupt_chunks.push(format!("{at}: {why}")),
                }
            }
            Record::Metadata(m) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Record::Footer(_) => out.footer = true,
            r @ (Record::Schema { .. } | Record::Channel(_) | Record::Message { .. }) => {
                channels.see(owned(r), &mut f)?;
            }
            _ => {}
        }
    }
    // a footer alone is no proof: the summary it points to must read too
    out.footer = out.footer
        && mcap::read::footer(bytes).is_ok()
        && mcap::read::Summary::read(bytes).is_ok_and(|s| s.is_some());
    Ok(out)
}

/// A record with its borrowed bytes copied (a chunk's buffer does not outlive its loop turn).
fn owned(r: Record<'_>) -> Record<'static> {
    match r {
        Record::Schema { header, data } => Record::Schema {
            header,
            data: Cow::Owned(data.into_owned()),
        },
        Record::Message { header, data } => Record::Message {
            header,
            data: Cow::Owned(data.into_owned()),
        },
        Record::Channel(c) => Record::Channel(c),
        _ => Record::DataEnd(mcap::records::DataEnd {
            data_section_crc: 0,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_length_beyond_the_chunk_is_a_corrupt_chunk_not_an_allocation() {
        let mut chunk = vec![mcap::records::op::MESSAGE];
        chunk.extend_from_slice(&(3_300_000_000_000_000_000u64).to_le_bytes());
        chunk.extend_from_slice(&[0; 20]);
        let r = each_record(&chunk, |_| Ok(())).unwrap();
        assert!(r.unwrap_err().contains("bytes with 20 left"));
        let h = mcap::records::ChunkHeader {
            message_start_time: 0,
            message_end_time: 0,
            uncompressed_size: 3_300_000_000_000_000_000,
            uncompressed_crc: 0,
            compression: "zstd".into(),
            compressed_size: 10,
        };
        assert!(chunk_records(&h, &[0; 10])
            .unwrap_err()
            .contains("declares"));
    }
}
