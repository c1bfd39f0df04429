//! fiberlod core: far-field fiber BCSDF filtering on the CPU.
//!
//! The mathematics is specified in `shared/design/MATH.md`; each module cites
//! the section it implements.

pub mod bake;
pub mod bcsdf;
pub mod compare;
pub mod error;
pub mod filter;
pub mod footprint;
pub mod lobes;
pub mod metrics;
pub mod raster;
pub mod reference;
pub mod scene;
pub mod tangent_map;
pub mod vmf;

pub use error::{Error, Result};
