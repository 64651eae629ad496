//! What crosses a host border: bundles of frames, one Zenoh put each.
//!
//! A bridge gathers what it found in one look at its domain into one bundle, in the order the
//! far side must publish it (data before the clock or the reports that follow from it), and
//! puts it on one Zenoh key per direction. One publisher on one reliable TCP link keeps the
//! order, so a bundle is the end-of-window fence of docs/SCALING.md: a clock tick is never
//! published on a host before the radio states and orders that were sent before it.
//!
//! A bundle: a 16-byte header (frame count, u32 reserved, send time in ns of `CLOCK_REALTIME`),
//! then each frame: a 16-byte header (tag, vehicle id, cell ix, cell iy) and a u32 length,
//! u32 reserved, then the body (a wire type's bytes, or a blob). All little-endian.

use config::wire::{
    ClockTick, ObstacleReport, PredictionSample, ReplanRequest, StepReport, TelemetrySample, Uplink,
    UplinkKind, VehicleState,
};
use zenoh::bytes::Encoding;

use crate::plain::{Plain, bytes_of, read};

/// One message across the border.
// A frame lives only between a bundle's bytes and a port's send; boxing the uplink would
// allocate for every report.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Frame<'a> {
    /// A vehicle's broadcast on radio cell `cell`.
    Radio {
        /// The cell of the service it was sent on.
        cell: (i32, i32),
        /// The broadcast.
        state: VehicleState,
    },
    /// Something a vehicle sent the world.
    Uplink(Uplink),
    /// A lockstep tick (or window, or `Stop`) from the world.
    Clock(ClockTick),
    /// The world is alive (its clock event without a tick: the join's heartbeat).
    Beat,
    /// A detection or relayed obstacle for vehicle `id`'s sensor.
    Sensor {
        /// The vehicle.
        id: u32,
        /// The report.
        report: ObstacleReport,
    },
    /// The run's brief (JSON).
    Brief(&'a [u8]),
    /// Vehicle `id`'s orders (JSON).
    Orders {
        /// The vehicle.
        id: u32,
        /// The blob.
        bytes: &'a [u8],
    },
}

const TAG_RADIO: u32 = 1;
const TAG_UPLINK: u32 = 2;
const TAG_CLOCK: u32 = 3;
const TAG_BEAT: u32 = 4;
const TAG_SENSOR: u32 = 5;
const TAG_BRIEF: u32 = 6;
const TAG_ORDERS: u32 = 7;
// An uplink travels as the one payload its kind fills (a step's report and telemetry are 256
// bytes of its 696), and is rebuilt by the same constructor the vehicle used.
const TAG_STEP: u32 = 8;
const TAG_READY: u32 = 9;
const TAG_PREDICTION: u32 = 10;
const TAG_OBSTACLE: u32 = 11;
const TAG_REPLAN: u32 = 12;
const STEP_BYTES: usize = size_of::<StepReport>() + size_of::<TelemetrySample>();

const BUNDLE_HEADER: usize = 16;
const FRAME_HEADER: usize = 24;

/// The versioned name of the link and of every type it carries: the schema of its Zenoh
/// encoding, so that hosts built from different wire versions refuse each other by name.
pub fn link_schema() -> String {
    // Safety: type_name only returns the literal given to the derive.
    let names = unsafe {
        use iceoryx2::prelude::ZeroCopySend;
        [
            <VehicleState as ZeroCopySend>::type_name(),
            <Uplink as ZeroCopySend>::type_name(),
            <ClockTick as ZeroCopySend>::type_name(),
            <ObstacleReport as ZeroCopySend>::type_name(),
            <StepReport as ZeroCopySend>::type_name(),
            <TelemetrySample as ZeroCopySend>::type_name(),
            <PredictionSample as ZeroCopySend>::type_name(),
            <ReplanRequest as ZeroCopySend>::type_name(),
        ]
    };
    format!("urban_swarm::HostLink@1({})", names.join(","))
}

