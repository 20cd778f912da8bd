//! The run's recording: one MCAP file, one channel per stream. Every channel of the contract's
//! table is ROS 2 CDR (message encoding `cdr`, schema encoding `ros2msg`, both written from the
//! sample's serde derive: [`cdr`], [`ros2msg`]), which Foxglove and PlotJuggler read; a
//! channel opened with [`Recording::channel`] (and every channel of a recording made before
//! CDR) is JSON with a JSON Schema. Every reader here decodes a message by its channel's
//! encoding ([`Decoder`]). The log time is the
//! writer's choice (the recorder: the wall clock; each sample keeps its CLOCK_MONOTONIC stamp
//! inside). Chunked and zstd-compressed; [`Recording::flush`]
//! closes the current chunk so that a reader (or a crash) sees everything up to it, and
//! [`recover`] saves every such chunk of a file whose writer was killed. In JSON, NaN and ±infinity are
//! written as the strings `"NaN"`, `"Infinity"`, `"-Infinity"` (JSON has no such numbers, and
//! serde_json would write all three as `null`); every `number` of the schemas says so.
//! [`channels`]: what each channel of a run holds; [`about`]: what the recording says of
//! itself (version, machine, clocks, the scenario).
#![deny(missing_docs)]

pub mod about;
pub mod cdr;
pub mod channels;
mod decode;
pub mod dynamic;
mod nonfinite;
pub mod ros2msg;
pub mod scan;

pub use decode::decode;

pub use nonfinite::{allow_non_finite, Finite, NON_FINITE};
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
    /// A message could not be written or read as CDR.
    #[error("cdr: {0}")]
    Cdr(#[from] cdr::CdrError),
    /// A channel in an encoding this version does not read.
    #[error("channel {topic}: message encoding `{encoding}` (schema `{schema}`) is not read here: `cdr` with a `ros2msg` schema and `json` are")]
    Encoding {
        /// The channel's topic.
        topic: String,
        /// Its message encoding.
        encoding: String,
        /// Its schema encoding.
        schema: String,
    },
    /// The file system of the file being written is full.
    #[error("{0}: its file system is full")]
    Full(std::path::PathBuf),
    /// The recording is damaged (a strict reader: `flexhil recover` saves what is readable).
    #[error("{0}: `flexhil recover` saves what is readable")]
    Damaged(String),
}

/// An open recording.
pub struct Recording {
    w: mcap::Writer<BufWriter<File>>,
    /// The last sequence number written, per channel id.
    seq: Vec<u32>,
    buf: Vec<u8>,
}

/// A channel of a recording: its id and whether it is CDR (else JSON).
#[derive(Debug, Clone, Copy)]
pub struct Channel {
    id: u16,
    cdr: bool,
}

impl Recording {
    /// Create the file (chunks of 256 KiB, zstd level 1, compressed on the calling thread).
    pub fn create(path: &Path) -> Result<Self, RecordingError> {
        let f = BufWriter::new(File::create(path)?);
        let w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // mcap's default is a zstd worker thread per physical core: on a small machine
            // they compete with the real-time loop for its cores, and every chunk hands work
            // to them and back (the recorder was measurable at 10 kHz)
            .compression_threads(0)
            // zstd's level 1 ("fast"): about half level 3's time on these JSON messages, for
            // a slightly larger file
            .compression_level(1)
            .chunk_size(Some(256 * 1024))
            .profile("")
            .library("flexhil")
            .create(f)?;
        Ok(Recording {
            w,
            seq: Vec::new(),
            buf: Vec::with_capacity(1024),
        })
    }

    /// Add a channel `topic` carrying `T` as JSON, with `T`'s JSON Schema.
    pub fn channel<T: JsonSchema>(
        &mut self,
        topic: &str,
        schema_name: &str,
    ) -> Result<Channel, RecordingError> {
        self.channel_with_notes::<T>(topic, schema_name, &[])
    }

