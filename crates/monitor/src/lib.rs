//! The live view: the `monitor` process subscribes to every channel of a run like the
//! recorder (deep buffers, a poll every 10 ms; it is outside the loop and nothing waits for
//! it) and serves them over the Foxglove WebSocket protocol (the `foxglove` crate's server),
//! each channel with the recording's JSON schema and the recording's JSON messages, stamped
//! with the sample's own time on the wall clock.
//!
//! A viewer that lags drops messages for itself only: the server keeps a bounded queue per
//! client and drops its oldest messages when it fills; the monitor's loop never blocks on a
//! client, and the loop's processes never see the viewer (they do not link this crate).
//!
//! What a viewer can cost the run is bounded ([`guard`]): the monitor's public listener is a
//! guard that refuses other users' processes, caps viewers, connections in their handshake
//! and viewer messages, each with a status to the viewer, and survives an exhausted fd table;
//! the Foxglove server behind it listens in a network of the monitor's own
//! ([`private_net`]), which no other process can reach. The monitor serves viewers at nice 10,
//! on the CPUs the loop is not pinned to, with an address-space limit ([`posture`]), and counts
//! the samples it lost itself.
#![deny(missing_docs)]

use flexhil_rig::process::ProcessArgs;
use flexhil_runfolder::monitor_report::Access;
pub use flexhil_runfolder::monitor_report::MonitorReport;
use flexhil_runfolder::recording::channels::{RecordedEvent, SampleStamps};
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::peers::{Hearing, Peers};
use flexhil_wire::ports::{self, qos::MAX_BUFFER, Events, PortError};
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample, Source,
    TelemetrySample, TorqueCommandSample, WIRE_VERSION,
};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub mod guard;
pub mod parameters;
pub mod peer;
pub mod posture;
pub mod private_net;

/// The report file of a run folder.
pub const FILE: &str = flexhil_rt::run_files::MONITOR;

/// How often the monitor takes what arrived.
pub const POLL: Duration = Duration::from_millis(10);

/// Messages queued per viewer before its oldest are dropped (about 0.8 s of a 1 kHz run's
/// five channels; under 4 MiB of the recording's JSON, whose largest message, the ground
/// truth's, is ~660 B).
pub const BACKLOG: usize = 4 * 1024;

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
    /// The public listener could not be made (the port in use, not an address of this host).
    #[error("the live view's address {addr}: {source}")]
    Bind {
        /// The address.
        addr: String,
        /// The OS's error.
        source: std::io::Error,
    },
    /// The guard's thread could not start.
    #[error("the live view's guard: {0}")]
    Guard(String),
    /// The WebSocket server behind the guard could not start.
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
            MonitorError::Listen(_) | MonitorError::Bind { .. } => 2,
            _ => 1,
        }
    }
}

impl flexhil_rig::process::ExitCoded for MonitorError {
    fn exit_code(&self) -> u8 {
        MonitorError::exit_code(self)
    }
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
    /// A sample's sequence number and stamp.
    key: fn(&T) -> (u64, u64),
    gaps: Gaps<UniquePublisherId>,
    /// Only the run's own processes are shown: an outsider's samples are dropped.
    peers: Peers,
}

/// The last sequence number of each publisher of a channel: a gap is a sample the monitor
/// lost (the recording is the recorder's, which counts its own).
#[derive(Debug)]
struct Gaps<P> {
    last: Vec<(P, u64)>,
    lost: u64,
}

impl<P: PartialEq> Gaps<P> {
    fn new() -> Self {
        Gaps {
            last: Vec::new(),
            lost: 0,
        }
    }

