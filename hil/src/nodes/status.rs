//! What the nodes publish for recorders (iceoryx2, 1 kHz): the joint nodes' state and counters,
//! and the Cartesian node's task status, exactly what the in-process run records.

use firmware::cartesian::{HoldReason, OuterLoop, TaskState};
use host_sim::ipc::MAX_JOINTS;
use iceoryx2::prelude::ZeroCopySend;

/// One joint's status.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("hil::nodes::JointStatusEntry")]
pub struct JointStatusEntry {
    /// Joint (0-based).
    pub joint: u32,
    /// Node state (firmware number).
    pub node_state: u8,
    /// Mode (firmware number).
    pub mode: u8,
    /// Latched fault (firmware number).
    pub fault: u8,
    /// Controlled stop in progress.
    pub stopping: u8,
    /// Limit flags (firmware bits).
    pub limits: u8,
    /// A command was applied in this cycle.
    pub commanded: u8,
    /// Padding.
    pub reserved: [u8; 2],
    /// Commands rejected by the joint tier since start.
    pub rejected_commands: u32,
    /// Faults latched since start.
    pub fault_count: u32,
    /// Watchdog trips since start.
    pub watchdog_trips: u32,
    /// Cycles in a row without a command.
    pub cycles_without_command: u32,
    /// τ_m (N m).
    pub tau_m: f32,
    /// Torque-loop input u (N m).
    pub u: f32,
    /// Link position estimate (rad).
    pub q: f32,
    /// θ (rad).
    pub theta: f32,
    /// τ (N m).
    pub tau: f32,
    /// Momentum residual (N m).
    pub residual: f32,
}

/// Bits of [`JointStatus::flags`].
pub mod joint_flags {
    /// The plant is gone: the node runs on its own clock with invalid samples.
    pub const PLANT_LOST: u32 = 1 << 0;
    /// The CAN interface is down.
    pub const BUS_DOWN: u32 = 1 << 1;
    /// SYNC is missing (master gone or frames lost).
    pub const SYNC_MISSING: u32 = 1 << 2;
    /// `SYNC_LOST` is raised (SYNC missing for the SYNC timeout; not latched).
    pub const SYNC_LOST: u32 = 1 << 3;
}

/// The status of the joints one process hosts, once per Cartesian period (the last tick of it).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("hil::nodes::JointStatus")]
pub struct JointStatus {
    /// Plant tick.
    pub tick: u64,
    /// Sim time of the tick (s).
    pub t: f64,
    /// Sender process.
    pub process: u32,
    /// Entries in use.
    pub count: u32,
    /// [`joint_flags`].
    pub flags: u32,
    /// Frames the validator accepted.
    pub rx_accepted: u32,
    /// Frames the validator refused (all reasons).
    pub rx_rejected: u32,
    /// Of those: stale or reordered.
    pub rx_stale: u32,
    /// Frames lost by the injected bus fault.
    pub fault_dropped: u32,
    /// Frames corrupted by the injected bus fault.
    pub fault_corrupted: u32,
    /// Frames delayed by the injected bus fault.
    pub fault_delayed: u32,
    /// Padding.
    pub reserved: u32,
    /// Real time: lateness of this process's ticks (µs, the last one).
    pub late_us: f32,
    /// Real time: ticks that missed their deadline so far.
    pub deadline_misses: u32,
    /// Per joint.
    pub joints: [JointStatusEntry; MAX_JOINTS],
}

impl Default for JointStatus {
    fn default() -> Self {
        Self {
            tick: 0,
            t: 0.0,
            process: 0,
            count: 0,
            flags: 0,
            rx_accepted: 0,
            rx_rejected: 0,
            rx_stale: 0,
            fault_dropped: 0,
            fault_corrupted: 0,
            fault_delayed: 0,
            reserved: 0,
            late_us: 0.0,
            deadline_misses: 0,
            joints: [JointStatusEntry::default(); MAX_JOINTS],
        }
    }
}