    /// [`Recording::channel`], with the descriptions of some fields replaced by `notes`
    /// (`(field, text)`: what a code or a bit means, which the Rust docs only link to).
    pub fn channel_with_notes<T: JsonSchema>(
        &mut self,
        topic: &str,
        schema_name: &str,
        notes: &[(&str, String)],
    ) -> Result<Channel, RecordingError> {
        self.channel_with_schema(topic, schema_name, &json_schema::<T>(notes)?)
    }

    /// Add a channel `topic` carrying JSON described by `schema` (a JSON Schema).
    pub fn channel_with_schema(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &[u8],
    ) -> Result<Channel, RecordingError> {
        let sid = self.w.add_schema(schema_name, "jsonschema", schema)?;
        let cid = self.w.add_channel(sid, topic, "json", &BTreeMap::new())?;
        Ok(Channel {
            id: cid,
            cdr: false,
        })
    }

    /// Add a channel `topic` carrying ROS 2 CDR described by `schema` (`ros2msg` text, as
    /// [`ros2msg::schema_of`] writes it), its schema named `schema_name` (`pkg/msg/Type`).
    pub fn channel_cdr(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<Channel, RecordingError> {
        let sid = self
            .w
            .add_schema(schema_name, "ros2msg", schema.as_bytes())?;
        let cid = self.w.add_channel(sid, topic, "cdr", &BTreeMap::new())?;
        Ok(Channel { id: cid, cdr: true })
    }

    /// Write one message with log time and publish time `t_ns`.
    pub fn write<T: Serialize>(
        &mut self,
        ch: Channel,
        t_ns: u64,
        v: &T,
    ) -> Result<(), RecordingError> {
        self.write_stamped(ch, t_ns, t_ns, v)
    }

    /// Write one message with its log time (when it was recorded) and its publish time (when
    /// its publisher stamped it), ns.
    pub fn write_stamped<T: Serialize>(
        &mut self,
        ch: Channel,
        log_time_ns: u64,
        publish_time_ns: u64,
        v: &T,
    ) -> Result<(), RecordingError> {
        if ch.cdr {
            cdr::to_cdr(v, &mut self.buf)?;
        } else {
            self.buf.clear();
            to_json(v, &mut self.buf)?;
        }
        let at = ch.id as usize;
        if self.seq.len() <= at {
            self.seq.resize(at + 1, 0);
        }
        let seq = &mut self.seq[at];
        *seq = seq.wrapping_add(1);
        self.w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch.id,
                sequence: *seq,
                log_time: log_time_ns,
                publish_time: publish_time_ns,
            },
            &self.buf,
        )?;
        Ok(())
    }

    /// A metadata record `name` with string pairs (the scenario, the machine, …).
    pub fn metadata(&mut self, name: &str, pairs: &[(&str, String)]) -> Result<(), RecordingError> {
        self.w.write_metadata(&mcap::records::Metadata {
            name: name.to_string(),
            metadata: pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        })?;
        Ok(())
    }

    /// A file attached to the recording (e.g. the scenario as run), at time `t_ns`.
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        t_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordingError> {
        self.w.attach(&mcap::Attachment {
            log_time: t_ns,
            create_time: t_ns,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        })?;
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

/// The JSON Schema of `T` as every message of its channel is written (non-finite numbers as
/// strings), the descriptions of some fields replaced by `notes`: the recording's schema, and
/// the live view's.
pub fn json_schema<T: JsonSchema>(notes: &[(&str, String)]) -> Result<Vec<u8>, RecordingError> {
    let mut schema = serde_json::to_value(schemars::schema_for!(T))?;
    if let Some(props) = schema
        .get_mut("properties")
        .and_then(serde_json::Value::as_object_mut)
    {
        for (field, text) in notes {
            if let Some(p) = props.get_mut(*field).and_then(|p| p.as_object_mut()) {
                p.insert("description".into(), text.clone().into());
            }
        }
    }
    allow_non_finite(&mut schema);
    Ok(serde_json::to_vec(&schema)?)
}

/// A message as the recording writes it (JSON, non-finite numbers as strings), into `buf`.
pub fn to_json<T: Serialize>(v: &T, buf: &mut Vec<u8>) -> Result<(), RecordingError> {
    serde_json::to_writer(buf, &Finite(v))?;
    Ok(())
}

/// The publish times of `topic`'s messages, ns.
pub fn publish_times(path: &Path, topic: &str) -> Result<Vec<u64>, RecordingError> {
    let mut out = Vec::new();
    each_message(path, |m| {
        if m.channel.topic == topic {
            out.push(m.publish_time);
        }
        Ok(())
    })?;
    Ok(out)
}

/// Hand every message of a complete, undamaged recording to `f`, in file order; a damaged
/// one (cut short, a corrupt chunk) is an error saying what is wrong, never an abort.
fn each_message(
    path: &Path,
    mut f: impl FnMut(&mcap::Message) -> Result<(), RecordingError>,
) -> Result<(), RecordingError> {
    let bytes = std::fs::read(path)?;
    let seen = scan::scan(&bytes, |m| f(&m))?;
    match seen.damage() {
        None => Ok(()),
        Some(d) => Err(RecordingError::Damaged(d)),
    }
}

/// Every readable message of `topic` decoded into its sample type, with its log time (ns),
/// from a recording that may be damaged; and what the scan found (corrupt chunks skipped, a
/// cut end).
pub fn read_readable<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> Result<(Vec<(u64, T)>, scan::Scanned), RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::new();
    let mut d = Decoder::default();
    let seen = scan::scan(&bytes, |m| {
        if m.channel.topic == topic {
            out.push((m.log_time, d.sample(&m)?));
        }
        Ok(())
    })?;
    Ok((out, seen))
}