    /// Count the samples lost before `seq` of publisher `from` (a publisher's first sample
    /// opens its count: what it sent before the monitor subscribed was never the monitor's).
    fn see(&mut self, from: P, seq: u64) {
        let known = self.last.len();
        match self.last.iter_mut().find(|(p, _)| *p == from) {
            Some((_, last)) => {
                self.lost += seq.saturating_sub(*last + 1);
                *last = seq.max(*last);
            }
            // a few publishers per channel (a restarted controller)
            None if known < 64 => self.last.push((from, seq)),
            None => {}
        }
    }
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
        hearing: Hearing,
        kind: ChannelKind,
        key: fn(&T) -> (u64, u64),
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
            key,
            gaps: Gaps::new(),
            peers: Peers::new(hearing),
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
            if !self.peers.hears(s.origin().value()) {
                continue;
            }
            self.taken += 1;
            let (seq, stamp) = (self.key)(&s);
            self.gaps.see(s.header().publisher_id(), seq);
            let v = wrap(&s);
            if !self.ch.has_sinks() {
                continue;
            }
            buf.clear();
            flexhil_runfolder::recording::to_json(&v, buf)?;
            let t = stamp.saturating_add(wall_offset_ns);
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
    let mut posture = posture::keep_off_the_loop(&posture::loop_cpus(&args.scenario, args.no_rt));
    let (host, port) = host_port(&o.listen)?;
    // bound here, in the host's network, before the server's thread leaves it
    let public = TcpListener::bind((host.as_str(), port)).map_err(|source| MonitorError::Bind {
        addr: o.listen.clone(),
        source,
    })?;
    let node = ports::node(&args.domain, "monitor")?;
    let ctx = Context::new();
    let mut channels = Channels::open(&node, &ctx, args.hearing, args.scenario.shadow.enabled)?;
    let viewers = Arc::new(Viewers::default());
    let (handler, decisions) = parameters::LiveParameters::new(args.scenario.clone());
    let mut changes = Changes {
        decisions,
        publisher: ports::publisher::<ParameterSample>(&node, ChannelKind::Parameters.topic())?,
        seq: 0,
        admitted: Vec::new(),
        readies: 0,
    };
    let front = start_front(public, &ctx, &viewers, Arc::new(handler))?;
    posture.add(posture::NICE_SETTING.into(), front.nice.clone());
    tell_port(args, front.port)?;
    let mut own = Events::new(&node, Source::Monitor)?;
    let ready_at = Instant::now();
    if let Some(w) = o.wait_viewer_s {
        if !wait_for_viewer(&viewers, channels.count(), w, args) {
            flexhil_rt::errln!(
                "warning: no viewer subscribed within the {w} s of --live-wait: the loop \
                 started without one (a viewer can still connect)"
            );
        }
    }
    let viewers_max = serve_until_stopped(
        &mut channels,
        &viewers,
        args,
        (&mut own, &mut changes),
        &front,
    )?;
    own.emit(EventKind::Stopping, 0, 0.0);
    // let the queued messages go out before the server closes
    std::thread::sleep(Duration::from_millis(200));
    let stats = &front.stats;
    let stopped_serving = stats.stopped(ready_at);
    let report = MonitorReport {
        listen: format!("{host}:{}", front.port),
        channels: channels.taken(),
        samples_lost: channels.lost(),
        viewers_max,
        viewers_served: stats.viewers_served.load(Ordering::Relaxed),
        refused: stats.refusals(),
        fd_exhausted: stats.fd_exhausted.load(Ordering::Relaxed),
        served_to_end: stopped_serving.is_none(),
        stopped_serving,
        access: access(&host, front.port, &front.private, front.server.port()),
        peak_rss_kib: posture::peak_rss_kib(),
        posture: posture.granted,
        posture_refused: posture.refused,
    };
    let _ = front.server.stop();
    if let Some(dir) = &args.out {
        let path = dir.join(FILE);
        let text = serde_json::to_string_pretty(&report).expect("reports serialise");
        std::fs::write(&path, text).map_err(|source| MonitorError::Io { path, source })?;
    }
    Ok(report)
}

/// The guard on the public listener and the Foxglove server behind it.
struct Front {
    server: foxglove::WebSocketServerHandle,
    stats: Arc<guard::Stats>,
    /// The server's network is the monitor's own, or why not.
    private: Result<(), String>,
    /// The viewers' threads are at nice 10, or why not.
    nice: Result<(), String>,
    /// The public port bound.
    port: u16,
}

