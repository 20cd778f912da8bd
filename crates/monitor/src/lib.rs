//! The live view: the `monitor` process subscribes to every channel of a run like the
//! recorder (deep buffers, a poll every 10 ms; it is outside the loop and nothing waits for
//! it) and serves them over the Foxglove WebSocket protocol (the `foxglove` crate's server),
//! each channel with the recording's JSON schema and the recording's JSON messages, stamped
//! with the sample's own time on the wall clock.
//!
//! A viewer that lags drops messages for itself only: the server keeps a bounded queue per
//! client and drops its oldest messages when it fills; the monitor's loop never blocks on a
//! client, and the loop's processes never see the viewer (they do not link this crate).
#![deny(missing_docs)]

use flexhil_rig::process::ProcessArgs;
use flexhil_runfolder::recording::channels::{RecordedEvent, SampleStamps};
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::ports::{self, qos::MAX_BUFFER, Events, PortError};
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, SensorSample, ShadowSample, Source, TelemetrySample,
    TorqueCommandSample,
};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The report file of a run folder.
pub const FILE: &str = flexhil_rt::run_files::MONITOR;

/// How often the monitor takes what arrived.
pub const POLL: Duration = Duration::from_millis(10);

/// Messages queued per viewer before its oldest are dropped (about 2 s of a 1 kHz run's
/// channels).
pub const BACKLOG: usize = 16 * 1024;

/// How the monitor serves.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    /// `ADDR:PORT` to listen on (port 0: any free one).
    pub listen: String,
    /// Report ready only once a viewer subscribed to every channel, or after this long, s.
    pub wait_viewer_s: Option<f64>,
}

/// Why the monitor could not serve.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// `--listen` is not `ADDR:PORT`.
    #[error("--listen {0}: allowed: ADDR:PORT, e.g. 127.0.0.1:8765 or 0.0.0.0:8765")]
    Listen(String),
    /// A port of the contract.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The WebSocket server refused (the port in use, a bad address).
    #[error("the live view's server on {addr}: {source}")]
    Server {
        /// The address.
        addr: String,
        /// The SDK's error.
        source: foxglove::FoxgloveError,
    },
    /// A schema or a message could not be encoded.
    #[error("encoding: {0}")]
    Encode(#[from] flexhil_runfolder::recording::RecordingError),
    /// The report could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl MonitorError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            MonitorError::Listen(_) => 2,
            _ => 1,
        }
    }
}

impl std::fmt::Display for MonitorReport {
    /// The process's last line: samples served, where, the most viewers at once.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n: u64 = self.channels.iter().map(|c| c.1).sum();
        write!(
            f,
            "monitor: {n} samples served on {}, {} viewers at most",
            self.listen, self.viewers_max
        )
    }
}

impl flexhil_rig::process::ExitCoded for MonitorError {
    fn exit_code(&self) -> u8 {
        MonitorError::exit_code(self)
    }
}

/// What the monitor served (`monitor.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct MonitorReport {
    /// The address it listened on, with the port bound.
    pub listen: String,
    /// Per channel: its topic and the samples taken from the run (each served to every
    /// subscribed viewer).
    pub channels: Vec<(String, u64)>,
    /// Viewers connected at once, at most.
    pub viewers_max: u64,
}

/// Counts the viewers' subscriptions (for `--wait-viewer`) and connections.
#[derive(Default)]
struct Viewers {
    subscriptions: AtomicUsize,
    connected: AtomicUsize,
}

impl ServerListener for Viewers {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.subscriptions.fetch_add(1, Ordering::Relaxed);
    }
    fn on_unsubscribe(&self, _client: Client, _channel: ChannelView) {
        let _ = self
            .subscriptions
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }
    fn on_client_connect(&self) {
        self.connected.fetch_add(1, Ordering::Relaxed);
    }
    fn on_client_disconnect(&self) {
        let _ = self
            .connected
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }
}

