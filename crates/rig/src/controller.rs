//! The controller process (`bins/controller`, started by [`process`]): answers the newest
//! sensor sample with a torque command and publishes its telemetry. The same [`flexhil_control::AnyController`] as the offline
//! simulator; nothing here knows whether the other side is the emulator or a real driver.
//!
//! How it waits (`[hil.controller_wait]`): by default it wakes on the plant's doorbell event
//! through a wait set, the listener attached as a *deadline* — when no sample arrives for
//! `hil.watchdog_ms`, the wait set reports a missed deadline and the watchdog publishes
//! `PlantSilent`. With `mode = "spin"` it sleeps until [`spin_from_ns`] and then polls the
//! subscriber; its watchdog then runs on the clock.
//!
//! Its weights checkpoints, for a restarted controller: [`checkpoint`]. What every process
//! shares (its start, its ports, its errors): `crate::process`.
#![deny(missing_docs)]

pub mod checkpoint;

use crate::process::cli::{ProcessCli, Role};
use crate::process::ports::{self, Events};
use crate::process::{ipc_err, write_json, ExitCoded, LoopError, ProcessArgs, ProcessError};
use flexhil_assembly::telemetry_sample;
use flexhil_control::{AnyController, Controller};
use flexhil_core::signals::Measurement;
use flexhil_rt::timing::{Series, TimingReport};
use flexhil_scenario::config::WaitMode;
use flexhil_wire::peers::Peers;
use flexhil_wire::{
    service, EventKind, EventSample, ParameterSample, SensorSample, Source, TelemetrySample,
    TorqueCommandSample, WIRE_VERSION,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// One controller step on a sample: the command and the telemetry. No allocation.
#[inline]
pub fn answer(
    c: &mut AnyController,
    s: &SensorSample,
    seq: u64,
    t_recv_ns: u64,
) -> (TorqueCommandSample, TelemetrySample) {
    let cmd = c.step(&Measurement::from(s));
    let t_send = flexhil_rt::now_ns();
    let command = TorqueCommandSample {
        version: WIRE_VERSION,
        status: 0,
        seq,
        answers_seq: s.seq,
        t_recv_ns,
        t_send_ns: t_send,
        tau_n_m: cmd.tau_n_m,
    };
    let tel = telemetry_sample(
        &c.telemetry(),
        seq,
        s.seq,
        t_send,
        t_send.saturating_sub(t_recv_ns),
    );
    (command, tel)
}

/// The live parameter changes (`flexhil/parameters`, from the run's live view), taken at a
/// tick boundary: every change waiting is applied before the controller answers the sample it
/// just took, and told as a `ParameterSet` event stamped with that sample's stamp (so that
/// `flexhil replay` applies it before the same sample). Only the run's own processes are
/// heard (the live view is the one that publishes here); an outsider's samples, another
/// version's and those the law refuses are counted. No allocation of ours (an event's loan
/// is iceoryx2's one box per sample).
pub struct ParameterIntake {
    sub: Subscriber<ipc::Service, ParameterSample, ()>,
    peers: Peers,
    /// Changes applied.
    pub applied: u64,
    /// Changes the law refused (a code it has not, a non-finite value): `ParameterRefused`.
    pub refused: u64,
    /// Samples of processes the run did not start, dropped.
    pub outside: u64,
    /// Samples of another wire version, dropped.
    pub mismatches: u64,
}

impl ParameterIntake {
    /// Subscribe on `node`, hearing as `hearing` says.
    pub fn open(
        node: &Node<ipc::Service>,
        hearing: flexhil_wire::peers::Hearing,
    ) -> Result<Self, LoopError> {
        Ok(ParameterIntake {
            sub: ports::subscriber::<ParameterSample>(node, service::PARAMETERS, 16)?,
            peers: Peers::new(hearing),
            applied: 0,
            refused: 0,
            outside: 0,
            mismatches: 0,
        })
    }

    /// Apply every change waiting to `c`, each told on `events` stamped `stamp_ns` (the
    /// sensor sample about to be answered); the changes applied.
    #[inline]
    pub fn apply(&mut self, c: &mut AnyController, events: &mut Events, stamp_ns: u64) -> u32 {
        let mut n = 0;
        while let Ok(Some(x)) = self.sub.receive() {
            if !self.peers.hears(x.origin().value()) {
                self.outside += 1;
                continue;
            }
            if x.version != WIRE_VERSION {
                self.mismatches += 1;
                continue;
            }
            let kind = if c.set_parameter(x.parameter, x.value) {
                self.applied += 1;
                n += 1;
                EventKind::ParameterSet
            } else {
                self.refused += 1;
                EventKind::ParameterRefused
            };
            events.emit_at(kind, x.parameter, x.value, stamp_ns);
        }
        n
    }
}

/// The ports a tick uses: the sensor samples and parameter changes in; commands, telemetry
/// and events out.
struct TickPorts {
    sensor: Subscriber<ipc::Service, SensorSample, ()>,
    parameters: ParameterIntake,
    command: Publisher<ipc::Service, TorqueCommandSample, ()>,
    telemetry: Publisher<ipc::Service, TelemetrySample, ()>,
    events: Events,
}

/// The controller process's ports: what a tick uses, the driver's doorbell, and the other
/// processes' events.
struct Ports {
    tick: TickPorts,
    /// The driver's doorbell: rung with every sensor sample.
    listener: Listener<ipc::Service>,
    /// Silence before the driver's first sample or after it said it stops is no fault.
    peer_events: Subscriber<ipc::Service, EventSample, ()>,
    /// Kept last: the ports above live on it.
    _node: Node<ipc::Service>,
}

impl Ports {
    /// Open every port of the controller in `args.domain`.
    fn open(args: &ProcessArgs) -> Result<Self, LoopError> {
        let node = ports::node(&args.domain, "controller")?;
        let ports = Ports {
            tick: TickPorts {
                sensor: ports::subscriber::<SensorSample>(&node, service::SENSOR, 16)?,
                parameters: ParameterIntake::open(&node, args.hearing)?,
                command: ports::publisher::<TorqueCommandSample>(&node, service::COMMAND)?,
                telemetry: ports::publisher::<TelemetrySample>(&node, service::TELEMETRY)?,
                events: Events::new(&node, Source::Controller)?,
            },
            listener: ports::listener(&node, service::SENSOR_READY)?,
            peer_events: ports::subscriber::<EventSample>(&node, service::EVENTS, 64)?,
            _node: node,
        };
        // its own shared memory resident before the loop; a peer's mapped later is locked
        // page by page as it is read (flexhil_rt::lock_mapped_memory)
        flexhil_rt::lock_mapped_memory();
        Ok(ports)
    }
}

/// The weights checkpoints of the RNN law: copied out of the loop lock-free into a mailbox,
/// written by a background thread every `hil.restart.checkpoint_ms` (none without networks,
/// an output folder or a period).
struct Checkpoints {
    mailbox: Arc<crate::controller::checkpoint::Mailbox>,
    stop: Arc<AtomicBool>,
    writer: Option<std::thread::JoinHandle<u64>>,
    /// Checkpoint every this many steps.
    every_ticks: u64,
}

impl Checkpoints {
    /// Start the writer if the run keeps checkpoints of `controller`'s networks.
    fn start(args: &ProcessArgs, controller: &AnyController) -> Self {
        let r = &args.scenario.hil.restart;
        let period_s = args.scenario.timing.control_period_s;
        let mailbox = Arc::new(crate::controller::checkpoint::Mailbox::default());
        let stop = Arc::new(AtomicBool::new(false));
        let writer = match (&args.out, controller) {
            (Some(dir), AnyController::Hybrid(h))
                if h.networks().is_some() && r.checkpoint_ms > 0 =>
            {
                Some(crate::controller::checkpoint::spawn_writer(
                    mailbox.clone(),
                    dir.clone(),
                    Duration::from_millis(r.checkpoint_ms),
                    stop.clone(),
                ))
            }
            _ => None,
        };
        Checkpoints {
            mailbox,
            stop,
            writer,
            every_ticks: (r.checkpoint_ms as f64 * 1e-3 / period_s).round().max(1.0) as u64,
        }
    }

    /// Hand the final weights to the writer, stop it; the checkpoints it wrote.
    fn finish(self, controller: &AnyController) -> u64 {
        if let AnyController::Hybrid(h) = controller {
            if let (Some(n), true) = (h.networks(), self.writer.is_some()) {
                self.mailbox.put(n);
            }
        }
        self.stop.store(true, Ordering::Relaxed);
        self.writer.map(|w| w.join().unwrap_or(0)).unwrap_or(0)
    }
}

/// Save the weights the run starts from (`weights.initial.json`: `flexhil replay` starts
/// there; a restarted controller keeps the first one's).
fn save_initial_weights(args: &ProcessArgs, controller: &AnyController) -> Result<(), LoopError> {
    if let (Some(dir), AnyController::Hybrid(h)) = (&args.out, controller) {
        let path = dir.join(flexhil_rt::run_files::WEIGHTS_INITIAL);
        if h.networks().is_some() && !path.exists() {
            flexhil_control::weights::save(controller, &path).map_err(|e| LoopError::Io {
                path,
                source: std::io::Error::other(e.to_string()),
            })?;
        }
    }
    Ok(())
}

/// Save the weights the run ended with (`weights.json`). Diverged (or non-finite) weights
/// are refused on purpose: a result of the run, said, not a failure of the process.
fn save_final_weights(args: &ProcessArgs, controller: &AnyController) -> Result<(), LoopError> {
    let has_networks = matches!(controller, AnyController::Hybrid(h) if h.networks().is_some());
    let (Some(dir), true) = (&args.out, has_networks) else {
        return Ok(());
    };
    let path = dir.join(flexhil_rt::run_files::WEIGHTS);
    match flexhil_control::weights::save(controller, &path) {
        Ok(()) => Ok(()),
        Err(flexhil_control::weights::WeightsFileError::Mismatch { source, .. }) => {
            flexhil_rt::errln!("controller: warning: weights.json not saved: {source}");
            Ok(())
        }
        Err(e) => Err(LoopError::Io {
            path,
            source: std::io::Error::other(e.to_string()),
        }),
    }
}

/// The watchdog: whether a driver is live (its samples come and it has not said it stops),
/// and how often it fell silent for `hil.watchdog_ms` while live (`PlantSilent` each time).
struct Watchdog {
    timeout: Duration,
    driver_live: bool,
    silent: u64,
    /// The driver's `Stopping` counts only from a process of the run.
    peers: Peers,
}

impl Watchdog {
    /// The driver fell silent: told as `PlantSilent` (only while it is live).
    fn fired(&mut self, events: &mut Events) {
        if self.driver_live {
            self.silent += 1;
            events.emit(EventKind::PlantSilent, 0, self.timeout.as_millis() as f64);
        }
    }
}

/// Answer every sample as its doorbell rings, through a wait set. The listener is attached
/// with a deadline of two periods (at most the watchdog), and on each missed deadline the
/// subscriber is read anyway: iceoryx2's doorbell can lose a wake-up when a notifier is
/// preempted between its datagram and its state update (the listener's shared state then
/// reads "notified" with an empty socket, and no later ring sends a datagram), which a
/// notifier at normal priority, an outsider or an overloaded host, makes likely. A sample
/// found that way is answered and counted (`answered_after_lost_doorbell`), and the listener's
/// `try_wait` resets the state; only silence for `hil.watchdog_ms` fires the watchdog.
fn event_loop(
    a: &mut Answerer,
    p: &mut Ports,
    w: &mut Watchdog,
    running: impl Fn() -> bool,
    period_ns: u64,
) -> Result<(), LoopError> {
    let waitset = ports::waitset()?;
    let check = doorbell_check(period_ns, w.timeout);
    let guard = waitset
        .attach_deadline(&p.listener, check)
        .map_err(ipc_err("attaching the doorbell's deadline"))?;
    let watchdog_ns = w.timeout.as_nanos() as u64;
    let mut last_heard = flexhil_rt::now_ns();
    let mut result = Ok(());
    while running() {
        let r = waitset.wait_and_process_once(|id| {
            let rang = id.has_event_from(&guard);
            if !rang && !id.has_missed_deadline(&guard) {
                return CallbackProgression::Continue;
            }
            let _ = p.listener.try_wait(|_| {});
            match a.answer_newest(&mut p.tick) {
                Err(e) => {
                    result = Err(e);
                    return CallbackProgression::Stop;
                }
                Ok(Some(_)) => {
                    if rang {
                        a.counts.after_doorbell += 1;
                    } else {
                        a.counts.after_lost_doorbell += 1;
                    }
                    w.driver_live = true;
                    last_heard = flexhil_rt::now_ns();
                }
                Ok(None) => {
                    let now = flexhil_rt::now_ns();
                    if now.saturating_sub(last_heard) >= watchdog_ns {
                        w.fired(&mut p.tick.events);
                        last_heard = now;
                    }
                }
            }
            // after the command went out: a driver's samples vanish with it, so its
            // `Stopping` is read while it is still there
            if driver_stopping(&p.peer_events, &mut w.peers) {
                w.driver_live = false;
            }
            CallbackProgression::Continue
        });
        r.map_err(ipc_err("waiting on the wait set"))?;
        if result.is_err() {
            break;
        }
    }
    result
}

/// How long the event-mode controller waits on the doorbell before it reads the subscriber
/// anyway: two periods (a lost wake-up then costs at most two ticks, inside the drive's
/// `hold_ticks` of 3 by default), never longer than the watchdog and never under 100 µs.
pub fn doorbell_check(period_ns: u64, watchdog: Duration) -> Duration {
    Duration::from_nanos(period_ns.saturating_mul(2).max(100_000)).min(watchdog)
}

/// Poll the subscriber from `spin_window_us` before each sample is due; the watchdog by the
/// clock; gentle polling while no driver answers.
fn spin_loop(
    a: &mut Answerer,
    p: &mut Ports,
    w: &mut Watchdog,
    running: impl Fn() -> bool,
    s: &flexhil_scenario::config::Scenario,
) -> Result<(), LoopError> {
    let period_ns = period_ns(s);
    let window_ns = s.hil.controller_wait.spin_window_us.saturating_mul(1000);
    let watchdog_ns = w.timeout.as_nanos() as u64;
    let mut last_heard = flexhil_rt::now_ns();
    while running() {
        if let Some(stamp_ns) = a.answer_newest(&mut p.tick)? {
            a.counts.by_polling += 1;
            // the doorbell's events are not waited on: consumed once a tick (a syscall; the
            // polling itself reads shared memory only)
            let _ = p.listener.try_wait(|_| {});
            w.driver_live = !driver_stopping(&p.peer_events, &mut w.peers);
            last_heard = flexhil_rt::now_ns();
            if window_ns < period_ns {
                flexhil_rt::sleep_until_ns(spin_from_ns(
                    stamp_ns, last_heard, period_ns, window_ns,
                ));
            }
            continue;
        }
        if driver_stopping(&p.peer_events, &mut w.peers) {
            w.driver_live = false;
        }
        let now = flexhil_rt::now_ns();
        let quiet_ns = now.saturating_sub(last_heard);
        if quiet_ns >= watchdog_ns {
            w.fired(&mut p.tick.events);
            last_heard = now;
        }
        // no driver to answer (none yet, stopped, or silent for two periods): poll gently
        // instead of holding a core at SCHED_FIFO for nothing
        match spin_backoff_ns(w.driver_live, quiet_ns, period_ns) {
            0 => std::hint::spin_loop(),
            ns => flexhil_rt::sleep_until_ns(now.saturating_add(ns)),
        }
    }
    Ok(())
}

/// The control period, ns: a command later than a period after its sample misses the
/// drive's deadline.
fn period_ns(s: &flexhil_scenario::config::Scenario) -> u64 {
    flexhil_rt::period_ns(s.timing.control_period_s)
}

/// Run the controller until `args.stop`; returns its timing report (also written to
/// `<out>/timing-controller.json`).
pub fn run(args: &ProcessArgs, mut controller: AnyController) -> Result<TimingReport, LoopError> {
    let s = &args.scenario;
    let mut p = Ports::open(args)?;
    let checkpoints = Checkpoints::start(args, &controller);
    save_initial_weights(args, &controller)?;
    let mut w = Watchdog {
        timeout: Duration::from_millis(s.hil.watchdog_ms),
        driver_live: false,
        silent: 0,
        peers: Peers::new(args.hearing),
    };
    let every = checkpoints
        .writer
        .is_some()
        .then_some(checkpoints.every_ticks);
    let mut a = Answerer::new(&mut controller, args, &checkpoints.mailbox, every);
    for &errno in &args.rt_refused_errno {
        p.tick.events.emit(EventKind::RtRefused, errno, 0.0);
    }
    p.tick.events.emit(EventKind::Ready, 0, 0.0);
    let t_end = args
        .duration_s
        .map(|d| std::time::Instant::now() + Duration::from_secs_f64(d));
    let running = || {
        !args.stop.load(Ordering::Relaxed) && t_end.is_none_or(|e| std::time::Instant::now() < e)
    };
    let result = match s.hil.controller_wait.effective(s.timing.control_period_s) {
        WaitMode::Spin => spin_loop(&mut a, &mut p, &mut w, running, s),
        _ => event_loop(&mut a, &mut p, &mut w, running, period_ns(s)),
    };
    let counts = a.counts();
    let checkpoints = checkpoints.finish(&controller);
    result?;
    p.tick.events.emit(EventKind::Stopping, 0, 0.0);
    let mut report = counts.report(&w, checkpoints, p.tick.events.failures());
    let pi = &p.tick.parameters;
    report.counters.extend([
        ("parameters_applied".into(), pi.applied),
        ("parameters_refused".into(), pi.refused),
        ("parameters_outside_run".into(), pi.outside),
        ("parameter_version_mismatches".into(), pi.mismatches),
    ]);
    write_json(&args.out, flexhil_rt::run_files::TIMING_CONTROLLER, &report)?;
    save_final_weights(args, &controller)?;
    Ok(report)
}

/// When a spinning controller starts polling again after answering the sample stamped
/// `stamp_ns` at `now_ns`: `window_ns` before the next one is due, but never later than a period
/// from now — a driver's stamp from another clock (or garbage) must not put the controller to
/// sleep beyond its watchdog and its stop flag.
pub fn spin_from_ns(stamp_ns: u64, now_ns: u64, period_ns: u64, window_ns: u64) -> u64 {
    let due = stamp_ns.saturating_add(period_ns);
    due.saturating_sub(window_ns)
        .min(now_ns.saturating_add(period_ns))
}

/// How long a spinning controller sleeps between polls while no sample comes: 0 (spin)
/// while the driver is live and was heard within two periods; a fifth of a period once it
/// has been silent longer (a stalled or lost driver: the next sample is answered at most that
/// late); a whole period while no driver is live (none yet, or it said it stops).
pub fn spin_backoff_ns(driver_live: bool, quiet_ns: u64, period_ns: u64) -> u64 {
    if !driver_live {
        period_ns
    } else if quiet_ns > 2 * period_ns {
        period_ns / 5
    } else {
        0
    }
}

/// Whether the driver said it stops (its `Stopping` event, from a process of the run):
/// silence after it is no fault.
fn driver_stopping(
    peer_events: &Subscriber<ipc::Service, EventSample, ()>,
    peers: &mut Peers,
) -> bool {
    let mut stopping = false;
    while let Ok(Some(e)) = peer_events.receive() {
        stopping |= e.source == Source::Plant as u32
            && e.kind == EventKind::Stopping as u32
            && peers.hears(e.origin().value());
    }
    stopping
}

/// What the controller counts and times over a run: its timing report's series and counters.
struct Counts {
    wake: Series,
    compute: Series,
    /// The law's step alone (the rest of `compute` is the sample's receive).
    step: Series,
    s2c: Series,
    steps: u64,
    skipped_samples: u64,
    mismatches: u64,
    last_seq: Option<u64>,
    /// Sensor samples of processes the run did not start, dropped.
    outside: u64,
    /// The pid of the last such process.
    outside_pid: u32,
    /// Receives that failed (an iceoryx2 error), telemetry sends that failed.
    receive_failures: u64,
    send_failures: u64,
    /// How each answered sample was found: after a wake-up on the driver's doorbell (event
    /// mode), or by polling the subscriber (spin mode). A spinning controller that waited on
    /// the doorbell would show here, where its latency alone may not.
    after_doorbell: u64,
    by_polling: u64,
    /// Samples found on the doorbell's deadline, not after a ring: wake-ups the doorbell lost
    /// (see `event_loop`), each at most two periods late.
    after_lost_doorbell: u64,
}

impl Counts {
    /// The timing report (`timing-controller.json`); `event_failures`: the events that could
    /// not be sent.
    fn report(self, w: &Watchdog, checkpoints: u64, event_failures: u64) -> TimingReport {
        let mut report = TimingReport::new(
            "controller",
            &[&self.wake, &self.compute, &self.step, &self.s2c],
        );
        report.ticks = self.steps;
        report.counters = vec![
            ("watchdog_fired".into(), w.silent),
            ("samples_superseded".into(), self.skipped_samples),
            ("version_mismatches".into(), self.mismatches),
            ("last_answered_seq".into(), self.last_seq.unwrap_or(0)),
            ("weights_checkpoints".into(), checkpoints),
            ("samples_outside_run".into(), self.outside),
            ("outside_publisher_pid".into(), self.outside_pid as u64),
            ("receive_failures".into(), self.receive_failures),
            ("send_failures".into(), self.send_failures + event_failures),
            ("answered_after_doorbell".into(), self.after_doorbell),
            ("answered_by_polling".into(), self.by_polling),
            (
                "answered_after_lost_doorbell".into(),
                self.after_lost_doorbell,
            ),
        ];
        report
    }
}

/// The controller's side of a tick, whichever way it waited: drain the sensor subscriber,
/// answer the newest sample, publish command and telemetry, keep the timing.
struct Answerer<'a> {
    controller: &'a mut AnyController,
    counts: Counts,
    mailbox: &'a crate::controller::checkpoint::Mailbox,
    /// Checkpoint the weights every this many steps (`None`: no checkpoint writer).
    checkpoint_ticks: Option<u64>,
    /// The binding: only the run's driver is answered.
    peers: Peers,
}

