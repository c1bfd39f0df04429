//! The plane-ortho scene rendered on the GPU by a fragment shader, with
//! hardware trilinear sampling and the LoD from the UV derivatives: the
//! GPU twin of `fiberlod::ortho::render`.

use crate::bake_texture::GpuBake;
use crate::passes::mesh::Shading;
use crate::timing::{self, FrameTimes};
use crate::uniforms::OrthoUniforms;
use crate::{pass, Gpu, GpuError};
use fiberlod::bsdf::Params;
use fiberlod::image::Image;
use fiberlod::ortho::OrthoView;
use glam::Vec3;

/// One pipeline per method, K, colour and `separate`, made on first use,
/// with them compiled in (as `MeshRenderer` does), so that frame times are
/// each method's own.
pub struct OrthoRenderer {
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    pipelines: std::sync::Mutex<std::collections::HashMap<(u32, u32, bool, bool), wgpu::RenderPipeline>>,
}

impl OrthoRenderer {
    pub fn new(gpu: &Gpu) -> Result<OrthoRenderer, GpuError> {
        let module = pass::module(gpu, "ortho")?;
        let layout = pass::stats_layout(gpu, wgpu::ShaderStages::FRAGMENT);
        Ok(OrthoRenderer { module, layout, sampler: pass::trilinear_sampler(gpu), pipelines: Default::default() })
    }

    fn pipeline(&self, gpu: &Gpu, shading: Shading, k: u32, colour: bool) -> wgpu::RenderPipeline {
        let id = shading.method.index() as u32;
        let separate = shading.separate;
        let mut cache = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        cache
            .entry((id, k, colour, separate))
            .or_insert_with(|| {
                let constants = [
                    ("METHOD", id as f64),
                    ("K", k as f64),
                    ("COLOUR", colour as u32 as f64),
                    ("SEPARATE", separate as u32 as f64),
                ];
                pass::hdr_pipeline(gpu, &self.module, &self.layout, &[], Default::default(), None, &constants, 1)
            })
            .clone()
    }

    /// Renders `method` (or `separate`) over `bake` (which must have
    /// covariance for `vmf`) under light `wi` seen from `wo`.
    pub fn render(
        &self,
        gpu: &Gpu,
        bake: &GpuBake,
        method: impl Into<Shading>,
        params: &Params,
        view: &OrthoView,
        (wi, wo): (Vec3, Vec3),
    ) -> Result<Image, GpuError> {
        let p = self.prepare(gpu, bake, method, params, view, (wi, wo))?;
        let enc = self.encode(gpu, &p, None);
        pass::finish_and_read(gpu, enc, &p.target)
    }

    /// Median frame time of `method` over `frames` frames after one warm-up
    /// frame, measured as [`MeshRenderer::time_frames`](crate::passes::mesh::MeshRenderer::time_frames)
    /// measures it: GPU timestamps around the pass where the device has
    /// them, else fenced wall-clock time. Targets are made once, outside
    /// the timed region.
    #[allow(clippy::too_many_arguments)]
    pub fn time_frames(
        &self,
        gpu: &Gpu,
        bake: &GpuBake,
        method: impl Into<Shading>,
        params: &Params,
        view: &OrthoView,
        dirs: (Vec3, Vec3),
        frames: usize,
    ) -> Result<FrameTimes, GpuError> {
        let p = self.prepare(gpu, bake, method, params, view, dirs)?;
        let mut t = timing::time_interleaved(gpu, 1, frames, |_, qs| self.encode(gpu, &p, qs))?;
        Ok(t.remove(0))
    }

    fn prepare(
        &self,
        gpu: &Gpu,
        bake: &GpuBake,
        method: impl Into<Shading>,
        params: &Params,
        view: &OrthoView,
        (wi, wo): (Vec3, Vec3),
    ) -> Result<Prepared, GpuError> {
        let shading = method.into();
        bake.check_method(shading.method, "ortho")?;
        let (w, h) = (view.width, view.height);
        let u = OrthoUniforms {
            params: params.into(),
            wi: [wi.x, wi.y, wi.z, 0.0],
            wo: [wo.x, wo.y, wo.z, 0.0],
            map_size: bake.size as f32,
            pixel_size: view.pixel_size() as f32,
            offset: [view.offset.0, view.offset.1],
            node_floor: bake.storage.node_floor(),
            _pad0: 0.0,
            _pad1: [0.0; 2],
        };
        let bind = pass::bind_stats(gpu, &self.layout, bytemuck::bytes_of(&u), bake, &self.sampler);
        let target = pass::colour_target(gpu, w, h);
        let target_view = target.create_view(&Default::default());
        Ok(Prepared { pipeline: self.pipeline(gpu, shading, bake.k, bake.colour), bind, target, target_view })
    }

    fn encode(&self, gpu: &Gpu, p: &Prepared, timestamps: Option<&wgpu::QuerySet>) -> wgpu::CommandEncoder {
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ortho") });
        {
            let mut rp = pass::begin_pass(&mut enc, &p.target_view, None, timing::pass_writes(timestamps));
            rp.set_pipeline(&p.pipeline);
            rp.set_bind_group(0, &p.bind, &[]);
            rp.draw(0..3, 0..1);
        }
        enc
    }
}

/// Everything one frame binds, made once.
struct Prepared {
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    target: wgpu::Texture,
    target_view: wgpu::TextureView,
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::bake::{Bake, BakeOptions};
    use fiberlod::filter::Method;
    use fiberlod::metrics::rel_mse;
    use fiberlod::ortho::{self, CONFIGS};
    use fiberlod::texture::{generate, Pattern, PatternParams};

