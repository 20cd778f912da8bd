//! The run's recording: one MCAP file, one channel per stream, every message a JSON object
//! whose schema (JSON Schema, from the sample type) is stored in the file, log time = the
//! sample's own CLOCK_MONOTONIC timestamp. Chunked and zstd-compressed; [`Recording::flush`]
//! closes the current chunk so that a reader (or a crash) sees everything up to it.
#![deny(missing_docs)]

pub use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Errors of writing or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created or read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The MCAP library refused.
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
}

/// An open recording.
pub struct Recording {
    w: mcap::Writer<BufWriter<File>>,
    seq: BTreeMap<u16, u32>,
    buf: Vec<u8>,
}

/// A channel of a recording.
#[derive(Debug, Clone, Copy)]
pub struct Channel(u16);

impl Recording {
    /// Create the file (chunks of 256 KiB, zstd).
    pub fn create(path: &Path) -> Result<Self, RecordingError> {
        let f = BufWriter::new(File::create(path)?);
        let w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(256 * 1024))
            .profile("")
            .library("flexhil")
            .create(f)?;
        Ok(Recording {
            w,
            seq: BTreeMap::new(),
            buf: Vec::with_capacity(1024),
        })
    }

    /// Add a channel `topic` carrying `T` as JSON, with `T`'s JSON Schema.
    pub fn channel<T: JsonSchema>(
        &mut self,
        topic: &str,
        schema_name: &str,
    ) -> Result<Channel, RecordingError> {
        let schema = serde_json::to_vec(&schemars::schema_for!(T))?;
        let sid = self.w.add_schema(schema_name, "jsonschema", &schema)?;
        let cid = self.w.add_channel(sid, topic, "json", &BTreeMap::new())?;
        Ok(Channel(cid))
    }

    /// Write one message with log time `t_ns`.
    pub fn write<T: Serialize>(
        &mut self,
        ch: Channel,
        t_ns: u64,
        v: &T,
    ) -> Result<(), RecordingError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, v)?;
        let seq = self.seq.entry(ch.0).or_insert(0);
        *seq = seq.wrapping_add(1);
        self.w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch.0,
                sequence: *seq,
                log_time: t_ns,
                publish_time: t_ns,
            },
            &self.buf,
        )?;
        Ok(())
    }

    /// Close the current chunk and flush it to the file.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.w.flush()?;
        Ok(())
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<(), RecordingError> {
        self.w.finish()?;
        Ok(())
    }
}

/// Messages per topic in a recording (for tests and checks).
pub fn count_messages(path: &Path) -> Result<BTreeMap<String, u64>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    Ok(counts)
}

/// Every message of `topic` decoded as JSON (for tests and checks).
pub fn messages(path: &Path, topic: &str) -> Result<Vec<serde_json::Value>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        if m.channel.topic == topic {
            out.push(serde_json::from_slice(&m.data)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, JsonSchema)]
    struct S {
        seq: u64,
        x: [f64; 2],
    }

    #[test]
    fn round_trip() {
        let dir = std::env::temp_dir().join(format!("flexhil-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.mcap");
        let mut r = Recording::create(&p).unwrap();
        let ch = r.channel::<S>("/s", "S").unwrap();
        for i in 0..1000 {
            r.write(
                ch,
                1000 + i,
                &S {
                    seq: i,
                    x: [i as f64, 0.5],
                },
            )
            .unwrap();
            if i == 500 {
                r.flush().unwrap();
            }
        }
        r.finish().unwrap();
        assert_eq!(count_messages(&p).unwrap()["/s"], 1000);
        let m = messages(&p, "/s").unwrap();
        assert_eq!(m[999]["seq"], 999);
        assert_eq!(m[3]["x"][0], 3.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