/// Start the guard's thread: it lowers itself to nice 10, moves into a network of its own ([`private_net`]; refused:
/// it stays, and the report says so), starts the Foxglove server there on its loopback (the
/// server's runtime threads are its children, in the same network), then accepts on `public`.
fn start_front(
    public: TcpListener,
    ctx: &Arc<Context>,
    viewers: &Arc<Viewers>,
    handler: Arc<parameters::LiveParameters>,
) -> Result<Front, MonitorError> {
    let port = public.local_addr().map(|a| a.port()).unwrap_or(0);
    let stats = Arc::new(guard::Stats::default());
    let (tx, rx) = std::sync::mpsc::channel();
    let (ctx, viewers, st) = (ctx.clone(), viewers.clone(), stats.clone());
    let thread = std::thread::Builder::new()
        .name("live-guard".into())
        .spawn(move || {
            let nice = posture::nice_this_thread();
            let private = private_net::enter();
            let server = match start_server(&ctx, &viewers, handler) {
                Ok(s) => s,
                Err(e) => return drop(tx.send(Err(e))),
            };
            let inner = SocketAddr::from(([127, 0, 0, 1], server.port()));
            let _ = tx.send(Ok((server, private, nice)));
            let g = guard::Guard {
                listener: public,
                inner,
                // SAFETY: geteuid has no preconditions.
                owner_uid: unsafe { libc::geteuid() },
                limits: guard::LIMITS,
                stats: st,
            };
            Arc::new(g).serve();
        });
    let failed = MonitorError::Guard;
    thread.map_err(|e| failed(e.to_string()))?;
    let (server, private, nice) = rx.recv().map_err(|_| failed("its thread ended".into()))??;
    Ok(Front {
        server,
        stats,
        private,
        nice,
        port,
    })
}

/// Who can connect: the owner's processes; and, said, what else can reach the run's streams.
/// `host:port` is the public listener, `private` whether the server behind it (on the
/// loopback's `server_port`) is in a network of the monitor's own.
fn access(host: &str, port: u16, private: &Result<(), String>, server_port: u16) -> Access {
    let local = host
        .parse::<std::net::IpAddr>()
        .map_or(host == "localhost", |ip| ip.is_loopback());
    let mut exposure = Vec::new();
    if !local {
        exposure.push(format!(
            "it listens on {host}:{port}, where any host that reaches the port can read the run's \
             streams (another user's process on this host is refused; other hosts cannot be \
             told apart)"
        ));
    }
    if let Err(why) = private {
        exposure.push(format!(
            "the Foxglove server behind its guard listens on 127.0.0.1:{server_port}, where any local user \
             can connect to it directly ({why}; run as root for a network of its own)"
        ));
    }
    Access {
        // SAFETY: geteuid has no preconditions.
        owner_uid: unsafe { libc::geteuid() },
        server_private: private.is_ok(),
        exposure: (!exposure.is_empty()).then(|| exposure.join("; ")),
    }
}

/// The viewers' parameter changes, as the handler decided them: an admitted one sent to the
/// controller, a refused one told as an event. Every value admitted so far is sent again to a
/// controller that says it is ready (a restarted one starts from the scenario's values; a
/// change admitted before the first one subscribed would be lost).
struct Changes {
    decisions: std::sync::mpsc::Receiver<parameters::Decision>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, ParameterSample, ()>,
    seq: u64,
    /// The last value admitted of each parameter changed.
    admitted: Vec<(u32, f64)>,
    /// The controller's `Ready` events seen.
    readies: u64,
}

