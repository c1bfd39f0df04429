//! The render passes, each with its WGSL beside it.

pub mod accumulate;
pub mod composite;
pub mod mesh;
pub mod ortho;
pub mod ssaa;
pub mod tonemap;
