//! Host simulator of the elastic-joint arm and the model-inspection commands.
//!
//! * [`plant`]: the simulated robot ([`plant::Plant`], [`plant::from_preset`]), stepped once per
//!   control period.
//! * Its parts, one job each: [`integrators`] (RK4, semi-implicit Euler), [`actuators`] (saturation,
//!   current-loop lag), [`friction`] (smoothed Coulomb + viscous), [`sensors`] (encoders, torque
//!   sensor, noise, delay), [`contacts`] (end stops, contact plane, external wrench), [`payload`],
//!   [`energy`] (the energy ledger), [`power_stage`] (the joints' power stages and brakes).
//! * [`cli`]: the `host-sim` subcommands, one module each.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod actuators;
pub mod cli;
pub mod contacts;
pub mod energy;
pub mod friction;
pub mod integrators;
pub mod ipc;
pub mod payload;
pub mod plant;
pub mod power_stage;
pub mod sensors;
pub mod serve;

/// The code in `docs/simulator.md`, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../docs/simulator.md")]
pub struct SimulatorDoc;
