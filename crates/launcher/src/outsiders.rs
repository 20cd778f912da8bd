//! Processes in the run's domain that the launcher did not start: every port on the run's
//! services is listed (iceoryx2's dynamic service configuration) while the run goes on, and
//! each one that no process of the run declared on its identity link is kept with the pid
//! its id claims and that process's program.
//! A publisher (or doorbell notifier) among them is a fault of the run; a subscriber is an
//! observer, normal, and only named.

use crate::identity::{program_of, Registry};
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::peers::pid_of;
use flexhil_wire::ports::{self, PortError};
use flexhil_wire::{
    service, EventSample, GroundTruthSample, ParameterSample, SensorSample, ShadowSample,
    TelemetrySample, TorqueCommandSample,
};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::collections::BTreeSet;
use std::sync::Arc;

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
    /// Its ids claim the pid of this process of the run (the launcher, a child): forged.
    pub forged_as: Option<&'static str>,
}

impl Outsider {
    /// `pid 1234 (python3 rogue.py)`, or for ids that claim a pid of the run, so.
    pub fn name(&self) -> String {
        if let Some(who) = self.forged_as {
            format!(
                "ports whose ids claim pid {}, the run's {who}'s, which never declared them \
                 (forged, or that pid reused since)",
                self.pid
            )
        } else if self.program.is_empty() {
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
    Parameters(PubSubFactory<Ipc, ParameterSample, ()>),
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
            ChannelKind::Parameters => Watched::Parameters(ports::service(node, t)?),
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
            Watched::Parameters(f) => pubsub(f, name, out),
        }
    }
}

/// The run's services, open for listing their ports.
pub struct Watch {
    /// The run's ports, as its identity links declared them.
    ids: Arc<Registry>,
    /// Every channel of the contract's table the run carries, with its topic.
    channels: Vec<(&'static str, Watched)>,
    doorbell: EventFactory<Ipc>,
    /// Ports found that no process of the run had declared when seen: `(id, service,
    /// publishes)`.
    candidates: Vec<(u128, &'static str, bool)>,
    /// The programs of their processes, read while they were there.
    programs: Vec<(u32, String)>,
}

impl Watch {
    /// Open the run's services on the launcher's node: the channels of the contract's table
    /// a HIL run carries (`shadow`: with the shadow plant's), and the doorbell.
    pub fn new(node: &Node<Ipc>, shadow: bool, ids: Arc<Registry>) -> Result<Self, PortError> {
        let channels = flexhil_wire::channels::of_run(true, shadow)
            .map(|c| Ok((c.topic, Watched::open(node, c.kind)?)))
            .collect::<Result<_, PortError>>()?;
        Ok(Watch {
            ids,
            channels,
            doorbell: ports::event_service(node, service::SENSOR_READY)?,
            candidates: Vec::new(),
            programs: Vec::new(),
        })
    }

    /// List every port of the run's services once; the ports not (yet) declared by a
    /// process of the run are kept. A port exists a moment before its owner declares it, so
    /// the verdict waits for [`Watch::publishers`] and [`Watch::observers`], at the end.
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
        for p in ports {
            // a port is the run's only when its process declared it on its link: the pid in
            // the id is the process's own claim
            if !self.ids.hears(p.0) && !self.candidates.contains(&p) {
                self.candidates.push(p);
            }
        }
        self.note_programs();
    }

    /// Every process with a port that no process of the run declared, by the pid its ids
    /// claim, with its program read while it was there.
    fn found(&mut self) -> Vec<Outsider> {
        let mut found: Vec<Outsider> = Vec::new();
        for &(id, name, publishes) in &self.candidates {
            if self.ids.hears(id) {
                continue;
            }
            let pid = pid_of(id);
            let o = match found.iter_mut().find(|o| o.pid == pid) {
                Some(o) => o,
                None => {
                    let program = match self.programs.iter().find(|(p, _)| *p == pid) {
                        Some((_, prog)) => prog.clone(),
                        None => program_of(pid),
                    };
                    found.push(Outsider {
                        pid,
                        program,
                        published: BTreeSet::new(),
                        subscribed: BTreeSet::new(),
                        forged_as: self.ids.who(pid),
                    });
                    found.last_mut().expect("just pushed")
                }
            };
            if publishes {
                o.published.insert(name);
            } else {
                o.subscribed.insert(name);
            }
        }
        found
    }

    /// Read the programs of the processes with undeclared ports now, while they are there.
    fn note_programs(&mut self) {
        for &(id, _, _) in &self.candidates {
            let pid = pid_of(id);
            if !self.ids.hears(id) && !self.programs.iter().any(|(p, _)| *p == pid) {
                self.programs.push((pid, program_of(pid)));
            }
        }
    }

    /// The outsiders that published (faults of the run).
    pub fn publishers(&mut self) -> Vec<Outsider> {
        self.found()
            .into_iter()
            .filter(|o| !o.published.is_empty())
            .collect()
    }

    /// The outsiders that only listened (observers).
    pub fn observers(&mut self) -> Vec<Outsider> {
        self.found()
            .into_iter()
            .filter(|o| o.published.is_empty())
            .collect()
    }
}

/// The processes that map the domain's shared memory, by the kernel's account (`/proc/<pid>/maps`;
/// a process's pid here is its real one, whatever its iceoryx2 ids claim).
pub fn holders(domain: &str) -> Vec<u32> {
    let Ok(prefix) = flexhil_wire::domain_prefix(domain) else {
        return Vec::new();
    };
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    let mut pids = Vec::new();
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(maps) = std::fs::read_to_string(e.path().join("maps")) else {
            continue;
        };
        let mapped = maps.lines().any(|l| {
            l.rsplit_once("/dev/shm/")
                .is_some_and(|(_, f)| flexhil_wire::domain::of_domain(f.trim(), &prefix))
        });
        if mapped {
            pids.push(pid);
        }
    }
    pids
}