/// One channel of the run, served.
struct Served<
    T: std::fmt::Debug + ZeroCopySend + flexhil_wire::WireSample + Copy + Serialize + 'static,
> {
    sub: Subscriber<ipc::Service, T, ()>,
    ch: Arc<RawChannel>,
    taken: u64,
    stamp: fn(&T) -> u64,
}

impl<
        T: std::fmt::Debug
            + ZeroCopySend
            + flexhil_wire::WireSample
            + Copy
            + Serialize
            + flexhil_runfolder::recording::JsonSchema
            + 'static,
    > Served<T>
{
    /// `kind`'s channel: subscribed, and announced to viewers with the recording's schema
    /// (the row's recorded form: an event with its names, a command with its latency).
    fn open(
        node: &Node<ipc::Service>,
        ctx: &Arc<Context>,
        kind: ChannelKind,
        stamp: fn(&T) -> u64,
    ) -> Result<Self, MonitorError> {
        let (topic, name) = (kind.topic(), kind.row().type_name);
        let schema = flexhil_runfolder::recording::channels::schema_of(kind)?;
        let ch = ctx
            .channel_builder(topic)
            .message_encoding("json")
            .schema(Schema::new(name, "jsonschema", schema))
            .build_raw()
            .map_err(|source| MonitorError::Server {
                addr: topic.to_string(),
                source,
            })?;
        Ok(Served {
            sub: ports::subscriber::<T>(node, topic, MAX_BUFFER)?,
            ch,
            taken: 0,
            stamp,
        })
    }

    /// Serve what arrived; samples nobody watches are taken and not encoded.
    fn serve(&mut self, buf: &mut Vec<u8>, wall_offset_ns: u64) -> Result<(), MonitorError> {
        self.serve_as(buf, wall_offset_ns, |s| *s)
    }

    /// [`Served::serve`], each sample encoded as `wrap` makes it (seen by `wrap` even when
    /// nobody watches).
    fn serve_as<R: Serialize>(
        &mut self,
        buf: &mut Vec<u8>,
        wall_offset_ns: u64,
        mut wrap: impl FnMut(&T) -> R,
    ) -> Result<(), MonitorError> {
        while let Ok(Some(s)) = self.sub.receive() {
            self.taken += 1;
            let v = wrap(&s);
            if !self.ch.has_sinks() {
                continue;
            }
            buf.clear();
            flexhil_runfolder::recording::to_json(&v, buf)?;
            let t = (self.stamp)(&s).saturating_add(wall_offset_ns);
            self.ch
                .log_with_meta(buf, PartialMetadata { log_time: Some(t) });
        }
        Ok(())
    }
}

fn host_port(listen: &str) -> Result<(String, u16), MonitorError> {
    let bad = || MonitorError::Listen(listen.to_string());
    let (h, p) = listen.rsplit_once(':').ok_or_else(bad)?;
    let port = p.parse::<u16>().map_err(|_| bad())?;
    let host = h.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(bad());
    }
    Ok((host.to_string(), port))
}

/// Serve until `args.stop` (or the duration); writes `<out>/monitor.json`.
pub fn run(args: &ProcessArgs, o: &MonitorOptions) -> Result<MonitorReport, MonitorError> {
    let (host, port) = host_port(&o.listen)?;
    let node = ports::node(&args.domain, "monitor")?;
    let ctx = Context::new();
    let mut channels = Channels::open(&node, &ctx, args.scenario.shadow.enabled)?;
    let viewers = Arc::new(Viewers::default());
    let server = start_server(&ctx, &host, port, &o.listen, &viewers)?;
    let bound = server.port();
    tell_port(args, bound)?;
    let mut own = Events::new(&node, Source::Monitor)?;
    if let Some(w) = o.wait_viewer_s {
        if !wait_for_viewer(&viewers, channels.count(), w, args) {
            flexhil_rt::errln!(
                "warning: no viewer subscribed within the {w} s of --live-wait: the loop \
                 started without one (a viewer can still connect)"
            );
        }
    }
    let viewers_max = serve_until_stopped(&mut channels, &viewers, args, &mut own, bound)?;
    own.emit(EventKind::Stopping, 0, 0.0);
    // let the queued messages go out before the server closes
    std::thread::sleep(Duration::from_millis(200));
    let report = MonitorReport {
        listen: format!("{host}:{bound}"),
        channels: channels.taken(),
        viewers_max,
    };
    let _ = server.stop();
    if let Some(dir) = &args.out {
        let path = dir.join(FILE);
        let text = serde_json::to_string_pretty(&report).expect("reports serialise");
        std::fs::write(&path, text).map_err(|source| MonitorError::Io { path, source })?;
    }
    Ok(report)
}