impl Changes {
    /// Send every admitted change decided since the last poll; each refused one is told on
    /// `events` (`ParameterRefused`), for the recording and the summary.
    /// Every viewer that subscribed to parameter updates is told each admitted value
    /// (`server`'s `parameterValues`).
    fn send(
        &mut self,
        events: &mut Events,
        controller_readies: u64,
        server: &foxglove::WebSocketServerHandle,
    ) {
        if controller_readies > self.readies {
            self.readies = controller_readies;
            for (code, value) in self.admitted.clone() {
                self.publish(code, value);
            }
        }
        while let Ok(d) = self.decisions.try_recv() {
            match d {
                parameters::Decision::Admitted { code, value } => {
                    self.admitted.retain(|(c, _)| *c != code);
                    self.admitted.push((code, value));
                    self.publish(code, value);
                    if let Some(p) = flexhil_wire::parameter::of_code(code) {
                        server.publish_parameter_values(vec![parameters::as_parameter(p, value)]);
                    }
                }
                parameters::Decision::Refused { code, value } => {
                    events.emit(EventKind::ParameterRefused, code, value)
                }
            }
        }
    }

    fn publish(&mut self, code: u32, value: f64) {
        let sample = ParameterSample {
            version: WIRE_VERSION,
            parameter: code,
            seq: self.seq,
            t_mono_ns: flexhil_rt::now_ns(),
            value,
        };
        self.seq += 1;
        if ports::send(&self.publisher, sample).is_err() {
            flexhil_rt::errln!("monitor: a parameter change could not be sent");
        }
    }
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
    parameters: Option<Served<ParameterSample>>,
    stamps: SampleStamps,
    /// The controller's `Ready` events seen (a restarted controller says it again).
    controller_readies: u64,
}