/// Bytes an unprivileged writer may still write on the file system holding `dir`.
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    // SAFETY: a NUL-terminated path and a zeroed statvfs to fill.
    unsafe {
        let mut st: libc::statvfs = std::mem::zeroed();
        (libc::statvfs(c.as_ptr(), &mut st) == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
    }
}

/// An index entry of the summary that points inside the file (a damaged summary must not
/// slice out of bounds).
fn in_file(bytes: &[u8], offset: u64, length: u64) -> bool {
    offset
        .checked_add(length)
        .is_some_and(|end| end <= bytes.len() as u64)
}

/// Messages per topic in a recording (for tests and checks).
pub fn count_messages(path: &Path) -> Result<BTreeMap<String, u64>, RecordingError> {
    let mut counts = BTreeMap::new();
    each_message(path, |m| {
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
        Ok(())
    })?;
    Ok(counts)
}

/// The metadata records of a complete recording, by name.
pub fn metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut out = BTreeMap::new();
    match mcap::read::Summary::read(&bytes) {
        Ok(Some(s)) => {
            for idx in &s.metadata_indexes {
                if !in_file(&bytes, idx.offset, idx.length) {
                    return Err(RecordingError::Mcap(mcap::McapError::BadIndex));
                }
                let m = mcap::read::metadata(&bytes, idx)?;
                out.insert(m.name, m.metadata);
            }
        }
        // no summary to point at them (a cut file): the records themselves, read in order
        _ => out = scan::scan(&bytes, |_| Ok(()))?.metadata,
    }
    Ok(out)
}

/// The attachments of a complete recording: `(name, media type, bytes)`.
pub fn attachments(path: &Path) -> Result<Vec<(String, String, Vec<u8>)>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::new();
    if let Some(s) = mcap::read::Summary::read(&bytes)? {
        for idx in &s.attachment_indexes {
            if !in_file(&bytes, idx.offset, idx.length) {
                return Err(RecordingError::Mcap(mcap::McapError::BadIndex));
            }
            let a = mcap::read::attachment(&bytes, idx)?;
            out.push((a.name, a.media_type, a.data.into_owned()));
        }
    }
    Ok(out)
}

