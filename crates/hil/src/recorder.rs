//! The recorder: subscribes to every channel with deep buffers (it is never in the real-time
//! path: it polls every 10 ms), counts lost samples (sequence gaps), writes `run.mcap`, and at
//! the end `recorder.json` (counts, gaps) and `figures.json` (the paper's figures from the
//! ground truth, as `flexhil sim` computes them; none for a driver that publishes no ground
//! truth, as a real drive does not).

use crate::ports::{self, qos::MAX_BUFFER, Events};
use crate::{write_json, HilError, ProcessArgs};
use flexhil_figures::{Figures, Metrics};
use flexhil_recording::{Channel, Recording};
use flexhil_wire::peers::Peers;
use flexhil_wire::{
    service, EventKind, EventSample, GroundTruthSample, SensorSample, ShadowSample, Source,
    TelemetrySample, TorqueCommandSample,
};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Counts of one stream.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamCount {
    /// The topic.
    pub topic: String,
    /// Samples recorded.
    pub received: u64,
    /// Samples missing between the first and last sequence number seen.
    pub gaps: u64,
    /// First sequence number seen.
    pub first_seq: Option<u64>,
    /// Last sequence number seen.
    pub last_seq: Option<u64>,
    /// Publishers seen on the stream (each numbers its own samples; more than one on the
    /// sensor or command stream means a second driver or controller was in the domain).
    #[serde(default)]
    pub publishers: u64,
    /// Samples of processes the run did not start: not recorded.
    #[serde(default)]
    pub outside_run: u64,
    /// Receives that failed (an iceoryx2 error).
    #[serde(default)]
    pub receive_failures: u64,
    /// Samples received after the recording stopped (the disk nearly full): not recorded.
    #[serde(default)]
    pub not_recorded: u64,
}

/// The last sequence number of each publisher of a stream: gaps are counted per publisher,
/// so a second publisher's numbering is not mistaken for lost samples.
#[derive(Default)]
struct PerPublisher {
    last: Vec<(UniquePublisherId, u64)>,
}

impl StreamCount {
    fn see(&mut self, from: UniquePublisherId, seq: u64, per: &mut PerPublisher) {
        match per.last.iter_mut().find(|(p, _)| *p == from) {
            Some((_, last)) => {
                if seq > *last + 1 {
                    self.gaps += seq - *last - 1;
                }
                *last = seq;
            }
            None => {
                per.last.push((from, seq));
                self.publishers += 1;
            }
        }
        if self.first_seq.is_none() {
            self.first_seq = Some(seq);
        }
        self.last_seq = Some(seq);
        self.received += 1;
    }
}

/// The recorder's report (`recorder.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecorderReport {
    /// One entry per stream.
    pub streams: Vec<StreamCount>,
    /// Lost samples over all streams (0 in a normal run).
    pub total_gaps: u64,
    /// Flushes of the file.
    pub flushes: u64,
    /// Why the recording stopped before the run did (the run folder's file system nearly
    /// full: the file was finished, and the rest of the run was counted, not recorded).
    #[serde(default)]
    pub stopped_recording: Option<String>,
}

/// Room kept free on the run folder's file system for the reports every process writes at
/// the end (timing reports of ~0.3 MB, weights, the recorder's own report): below it the
/// recorder finishes its file and records no more.
pub const RESERVE_BYTES: u64 = 1 << 20;

impl RecorderReport {
    /// The stream of that topic.
    pub fn stream(&self, topic: &str) -> Option<&StreamCount> {
        self.streams.iter().find(|s| s.topic == topic)
    }
}

