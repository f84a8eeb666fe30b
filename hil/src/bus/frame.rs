//! Any frame a CAN interface can deliver (not only the protocol's): the transports hand these to
//! the nodes, which decide what to refuse.

use firmware::node::{FrameFormat, Instant, RxFrame};
use shared_model::wire::Frame;

/// Any frame the bus can carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusFrame {
    /// Identifier (11 or 29 bits).
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    /// FD, classic or remote (an error frame is not sent, it happens).
    pub format: FrameFormat,
    /// Data length.
    pub len: u8,
    /// Data.
    pub data: [u8; 64],
}

impl BusFrame {
    /// A protocol frame: CAN FD with bit-rate switching, 11-bit identifier.
    pub fn fd(f: &Frame) -> Self {
        Self {
            id: u32::from(f.id),
            extended: false,
            format: FrameFormat::Fd { brs: true },
            len: f.len,
            data: f.data,
        }
    }

    /// Any frame: `data` is cut to 64 bytes (8 for classic, none for remote).
    pub fn raw(id: u32, extended: bool, format: FrameFormat, data: &[u8]) -> Self {
        let max = match format {
            FrameFormat::Fd { .. } => 64,
            FrameFormat::Classic => 8,
            FrameFormat::Remote | FrameFormat::Error => 0,
        };
        let n = data.len().min(max);
        let mut d = [0u8; 64];
        d[..n].copy_from_slice(&data[..n]);
        Self {
            id,
            extended,
            format,
            len: n as u8,
            data: d,
        }
    }

    /// The data bytes.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len).min(64)]
    }

    /// The frame as a node's controller delivers it.
    pub fn as_rx(&self, sof: Instant) -> RxFrame<'_> {
        RxFrame {
            id: self.id,
            extended: self.extended,
            format: self.format,
            data: self.payload(),
            sof,
        }
    }

    /// The arbitration field's value: lower wins (11-bit base identifier, then SRR/IDE and RTR
    /// recessive, then the extension).
    pub fn priority(&self) -> (u32, u8, u8, u32) {
        let (base, ext) = if self.extended {
            ((self.id >> 18) & 0x7FF, self.id & 0x3_FFFF)
        } else {
            (self.id & 0x7FF, 0)
        };
        let rtr = u8::from(self.format == FrameFormat::Remote);
        (base, u8::from(self.extended), rtr, ext)
    }

    /// The protocol frame it carries: a CAN FD data frame with an 11-bit identifier and a CAN FD
    /// length (what the wire codec reads); `None` for anything else.
    pub fn protocol(&self) -> Option<Frame> {
        if self.extended || !matches!(self.format, FrameFormat::Fd { .. }) {
            return None;
        }
        Frame::new(u16::try_from(self.id).ok()?, self.payload())
    }

    /// What kind of frame it is, for tools (`FD`, `classic`, `RTR`, `error`, with `ext` for a 29-bit
    /// identifier).
    pub fn kind(&self) -> &'static str {
        match (self.format, self.extended) {
            (FrameFormat::Fd { .. }, false) => "FD",
            (FrameFormat::Fd { .. }, true) => "FD ext",
            (FrameFormat::Classic, false) => "classic",
            (FrameFormat::Classic, true) => "classic ext",
            (FrameFormat::Remote, false) => "RTR",
            (FrameFormat::Remote, true) => "RTR ext",
            (FrameFormat::Error, _) => "error",
        }
    }
}
