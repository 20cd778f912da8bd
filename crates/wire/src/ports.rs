//! Opening the contract's services exactly as the contract requires: one set of QoS settings
//! for every process (any may come first), every node and wait set built with iceoryx2's
//! signal handling disabled (the processes own SIGINT/SIGTERM through `ctrlc`), and samples
//! written in place (`loan_uninit().write_payload(..)`).
//!
//! A Rust driver needs nothing else than this module and the sample types: `docs/driver-contract.md`
//! states the same settings for drivers in other languages.
//!
//! A command published and received in one process, through the domain's shared memory:
//!
//! ```
//! use flexhil_wire::{ports, remove_domain_files, service, TorqueCommandSample, WIRE_VERSION};
//!
//! let domain = format!("doc-ports-{}", std::process::id());
//! let node = ports::node(&domain, "doc-controller")?;
//! let publisher = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND)?;
//! let subscriber = ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 4)?;
//! let cmd = TorqueCommandSample {
//!     version: WIRE_VERSION,
//!     seq: 1,
//!     tau_n_m: [0.5, -0.25],
//!     ..TorqueCommandSample::default()
//! };
//! ports::send(&publisher, cmd)?;
//! let got = subscriber.receive()?.expect("the sample just sent");
//! assert_eq!(*got.payload(), cmd);
//! assert!(subscriber.receive()?.is_none(), "one sample, received once");
//! drop((got, subscriber, publisher, node));
//! remove_domain_files(&domain)?;
//! assert!(flexhil_wire::domain_files(&domain).is_empty());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{domain_config, DomainError, EventKind, EventSample, Source, WIRE_VERSION};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::fmt::Debug;

/// The quality of service of every publish–subscribe service of the contract.
pub mod qos {
    /// The deepest buffer any subscriber may ask for (the recorder's: 1 s of samples at
    /// 1 kHz, a hundred of its 10 ms polls).
    pub const MAX_BUFFER: usize = 1024;
    /// History delivered to a late subscriber: none (a late sample is a stale sample).
    pub const HISTORY: usize = 0;
    /// Subscribers per service.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Publishers per service (the events service has one per process: driver, controller,
    /// recorder, shadow, monitor, and a restarted controller's beside its dead predecessor's).
    pub const MAX_PUBLISHERS: usize = 8;
    /// Nodes per service.
    pub const MAX_NODES: usize = 16;
    /// A full subscriber buffer overwrites its oldest sample (the publisher never blocks).
    pub const SAFE_OVERFLOW: bool = true;
    /// Samples a publisher may hold loaned at once.
    pub const MAX_LOANED: usize = 2;
    /// Listeners per event service.
    pub const MAX_LISTENERS: usize = 4;
    /// Notifiers per event service.
    pub const MAX_NOTIFIERS: usize = 4;
}

