//! Why a transport operation failed: one variant per operation, iceoryx2's error as the source.

/// What iceoryx2 (or our run configuration) said, kept as the error's source.
pub type TransportSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// The kind of port being made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    /// A publish-subscribe publisher.
    Publisher,
    /// A publish-subscribe subscriber.
    Subscriber,
    /// An event notifier.
    Notifier,
    /// An event listener.
    Listener,
}

impl std::fmt::Display for PortKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PortKind::Publisher => "publisher",
            PortKind::Subscriber => "subscriber",
            PortKind::Notifier => "notifier",
            PortKind::Listener => "listener",
        })
    }
}

/// Why the node, a service or a port could not be made, or a send, receive, notification or
/// wait failed: one variant per operation, one line naming the service or what was sent, and
/// iceoryx2's own error as the source.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The run's iceoryx2 configuration could not be built.
    #[error("iceoryx2: run configuration: {0}")]
    Config(#[from] config::ipc::RunConfigError),
    /// The node could not be created.
    #[error("iceoryx2: node '{name}': {source}")]
    Node {
        /// The node's name.
        name: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// A service could not be opened or created.
    #[error("iceoryx2: service {service}: {source}")]
    Service {
        /// The service's name.
        service: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// A port of a service could not be created.
    #[error("iceoryx2: service {service} ({port}): {source}")]
    Port {
        /// The service's name.
        service: String,
        /// Which port.
        port: PortKind,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// A sample could not be loaned or sent.
    #[error("iceoryx2: {what}: cannot send: {source}")]
    Send {
        /// What was being sent.
        what: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// A sample could not be received.
    #[error("iceoryx2: {what}: cannot receive: {source}")]
    Receive {
        /// What was being read.
        what: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// A port could not connect to the ports that joined since (history delivery).
    #[error("iceoryx2: {what}: cannot update connections: {source}")]
    Connect {
        /// Which port.
        what: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// An event could not be notified.
    #[error("iceoryx2: {what}: cannot notify: {source}")]
    Notify {
        /// Which event.
        what: String,
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// Waiting for an event failed.
    #[error("iceoryx2: event wait: {source}")]
    Wait {
        /// What iceoryx2 said.
        source: TransportSource,
    },
    /// The run's nodes could not be listed.
    #[error("iceoryx2: node list: {source}")]
    NodeList {
        /// What iceoryx2 said.
        source: TransportSource,
    },
}

/// An iceoryx2 error that has `Debug` but no `std::error::Error`, kept by its description.
#[derive(Debug)]
pub(super) struct Described(pub String);

impl std::fmt::Display for Described {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Described {}

impl TransportError {
    /// Sending `what` failed with `source`.
    pub fn send(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Send {
            what: what.into(),
            source: Box::new(source),
        }
    }

    /// Receiving `what` failed with `source`.
    pub fn receive(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Receive {
            what: what.into(),
            source: Box::new(source),
        }
    }

    /// Notifying event `what` failed with `source`.
    pub fn notify(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Notify {
            what: what.into(),
            source: Box::new(source),
        }
    }

    /// Port `what` could not update its connections.
    pub fn connect(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Connect {
            what: what.into(),
            source: Box::new(source),
        }
    }

    pub(super) fn service(
        service: &str,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Service {
            service: service.to_string(),
            source: Box::new(source),
        }
    }

    pub(super) fn port(
        service: &str,
        port: PortKind,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> TransportError {
        TransportError::Port {
            service: service.to_string(),
            port,
            source: Box::new(source),
        }
    }
}