impl<'a> Answerer<'a> {
    /// An answerer of `controller`'s, its series empty.
    fn new(
        controller: &'a mut AnyController,
        args: &ProcessArgs,
        mailbox: &'a crate::controller::checkpoint::Mailbox,
        checkpoint_ticks: Option<u64>,
    ) -> Self {
        Answerer {
            controller,
            counts: Counts {
                wake: Series::new("wake_after_sample_ns"),
                compute: Series::new("compute_ns"),
                step: Series::new("step_ns"),
                s2c: Series::with_budget("sensor_to_command_ns", period_ns(&args.scenario)),
                steps: 0,
                skipped_samples: 0,
                mismatches: 0,
                last_seq: None,
                outside: 0,
                outside_pid: 0,
                receive_failures: 0,
                send_failures: 0,
                after_doorbell: 0,
                by_polling: 0,
                after_lost_doorbell: 0,
            },
            mailbox,
            checkpoint_ticks,
            peers: Peers::new(args.hearing),
        }
    }

    /// What was counted (the answerer's hold on the controller ends here).
    fn counts(self) -> Counts {
        Counts {
            outside_pid: self.peers.last_outsider_pid(),
            ..self.counts
        }
    }

    /// Answer the newest sample waiting (older ones are already late); its stamp, or `None`
    /// if none was waiting. No allocation.
    #[inline]
    fn answer_newest(&mut self, p: &mut TickPorts) -> Result<Option<u64>, LoopError> {
        let t_recv = flexhil_rt::now_ns();
        let Some(sample) = self.newest(p) else {
            return Ok(None);
        };
        // a tick boundary: the changes that came since the last answer apply from this sample
        p.parameters
            .apply(self.controller, &mut p.events, sample.t_mono_ns);
        let c = &mut self.counts;
        c.wake.record(t_recv.saturating_sub(sample.t_mono_ns));
        let t_step = flexhil_rt::now_ns();
        let (cmd, tel) = answer(self.controller, &sample, c.steps, t_recv);
        // `answer` stamps the command right after the step
        c.step.record(cmd.t_send_ns.saturating_sub(t_step));
        ports::send(&p.command, cmd)?;
        if ports::send(&p.telemetry, tel).is_err() {
            c.send_failures += 1;
        }
        c.compute.record(tel.compute_ns);
        c.s2c.record(cmd.t_send_ns.saturating_sub(sample.t_mono_ns));
        c.last_seq = Some(sample.seq);
        c.steps += 1;
        self.checkpoint();
        Ok(Some(sample.t_mono_ns))
    }