/// The Zenoh encoding every bundle travels with.
pub fn link_encoding() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(link_schema())
}

/// Frames gathered for one put.
#[derive(Debug, Default)]
pub struct Bundle {
    bytes: Vec<u8>,
    frames: u32,
}

impl Bundle {
    /// An empty bundle.
    pub fn new() -> Bundle {
        let mut b = Bundle::default();
        b.clear();
        b
    }

    /// Empties it for reuse (its buffer stays).
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.bytes.resize(BUNDLE_HEADER, 0);
        self.frames = 0;
    }

    /// Frames in it.
    pub fn len(&self) -> u32 {
        self.frames
    }

    /// Whether it holds no frame.
    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }

    /// Appends `frame`.
    pub fn push(&mut self, frame: &Frame<'_>) {
        if let Frame::Uplink(u) = frame {
            return self.push_uplink(u);
        }
        let (tag, id, (ix, iy), body): (u32, u32, (i32, i32), &[u8]) = match frame {
            Frame::Radio { cell, state } => (TAG_RADIO, state.id, *cell, bytes_of(state)),
            Frame::Uplink(u) => (TAG_UPLINK, u.sender().unwrap_or(u32::MAX), (0, 0), bytes_of(u)),
            Frame::Clock(t) => (TAG_CLOCK, 0, (0, 0), bytes_of(t)),
            Frame::Beat => (TAG_BEAT, 0, (0, 0), &[]),
            Frame::Sensor { id, report } => (TAG_SENSOR, *id, (0, 0), bytes_of(report)),
            Frame::Brief(b) => (TAG_BRIEF, 0, (0, 0), b),
            Frame::Orders { id, bytes } => (TAG_ORDERS, *id, (0, 0), bytes),
        };
        self.push_raw(tag, id, (ix, iy), &[body]);
    }

    /// Appends an uplink as the payload its kind fills (whole if its kind is unknown).
    fn push_uplink(&mut self, u: &Uplink) {
        let id = u.sender().unwrap_or(u32::MAX);
        match UplinkKind::from_wire(u.kind) {
            Some(UplinkKind::Step) => {
                self.push_raw(
                    TAG_STEP,
                    id,
                    (0, 0),
                    &[bytes_of(&u.report), bytes_of(&u.telemetry)],
                );
            }
            Some(UplinkKind::Ready) => self.push_raw(TAG_READY, id, (0, 0), &[bytes_of(&u.report)]),
            Some(UplinkKind::Prediction) => {
                self.push_raw(TAG_PREDICTION, id, (0, 0), &[bytes_of(&u.prediction)]);
            }
            Some(UplinkKind::Obstacle) => self.push_raw(TAG_OBSTACLE, id, (0, 0), &[bytes_of(&u.obstacle)]),
            Some(UplinkKind::Replan) => self.push_raw(TAG_REPLAN, id, (0, 0), &[bytes_of(&u.replan)]),
            None => self.push_raw(TAG_UPLINK, id, (0, 0), &[bytes_of(u)]),
        }
    }

    fn push_raw(&mut self, tag: u32, id: u32, (ix, iy): (i32, i32), body: &[&[u8]]) {
        let len: usize = body.iter().map(|b| b.len()).sum();
        for word in [tag, id, ix as u32, iy as u32, len as u32, 0] {
            self.bytes.extend_from_slice(&word.to_le_bytes());
        }
        for part in body {
            self.bytes.extend_from_slice(part);
        }
        self.frames += 1;
    }

    /// The bundle's bytes, stamped with its send time.
    pub fn seal(&mut self, sent_ns: u64) -> &[u8] {
        self.bytes[0..4].copy_from_slice(&self.frames.to_le_bytes());
        self.bytes[8..16].copy_from_slice(&sent_ns.to_le_bytes());
        &self.bytes
    }
}

