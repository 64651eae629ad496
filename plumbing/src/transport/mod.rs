//! One run's iceoryx2 participation: a node under the run's configuration, and the ports of
//! each service built with the same settings by every process.
//!
//! A service's limits are fixed by whichever process creates it first, so every service kind
//! has exactly one set of settings, here, and every process opens its ports through
//! [`Transport`]. History is used only where a late joiner needs the past (the brief, plans,
//! assignments); radio and clock services keep none, because history delivered at a
//! timing-dependent moment would break lockstep determinism.

use std::fmt::Debug;

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;

use config::ipc::{RunLimits, run_config};
mod error;

use config::services::{BlobTopic, EventTopic, Fanout, ServiceNames, Topic};
pub use config::services::{ServiceKind, ServiceSettings};
use error::Described;
pub use error::{PortKind, TransportError, TransportSource};

/// A publisher of fixed-size messages in this run.
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
/// A subscriber of fixed-size messages in this run.
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;
/// A publisher of byte blobs (serialised map, plans).
pub type BlobPub = Publisher<ipc::Service, [u8], ()>;
/// A subscriber of byte blobs.
pub type BlobSub = Subscriber<ipc::Service, [u8], ()>;
/// A notifier that wakes the listeners of an event service.
pub type Notify = Notifier<ipc::Service>;
/// A listener woken by the notifiers of an event service.
pub type Listen = Listener<ipc::Service>;

/// A process's membership in one run: its node, the run's names and limits.
pub struct Transport {
    node: Node<ipc::Service>,
    names: ServiceNames,
    limits: RunLimits,
}

impl Transport {
    /// Joins run `run` (iceoryx2 root `root`) as node `node_name`, for a swarm of `agents`.
    pub fn join(run: &str, root: &str, agents: usize, node_name: &str) -> Result<Transport, TransportError> {
        Transport::join_with(run, root, RunLimits::for_agents(agents), node_name)
    }

    /// Joins run `run` with `limits`: every process that may create a service of the run
    /// must ask for the same (radio cells sized by the scenario's density limit).
    pub fn join_with(
        run: &str,
        root: &str,
        limits: RunLimits,
        node_name: &str,
    ) -> Result<Transport, TransportError> {
        let config = run_config(run, root, limits)?;
        let node_error = |source: TransportSource| TransportError::Node {
            name: node_name.to_string(),
            source,
        };
        let name = NodeName::new(node_name).map_err(|e| node_error(Box::new(Described(format!("{e:?}")))))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            // Each process handles its own signals; iceoryx2 must not swallow them.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_error(Box::new(e)))?;
        Ok(Transport {
            node,
            names: ServiceNames::new(run),
            limits,
        })
    }

    /// The run's service names.
    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// The iceoryx2 node of this process.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The limits every service of the run has.
    pub fn limits(&self) -> RunLimits {
        self.limits
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        service: &str,
        kind: ServiceKind,
        fanout: Fanout,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        TransportError,
    > {
        let s = kind.settings(&self.limits);
        let l = &self.limits;
        // A radio cell's ports are its vehicles and those of the cells around it, not the swarm.
        let (publishers, subscribers) = match kind {
            ServiceKind::Radio => (l.radio_publishers, l.radio_subscribers),
            _ => fanout.ports(l),
        };
        let name = ServiceName::new(service).map_err(|e| TransportError::service(service, e))?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(s.history)
            .subscriber_max_buffer_size(s.buffer)
            .subscriber_max_borrowed_samples(s.borrowed)
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(l.nodes_for(publishers + subscribers))
            .open_or_create()
            .map_err(|e| TransportError::service(service, e))
    }

    /// A publisher on `topic` and how many publishers the service has with it. Above
    /// `recount_above` the service's dead nodes are cleaned up and the publishers counted
    /// again, so a process that died and is not yet cleaned up does not count.
    pub fn counted_publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
        recount_above: usize,
    ) -> Result<(Pub<T>, usize), TransportError> {
        let service = topic.name();
        let factory = self.pubsub::<T>(service, topic.kind(), topic.fanout())?;
        let publisher = create_port(&factory, publishers_full, || factory.publisher_builder().create())
            .map_err(|e| TransportError::port(service, PortKind::Publisher, e))?;
        let mut count = factory.dynamic_config().number_of_publishers();
        if count > recount_above {
            factory.try_cleanup_dead_nodes();
            count = factory.dynamic_config().number_of_publishers();
        }
        Ok((publisher, count))
    }

    /// A publisher on `topic`.
    pub fn publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Pub<T>, TransportError> {
        let service = topic.name();
        let factory = self.pubsub::<T>(service, topic.kind(), topic.fanout())?;
        create_port(&factory, publishers_full, || factory.publisher_builder().create())
            .map_err(|e| TransportError::port(service, PortKind::Publisher, e))
    }

