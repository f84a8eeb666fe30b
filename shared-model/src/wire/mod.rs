//! The CAN FD fieldbus between the Cartesian tier (master, node 0) and the joints (nodes 1..=15):
//! a sans-IO codec, the receiver's rx state and a bus-load calculator. `docs/protocol.md` is the
//! full description; `docs/can/arm7.dbc` decodes recorded traffic.
//!
//! * [`codec`]: [`Message`] ⇄ [`Frame`] (`[version][postcard body][padding][CRC-16]`); decode
//!   checks the length, then the end-to-end CRC, then the version and every enum byte before it
//!   reads, and returns [`WireError`]; encode cannot fail.
//! * [`crc`]: the end-to-end CRC-16/CCITT-FALSE over identifier and data (AUTOSAR E2E style).
//! * [`messages`]: the bodies: [`Sync`], [`CommandFrame`], [`GainsFrame`], [`StateFrame`],
//!   [`Emergency`], [`Heartbeat`], [`ParamRequest`], [`ParamResponse`].
//! * [`fixed`]: fixed-point quantities with explicit scale (1 µrad, 0.01 Nm, …) and a NaN marker.
//! * [`joint`]: SI views ([`JointCommand`], [`JointState`]), [`CommandTx`] (master: one frame
//!   per group and cycle, gains when needed) and [`CommandRx`] (joint).
//! * [`validator`]: [`Validator`] refuses stale/reordered cycles and counts every refusal.
//! * [`busload`]: bit-exact CAN FD frame lengths, the load of a cycle and its worst-case
//!   budget (bus time plus the joints' phase-0 tick and the master's task).
//! * [`id`]: the identifier plan; [`layout`]: the byte layout as data (docs and DBC).
//!
//! * [`schedule`]: the cycle's timing: phase-0 offset, task budget, gains refresh, heartbeats,
//!   SYNC timeout.
//!
//! # One cycle (1 ms)
//!
//! As every part runs it (the in-process world, the HIL nodes in lockstep and in real time, the
//! boards; `docs/protocol.md`, "One cycle"): SYNC(c) releases COMMAND(c), which the master sent
//! before it. At SYNC(c) each joint samples, runs its phase-0 tick with COMMAND(c) and sends
//! STATE(c) (the sample of that tick) right after it; phases 1 and 2 follow at +⅓ and +⅔ ms on its
//! own (phase-locked) timer, with no new command. The master collects STATE(c) of every joint,
//! runs its 1 kHz task on them and sends COMMAND(c + 1) before SYNC(c + 1): one cycle (1 ms) from
//! the sample to the command it feeds. If SYNC stops, a joint keeps ticking on its own clock
//! (free-running, last frequency correction), applies no command, goes to Hold after the
//! watchdog time and reports `SYNC_LOST` after the SYNC timeout.

pub mod busload;
pub mod codec;
pub mod crc;
pub mod enums;
pub mod error;
pub mod fixed;
pub mod frame;
pub mod id;
pub mod joint;
pub mod layout;
pub mod messages;
pub mod param;
pub mod schedule;
pub mod validator;

pub use codec::{Message, decode, decode_frame};
pub use enums::{ControlWord, FaultCode, LimitFlags, Mode, NodeState, ParamOp, ParamStatus, SyncStatus};
pub use error::WireError;
pub use frame::{FD_LENGTHS, Frame, PADDING};
pub use id::MessageId;
pub use joint::{CommandError, CommandRx, CommandTx, JointCommand, JointState, encode_commands, encode_gains};
pub use messages::{
    CommandFrame, CommandSlot, Counters, Emergency, GainsFrame, GainsSlot, Heartbeat, ModeControl, ParamRequest,
    ParamResponse, Setpoint, StateFrame, Status, Sync,
};
pub use param::ParamId;
pub use validator::{Rejection, RxCounters, Validator};

/// The protocol version, byte 0 of every frame. Frames of another version are refused.
///
/// 4: the compact state (20-byte frame instead of 24): θ in 24 bits, the rejection and fault
/// counters in 4 bits each; 56 µs less bus time per cycle for 7 joints.
/// 3: one frame per command group and cycle in every mode: the command slot carries θ_d in
/// Impedance (mode and control word share a byte), the impedance gains have a frame of their own
/// that replaces the command frame in the cycles it is sent (the impedance frame is gone).
/// 2: the end-to-end CRC in the last two bytes of every frame, 9 joints per command frame.
/// 1: no CRC, 10 joints per command frame.
pub const PROTOCOL_VERSION: u8 = 5;

/// The cycle period, µs (1 kHz).
pub const CYCLE_US: u32 = 1000;
/// Joint ticks per cycle (3 kHz).
pub const TICKS_PER_CYCLE: u32 = 3;