/// Why a port of the contract could not be opened or used: one variant per operation, each
/// naming the service (or node) and carrying iceoryx2's own error.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// The domain name is not allowed.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// A node or service name was refused by iceoryx2.
    #[error("the name {0:?} is not a valid iceoryx2 name")]
    Name(String),
    /// The node could not be created.
    #[error("creating node {name} in domain {domain}: {source}")]
    Node {
        /// The node's name.
        name: String,
        /// The domain.
        domain: String,
        /// iceoryx2's error.
        source: iceoryx2::node::NodeCreationFailure,
    },
    /// The wait set could not be created.
    #[error("creating the wait set: {0}")]
    WaitSet(#[from] iceoryx2::waitset::WaitSetCreateError),
    /// A publish–subscribe service could not be opened (`IncompatibleTypes`: a peer speaks
    /// another wire version or layout).
    #[error(
        "opening service {service}: {}{}",
        service_failure(source),
        service_hint(source)
    )]
    Service {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
    },
    /// An event service could not be opened.
    #[error("opening event service {service}: {source}")]
    EventService {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::service::builder::event::EventOpenOrCreateError,
    },
    /// A publisher could not be created.
    #[error("creating a publisher on {service}: {source}")]
    Publisher {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::port::publisher::PublisherCreateError,
    },
    /// A subscriber could not be created.
    #[error("creating a subscriber on {service}: {source}")]
    Subscriber {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::port::subscriber::SubscriberCreateError,
    },
    /// A notifier could not be created.
    #[error("creating a notifier on {service}: {source}")]
    Notifier {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::port::notifier::NotifierCreateError,
    },
    /// A listener could not be created.
    #[error("creating a listener on {service}: {source}")]
    Listener {
        /// The service.
        service: &'static str,
        /// iceoryx2's error.
        source: iceoryx2::port::listener::ListenerCreateError,
    },
    /// A port could not be declared to the run's launcher (its identity link).
    #[error("declaring a port of {service} to flexhil run: {source}")]
    Declare {
        /// The service.
        service: &'static str,
        /// Why.
        source: crate::identity::DeclareError,
    },
    /// No sample could be loaned.
    #[error("loaning a sample: {0}")]
    Loan(#[from] iceoryx2::port::LoanError),
    /// A sample could not be sent.
    #[error("sending a sample: {0}")]
    Send(#[from] iceoryx2::port::SendError),
}

/// What a failure to open a service most likely means, for the message.
/// iceoryx2's failure to open or create a publish–subscribe service, in words (its own
/// Display prints the variant's Debug name).
fn service_failure(
    e: &iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
) -> &'static str {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeCreateError as C, PublishSubscribeOpenError as O,
        PublishSubscribeOpenOrCreateError as E,
    };
    match e {
        E::SystemInFlux => "another process creates and removes it over and over",
        E::PublishSubscribeOpenError(o) => match o {
            O::Interrupt => "interrupted by a signal",
            O::DoesNotExist => "it does not exist",
            O::InternalFailure => "iceoryx2 failed internally (a bug or a misconfigured system)",
            O::IncompatibleTypes => "its sample type differs from this process's",
            O::IncompatibleMessagingPattern => "it is not a publish-subscribe service",
            O::IncompatibleAttributes => "its attributes differ from those asked",
            O::DoesNotSupportRequestedMinBufferSize => "its buffers are smaller than asked",
            O::DoesNotSupportRequestedMinHistorySize => "its history is shorter than asked",
            O::DoesNotSupportRequestedMinSubscriberBorrowedSamples => {
                "it lets a subscriber hold fewer samples than asked"
            }
            O::DoesNotSupportRequestedAmountOfPublishers => "it takes fewer publishers than asked",
            O::DoesNotSupportRequestedAmountOfSubscribers => {
                "it takes fewer subscribers than asked"
            }
            O::DoesNotSupportRequestedAmountOfNodes => "it takes fewer processes than asked",
            O::IncompatibleOverflowBehavior => "its overflow behaviour differs from that asked",
            O::InsufficientPermissions => "no permission to open it",
            O::ServiceInCorruptedState => "its shared memory is missing or corrupt",
            O::HangsInCreation => "it is still being created (its creator may have died)",
            O::ExceedsMaxNumberOfNodes => "as many processes as it takes have opened it",
            O::IsMarkedForDestruction => "it is being removed (try again in a moment)",
            O::UnableToCreateServiceTag => "its tag for this process could not be created",
            O::VersionMismatch => "it was created by another version of iceoryx2",
            O::UnableToAcquireTypeDefinition => "its type definition was not found",
            O::InvalidTypeDefinition => "its type definition is invalid",
        },
        E::PublishSubscribeCreateError(c) => match c {
            C::Interrupt => "interrupted by a signal",
            C::ServiceInCorruptedState => "its shared memory is missing or corrupt",
            C::SubscriberBufferMustBeLargerThanHistorySize => {
                "a subscriber's buffer must be at least its history"
            }
            C::AlreadyExists => "it already exists",
            C::InsufficientPermissions => "no permission to create it",
            C::InternalFailure => "iceoryx2 failed internally (a bug or a misconfigured system)",
            C::IsBeingCreatedByAnotherInstance => "another process is creating it",
            C::HangsInCreation => "it is still being created (its creator may have died)",
            C::UnableToCreateServiceTag => "its tag for this process could not be created",
            C::ServiceConfigCouldNotBeCreated => "its configuration could not be written",
            C::UnableToAcquireTypeDefinition => "its type definition was not found",
            C::InvalidTypeDefinition => "its type definition is invalid",
            C::UnableToGenerateUniqueServiceId => "no unique id could be made for it",
        },
    }
}

