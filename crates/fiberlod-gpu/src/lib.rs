//! fiberlod's GPU half (wgpu 30, headless by default). Every WGSL function
//! has a Rust twin in `fiberlod-core`; the harness runs the WGSL on arrays
//! of inputs so tests can compare the two.

pub mod accumulate;
pub mod bake_gpu;
pub mod context;
pub mod harness;
pub mod mesh;
pub mod mesh_io;
pub mod ortho;
pub mod pass;
pub mod render;
pub mod scene_file;
pub mod shader;
pub mod ssaa;
pub mod timing;
pub mod tonemap;

pub use context::{Gpu, GpuError};
