//! The uniform structs the passes share with their WGSL.

use bytemuck::{Pod, Zeroable};
use fiberlod::bsdf::Params;

/// `BcsdfParams` in WGSL.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuParams {
    pub beta_r: f32,
    pub alpha_r: f32,
    pub beta_tt: f32,
    pub alpha_tt: f32,
    pub gamma_tt: f32,
    pub _pad: [f32; 3],
    pub a_r: [f32; 4],
    pub a_tt: [f32; 4],
    pub a_d: [f32; 4],
}

impl From<&Params> for GpuParams {
    fn from(p: &Params) -> Self {
        let v4 = |v: glam::Vec3| [v.x, v.y, v.z, 0.0];
        GpuParams {
            beta_r: p.beta_r,
            alpha_r: p.alpha_r,
            beta_tt: p.beta_tt,
            alpha_tt: p.alpha_tt,
            gamma_tt: p.gamma_tt,
            _pad: [0.0; 3],
            a_r: v4(p.a_r),
            a_tt: v4(p.a_tt),
            a_d: v4(p.a_d),
        }
    }
}
