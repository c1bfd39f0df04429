//! The tonemapping pass (`tonemap.wgsl` beside this file): a linear HDR image to
//! 8-bit sRGB on the GPU, the twin of `fiberlod::image::Image::to_srgb8`.

use crate::{pass, Gpu, GpuError};
use fiberlod::image::Image;

const LDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

pub struct Tonemapper {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl Tonemapper {
    pub fn new(gpu: &Gpu) -> Result<Tonemapper, GpuError> {
        let module = pass::module(gpu, "tonemap")?;
        let dev = &gpu.device;
        let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tonemap"),
            entries: &[
                pass::uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                pass::float_texture_entry(1, wgpu::ShaderStages::FRAGMENT, false, wgpu::TextureViewDimension::D2),
            ],
        });
        let pipeline_layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tonemap"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = pass::fullscreen_pipeline(gpu, &module, "fs_main", LDR, Some(&pipeline_layout));
        Ok(Tonemapper { pipeline, layout })
    }

    /// `img` scaled by `exposure` (finite, positive), clamped, sRGB-encoded
    /// and rounded to 8 bits: 3 bytes per pixel, top row first.
    pub fn run(&self, gpu: &Gpu, img: &Image, exposure: f32) -> Result<Vec<u8>, GpuError> {
        if !(exposure.is_finite() && exposure > 0.0) {
            return Err(GpuError::Readback(format!("tonemap: exposure {exposure} must be finite and positive")));
        }
        let (w, h) = (img.width, img.height);
        let dev = &gpu.device;
        let size = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
        let texels: Vec<[f32; 4]> = img.data.iter().map(|v| [v.x, v.y, v.z, 1.0]).collect();
        let hdr = pass::texture_with(gpu, (w, h), &texels, "tonemap input");
        let target = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("tonemapped"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: LDR,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let u = crate::uniforms::ToneUniforms { exposure, _pad0: 0.0, _pad1: 0.0, _pad2: 0.0 };
        let ubuf = pass::uniform_buffer(gpu, bytemuck::bytes_of(&u));
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&hdr.create_view(&Default::default())),
                },
            ],
        });
        let view = target.create_view(&Default::default());
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("tonemap") });
        {
            let mut rp = pass::begin_pass(&mut enc, &view, None, None);
            rp.set_pipeline(&self.pipeline);
            rp.set_bind_group(0, &bind, &[]);
            rp.draw(0..3, 0..1);
        }
        let rgba = pass::finish_and_read_bytes(gpu, enc, &target, 4)?;
        Ok(rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The GPU pass against `Image::to_srgb8` on values spanning black,
    /// the sRGB toe, mid-tones, overexposure, negatives and NaN. Both
    /// evaluate the same formula in f32; `pow` may differ by a few ulps,
    /// which moves a value across a rounding boundary only when it lies
    /// within ~1e-6 of one, so at most one count of difference is allowed,
    /// in at most 1 % of the channels.
    #[test]
    fn gpu_tonemap_matches_the_cpu() {
        let gpu = crate::device::test_gpu();
        let t = Tonemapper::new(&gpu).unwrap();
        let (w, h) = (97u32, 61u32);
        let mut rng = fiberlod::rng::SplitMix64::new(9);
        let mut next = move || rng.next_f32();
        let img = Image::from_fn(w, h, |_, _| Vec3::ZERO);
        let mut img = img;
        for (i, v) in img.data.iter_mut().enumerate() {
            *v = match i % 7 {
                0 => Vec3::new(f32::NAN, -1.0, 0.0),
                1 => Vec3::splat(next() * 0.01),
                _ => Vec3::new(next(), next() * 3.0, next() * next()) * 2.0,
            };
        }
        let exposure = 0.8;
        let gpu_bytes = t.run(&gpu, &img, exposure).unwrap();
        let cpu_bytes = img.to_srgb8(exposure);
        assert_eq!(gpu_bytes.len(), cpu_bytes.len());
        let mut off = 0;
        for (i, (g, c)) in gpu_bytes.iter().zip(&cpu_bytes).enumerate() {
            assert!(g.abs_diff(*c) <= 1, "channel {i}: GPU {g} vs CPU {c}");
            off += (g != c) as usize;
        }
        eprintln!("tonemap: {off} of {} channels differ by one count", cpu_bytes.len());
        assert!(off * 100 <= cpu_bytes.len(), "{off} channels differ");
        assert!(t.run(&gpu, &img, 0.0).is_err());
    }
}