/// Every channel of the run, served (the shadow's only when the scenario runs one), and the
/// stamps that give a command its sensor -> command latency.
#[derive(Default)]
struct Channels {
    sensor: Option<Served<SensorSample>>,
    command: Option<Served<TorqueCommandSample>>,
    telemetry: Option<Served<TelemetrySample>>,
    truth: Option<Served<GroundTruthSample>>,
    events: Option<Served<EventSample>>,
    shadow: Option<Served<ShadowSample>>,
    stamps: SampleStamps,
}

impl Channels {
    /// Subscribe to every channel and announce each to viewers with the recording's schema.
    fn open(
        node: &Node<ipc::Service>,
        ctx: &Arc<Context>,
        shadow: bool,
    ) -> Result<Self, MonitorError> {
        let mut c = Channels::default();
        for row in flexhil_wire::channels::of_run(true, shadow) {
            let k = row.kind;
            match k {
                ChannelKind::Sensor => {
                    c.sensor = Some(Served::open(node, ctx, k, |s: &SensorSample| s.t_mono_ns)?)
                }
                ChannelKind::Command => {
                    c.command = Some(Served::open(node, ctx, k, |s: &TorqueCommandSample| {
                        s.t_send_ns
                    })?)
                }
                ChannelKind::Telemetry => {
                    c.telemetry = Some(Served::open(node, ctx, k, |s: &TelemetrySample| {
                        s.t_mono_ns
                    })?)
                }
                ChannelKind::Truth => {
                    c.truth = Some(Served::open(node, ctx, k, |s: &GroundTruthSample| {
                        s.t_mono_ns
                    })?)
                }
                ChannelKind::Events => {
                    c.events = Some(Served::open(node, ctx, k, |s: &EventSample| s.t_mono_ns)?)
                }
                ChannelKind::Shadow => {
                    c.shadow = Some(Served::open(node, ctx, k, |s: &ShadowSample| s.t_mono_ns)?)
                }
            }
        }
        Ok(c)
    }

    /// How many channels a viewer subscribes to when it watches them all.
    fn count(&self) -> usize {
        self.taken().len()
    }

    /// Serve what arrived on each channel, as recorded: a command with its sensor -> command
    /// latency, an event with the names of its kind and source.
    fn serve(&mut self, buf: &mut Vec<u8>, wall: u64) -> Result<(), MonitorError> {
        let stamps = &mut self.stamps;
        if let Some(c) = &mut self.sensor {
            c.serve_as(buf, wall, |s| {
                stamps.see(s);
                *s
            })?;
        }
        if let Some(c) = &mut self.command {
            c.serve_as(buf, wall, |c| stamps.command(c))?;
        }
        if let Some(c) = &mut self.telemetry {
            c.serve(buf, wall)?;
        }
        if let Some(c) = &mut self.truth {
            c.serve(buf, wall)?;
        }
        if let Some(c) = &mut self.events {
            c.serve_as(buf, wall, |e| RecordedEvent::of(*e))?;
        }
        if let Some(c) = &mut self.shadow {
            c.serve(buf, wall)?;
        }
        Ok(())
    }

