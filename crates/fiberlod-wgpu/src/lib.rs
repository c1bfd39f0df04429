//! fiberlod on the GPU, through wgpu 30 (headless by default): the device,
//! the bake as one mip-mapped texture array, and the render passes. Every
//! WGSL function the passes call has a Rust twin in the `fiberlod` crate;
//! the test harness runs the WGSL on arrays of inputs so the tests can
//! compare the two.
//!
//! | module | what |
//! |---|---|
//! | [`device`] | adapter and device, with errors that say what to install |
//! | [`bake_texture`] | a bake as one `texture_2d_array` with full mips |
//! | [`passes`] | plane-ortho, meshes, the supersampled references, SSAA resolve, tonemapping, accumulation |
//! | [`uniforms`] | the uniform structs the passes share with their WGSL |
//! | [`export`] | `fiberlod export`: the bake as KTX2, the manifest, the shading library in five languages |
//! | [`tier`] | the budget ladder: named shader configurations per platform |
//! | [`timing`] | frame clocks: timestamp queries, or fenced wall-clock |

pub mod bake_texture;
pub mod device;
pub mod export;
#[cfg(test)]
mod harness;
pub mod isa;
pub mod pass;
pub mod passes;
pub mod tier;
pub mod timing;
pub mod uniforms;

pub use device::{Gpu, GpuError};