impl Channels {
    /// Subscribe to every channel and announce each to viewers with the recording's schema;
    /// each shows only what `hearing` hears.
    fn open(
        node: &Node<ipc::Service>,
        ctx: &Arc<Context>,
        hearing: Hearing,
        shadow: bool,
    ) -> Result<Self, MonitorError> {
        let mut c = Channels::default();
        for row in flexhil_wire::channels::of_run(true, shadow) {
            let k = row.kind;
            match k {
                ChannelKind::Sensor => {
                    c.sensor = Some(Served::open(node, ctx, hearing, k, |s: &SensorSample| {
                        (s.seq, s.t_mono_ns)
                    })?)
                }
                ChannelKind::Command => {
                    c.command = Some(Served::open(
                        node,
                        ctx,
                        hearing,
                        k,
                        |s: &TorqueCommandSample| (s.seq, s.t_send_ns),
                    )?)
                }
                ChannelKind::Telemetry => {
                    c.telemetry = Some(Served::open(
                        node,
                        ctx,
                        hearing,
                        k,
                        |s: &TelemetrySample| (s.seq, s.t_mono_ns),
                    )?)
                }
                ChannelKind::Truth => {
                    c.truth = Some(Served::open(
                        node,
                        ctx,
                        hearing,
                        k,
                        |s: &GroundTruthSample| (s.seq, s.t_mono_ns),
                    )?)
                }
                ChannelKind::Events => {
                    c.events = Some(Served::open(node, ctx, hearing, k, |s: &EventSample| {
                        (0, s.t_mono_ns)
                    })?)
                }
                ChannelKind::Shadow => {
                    c.shadow = Some(Served::open(node, ctx, hearing, k, |s: &ShadowSample| {
                        (s.seq, s.t_mono_ns)
                    })?)
                }
                ChannelKind::Parameters => {
                    c.parameters = Some(Served::open(
                        node,
                        ctx,
                        hearing,
                        k,
                        |s: &ParameterSample| (s.seq, s.t_mono_ns),
                    )?)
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
        let readies = &mut self.controller_readies;
        if let Some(c) = &mut self.events {
            c.serve_as(buf, wall, |e| {
                let ready = e.kind == EventKind::Ready as u32;
                *readies += u64::from(ready && e.source == Source::Controller as u32);
                RecordedEvent::of(*e)
            })?;
        }
        if let Some(c) = &mut self.shadow {
            c.serve(buf, wall)?;
        }
        if let Some(c) = &mut self.parameters {
            c.serve(buf, wall)?;
        }
        Ok(())
    }

    /// The samples lost on every channel.
    fn lost(&self) -> u64 {
        [
            self.sensor.as_ref().map(|c| c.gaps.lost),
            self.command.as_ref().map(|c| c.gaps.lost),
            self.telemetry.as_ref().map(|c| c.gaps.lost),
            self.truth.as_ref().map(|c| c.gaps.lost),
            self.shadow.as_ref().map(|c| c.gaps.lost),
            self.parameters.as_ref().map(|c| c.gaps.lost),
        ]
        .into_iter()
        .flatten()
        .sum()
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
                ChannelKind::Parameters => self.parameters.as_ref().map(|c| c.taken),
            };
            v.extend(taken.map(|n| (row.topic.to_string(), n)));
        }
        v
    }
}

/// Start the Foxglove WebSocket server on a free port of the loopback of the calling thread's
/// network, counting viewers in `viewers`; each viewer's queue is [`BACKLOG`] messages deep.
fn start_server(
    ctx: &Arc<Context>,
    viewers: &Arc<Viewers>,
    handler: Arc<parameters::LiveParameters>,
) -> Result<foxglove::WebSocketServerHandle, MonitorError> {
    ctx.websocket_server()
        .name("flexhil")
        .bind("127.0.0.1", 0)
        .message_backlog_size(BACKLOG)
        .listener(viewers.clone())
        .parameter_handler(handler)
        .start_blocking()
        .map_err(|source| MonitorError::Server {
            addr: "127.0.0.1:0".to_string(),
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
    (own, changes): (&mut Events, &mut Changes),
    front: &Front,
) -> Result<u64, MonitorError> {
    let wall = flexhil_runfolder::recording::about::wall_clock_offset_ns();
    let mut buf = Vec::with_capacity(1024);
    let mut viewers_max = 0;
    let port = front.port as f64;
    flexhil_rig::process::poll_until_stopped_with(args, own, port, POLL, |events| {
        channels.serve(&mut buf, wall)?;
        changes.send(events, channels.controller_readies, &front.server);
        viewers_max = viewers_max.max(viewers.connected.load(Ordering::Relaxed) as u64);
        Ok::<(), MonitorError>(())
    })?;
    Ok(viewers_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exposure_names_what_beyond_the_owner_can_reach_the_streams() {
        let private = Ok(());
        assert_eq!(access("127.0.0.1", 8765, &private, 4000).exposure, None);
        assert_eq!(access("localhost", 8765, &private, 4000).exposure, None);
        assert_eq!(access("::1", 8765, &private, 4000).exposure, None);
        let open = access("0.0.0.0", 8765, &private, 4000).exposure.unwrap();
        assert!(
            open.starts_with("it listens on 0.0.0.0:8765, where any host"),
            "{open}"
        );
        let refused = Err("a network namespace of its own for the server: EPERM".to_string());
        let a = access("127.0.0.1", 8765, &refused, 4000);
        assert!(!a.server_private);
        let e = a.exposure.unwrap();
        assert!(
            e.contains("127.0.0.1:4000, where any local user can connect"),
            "{e}"
        );
        assert!(e.contains("EPERM"), "{e}");
    }

    #[test]
    fn a_gap_in_a_publishers_sequence_is_a_sample_lost_and_a_new_publisher_is_not() {
        let mut g = Gaps::new();
        for seq in [5, 6, 7, 10, 11] {
            g.see(1u32, seq);
        }
        assert_eq!(g.lost, 2);
        // a restarted publisher starts its own count; a repeat or an older one is no loss
        for seq in [0, 1, 1, 3] {
            g.see(2u32, seq);
        }
        assert_eq!(g.lost, 3);
    }

    #[test]
    fn a_listen_address_is_host_and_port() {
        let listen = |a: &str| host_port(a).map_err(|e| e.exit_code());
        assert_eq!(listen("[::1]:80"), Ok(("::1".to_string(), 80)));
        assert_eq!(listen("nonsense"), Err(2));
        assert_eq!(listen(":80"), Err(2));
    }
}
