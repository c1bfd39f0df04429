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

/// The tests' seeded generator: an LCG (Knuth's MMIX constants) whose top
/// 24 bits give uniform `f32`s in [0, 1).
#[cfg(test)]
pub(crate) struct TestRng(pub u64);

#[cfg(test)]
impl TestRng {
    pub fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}
