//! Processes in the run's domain that the launcher did not start: every port on the run's
//! services is listed (iceoryx2's dynamic service configuration) while the run goes on, and
//! each one whose process does not descend from the launcher is kept with its pid and program.
//! A publisher (or doorbell notifier) among them is a fault of the run; a subscriber is an
//! observer, normal, and only named.

use flexhil_wire::channels::ChannelKind;
use flexhil_wire::peers::{descends_from, pid_of};
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventSample, GroundTruthSample, SensorSample, ShadowSample, TelemetrySample,
    TorqueCommandSample,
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

/// One channel of the run, open for listing its ports.
enum Watched {
    Sensor(PubSubFactory<Ipc, SensorSample, ()>),
    Command(PubSubFactory<Ipc, TorqueCommandSample, ()>),
    Telemetry(PubSubFactory<Ipc, TelemetrySample, ()>),
    Truth(PubSubFactory<Ipc, GroundTruthSample, ()>),
    Events(PubSubFactory<Ipc, EventSample, ()>),
    Shadow(PubSubFactory<Ipc, ShadowSample, ()>),
}

impl Watched {
    /// `kind`'s service, opened on `node`.
    fn open(node: &Node<Ipc>, kind: ChannelKind) -> Result<Self, PortError> {
        let t = kind.topic();
        Ok(match kind {
            ChannelKind::Sensor => Watched::Sensor(ports::service(node, t)?),
            ChannelKind::Command => Watched::Command(ports::service(node, t)?),
            ChannelKind::Telemetry => Watched::Telemetry(ports::service(node, t)?),
            ChannelKind::Truth => Watched::Truth(ports::service(node, t)?),
            ChannelKind::Events => Watched::Events(ports::service(node, t)?),
            ChannelKind::Shadow => Watched::Shadow(ports::service(node, t)?),
        })
    }

    /// Every port of the channel: `(port id, topic, publishes)`.
    fn list(&self, name: &'static str, out: &mut Vec<(u128, &'static str, bool)>) {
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
        match self {
            Watched::Sensor(f) => pubsub(f, name, out),
            Watched::Command(f) => pubsub(f, name, out),
            Watched::Telemetry(f) => pubsub(f, name, out),
            Watched::Truth(f) => pubsub(f, name, out),
            Watched::Events(f) => pubsub(f, name, out),
            Watched::Shadow(f) => pubsub(f, name, out),
        }
    }
}

/// The run's services, open for listing their ports.
pub struct Watch {
    launcher_pid: u32,
    /// Every channel of the contract's table the run carries, with its topic.
    channels: Vec<(&'static str, Watched)>,
    doorbell: EventFactory<Ipc>,
    /// Verdicts on pids seen (in the run or not): each pid's parent chain is read once.
    seen: Vec<(u32, bool)>,
    /// Everyone found so far, in the order found.
    pub found: Vec<Outsider>,
}

impl Watch {
    /// Open the run's services on the launcher's node: the channels of the contract's table
    /// a HIL run carries (`shadow`: with the shadow plant's), and the doorbell.
    pub fn new(node: &Node<Ipc>, shadow: bool) -> Result<Self, PortError> {
        let channels = flexhil_wire::channels::of_run(true, shadow)
            .map(|c| Ok((c.topic, Watched::open(node, c.kind)?)))
            .collect::<Result<_, PortError>>()?;
        Ok(Watch {
            launcher_pid: std::process::id(),
            channels,
            doorbell: ports::event_service(node, service::SENSOR_READY)?,
            seen: Vec::new(),
            found: Vec::new(),
        })
    }

    /// List every port of the run's services once; new outsiders are added to `found`.
    pub fn scan(&mut self) {
        let mut ports: Vec<(u128, &'static str, bool)> = Vec::new();
        for (topic, c) in &self.channels {
            c.list(topic, &mut ports);
        }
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
