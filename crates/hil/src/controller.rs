//! The controller process: answers the newest sensor sample with a torque command and
//! publishes its telemetry. The same [`flexhil_control::AnyController`] as the offline
//! simulator; nothing here knows whether the other side is the emulator or a real driver.
//!
//! How it waits (`[hil.controller_wait]`): by default it wakes on the plant's doorbell event
//! through a wait set, the listener attached as a *deadline* — when no sample arrives for
//! `hil.watchdog_ms`, the wait set reports a missed deadline and the watchdog publishes
//! `PlantSilent`. With `mode = "spin"` it sleeps until [`spin_from_ns`] and then polls the
//! subscriber; its watchdog then runs on the clock.

use crate::ports::{self, Events};
use crate::{ipc_err, write_json, HilError, ProcessArgs};
use flexhil_config::WaitMode;
use flexhil_control::{AnyController, Controller, Telemetry};
use flexhil_signals::Measurement;
use flexhil_timing::{Series, TimingReport};
use flexhil_wire::peers::Peers;
use flexhil_wire::{
    service, EventKind, EventSample, SensorSample, Source, TelemetrySample, TorqueCommandSample,
    WIRE_VERSION,
};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The telemetry sample of a step.
#[inline]
pub fn telemetry_sample(
    t: &Telemetry,
    seq: u64,
    answers: u64,
    t_mono_ns: u64,
    compute_ns: u64,
) -> TelemetrySample {
    let a = t.learning_rate;
    TelemetrySample {
        version: WIRE_VERSION,
        reserved: 0,
        seq,
        answers_seq: answers,
        t_mono_ns,
        compute_ns,
        e_rad: t.e_rad,
        nu1d_rad: t.nu1d_rad,
        force_desired_n: t.force_desired_n,
        force_estimate_n: t.force_estimate_n,
        network_output_n_m: t.network_output_n_m,
        learning_error_n_m: t.learning_error_n_m,
        learning_rate: [a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2]],
    }
}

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