/// The log times of `topic`'s messages, ns.
pub fn log_times(path: &Path, topic: &str) -> Result<Vec<u64>, RecordingError> {
    let mut out = Vec::new();
    each_message(path, |m| {
        if m.channel.topic == topic {
            out.push(m.log_time);
        }
        Ok(())
    })?;
    Ok(out)
}

/// Every message of `topic` shown as JSON, whatever its encoding (for tests and checks; a
/// CDR message as [`Decoder::value`] shows it).
pub fn messages(path: &Path, topic: &str) -> Result<Vec<serde_json::Value>, RecordingError> {
    let mut out = Vec::new();
    let mut d = Decoder::default();
    each_message(path, |m| {
        if m.channel.topic == topic {
            out.push(d.value(m)?);
        }
        Ok(())
    })?;
    Ok(out)
}

/// Every message of `topic` decoded into its sample type, with its log time (ns).
pub fn read<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> Result<Vec<(u64, T)>, RecordingError> {
    let mut out = Vec::new();
    let mut d = Decoder::default();
    each_message(path, |m| {
        if m.channel.topic == topic {
            out.push((m.log_time, d.sample(m)?));
        }
        Ok(())
    })?;
    Ok(out)
}

/// The first and the last message of `topic` decoded into its sample type (`None`: no such
/// message); only those two are decoded, whatever the length of the recording.
pub fn first_and_last<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> Result<Option<(T, T)>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let (mut first, mut last) = (None, None);
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        if m.channel.topic == topic {
            if first.is_none() {
                first = Some(m.clone());
            }
            last = Some(m);
        }
    }
    let mut d = Decoder::default();
    match (first, last) {
        (Some(a), Some(b)) => Ok(Some((d.sample(&a)?, d.sample(&b)?))),
        _ => Ok(None),
    }
}

/// The schemas of a complete recording by topic: `(schema name, schema)`: a JSON Schema, or
/// (a CDR channel) its `ros2msg` text as a JSON string.
pub fn schemas(
    path: &Path,
) -> Result<BTreeMap<String, (String, serde_json::Value)>, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut out = BTreeMap::new();
    if let Some(s) = mcap::read::Summary::read(&bytes)? {
        for c in s.channels.values() {
            if let Some(sc) = &c.schema {
                let schema = match sc.encoding.as_str() {
                    "jsonschema" => serde_json::from_slice(&sc.data)?,
                    _ => serde_json::Value::String(String::from_utf8_lossy(&sc.data).into()),
                };
                out.insert(c.topic.clone(), (sc.name.clone(), schema));
            }
        }
    }
    Ok(out)
}

/// Copy a complete recording to `out`, every message passed through `edit(topic, index in
/// its topic, message)` first; metadata and attachments are kept. For tests and tools that
/// need a recording altered on purpose (a tampered command for `flexhil replay`).
pub fn rewrite(
    path: &Path,
    out: &Path,
    mut edit: impl FnMut(&str, u64, &mut serde_json::Value),
) -> Result<u64, RecordingError> {
    let bytes = std::fs::read(path)?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library("flexhil rewrite")
        .create(BufWriter::new(File::create(out)?))?;
    let mut index: BTreeMap<String, u64> = BTreeMap::new();
    let mut n = 0;
    let mut d = Decoder::default();
    each_message(path, |m| {
        let i = index.entry(m.channel.topic.clone()).or_insert(0);
        let mut v = d.value(m)?;
        edit(&m.channel.topic, *i, &mut v);
        *i += 1;
        let data = d.encode_as(m, &v)?;
        w.write(&mcap::Message {
            channel: m.channel.clone(),
            data: std::borrow::Cow::Owned(data),
            ..*m
        })?;
        n += 1;
        Ok(())
    })?;
    if let Some(s) = mcap::read::Summary::read(&bytes)? {
        for idx in &s.metadata_indexes {
            if in_file(&bytes, idx.offset, idx.length) {
                w.write_metadata(&mcap::read::metadata(&bytes, idx)?)?;
            }
        }
        for idx in &s.attachment_indexes {
            if in_file(&bytes, idx.offset, idx.length) {
                w.attach(&mcap::read::attachment(&bytes, idx)?)?;
            }
        }
    }
    w.finish()?;
    Ok(n)
}

