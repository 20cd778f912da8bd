//! The controller process: wakes on the plant's doorbell event through a wait set, answers the
//! newest sensor sample with a torque command, publishes its telemetry. The same
//! [`flexhil_control::AnyController`] as the offline simulator; nothing here knows whether the
//! other side is the emulator or a real driver.
//!
//! The listener is attached as a *deadline*: when no sample arrives for `hil.watchdog_ms`, the
//! wait set reports a missed deadline and the watchdog publishes `PlantSilent`.

use crate::ports::{self, Events};
use crate::{ipc_err, write_json, HilError, ProcessArgs};
use flexhil_control::{AnyController, Controller, Telemetry};
use flexhil_signals::Measurement;
use flexhil_timing::{Series, TimingReport};
use flexhil_wire::{
    service, EventKind, EventSample, SensorSample, Source, TelemetrySample, TorqueCommandSample,
    WIRE_VERSION,
};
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
    let mut wake = Series::new("wake_after_sample_ns");
    let mut compute = Series::new("compute_ns");
    // a command later than a period after its sample misses the drive's deadline
    let period_ns = (s.timing.control_period_s * 1e9) as u64;
    let mut s2c = Series::with_budget("sensor_to_command_ns", period_ns);
    let (mut steps, mut silent, mut skipped_samples, mut mismatches) = (0u64, 0u64, 0u64, 0u64);
    let mut last_seq: Option<u64> = None;
    let mut result: Result<(), HilError> = Ok(());
    events.emit(EventKind::Ready, 0, 0.0);
    let t_end = args
        .duration_s
        .map(|d| std::time::Instant::now() + Duration::from_secs_f64(d));
    while !args.stop.load(Ordering::Relaxed) && t_end.is_none_or(|e| std::time::Instant::now() < e)
    {
        let r = waitset.wait_and_process_once(|id| {
            if id.has_event_from(&guard) {
                let _ = listener.try_wait(|_| {});
                let t_recv = flexhil_rt::now_ns();
                // answer the newest sample only: older ones are already late
                let mut newest: Option<SensorSample> = None;
                while let Ok(Some(x)) = sensor_sub.receive() {
                    if x.version != WIRE_VERSION {
                        mismatches += 1;
                        events.emit(EventKind::VersionMismatch, 0, x.version as f64);
                        continue;
                    }
                    if newest.is_some() {
                        skipped_samples += 1;
                    }
                    newest = Some(*x);
                }
                if let Some(sample) = newest {
                    driver_live = true;
                    wake.record(t_recv.saturating_sub(sample.t_mono_ns));
                    let (cmd, tel) = answer(&mut controller, &sample, steps, t_recv);
                    if let Err(e) = ports::send(&command_pub, cmd) {
                        result = Err(e.into());
                        return CallbackProgression::Stop;
                    }
                    let _ = ports::send(&telemetry_pub, tel);
                    compute.record(tel.compute_ns);
                    s2c.record(cmd.t_send_ns.saturating_sub(sample.t_mono_ns));
                    last_seq = Some(sample.seq);
                    steps += 1;
                    if writer.is_some() && steps % checkpoint_ticks == 0 {
                        if let AnyController::Hybrid(h) = &controller {
                            if let Some(n) = h.networks() {
                                mailbox.put(n);
                            }
                        }
                    }
                }
                // after the command went out: a driver's samples vanish with it, so its
                // `Stopping` is read while it is still there
                while let Ok(Some(e)) = peer_events.receive() {
                    if e.source == Source::Plant as u32 && e.kind == EventKind::Stopping as u32 {
                        driver_live = false;
                    }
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
    ];
    write_json(&args.out, "timing-controller.json", &report)?;
    let has_networks = matches!(&controller, AnyController::Hybrid(h) if h.networks().is_some());
    if let (Some(dir), true) = (&args.out, has_networks) {
        let path = dir.join("weights.json");
        flexhil_control::weights::save(&controller, &path).map_err(|e| HilError::Io {
            path,
            source: std::io::Error::other(e.to_string()),
        })?;
    }
    Ok(report)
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
