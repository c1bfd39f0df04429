//! The supersampled reference's per-pixel running mean and variance, kept
//! on the GPU (`accumulate.wgsl` beside this file), so a pass costs no readback.

use crate::uniforms::AccUniforms;
use crate::{pass, Gpu, GpuError};
use fiberlod::image::Image;
use glam::Vec3;

/// Running statistics of the samples rendered into one target.
pub struct Accumulation {
    pipeline: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    ubuf: wgpu::Buffer,
    mean: wgpu::Buffer,
    m2: wgpu::Buffer,
    size: (u32, u32),
}

impl Accumulation {
    /// The compute pipeline every [`Accumulation`] runs: compile it once and
    /// pass it to [`Accumulation::new`] for each reference.
    pub fn pipeline(gpu: &Gpu) -> Result<wgpu::ComputePipeline, GpuError> {
        let module = pass::module(gpu, "accumulate")?;
        Ok(gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("accumulate"),
            layout: None,
            module: &module,
            entry_point: Some("accumulate"),
            compilation_options: Default::default(),
            cache: None,
        }))
    }

    /// Zeroed statistics for the samples that passes render into `target`
    /// (a [`pass::colour_target`], or the resolve target of a multisampled
    /// pass), run by `pipeline` ([`Accumulation::pipeline`]).
    pub fn new(gpu: &Gpu, pipeline: &wgpu::ComputePipeline, target: &wgpu::Texture) -> Accumulation {
        let dev = &gpu.device;
        let (w, h) = (target.width(), target.height());
        let storage = |label| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16 * (w * h) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let (mean, m2) = (storage("running mean"), storage("running squared deviations"));
        let ubuf = pass::uniform_buffer(gpu, bytemuck::bytes_of(&AccUniforms { n: 1.0, width: w, height: h, _pad: 0 }));
        let pipeline = pipeline.clone();
        let view = target.create_view(&Default::default());
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("accumulate"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 2, resource: mean.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: m2.as_entire_binding() },
            ],
        });
        Accumulation { pipeline, bind, ubuf, mean, m2, size: (w, h) }
    }

    /// Adds the target's current contents as sample `n` (1-based) once
    /// `enc` is submitted; `n` is written to the queue now, so submit `enc`
    /// before the next call.
    pub fn add(&self, gpu: &Gpu, enc: &mut wgpu::CommandEncoder, n: u32) {
        let (w, h) = self.size;
        let u = AccUniforms { n: n as f32, width: w, height: h, _pad: 0 };
        gpu.queue.write_buffer(&self.ubuf, 0, bytemuck::bytes_of(&u));
        let mut cp =
            enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("accumulate"), timestamp_writes: None });
        cp.set_pipeline(&self.pipeline);
        cp.set_bind_group(0, &self.bind, &[]);
        cp.dispatch_workgroups(w.div_ceil(8), h.div_ceil(8), 1);
    }

    /// The running mean and squared deviations (`vec4<f32>` per pixel).
    pub fn buffers(&self) -> (&wgpu::Buffer, &wgpu::Buffer) {
        (&self.mean, &self.m2)
    }

    /// The mean of `n` samples and the standard error of that mean,
    /// `√(var / n)` with the sample variance.
    pub fn read(&self, gpu: &Gpu, n: u32) -> Result<(Image, Image), GpuError> {
        let (w, h) = self.size;
        let mean = read_buffer(gpu, &self.mean)?;
        let m2 = read_buffer(gpu, &self.m2)?;
        let n = n.max(1) as f32;
        let (mut mu, mut se) = (Image::new(w, h), Image::new(w, h));
        for i in 0..(w * h) as usize {
            mu.data[i] = Vec3::new(mean[i][0], mean[i][1], mean[i][2]);
            let var = Vec3::new(m2[i][0], m2[i][1], m2[i][2]).max(Vec3::ZERO) / (n - 1.0).max(1.0);
            se.data[i] = (var / n).map(f32::sqrt);
        }
        Ok((mu, se))
    }
}

fn read_buffer(gpu: &Gpu, buf: &wgpu::Buffer) -> Result<Vec<[f32; 4]>, GpuError> {
    let fail = |e: &dyn std::fmt::Display| GpuError::Readback(e.to_string());
    let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("statistics readback"),
        size: buf.size(),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buf, 0, &readback, 0, buf.size());
    gpu.queue.submit([enc.finish()]);
    readback.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| fail(&e))?;
    let data = readback.slice(..).get_mapped_range().map_err(|e| fail(&e))?;
    Ok(bytemuck::cast_slice(&data).to_vec())
}