struct Stream<T: std::fmt::Debug + ZeroCopySend + Copy + Serialize + 'static> {
    sub: Subscriber<ipc::Service, T, ()>,
    ch: Channel,
    count: StreamCount,
    per: PerPublisher,
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy + Serialize + 'static> Stream<T> {
    fn drain(
        &mut self,
        rec: &mut Option<Recording>,
        peers: &mut Peers,
        wall_offset_ns: u64,
        key: impl Fn(&T) -> (u64, u64),
        also: impl FnMut(&T),
    ) -> Result<(), HilError> {
        self.drain_as(rec, peers, wall_offset_ns, key, also, |s| *s)
    }

    /// [`Stream::drain`], each sample written as `wrap` makes it.
    fn drain_as<R: Serialize>(
        &mut self,
        rec: &mut Option<Recording>,
        peers: &mut Peers,
        wall_offset_ns: u64,
        key: impl Fn(&T) -> (u64, u64),
        mut also: impl FnMut(&T),
        mut wrap: impl FnMut(&T) -> R,
    ) -> Result<(), HilError> {
        loop {
            let s = match self.sub.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => {
                    self.count.receive_failures += 1;
                    break;
                }
            };
            // the recording is the run's: a process the run did not start is counted only
            if !peers.hears(s.origin().value()) {
                self.count.outside_run += 1;
                continue;
            }
            let (seq, t_ns) = key(&s);
            also(&s);
            let Some(rec) = rec.as_mut() else {
                self.count.not_recorded += 1;
                continue;
            };
            self.count
                .see(s.header().publisher_id(), seq, &mut self.per);
            // log_time and publish_time both the publisher's stamp on the wall clock, not the
            // recorder's 10 ms poll: a viewer's timeline shows the samples 1 ms apart
            let t = t_ns.saturating_add(wall_offset_ns);
            rec.write_stamped(self.ch, t, t, &wrap(&s))?;
        }
        Ok(())
    }
}

/// A command as the recording holds it: the sample, and how long after its sensor sample it
/// was sent (a viewer cannot subtract one message's stamp from another's).
#[derive(Serialize, schemars::JsonSchema)]
pub struct RecordedCommand {
    /// The sample.
    #[serde(flatten)]
    pub command: TorqueCommandSample,
    /// `t_send_ns` − the answered sensor sample's `t_mono_ns`, ns (absent: that sample was
    /// not seen).
    pub sensor_to_command_ns: Option<u64>,
}

/// The stamps of the last sensor samples by `seq`, to time the commands that answer them.
pub struct SampleStamps(Vec<(u64, u64)>);

impl Default for SampleStamps {
    fn default() -> Self {
        SampleStamps(vec![(u64::MAX, 0); 4096])
    }
}

impl SampleStamps {
    /// Note a sensor sample.
    pub fn see(&mut self, s: &SensorSample) {
        let n = self.0.len();
        self.0[(s.seq % n as u64) as usize] = (s.seq, s.t_mono_ns);
    }

    /// The command with its latency.
    pub fn command(&self, c: &TorqueCommandSample) -> RecordedCommand {
        let n = self.0.len();
        let (seq, t) = self.0[(c.answers_seq % n as u64) as usize];
        RecordedCommand {
            command: *c,
            sensor_to_command_ns: (seq == c.answers_seq).then(|| c.t_send_ns.saturating_sub(t)),
        }
    }
}

/// A channel of `T` recorded as `R` (`T` with more fields), its schema annotated with what
/// the codes and bits of `T` mean.
pub fn channel_recorded_as<T: ZeroCopySend, R: flexhil_recording::JsonSchema>(
    rec: &mut Recording,
    topic: &str,
) -> Result<Channel, HilError> {
    // SAFETY: `type_name` returns the literal of the sample's `type_name` attribute.
    let schema = unsafe { <T as ZeroCopySend>::type_name() };
    Ok(rec.channel_with_notes::<R>(topic, schema, &flexhil_wire::meaning::field_notes(schema))?)
}

/// A channel of `T` on `topic`, its schema annotated with what its codes and bits mean.
pub fn channel<T: flexhil_recording::JsonSchema + ZeroCopySend>(
    rec: &mut Recording,
    topic: &str,
) -> Result<Channel, HilError> {
    // SAFETY: `type_name` returns the literal of the sample's `type_name` attribute.
    let schema = unsafe { <T as ZeroCopySend>::type_name() };
    Ok(rec.channel_with_notes::<T>(topic, schema, &flexhil_wire::meaning::field_notes(schema))?)
}

