//! A native co-simulation master for the systems of an SSP: the gyroscope loop described once
//! ([`ssp::gyroscope_loop`]), run with the FMU binaries through their C ABI, as any simulator runs them,
//! or with the same models called directly in this process ([`system::Backend`]).

pub mod catalog;
pub mod ssp;
pub mod system;
pub mod unit;

pub use system::{Backend, Clock, Coupling, Options, Simulation, Trace};
pub use unit::{Fmu, Unit};
