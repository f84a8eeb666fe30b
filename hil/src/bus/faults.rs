//! Bus-level fault injection shared by the in-process world and the HIL transports: which frames
//! a fault acts on (by identifier, as a bus tool may look at them; no node logic here).

use shared_model::wire::MessageId;

/// A command or gains frame of the master (the frames the `drop_commands` fault loses).
pub fn is_command_frame(id: u32) -> bool {
    u16::try_from(id)
        .ok()
        .and_then(MessageId::from_raw)
        .is_some_and(|m| matches!(m, MessageId::Command(_) | MessageId::Gains(_)))
}

/// A frame of the master (SYNC, commands, gains, parameter requests, its EMCY and heartbeat): on
/// the shared-memory bus they go down to the joints, every other frame up to the master.
pub fn is_master_frame(id: u32) -> bool {
    u16::try_from(id).ok().is_some_and(MessageId::raw_from_master)
}

/// What a frame stands for in a lockstep exchange: the cycle's SYNC, a joint's state, or
/// anything else.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// SYNC.
    Sync,
    /// The state of joint `n` (1-based).
    State(u8),
    /// Any other frame.
    Other,
}

/// The lockstep slot of identifier `id`.
pub fn slot_of(id: u32) -> Slot {
    match u16::try_from(id).ok().and_then(MessageId::from_raw) {
        Some(MessageId::Sync) => Slot::Sync,
        Some(MessageId::State(n)) => Slot::State(n),
        _ => Slot::Other,
    }
}
