//! fiberlod core: far-field fiber BCSDF filtering on the CPU.
//!
//! The mathematics is specified in `shared/design/MATH.md`; each module cites
//! the section it implements.

pub mod error;
pub mod metrics;
pub mod raster;
pub mod tangent_map;

pub use error::{Error, Result};
