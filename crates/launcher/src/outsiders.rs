//! Processes in the run's domain that the launcher did not start: every port on the run's
//! services is listed (iceoryx2's dynamic service configuration) while the run goes on, and
//! each one whose process does not descend from the launcher is kept with its pid and program.
//! A publisher (or doorbell notifier) among them is a fault of the run; a subscriber is an
//! observer, normal, and only named.

use flexhil_wire::peers::{descends_from, pid_of};
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventSample, GroundTruthSample, SensorSample, TelemetrySample, TorqueCommandSample,
};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::collections::BTreeSet;

type Ipc = ipc::Service;

/// A process of the domain the launcher did not start.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outsider {
    /// Its pid.
    pub pid: u32,
    /// Its program and first arguments (from `/proc/<pid>/cmdline`, when it could be read).
    pub program: String,
    /// Services it published on (or rang, for the doorbell).
    pub published: BTreeSet<&'static str>,
    /// Services it subscribed to (or listened on).
    pub subscribed: BTreeSet<&'static str>,
}

impl Outsider {
    /// `pid 1234 (python3 rogue.py)`.
    pub fn name(&self) -> String {
        if self.program.is_empty() {
            format!("pid {}", self.pid)
        } else {
            format!("pid {} ({})", self.pid, self.program)
        }
    }
}

/// The run's services, open for listing their ports.
pub struct Watch {
    launcher_pid: u32,
    sensor: PubSubFactory<Ipc, SensorSample, ()>,
    command: PubSubFactory<Ipc, TorqueCommandSample, ()>,
    telemetry: PubSubFactory<Ipc, TelemetrySample, ()>,
    truth: PubSubFactory<Ipc, GroundTruthSample, ()>,
    events: PubSubFactory<Ipc, EventSample, ()>,
    doorbell: EventFactory<Ipc>,
    /// Verdicts on pids seen (in the run or not): each pid's parent chain is read once.
    seen: Vec<(u32, bool)>,
    /// Everyone found so far, in the order found.
    pub found: Vec<Outsider>,
}

impl Watch {
    /// Open the run's services on the launcher's node.
    pub fn new(node: &Node<Ipc>) -> Result<Self, PortError> {
        Ok(Watch {
            launcher_pid: std::process::id(),
            sensor: ports::service(node, service::SENSOR)?,
            command: ports::service(node, service::COMMAND)?,
            telemetry: ports::service(node, service::TELEMETRY)?,
            truth: ports::service(node, service::TRUTH)?,
            events: ports::service(node, service::EVENTS)?,
            doorbell: ports::event_service(node, service::SENSOR_READY)?,
            seen: Vec::new(),
            found: Vec::new(),
        })
    }

    /// List every port of the run's services once; new outsiders are added to `found`.
    pub fn scan(&mut self) {
        let mut ports: Vec<(u128, &'static str, bool)> = Vec::new();
        fn pubsub<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
            f: &PubSubFactory<Ipc, T, ()>,
            name: &'static str,
            out: &mut Vec<(u128, &'static str, bool)>,
        ) {
            f.dynamic_config().list_publishers(|p| {
                out.push((p.publisher_id.value(), name, true));
                CallbackProgression::Continue
            });
            f.dynamic_config().list_subscribers(|p| {
                out.push((p.subscriber_id.value(), name, false));
                CallbackProgression::Continue
            });
        }
        pubsub(&self.sensor, service::SENSOR, &mut ports);
        pubsub(&self.command, service::COMMAND, &mut ports);
        pubsub(&self.telemetry, service::TELEMETRY, &mut ports);
        pubsub(&self.truth, service::TRUTH, &mut ports);
        pubsub(&self.events, service::EVENTS, &mut ports);
        self.doorbell.dynamic_config().list_notifiers(|n| {
            ports.push((n.notifier_id.value(), service::SENSOR_READY, true));
            CallbackProgression::Continue
        });
        self.doorbell.dynamic_config().list_listeners(|n| {
            ports.push((n.listener_id.value(), service::SENSOR_READY, false));
            CallbackProgression::Continue
        });
        for (id, name, publishes) in ports {
            let pid = pid_of(id);
            let in_run = match self.seen.iter().find(|(p, _)| *p == pid) {
                Some((_, v)) => *v,
                None => {
                    let v = descends_from(pid, self.launcher_pid);
                    self.seen.push((pid, v));
                    v
                }
            };
            if in_run {
                continue;
            }
            let o = match self.found.iter_mut().find(|o| o.pid == pid) {
                Some(o) => o,
                None => {
                    self.found.push(Outsider {
                        pid,
                        program: program_of(pid),
                        published: BTreeSet::new(),
                        subscribed: BTreeSet::new(),
                    });
                    self.found.last_mut().expect("just pushed")
                }
            };
            if publishes {
                o.published.insert(name);
            } else {
                o.subscribed.insert(name);
            }
        }
    }

    /// The outsiders that published (faults of the run).
    pub fn publishers(&self) -> Vec<Outsider> {
        self.found
            .iter()
            .filter(|o| !o.published.is_empty())
            .cloned()
            .collect()
    }

    /// The outsiders that only listened (observers).
    pub fn observers(&self) -> Vec<Outsider> {
        self.found
            .iter()
            .filter(|o| o.published.is_empty())
            .cloned()
            .collect()
    }
}

/// The program of `pid` and its first arguments, at most 60 characters (`""`: unreadable).
pub fn program_of(pid: u32) -> String {
    let Ok(raw) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
        return String::new();
    };
    let mut words = raw
        .split(|b| *b == 0)
        .filter(|w| !w.is_empty())
        .map(|w| String::from_utf8_lossy(w).into_owned());
    let mut s = words
        .next()
        .map(|p| p.rsplit('/').next().unwrap_or(&p).to_string())
        .unwrap_or_default();
    for w in words {
        if s.len() + w.len() > 60 {
            s.push_str(" …");
            break;
        }
        s.push(' ');
        s.push_str(&w);
    }
    s
}
