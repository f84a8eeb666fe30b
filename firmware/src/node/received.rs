//! What a received frame was, as a node tells its driver.

use shared_model::wire::FaultCode;

use super::frame::Refusal;

/// What a received frame was, for the driver's bookkeeping (a lockstep driver waits for SYNC, the
/// master's for the states of a cycle); the node has already acted on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Received {
    /// SYNC(`cycle`): it released the command of that cycle (if one was complete) for the next
    /// tick.
    Sync {
        /// SYNC's cycle.
        cycle: u16,
    },
    /// A command or gains frame.
    Command,
    /// A joint's state (on the master; a joint does not listen to its peers).
    State {
        /// The joint.
        node: u8,
        /// Its cycle tag.
        cycle: u16,
    },
    /// An emergency.
    Emergency {
        /// The sender (0: the master).
        node: u8,
        /// Its code.
        code: FaultCode,
    },
    /// A parameter request to this node (answered at a tick) or a response (on the master).
    Parameter,
    /// A heartbeat.
    Heartbeat {
        /// The sender.
        node: u8,
    },
    /// A valid frame this node has no use for (addressed to another node, or from a peer).
    NotForThisNode,
    /// Refused and counted.
    Refused(Refusal),
}
