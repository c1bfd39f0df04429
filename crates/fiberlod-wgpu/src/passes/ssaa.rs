//! Supersampled shading (`render.ssaa`): a mesh frame is drawn at `s`
//! times its size, so each of a pixel's `s²` shading points has its own
//! surface point, frame and a footprint `1/s` as wide, and is resolved here
//! by a box average (`ssaa.wgsl` beside this file; CPU twin `Image::downsample`).

use crate::uniforms::SsaaUniforms;
use crate::{pass, Gpu, GpuError};

/// The resolve of one finer frame into its [`Resolve::frame`].
pub struct Resolve {
    pipeline: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    frame: wgpu::Texture,
    size: (u32, u32),
}

impl Resolve {
    /// The compute pipeline every [`Resolve`] runs: compile it once and pass
    /// it to [`Resolve::new`].
    pub fn pipeline(gpu: &Gpu) -> Result<wgpu::ComputePipeline, GpuError> {
        let module = pass::module(gpu, "ssaa")?;
        Ok(gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("ssaa resolve"),
            layout: None,
            module: &module,
            entry_point: Some("resolve"),
            compilation_options: Default::default(),
            cache: None,
        }))
    }

    /// The resolve of `fine` (any float colour format, both sides a
    /// multiple of `factor`) into a new [`pass::TARGET`] `factor` times
    /// smaller.
    pub fn new(gpu: &Gpu, pipeline: &wgpu::ComputePipeline, fine: &wgpu::Texture, factor: u32) -> Resolve {
        let size = (fine.width() / factor, fine.height() / factor);
        let frame = pass::colour_target_with(gpu, size.0, size.1, pass::TARGET, wgpu::TextureUsages::STORAGE_BINDING);
        let u = SsaaUniforms { factor, width: size.0, height: size.1, _pad: 0 };
        let ubuf = pass::uniform_buffer(gpu, bytemuck::bytes_of(&u));
        let (fine_view, frame_view) = (fine.create_view(&Default::default()), frame.create_view(&Default::default()));
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssaa resolve"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&fine_view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&frame_view) },
            ],
        });
        Resolve { pipeline: pipeline.clone(), bind, frame, size }
    }

    /// The resolved frame.
    pub fn frame(&self) -> &wgpu::Texture {
        &self.frame
    }

    /// Encodes the resolve, writing `timestamps` (as the frame's end) when given.
    pub fn encode(&self, enc: &mut wgpu::CommandEncoder, timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>) {
        let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("ssaa resolve"),
            timestamp_writes: timestamps,
        });
        cp.set_pipeline(&self.pipeline);
        cp.set_bind_group(0, &self.bind, &[]);
        cp.dispatch_workgroups(self.size.0.div_ceil(8), self.size.1.div_ceil(8), 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::image::Image;
    use glam::Vec3;

    /// The GPU resolve against `Image::downsample` on random HDR images
    /// (seeded), at factors 2–4 and sizes that are no multiple of the
    /// workgroup: both sum the same f32 values in the same order, so they
    /// agree to f32 rounding (1e-6 relative covers a fused multiply-add).
    #[test]
    fn resolve_matches_the_cpu_box_average() {
        let gpu = crate::device::test_gpu();
        let pipeline = Resolve::pipeline(&gpu).unwrap();
        let mut rng = fiberlod::rng::SplitMix64::new(0x5EED);
        let mut next = move || rng.next_f32();
        for (factor, w, h) in [(2, 13, 9), (3, 7, 11), (4, 10, 5)] {
            let (fw, fh) = (w * factor, h * factor);
            let data = (0..fw * fh).map(|_| Vec3::new(next(), next(), next()) * 20.0).collect();
            let fine = Image { width: fw, height: fh, data };
            let tex = upload(&gpu, &fine);
            let r = Resolve::new(&gpu, &pipeline, &tex, factor);
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            r.encode(&mut enc, None);
            let got = pass::finish_and_read(&gpu, enc, r.frame()).unwrap();
            let want = fine.downsample(factor).unwrap();
            assert_eq!((got.width, got.height), (w, h));
            let worst = got
                .data
                .iter()
                .zip(&want.data)
                .map(|(g, w)| ((*g - *w).abs() / w.abs().max(Vec3::splat(1e-3))).max_element())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-6, "factor {factor}: worst relative difference {worst:.2e}");
        }
    }

    fn upload(gpu: &Gpu, img: &Image) -> wgpu::Texture {
        let texels: Vec<[f32; 4]> = img.data.iter().map(|v| [v.x, v.y, v.z, 1.0]).collect();
        pass::texture_with(gpu, (img.width, img.height), &texels, "fine")
    }
}