/// Run the controller until `args.stop`; returns its timing report (also written to
/// `<out>/timing-controller.json`).
pub fn run(args: &ProcessArgs, mut controller: AnyController) -> Result<TimingReport, HilError> {
    let s = &args.scenario;
    let node = ports::node(&args.domain, "controller")?;
    let sensor_sub = ports::subscriber::<SensorSample>(&node, service::SENSOR, 16)?;
    let command_pub = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND)?;
    let telemetry_pub = ports::publisher::<TelemetrySample>(&node, service::TELEMETRY)?;
    let listener = ports::listener(&node, service::SENSOR_READY)?;
    let mut events = Events::new(&node, Source::Controller)?;
    // silence before the driver's first sample or after it said it stops is no fault
    let peer_events = ports::subscriber::<EventSample>(&node, service::EVENTS, 64)?;
    let mut driver_live = false;
    let waitset = ports::waitset()?;
    let watchdog = Duration::from_millis(s.hil.watchdog_ms);
    let guard = waitset
        .attach_deadline(&listener, watchdog)
        .map_err(ipc_err("attaching the watchdog deadline"))?;

    // weights checkpoints: copied out of the loop lock-free, written by a background thread
    let checkpoint_ticks = (s.hil.restart.checkpoint_ms as f64 * 1e-3 / s.timing.control_period_s)
        .round()
        .max(1.0) as u64;
    let mailbox = Arc::new(crate::checkpoint::Mailbox::default());
    let writer_stop = Arc::new(AtomicBool::new(false));
    let writer = match (&args.out, &controller) {
        (Some(dir), AnyController::Hybrid(h))
            if h.networks().is_some() && s.hil.restart.checkpoint_ms > 0 =>
        {
            Some(crate::checkpoint::spawn_writer(
                mailbox.clone(),
                dir.clone(),
                Duration::from_millis(s.hil.restart.checkpoint_ms),
                writer_stop.clone(),
            ))
        }
        _ => None,
    };

    // the weights the run starts from: `flexhil replay` starts there (a restarted controller
    // keeps the first one's)
    if let (Some(dir), AnyController::Hybrid(h)) = (&args.out, &controller) {
        let path = dir.join("weights.initial.json");
        if h.networks().is_some() && !path.exists() {
            flexhil_control::weights::save(&controller, &path).map_err(|e| HilError::Io {
                path,
                source: std::io::Error::other(e.to_string()),
            })?;
        }
    }
    // a command later than a period after its sample misses the drive's deadline
    let period_ns = flexhil_rt::period_ns(s.timing.control_period_s);
    let mut a = Answerer {
        controller: &mut controller,
        command_pub: &command_pub,
        telemetry_pub: &telemetry_pub,
        wake: Series::new("wake_after_sample_ns"),
        compute: Series::new("compute_ns"),
        s2c: Series::with_budget("sensor_to_command_ns", period_ns),
        steps: 0,
        skipped_samples: 0,
        mismatches: 0,
        last_seq: None,
        mailbox: &mailbox,
        checkpoint_ticks: writer.is_some().then_some(checkpoint_ticks),
        peers: Peers::new(args.hearing),
        outside: 0,
        receive_failures: 0,
        send_failures: 0,
    };
    // the driver's `Stopping` counts only from a process of the run
    let mut event_peers = Peers::new(args.hearing);
    let mut silent = 0u64;
    let mut result: Result<(), HilError> = Ok(());
    for &errno in &args.rt_refused_errno {
        events.emit(EventKind::RtRefused, errno, 0.0);
    }
    events.emit(EventKind::Ready, 0, 0.0);
    let t_end = args
        .duration_s
        .map(|d| std::time::Instant::now() + Duration::from_secs_f64(d));
    let running = || {
        !args.stop.load(Ordering::Relaxed) && t_end.is_none_or(|e| std::time::Instant::now() < e)
    };
    let wait = s.hil.controller_wait;
    if wait.mode == WaitMode::Spin {
        // poll from `window` before the next sample is due; the watchdog by the clock
        let window_ns = wait.spin_window_us.saturating_mul(1000);
        let watchdog_ns = watchdog.as_nanos() as u64;
        let mut last_heard = flexhil_rt::now_ns();
        while running() {
            match a.answer_newest(&sensor_sub, &mut events) {
                Err(e) => {
                    result = Err(e);
                    break;
                }
                Ok(Some(stamp_ns)) => {
                    // the doorbell's events are not waited on: consumed once a tick (a
                    // syscall; the polling itself reads shared memory only)
                    let _ = listener.try_wait(|_| {});
                    driver_live = !driver_stopping(&peer_events, &mut event_peers);
                    last_heard = flexhil_rt::now_ns();
                    if window_ns < period_ns {
                        flexhil_rt::sleep_until_ns(spin_from_ns(
                            stamp_ns, last_heard, period_ns, window_ns,
                        ));
                    }
                }
                Ok(None) => {
                    if driver_stopping(&peer_events, &mut event_peers) {
                        driver_live = false;
                    }
                    let now = flexhil_rt::now_ns();
                    let quiet_ns = now.saturating_sub(last_heard);
                    if quiet_ns >= watchdog_ns {
                        if driver_live {
                            silent += 1;
                            events.emit(EventKind::PlantSilent, 0, watchdog.as_millis() as f64);
                        }
                        last_heard = now;
                    }
                    // no driver to answer (none yet, stopped, or silent for two periods): poll
                    // gently instead of holding a core at SCHED_FIFO for nothing
                    match spin_backoff_ns(driver_live, quiet_ns, period_ns) {
                        0 => std::hint::spin_loop(),
                        ns => flexhil_rt::sleep_until_ns(now.saturating_add(ns)),
                    }
                }
            }
        }
    } else {
        while running() {
            let r = waitset.wait_and_process_once(|id| {
                if id.has_event_from(&guard) {
                    let _ = listener.try_wait(|_| {});
                    match a.answer_newest(&sensor_sub, &mut events) {
                        Err(e) => {
                            result = Err(e);
                            return CallbackProgression::Stop;
                        }
                        Ok(Some(_)) => driver_live = true,
                        Ok(None) => {}
                    }
                    // after the command went out: a driver's samples vanish with it, so its
                    // `Stopping` is read while it is still there
                    if driver_stopping(&peer_events, &mut event_peers) {
                        driver_live = false;
                    }
                } else if id.has_missed_deadline(&guard) && driver_live {
                    silent += 1;
                    events.emit(EventKind::PlantSilent, 0, watchdog.as_millis() as f64);
                }
                CallbackProgression::Continue
            });
            r.map_err(ipc_err("waiting on the wait set"))?;
            if result.is_err() {
                break;
            }
        }
    }
    let Answerer {
        wake,
        compute,
        s2c,
        steps,
        skipped_samples,
        mismatches,
        last_seq,
        peers,
        outside,
        receive_failures,
        send_failures,
        ..
    } = a;
    if let AnyController::Hybrid(h) = &controller {
        if let (Some(n), true) = (h.networks(), writer.is_some()) {
            mailbox.put(n);
        }
    }
    writer_stop.store(true, Ordering::Relaxed);
    let checkpoints = writer.map(|w| w.join().unwrap_or(0)).unwrap_or(0);
    result?;
    events.emit(EventKind::Stopping, 0, 0.0);
    let mut report = TimingReport::new("controller", &[&wake, &compute, &s2c]);
    report.ticks = steps;
    report.counters = vec![
        ("watchdog_fired".into(), silent),
        ("samples_superseded".into(), skipped_samples),
        ("version_mismatches".into(), mismatches),
        ("last_answered_seq".into(), last_seq.unwrap_or(0)),
        ("weights_checkpoints".into(), checkpoints),
        ("samples_outside_run".into(), outside),
        (
            "outside_publisher_pid".into(),
            peers.last_outsider_pid() as u64,
        ),
        ("receive_failures".into(), receive_failures),
        ("send_failures".into(), send_failures + events.failures()),
    ];
    write_json(&args.out, "timing-controller.json", &report)?;
    let has_networks = matches!(&controller, AnyController::Hybrid(h) if h.networks().is_some());
    if let (Some(dir), true) = (&args.out, has_networks) {
        let path = dir.join("weights.json");
        match flexhil_control::weights::save(&controller, &path) {
            Ok(()) => {}
            // diverged (or non-finite) weights are refused on purpose: a result of the run,
            // said, not a failure of the process
            Err(flexhil_control::weights::WeightsFileError::Mismatch { source, .. }) => {
                flexhil_rt::errln!("controller: warning: weights.json not saved: {source}");
            }
            Err(e) => {
                return Err(HilError::Io {
                    path,
                    source: std::io::Error::other(e.to_string()),
                })
            }
        }
    }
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

