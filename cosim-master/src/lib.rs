//! A native co-simulation master for the systems of an SSP: the SSP format ([`ssp`]), the [`Unit`] trait
//! over an FMU loaded through its C ABI, as any simulator runs it, or a model called directly in this
//! process ([`system::Backend`]), and the master itself ([`Simulation`]). It links no model: the program
//! that does hands it a [`catalog::Catalog`].

pub mod archive;
pub mod catalog;
pub mod cli;
pub mod ssp;
pub mod system;
pub mod unit;

pub use catalog::{Catalog, Entry};
pub use system::{Backend, Clock, Coupling, Options, Simulation, Trace};
pub use unit::{Fmu, Unit};
