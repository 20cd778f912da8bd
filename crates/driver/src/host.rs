//! The generic driver host: puts any [`Drive`] on the wire as the clock master of a run.
//!
//! Cycle `k` (period `T`, absolute deadlines `t0 + k·T` on CLOCK_MONOTONIC):
//! 1. [`Drive::wait_next_cycle`]; a wake more than a period late skips the missed cycles
//!    (counted, `TicksSkipped`), never bursts them;
//! 2. take every command received since the last cycle and keep the one that answers the
//!    sample published last (others are stale: counted, ignored); from activation to a fault
//!    only the publisher whose command activated the drive is heard (others: counted, ignored); a
//!    non-finite command is refused (flagged, evented) and counts as missing;
//! 3. a reset request (`ResetRequest` on `flexhil/events`) clears a fault (the drive goes
//!    inactive); with `--test-faults`, an `InjectFault` request makes the drive fault;
//! 4. the [`Lifecycle`] plans the cycle: inactive (hold), activating, or active through the
//!    deadline gate (applied, held, safe action);
//! 5. write (or hold), read; a fault from either takes the torque off at once (`safe_stop`) and
//!    this very cycle's sample says so (fault state, fault code, `command` not applied);
//! 6. publish the sensor sample (and the emulator's ground truth), then ring the doorbell.
//!
//! The per-cycle path does no heap allocation, takes no lock, logs nothing and cannot panic on
//! bad data.

#[cfg(test)]
mod cycle_table;
mod guard;

use crate::lifecycle::Lifecycle;
use crate::Drive;
use flexhil_core::deadline::DeadlinePolicy;
use flexhil_core::signals::{status, CommandOutcome, DriveState, Fault, FaultCode, Measurement};
use flexhil_rt::timing::{Series, TimingReport};
use flexhil_wire::peers::{Hearing, Peers};
use flexhil_wire::ports::{self, Events, PortError};
use flexhil_wire::{
    capability, refusal, service, EventKind, EventSample, GroundTruthSample, SensorSample, Source,
    TorqueCommandSample, WIRE_VERSION,
};
use guard::Callback;
pub use guard::DRIVE_BITS;
use iceoryx2::node::Node;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What the host needs to run a drive.
#[derive(Debug, Clone)]
pub struct DriverOptions {
    /// The run's domain (iceoryx2 prefix `flexhil_<domain>_`).
    pub domain: String,
    /// The cycle period, ns.
    pub period_ns: u64,
    /// What to do with late commands once active.
    pub policy: DeadlinePolicy,
    /// Consecutive on-time commands before the drive activates.
    pub activation_ticks: u32,
    /// Stop after this long, s (`None`: until `stop`).
    pub duration_s: Option<f64>,
    /// Where the timing report goes (`timing-driver.json`).
    pub out: Option<PathBuf>,
    /// Set by the Ctrl-C handler: finish the cycle, stop the drive, return.
    pub stop: Arc<AtomicBool>,
    /// Honour `InjectFault` requests (a test bench: `--test-faults`).
    pub test_faults: bool,
    /// Whose commands are heard: the processes of the run (`--launcher-pid`), or anyone
    /// (`--standalone`). Commands of any other process are counted and ignored.
    pub hearing: Hearing,
    /// The error number of each real-time setting the OS refused at start: each is told as an
    /// `RtRefused` event before `Ready`.
    pub rt_refused_errno: Vec<u32>,
    /// What the real-time set-up got (`None`: this host applied none, as in tests); measured
    /// again once the drive is configured and reported in `timing-driver.json` (`realtime`).
    pub rt_granted: Option<flexhil_rt::RtGranted>,
}

