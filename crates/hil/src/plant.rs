//! The plant emulator's loop: the clock master of the rig, standing in for the motor drivers.
//!
//! Tick `k` (period `T`, absolute deadlines `t0 + k·T` on CLOCK_MONOTONIC):
//! 1. sleep until the deadline (`clock_nanosleep`, `TIMER_ABSTIME`); a wake more than a period
//!    late skips the missed ticks (counted), never bursts them;
//! 2. take the newest command; the deadline policy ([`flexhil_deadline`]) accepts it if it
//!    answers the previous sample, else holds the last good one, then applies the safe action;
//! 3. advance the physics by the wall-clock time that really passed since the previous tick,
//!    under that torque (the offline simulator's zero-order hold);
//! 4. publish the sensor sample `k` and the ground truth, and ring the doorbell event.
//!
//! The per-tick path does no heap allocation, takes no lock, logs nothing and cannot panic on
//! bad data (a NaN command is replaced by zero and flagged by the plant).

use crate::ports::{self, Events};
use crate::{ipc_err, write_json, HilError, ProcessArgs};
use flexhil_deadline::CommandGate;
use flexhil_plant::{Arm, Truth};
use flexhil_signals::Measurement;
use flexhil_timing::{Series, TimingReport};
use flexhil_wire::{
    service, status, EventKind, GroundTruthSample, SensorSample, Source, TorqueCommandSample,
    WIRE_VERSION,
};
use std::sync::atomic::Ordering;

/// The sensor sample of a measurement.
#[inline]
pub fn sensor_sample(
    m: &Measurement,
    seq: u64,
    tick: u64,
    t_mono_ns: u64,
    extra_status: u32,
) -> SensorSample {
    SensorSample {
        version: WIRE_VERSION,
        status: m.status | extra_status,
        seq,
        tick,
        t_mono_ns,
        t_s: m.t_s,
        theta_rad: m.theta_rad,
        dtheta_rad_per_s: m.dtheta_rad_per_s,
        tip_deflection_m: m.tip_deflection_m,
        tip_force_axial_n: m.tip_force_axial_n,
        tip_force_transverse_n: m.tip_force_transverse_n,
    }
}

/// The ground-truth sample of the plant's state.
#[inline]
pub fn truth_sample(
    t: &Truth,
    seq: u64,
    t_mono_ns: u64,
    status: u32,
    dt_s: f64,
) -> GroundTruthSample {
    GroundTruthSample {
        version: WIRE_VERSION,
        marker: GroundTruthSample::EMULATED_GROUND_TRUTH,
        seq,
        t_mono_ns,
        n_modes: t.n_modes as u32,
        status,
        t_s: t.t_s,
        theta_rad: t.theta_rad,
        dtheta_rad_per_s: t.dtheta_rad_per_s,
        q_m: t.q_m,
        dq_m_per_s: t.dq_m_per_s,
        tip_deflection_m: t.tip_deflection_m,
        tip_xy_m: t.tip_xy_m,
        contact_force_n: t.contact_force_n,
        constraint_m: t.constraint_m,
        energy_j: t.energy_j,
        applied_torque_n_m: t.applied_torque_n_m,
        dt_s,
    }
}

/// One emulated tick after the wake-up: policy, physics, samples. Split out so that a test can
/// count its allocations.
pub struct PlantTick {
    /// The arm.
    pub arm: Arm,
    /// The deadline policy's state.
    pub gate: CommandGate,
}

impl PlantTick {
    /// Apply the policy to the newest command, advance by `dt_s`, and return the samples.
    #[inline]
    pub fn step(
        &mut self,
        newest: Option<&TorqueCommandSample>,
        expected_seq: Option<u64>,
        dt_s: f64,
        seq: u64,
        tick: u64,
        t_mono_ns: u64,
    ) -> (SensorSample, GroundTruthSample) {
        let newest = newest
            .filter(|c| c.version == WIRE_VERSION)
            .map(|c| (c.answers_seq, c.tau_n_m));
        let d = self.gate.decide(newest, expected_seq);
        self.arm.step(dt_s, d.tau_n_m);
        let mut extra = 0;
        if d.held {
            extra |= status::COMMAND_HELD;
        }
        if d.safe {
            extra |= status::SAFE_ACTION;
        }
        let truth = self.arm.truth();
        let m = self.arm.measure_truth(&truth);
        let s = sensor_sample(&m, seq, tick, t_mono_ns, extra);
        let t = truth_sample(&truth, seq, t_mono_ns, s.status, dt_s);
        (s, t)
    }
}