    /// Drain the sensor subscriber: the newest sample of the run's driver in this wire
    /// version; the others counted (superseded, outside the run, another version).
    #[inline]
    fn newest(&mut self, p: &mut TickPorts) -> Option<SensorSample> {
        let c = &mut self.counts;
        let mut newest: Option<SensorSample> = None;
        loop {
            let x = match p.sensor.receive() {
                Ok(Some(x)) => x,
                Ok(None) => break,
                Err(_) => {
                    c.receive_failures += 1;
                    break;
                }
            };
            // a second sensor publisher (fakes, NaN, 1e200) is never answered
            if !self.peers.hears(x.origin().value()) {
                c.outside += 1;
                continue;
            }
            if x.version != WIRE_VERSION {
                c.mismatches += 1;
                p.events
                    .emit(EventKind::VersionMismatch, 0, x.version as f64);
                continue;
            }
            if newest.is_some() {
                c.skipped_samples += 1;
            }
            newest = Some(*x);
        }
        newest
    }

    /// Every `checkpoint_ticks` steps: copy the weights into the checkpoint mailbox
    /// (lock-free, no allocation).
    #[inline]
    fn checkpoint(&mut self) {
        if let (Some(every), AnyController::Hybrid(h)) = (self.checkpoint_ticks, &*self.controller)
        {
            if self.counts.steps.is_multiple_of(every) {
                if let Some(n) = h.networks() {
                    self.mailbox.put(n);
                }
            }
        }
    }
}

/// The controller process's controller (`bins/controller` builds it here): see
/// [`flexhil_assembly::process_controller`].
pub use flexhil_assembly::{process_controller as build, BuildError};

/// Why the controller process failed.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The controller could not be built (exit code 2: its scenario or weights).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Its loop failed (exit code 1).
    #[error(transparent)]
    Run(#[from] LoopError),
}

impl ExitCoded for ControllerError {
    fn exit_code(&self) -> u8 {
        match self {
            ControllerError::Build(_) => 2,
            ControllerError::Run(_) => 1,
        }
    }
}

/// The `controller` process: the scenario's law (from `weights` if given) answering every
/// sensor sample of the domain; its steps.
pub fn process(
    cli: &ProcessCli,
    weights: Option<&std::path::Path>,
) -> Result<u64, ProcessError<ControllerError>> {
    crate::process::run(cli, Role::Controller, |args| {
        let c = build(&args.scenario, weights)?;
        Ok(run(args, c)?.ticks)
    })
}