/// Why a peer's bundle was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The encoding names another link or wire version.
    #[error("encoding '{0}' is not this build's link ({schema}): a host of another version", schema = link_schema())]
    Version(String),
    /// The bundle ends inside a header or a body.
    #[error("a bundle cut short at byte {at} of {len}")]
    Truncated {
        /// Where it ended.
        at: usize,
        /// Its length.
        len: usize,
    },
    /// A frame of no known kind, or of the wrong length for its kind.
    #[error("frame {index}: tag {tag} with a {len}-byte body is no frame of this link")]
    BadFrame {
        /// The frame's place in its bundle.
        index: u32,
        /// Its tag.
        tag: u32,
        /// Its body's length.
        len: usize,
    },
}

/// Checks a bundle's encoding.
pub fn check_encoding(encoding: &Encoding) -> Result<(), FrameError> {
    if *encoding == link_encoding() {
        Ok(())
    } else {
        Err(FrameError::Version(encoding.to_string()))
    }
}

/// The send time of a bundle (ns of `CLOCK_REALTIME` on the sender) and its frames, each
/// checked; the first bad one ends the read.
pub fn read_bundle(bytes: &[u8]) -> Result<(u64, Vec<Frame<'_>>), FrameError> {
    let word = |at: usize| -> Result<u32, FrameError> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or(FrameError::Truncated { at, len: bytes.len() })
    };
    let count = word(0)?;
    let sent_ns = u64::from(word(8)?) | (u64::from(word(12)?) << 32);
    let mut frames = Vec::with_capacity(count.min(4096) as usize);
    let mut at = BUNDLE_HEADER;
    for index in 0..count {
        let (tag, id, ix, iy, len) = (
            word(at)?,
            word(at + 4)?,
            word(at + 8)? as i32,
            word(at + 12)? as i32,
            word(at + 16)? as usize,
        );
        let start = at + FRAME_HEADER;
        let body = bytes
            .get(start..start.saturating_add(len))
            .ok_or(FrameError::Truncated {
                at: start,
                len: bytes.len(),
            })?;
        let bad = FrameError::BadFrame { index, tag, len };
        frames.push(frame_of(tag, id, (ix, iy), body).ok_or(bad)?);
        at = start + len;
    }
    if at != bytes.len() {
        return Err(FrameError::Truncated { at, len: bytes.len() });
    }
    Ok((sent_ns, frames))
}

fn frame_of(tag: u32, id: u32, cell: (i32, i32), body: &[u8]) -> Option<Frame<'_>> {
    fn fixed<T: Plain>(body: &[u8]) -> Option<T> {
        read(body)
    }
    Some(match tag {
        TAG_RADIO => Frame::Radio {
            cell,
            state: fixed(body)?,
        },
        TAG_UPLINK => Frame::Uplink(fixed(body)?),
        TAG_STEP if body.len() == STEP_BYTES => {
            let (report, telemetry) = body.split_at(size_of::<StepReport>());
            Frame::Uplink(Uplink::step(fixed(report)?, fixed(telemetry)?))
        }
        TAG_READY => Frame::Uplink(Uplink::ready(fixed(body)?)),
        TAG_PREDICTION => Frame::Uplink(Uplink::prediction(fixed(body)?)),
        TAG_OBSTACLE => Frame::Uplink(Uplink::obstacle(fixed(body)?)),
        TAG_REPLAN => Frame::Uplink(Uplink::replan(fixed(body)?)),
        TAG_CLOCK => Frame::Clock(fixed(body)?),
        TAG_BEAT if body.is_empty() => Frame::Beat,
        TAG_SENSOR => Frame::Sensor {
            id,
            report: fixed(body)?,
        },
        TAG_BRIEF => Frame::Brief(body),
        TAG_ORDERS => Frame::Orders { id, bytes: body },
        _ => return None,
    })
}