/// Decodes messages by their channel's encoding: CDR by its `ros2msg` schema (read once per
/// schema), JSON (a channel opened with [`Recording::channel`], and every channel of a
/// recording made before CDR).
#[derive(Default)]
pub struct Decoder {
    schemas: BTreeMap<u16, std::rc::Rc<ros2msg::Schema>>,
}

/// A message decoded, before it is shown or typed.
enum Decoded {
    Json(serde_json::Value),
    Cdr(dynamic::Dyn),
}

impl Decoder {
    /// `m`'s channel's `ros2msg` schema, read.
    fn schema(
        &mut self,
        m: &mcap::Message,
    ) -> Result<std::rc::Rc<ros2msg::Schema>, RecordingError> {
        let refuse = |schema: &str| RecordingError::Encoding {
            topic: m.channel.topic.clone(),
            encoding: m.channel.message_encoding.clone(),
            schema: schema.to_string(),
        };
        let Some(sc) = &m.channel.schema else {
            return Err(refuse("none"));
        };
        if sc.encoding != "ros2msg" {
            return Err(refuse(&sc.encoding));
        }
        if let Some(s) = self.schemas.get(&sc.id) {
            return Ok(s.clone());
        }
        let parsed = std::rc::Rc::new(ros2msg::parse(&String::from_utf8_lossy(&sc.data))?);
        self.schemas.insert(sc.id, parsed.clone());
        Ok(parsed)
    }

    fn decoded(&mut self, m: &mcap::Message) -> Result<Decoded, RecordingError> {
        match m.channel.message_encoding.as_str() {
            "json" => Ok(Decoded::Json(serde_json::from_slice(&m.data)?)),
            "cdr" => {
                let schema = self.schema(m)?;
                Ok(Decoded::Cdr(dynamic::read(&m.data, &schema)?))
            }
            _ => Err(RecordingError::Encoding {
                topic: m.channel.topic.clone(),
                encoding: m.channel.message_encoding.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map_or("none".into(), |s| s.encoding.clone()),
            }),
        }
    }

    /// `m` shown as JSON: a CDR message as a viewer shows it (an optional value as the array
    /// of none or one it is in the schema), NaN and ±infinity as the strings of
    /// [`NON_FINITE`]; a JSON message as written.
    pub fn value(&mut self, m: &mcap::Message) -> Result<serde_json::Value, RecordingError> {
        match self.decoded(m)? {
            Decoded::Json(v) => Ok(v),
            Decoded::Cdr(d) => Ok(serde_json::to_value(Finite(&d))?),
        }
    }

    /// `m` decoded into its sample type (a CDR float bit for bit; fields the type does not
    /// have are skipped, so a command is read from a recorded command).
    pub fn sample<T: serde::de::DeserializeOwned>(
        &mut self,
        m: &mcap::Message,
    ) -> Result<T, RecordingError> {
        match self.decoded(m)? {
            Decoded::Json(v) => Ok(decode(&v)?),
            Decoded::Cdr(d) => Ok(T::deserialize(&d)?),
        }
    }

    /// `v` (as [`Decoder::value`] shows a message of `m`'s channel) encoded as that channel's
    /// messages are.
    pub fn encode_as(
        &mut self,
        m: &mcap::Message,
        v: &serde_json::Value,
    ) -> Result<Vec<u8>, RecordingError> {
        if m.channel.message_encoding == "json" {
            return Ok(serde_json::to_vec(v)?);
        }
        let schema = self.schema(m)?;
        let mut buf = Vec::new();
        cdr::to_cdr(&dynamic::from_json(v, &schema)?, &mut buf)?;
        Ok(buf)
    }
}