fn stream<T>(
    node: &Node<ipc::Service>,
    rec: &mut Recording,
    topic: &'static str,
) -> Result<Stream<T>, HilError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + Serialize + flexhil_recording::JsonSchema + 'static,
{
    stream_recorded_as::<T, T>(node, rec, topic)
}

/// A stream of `T` recorded as `R` (`T` with more fields: the events with their names).
fn stream_recorded_as<T, R>(
    node: &Node<ipc::Service>,
    rec: &mut Recording,
    topic: &'static str,
) -> Result<Stream<T>, HilError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy + Serialize + 'static,
    R: flexhil_recording::JsonSchema,
{
    // SAFETY: `type_name` returns the literal of the sample's `type_name` attribute.
    let schema = unsafe { <T as ZeroCopySend>::type_name() };
    Ok(Stream {
        sub: ports::subscriber::<T>(node, topic, MAX_BUFFER)?,
        ch: rec.channel_with_notes::<R>(
            topic,
            schema,
            &flexhil_wire::meaning::field_notes(schema),
        )?,
        count: StreamCount {
            topic: topic.to_string(),
            ..StreamCount::default()
        },
        per: PerPublisher::default(),
    })
}

/// CLOCK_REALTIME − CLOCK_MONOTONIC, ns.
pub fn wall_clock_offset_ns() -> u64 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    wall.saturating_sub(flexhil_rt::now_ns())
}

/// A value as the scenario file spells it (`rnn`, `rigid`, `zero-torque`).
fn spelled<T: Serialize + std::fmt::Debug>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => format!("{v:?}"),
    }
}

/// The recording says what it is, in plain words: the flexhil version and revision, the run's
/// mode (`hil` or `offline`), the domain, the machine, the real-time settings each process
/// asked for (`no_rt`: none; what was granted is the run folder's `realtime.json`), the
/// clocks; and it carries the scenario as run.
pub fn describe(
    rec: &mut Recording,
    scenario: &flexhil_config::Scenario,
    domain: &str,
    mode: &str,
    wall_offset: u64,
    no_rt: bool,
) -> Result<(), HilError> {
    let git = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let h = &scenario.hil;
    let asked = |o: &flexhil_rt::RtOptions| {
        if no_rt {
            "none (started with --no-rt)".to_string()
        } else {
            format!(
                "{} (asked for; what was granted: realtime.json in the run folder)",
                o.describe()
            )
        }
    };
    let mut pairs = vec![
        ("version", env!("CARGO_PKG_VERSION").to_string()),
        ("git_revision", git),
        ("mode", mode.to_string()),
        ("domain", domain.to_string()),
        (
            "host",
            flexhil_rt::proc_value("/proc/sys/kernel/hostname", ""),
        ),
        (
            "kernel",
            flexhil_rt::proc_value("/proc/sys/kernel/osrelease", ""),
        ),
        ("cpu", flexhil_rt::proc_value("/proc/cpuinfo", "model name")),
        (
            "cpus",
            std::thread::available_parallelism()
                .map(|n| n.get().to_string())
                .unwrap_or_default(),
        ),
    ];
    if mode == "hil" {
        pairs.push(("driver_rt", asked(&h.plant_rt)));
        pairs.push(("controller_rt", asked(&h.controller_rt)));
    }
    pairs.extend([
        (
            "clocks",
            "log_time and publish_time: the message's own stamp (t_mono_ns, a command's t_send_ns) on CLOCK_REALTIME, ns (PlotJuggler reads publish_time, Foxglove log_time); inside every message its stamps on CLOCK_MONOTONIC, ns"
                .to_string(),
        ),
        ("realtime_minus_monotonic_ns", wall_offset.to_string()),
    ]);
    rec.metadata("flexhil", &pairs)?;
    let s = scenario;
    let d = &h.deadline;
    rec.metadata(
        "scenario",
        &[
            ("control_period_s", s.timing.control_period_s.to_string()),
            ("controller", spelled(&s.controller.kind)),
            ("contact", spelled(&s.contact.model)),
            ("force_model", spelled(&s.contact.force_model)),
            ("modes", s.plant.modes.to_string()),
            ("activation_ticks", h.activation_ticks.to_string()),
            (
                "deadline",
                format!(
                    "a late command: the last good one held {} ticks, then {}",
                    d.hold_ticks,
                    spelled(&d.safe_action)
                ),
            ),
        ],
    )?;
    let toml = s.to_toml();
    rec.attach(
        "config.toml",
        "application/toml",
        flexhil_rt::now_ns().saturating_add(wall_offset),
        toml.as_bytes(),
    )?;
    Ok(())
}