/// Run the plant emulator until `args.stop` or the duration; returns its timing report (also
/// written to `<out>/timing-plant-emulator.json`).
pub fn run(args: &ProcessArgs) -> Result<TimingReport, HilError> {
    let s = &args.scenario;
    let period_ns = (s.timing.control_period_s * 1e9).round() as u64;
    let (arm, _) = flexhil_sim::build_arm(s)?;
    let mut tick = PlantTick {
        arm,
        gate: CommandGate::new(s.hil.deadline),
    };
    let node = ports::node(&args.domain, "plant-emulator")?;
    let sensor_pub = ports::publisher::<SensorSample>(&node, service::SENSOR)?;
    let truth_pub = ports::publisher::<GroundTruthSample>(&node, service::TRUTH)?;
    let command_sub = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16)?;
    let doorbell = ports::event_service(&node, service::SENSOR_READY)?
        .notifier_builder()
        .create()
        .map_err(ipc_err("creating the sensor-ready notifier"))?;
    let mut events = Events::new(&node, Source::Plant)?;

    let mut lateness = Series::new("wake_lateness_ns");
    let mut compute = Series::new("compute_ns");
    let mut cycle = Series::new("cycle_time_delta_ns");
    let mut cmd_age = Series::new("command_age_at_use_ns");
    let (mut ticks, mut skipped, mut version_mismatches) = (0u64, 0u64, 0u64);
    let mut was_safe = false;

    events.emit(EventKind::Ready, 0, 0.0);
    let t0 = flexhil_rt::now_ns() + period_ns;
    let end_ns = args.duration_s.map(|d| t0 + (d * 1e9) as u64);
    let mut k: u64 = 0;
    let mut prev_wake: Option<u64> = None;
    let mut expected: Option<u64> = None;
    while !args.stop.load(Ordering::Relaxed) {
        let deadline = t0 + k * period_ns;
        if end_ns.is_some_and(|e| deadline >= e) {
            break;
        }
        flexhil_rt::sleep_until_ns(deadline);
        let wake = flexhil_rt::now_ns();
        let late = wake.saturating_sub(deadline);
        lateness.record(late);
        if late >= period_ns {
            // skip, never burst: this wake serves the latest tick that is due
            let skip = late / period_ns;
            k += skip;
            skipped += skip;
            events.emit(EventKind::TicksSkipped, 0, skip as f64);
        }
        if let Some(p) = prev_wake {
            cycle.record((wake - p).abs_diff(period_ns));
        }
        // newest command since the last tick
        let mut newest: Option<TorqueCommandSample> = None;
        while let Ok(Some(c)) = command_sub.receive() {
            if c.version != WIRE_VERSION {
                version_mismatches += 1;
                events.emit(EventKind::VersionMismatch, 0, c.version as f64);
                continue;
            }
            newest = Some(*c);
        }
        if let Some(c) = &newest {
            cmd_age.record(wake.saturating_sub(c.t_send_ns));
        }
        let t_start = flexhil_rt::now_ns();
        let dt_s = prev_wake.map_or(0.0, |p| (wake - p) as f64 * 1e-9);
        let misses_before = tick.gate.misses();
        let (sample, truth) = tick.step(newest.as_ref(), expected, dt_s, ticks, k, wake);
        if tick.gate.misses() > misses_before {
            events.emit(EventKind::DeadlineMiss, 0, 1.0);
        }
        let safe = sample.status & status::SAFE_ACTION != 0;
        if safe && !was_safe {
            events.emit(EventKind::SafeAction, 0, 0.0);
        } else if !safe && was_safe {
            events.emit(EventKind::Recovered, 0, 0.0);
        }
        was_safe = safe;
        ports::send(&sensor_pub, sample)?;
        ports::send(&truth_pub, truth)?;
        let _ = doorbell.notify();
        compute.record(flexhil_rt::now_ns() - t_start);
        prev_wake = Some(wake);
        expected = Some(ticks);
        ticks += 1;
        k += 1;
    }
    events.emit(EventKind::Stopping, 0, 0.0);
    let mut report = TimingReport::new("plant-emulator", &[&lateness, &compute, &cycle, &cmd_age]);
    report.ticks = ticks;
    report.deadline_misses = tick.gate.misses();
    report.skipped_ticks = skipped;
    report.counters = vec![
        (
            "safe_action_engagements".into(),
            tick.gate.safe_engagements(),
        ),
        ("version_mismatches".into(), version_mismatches),
        ("samples_published".into(), ticks),
        ("last_tick".into(), k.saturating_sub(1)),
    ];
    write_json(&args.out, "timing-plant-emulator.json", &report)?;
    Ok(report)
}