/// What reading a recording from its start found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Integrity {
    /// The file ends with its summary and footer (the recorder finished it).
    pub complete: bool,
    /// Messages readable from the start, per topic.
    pub messages: BTreeMap<String, u64>,
    /// The log time of the last readable message, ns.
    pub last_log_time_ns: Option<u64>,
    /// The file's size, bytes.
    pub bytes: u64,
    /// Why reading stopped before the end (a truncated file: the chunk being written when
    /// the recorder died).
    pub stopped_by: Option<String>,
    /// The metadata records readable (by name; kept by [`recover`]).
    pub metadata: Vec<String>,
    /// The attachments readable (by name; kept by [`recover`]).
    pub attachments: Vec<String>,
    /// Chunks that could not be read (bit flips, a bad length or CRC), skipped, with why.
    pub corrupt_chunks: Vec<String>,
}

impl Integrity {
    /// Messages readable, every topic.
    pub fn total(&self) -> u64 {
        self.messages.values().sum()
    }
}

/// The metadata records and attachments readable from the start of a recording, complete or
/// cut short (the recorder writes both before its first message).
fn loose_records(bytes: &[u8]) -> (Vec<mcap::records::Metadata>, Vec<mcap::Attachment<'static>>) {
    let (mut meta, mut att) = (Vec::new(), Vec::new());
    let Ok(reader) = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    ) else {
        return (meta, att);
    };
    for r in reader {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => meta.push(m),
            Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                att.push(mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: std::borrow::Cow::Owned(data.into_owned()),
                })
            }
            // the summary repeats what the data section held
            Ok(mcap::records::Record::DataEnd(_)) | Err(_) => break,
            Ok(_) => {}
        }
    }
    (meta, att)
}

/// The file starts with MCAP's magic bytes.
pub fn is_mcap(path: &Path) -> Result<bool, RecordingError> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let mut f = File::open(path)?;
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n == head.len() && head[..] == mcap::MAGIC[..])
}

/// Read every message that can be read of a recording, complete, cut short or with corrupt
/// chunks (skipped); with `out`, write them into a new, complete recording there (written
/// beside it and renamed into place once finished: a failed recovery leaves no file).
/// A recording cut short (the recorder killed) keeps every chunk it had flushed.
fn salvage(path: &Path, out: Option<&Path>) -> Result<Integrity, RecordingError> {
    let bytes = std::fs::read(path)?;
    let tmp = out.map(partial_path);
    let mut w = match &tmp {
        Some(p) => Some(recovery_writer(p)?),
        None => None,
    };
    let mut integrity = Integrity {
        bytes: bytes.len() as u64,
        ..Integrity::default()
    };
    let scanned = scan::scan(&bytes, |m| {
        *integrity
            .messages
            .entry(m.channel.topic.clone())
            .or_insert(0) += 1;
        integrity.last_log_time_ns = Some(m.log_time);
        if let Some(w) = &mut w {
            w.write(&m)?;
        }
        Ok(())
    });
    let (meta, att) = loose_records(&bytes);
    integrity.metadata = meta.iter().map(|m| m.name.clone()).collect();
    integrity.attachments = att.iter().map(|a| a.name.clone()).collect();
    let finished = scanned.and_then(|s| {
        if let Some(w) = &mut w {
            // what the recording says it is: its metadata and the scenario attached
            for m in &meta {
                w.write_metadata(m)?;
            }
            for a in &att {
                w.attach(a)?;
            }
            w.finish()?;
        }
        Ok(s)
    });
    drop(w);
    let scanned = finished.map_err(|e| failed_recovery(e, out, tmp.as_deref()))?;
    if let (Some(t), Some(o)) = (&tmp, out) {
        if let Err(e) = std::fs::rename(t, o) {
            let _ = std::fs::remove_file(t);
            return Err(e.into());
        }
    }
    integrity.complete = scanned.intact();
    integrity.stopped_by = scanned
        .stopped_by
        .clone()
        .or_else(|| (!scanned.footer).then(|| "no footer: the file was cut short".into()));
    integrity.corrupt_chunks = scanned.corrupt_chunks;
    Ok(integrity)
}