    /// Per channel of the table the run carries: its topic and the samples taken from the
    /// run, for the report.
    fn taken(&self) -> Vec<(String, u64)> {
        let mut v = Vec::new();
        for row in &flexhil_wire::channels::CHANNELS {
            let taken = match row.kind {
                ChannelKind::Sensor => self.sensor.as_ref().map(|c| c.taken),
                ChannelKind::Command => self.command.as_ref().map(|c| c.taken),
                ChannelKind::Telemetry => self.telemetry.as_ref().map(|c| c.taken),
                ChannelKind::Truth => self.truth.as_ref().map(|c| c.taken),
                ChannelKind::Events => self.events.as_ref().map(|c| c.taken),
                ChannelKind::Shadow => self.shadow.as_ref().map(|c| c.taken),
            };
            v.extend(taken.map(|n| (row.topic.to_string(), n)));
        }
        v
    }
}

/// Start the WebSocket server on `host:port` (`listen` as the user gave it, for the error),
/// counting viewers in `viewers`; each viewer's queue is [`BACKLOG`] messages deep.
fn start_server(
    ctx: &Arc<Context>,
    host: &str,
    port: u16,
    listen: &str,
    viewers: &Arc<Viewers>,
) -> Result<foxglove::WebSocketServerHandle, MonitorError> {
    ctx.websocket_server()
        .name("flexhil")
        .bind(host.to_string(), port)
        .message_backlog_size(BACKLOG)
        .listener(viewers.clone())
        .start_blocking()
        .map_err(|source| MonitorError::Server {
            addr: listen.to_string(),
            source,
        })
}

/// Write the bound port to the run folder's [`flexhil_rt::run_files::LIVE_PORT`] (when the
/// monitor has one): the launcher prints the address from it before the wait for a viewer, so
/// that a viewer of `--live ADDR:0` learns the port in time.
fn tell_port(args: &ProcessArgs, port: u16) -> Result<(), MonitorError> {
    let Some(dir) = &args.out else { return Ok(()) };
    let path = dir.join(flexhil_rt::run_files::LIVE_PORT);
    std::fs::write(&path, format!("{port}\n")).map_err(|source| MonitorError::Io { path, source })
}

/// `--wait-viewer`: hold off until a viewer subscribed to all `channels`, `wait_s` passed
/// (at most an hour) or the run stops, so a viewer sees the run from its start. Whether one
/// subscribed.
fn wait_for_viewer(viewers: &Viewers, channels: usize, wait_s: f64, args: &ProcessArgs) -> bool {
    let until = Instant::now()
        + Duration::from_secs_f64(wait_s.clamp(0.0, flexhil_rt::limits::MAX_LIVE_WAIT_S));
    let subscribed = || viewers.subscriptions.load(Ordering::Relaxed) >= channels;
    while !subscribed() && Instant::now() < until && !args.stop.load(Ordering::Relaxed) {
        std::thread::sleep(POLL);
    }
    subscribed()
}

/// Tell the refused real-time settings and `Ready` (its value: the bound `port`, which the
/// launcher prints the address with), then serve every [`POLL`] until `args.stop` or the
/// run's duration, then once more (what arrived last); returns the most viewers connected at
/// once.
fn serve_until_stopped(
    channels: &mut Channels,
    viewers: &Viewers,
    args: &ProcessArgs,
    own: &mut Events,
    port: u16,
) -> Result<u64, MonitorError> {
    let wall = flexhil_runfolder::recording::about::wall_clock_offset_ns();
    let mut buf = Vec::with_capacity(1024);
    let mut viewers_max = 0;
    flexhil_rig::process::poll_until_stopped(args, own, port as f64, POLL, || {
        channels.serve(&mut buf, wall)?;
        viewers_max = viewers_max.max(viewers.connected.load(Ordering::Relaxed) as u64);
        Ok::<(), MonitorError>(())
    })?;
    Ok(viewers_max)
}
