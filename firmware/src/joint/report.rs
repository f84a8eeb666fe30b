//! The joint's state report (firmware side; the wire codec encodes it). The node state is the
//! wire's [`NodeState`].

use super::command::{Mode, RejectReason};
use super::fault::{FaultCode, LimitFlags};

pub use shared_model::wire::NodeState;

/// What the joint reports every tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointStateReport {
    /// The cycle of the last accepted command.
    pub cycle: u16,
    /// The node state.
    pub node_state: NodeState,
    /// The mode being executed (Disabled when the motor is off, Hold in Hold).
    pub mode: Mode,
    /// The latched fault (None unless in Fault).
    pub fault: FaultCode,
    /// True once a Hold has entered its controlled stop (ramp to standstill, then the brake).
    pub stopping: bool,
    /// The holding brake is engaging or engaged.
    pub brake_engaged: bool,
    /// Motor position θ (rad, gear-reflected).
    pub theta_rad: f32,
    /// Joint torque τ as used by the loop (N m).
    pub tau_nm: f32,
    /// Filtered motor speed θ̇ (rad/s).
    pub theta_dot_rad_s: f32,
    /// Filtered torque rate τ̇ (N m/s).
    pub tau_dot_nm_s: f32,
    /// Link position estimate q = θ − K⁻¹τ (rad).
    pub q_rad: f32,
    /// The torque-loop input u this tick (N m), including the offset of a running transfer.
    pub u_nm: f32,
    /// The motor torque command τ_m (N m, gear-reflected), after the limits.
    pub tau_m_nm: f32,
    /// The motor momentum residual (N m): torque the model does not explain.
    pub residual_nm: f32,
    /// Commands rejected since power-up.
    pub rejected_commands: u32,
    /// The reason of the last rejection.
    pub last_reject: RejectReason,
    /// Faults latched since power-up.
    pub fault_count: u32,
    /// Watchdog expiries (Enabled → Hold for lack of commands) since power-up.
    pub watchdog_trips: u32,
    /// Limits active this tick.
    pub limits: LimitFlags,
}