fn service_hint(
    e: &iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
) -> &'static str {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeCreateError as C, PublishSubscribeOpenError as O,
        PublishSubscribeOpenOrCreateError as E,
    };
    match e {
        E::PublishSubscribeOpenError(O::IncompatibleTypes) => {
            ": a peer speaks another wire version or sample layout"
        }
        E::PublishSubscribeOpenError(O::IncompatibleAttributes)
        | E::PublishSubscribeOpenError(O::IncompatibleOverflowBehavior)
        | E::PublishSubscribeOpenError(O::DoesNotSupportRequestedMinBufferSize)
        | E::PublishSubscribeOpenError(O::DoesNotSupportRequestedAmountOfPublishers)
        | E::PublishSubscribeOpenError(O::DoesNotSupportRequestedAmountOfSubscribers) => {
            ": a peer opened it with other QoS settings (see docs/driver-contract.md)"
        }
        E::PublishSubscribeOpenError(O::HangsInCreation)
        | E::PublishSubscribeCreateError(C::HangsInCreation)
        | E::PublishSubscribeOpenError(O::ServiceInCorruptedState)
        | E::PublishSubscribeCreateError(C::ServiceInCorruptedState) => {
            ": the domain's shared memory is stale or was removed under a live run \
             (`flexhil clean --domain D` once no process of it is alive)"
        }
        E::PublishSubscribeOpenError(O::ExceedsMaxNumberOfNodes)
        | E::PublishSubscribeOpenError(O::DoesNotSupportRequestedAmountOfNodes) => {
            ": too many processes in this domain (is another run using it?)"
        }
        E::PublishSubscribeOpenError(O::InsufficientPermissions)
        | E::PublishSubscribeCreateError(C::InsufficientPermissions) => {
            ": the domain belongs to another user"
        }
        _ => "",
    }
}

/// A node of the domain, named for the process, with signal handling disabled. Refuses a
/// domain whose shared memory belongs to another user, and leaves the domain's files
/// owner-only (`crate::domain::secure`).
pub fn node(domain: &str, name: &str) -> Result<Node<ipc::Service>, PortError> {
    let config = domain_config(domain)?;
    let node_name = NodeName::new(name).map_err(|_| PortError::Name(name.to_string()))?;
    crate::domain::check_owner(domain)?;
    let node = NodeBuilder::new()
        .config(&config)
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|source| PortError::Node {
            name: name.to_string(),
            domain: domain.to_string(),
            source,
        })?;
    crate::domain::secure(domain);
    Ok(node)
}

/// A wait set with signal handling disabled.
pub fn waitset() -> Result<WaitSet<ipc::Service>, PortError> {
    Ok(WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()?)
}

fn service_name(name: &'static str) -> Result<ServiceName, PortError> {
    ServiceName::new(name).map_err(|_| PortError::Name(name.to_string()))
}

/// Open (or create) the publish–subscribe service `name` for `T` with the contract's QoS.
pub fn service<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<PortFactory<ipc::Service, T, ()>, PortError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .subscriber_max_buffer_size(qos::MAX_BUFFER)
        .history_size(qos::HISTORY)
        .max_subscribers(qos::MAX_SUBSCRIBERS)
        .max_publishers(qos::MAX_PUBLISHERS)
        .max_nodes(qos::MAX_NODES)
        .enable_safe_overflow(qos::SAFE_OVERFLOW)
        .open_or_create()
        .map_err(|source| PortError::Service {
            service: name,
            source,
        })
}

/// A publisher on `name`.
pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<Publisher<ipc::Service, T, ()>, PortError> {
    let p = service::<T>(node, name)?
        .publisher_builder()
        .max_loaned_samples(qos::MAX_LOANED)
        .create()
        .map_err(|source| PortError::Publisher {
            service: name,
            source,
        })?;
    declared(name, p.id().value())?;
    Ok(p)
}

/// Declare port `id` of service `name` to the run's launcher, when there is one: the other
/// processes of the run hear it only then (`identity`).
fn declared(name: &'static str, id: u128) -> Result<(), PortError> {
    crate::identity::declare(id).map_err(|source| PortError::Declare {
        service: name,
        source,
    })
}

