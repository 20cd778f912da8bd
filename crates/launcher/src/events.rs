//! What the launcher hears of the run while it goes: the events of the run's processes,
//! counted by kind (a killed process writes no report, so these counts are the floor of the
//! summary's), the drive's fault episodes in order, and the last samples for the status line.

use crate::identity::Registry;
use crate::outsiders::{self, Outsider};
use flexhil_wire::ports::PortError;
use flexhil_wire::{service, EventKind, EventSample, SensorSample, Source, TelemetrySample};
use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc::Service as Ipc;
use std::sync::Arc;

/// Events of a run, by kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventCounts {
    /// `SafeAction` events.
    pub safe_actions: u64,
    /// `PlantSilent` events (the controller's watchdog).
    pub plant_silent: u64,
    /// `CommandRefused` events (non-finite commands).
    pub commands_refused: u64,
    /// `VersionMismatch` events.
    pub version_mismatches: u64,
    /// `DeadlineMiss` events.
    pub deadline_misses: u64,
    /// `Deactivated` events into the fault state (the drive's own fault, e.g. a numerical
    /// fault of the emulator).
    pub drive_faults: u64,
    /// CLOCK_MONOTONIC of every controller `Ready`, ns.
    pub controller_ready_ns: Vec<u64>,
    /// CLOCK_MONOTONIC of every take-over by a new controller (`Activated`, code 1), ns.
    pub takeover_ns: Vec<u64>,
    /// CLOCK_MONOTONIC of the driver's `Ready`, ns (the origin of the fault log's times).
    pub driver_ready_ns: Option<u64>,
    /// The drive's faults, resets and re-activations, in order.
    pub fault_log: Vec<FaultNote>,
    /// Ticks the driver skipped, from its samples: the growth of `tick` beyond that of `seq`
    /// between the first and the last sample the launcher saw (whatever the driver reports).
    pub skipped_from_ticks: u64,
    /// CLOCK_MONOTONIC of the run's t = 0 (the first active sample's stamp − its `t_s`), ns.
    pub t0_mono_ns: Option<u64>,
    /// The live parameter changes the controller applied and those refused, in order.
    pub parameter_log: Vec<ParameterNote>,
}

/// A live parameter change, as the launcher heard it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterNote {
    /// CLOCK_MONOTONIC, ns: an applied change's first sensor sample, a refusal's moment.
    pub t_ns: u64,
    /// The parameter's code (`flexhil_wire::parameter`; 0: no live parameter's name).
    pub code: u32,
    /// The value set, or refused.
    pub value: f64,
    /// Applied (`ParameterSet`), or refused (`ParameterRefused`).
    pub applied: bool,
}

/// One step of a drive's fault episode, as the launcher heard it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultNote {
    /// CLOCK_MONOTONIC, ns.
    pub t_ns: u64,
    /// What happened.
    pub what: FaultStep,
}

/// See [`FaultNote`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultStep {
    /// The drive faulted (torque off).
    Fault(flexhil_wire::Fault),
    /// A reset request cleared it (the drive inactive).
    Reset,
    /// The drive activated again after the reset.
    Reactivated,
}

impl EventCounts {
    pub(crate) fn see(&mut self, e: &EventSample) {
        match EventKind::from_code(e.kind) {
            Some(EventKind::SafeAction) => self.safe_actions += 1,
            Some(EventKind::PlantSilent) => self.plant_silent += 1,
            Some(EventKind::CommandRefused) => self.commands_refused += 1,
            Some(EventKind::VersionMismatch) => self.version_mismatches += 1,
            Some(EventKind::DeadlineMiss) => self.deadline_misses += 1,
            Some(EventKind::Deactivated) if e.code == flexhil_wire::DriveState::Fault as u32 => {
                self.drive_faults += 1
            }
            Some(EventKind::Ready) if e.source == Source::Controller as u32 => {
                self.controller_ready_ns.push(e.t_mono_ns)
            }
            Some(EventKind::Activated) if e.code == 1 => self.takeover_ns.push(e.t_mono_ns),
            Some(EventKind::Ready) if e.source == Source::Plant as u32 => {
                self.driver_ready_ns.get_or_insert(e.t_mono_ns);
            }
            Some(EventKind::DriveFault) if e.source == Source::Plant as u32 => {
                let code = flexhil_wire::FaultCode::from_code(e.code);
                self.note(
                    e.t_mono_ns,
                    FaultStep::Fault(flexhil_wire::Fault {
                        code: code.unwrap_or(flexhil_wire::FaultCode::Other),
                        detail: e.value as u32,
                    }),
                )
            }
            Some(EventKind::FaultReset) => self.note(e.t_mono_ns, FaultStep::Reset),
            Some(k @ (EventKind::ParameterSet | EventKind::ParameterRefused)) => {
                self.parameter_log.push(ParameterNote {
                    t_ns: e.t_mono_ns,
                    code: e.code,
                    value: e.value,
                    applied: k == EventKind::ParameterSet,
                })
            }
            Some(EventKind::Activated) if e.code == 2 => {
                self.note(e.t_mono_ns, FaultStep::Reactivated)
            }
            _ => {}
        }
    }

