//! Nodes and ports of a domain, all opened with the same QoS so that any process may come
//! first. Every node and wait set is built with iceoryx2's signal handling disabled: the
//! processes own SIGINT/SIGTERM through `ctrlc`.

use crate::{ipc_err, HilError};
use flexhil_wire::{domain_config, EventKind, EventSample, Source, WIRE_VERSION};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::fmt::Debug;

/// The deepest buffer any subscriber may ask for (the recorder's: 1 s of samples at 1 kHz,
/// a hundred of its 10 ms polls).
pub const MAX_BUFFER: usize = 1024;

/// A node of the domain, named for the process, with signal handling disabled.
pub fn node(domain: &str, name: &str) -> Result<Node<ipc::Service>, HilError> {
    let config = domain_config(domain)?;
    let node_name = NodeName::new(name).map_err(ipc_err(format!("node name {name}")))?;
    NodeBuilder::new()
        .config(&config)
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc_err(format!("creating node {name} in domain {domain}")))
}

/// A wait set with signal handling disabled.
pub fn waitset() -> Result<WaitSet<ipc::Service>, HilError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc_err("creating the wait set"))
}

/// Open (or create) the publish–subscribe service `name` for `T`.
pub fn service<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PortFactory<ipc::Service, T, ()>, HilError> {
    let sn = ServiceName::new(name).map_err(ipc_err(format!("service name {name}")))?;
    node.service_builder(&sn)
        .publish_subscribe::<T>()
        .subscriber_max_buffer_size(MAX_BUFFER)
        .history_size(0)
        .max_subscribers(8)
        .max_publishers(4)
        .max_nodes(16)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(ipc_err(format!(
            "opening service {name} (a peer with another wire version fails here)"
        )))
}

/// A publisher on `name`.
pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, HilError> {
    service::<T>(node, name)?
        .publisher_builder()
        .max_loaned_samples(2)
        .create()
        .map_err(ipc_err(format!("creating a publisher on {name}")))
}

/// A subscriber on `name` holding up to `buffer` unread samples (older ones are overwritten).
pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
    buffer: usize,
) -> Result<Subscriber<ipc::Service, T, ()>, HilError> {
    service::<T>(node, name)?
        .subscriber_builder()
        .buffer_size(buffer.min(MAX_BUFFER))
        .create()
        .map_err(ipc_err(format!("creating a subscriber on {name}")))
}

/// The event service `name` (the "a sample is ready" doorbell).
pub fn event_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, HilError> {
    let sn = ServiceName::new(name).map_err(ipc_err(format!("service name {name}")))?;
    node.service_builder(&sn)
        .event()
        .max_nodes(16)
        .max_listeners(4)
        .max_notifiers(4)
        .open_or_create()
        .map_err(ipc_err(format!("opening event service {name}")))
}

/// Publish `value` in place (`loan_uninit().write_payload(..)`): no heap allocation.
#[inline]
pub fn send<T: Debug + ZeroCopySend + Copy + 'static>(
    p: &Publisher<ipc::Service, T, ()>,
    value: T,
) -> Result<(), HilError> {
    let s = p.loan_uninit().map_err(ipc_err("loaning a sample"))?;
    s.write_payload(value)
        .send()
        .map_err(ipc_err("sending a sample"))?;
    Ok(())
}

/// Lifecycle and fault events of one process.
pub struct Events {
    publisher: Publisher<ipc::Service, EventSample, ()>,
    source: Source,
    seq: u64,
}

impl Events {
    /// Events published by `source`.
    pub fn new(node: &Node<ipc::Service>, source: Source) -> Result<Self, HilError> {
        Ok(Events {
            publisher: publisher(node, flexhil_wire::service::EVENTS)?,
            source,
            seq: 0,
        })
    }

    /// Publish one event (best effort: a full or absent audience is not an error).
    pub fn emit(&mut self, kind: EventKind, code: u32, value: f64) {
        self.seq += 1;
        let e = EventSample {
            version: WIRE_VERSION,
            source: self.source as u32,
            kind: kind as u32,
            code,
            seq: self.seq,
            t_mono_ns: flexhil_rt::now_ns(),
            value,
        };
        let _ = send(&self.publisher, e);
    }
}
