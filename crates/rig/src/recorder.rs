//! The recorder: subscribes to every channel with deep buffers (it is never in the real-time
//! path: it polls every 10 ms), counts lost samples (sequence gaps), writes `run.mcap`, and at
//! the end `recorder.json` (counts, gaps) and `figures.json` (the paper's figures from the
//! ground truth, as `flexhil sim` computes them; none for a driver that publishes no ground
//! truth, as a real drive does not). `bins/recorder` starts it with [`crate::process::run`];
//! what every process shares (its start, its ports, its errors): `crate::process`.
#![deny(missing_docs)]

use crate::process::ports::{self, qos::MAX_BUFFER, Events};
use crate::process::{write_json, LoopError, ProcessArgs};
use flexhil_runfolder::attribution::channel::{self as miss_channel, MissLog, RecordedMiss};
pub use flexhil_runfolder::drive_timing::{self, DriveTimingReport};
pub use flexhil_runfolder::recorder_report::{RecorderReport, StreamCount};
use flexhil_runfolder::recording::about::{describe, wall_clock_offset_ns};
use flexhil_runfolder::recording::channels::{self, RecordedEvent, SampleStamps};
use flexhil_runfolder::recording::{Channel, Recording};
use flexhil_scenario::figures::state::Reading;
use flexhil_scenario::figures::{Figures, Gate, Metrics, StateJudge};
use flexhil_scenario::model_wire::truth_of;
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::peers::Peers;
use flexhil_wire::{
    EventKind, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample, Source,
    TelemetrySample, TorqueCommandSample,
};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::time::{Duration, Instant};

/// The last sequence number of each publisher of a stream: gaps are counted per publisher,
/// so a second publisher's numbering is not mistaken for lost samples.
#[derive(Default)]
struct PerPublisher {
    last: Vec<(UniquePublisherId, u64)>,
}

/// Count a sample `seq` of publisher `from` on a stream.
fn see(count: &mut StreamCount, from: UniquePublisherId, seq: u64, per: &mut PerPublisher) {
    match per.last.iter_mut().find(|(p, _)| *p == from) {
        Some((_, last)) => {
            if seq > *last + 1 {
                count.gaps += seq - *last - 1;
            }
            *last = seq;
        }
        None => {
            per.last.push((from, seq));
            count.publishers += 1;
        }
    }
    if count.first_seq.is_none() {
        count.first_seq = Some(seq);
    }
    count.last_seq = Some(seq);
    count.received += 1;
}

/// Room kept free on the run folder's file system for the reports every process writes at
/// the end (timing reports of ~0.3 MB, weights, the recorder's own report): below it the
/// recorder finishes its file and records no more.
pub const RESERVE_BYTES: u64 = 1 << 20;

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
    ) -> Result<(), LoopError> {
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
    ) -> Result<(), LoopError> {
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
            see(
                &mut self.count,
                s.header().publisher_id(),
                seq,
                &mut self.per,
            );
            // log_time and publish_time both the publisher's stamp on the wall clock, not the
            // recorder's 10 ms poll: a viewer's timeline shows the samples 1 ms apart
            let t = t_ns.saturating_add(wall_offset_ns);
            rec.write_stamped(self.ch, t, t, &wrap(&s))?;
        }
        Ok(())
    }
}

/// `kind`'s stream: its subscription and its channel in `rec`, as the table's row says.
/// The live parameter changes the controller applied (`ParameterSet`: the stamp of the first
/// sensor sample it answered with the change, the parameter, the value), and how many of them
/// each set of figures (0 the ground truth's, 1 the measured) has taken.
#[derive(Default)]
struct LiveChanges {
    list: Vec<(u64, u32, f64)>,
    taken: [usize; 2],
}

impl LiveChanges {
    /// Give figures `which` every change that acts on the sample stamped `t_mono_ns`: those
    /// applied at an earlier sample (the command answering it drove the interval up to this
    /// one).
    fn catch_up(&mut self, m: &mut Metrics, which: usize, t_mono_ns: u64) {
        while let Some(&(at, code, value)) = self.list.get(self.taken[which]) {
            if at >= t_mono_ns {
                break;
            }
            m.set_parameter(code, value);
            self.taken[which] += 1;
        }
    }
}

