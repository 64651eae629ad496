//! A "domain": one iceoryx2 world of its own (its prefix and root), opened exactly as the
//! launcher opens a run, and the radio cell bridged in it.
//!
//! Two domains on one host stand for two hosts: they share no service and no shared-memory
//! file, so a sample gets from one to the other only through the bridge.

use config::ipc::{RunLimits, is_valid_run_id, remove_run_files, run_root};
use config::scenario::ClockMode;
use config::services::Topic;
use config::transport::{Pub, Sub, Transport, TransportError};
use config::wire::{ClockTick, VehicleState};
use iceoryx2::prelude::{ServiceName, ipc};

use crate::error::BridgeError;

/// Vehicles the domain's services are sized for: Fort Benning's sixteen.
pub const DOMAIN_AGENTS: usize = 16;

/// Radio cell (ix, iy) of the horizontal grid, as in `ServiceNames::radio_cell`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cell {
    /// Column index.
    pub ix: i32,
    /// Row index.
    pub iy: i32,
}

/// Parses `IX,IY` (e.g. `3,-1`) for the command line.
pub fn parse_cell(text: &str) -> Result<Cell, String> {
    let (ix, iy) = text
        .split_once(',')
        .ok_or_else(|| format!("cell '{text}' must be IX,IY (two integers), e.g. 3,4"))?;
    let index = |s: &str| {
        s.trim()
            .parse::<i32>()
            .map_err(|_| format!("cell '{text}': '{s}' is not an integer"))
    };
    Ok(Cell {
        ix: index(ix)?,
        iy: index(iy)?,
    })
}

/// Checks a domain name for the command line: it becomes an iceoryx2 run id.
pub fn parse_domain(text: &str) -> Result<String, String> {
    if is_valid_run_id(text) {
        Ok(text.to_string())
    } else {
        Err(format!(
            "domain '{text}' must be 1-64 letters, digits, '-' or '_'"
        ))
    }
}

/// This process's membership in one domain.
pub struct Domain {
    transport: Transport,
}

impl Domain {
    /// Joins domain `name` as node `node_name`, with the run configuration the launcher uses.
    pub fn join(name: &str, node_name: &str) -> Result<Domain, BridgeError> {
        // Sized for wall mode: a bridge reads a cell when its own loop comes round, not at
        // every tick of the domain's vehicles.
        let limits = RunLimits::for_run(DOMAIN_AGENTS, DOMAIN_AGENTS, ClockMode::Wall);
        let transport = Transport::join_with(name, &run_root(name), limits, node_name)?;
        Ok(Domain { transport })
    }

    /// The radio cell's topic in this domain.
    pub fn radio_cell(&self, cell: Cell) -> Topic<VehicleState> {
        self.transport.names().radio_cell(cell.ix, cell.iy)
    }

    /// The domain's ports.
    pub fn transport(&self) -> &Transport {
        &self.transport
    }

    /// A publisher of window ends on the domain's service `bridge/<what>`.
    pub fn window_publisher(&self, what: &str) -> Result<Pub<ClockTick>, BridgeError> {
        let (name, factory) = self.window_service(what)?;
        factory
            .publisher_builder()
            .create()
            .map_err(|e| BridgeError::Window(format!("{name}: publisher: {e:?}")))
    }

    /// A subscriber of window ends on the domain's service `bridge/<what>`.
    pub fn window_subscriber(&self, what: &str) -> Result<Sub<ClockTick>, BridgeError> {
        let (name, factory) = self.window_service(what)?;
        factory
            .subscriber_builder()
            .create()
            .map_err(|e| BridgeError::Window(format!("{name}: subscriber: {e:?}")))
    }

    /// The service a host and its bridge signal window ends on: a prototype's own, next to
    /// the run's services (a real host would use its clock relay and the world's reports).
    fn window_service(
        &self,
        what: &str,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, ClockTick, ()>,
        ),
        BridgeError,
    > {
        let name = format!("urban-swarm/{}/bridge/{what}", self.transport.names().run());
        let service = ServiceName::new(&name).map_err(|e| BridgeError::Window(format!("{name}: {e:?}")))?;
        let factory = self
            .transport
            .node()
            .service_builder(&service)
            .publish_subscribe::<ClockTick>()
            .history_size(0)
            .subscriber_max_buffer_size(WINDOW_BUFFER)
            .open_or_create()
            .map_err(|e| BridgeError::Window(format!("{name}: {e:?}")))?;
        Ok((name, factory))
    }
}

/// Window ends a subscriber holds unread: a host is never more than one window ahead.
const WINDOW_BUFFER: usize = 8;

/// Removes the files domain `name` left (shared memory and its iceoryx2 root); returns how
/// many shared-memory files went. Only for domains the caller created and that have ended.
pub fn clean(name: &str) -> Result<usize, BridgeError> {
    let root = run_root(name);
    remove_run_files(name, &root).map_err(|source| BridgeError::Io { path: root, source })
}

/// Sends `state` on a radio cell, written straight into a loaned shared-memory sample.
pub fn send_state(publisher: &Pub<VehicleState>, state: VehicleState) -> Result<(), TransportError> {
    publisher
        .loan_uninit()
        .map_err(|e| TransportError::send("radio loan", e))?
        .write_payload(state)
        .send()
        .map_err(|e| TransportError::send("radio state", e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_parse_with_signs_and_bad_ones_are_refused() {
        assert_eq!(parse_cell("3,-1"), Ok(Cell { ix: 3, iy: -1 }));
        assert!(parse_cell("3").is_err());
        assert!(parse_cell("a,1").is_err());
        assert!(parse_domain("bb-1_a").is_ok());
        assert!(parse_domain("a/b").is_err());
        assert!(parse_domain("").is_err());
    }
}
