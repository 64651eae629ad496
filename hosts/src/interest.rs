//! Who can hear what, one level up from a vehicle's radio: the radio cells near each vehicle's
//! latest telemetry, which a host's bridge listens to and the relay forwards by.

use std::collections::BTreeMap;

use config::layout::radio_cell;
use config::wire::{Uplink, UplinkKind};

/// The cells within `reach` (Chebyshev) of `cell`.
pub(crate) fn cells_around(cell: (i32, i32), reach: i32) -> impl Iterator<Item = (i32, i32)> {
    (-reach..=reach).flat_map(move |dx| {
        (-reach..=reach).map(move |dy| (cell.0.saturating_add(dx), cell.1.saturating_add(dy)))
    })
}

/// Chebyshev distance between two cells (in i64: a cell from the wire may be any i32).
pub(crate) fn cell_distance(a: (i32, i32), b: (i32, i32)) -> i64 {
    let d = |p: i32, q: i32| (i64::from(p) - i64::from(q)).abs();
    d(a.0, b.0).max(d(a.1, b.1))
}

/// A radio cell (ix, iy).
type Cell = (i32, i32);

/// Each vehicle's radio cell by its latest telemetry, back to its start cell when it (or its
/// replacement) reports ready: what a host's bridge and the relay both follow.
pub(crate) struct VehicleCells {
    /// Start cell and current cell, by vehicle id.
    cells: BTreeMap<u32, (Cell, Cell)>,
    side_m: f64,
}

impl VehicleCells {
    /// Vehicles `(id, start position)` on radio cells of side `side_m`, each in its start cell.
    pub(crate) fn new(starts_m: impl IntoIterator<Item = (u32, [f64; 3])>, side_m: f64) -> VehicleCells {
        let cells = starts_m
            .into_iter()
            .map(|(id, s)| {
                let c = radio_cell(s, side_m);
                (id, (c, c))
            })
            .collect();
        VehicleCells { cells, side_m }
    }

    /// Follows `u`: a step moves its vehicle to its telemetry's cell, a ready report puts it at
    /// its start; whether it was a ready report of a vehicle followed here.
    pub(crate) fn take(&mut self, u: &Uplink) -> bool {
        match UplinkKind::from_wire(u.kind) {
            Some(UplinkKind::Step) => {
                if let Some((_, now)) = self.cells.get_mut(&u.telemetry.id) {
                    *now = radio_cell(u.telemetry.position_m, self.side_m);
                }
                false
            }
            Some(UplinkKind::Ready) => match self.cells.get_mut(&u.report.id) {
                Some((start, now)) => {
                    *now = *start;
                    true
                }
                None => false,
            },
            _ => false,
        }
    }

    /// Each vehicle and its current cell, by id.
    pub(crate) fn iter(&self) -> impl Iterator<Item = (u32, (i32, i32))> + '_ {
        self.cells.iter().map(|(&id, &(_, now))| (id, now))
    }
}

/// Who can hear what: each vehicle's cell and host, and whether it left.
pub(crate) struct Interest {
    pub(crate) host_of: Vec<usize>,
    cells: VehicleCells,
    pub(crate) gone: Vec<bool>,
}

impl Interest {
    /// Vehicles on hosts `host_of`, starting at `starts_m`, on radio cells of side `side_m`.
    pub(crate) fn new(host_of: &[usize], starts_m: &[[f64; 3]], side_m: f64) -> Interest {
        Interest {
            host_of: host_of.to_vec(),
            cells: VehicleCells::new((0..).zip(starts_m.iter().copied()), side_m),
            gone: vec![false; host_of.len()],
        }
    }

    /// Follows `u` (a replacement that reports ready is back, at its start).
    pub(crate) fn take(&mut self, u: &Uplink) {
        if self.cells.take(u)
            && let Some(g) = self.gone.get_mut(u.report.id as usize)
        {
            *g = false;
        }
    }

    /// Whether a vehicle of host `host` may hear a state sent on `cell` before the next window:
    /// one within two cells of it (its telemetry is at most a window old, and it hears the
    /// cells next to its own).
    pub(crate) fn heard_on(&self, host: usize, cell: (i32, i32)) -> bool {
        self.cells.iter().any(|(id, c)| {
            let i = id as usize;
            self.host_of.get(i) == Some(&host) && !self.gone[i] && cell_distance(c, cell) <= 2
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use config::wire::{StepReport, TelemetrySample};

    #[test]
    fn a_host_hears_cells_within_two_of_its_vehicles_and_none_of_a_gone_one() {
        // Vehicle 0 on host 0 starts in cell (0, 0), vehicle 1 on host 1 in cell (3, 0).
        let mut i = Interest::new(&[0, 1], &[[5.0, 5.0, 0.0], [95.0, 5.0, 0.0]], 30.0);
        assert!(i.heard_on(0, (2, -2)));
        assert!(!i.heard_on(0, (3, 0)));
        assert!(i.heard_on(1, (1, 0)));
        // Telemetry moves vehicle 0 to cell (5, 0); a ready report puts it back at the start.
        let step = Uplink::step(
            StepReport::default(),
            TelemetrySample {
                id: 0,
                position_m: [155.0, 5.0, 0.0],
                ..TelemetrySample::default()
            },
        );
        i.take(&step);
        assert!(i.heard_on(0, (7, 1)) && !i.heard_on(0, (2, 0)));
        i.gone[0] = true;
        assert!(!i.heard_on(0, (5, 0)));
        i.take(&Uplink::ready(StepReport::default()));
        assert!(
            i.heard_on(0, (0, 0)),
            "a replacement starts over, heard at the start"
        );
        // A cell from the wire may be anything: no overflow.
        assert!(!i.heard_on(0, (i32::MIN, i32::MAX)));
        assert_eq!(cells_around((i32::MAX, 0), 1).count(), 9);
    }
}