    /// Every method's GPU image against the CPU core's: relative MSE ≤ 1e-4.
    /// On lavapipe the two agree to ≤ 3e-5 (run with `--nocapture`): the
    /// rounding of the default rgba16float storage, since its sampler
    /// weights are exact at these texel-aligned footprints and the WGSL
    /// mirrors the Rust; the bound leaves room for hardware whose
    /// LoD and filter weights are fixed-point (8 bits on many GPUs moves a
    /// fractional-LoD footprint by up to 1/512 of the level difference).
    #[test]
    fn plane_ortho_images_match_the_cpu() {
        let gpu = crate::device::test_gpu();
        let r = OrthoRenderer::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let p = Params::default();
        for m in Method::ALL {
            let bake = Bake::new(&map, m.bake_options(16, 1)).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            let f = m.filter(p);
            for cfg in [CONFIGS[0], CONFIGS[4], CONFIGS[7]] {
                for lod in [0.0, 2.0, 3.5, 5.0] {
                    let view = OrthoView { width: 48, height: 40, lod, offset: (3.0, 5.0) };
                    let cpu = ortho::render(&bake, f.as_ref(), &view, cfg.wi(), cfg.wo()).unwrap();
                    let g = r.render(&gpu, &gb, m, &p, &view, (cfg.wi(), cfg.wo())).unwrap();
                    let e = rel_mse(&g, &cpu).unwrap();
                    eprintln!("{m} {} LoD {lod}: relative MSE GPU vs CPU {e:.2e}", cfg.id);
                    assert!(e <= 1e-4, "{m} {} LoD {lod}: {e}", cfg.id);
                }
            }
        }
    }

    /// A coloured bake (a random linear RGB per texel) on the plane-ortho
    /// scene: every method's GPU image and `separate`'s against the CPU
    /// core's, relative MSE ≤ 1e-4 as above (f16 statistics, f16 colour
    /// layers); and the image is coloured, not grey: its red-to-blue ratio
    /// exceeds the uncoloured bake's by 0.5 % (measured 1.5 % and up: the
    /// white R lobe dominates in front light).
    #[test]
    fn coloured_plane_ortho_images_match_the_cpu() {
        let gpu = crate::device::test_gpu();
        let r = OrthoRenderer::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let mut rng = fiberlod::rng::SplitMix64::new(11);
        let rgb = (0..64 * 64).map(|_| Vec3::new(0.8 * rng.next_f32() + 0.2, 0.5, 0.2 * rng.next_f32())).collect();
        let plain = map.clone();
        let map = map.with_colour(rgb).unwrap();
        let p = Params::default();
        let shadings = Method::ALL.iter().map(|&m| Shading::from(m)).chain([Shading::SEPARATE]);
        for s in shadings {
            let bake = Bake::new(&map, s.method.bake_options(16, 1)).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            assert!(gb.colour);
            let white = GpuBake::new(&gpu, &Bake::new(&plain, s.method.bake_options(16, 1)).unwrap()).unwrap();
            let f = fiberlod::filter::by_name(s.name(), p).unwrap();
            for cfg in [CONFIGS[0], CONFIGS[7]] {
                for lod in [0.0, 2.5, 5.0] {
                    let view = OrthoView { width: 32, height: 24, lod, offset: (3.0, 5.0) };
                    let cpu = ortho::render(&bake, f.as_ref(), &view, cfg.wi(), cfg.wo()).unwrap();
                    let g = r.render(&gpu, &gb, s, &p, &view, (cfg.wi(), cfg.wo())).unwrap();
                    let e = rel_mse(&g, &cpu).unwrap();
                    eprintln!("coloured {} {} LoD {lod}: relative MSE GPU vs CPU {e:.2e}", s.name(), cfg.id);
                    assert!(e <= 1e-4, "{} {} LoD {lod}: {e}", s.name(), cfg.id);
                    let ratio = |img: &Image| {
                        let m = img.data.iter().fold(Vec3::ZERO, |a, v| a + *v);
                        m.x / m.z
                    };
                    let grey = r.render(&gpu, &white, s, &p, &view, (cfg.wi(), cfg.wo())).unwrap();
                    let (rg, rw) = (ratio(&g), ratio(&grey));
                    assert!(rg > 1.005 * rw, "{}: red/blue {rg} coloured, {rw} white", s.name());
                }
            }
        }
    }

    /// Frame timing of the full-screen pass: one positive, finite time per
    /// frame, by GPU timestamps exactly when the device has them.
    #[test]
    fn ortho_frame_times_are_measured() {
        let gpu = crate::device::test_gpu();
        let r = OrthoRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Plain, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Plain) })
                .unwrap();
        let gb = GpuBake::new(&gpu, &Bake::new(&map, BakeOptions { k: 4, ..BakeOptions::default() }).unwrap()).unwrap();
        let view = OrthoView { width: 32, height: 32, lod: 2.0, offset: (0.0, 0.0) };
        let cfg = CONFIGS[4];
        let t = r.time_frames(&gpu, &gb, Method::Vmf, &Params::default(), &view, (cfg.wi(), cfg.wo()), 3).unwrap();
        assert_eq!(t.samples_ms.len(), 3);
        assert!(t.samples_ms.iter().all(|&x| x.is_finite() && x > 0.0), "{t:?}");
        let has_ts = gpu.device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        assert_eq!(t.clock == crate::timing::Clock::GpuTimestamps, has_ts);
    }
}