fn stream<T>(
    node: &Node<ipc::Service>,
    rec: &mut Recording,
    kind: ChannelKind,
) -> Result<Stream<T>, LoopError>
where
    T: std::fmt::Debug + ZeroCopySend + flexhil_wire::WireSample + Copy + Serialize + 'static,
{
    let topic = kind.topic();
    Ok(Stream {
        sub: ports::subscriber::<T>(node, topic, MAX_BUFFER)?,
        ch: channels::open(rec, kind)?,
        count: StreamCount {
            topic: topic.to_string(),
            ..StreamCount::default()
        },
        per: PerPublisher::default(),
    })
}

/// The recorder's subscriptions, one per channel of the table the run carries (`None`: a
/// channel the run does not carry, the shadow's without a shadow plant).
#[derive(Default)]
struct Streams {
    sensor: Option<Stream<SensorSample>>,
    command: Option<Stream<TorqueCommandSample>>,
    telemetry: Option<Stream<TelemetrySample>>,
    truth: Option<Stream<GroundTruthSample>>,
    events: Option<Stream<EventSample>>,
    shadow: Option<Stream<ShadowSample>>,
    parameters: Option<Stream<ParameterSample>>,
}

impl Streams {
    /// Subscribe to every channel of the table the run carries, each with its channel in
    /// `rec`.
    fn open(
        node: &Node<ipc::Service>,
        rec: &mut Recording,
        s: &flexhil_scenario::config::Scenario,
    ) -> Result<Self, LoopError> {
        let mut st = Streams::default();
        for row in flexhil_wire::channels::of_run(true, s.shadow.enabled) {
            let k = row.kind;
            match k {
                ChannelKind::Sensor => st.sensor = Some(stream(node, rec, k)?),
                ChannelKind::Command => st.command = Some(stream(node, rec, k)?),
                ChannelKind::Telemetry => st.telemetry = Some(stream(node, rec, k)?),
                ChannelKind::Truth => st.truth = Some(stream(node, rec, k)?),
                ChannelKind::Events => st.events = Some(stream(node, rec, k)?),
                ChannelKind::Shadow => st.shadow = Some(stream(node, rec, k)?),
                ChannelKind::Parameters => st.parameters = Some(stream(node, rec, k)?),
            }
        }
        Ok(st)
    }

    /// The counts of every stream, in the table's order.
    fn counts(self) -> Vec<StreamCount> {
        let mut st = self;
        let mut counts = Vec::new();
        for row in &flexhil_wire::channels::CHANNELS {
            let count = match row.kind {
                ChannelKind::Sensor => st.sensor.take().map(|s| s.count),
                ChannelKind::Command => st.command.take().map(|s| s.count),
                ChannelKind::Telemetry => st.telemetry.take().map(|s| s.count),
                ChannelKind::Truth => st.truth.take().map(|s| s.count),
                ChannelKind::Events => st.events.take().map(|s| s.count),
                ChannelKind::Shadow => st.shadow.take().map(|s| s.count),
                ChannelKind::Parameters => st.parameters.take().map(|s| s.count),
            };
            counts.extend(count);
        }
        counts
    }
}

/// Everything the recorder keeps while it records.
struct Recorder {
    /// `None` once the recording stopped (the disk nearly full): the rest is only counted.
    rec: Option<Recording>,
    streams: Streams,
    /// The run folder (its file system's free room is watched).
    out: std::path::PathBuf,
    stamps: SampleStamps,
    peers: Peers,
    /// CLOCK_REALTIME − CLOCK_MONOTONIC: each message's log time on the wall clock.
    wall_offset: u64,
    /// The figures from the ground truth the driver published.
    metrics: Metrics,
    /// The figures from the sensor samples (a real drive publishes no ground truth).
    measured: Metrics,
    /// Which samples may be judged, and the state's faults.
    judge: StateJudge,
    /// Ground truth whose sensor sample has not been judged yet.
    pending_truth: Vec<GroundTruthSample>,
    /// The live parameter changes the controller applied, which the figures judge against.
    changes: LiveChanges,
    /// The drive's period, latency and the sides of its misses.
    timing: drive_timing::DriveTiming,
    /// The stamps the channel of misses is attributed from, and that channel.
    misses: (MissLog, Channel),
    flush_every: Duration,
    last_flush: Instant,
    flushes: u64,
    stopped_recording: Option<String>,
    t_start: Instant,
}

