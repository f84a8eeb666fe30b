//! What a CAN controller hands a node: any frame the bus can carry, not only the protocol's, so
//! that the node (not the driver) decides what to refuse. A remote (RTR) frame, an extended
//! identifier (also one whose low 11 bits match a filter), a classic CAN frame where the protocol
//! needs CAN FD, and an error frame are refused and counted; they never take a node off the bus.

use shared_model::wire::Rejection;

use super::time::Instant;

/// How a frame was sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFormat {
    /// A CAN FD data frame (`brs`: its data phase at the data bit rate).
    Fd {
        /// Bit-rate switch.
        brs: bool,
    },
    /// A classic CAN data frame (at most 8 bytes, nominal rate).
    Classic,
    /// A classic remote (RTR) frame: a request without data.
    Remote,
    /// An error frame (or an error the controller reported in place of a frame).
    Error,
}

/// One received frame as the controller delivers it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RxFrame<'a> {
    /// The identifier as received (11 or 29 bits).
    pub id: u32,
    /// A 29-bit (extended) identifier.
    pub extended: bool,
    /// Data, classic, remote or error.
    pub format: FrameFormat,
    /// The data bytes (empty for remote and error frames).
    pub data: &'a [u8],
    /// The start of frame on the node's clock (the controller's receive timestamp; a driver
    /// without one gives the arrival time).
    pub sof: Instant,
}

impl<'a> RxFrame<'a> {
    /// A CAN FD data frame with bit-rate switching and an 11-bit identifier: what every node of
    /// the protocol sends.
    pub const fn fd(id: u16, data: &'a [u8], sof: Instant) -> Self {
        Self {
            id: id as u32,
            extended: false,
            format: FrameFormat::Fd { brs: true },
            data,
            sof,
        }
    }
}

/// Why a node refused a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// A remote (RTR) frame: the protocol has none.
    Remote,
    /// A 29-bit identifier: the protocol uses 11-bit ones only.
    Extended,
    /// A classic CAN data frame: the protocol needs CAN FD.
    Classic,
    /// An error frame.
    ErrorFrame,
    /// The wire codec or the validator refused it (identifier, length, CRC, version, stale cycle,
    /// field values).
    Wire(Rejection),
}

/// Frames refused before the wire codec, by kind (wrapping counters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameRefusals {
    /// Remote frames.
    pub remote: u32,
    /// Extended identifiers.
    pub extended: u32,
    /// Classic CAN data frames.
    pub classic: u32,
    /// Error frames.
    pub error_frames: u32,
}

impl FrameRefusals {
    /// Every refusal counted here.
    pub fn total(&self) -> u32 {
        self.remote
            .wrapping_add(self.extended)
            .wrapping_add(self.classic)
            .wrapping_add(self.error_frames)
    }
}

/// The 11-bit identifier of a CAN FD data frame, or why it is refused (and counted in `count`).
pub(crate) fn protocol_id(f: &RxFrame<'_>, count: &mut FrameRefusals) -> Result<u16, Refusal> {
    let refusal = match f.format {
        FrameFormat::Remote => Some((Refusal::Remote, &mut count.remote)),
        FrameFormat::Error => Some((Refusal::ErrorFrame, &mut count.error_frames)),
        _ if f.extended => Some((Refusal::Extended, &mut count.extended)),
        FrameFormat::Classic => Some((Refusal::Classic, &mut count.classic)),
        FrameFormat::Fd { .. } => None,
    };
    if let Some((r, c)) = refusal {
        *c = c.wrapping_add(1);
        return Err(r);
    }
    // An FD frame with an 11-bit id: the id fits (a malformed larger one is an unknown id).
    Ok(u16::try_from(f.id).unwrap_or(u16::MAX))
}