/// Where a recovery into `out` is written until it is finished: `out` with `.partial` added.
fn partial_path(out: &Path) -> std::path::PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    out.with_file_name(name)
}

/// The writer of a recovered recording at `path`: chunked and compressed as the recorder
/// writes, named as written by `flexhil recover`.
fn recovery_writer(path: &Path) -> Result<mcap::Writer<BufWriter<File>>, RecordingError> {
    Ok(mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(256 * 1024))
        .profile("")
        .library("flexhil recover")
        .create(BufWriter::new(File::create(path)?))?)
}

/// A recovery into `out` that failed with `e`: its partial file `tmp` removed, and the error,
/// a full disk said as such (the writer's own error hides it; looked at before the partial
/// file is removed and frees its space).
fn failed_recovery(e: RecordingError, out: Option<&Path>, tmp: Option<&Path>) -> RecordingError {
    let full = out
        .and_then(|o| o.parent())
        .map(|d| {
            if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            }
        })
        .is_some_and(|d| free_bytes(d) == Some(0));
    if let Some(t) = tmp {
        let _ = std::fs::remove_file(t);
    }
    match (full, out) {
        (true, Some(o)) => RecordingError::Full(o.to_path_buf()),
        _ => e,
    }
}

/// Check a recording: complete or not, and what of it is readable.
pub fn inspect(path: &Path) -> Result<Integrity, RecordingError> {
    salvage(path, None)
}