/// The controller's side of a tick, whichever way it waited: drain the sensor subscriber,
/// answer the newest sample, publish command and telemetry, keep the timing.
struct Answerer<'a> {
    controller: &'a mut AnyController,
    command_pub: &'a Publisher<ipc::Service, TorqueCommandSample, ()>,
    telemetry_pub: &'a Publisher<ipc::Service, TelemetrySample, ()>,
    wake: Series,
    compute: Series,
    s2c: Series,
    steps: u64,
    skipped_samples: u64,
    mismatches: u64,
    last_seq: Option<u64>,
    mailbox: &'a crate::checkpoint::Mailbox,
    /// Checkpoint the weights every this many steps (`None`: no checkpoint writer).
    checkpoint_ticks: Option<u64>,
    /// The binding: only the run's driver is answered.
    peers: Peers,
    /// Sensor samples of processes the run did not start, dropped.
    outside: u64,
    /// Receives that failed (an iceoryx2 error), telemetry sends that failed.
    receive_failures: u64,
    send_failures: u64,
}

impl Answerer<'_> {
    /// Answer the newest sample waiting (older ones are already late); its stamp, or `None`
    /// if none was waiting. No allocation.
    #[inline]
    fn answer_newest(
        &mut self,
        sensor_sub: &Subscriber<ipc::Service, SensorSample, ()>,
        events: &mut Events,
    ) -> Result<Option<u64>, HilError> {
        let t_recv = flexhil_rt::now_ns();
        let mut newest: Option<SensorSample> = None;
        loop {
            let x = match sensor_sub.receive() {
                Ok(Some(x)) => x,
                Ok(None) => break,
                Err(_) => {
                    self.receive_failures += 1;
                    break;
                }
            };
            // a second sensor publisher (fakes, NaN, 1e200) is never answered
            if !self.peers.hears(x.origin().value()) {
                self.outside += 1;
                continue;
            }
            if x.version != WIRE_VERSION {
                self.mismatches += 1;
                events.emit(EventKind::VersionMismatch, 0, x.version as f64);
                continue;
            }
            if newest.is_some() {
                self.skipped_samples += 1;
            }
            newest = Some(*x);
        }
        let Some(sample) = newest else {
            return Ok(None);
        };
        self.wake.record(t_recv.saturating_sub(sample.t_mono_ns));
        let (cmd, tel) = answer(self.controller, &sample, self.steps, t_recv);
        ports::send(self.command_pub, cmd)?;
        if ports::send(self.telemetry_pub, tel).is_err() {
            self.send_failures += 1;
        }
        self.compute.record(tel.compute_ns);
        self.s2c
            .record(cmd.t_send_ns.saturating_sub(sample.t_mono_ns));
        self.last_seq = Some(sample.seq);
        self.steps += 1;
        if let (Some(every), AnyController::Hybrid(h)) = (self.checkpoint_ticks, &*self.controller)
        {
            if self.steps.is_multiple_of(every) {
                if let Some(n) = h.networks() {
                    self.mailbox.put(n);
                }
            }
        }
        Ok(Some(sample.t_mono_ns))
    }
}

/// Why the controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario's initial state (the controller's default pose) could not be made.
    #[error("building the initial state: {0}")]
    Plant(#[from] flexhil_plant::PlantError),
    /// The weights file could not be used.
    #[error(transparent)]
    Weights(#[from] flexhil_control::weights::WeightsFileError),
}

/// The scenario's controller, optionally resuming saved RNN weights.
pub fn build(
    s: &flexhil_config::Scenario,
    weights: Option<&std::path::Path>,
) -> Result<AnyController, BuildError> {
    let (arm, hold) = s.build_arm()?;
    let mut c = s.controller(arm.truth().theta_rad, hold);
    if let Some(p) = weights {
        flexhil_control::weights::load(&mut c, p)?;
    }
    Ok(c)
}
