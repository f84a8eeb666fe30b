//! The in-process simulation: the elastic plant, the joint tiers and the Cartesian task in one
//! process, stepped by sim time (3 kHz joint ticks, 1 kHz Cartesian ticks), driven by a scenario.
//!
//! * [`world`]: the world and its virtual clock.
//! * [`build`]: scenario → world (plant, joint gains, task configuration, commands).
//! * [`run`]: the run loop, the summary and the output files.
//! * [`record`], [`metrics`], [`storage`]: what is recorded and measured.

pub mod build;
pub mod metrics;
pub mod record;
pub mod run;
pub mod storage;
pub mod timeline;
pub mod world;

pub use run::{RunResult, Summary, run, run_n};
pub use world::World;
