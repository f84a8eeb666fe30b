//! The run folder of `hil run`: the samples rebuilt from the processes' telemetry ([`samples`]),
//! `summary.json` ([`summary`]), CSV files ([`csv`]), the MCAP recording ([`mcap`]) and PNG
//! plots ([`plots`]).

pub mod bus_timeline;
pub mod mcap;
pub mod outputs;
pub mod plots;
pub mod samples;
pub mod summary;