    /// The live parameter changes in plain words, one line each, in the run's t (from `t0`):
    /// "at 3.214 s the force set-point was set to 12 N", or why a change was refused (as
    /// `scenario`, the run's, refuses it).
    pub fn parameter_lines(
        &self,
        t0_ns: Option<u64>,
        scenario: Option<&flexhil_scenario::config::Scenario>,
    ) -> Vec<String> {
        let at = |t: u64| match t0_ns {
            Some(t0) if t >= t0 => format!("at {:.3} s", (t - t0) as f64 * 1e-9),
            _ => "before the drive activated".to_string(),
        };
        self.parameter_log
            .iter()
            .map(|n| {
                let what = flexhil_scenario::config::live::change_words(
                    n.code, n.value, n.applied, scenario,
                );
                format!("{} {what}", at(n.t_ns))
            })
            .collect()
    }

    fn note(&mut self, t_ns: u64, what: FaultStep) {
        self.fault_log.push(FaultNote { t_ns, what });
    }

    /// The fault log in plain words, one line per fault episode, in the run's t (from `t0`,
    /// CLOCK_MONOTONIC ns; without it from the driver's `Ready`, said so).
    pub fn fault_lines(&self, t0_ns: Option<u64>) -> Vec<String> {
        let (t0, label) = match t0_ns {
            Some(t) => (t, "t = "),
            None => (self.driver_ready_ns.unwrap_or(0), "the driver's start + "),
        };
        let at = |t: u64| format!("{label}{:.3} s", (t as i128 - t0 as i128) as f64 * 1e-9);
        let mut lines: Vec<String> = Vec::new();
        for n in &self.fault_log {
            match n.what {
                FaultStep::Fault(f) => {
                    lines.push(format!("drive fault at {}: {f}; torque off", at(n.t_ns)))
                }
                FaultStep::Reset => match lines.last_mut() {
                    Some(l) => l.push_str(&format!("; reset at {}", at(n.t_ns))),
                    None => lines.push(format!("fault reset at {}", at(n.t_ns))),
                },
                FaultStep::Reactivated => {
                    if let Some(l) = lines.last_mut() {
                        l.push_str(&format!(", active again at {}", at(n.t_ns)));
                    }
                }
            }
        }
        if let (Some(l), Some(FaultStep::Fault(_))) =
            (lines.last_mut(), self.fault_log.last().map(|n| n.what))
        {
            l.push_str(" until the end of the run (never reset)");
        }
        lines
    }
}

/// The launcher's ears on the domain: its own node, subscribed to the events, the sensor
/// samples and the telemetry, and watching for processes it did not start.
pub(crate) struct Listener {
    node: Node<Ipc>,
    events: Subscriber<Ipc, EventSample, ()>,
    sensor: Subscriber<Ipc, SensorSample, ()>,
    telemetry: Subscriber<Ipc, TelemetrySample, ()>,
    watch: outsiders::Watch,
    /// Pids of processes that sent operator requests (`flexhil fault`).
    requesters: Vec<u32>,
    /// Only the run's own processes' ports count (the identity links' account).
    ids: Arc<Registry>,
    /// The run's domain.
    domain: String,
    /// The events heard so far.
    pub counts: EventCounts,
    /// The latest figures for the status line.
    pub latest: Latest,
    /// `(seq, tick)` of the first and the last sensor sample heard.
    first_sample: Option<(u64, u64)>,
    last_sample: Option<(u64, u64)>,
}

/// The latest figures of the loop, for the live status line.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Latest {
    /// Sensor samples so far (the last `seq` + 1).
    pub ticks: u64,
    /// Tracking errors `e1`, `e2`, rad.
    pub e_rad: [f64; 2],
    /// The controller's tip-force estimate, N.
    pub force_n: f64,
}

