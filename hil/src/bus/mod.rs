//! Fieldbus transports and tools. Transports are adapters only: they move [`Frame`]s and hold no
//! protocol logic (that is `shared_model::wire`).
//!
//! * [`FdTransport`]: the one small trait: send and receive CAN FD frames, non-blocking, with
//!   receive timestamps.
//! * [`socketcan::SocketCanTransport`]: SocketCAN FD on any interface (vcan0, can0).
//! * [`model`]: the CAN FD bus model (bit times, arbitration by identifier, the controllers'
//!   retransmission setting, error counters, bus-off), used by [`mem::MemBus`] and by the
//!   in-process world.
//! * [`mem::MemBus`]: an in-memory bus for tests on the model, with hooks to drop, delay, corrupt
//!   and reorder frames.
//! * [`frame::BusFrame`]: any frame an interface delivers (FD, classic, remote, error, 11 or 29
//!   bits); the nodes decide what to refuse.
//! * [`monitor`]: decoding frames into one line of text (`hil bus monitor`).
//! * [`dbc`], [`report`]: the DBC file and the bus-load and layout tables of `docs/protocol.md`.

pub mod cycle;
pub mod dbc;
pub mod demo;
pub mod faults;
pub mod frame;
pub mod mem;
pub mod model;
pub mod monitor;
pub mod param;
pub mod report;
pub mod socketcan;

pub use shared_model::wire::Frame;

pub use frame::BusFrame;

/// A received frame (any kind: FD or classic data, remote, error) and when it arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RxFrame {
    /// The frame.
    pub frame: BusFrame,
    /// Arrival time, µs: since the UNIX epoch (SocketCAN, kernel timestamp) or its start of frame
    /// on the bus's virtual clock ([`mem::MemBus`]).
    pub timestamp_us: u64,
}

/// Why a transport could not send or receive.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The send queue is full; try again later (non-blocking send).
    #[error("send queue full")]
    WouldBlock,
    /// An operating-system error (interface down, no such device, no CAN in the kernel).
    #[error("{context}")]
    Io {
        /// What was being done.
        context: String,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The interface delivered something that is not a CAN FD or classic data frame.
    #[error("not a data frame: {0}")]
    NotData(String),
}

/// Send and receive CAN FD frames without blocking.
pub trait FdTransport {
    /// Queues one frame for sending (as a CAN FD frame with bit-rate switching).
    /// Returns [`TransportError::WouldBlock`] instead of waiting when the queue is full.
    fn send(&mut self, frame: &Frame) -> Result<(), TransportError>;

    /// The next received frame of any kind (a remote, extended, classic or error frame is
    /// delivered too, for the receiver to refuse), or `None` if none is waiting. Never blocks.
    fn try_recv(&mut self) -> Result<Option<RxFrame>, TransportError>;
}
