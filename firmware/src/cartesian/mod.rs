//! The 1 kHz Cartesian task (the DLR LWR's central controller, seed 002 §8.2), `no_std`, no heap.
//!
//! One module per law (each doc names its seed equations; derivations and errata are in
//! `docs/control-cartesian.md`):
//!
//! * [`pose_error`]: the Cartesian error x̃ (§3.5: translation in the base, desired or tool frame,
//!   rotation from the unit quaternion), its Jacobian J_x and the feedforward velocity.
//! * [`impedance`]: the passivity-based law u = −J_xᵀ(K_d x̃ + D_d ẋ) + ḡ(θ) (eq. 7.36) and the
//!   singular-perturbation outer loop τ_d = g(q) − J_xᵀ(K_d x̃ + D_d ẋ) (eq. 5.32).
//! * [`damping`]: the online damping design of §3.3 from Λ(x).
//! * [`gravity_comp`]: q̄(θ) by fixed-point iteration (§7.3) with its convergence checks, and the
//!   gravity-offset set-point.
//! * [`stiffness_design`]: the compensation of the joint elasticity (§7.5.1).
//! * [`nullspace`]: P1, P2, P3 and the joint-space-decomposition controller (ch. 4).
//! * [`singularity`]: the manipulability potential (§3.4).
//! * [`joint_impedance`]: motor-position PD with gravity compensation (seed 000 Thm. 5.1).
//! * [`trajectory`]: the smooth motion of the virtual equilibrium.
//! * [`validation`]: command checks; a rejected command leaves the last valid one active.
//! * [`tick`]: the task itself.
//! * [`command`], [`config`]: the command and configuration types; [`reach`]: inverse kinematics for
//!   the reachability check and the set-point design.
//! * [`jacobian_rates`], [`linalg`]: ∂J/∂q, J̇, bounded Jacobi eigen-decomposition, determinants.

// Range checks are written `!(x > lo)` on purpose: they are true for NaN, so a NaN is refused.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod command;
pub mod config;
pub mod damping;
pub mod gravity_comp;
pub mod impedance;
pub mod jacobian_rates;
pub mod joint_impedance;
pub mod linalg;
pub mod nullspace;
pub mod pose_error;
pub mod reach;
pub mod singularity;
pub mod stiffness_design;
pub mod tick;
pub mod trajectory;
pub mod validation;

pub use command::{
    CartesianCommand, CartesianTarget, Command, DampingSpec, JointFeedback, JointImpedanceCommand, JointSetpoint, Mode,
    NodeState, NullspaceCommand, OuterLoop,
};
pub use config::CartesianConfig;
pub use nullspace::NullspaceLaw;
pub use pose_error::StiffnessFrame;
pub use tick::{CartesianOutput, CartesianTask, HoldReason, Stats, Status, TaskState};
pub use validation::Reject;