/// Write every readable message of `path` (complete or cut short), its metadata and its
/// attachments into a new, complete recording `out`; returns what was read.
pub fn recover(path: &Path, out: &Path) -> Result<Integrity, RecordingError> {
    salvage(path, Some(out))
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

    #[test]
    fn nan_and_infinities_stay_apart_and_the_schema_says_how() {
        let dir = std::env::temp_dir().join(format!("flexhil-nan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.mcap");
        let mut r = Recording::create(&p).unwrap();
        let ch = r.channel::<S>("/s", "S").unwrap();
        r.write(
            ch,
            1,
            &S {
                seq: 0,
                x: [f64::NAN, f64::INFINITY],
            },
        )
        .unwrap();
        r.write(
            ch,
            2,
            &S {
                seq: 1,
                x: [f64::NEG_INFINITY, 1.5],
            },
        )
        .unwrap();
        r.finish().unwrap();
        let m = messages(&p, "/s").unwrap();
        assert_eq!(m[0]["x"], serde_json::json!(["NaN", "Infinity"]));
        assert_eq!(m[1]["x"], serde_json::json!(["-Infinity", 1.5]));
        assert_eq!(m[1]["seq"], 1);
        let bytes = std::fs::read(&p).unwrap();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        let schema = summary.schemas.values().next().unwrap();
        let text = String::from_utf8_lossy(&schema.data);
        assert!(
            text.contains("\"-Infinity\"") && text.contains("anyOf"),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_recording_cut_short_keeps_every_flushed_chunk() {
        let dir = std::env::temp_dir().join(format!("flexhil-cut-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.mcap");
        let mut r = Recording::create(&p).unwrap();
        let ch = r.channel::<S>("/s", "S").unwrap();
        for i in 0..3000 {
            r.write(
                ch,
                1000 + i,
                &S {
                    seq: i,
                    x: [0.0; 2],
                },
            )
            .unwrap();
            if i == 999 || i == 1999 {
                r.flush().unwrap();
            }
        }
        r.finish().unwrap();
        let whole = inspect(&p).unwrap();
        assert!(whole.complete && whole.stopped_by.is_none());
        assert_eq!(whole.total(), 3000);
        // cut inside the last chunk, as a SIGKILL mid-write leaves it
        let bytes = std::fs::read(&p).unwrap();
        let cut = dir.join("cut.mcap");
        let flushed = {
            let mut w = Recording::create(&cut).unwrap();
            let ch = w.channel::<S>("/s", "S").unwrap();
            for i in 0..2000 {
                w.write(
                    ch,
                    1000 + i,
                    &S {
                        seq: i,
                        x: [0.0; 2],
                    },
                )
                .unwrap();
                if i == 999 {
                    w.flush().unwrap();
                }
            }
            w.flush().unwrap();
            std::fs::metadata(&cut).unwrap().len() as usize
        };
        std::fs::write(&cut, &bytes[..flushed + 100]).unwrap();
        // the reader every tool uses refuses it
        assert!(count_messages(&cut).is_err());
        let seen = inspect(&cut).unwrap();
        assert!(!seen.complete);
        assert!(seen.stopped_by.is_some());
        assert_eq!(seen.total(), 2000);
        let fixed = dir.join("fixed.mcap");
        let rec = recover(&cut, &fixed).unwrap();
        assert_eq!(rec.total(), 2000);
        assert_eq!(rec.last_log_time_ns, Some(1000 + 1999));
        let m = messages(&fixed, "/s").unwrap();
        assert_eq!(m.len(), 2000);
        assert_eq!(m[1999]["seq"], 1999);
        assert!(inspect(&fixed).unwrap().complete);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn recover_keeps_the_metadata_and_the_attachments_of_a_cut_recording() {
        let dir = std::env::temp_dir().join(format!("flexhil-meta-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.mcap");
        let mut r = Recording::create(&p).unwrap();
        let ch = r.channel::<S>("/s", "S").unwrap();
        r.metadata(
            "flexhil",
            &[("mode", "hil".into()), ("domain", "d1".into())],
        )
        .unwrap();
        r.attach(
            "config.toml",
            "application/toml",
            5,
            b"[run]\nduration_s = 2.0\n",
        )
        .unwrap();
        for i in 0..1500 {
            r.write(
                ch,
                1000 + i,
                &S {
                    seq: i,
                    x: [0.0; 2],
                },
            )
            .unwrap();
            if i == 999 {
                r.flush().unwrap();
            }
        }
        r.flush().unwrap();
        let flushed = std::fs::metadata(&p).unwrap().len() as usize;
        drop(r);
        let bytes = std::fs::read(&p).unwrap();
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &bytes[..flushed.min(bytes.len()) - 10]).unwrap();
        let cut_bytes = std::fs::read(&cut).unwrap();
        assert!(
            !matches!(mcap::read::Summary::read(&cut_bytes), Ok(Some(_))),
            "a cut file has no summary"
        );
        // its metadata is read from the records themselves
        assert_eq!(metadata(&cut).unwrap()["flexhil"]["domain"], "d1");
        let fixed = dir.join("fixed.mcap");
        let got = recover(&cut, &fixed).unwrap();
        assert_eq!(got.metadata, vec!["flexhil".to_string()]);
        assert_eq!(got.attachments, vec!["config.toml".to_string()]);
        let m = metadata(&fixed).unwrap();
        assert_eq!(m["flexhil"]["mode"], "hil");
        assert_eq!(m["flexhil"]["domain"], "d1");
        let a = attachments(&fixed).unwrap();
        assert_eq!(a.len(), 1);
        assert_eq!(a[0].0, "config.toml");
        assert_eq!(a[0].2, b"[run]\nduration_s = 2.0\n");
        assert!(got.total() >= 1000, "{}", got.total());
        assert!(is_mcap(&fixed).unwrap() && is_mcap(&cut).unwrap());
        let text = dir.join("not.mcap");
        std::fs::write(&text, "hello, not a recording").unwrap();
        assert!(!is_mcap(&text).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