impl Recorder {
    /// Create `<out>/run.mcap`, subscribe to every channel, and describe the run in the file.
    fn open(args: &ProcessArgs, node: &Node<ipc::Service>) -> Result<Self, LoopError> {
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| std::path::PathBuf::from("."));
        let mut rec = Recording::create(&out.join(flexhil_rt::run_files::RECORDING))?;
        let streams = Streams::open(node, &mut rec, &args.scenario)?;
        let misses = rec.channel::<RecordedMiss>(miss_channel::TOPIC, miss_channel::SCHEMA)?;
        let period_ns = flexhil_rt::limits::period_ns(args.scenario.timing.control_period_s);
        // log_time on the wall clock (Foxglove, PlotJuggler show dates); each message keeps
        // its CLOCK_MONOTONIC stamp inside
        let wall_offset = wall_clock_offset_ns();
        describe(
            &mut rec,
            &args.scenario,
            &args.domain,
            "hil",
            wall_offset,
            args.no_rt,
        )?;
        Ok(Recorder {
            rec: Some(rec),
            streams,
            out,
            stamps: SampleStamps::default(),
            peers: Peers::new(args.hearing),
            wall_offset,
            metrics: Metrics::new(&args.scenario),
            measured: Metrics::new(&args.scenario),
            judge: StateJudge::of(&args.scenario),
            pending_truth: Vec::new(),
            changes: LiveChanges::default(),
            timing: drive_timing::DriveTiming::new(
                period_ns,
                args.scenario.hil.deadline.hold_ticks,
            ),
            misses: (MissLog::new(period_ns), misses),
            flush_every: Duration::from_millis(args.scenario.hil.recorder_flush_ms),
            last_flush: Instant::now(),
            flushes: 0,
            stopped_recording: None,
            t_start: Instant::now(),
        })
    }

    /// One poll: record what every stream holds, then flush the file if it is time.
    fn poll(&mut self) -> Result<(), LoopError> {
        // the events first: a live change the controller applied at sample k is told before
        // sample k + 1 exists, so the figures judge every later sample against it
        self.drain_events()?;
        self.drain_samples()?;
        if self.last_flush.elapsed() >= self.flush_every {
            self.flush_or_stop()?;
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    /// Record the sampled streams; the sensor samples time the commands and feed the
    /// measured figures, the ground truth the true ones.
    fn drain_samples(&mut self) -> Result<(), LoopError> {
        let (rec, peers, wall) = (&mut self.rec, &mut self.peers, self.wall_offset);
        let (stamps, measured) = (&mut self.stamps, &mut self.measured);
        let changes = &mut self.changes;
        let (judge, timing) = (&mut self.judge, &mut self.timing);
        let misses = &mut self.misses.0;
        let st = &mut self.streams;
        if let Some(sensor) = &mut st.sensor {
            sensor.drain(
                rec,
                peers,
                wall,
                |s| (s.seq, s.t_mono_ns),
                |s| {
                    stamps.see(s);
                    timing.sample(s);
                    misses.sample(s);
                    let gate = judge.see(&reading_of(s));
                    changes.catch_up(measured, 1, s.t_mono_ns);
                    measured.add_measured(
                        gate,
                        s.t_s,
                        s.theta_rad,
                        s.tip_deflection_m,
                        s.tip_force_axial_n,
                        s.tip_force_transverse_n,
                    )
                },
            )?;
        }
        let stamps = &self.stamps;
        if let Some(command) = &mut st.command {
            command.drain_as(
                rec,
                peers,
                wall,
                |s| (s.seq, s.t_send_ns),
                |c| {
                    timing.command(c);
                    misses.command(c)
                },
                |c| stamps.command(c),
            )?;
        }
        timing.attribute(false);
        if let Some(t) = &mut st.telemetry {
            t.drain(rec, peers, wall, |s| (s.seq, s.t_mono_ns), |_| {})?;
        }
        let pending = &mut self.pending_truth;
        if let Some(truth) = &mut st.truth {
            truth.drain(
                rec,
                peers,
                wall,
                |s| (s.seq, s.t_mono_ns),
                |t| pending.push(*t),
            )?;
        }
        if let Some(sh) = &mut st.shadow {
            sh.drain(rec, peers, wall, |s| (s.seq, s.t_mono_ns), |_| {})?;
        }
        if let Some(p) = &mut st.parameters {
            p.drain(rec, peers, wall, |s| (s.seq, s.t_mono_ns), |_| {})?;
        }
        self.judge_truth(false);
        if self.misses.0.due() {
            self.write_misses(false)?;
        }
        Ok(())
    }

    /// The misses attributed so far (`end`: all of them, with the driver's smallest wake
    /// lateness and a sentinel's gaps from the run folder, as the run's summary reads them:
    /// the driver has stopped and written its report before the recorder is asked to).
    fn write_misses(&mut self, end: bool) -> Result<(), LoopError> {
        let (min_lateness, sentinel) = match end {
            true => flexhil_runfolder::attribution::recorded::extras(&self.out),
            false => (None, None),
        };
        let (log, ch) = (&mut self.misses.0, self.misses.1);
        let found = log.take(min_lateness, sentinel, end);
        if let Some(rec) = self.rec.as_mut() {
            for m in &found {
                let t = m.t_mono_ns.saturating_add(self.wall_offset);
                rec.write_stamped(ch, t, t, m)?;
            }
        }
        Ok(())
    }

    /// The ground truth in the figures, each sample gated as its sensor sample was (one not
    /// judged yet waits for the next poll; `all`: none waits).
    fn judge_truth(&mut self, all: bool) {
        let last = self.judge.last_seq();
        let (judge, metrics) = (&self.judge, &mut self.metrics);
        let changes = &mut self.changes;
        self.pending_truth.retain(|t| match judge.gate_of(t.seq) {
            Some(g) => {
                changes.catch_up(metrics, 0, t.t_mono_ns);
                metrics.add_gated(&truth_of(t), g);
                false
            }
            None if all || last.is_some_and(|l| l >= t.seq) => {
                changes.catch_up(metrics, 0, t.t_mono_ns);
                metrics.add_gated(&truth_of(t), Gate::Unused);
                false
            }
            None => true,
        });
    }

    /// Record the events: they come from several publishers (no single sequence to check),
    /// and an operator's request (`flexhil fault`) is part of the run's story, whoever sent it.
    fn drain_events(&mut self) -> Result<(), LoopError> {
        let Some(ev) = &mut self.streams.events else {
            return Ok(());
        };
        while let Ok(Some(e)) = ev.sub.receive() {
            if !self.peers.hears(e.origin().value()) && !e.is_request() {
                ev.count.outside_run += 1;
                continue;
            }
            if e.kind == EventKind::ParameterSet as u32 && e.source == Source::Controller as u32 {
                self.changes.list.push((e.t_mono_ns, e.code, e.value));
            }
            match self.rec.as_mut() {
                Some(r) => {
                    ev.count.received += 1;
                    let t = e.t_mono_ns.saturating_add(self.wall_offset);
                    r.write_stamped(ev.ch, t, t, &RecordedEvent::of(*e))?;
                }
                None => ev.count.not_recorded += 1,
            }
        }
        Ok(())
    }

    /// Flush the file; on a nearly full disk, finish it while it can be finished, keep the
    /// room the reports need, and count the rest of the run instead of recording it.
    fn flush_or_stop(&mut self) -> Result<(), LoopError> {
        let free = flexhil_rt::free_bytes(&self.out);
        match self.rec.take() {
            Some(r) if free.is_some_and(|f| f < RESERVE_BYTES) => {
                r.finish()?;
                self.stopped_recording = Some(format!(
                    "the run folder's file system had {} KiB left at {:.1} s (below the {} KiB \
                     kept for the reports): the recording was finished there",
                    free.unwrap_or(0) / 1024,
                    self.t_start.elapsed().as_secs_f64(),
                    RESERVE_BYTES / 1024
                ));
            }
            Some(mut r) => {
                r.flush()?;
                self.flushes += 1;
                self.rec = Some(r);
            }
            None => {}
        }
        Ok(())
    }

    /// Finish the file; the report and the figures: from the ground truth when the driver
    /// published it, else (a real drive) from its sensor samples.
    fn finish(mut self) -> Result<(RecorderReport, Figures), LoopError> {
        self.judge_truth(true);
        self.write_misses(true)?;
        if let Some(r) = self.rec {
            r.finish()?;
        }
        let truth_seen = (self.streams.truth.as_ref()).is_some_and(|t| t.count.received > 0);
        let figures = if truth_seen {
            self.metrics.figures()
        } else {
            self.measured.figures()
        };
        let streams = self.streams.counts();
        let report = RecorderReport {
            total_gaps: streams.iter().map(|s| s.gaps).sum(),
            streams,
            flushes: self.flushes,
            stopped_recording: self.stopped_recording,
            state: Some(self.judge.report()),
            drive: Some(self.timing.finish()),
        };
        Ok((report, figures))
    }
}

/// A sensor sample as the judge reads it.
fn reading_of(s: &SensorSample) -> Reading {
    Reading {
        seq: s.seq,
        t_mono_ns: s.t_mono_ns,
        t_s: s.t_s,
        drive_state: s.drive_state,
        outcome: s.command,
        fault_code: s.fault_code,
        fault_detail: s.fault_detail,
        theta_rad: s.theta_rad,
        dtheta_rad_per_s: s.dtheta_rad_per_s,
        tip_deflection_m: s.tip_deflection_m,
        tip_force_n: [s.tip_force_axial_n, s.tip_force_transverse_n],
    }
}

impl Recorder {
    /// Each run of implausible samples judged since the last call, as an event (one per
    /// run, not per sample: the events service is also the driver's request channel, which a
    /// flood would overflow); `at_end`: the run under way too.
    fn tell_implausible(&mut self, events: &mut Events, at_end: bool) {
        for (t_mono_ns, channel, samples) in self.judge.take_ended(at_end) {
            events.emit_at(
                EventKind::ImplausibleSamples,
                channel,
                samples as f64,
                t_mono_ns,
            );
        }
    }
}

/// Record until `args.stop`; writes `<out>/run.mcap`, `recorder.json`, and `figures.json`:
/// from the ground truth when the driver published it, else from its sensor samples (a real
/// drive publishes none; the file says `measured`, and holds what the sensors gave, not zeros).
pub fn run(args: &ProcessArgs) -> Result<(RecorderReport, Option<Figures>), LoopError> {
    let node = ports::node(&args.domain, "recorder")?;
    let mut recorder = Recorder::open(args, &node)?;
    let mut events = Events::new(&node, Source::Recorder)?;
    let period = Duration::from_millis(10);
    crate::process::poll_until_stopped_with(args, &mut events, 0.0, period, |ev| {
        recorder.poll()?;
        recorder.tell_implausible(ev, false);
        Ok::<(), LoopError>(())
    })?;
    recorder.tell_implausible(&mut events, true);
    events.emit(EventKind::Stopping, 0, 0.0);
    let (report, figures) = recorder.finish()?;
    write_json(&args.out, flexhil_rt::run_files::RECORDER, &report)?;
    write_json(&args.out, flexhil_rt::run_files::FIGURES, &figures)?;
    Ok((report, Some(figures)))
}