    /// A subscriber on `topic`.
    pub fn subscriber<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic<T>,
    ) -> Result<Sub<T>, TransportError> {
        let service = topic.name();
        let factory = self.pubsub::<T>(service, topic.kind(), topic.fanout())?;
        create_port(&factory, subscribers_full, || {
            factory.subscriber_builder().create()
        })
        .map_err(|e| TransportError::port(service, PortKind::Subscriber, e))
    }

    fn blob_builder(
        &self,
        service: &str,
        fanout: Fanout,
    ) -> Result<iceoryx2::service::builder::publish_subscribe::Builder<[u8], (), ipc::Service>, TransportError>
    {
        let s = ServiceKind::Blob.settings(&self.limits);
        let (publishers, subscribers) = fanout.ports(&self.limits);
        let name = ServiceName::new(service).map_err(|e| TransportError::service(service, e))?;
        Ok(self
            .node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .history_size(s.history)
            .subscriber_max_buffer_size(s.buffer)
            .subscriber_max_borrowed_samples(s.borrowed)
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(self.limits.nodes_for(publishers + subscribers)))
    }

    fn blob_service(
        &self,
        service: &str,
        fanout: Fanout,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>,
        TransportError,
    > {
        self.blob_builder(service, fanout)?
            .open_or_create()
            .map_err(|e| TransportError::service(service, e))
    }

    /// A subscriber of byte blobs on `service` if another process has created it, `None` if
    /// not yet; never creates the service, so that a process with smaller limits than the
    /// run's (a probe that does not know the swarm size yet) cannot fix them for everyone.
    pub fn existing_blob_subscriber(&self, topic: &BlobTopic) -> Result<Option<BlobSub>, TransportError> {
        let service = topic.name();
        let factory = match self.blob_builder(service, topic.fanout())?.open() {
            Ok(factory) => factory,
            Err(PublishSubscribeOpenError::DoesNotExist) => return Ok(None),
            Err(e) => return Err(TransportError::service(service, e)),
        };
        create_port(&factory, subscribers_full, || {
            factory.subscriber_builder().create()
        })
        .map(Some)
        .map_err(|e| TransportError::port(service, PortKind::Subscriber, e))
    }

    /// A publisher of byte blobs on `topic`, growing as larger blobs are sent.
    pub fn blob_publisher(&self, topic: &BlobTopic, initial_len: usize) -> Result<BlobPub, TransportError> {
        let service = topic.name();
        let factory = self.blob_service(service, topic.fanout())?;
        create_port(&factory, publishers_full, || {
            factory
                .publisher_builder()
                .initial_max_slice_len(initial_len.max(1))
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .create()
        })
        .map_err(|e| TransportError::port(service, PortKind::Publisher, e))
    }

    /// A subscriber of byte blobs on `topic`.
    pub fn blob_subscriber(&self, topic: &BlobTopic) -> Result<BlobSub, TransportError> {
        let service = topic.name();
        let factory = self.blob_service(service, topic.fanout())?;
        create_port(&factory, subscribers_full, || {
            factory.subscriber_builder().create()
        })
        .map_err(|e| TransportError::port(service, PortKind::Subscriber, e))
    }

    fn event(
        &self,
        topic: &EventTopic,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, TransportError> {
        let service = topic.name();
        let name = ServiceName::new(service).map_err(|e| TransportError::service(service, e))?;
        let (notifiers, listeners) = topic.fanout().event_ports(&self.limits);
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(notifiers)
            .max_listeners(listeners)
            .max_nodes(self.limits.nodes_for(notifiers + listeners))
            .open_or_create()
            .map_err(|e| TransportError::service(service, e))
    }

    /// A notifier on event service `topic`.
    pub fn notifier(&self, topic: &EventTopic) -> Result<Notify, TransportError> {
        let service = topic.name();
        let factory = self.event(topic)?;
        create_port(&factory, notifiers_full, || factory.notifier_builder().create())
            .map_err(|e| TransportError::port(service, PortKind::Notifier, e))
    }

    /// A listener on event service `topic`.
    pub fn listener(&self, topic: &EventTopic) -> Result<Listen, TransportError> {
        let service = topic.name();
        let factory = self.event(topic)?;
        create_port(&factory, listeners_full, || factory.listener_builder().create())
            .map_err(|e| TransportError::port(service, PortKind::Listener, e))
    }
}

/// Creates a port with `create`; when the service has no room for it (`full`), removes the
/// service's dead nodes first and tries once more. iceoryx2 no longer looks for dead nodes
/// when a service opens (`ipc::run_config`), so a process that died and is not yet cleaned up
/// may still hold a port's place.
fn create_port<F: PortFactory, P, E>(
    factory: &F,
    full: fn(&E) -> bool,
    create: impl Fn() -> Result<P, E>,
) -> Result<P, E> {
    match create() {
        Err(e) if full(&e) => {
            factory.try_cleanup_dead_nodes();
            create()
        }
        created => created,
    }
}

/// Whether a publisher was refused for want of room.
fn publishers_full(e: &PublisherCreateError) -> bool {
    matches!(e, PublisherCreateError::ExceedsMaxSupportedPublishers)
}

/// Whether a subscriber was refused for want of room.
fn subscribers_full(e: &SubscriberCreateError) -> bool {
    matches!(e, SubscriberCreateError::ExceedsMaxSupportedSubscribers)
}

/// Whether a notifier was refused for want of room.
fn notifiers_full(e: &NotifierCreateError) -> bool {
    matches!(e, NotifierCreateError::ExceedsMaxSupportedNotifiers)
}

/// Whether a listener was refused for want of room.
fn listeners_full(e: &ListenerCreateError) -> bool {
    matches!(e, ListenerCreateError::ExceedsMaxSupportedListeners)
}

/// The state of one agent's node as iceoryx2 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgentNode {
    /// Vehicle id, from the node name `agent-<id>`.
    pub id: u32,
    /// Process id of the agent.
    pub pid: i32,
    /// False when the process died without cleaning up (iceoryx2's dead-node detection).
    pub alive: bool,
}