/// A subscriber on `name` holding up to `buffer` unread samples (older ones are overwritten).
pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &'static str,
    buffer: usize,
) -> Result<Subscriber<ipc::Service, T, ()>, PortError> {
    let s = service::<T>(node, name)?
        .subscriber_builder()
        .buffer_size(buffer.clamp(1, qos::MAX_BUFFER))
        .create()
        .map_err(|source| PortError::Subscriber {
            service: name,
            source,
        })?;
    declared(name, s.id().value())?;
    Ok(s)
}

/// The event service `name` (the "a sample is ready" doorbell).
pub fn event_service(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<EventFactory<ipc::Service>, PortError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_nodes(qos::MAX_NODES)
        .max_listeners(qos::MAX_LISTENERS)
        .max_notifiers(qos::MAX_NOTIFIERS)
        .open_or_create()
        .map_err(|source| PortError::EventService {
            service: name,
            source,
        })
}

/// A notifier on the event service `name`.
pub fn notifier(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<iceoryx2::port::notifier::Notifier<ipc::Service>, PortError> {
    let n = event_service(node, name)?
        .notifier_builder()
        .create()
        .map_err(|source| PortError::Notifier {
            service: name,
            source,
        })?;
    declared(name, n.id().value())?;
    Ok(n)
}

/// A listener on the event service `name`.
pub fn listener(
    node: &Node<ipc::Service>,
    name: &'static str,
) -> Result<iceoryx2::port::listener::Listener<ipc::Service>, PortError> {
    let l = event_service(node, name)?
        .listener_builder()
        .create()
        .map_err(|source| PortError::Listener {
            service: name,
            source,
        })?;
    declared(name, l.id().value())?;
    Ok(l)
}

/// Publish `value` in place (`loan_uninit().write_payload(..)`): no heap allocation of ours.
#[inline]
pub fn send<T: Debug + ZeroCopySend + Copy + 'static>(
    p: &Publisher<ipc::Service, T, ()>,
    value: T,
) -> Result<(), PortError> {
    let s = p.loan_uninit()?;
    s.write_payload(value).send()?;
    Ok(())
}

/// Lifecycle and fault events of one process.
pub struct Events {
    publisher: Publisher<ipc::Service, EventSample, ()>,
    source: Source,
    seq: u64,
    failures: u64,
}

impl Events {
    /// Events published by `source`.
    pub fn new(node: &Node<ipc::Service>, source: Source) -> Result<Self, PortError> {
        Ok(Events {
            publisher: publisher(node, crate::service::EVENTS)?,
            source,
            seq: 0,
            failures: 0,
        })
    }

    /// Publish one event (best effort: a full or absent audience is not an error).
    #[inline]
    pub fn emit(&mut self, kind: EventKind, code: u32, value: f64) {
        self.emit_at(kind, code, value, flexhil_rt::now_ns());
    }

    /// [`Events::emit`] stamped `t_mono_ns` (CLOCK_MONOTONIC, ns): an event about a moment
    /// past, such as the first of a run of samples.
    pub fn emit_at(&mut self, kind: EventKind, code: u32, value: f64, t_mono_ns: u64) {
        self.seq += 1;
        let e = EventSample {
            version: WIRE_VERSION,
            source: self.source as u32,
            kind: kind as u32,
            code,
            seq: self.seq,
            t_mono_ns,
            value,
        };
        if send(&self.publisher, e).is_err() {
            self.failures += 1;
        }
    }

    /// Events that could not be sent (best effort: counted, not retried).
    pub fn failures(&self) -> u64 {
        self.failures
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError as O, PublishSubscribeOpenOrCreateError as E,
    };

    #[test]
    fn a_service_that_cannot_be_opened_is_said_in_words() {
        let e = PortError::Service {
            service: "flexhil/sensor",
            source: E::PublishSubscribeOpenError(O::IncompatibleTypes),
        };
        assert_eq!(
            e.to_string(),
            "opening service flexhil/sensor: its sample type differs from this process's: \
             a peer speaks another wire version or sample layout"
        );
    }
}
