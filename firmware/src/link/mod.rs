//! The fieldbus link of the tiers, the building blocks of `crate::node`: every conversion between
//! the firmware's types and the wire messages of `shared_model::wire` (the wire quantises: 1 µrad,
//! 0.01 N m, …), the joint's phase lock and SYNC watch, the parameter server. The nodes use them;
//! nothing else needs to.
//!
//! * [`joint`] (joint side): wire command → [`JointCommand`] ([`command_from_wire`]: NaN
//!   impedance fields become 0 for the modes that do not read them), [`JointStateReport`] → wire
//!   state, STATE and EMCY frames.
//! * [`master`] (master side): the task's set-points → joint commands → wire commands and their
//!   frames ([`encode_output`], through the master's `CommandTx`), wire state →
//!   [`JointFeedback`] ([`feedback_of`]), and the [`StateTable`] that ages the joints' states
//!   ([`MISSING_FEEDBACK`] when too old).
//! * [`phase_lock`]: the joint's bounded PLL that locks its 3 kHz tick to the 1 ms SYNC.
//! * [`sync_watch`]: the joint's SYNC-loss detector (`SYNC_LOST` after the SYNC timeout).
//! * [`params`]: the joint's side of the parameter service (read in every state, write with
//!   the motor off, each write validated as a whole configuration).
//!
//! `no_std`, no heap; nothing here panics (the frame encoders cannot fail, decoders return
//! `Result`).
//!
//! [`NodeState`]: crate::cartesian::NodeState
//! [`JointCommand`]: crate::joint::JointCommand
//! [`JointStateReport`]: crate::joint::JointStateReport
//! [`JointFeedback`]: crate::cartesian::JointFeedback

pub mod joint;
pub mod master;
pub mod params;
pub mod phase_lock;
pub mod sync_watch;

pub use joint::{
    command_from_wire, emergency_frame, fault_latched, heartbeat_frame, state_frame, state_frame_with, state_of,
    sync_lost_frame,
};
pub use master::{
    MISSING_FEEDBACK, StateTable, command_of_setpoint, command_to_wire, commands_of_output, commands_to_wire,
    encode_output, encode_output_with, feedback_of, node_of,
};
pub use phase_lock::{LockStatus, PhaseLock, PhaseLockConfig, PhaseLockError, SyncSample, TickPlan};
pub use sync_watch::{SyncEdge, SyncWatch};
