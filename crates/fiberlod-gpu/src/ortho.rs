//! The plane-ortho scene rendered on the GPU by a fragment shader, with
//! hardware trilinear sampling and the LoD from the UV derivatives: the
//! GPU twin of `fiberlod_core::scene::render`.

use crate::bake_gpu::GpuBake;
use crate::harness::GpuParams;
use crate::{pass, Gpu, GpuError};
use bytemuck::{Pod, Zeroable};
use fiberlod_core::bcsdf::Params;
use fiberlod_core::filter::Method;
use fiberlod_core::raster::Image;
use fiberlod_core::scene::OrthoView;
use glam::Vec3;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct OrthoUniforms {
    params: GpuParams,
    wi: [f32; 4],
    wo: [f32; 4],
    map_size: f32,
    pixel_size: f32,
    offset: [f32; 2],
    k: u32,
    has_cov: u32,
    method: u32,
    _pad: u32,
}

pub struct OrthoRenderer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl OrthoRenderer {
    pub fn new(gpu: &Gpu) -> Result<OrthoRenderer, GpuError> {
        let module = pass::module(gpu, "ortho")?;
        let layout = pass::stats_layout(gpu, wgpu::ShaderStages::FRAGMENT);
        let pipeline = pass::hdr_pipeline(gpu, &module, &layout, &[], wgpu::PrimitiveState::default(), None);
        Ok(OrthoRenderer { pipeline, layout, sampler: pass::trilinear_sampler(gpu) })
    }

    /// Renders `method` over `bake` (which must have covariance for `vmf`)
    /// under light `wi` seen from `wo`.
    pub fn render(
        &self,
        gpu: &Gpu,
        bake: &GpuBake,
        method: Method,
        params: &Params,
        view: &OrthoView,
        (wi, wo): (Vec3, Vec3),
    ) -> Result<Image, GpuError> {
        if method == Method::Vmf && !bake.has_covariance {
            return Err(GpuError::Shader {
                name: "ortho".into(),
                msg: "vmf on the GPU reads per-cluster second moments; bake with covariance".into(),
            });
        }
        let dev = &gpu.device;
        let (w, h) = (view.width, view.height);
        let u = OrthoUniforms {
            params: params.into(),
            wi: [wi.x, wi.y, wi.z, 0.0],
            wo: [wo.x, wo.y, wo.z, 0.0],
            map_size: bake.size as f32,
            pixel_size: view.pixel_size(),
            offset: [view.offset.0, view.offset.1],
            k: bake.k,
            has_cov: bake.has_covariance as u32,
            method: method.index() as u32,
            _pad: 0,
        };
        let bind = pass::bind_stats(gpu, &self.layout, bytemuck::bytes_of(&u), bake, &self.sampler);
        let target = pass::colour_target(gpu, w, h);
        let target_view = target.create_view(&Default::default());
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ortho") });
        {
            let mut rp = pass::begin_pass(&mut enc, &target_view, None, None);
            rp.set_pipeline(&self.pipeline);
            rp.set_bind_group(0, &bind, &[]);
            rp.draw(0..3, 0..1);
        }
        pass::finish_and_read(gpu, enc, &target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod_core::bake::{Bake, BakeOptions};
    use fiberlod_core::compare::Entry;
    use fiberlod_core::metrics::rel_mse;
    use fiberlod_core::scene::{self, CONFIGS};
    use fiberlod_core::tangent_map::{generate, Pattern, PatternParams};

    /// Every method's GPU image against the CPU core's: relative MSE ≤ 1e-4.
    /// On lavapipe the two agree to ≤ 3e-5 (run with `--nocapture`): the
    /// rounding of the default rgba16float storage, since its sampler
    /// weights are exact at these texel-aligned footprints and the WGSL
    /// mirrors the Rust; the bound leaves room for hardware whose
    /// LoD and filter weights are fixed-point (8 bits on many GPUs moves a
    /// fractional-LoD footprint by up to 1/512 of the level difference).
    #[test]
    fn plane_ortho_images_match_the_cpu() {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
        let r = OrthoRenderer::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let p = Params::default();
        for m in Method::ALL {
            let e = Entry::method(m, 16);
            let bake =
                Bake::new(&map, BakeOptions { k: e.k, mode: e.clusters, covariance: e.covariance, seed: 1 }).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            let f = m.filter(p);
            for cfg in [CONFIGS[0], CONFIGS[4], CONFIGS[7]] {
                for lod in [0.0, 2.0, 3.5, 5.0] {
                    let view = OrthoView { width: 48, height: 40, lod, offset: (3.0, 5.0) };
                    let cpu = scene::render(&bake, f.as_ref(), &view, cfg.wi(), cfg.wo()).unwrap();
                    let g = r.render(&gpu, &gb, m, &p, &view, (cfg.wi(), cfg.wo())).unwrap();
                    let e = rel_mse(&g, &cpu).unwrap();
                    eprintln!("{m} {} LoD {lod}: relative MSE GPU vs CPU {e:.2e}", cfg.id);
                    assert!(e <= 1e-4, "{m} {} LoD {lod}: {e}", cfg.id);
                }
            }
        }
    }
}
