//! How the world learns that a vehicle's process is gone: a pidfd per process of its own host
//! ([`ProcessWatch`]), and, in a run across hosts, the departures the world's relay reports for
//! the vehicles of other hosts (their Zenoh liveliness tokens gone, docs/SCALING.md).

use config::wire::Departure;
use plumbing::process_watch::ProcessWatch;
use plumbing::transport::{Sub, Transport, TransportError};

/// The watch over every vehicle of the run, local or remote.
pub(super) struct VehicleWatch {
    local: ProcessWatch,
    /// Whether each vehicle flies on another host (never in the node list of this one).
    remote: Vec<bool>,
    /// The relay's departures; `None` when every vehicle is local.
    departures: Option<Sub<Departure>>,
    /// Vehicles reported gone and not yet taken by [`VehicleWatch::take_departed`].
    departed: Vec<u32>,
}

impl VehicleWatch {
    /// A watch over `vehicles` ids, of which `remote` fly on other hosts.
    pub(super) fn open(
        transport: &Transport,
        vehicles: usize,
        remote: &[u32],
    ) -> Result<VehicleWatch, TransportError> {
        let mut is_remote = vec![false; vehicles];
        for &id in remote {
            if let Some(r) = is_remote.get_mut(id as usize) {
                *r = true;
            }
        }
        if remote.is_empty() {
            return Ok(VehicleWatch::local_only(vehicles));
        }
        Ok(VehicleWatch {
            local: ProcessWatch::new(vehicles),
            remote: is_remote,
            departures: Some(transport.subscriber(&transport.names().departures())?),
            departed: Vec::new(),
        })
    }

    /// A watch over `vehicles` ids, all on this host.
    pub(super) fn local_only(vehicles: usize) -> VehicleWatch {
        VehicleWatch {
            local: ProcessWatch::new(vehicles),
            remote: vec![false; vehicles],
            departures: None,
            departed: Vec::new(),
        }
    }

    /// Whether vehicle `id` flies on another host.
    pub(super) fn is_remote(&self, id: u32) -> bool {
        self.remote.get(id as usize).copied().unwrap_or(false)
    }

    /// Whether vehicle `id` is watched: a remote vehicle always is (by its host).
    pub(super) fn is_watched(&self, id: u32) -> bool {
        self.is_remote(id) || self.local.is_watched(id)
    }

    /// Starts watching local vehicle `id`'s process `pid`.
    pub(super) fn watch(&mut self, id: u32, pid: i32) {
        if !self.is_remote(id) {
            self.local.watch(id, pid);
        }
    }

    /// Stops watching vehicle `id` (lost, or about to be replaced).
    pub(super) fn forget(&mut self, id: u32) {
        self.local.forget(id);
    }

    /// Whether a watched local process has ended.
    pub(super) fn any_local_ended(&mut self) -> bool {
        self.local.any_ended()
    }

    /// The remote vehicles reported gone since the last call, in the order reported.
    pub(super) fn take_departed(&mut self) -> Result<Vec<u32>, TransportError> {
        if let Some(sub) = &self.departures {
            while let Some(sample) = sub
                .receive()
                .map_err(|e| TransportError::receive("departures", e))?
            {
                let id = sample.payload().id;
                if self.is_remote(id) && !self.departed.contains(&id) {
                    self.departed.push(id);
                }
            }
        }
        Ok(std::mem::take(&mut self.departed))
    }

    /// Whether remote vehicle `id` has been reported gone; the report is kept for the next
    /// [`VehicleWatch::take_departed`].
    pub(super) fn has_departed(&mut self, id: u32) -> Result<bool, TransportError> {
        let gone = self.take_departed()?;
        let found = gone.contains(&id);
        self.departed = gone;
        Ok(found)
    }
}
