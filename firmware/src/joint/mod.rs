//! The joint tier: the 3 kHz per-joint torque controller (the joint signal processor of the DLR
//! LWR, seed 002 §8.2).
//!
//! One [`JointController`] per joint; [`JointController::tick`] is called at the tick rate with the
//! latest sensor sample and the latest bus command and returns the motor torque command and the
//! state report. All state lives in the controller; the tick is a pure, bounded function of
//! (state, input) without allocation, division or panic.
//!
//! * [`config`]: parameters, the gain design from a shared-model preset, validation.
//! * [`command`]: the decoded bus command and its validation.
//! * [`state_machine`]: the CiA 402-style node state machine.
//! * [`fault`], [`report`]: the fault codes, limit flags and the state report.
//! * [`controller`]: the tick (signal processing, safety, torque loop).
//!
//! The control law, its derivation, parameters, modes and the state machine are documented in
//! `docs/control-joint.md`.

pub mod command;
pub mod config;
pub mod controller;
pub mod fault;
pub mod io;
pub mod report;
pub mod state_machine;

pub use command::{ControlWord, JointCommand, Mode, RejectReason};
pub use config::{ConfigError, JointConfig, TorqueLoopGains};
pub use controller::{JointController, ReconfigureError};
pub use fault::{FaultCode, LimitFlags};
pub use io::{JointInput, JointOutput, SensorSample};
pub use report::{JointStateReport, NodeState};