/// What the listener heard in all, once the run is over.
pub(crate) struct Heard {
    /// The events, with the ticks skipped as the samples' counters say.
    pub counts: EventCounts,
    /// Processes the launcher did not start that published on the run's services.
    pub outsiders: Vec<Outsider>,
    /// Outsiders that only sent operator requests to the driver.
    pub operators: Vec<Outsider>,
    /// Outsiders that only listened.
    pub observers: Vec<Outsider>,
    /// Processes that wrote on a child's identity link and are not that child.
    pub strangers: Vec<crate::identity::Stranger>,
    /// Children heard by their pid (they declared no port).
    pub by_pid: Vec<(u32, &'static str)>,
    /// Processes mapping the run's memory (the kernel's account) that are neither the
    /// run's nor named above by their ports' pid: `(pid, program)`.
    pub hidden: Vec<(u32, String)>,
}

impl Listener {
    /// Subscribe on the launcher's node and open the run's services for watching (`shadow`:
    /// the run has the shadow plant's channel).
    pub fn new(
        node: Node<Ipc>,
        domain: &str,
        shadow: bool,
        ids: Arc<Registry>,
    ) -> Result<Self, PortError> {
        let events = flexhil_wire::ports::subscriber::<EventSample>(&node, service::EVENTS, 4096)?;
        let sensor = flexhil_wire::ports::subscriber::<SensorSample>(&node, service::SENSOR, 64)?;
        let telemetry =
            flexhil_wire::ports::subscriber::<TelemetrySample>(&node, service::TELEMETRY, 64)?;
        for id in [
            events.id().value(),
            sensor.id().value(),
            telemetry.id().value(),
        ] {
            ids.own(id);
        }
        let watch = outsiders::Watch::new(&node, shadow, ids.clone())?;
        Ok(Listener {
            node,
            events,
            sensor,
            telemetry,
            watch,
            requesters: Vec::new(),
            ids,
            domain: domain.to_string(),
            counts: EventCounts::default(),
            latest: Latest::default(),
            first_sample: None,
            last_sample: None,
        })
    }

    /// List the ports of the run's services once (new outsiders are kept).
    pub fn scan(&mut self) {
        self.watch.scan();
    }

    /// The next event from a process of the run, counted (others are skipped: a process the
    /// launcher did not start cannot fake a child's `Ready` or a fault; its operator
    /// requests are kept, and their senders noted).
    pub fn next_event(&mut self) -> Option<EventSample> {
        while let Ok(Some(e)) = self.events.receive() {
            if self.ids.hears(e.origin().value()) {
                self.counts.see(&e);
                return Some(*e);
            }
            if e.is_request() {
                let pid = flexhil_wire::peers::pid_of(e.origin().value());
                if !self.requesters.contains(&pid) {
                    self.requesters.push(pid);
                }
                self.counts.see(&e);
                return Some(*e);
            }
        }
        None
    }

    /// Count every event waiting.
    pub fn drain_events(&mut self) {
        while self.next_event().is_some() {}
    }

    /// Take every sensor sample and telemetry sample waiting: the latest figures, and the
    /// first and last counters for the ticks skipped.
    pub fn drain_samples(&mut self) {
        while let Ok(Some(s)) = self.sensor.receive() {
            if !self.ids.hears(s.origin().value()) {
                continue;
            }
            self.latest.ticks = s.seq + 1;
            if s.drive_state == flexhil_wire::DriveState::Active as u32
                && self.counts.t0_mono_ns.is_none()
                && s.t_s.is_finite()
            {
                self.counts.t0_mono_ns = Some(s.t_mono_ns.saturating_sub((s.t_s * 1e9) as u64));
            }
            self.first_sample.get_or_insert((s.seq, s.tick));
            self.last_sample = Some((s.seq, s.tick));
        }
        while let Ok(Some(t)) = self.telemetry.receive() {
            if !self.ids.hears(t.origin().value()) {
                continue;
            }
            self.latest.e_rad = t.e_rad;
            self.latest.force_n = t.force_estimate_n;
        }
    }

    /// The last events and the last look at the domain, then close the ports: an outsider
    /// that only sent operator requests on the events service is an operator.
    pub fn finish(mut self) -> Heard {
        self.drain_events();
        self.watch.scan();
        let (outsiders, observers) = (self.watch.publishers(), self.watch.observers());
        let requesters = std::mem::take(&mut self.requesters);
        let hidden = self.hidden(&outsiders, &observers);
        let (operators, outsiders): (Vec<Outsider>, Vec<Outsider>) =
            outsiders.into_iter().partition(|o| {
                requesters.contains(&o.pid) && o.published.iter().all(|s| *s == service::EVENTS)
            });
        let Listener {
            node,
            events,
            sensor,
            telemetry,
            watch,
            mut counts,
            first_sample,
            last_sample,
            ..
        } = self;
        drop((events, sensor, telemetry, watch, node));
        if let (Some((s0, k0)), Some((s1, k1))) = (first_sample, last_sample) {
            counts.skipped_from_ticks = k1.saturating_sub(k0).saturating_sub(s1.saturating_sub(s0));
        }
        let ids = self.ids.clone();
        Heard {
            counts,
            outsiders,
            operators,
            observers,
            strangers: ids.strangers(),
            by_pid: ids.by_pid(),
            hidden,
        }
    }

    /// The processes that map the run's memory and are not the run's, nor named by their
    /// ports' pid among the outsiders and observers (while those are still there).
    fn hidden(&self, outsiders: &[Outsider], observers: &[Outsider]) -> Vec<(u32, String)> {
        let named: Vec<u32> = outsiders
            .iter()
            .chain(observers)
            .filter(|o| o.forged_as.is_none())
            .map(|o| o.pid)
            .collect();
        outsiders::holders(&self.domain)
            .into_iter()
            .filter(|p| self.ids.who(*p).is_none() && !named.contains(p))
            .map(|p| (p, crate::identity::program_of(p)))
            .collect()
    }
}