/// The node name of agent `id`.
pub fn agent_node_name(id: u32) -> String {
    format!("agent-{id}")
}

impl Transport {
    /// Every agent node of the run, alive or dead; dead ones' stale resources are removed when
    /// `clean_dead` is set (their shared memory and service registrations).
    pub fn agent_nodes(&self, clean_dead: bool) -> Result<Vec<AgentNode>, TransportError> {
        list_agent_nodes(self.node.config(), clean_dead)
    }
}

/// [`Transport::agent_nodes`] for a run this process has not joined (`swarm kill`).
pub fn list_agent_nodes(
    config: &iceoryx2::config::Config,
    clean_dead: bool,
) -> Result<Vec<AgentNode>, TransportError> {
    let mut nodes = Vec::new();
    let mut dead_views = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        let (details, alive) = match &state {
            NodeState::Alive(view) => (view.details().clone(), true),
            NodeState::Dead(view) => (view.details().clone(), false),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => (None, true),
        };
        if let Some(d) = details
            && let Some(id) = d
                .name()
                .as_str()
                .strip_prefix("agent-")
                .and_then(|n| n.parse::<u32>().ok())
        {
            nodes.push(AgentNode {
                id,
                pid: d.process_id().value(),
                alive,
            });
            if let NodeState::Dead(view) = state
                && clean_dead
            {
                dead_views.push(view);
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::NodeList { source: Box::new(e) })?;
    for view in dead_views {
        // Another process may be cleaning the same node; that is fine.
        let _ = view.try_remove_stale_resources();
    }
    nodes.sort_by_key(|n| (n.id, n.alive));
    Ok(nodes)
}

/// Blocks on `listener` until an event or `timeout`; whether an event came. A signal arriving
/// meanwhile (Ctrl-C, the launcher's death) just ends the wait, so the caller can look at its
/// stop flag.
pub fn wait_for_event(listener: &Listen, timeout: std::time::Duration) -> Result<bool, TransportError> {
    let mut heard = false;
    match listener.timed_wait(|_| heard = true, timeout) {
        Ok(_) => Ok(heard),
        Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => Ok(false),
        Err(e) => Err(TransportError::Wait {
            source: Box::new(Described(format!("{e:?}"))),
        }),
    }
}

/// Sends `bytes` as one blob sample.
pub fn send_blob(publisher: &BlobPub, bytes: &[u8]) -> Result<(), TransportError> {
    let sample = publisher
        .loan_slice_uninit(bytes.len())
        .map_err(|e| TransportError::send("blob loan", e))?;
    let sample = sample.write_from_slice(bytes);
    sample.send().map_err(|e| TransportError::send("blob", e))?;
    Ok(())
}

/// The newest blob waiting on `subscriber`, if any (older ones are skipped).
pub fn receive_latest_blob(subscriber: &BlobSub) -> Result<Option<Vec<u8>>, TransportError> {
    let mut latest = None;
    while let Some(sample) = subscriber
        .receive()
        .map_err(|e| TransportError::receive("blob", e))?
    {
        latest = Some(sample.payload().to_vec());
    }
    Ok(latest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn a_transport_error_names_the_operation_and_keeps_the_source() {
        let e = Transport::join("bad run id!", "/tmp/urban-swarm-test-bad/", 1, "t")
            .err()
            .expect("a bad run id is refused");
        assert!(matches!(e, TransportError::Config(_)), "{e:?}");
        assert!(e.to_string().starts_with("iceoryx2: run configuration: "), "{e}");
        assert!(e.source().is_some());
        let e = TransportError::receive("clock", Described("connection lost".into()));
        assert_eq!(e.to_string(), "iceoryx2: clock: cannot receive: connection lost");
        assert_eq!(
            e.source().map(ToString::to_string).as_deref(),
            Some("connection lost")
        );
    }
}