/// Why the host stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    /// A port of the contract.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The drive failed to configure.
    #[error("configuring the drive: {0}")]
    Configure(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The drive refused to activate.
    #[error("activating the drive: {0}")]
    Activate(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The timing report could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// The per-cycle timing series and counters of a run.
struct Stats {
    lateness: Series,
    compute: Series,
    /// The drive's own share of `compute`: `write`/`hold` and `read` (the emulator's plant
    /// step and sensors; a hardware drive's bus exchange).
    drive: Series,
    cycle: Series,
    cmd_age: Series,
    skipped: u64,
    version_mismatches: u64,
    ignored: u64,
    foreign: u64,
    refused: u64,
    /// Commands of processes the run did not start (never heard).
    outside: u64,
    /// Commands that could not be received (an iceoryx2 error), sensor samples that could
    /// not be sent.
    receive_failures: u64,
    send_failures: u64,
    peers: Peers,
}

type Ipc = iceoryx2::prelude::ipc::Service;

/// The driver's ports of the contract.
pub struct HostPorts {
    sensor: Publisher<Ipc, SensorSample, ()>,
    truth: Option<Publisher<Ipc, GroundTruthSample, ()>>,
    command: Subscriber<Ipc, TorqueCommandSample, ()>,
    doorbell: Notifier<Ipc>,
    events: Events,
    /// `flexhil/events`, read for the requests to the driver (reset, inject); `None` when the
    /// service had no subscriber slot left (warned at start: no reset is then possible).
    requests: Option<Subscriber<Ipc, EventSample, ()>>,
    _node: Node<Ipc>,
}

impl HostPorts {
    /// Open the driver's ports in `domain` as node `name` (with the ground-truth publisher if
    /// `truth`).
    pub fn open(domain: &str, name: &str, truth: bool) -> Result<Self, PortError> {
        let node = ports::node(domain, name)?;
        let opened = HostPorts {
            sensor: ports::publisher::<SensorSample>(&node, service::SENSOR)?,
            truth: if truth {
                Some(ports::publisher::<GroundTruthSample>(
                    &node,
                    service::TRUTH,
                )?)
            } else {
                None
            },
            command: ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16)?,
            doorbell: ports::notifier(&node, service::SENSOR_READY)?,
            events: Events::new(&node, Source::Plant)?,
            requests: match ports::subscriber::<EventSample>(&node, service::EVENTS, 64) {
                Ok(r) => Some(r),
                Err(e) => {
                    flexhil_rt::errln!(
                        "warning: the driver cannot hear reset requests ({e}): a fault will \
                         last until the driver is restarted"
                    );
                    None
                }
            },
            _node: node,
        };
        // its own shared memory resident before the loop; a peer's mapped later is locked
        // page by page as it is read (flexhil_rt::lock_mapped_memory)
        flexhil_rt::lock_mapped_memory();
        Ok(opened)
    }

    /// Publish a lifecycle event.
    pub fn emit(&mut self, kind: EventKind, code: u32, value: f64) {
        self.events.emit(kind, code, value);
    }

    /// Announce the end: `Stopping`, then one ring of the sensor doorbell so that the
    /// controller wakes, reads it, and does not take the silence that follows for a fault.
    pub fn announce_stop(&mut self) {
        self.events.emit(EventKind::Stopping, 0, 0.0);
        let _ = self.doorbell.notify();
    }
}

/// The host's state across cycles: lifecycle, counters, histograms. Everything a cycle needs
/// is preallocated here.
pub struct Host {
    life: Lifecycle,
    st: Stats,
    period_ns: u64,
    activation_ticks: u32,
    k: u64,
    seq: u64,
    prev_wake: Option<u64>,
    /// `seq` of the sample published last: the one a valid command answers.
    expected: Option<u64>,
    /// t = 0 of the run: the last inactive sample, from which the first command acts.
    t_zero_ns: Option<u64>,
    activated_seq: Option<u64>,
    /// The publisher the drive is bound to from activation on (none again from a fault on).
    bound: Option<u128>,
    /// While the safe action holds (the bound controller silent): the other publisher whose
    /// on-time commands may take over, and how many in a row it has answered.
    candidate: Option<(u128, u32)>,
    /// Take-overs by a new controller (a restarted one).
    rebinds: u64,
    /// The last good measurement: what a sample carries when `read` fails.
    last_m: Measurement,
    test_faults: bool,
    faults: u64,
    resets: u64,
    last_fault: Option<Fault>,
    /// The first [`MAX_EPISODES`] faults, for the driver's log at the end (preallocated).
    episodes: Vec<Episode>,
    /// Cycles in the safe action (each also a deadline miss): a drive left without a
    /// controller counts one every cycle.
    safe_cycles: u64,
    /// The capability word (`Ready`'s and `Capabilities`' code).
    capabilities: u32,
    /// What the guards on the drive's wake, readings and timing saw.
    guards: guard::Guards,
    /// The wake stamp of the cycle under way, ns.
    wake_ns: u64,
    /// An injection the drive accepted this cycle: it must fault on it now.
    promised: Option<Fault>,
    /// Accepted injections on which an active drive's write and read did not fault (the
    /// host faulted it): the sample of the first.
    broken_promises: (u64, Option<u64>),
}

/// One fault, its reset and the activation after it (samples by `seq`).
#[derive(Debug, Clone, Copy)]
struct Episode {
    seq: u64,
    tick: u64,
    t_s: f64,
    fault: Fault,
    /// The reset's sample and its wake stamp.
    reset_seq: Option<(u64, u64)>,
    /// The re-activation's sample and its wake stamp.
    active_seq: Option<(u64, u64)>,
}

/// Faults kept for the driver's log (the counters count them all).
const MAX_EPISODES: usize = 16;

impl Host {
    /// A host before its first cycle.
    pub fn new(o: &DriverOptions) -> Self {
        Host {
            life: Lifecycle::new(o.policy, o.activation_ticks),
            st: Stats {
                lateness: Series::with_budget("wake_lateness_ns", o.period_ns.max(1)),
                compute: Series::new("compute_ns"),
                drive: Series::new("drive_ns"),
                cycle: Series::new("cycle_time_delta_ns"),
                cmd_age: Series::new("command_age_at_use_ns"),
                skipped: 0,
                version_mismatches: 0,
                ignored: 0,
                foreign: 0,
                refused: 0,
                outside: 0,
                receive_failures: 0,
                send_failures: 0,
                peers: Peers::new(o.hearing),
            },
            period_ns: o.period_ns.max(1),
            activation_ticks: o.activation_ticks,
            k: 0,
            seq: 0,
            prev_wake: None,
            expected: None,
            t_zero_ns: None,
            activated_seq: None,
            bound: None,
            candidate: None,
            rebinds: 0,
            last_m: Measurement::default(),
            test_faults: o.test_faults,
            faults: 0,
            resets: 0,
            last_fault: None,
            episodes: Vec::with_capacity(MAX_EPISODES),
            safe_cycles: 0,
            capabilities: if o.test_faults {
                capability::FAULT_INJECTION
            } else {
                0
            },
            promised: None,
            broken_promises: (0, None),
            guards: guard::Guards::default(),
            wake_ns: 0,
        }
    }

    /// The cycle number `k` the next wake is due at (`t0 + k·T`).
    pub fn next_cycle(&self) -> u64 {
        self.k
    }

    /// One cycle after the wake at `wake_ns` for the deadline `deadline_ns`: command, plan,
    /// write or hold, read, publish (the module doc's steps 1–6). Returns the published
    /// sample. No heap allocation.
    #[inline]
    pub fn cycle<D: Drive>(
        &mut self,
        drive: &mut D,
        p: &mut HostPorts,
        deadline_ns: u64,
        wake: u64,
    ) -> Result<SensorSample, HostError> {
        self.wake_ns = wake;
        self.time_wake(p, deadline_ns, wake);
        drive.begin_cycle(crate::CycleContext {
            tick: self.k,
            seq: self.seq,
            wake_ns: wake,
            t_s: self
                .t_zero_ns
                .map_or(0.0, |z| wake.saturating_sub(z) as f64 * 1e-9),
        });
        let taken = take_command(
            &p.command,
            self.expected,
            self.bound,
            self.life.in_safe_action(),
            wake,
            &mut self.st,
            &mut p.events,
        );
        let (on_time, rebound) = self.take_over(&taken);
        // compute_ns: requests, lifecycle, drive write/read and publish (the command receive
        // excluded)
        let t_start = flexhil_rt::now_ns();
        let host_fault = self.requests(drive, p);
        let plan = self.life.tick(on_time);
        if rebound {
            p.events
                .emit(EventKind::Activated, 1, self.activation_ticks as f64);
        }
        if plan.activated {
            self.activate(drive, p, taken.origin, wake)?;
        }
        let m = self.measure(drive, p, &plan, host_fault, taken.refused, wake);
        if plan.miss {
            p.events.emit(EventKind::DeadlineMiss, 0, 1.0);
        }
        if plan.safe_engaged {
            p.events.emit(EventKind::SafeAction, 0, 0.0);
        }
        if plan.recovered {
            p.events.emit(EventKind::Recovered, 0, 0.0);
        }
        let sample = self.publish(drive, p, &m, wake)?;
        self.st
            .compute
            .record(flexhil_rt::now_ns().saturating_sub(t_start));
        self.prev_wake = Some(wake);
        self.expected = Some(self.seq);
        self.seq += 1;
        self.k += 1;
        Ok(sample)
    }

    /// The wake's timing: its lateness, the cycle-time jitter since the last wake; a wake a
    /// period late or more skips the missed cycles (counted and evented), never bursts them.
    #[inline]
    fn time_wake(&mut self, p: &mut HostPorts, deadline_ns: u64, wake: u64) {
        let (st, period) = (&mut self.st, self.period_ns);
        let late = wake.saturating_sub(deadline_ns);
        st.lateness.record(late);
        if late >= period {
            // skip, never burst: this wake serves the latest cycle that is due
            let skip = late / period;
            self.k += skip;
            st.skipped += skip;
            p.events.emit(EventKind::TicksSkipped, 0, skip as f64);
        }
        if let Some(prev) = self.prev_wake {
            st.cycle.record(wake.saturating_sub(prev).abs_diff(period));
        }
    }

    /// The torque this cycle acts on, and whether a new controller took the drive over. A
    /// controller that died leaves the drive in the safe action; a new one (restarted by the
    /// launcher) takes over after `activation_ticks` on-time answers in a row, exactly as it
    /// would activate an inactive drive; the old one, back first, recovers.
    #[inline]
    fn take_over(&mut self, taken: &Taken) -> (Option<[f64; 2]>, bool) {
        if !self.life.in_safe_action() {
            self.candidate = None;
            return (taken.on_time, false);
        }
        self.candidate = match (taken.foreign_on_time, self.candidate) {
            (Some((_, o)), Some((c, n))) if o == c => Some((c, n.saturating_add(1))),
            (Some((_, o)), _) => Some((o, 1)),
            (None, _) => None,
        };
        if let (Some((tau, o)), Some((_, n))) = (taken.foreign_on_time, self.candidate) {
            if n >= self.activation_ticks && taken.on_time.is_none() {
                self.bound = Some(o);
                self.candidate = None;
                self.rebinds += 1;
                return (Some(tau), true);
            }
        }
        (taken.on_time, false)
    }

    /// The lifecycle activated the drive: bind it to the controller whose commands did
    /// (`origin`), fix t = 0 at the first activation, and activate the drive (a refusal is a
    /// fault, torque off, and the end of the run).
    #[inline]
    fn activate<D: Drive>(
        &mut self,
        drive: &mut D,
        p: &mut HostPorts,
        origin: Option<u128>,
        wake: u64,
    ) -> Result<(), HostError> {
        self.bound = origin;
        if self.t_zero_ns.is_none() {
            self.t_zero_ns = self.prev_wake.or(Some(wake));
            self.activated_seq = Some(self.seq);
        }
        let t = flexhil_rt::now_ns();
        let activated = drive.activate();
        self.timed(Callback::Activate, t, flexhil_rt::now_ns());
        if let Err(e) = activated {
            self.life.fault(Fault::new(FaultCode::Other));
            drive.safe_stop();
            p.events
                .emit(EventKind::Deactivated, DriveState::Fault as u32, 0.0);
            return Err(HostError::Activate(Box::new(e)));
        }
        let code = if self.life.activations() > 1 { 2 } else { 0 };
        p.events
            .emit(EventKind::Activated, code, self.activation_ticks as f64);
        if let Some(e) = self.episodes.last_mut().filter(|e| e.active_seq.is_none()) {
            e.active_seq = Some((self.seq, wake));
        }
        Ok(())
    }

    /// Write (or hold) and read, then stamp the measurement with the run's time, the planned
    /// state and outcome and their status bits; a fault takes the torque off now.
    #[inline]
    fn measure<D: Drive>(
        &mut self,
        drive: &mut D,
        p: &mut HostPorts,
        plan: &crate::lifecycle::Plan,
        host_fault: Option<Fault>,
        refused: bool,
        wake: u64,
    ) -> Measurement {
        let (mut m, fault) = self.write_and_read(drive, plan, host_fault);
        m.t_s = self
            .t_zero_ns
            .map_or(0.0, |z| wake.saturating_sub(z) as f64 * 1e-9);
        m.drive_state = plan.state;
        m.command = plan.outcome;
        match plan.outcome {
            CommandOutcome::Held => m.status |= status::COMMAND_HELD,
            CommandOutcome::SafeAction => {
                m.status |= status::SAFE_ACTION;
                self.safe_cycles += 1;
            }
            _ => {}
        }
        if refused {
            m.status |= status::COMMAND_REFUSED;
        }
        self.fault_cycle(drive, p, &mut m, fault);
        m
    }

    /// Publish the cycle's sensor sample (with the current fault), ring the doorbell, then
    /// send the emulator's ground truth. The controller is woken before the ground truth goes
    /// out: that is for the recorder, and the controller's reaction should not wait for it.
    #[inline]
    fn publish<D: Drive>(
        &mut self,
        drive: &mut D,
        p: &mut HostPorts,
        m: &Measurement,
        wake: u64,
    ) -> Result<SensorSample, HostError> {
        let mut sample = SensorSample::from_measurement(m, self.seq, self.k, wake);
        if let Some(f) = self.life.current_fault() {
            sample.fault_code = f.code as u32;
            sample.fault_detail = f.detail;
        }
        ports::send(&p.sensor, sample)?;
        if p.doorbell.notify().is_err() {
            self.st.send_failures += 1;
        }
        if let (Some(tp), Some(mut t)) = (&p.truth, drive.ground_truth()) {
            t.seq = self.seq;
            t.t_mono_ns = wake;
            t.status = sample.status;
            t.t_s = m.t_s;
            if ports::send(tp, t).is_err() {
                self.st.send_failures += 1;
            }
        }
        Ok(sample)
    }

    /// A callback that ran from `from_ns` to `to_ns`, against the period.
    #[inline]
    fn timed(&mut self, which: Callback, from_ns: u64, to_ns: u64) {
        self.guards.call_time(
            (self.seq, self.wake_ns),
            which,
            to_ns.saturating_sub(from_ns),
            self.period_ns,
        );
    }

    /// The drive's part of the cycle: write the planned torque (or hold), read. Returns the
    /// measurement (the last good one when `read` fails) and the fault the drive reported,
    /// if any (or the one a test bench injected when the drive cannot).
    #[inline]
    fn write_and_read<D: Drive>(
        &mut self,
        drive: &mut D,
        plan: &crate::lifecycle::Plan,
        injected: Option<Fault>,
    ) -> (Measurement, Option<Fault>) {
        let t_drive = flexhil_rt::now_ns();
        let (wrote, call) = match (plan.state, injected) {
            (_, Some(f)) => {
                drive.hold();
                (Err(f), Callback::Hold)
            }
            (DriveState::Active, None) => {
                (drive.write(plan.tau_n_m, plan.outcome), Callback::Write)
            }
            (DriveState::Inactive | DriveState::Fault, None) => {
                drive.hold();
                (Ok(()), Callback::Hold)
            }
        };
        let t_read = flexhil_rt::now_ns();
        self.timed(call, t_drive, t_read);
        let read = drive.read();
        let t_end = flexhil_rt::now_ns();
        self.timed(Callback::Read, t_read, t_end);
        let read = read.and_then(|m| {
            self.guards
                .reading((self.seq, self.wake_ns), m, D::SCENARIO_PLANT)
                .map_err(|()| Fault::new(FaultCode::Encoder))
        });
        let drive_ns = t_end.saturating_sub(t_drive);
        self.st.drive.record(drive_ns);
        self.guards
            .drive_time((self.seq, self.wake_ns), drive_ns, self.period_ns);
        let m = match read {
            Ok(m) => {
                self.last_m = m;
                m
            }
            // no reading: the last good one, with none of its flags
            Err(_) => Measurement {
                status: 0,
                ..self.last_m
            },
        };
        (m, wrote.err().or(read.err()))
    }

    /// A fault (the drive's, or the emulator's numerical one) takes the torque off now and is
    /// evented; in fault, the cycle's sample says so: no command drives the arm, the fault
    /// cycle included.
    #[inline]
    fn fault_cycle<D: Drive>(
        &mut self,
        drive: &mut D,
        p: &mut HostPorts,
        m: &mut Measurement,
        fault: Option<Fault>,
    ) {
        let numerical =
            (m.status & status::NUMERICAL_FAULT != 0).then_some(Fault::new(FaultCode::Numerical));
        let fault = fault.or(numerical).or_else(|| self.unkept_promise());
        self.promised = None;
        if let Some(f) = fault {
            if self.life.state() != DriveState::Fault {
                self.life.fault(f);
                drive.safe_stop();
                // a drive in fault is bound to no one: after the reset, the next activation
                // binds anew (the contract's "Several publishers"), counted from the reset's
                // cycle whoever answers
                self.bound = None;
                self.candidate = None;
                self.faults += 1;
                self.last_fault = Some(f);
                if self.episodes.len() < MAX_EPISODES {
                    self.episodes.push(Episode {
                        seq: self.seq,
                        tick: self.k,
                        t_s: m.t_s,
                        fault: f,
                        reset_seq: None,
                        active_seq: None,
                    });
                }
                p.events
                    .emit(EventKind::Deactivated, DriveState::Fault as u32, 0.0);
                p.events
                    .emit(EventKind::DriveFault, f.code as u32, f.detail as f64);
            }
        }
        if self.life.state() == DriveState::Fault {
            m.drive_state = DriveState::Fault;
            m.command = CommandOutcome::NotApplied;
            m.status &= !(status::COMMAND_HELD | status::SAFE_ACTION);
        }
    }

    /// An injection the drive accepted but did not fault on this cycle: the host faults with
    /// it (an injection faults at once, in every state), and it is a broken promise, counted
    /// and named at the end (active, its `write` succeeded; inactive, its `read` did, the one
    /// call where an inactive drive reports a fault).
    #[inline]
    fn unkept_promise(&mut self) -> Option<Fault> {
        let f = self.promised?;
        self.broken_promises.0 += 1;
        self.broken_promises.1.get_or_insert(self.seq);
        Some(f)
    }

    /// The requests to the driver since the last cycle, each answered (the contract's
    /// "Requests"): a reset request clears a fault now (the drive's `reset_fault`, then
    /// inactive); an `InjectFault` (with `--test-faults`) is handed to the drive, or returned
    /// for the host to fault with when the drive cannot; a `DescribeRequest` gets the
    /// capability word; a request not honoured gets `RequestRefused` with its reason.
    #[inline]
    fn requests<D: Drive>(&mut self, drive: &mut D, p: &mut HostPorts) -> Option<Fault> {
        let Some(requests) = &p.requests else {
            return None;
        };
        let mut host_fault = None;
        while let Ok(Some(e)) = requests.receive() {
            if e.version != WIRE_VERSION {
                continue;
            }
            match EventKind::from_code(e.kind) {
                Some(EventKind::ResetRequest) => self.reset_request(drive, &mut p.events, e.code),
                Some(EventKind::InjectFault) => {
                    if let Some(f) = self.injection(drive, &mut p.events, e.code, e.value) {
                        host_fault = Some(f);
                    }
                }
                Some(EventKind::DescribeRequest) => {
                    p.events
                        .emit(EventKind::Capabilities, self.capabilities, 0.0)
                }
                _ => {}
            }
        }
        host_fault
    }

    /// A reset request naming fault `code` (0: any): honoured in fault, refused otherwise.
    #[inline]
    fn reset_request<D: Drive>(&mut self, drive: &mut D, events: &mut Events, code: u32) {
        let kind = EventKind::ResetRequest as u32;
        let Some(f) = self.life.current_fault() else {
            events.emit(
                EventKind::RequestRefused,
                kind,
                refusal::NOT_IN_FAULT as f64,
            );
            return;
        };
        if code != 0 && code != f.code as u32 {
            events.emit(EventKind::RequestRefused, kind, refusal::BAD_CODE as f64);
            return;
        }
        let t = flexhil_rt::now_ns();
        let reset = drive.reset_fault();
        self.timed(Callback::ResetFault, t, flexhil_rt::now_ns());
        match reset {
            Ok(()) => {
                self.life.reset();
                self.resets += 1;
                self.promised = None;
                if let Some(e) = self.episodes.last_mut().filter(|e| e.reset_seq.is_none()) {
                    e.reset_seq = Some((self.seq, self.wake_ns));
                }
                events.emit(EventKind::FaultReset, f.code as u32, 0.0);
            }
            // the fault persists: still in fault, said again
            Err(still) => events.emit(
                EventKind::DriveFault,
                still.code as u32,
                still.detail as f64,
            ),
        }
    }

    /// An injection of fault `code`: refused (with the reason) without `--test-faults`, for
    /// a code outside the table, or in fault; else handed to the drive. The fault the host
    /// must fault with itself (the drive cannot inject), if any; an accepted one is
    /// watched: it must trip this very cycle ([`Host::fault_cycle`]).
    #[inline]
    fn injection<D: Drive>(
        &mut self,
        drive: &mut D,
        events: &mut Events,
        code: u32,
        value: f64,
    ) -> Option<Fault> {
        let refuse = |events: &mut Events, why: u32| {
            events.emit(
                EventKind::RequestRefused,
                EventKind::InjectFault as u32,
                why as f64,
            );
            None
        };
        if !self.test_faults {
            return refuse(events, refusal::NO_FAULT_INJECTION);
        }
        let Some(code) = FaultCode::from_code(code).filter(|c| *c != FaultCode::None) else {
            return refuse(events, refusal::BAD_CODE);
        };
        if self.life.state() == DriveState::Fault || self.promised.is_some() {
            return refuse(events, refusal::ALREADY_IN_FAULT);
        }
        // an injection of value 0 carries the contract's error code of the fault, so a drive
        // that injects and the host that faults for a drive that cannot report the same
        let f = Fault {
            code,
            detail: match value {
                v if v.is_finite() && v >= 1.0 && v <= u32::MAX as f64 => v as u32,
                _ => code.error_code(),
            },
        };
        let t = flexhil_rt::now_ns();
        let accepted = drive.inject_fault(f);
        self.timed(Callback::InjectFault, t, flexhil_rt::now_ns());
        if accepted {
            self.promised = Some(f);
            None
        } else {
            Some(f)
        }
    }

    /// The driver's account of its faults, one line each, for its log (`driver.log` under
    /// the launcher): where each happened, what it was, its reset and the activation after.
    pub fn fault_lines(&self, name: &str) -> Vec<String> {
        let mut lines: Vec<String> = self
            .episodes
            .iter()
            .map(|e| {
                let mut l = format!(
                    "{name}: drive fault on sample {} (cycle {}, t = {:.3} s): {}; torque off",
                    e.seq, e.tick, e.t_s, e.fault
                );
                match (e.reset_seq, e.active_seq) {
                    (Some((r, rw)), Some((a, aw))) => l.push_str(&format!(
                        "; reset on sample {r} ({}), active again on sample {a} ({})",
                        self.t_of(rw),
                        self.t_of(aw)
                    )),
                    (Some((r, rw)), None) => l.push_str(&format!(
                        "; reset on sample {r} ({}), not active again by the end",
                        self.t_of(rw)
                    )),
                    (None, _) => l.push_str("; still in fault at the end (no reset request)"),
                }
                l
            })
            .collect();
        if self.faults > self.episodes.len() as u64 {
            lines.push(format!(
                "{name}: {} more drive faults (the first {MAX_EPISODES} are listed)",
                self.faults - self.episodes.len() as u64
            ));
        }
        lines.extend(
            self.guards
                .lines(name, self.period_ns, &|w: u64| self.t_of(w)),
        );
        if let (n, Some(seq)) = self.broken_promises {
            lines.push(format!(
                "error: {name}: the drive accepted {n} fault injections on which neither its \
                 write (or, inactive, its hold) nor its read faulted on that cycle (the first \
                 on sample {seq}): the host faulted it; a drive that accepts an injection must \
                 fault on that cycle, in every state"
            ));
        }
        lines
    }

    /// A wake stamp in the run's time, as the samples' `t_s` count it (`t = 1.234 s`, negative
    /// before the activation).
    fn t_of(&self, wake_ns: u64) -> String {
        match self.t_zero_ns {
            Some(z) => format!("t = {:.3} s", (wake_ns as i128 - z as i128) as f64 * 1e-9),
            None => "before any activation".to_string(),
        }
    }

    /// The timing report of the cycles so far.
    pub fn report(&self, name: &str) -> TimingReport {
        let st = &self.st;
        let mut report = TimingReport::new(
            name,
            &[&st.lateness, &st.compute, &st.drive, &st.cycle, &st.cmd_age],
        );
        report.ticks = self.seq;
        report.deadline_misses = self.life.misses();
        report.skipped_ticks = st.skipped;
        report.counters = vec![
            (
                "safe_action_engagements".into(),
                self.life.safe_engagements(),
            ),
            ("safe_action_cycles".into(), self.safe_cycles),
            ("version_mismatches".into(), st.version_mismatches),
            ("commands_ignored".into(), st.ignored),
            ("commands_foreign".into(), st.foreign),
            ("commands_refused".into(), st.refused),
            ("commands_outside_run".into(), st.outside),
            (
                "outside_publisher_pid".into(),
                st.peers.last_outsider_pid() as u64,
            ),
            ("receive_failures".into(), st.receive_failures),
            ("send_failures".into(), st.send_failures),
            ("controller_takeovers".into(), self.rebinds),
            ("activations".into(), self.life.activations()),
            ("drive_faults".into(), self.faults),
            ("fault_resets".into(), self.resets),
            (
                "last_fault_code".into(),
                self.last_fault.map_or(0, |f| f.code as u64),
            ),
            ("samples_published".into(), self.seq),
            ("last_tick".into(), self.k.saturating_sub(1)),
        ];
        if let Some(a) = self.activated_seq {
            // the seq of the first active sample
            report.counters.push(("activated_at_seq".into(), a));
        }
        report
    }
}

/// Run `drive` until `o.stop` or the duration; returns the timing report (also written to
/// `<out>/timing-driver.json`).
pub fn run_driver<D: Drive>(o: &DriverOptions, drive: &mut D) -> Result<TimingReport, HostError> {
    let mut ports = HostPorts::open(&o.domain, drive.name(), D::PUBLISHES_GROUND_TRUTH)?;
    if let Err(e) = drive.configure() {
        // nothing of a driver that never ran stays in its domain
        drop(ports);
        let _ = flexhil_wire::domain::clean(&o.domain);
        return Err(HostError::Configure(Box::new(e)));
    }
    if o.hearing == Hearing::Anyone {
        flexhil_rt::errln!(
            "note: started by hand (--standalone): this drive binds the first controller that \
             activates it, whichever process of the user that is; under flexhil run it hears \
             only the run's own ports"
        );
    }
    // what the drive has once configured: a drive that set its own scheduler is told as it is
    let granted = o
        .rt_granted
        .as_ref()
        .map(|g| flexhil_rt::RtGranted::measure(g.mlockall, g.dma_latency_us, g.refused.clone()));
    let mut host = Host::new(o);
    if D::SCENARIO_PLANT {
        host.capabilities |= capability::SCENARIO_PLANT;
    }
    let period = o.period_ns.max(1);
    for &errno in &o.rt_refused_errno {
        ports.emit(EventKind::RtRefused, errno, 0.0);
    }
    ports.emit(EventKind::Ready, host.capabilities, 0.0);
    let t0 = flexhil_rt::now_ns() + period;
    let end_ns = o
        .duration_s
        .map(|d| t0.saturating_add((d * 1e9).min(u64::MAX as f64 / 2.0) as u64));
    let mut result = Ok(());
    while !o.stop.load(Ordering::Relaxed) {
        let deadline = t0.saturating_add(host.next_cycle().saturating_mul(period));
        if end_ns.is_some_and(|e| deadline >= e) {
            break;
        }
        // the drive's wake, checked against the clock (a bad one replaced by the clock's)
        let reported = drive.wait_next_cycle(deadline);
        let wake = host
            .guards
            .wake(host.seq, deadline, reported, host.prev_wake);
        if let Err(e) = host.cycle(drive, &mut ports, deadline, wake) {
            result = Err(e);
            break;
        }
    }
    drive.deactivate();
    ports.announce_stop();
    for line in host.fault_lines(drive.name()) {
        flexhil_rt::errln!("{line}");
    }
    let mut report = host.report(drive.name());
    if let Some(c) = report.counters.iter_mut().find(|c| c.0 == "send_failures") {
        c.1 += ports.events.failures();
    }
    if let Some(dir) = &o.out {
        let path = dir.join(flexhil_rt::run_files::TIMING_DRIVER);
        let mut value = serde_json::to_value(&report).expect("reports serialise");
        if let Some(g) = &granted {
            value["realtime"] = serde_json::to_value(g).expect("records serialise");
        }
        let text = serde_json::to_string_pretty(&value).expect("reports serialise");
        flexhil_rt::write_atomic(&path, text.as_bytes())
            .map_err(|source| HostError::Io { path, source })?;
    }
    // the last process of a domain to leave removes what is left of it (a killed launcher's
    // node, the `global_mgmt` counter); with a live peer it touches nothing
    drop(ports);
    let _ = flexhil_wire::domain::clean(&o.domain);
    result.map(|_| report)
}

/// A driver's last line on stderr: its cycles, misses and skipped cycles, and how many of the
/// misses were cycles of the safe action (a drive left without a controller misses every
/// cycle, as the contract counts them), for a period of `period_ns`.
pub fn end_line(report: &TimingReport, period_ns: u64) -> String {
    let safe = report.counter("safe_action_cycles");
    let why = if safe > 0 {
        format!(
            " ({safe} of them cycles of the safe action: no on-time command for {:.1} s in all)",
            safe as f64 * period_ns as f64 * 1e-9
        )
    } else {
        String::new()
    };
    format!(
        "{}: {} cycles, {} deadline misses{why}, {} skipped",
        report.process, report.ticks, report.deadline_misses, report.skipped_ticks
    )
}

/// What the cycle's command selection found.
struct Taken {
    /// The torque of the valid command that answers the last sample.
    on_time: Option<[f64; 2]>,
    /// Such a command was refused as non-finite.
    refused: bool,
    /// The publisher of the command that answered (valid or not).
    origin: Option<u128>,
    /// The first valid command of another publisher that answers the last sample.
    foreign_on_time: Option<([f64; 2], u128)>,
}

/// The valid command that answers `expected`, from everything received since the last cycle.
/// Once the drive is bound to a controller (`bound`: its publisher), every other publisher's
/// command is ignored and counted: a second controller or a rogue process cannot drive the arm.
#[inline]
fn take_command(
    sub: &Subscriber<Ipc, TorqueCommandSample, ()>,
    expected: Option<u64>,
    bound: Option<u128>,
    takeover_open: bool,
    wake: u64,
    st: &mut Stats,
    events: &mut Events,
) -> Taken {
    let mut found: Option<(TorqueCommandSample, u128)> = None;
    let mut foreign_on_time = None;
    loop {
        let c = match sub.receive() {
            Ok(Some(c)) => c,
            Ok(None) => break,
            Err(_) => {
                st.receive_failures += 1;
                break;
            }
        };
        // a process the run did not start is never heard, whatever it sends and when
        if !st.peers.hears(c.origin().value()) {
            st.outside += 1;
            continue;
        }
        if c.version != WIRE_VERSION {
            st.version_mismatches += 1;
            events.emit(EventKind::VersionMismatch, 0, c.version as f64);
            continue;
        }
        let origin = c.origin().value();
        if bound.is_some_and(|b| b != origin) {
            let valid = c.tau_n_m.iter().all(|t| t.is_finite());
            if expected == Some(c.answers_seq) && valid && foreign_on_time.is_none() {
                foreign_on_time = Some((c.tau_n_m, origin));
            }
            // while the bound controller is silent, an on-time stranger is a candidate to
            // take over (a restarted controller), not a rogue
            if !takeover_open {
                st.foreign += 1;
            }
        } else if expected == Some(c.answers_seq) && found.is_none() {
            found = Some((*c, origin));
        } else {
            st.ignored += 1;
        }
    }
    let Some((c, origin)) = found else {
        return Taken {
            on_time: None,
            refused: false,
            origin: None,
            foreign_on_time,
        };
    };
    st.cmd_age.record(wake.saturating_sub(c.t_send_ns));
    let finite = c.tau_n_m.iter().all(|t| t.is_finite());
    if !finite {
        st.refused += 1;
        events.emit(EventKind::CommandRefused, 0, c.answers_seq as f64);
    }
    Taken {
        on_time: finite.then_some(c.tau_n_m),
        refused: !finite,
        origin: Some(origin),
        foreign_on_time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_core::deadline::DeadlinePolicy;

    fn stats() -> Stats {
        Stats {
            lateness: Series::new("a"),
            compute: Series::new("b"),
            drive: Series::new("b2"),
            cycle: Series::new("c"),
            cmd_age: Series::new("d"),
            skipped: 0,
            version_mismatches: 0,
            ignored: 0,
            foreign: 0,
            refused: 0,
            outside: 0,
            receive_failures: 0,
            send_failures: 0,
            peers: Peers::new(Hearing::Anyone),
        }
    }

    /// Under a launcher, a process it did not start is never heard: not at start-up, not
    /// during the safe action (where a restarted controller of the run may take over).
    #[test]
    fn a_process_the_launcher_did_not_start_is_never_heard() {
        let d = format!("hto{}", std::process::id());
        let node = ports::node(&d, "test").unwrap();
        let sub = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16).unwrap();
        let rogue = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let mut events = Events::new(&node, Source::Plant).unwrap();
        // a "launcher" this test process does not descend from
        let mut other = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let mut st = stats();
        st.peers = Peers::new(Hearing::Run {
            launcher_pid: other.id(),
        });
        for open in [false, true] {
            ports::send(&rogue, cmd(3, [5.0, -5.0])).unwrap();
            let t = take_command(&sub, Some(3), None, open, 0, &mut st, &mut events);
            assert_eq!((t.on_time, t.origin), (None, None));
            assert!(t.foreign_on_time.is_none());
        }
        assert_eq!(st.outside, 2);
        assert_eq!(st.peers.last_outsider_pid(), std::process::id());
        // the same commands under our own pid as the launcher's: heard
        st.peers = Peers::new(Hearing::Run {
            launcher_pid: std::process::id(),
        });
        ports::send(&rogue, cmd(4, [1.0, 2.0])).unwrap();
        let t = take_command(&sub, Some(4), None, false, 0, &mut st, &mut events);
        assert_eq!(t.on_time, Some([1.0, 2.0]));
        other.kill().unwrap();
        other.wait().unwrap();
        drop((sub, rogue, events, node));
        flexhil_wire::domain::clean(&d).unwrap();
    }

    fn cmd(answers_seq: u64, tau_n_m: [f64; 2]) -> TorqueCommandSample {
        TorqueCommandSample {
            version: WIRE_VERSION,
            answers_seq,
            tau_n_m,
            ..Default::default()
        }
    }

    /// The rogue cases, in process: stale, future and duplicate answers, a second
    /// publisher's on-time, forged and NaN commands, a NaN from the bound controller.
    #[test]
    fn the_command_answering_the_expected_sample_is_taken_whatever_else_arrives() {
        let d = format!("ht{}", std::process::id());
        let node = ports::node(&d, "test").unwrap();
        let sub = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16).unwrap();
        let good = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let rogue = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let mut events = Events::new(&node, Source::Plant).unwrap();
        let mut st = stats();

        // unbound: the answer to 7, then a stale, a future and a duplicate answer after it
        for c in [
            cmd(7, [1.0, 2.0]),
            cmd(5, [0.0; 2]),
            cmd(9, [0.0; 2]),
            cmd(7, [3.0, 4.0]),
        ] {
            ports::send(&good, c).unwrap();
        }
        let t = take_command(&sub, Some(7), None, false, 0, &mut st, &mut events);
        assert_eq!(t.on_time, Some([1.0, 2.0]));
        assert_eq!(st.ignored, 3);
        let bound = t.origin.unwrap();

        // bound: a second publisher's on-time, forged (huge) and NaN commands are ignored
        ports::send(&rogue, cmd(8, [9.0, 9.0])).unwrap();
        ports::send(&rogue, cmd(8, [1e6, -1e6])).unwrap();
        ports::send(&rogue, cmd(8, [f64::NAN, 0.0])).unwrap();
        ports::send(&good, cmd(8, [5.0, 6.0])).unwrap();
        let t = take_command(&sub, Some(8), Some(bound), false, 0, &mut st, &mut events);
        assert_eq!(t.on_time, Some([5.0, 6.0]));
        assert_eq!(t.origin, Some(bound));
        assert_eq!(st.foreign, 3);
        assert!(t.foreign_on_time.is_some_and(|(tau, _)| tau == [9.0, 9.0]));

        // the bound controller's own NaN and infinity: refused, not applied
        ports::send(&good, cmd(9, [f64::NAN, 0.0])).unwrap();
        let t = take_command(&sub, Some(9), Some(bound), false, 0, &mut st, &mut events);
        assert_eq!((t.on_time, t.refused), (None, true));
        ports::send(&good, cmd(10, [0.0, f64::INFINITY])).unwrap();
        let t = take_command(&sub, Some(10), Some(bound), false, 0, &mut st, &mut events);
        assert_eq!((t.on_time, t.refused), (None, true));
        assert_eq!(st.refused, 2);

        // while the safe action holds, an on-time stranger is a candidate, not counted foreign
        ports::send(&rogue, cmd(11, [1.0, 1.0])).unwrap();
        let t = take_command(&sub, Some(11), Some(bound), true, 0, &mut st, &mut events);
        assert_eq!(t.on_time, None);
        assert!(t.foreign_on_time.is_some());
        assert_eq!(st.foreign, 3);

        drop((sub, good, rogue, events, node));
        flexhil_wire::domain::clean(&d).unwrap();
        assert!(flexhil_wire::domain::files(&d).is_empty());
    }

    /// A drive whose `read` fails with an encoder fault from cycle `fail_at` until reset.
    struct Faulty {
        cycle: u64,
        fail_at: u64,
        failed: bool,
        written: Vec<[f64; 2]>,
        safe_stops: u32,
    }

    impl Drive for Faulty {
        type Error = std::convert::Infallible;
        fn name(&self) -> &'static str {
            "faulty"
        }
        fn activate(&mut self) -> Result<(), Self::Error> {
            Ok(())
        }
        fn write(&mut self, tau: [f64; 2], _: CommandOutcome) -> Result<(), Fault> {
            self.written.push(tau);
            Ok(())
        }
        fn hold(&mut self) {}
        fn read(&mut self) -> Result<Measurement, Fault> {
            self.cycle += 1;
            if self.cycle == self.fail_at {
                self.failed = true;
            }
            if self.failed {
                return Err(Fault {
                    code: FaultCode::Encoder,
                    detail: 0x7305,
                });
            }
            Ok(Measurement {
                theta_rad: [self.cycle as f64, 0.0],
                ..Measurement::default()
            })
        }
        fn safe_stop(&mut self) {
            self.safe_stops += 1;
        }
        fn reset_fault(&mut self) -> Result<(), Fault> {
            self.failed = false;
            Ok(())
        }
    }

    /// The fault path in process: the fault cycle's sample already says fault (command not
    /// applied, the code, the last good reading), the drive is stopped once, nothing is
    /// written while in fault whatever commands come, a reset request makes it inactive, and
    /// only `activation_ticks` on-time commands make it active again.
    #[test]
    fn a_read_fault_stops_the_drive_on_its_cycle_until_a_reset_and_a_new_activation() {
        let d = format!("hf{}", std::process::id());
        let o = DriverOptions {
            domain: d.clone(),
            period_ns: 1_000_000,
            policy: DeadlinePolicy::default(),
            activation_ticks: 3,
            duration_s: None,
            out: None,
            stop: Arc::new(AtomicBool::new(false)),
            test_faults: false,
            hearing: Hearing::Anyone,
            rt_refused_errno: Vec::new(),
            rt_granted: None,
        };
        let mut host = Host::new(&o);
        let mut p = HostPorts::open(&d, "faulty", false).unwrap();
        let node = ports::node(&d, "test").unwrap();
        let commands = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let mut operator = Events::new(&node, Source::Launcher).unwrap();
        let mut drive = Faulty {
            cycle: 0,
            fail_at: 10,
            failed: false,
            written: Vec::new(),
            safe_stops: 0,
        };
        let mut samples = Vec::new();
        let step = |host: &mut Host, p: &mut HostPorts, drive: &mut Faulty, k: u64| {
            let s = host.cycle(drive, p, k * 1_000_000, k * 1_000_000).unwrap();
            // the controller answers every sample at once with 1 N·m
            ports::send(&commands, cmd(s.seq, [1.0, 1.0])).unwrap();
            s
        };
        for k in 0..20 {
            samples.push(step(&mut host, &mut p, &mut drive, k));
        }
        let states: Vec<u32> = samples.iter().map(|s| s.drive_state).collect();
        assert_eq!(&states[..3], &[1, 1, 1]);
        assert_eq!(&states[3..9], &[2; 6]);
        let f = samples[9];
        assert_eq!(
            (f.drive_state, f.command, f.fault_code, f.fault_detail),
            (3, 0, FaultCode::Encoder as u32, 0x7305),
            "the fault cycle's sample"
        );
        assert_eq!(f.theta_rad[0], 9.0, "the last good reading");
        assert!(samples[9..]
            .iter()
            .all(|s| s.drive_state == 3 && s.command == 0));
        assert_eq!(drive.written.len(), 7, "nothing written while in fault");
        assert_eq!(drive.safe_stops, 1);
        operator.emit(EventKind::ResetRequest, 0, 0.0);
        for k in 20..26 {
            samples.push(step(&mut host, &mut p, &mut drive, k));
        }
        let after: Vec<(u32, u32, u32)> = samples[20..]
            .iter()
            .map(|s| (s.drive_state, s.command, s.fault_code))
            .collect();
        // reset at cycle 20 (its command is the first of three), active at the third
        assert_eq!(
            after,
            [
                (1, 0, 0),
                (1, 0, 0),
                (2, 1, 0),
                (2, 1, 0),
                (2, 1, 0),
                (2, 1, 0)
            ]
        );
        let r = host.report("faulty");
        assert_eq!(r.counter("drive_faults"), 1);
        assert_eq!(r.counter("fault_resets"), 1);
        assert_eq!(r.counter("activations"), 2);
        drop((p, commands, operator, node));
        flexhil_wire::domain::clean(&d).unwrap();
    }
}