/// An event as the recording holds it: the sample, and the names of its source and kind, so
/// that a viewer (Foxglove, PlotJuggler) shows `SafeAction`, not `4`.
#[derive(Serialize, schemars::JsonSchema)]
pub struct RecordedEvent {
    /// The sample.
    #[serde(flatten)]
    pub event: EventSample,
    /// The name of `source` (`Plant`, `Controller`, …).
    pub source_name: &'static str,
    /// The name of `kind` (`Ready`, `SafeAction`, …).
    pub kind_name: &'static str,
}

impl RecordedEvent {
    /// The event with its names (`Unknown` for a code no process of this version sends).
    pub fn of(event: EventSample) -> Self {
        let name = |rows: &[(u32, &'static str, &'static str)], c: u32| {
            rows.iter()
                .find(|r| r.0 == c)
                .map(|r| r.1)
                .unwrap_or("Unknown")
        };
        RecordedEvent {
            source_name: name(&Source::NAMES, event.source),
            kind_name: name(&EventKind::NAMES, event.kind),
            event,
        }
    }
}

/// Record until `args.stop`; writes `<out>/run.mcap`, `recorder.json`, and `figures.json`:
/// from the ground truth when the driver published it, else from its sensor samples (a real
/// drive publishes none; the file says `measured`, and holds what the sensors gave, not zeros).
pub fn run(args: &ProcessArgs) -> Result<(RecorderReport, Option<Figures>), HilError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("."));
    let path = out.join("run.mcap");
    let mut rec = Recording::create(&path)?;
    let node = ports::node(&args.domain, "recorder")?;
    let mut sensor = stream::<SensorSample>(&node, &mut rec, service::SENSOR)?;
    let mut command = stream_recorded_as::<TorqueCommandSample, RecordedCommand>(
        &node,
        &mut rec,
        service::COMMAND,
    )?;
    let mut stamps = SampleStamps::default();
    let mut telemetry = stream::<TelemetrySample>(&node, &mut rec, service::TELEMETRY)?;
    let mut truth_s = stream::<GroundTruthSample>(&node, &mut rec, service::TRUTH)?;
    let mut event_s =
        stream_recorded_as::<EventSample, RecordedEvent>(&node, &mut rec, service::EVENTS)?;
    // the shadow plant's predictions, when the run has one
    let mut shadow_s = match args.scenario.shadow.enabled {
        true => Some(stream::<ShadowSample>(&node, &mut rec, service::SHADOW)?),
        false => None,
    };
    let mut events = Events::new(&node, Source::Recorder)?;
    // log_time on the wall clock (Foxglove, PlotJuggler show dates); each message keeps its
    // CLOCK_MONOTONIC stamp inside
    let wall_offset = wall_clock_offset_ns();
    describe(
        &mut rec,
        &args.scenario,
        &args.domain,
        "hil",
        wall_offset,
        args.no_rt,
    )?;
    let mut metrics = Metrics::new(&args.scenario);
    let mut peers = Peers::new(args.hearing);
    // a real drive publishes no ground truth: its verdict comes from its sensor samples
    let mut measured = Metrics::new(&args.scenario);
    let flush_every = Duration::from_millis(args.scenario.hil.recorder_flush_ms);
    let mut last_flush = Instant::now();
    let mut flushes = 0;
    let mut rec = Some(rec);
    let mut stopped_recording = None;
    let t_start = Instant::now();
    for &errno in &args.rt_refused_errno {
        events.emit(EventKind::RtRefused, errno, 0.0);
    }
    events.emit(EventKind::Ready, 0, 0.0);
    let t_end = args
        .duration_s
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    loop {
        let stopping =
            args.stop.load(Ordering::Relaxed) || t_end.is_some_and(|e| Instant::now() >= e);
        sensor.drain(
            &mut rec,
            &mut peers,
            wall_offset,
            |s| (s.seq, s.t_mono_ns),
            |s| {
                stamps.see(s);
                if s.drive_state == flexhil_wire::DriveState::Active as u32 {
                    measured.add_measured(
                        s.t_s,
                        s.theta_rad,
                        s.tip_deflection_m,
                        s.tip_force_axial_n,
                        s.tip_force_transverse_n,
                    )
                }
            },
        )?;
        command.drain_as(
            &mut rec,
            &mut peers,
            wall_offset,
            |s| (s.seq, s.t_send_ns),
            |_| {},
            |c| stamps.command(c),
        )?;
        telemetry.drain(
            &mut rec,
            &mut peers,
            wall_offset,
            |s| (s.seq, s.t_mono_ns),
            |_| {},
        )?;
        truth_s.drain(
            &mut rec,
            &mut peers,
            wall_offset,
            |s| (s.seq, s.t_mono_ns),
            |t| metrics.add(&flexhil_emulator::truth_of(t)),
        )?;
        if let Some(sh) = &mut shadow_s {
            sh.drain(
                &mut rec,
                &mut peers,
                wall_offset,
                |s| (s.seq, s.t_mono_ns),
                |_| {},
            )?;
        }
        // events come from several publishers: no single sequence to check
        while let Ok(Some(e)) = event_s.sub.receive() {
            // an operator's request (`flexhil fault`) is part of the run's story, whoever sent it
            if !peers.hears(e.origin().value()) && !e.is_request() {
                event_s.count.outside_run += 1;
                continue;
            }
            match rec.as_mut() {
                Some(r) => {
                    event_s.count.received += 1;
                    let t = e.t_mono_ns.saturating_add(wall_offset);
                    r.write_stamped(event_s.ch, t, t, &RecordedEvent::of(*e))?;
                }
                None => event_s.count.not_recorded += 1,
            }
        }
        if last_flush.elapsed() >= flush_every {
            // a nearly full disk: finish the file while it can be finished, keep the room the
            // reports need, and count the rest of the run instead of recording it
            let free = flexhil_rt::free_bytes(&out);
            match rec.take() {
                Some(r) if free.is_some_and(|f| f < RESERVE_BYTES) => {
                    r.finish()?;
                    stopped_recording = Some(format!(
                        "the run folder's file system had {} KiB left at {:.1} s (below the {} KiB \
                         kept for the reports): the recording was finished there",
                        free.unwrap_or(0) / 1024,
                        t_start.elapsed().as_secs_f64(),
                        RESERVE_BYTES / 1024
                    ));
                }
                Some(mut r) => {
                    r.flush()?;
                    flushes += 1;
                    rec = Some(r);
                }
                None => {}
            }
            last_flush = Instant::now();
        }
        if stopping {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    events.emit(EventKind::Stopping, 0, 0.0);
    if let Some(r) = rec {
        r.finish()?;
    }
    // a real drive publishes no ground truth: its figures (and the verdict) are the sensors'
    let figures = if truth_s.count.received > 0 {
        metrics.figures()
    } else {
        measured.figures()
    };
    let mut streams = vec![
        sensor.count,
        command.count,
        telemetry.count,
        truth_s.count,
        event_s.count,
    ];
    streams.extend(shadow_s.map(|s| s.count));
    let report = RecorderReport {
        total_gaps: streams.iter().map(|s| s.gaps).sum(),
        streams,
        flushes,
        stopped_recording,
    };
    write_json(&args.out, "recorder.json", &report)?;
    write_json(&args.out, "figures.json", &figures)?;
    Ok((report, Some(figures)))
}
