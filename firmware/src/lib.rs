//! The two real-time tiers of the arm, `no_std`, `f32`, no heap, no panic reachable from a tick.
//!
//! * `joint`: the 3 kHz per-joint torque controller (the joint signal processor of the DLR LWR).
//! * `cartesian`: the 1 kHz Cartesian impedance task (the central controller).
//! * `link`: the fieldbus link: firmware ⇄ wire conversions (both tiers) and the joint's phase
//!   lock to SYNC.
//! * `node`: the sans-IO joint and master nodes that the boards, the HIL processes and the
//!   in-process world all drive (frames in, ticks, frames and outputs out).
//! * `blocks`: reusable control blocks (filters, differentiators, limiters, interpolator, friction
//!   model, momentum observer) in the Config / State / step shape.
//!
//! Ticks are pure functions of (state, inputs) → (outputs, new state); I/O lives in the board
//! crates and host adapters.
#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod blocks;
pub mod cartesian;
pub mod joint;
pub mod link;
pub mod node;
