//! The nodes: one sans-IO machine per tier that owns everything a node does on the bus and at its
//! outputs (after quinn-proto: the caller owns the I/O and the clock, the node owns the protocol).
//!
//! ```text
//!  firmware::node::JointNode / MasterNode   (no_std; time is an argument; no I/O)
//!     handle_frame(now, &frame)   handle_tick(now, sample) / handle_task, handle_cycle_start
//!     poll_transmit() -> Option<Frame>      poll_output() / output()
//!        ▲                         ▲                          ▲
//!  board driver (RTIC:           HIL process loop           in-process world
//!  FDCAN IRQ, timer IRQ, pins)   (SocketCAN/shm, iceoryx2)  (bus model, plant)
//! ```
//!
//! A driver only moves bytes and samples between the node and its hardware or transport; it
//! never builds, parses or acts on a frame itself (a test in `hil/tests/frame_ownership.rs`
//! checks the source). The nodes count what they accept and refuse ([`JointNodeStats`],
//! [`MasterNodeStats`], plus the wire validator's counters), so the statistics reach the run
//! summary and the bus.
//!
//! * [`time`]: the [`Instant`] every call takes.
//! * [`frame`]: [`RxFrame`], any frame a controller delivers, and the refusals before the codec.
//! * [`received`]: what a frame was, for the driver's bookkeeping.
//! * [`queue`]: the bounded transmit queue.
//! * [`joint`]: the joint node, [`JointNode`].
//! * [`master`]: the master node, [`MasterNode`].

pub mod frame;
pub mod joint;
pub mod master;
pub mod queue;
pub mod received;
pub mod time;

pub use frame::{FrameFormat, FrameRefusals, Refusal, RxFrame};
pub use joint::{
    ControllerEvent, JointNode, JointNodeConfig, JointNodeError, JointNodeStats, JointOutputs, SaveRequest, TickInfo,
};
pub use master::{EmergencyNote, MasterNode, MasterNodeConfig, MasterNodeStats};
pub use received::Received;
pub use time::Instant;