/// The Cartesian task's status at one cycle, taken where the in-process run records its sample
/// (after the timeline's commands, before the tick), plus the tick's outputs and counters.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("hil::nodes::CartesianStatus")]
pub struct CartesianStatus {
    /// Cycle n (tick n · ratio).
    pub cycle: u64,
    /// Sim time (s).
    pub t: f64,
    /// [`encode_state`].
    pub state: u32,
    /// The task enables the joints.
    pub enable: u32,
    /// Controller error x̃ (previous tick).
    pub error: [f32; 6],
    /// Virtual equilibrium position (m).
    pub equilibrium_pos: [f64; 3],
    /// Its rotation (row-major).
    pub equilibrium_rot: [f64; 9],
    /// 1 if the active command is Cartesian (link target valid).
    pub has_target: u32,
    /// Stiffness frame (0 base, 1 desired, 2 tool).
    pub frame: u32,
    /// Link-side target position (m).
    pub target_pos: [f64; 3],
    /// Its rotation (row-major).
    pub target_rot: [f64; 9],
    /// Commanded tool stiffness diagonal.
    pub k_ext: [f64; 6],
    /// 1 if the active command is a joint impedance (joint target valid).
    pub has_joint_target: u32,
    /// Padding.
    pub reserved2: u32,
    /// The joint impedance set-point q_d (rad).
    pub joint_target: [f64; MAX_JOINTS],
    /// Controller stiffness K_d (row-major).
    pub k_d: [f32; 36],
    /// The torques sent this cycle (u, τ_d or feed-forward) (N m).
    pub torque: [f32; MAX_JOINTS],
    /// Gravity torques sent (N m).
    pub gravity: [f32; MAX_JOINTS],
    /// Joint health as seen (firmware `NodeState` number).
    pub health: [u8; MAX_JOINTS],
    /// Joints whose state was missing this cycle (bit i).
    pub missing_mask: u32,
    /// Largest |command| / limit.
    pub torque_use: f32,
    /// Ticks run.
    pub ticks: u64,
    /// Commands accepted / rejected, bad feedback ticks, holds, saturated ticks, damping fallbacks.
    pub counters: [u32; 6],
    /// Frames the validator accepted / refused / stale.
    pub rx: [u32; 3],
    /// Injected faults: dropped, corrupted, delayed.
    pub fault_frames: [u32; 3],
    /// Real time: SYNC-to-state latency of this cycle, the largest over the joints (µs).
    pub sync_to_state_us: f32,
    /// Real time: lateness of this tick (µs).
    pub late_us: f32,
    /// Real time: deadline misses so far.
    pub deadline_misses: u32,
    /// Padding.
    pub reserved: u32,
}

impl Default for CartesianStatus {
    fn default() -> Self {
        Self {
            cycle: 0,
            t: 0.0,
            state: 0,
            enable: 0,
            error: [0.0; 6],
            equilibrium_pos: [0.0; 3],
            equilibrium_rot: [0.0; 9],
            has_target: 0,
            frame: 0,
            target_pos: [0.0; 3],
            target_rot: [0.0; 9],
            k_ext: [0.0; 6],
            has_joint_target: 0,
            reserved2: 0,
            joint_target: [0.0; MAX_JOINTS],
            k_d: [0.0; 36],
            torque: [0.0; MAX_JOINTS],
            gravity: [0.0; MAX_JOINTS],
            health: [0; MAX_JOINTS],
            missing_mask: 0,
            torque_use: 0.0,
            ticks: 0,
            counters: [0; 6],
            rx: [0; 3],
            fault_frames: [0; 3],
            sync_to_state_us: 0.0,
            late_us: 0.0,
            deadline_misses: 0,
            reserved: 0,
        }
    }
}

/// The task state as a number: 0 disabled, 1 Cartesian (passivity-based), 2 Cartesian (singular
/// perturbation), 3 joint impedance, 10 + reason for a hold.
pub fn encode_state(s: TaskState) -> u32 {
    match s {
        TaskState::Disabled => 0,
        TaskState::Cartesian(OuterLoop::PassivityBased) => 1,
        TaskState::Cartesian(OuterLoop::SingularPerturbation) => 2,
        TaskState::Joint => 3,
        TaskState::Hold(r) => {
            10 + match r {
                HoldReason::BadFeedback => 0,
                HoldReason::JointFault => 1,
                HoldReason::GravityIteration => 2,
                HoldReason::NonFiniteOutput => 3,
                HoldReason::Commanded => 4,
            }
        }
    }
}

/// The inverse of [`encode_state`].
pub fn decode_state(x: u32) -> TaskState {
    match x {
        1 => TaskState::Cartesian(OuterLoop::PassivityBased),
        2 => TaskState::Cartesian(OuterLoop::SingularPerturbation),
        3 => TaskState::Joint,
        10 => TaskState::Hold(HoldReason::BadFeedback),
        11 => TaskState::Hold(HoldReason::JointFault),
        12 => TaskState::Hold(HoldReason::GravityIteration),
        13 => TaskState::Hold(HoldReason::NonFiniteOutput),
        14 => TaskState::Hold(HoldReason::Commanded),
        _ => TaskState::Disabled,
    }
}