/// Now on `CLOCK_REALTIME`, ns: the one clock two hosts can share (by NTP or PTP).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bundle_keeps_its_frames_and_their_order() {
        let state = VehicleState::plain(4, 12, 0.24, [31.0, -2.0, 5.0], [1.0, 0.0, 0.0]);
        let tick = ClockTick {
            tick: 13,
            until: 14,
            time_s: 0.26,
            command: 0,
            reserved: 0,
        };
        let mut b = Bundle::new();
        b.push(&Frame::Radio { cell: (1, -1), state });
        b.push(&Frame::Orders {
            id: 4,
            bytes: b"{\"x\":1}",
        });
        b.push(&Frame::Beat);
        b.push(&Frame::Clock(tick));
        let bytes = b.seal(77).to_vec();
        let (sent, frames) = read_bundle(&bytes).expect("a good bundle");
        assert_eq!(sent, 77);
        assert_eq!(
            frames,
            vec![
                Frame::Radio { cell: (1, -1), state },
                Frame::Orders {
                    id: 4,
                    bytes: b"{\"x\":1}"
                },
                Frame::Beat,
                Frame::Clock(tick)
            ]
        );
    }

    #[test]
    fn an_uplink_crosses_as_its_payload_and_comes_back_whole() {
        let report = StepReport {
            id: 3,
            tick: 9,
            ..StepReport::default()
        };
        let telemetry = TelemetrySample {
            id: 3,
            position_m: [1.0, 2.0, 3.0],
            ..TelemetrySample::default()
        };
        let ups = [
            Uplink::step(report, telemetry),
            Uplink::ready(report),
            Uplink::prediction(PredictionSample::default()),
            Uplink::obstacle(ObstacleReport::default()),
            Uplink::replan(ReplanRequest::default()),
            Uplink {
                kind: 77,
                ..Uplink::default()
            },
        ];
        let mut b = Bundle::new();
        for u in &ups {
            b.push(&Frame::Uplink(*u));
        }
        let bytes = b.seal(5).to_vec();
        // The step goes as its 256 bytes, not the uplink's 696; the unknown kind whole.
        let frame_bytes = |body: usize| FRAME_HEADER + body;
        let expected = BUNDLE_HEADER
            + frame_bytes(STEP_BYTES)
            + frame_bytes(size_of::<StepReport>())
            + frame_bytes(size_of::<PredictionSample>())
            + frame_bytes(size_of::<ObstacleReport>())
            + frame_bytes(size_of::<ReplanRequest>())
            + frame_bytes(size_of::<Uplink>());
        assert_eq!(bytes.len(), expected);
        let (_, frames) = read_bundle(&bytes).expect("a good bundle");
        let back: Vec<Uplink> = frames
            .into_iter()
            .map(|f| match f {
                Frame::Uplink(u) => u,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(back, ups);
    }

    #[test]
    fn cut_or_forged_bundles_are_refused_with_a_reason() {
        let mut b = Bundle::new();
        b.push(&Frame::Clock(ClockTick {
            tick: 1,
            until: 1,
            time_s: 0.02,
            command: 0,
            reserved: 0,
        }));
        let bytes = b.seal(1).to_vec();
        for cut in [0, 3, 15, 20, bytes.len() - 1] {
            assert!(
                matches!(read_bundle(&bytes[..cut]), Err(FrameError::Truncated { .. })),
                "cut at {cut}"
            );
        }
        let mut forged = bytes.clone();
        forged[16] = 99;
        let e = read_bundle(&forged).unwrap_err();
        assert!(e.to_string().contains("tag 99"), "{e}");
        let old = Encoding::APPLICATION_OCTET_STREAM.with_schema("urban_swarm::HostLink@0()");
        let e = check_encoding(&old).unwrap_err();
        assert!(e.to_string().contains("another version"), "{e}");
        assert!(check_encoding(&link_encoding()).is_ok());
        assert!(link_schema().contains("VehicleState@3"));
    }
}
