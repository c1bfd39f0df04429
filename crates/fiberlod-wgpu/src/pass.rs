//! Pieces every full-screen or mesh pass shares: the bind group layout
//! (uniforms, the bake's texture array, its sampler), the trilinear
//! repeating sampler, shader creation with validation, and HDR readback.

use crate::bake_texture::GpuBake;
use crate::{Gpu, GpuError};
use fiberlod::image::Image;
use fiberlod::shader;
use glam::Vec3;

/// The HDR colour target.
pub const TARGET: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The HDR colour target of multisampled passes: WebGPU guarantees 4×
/// multisampling and resolve for it, not for [`TARGET`]. Its 11-bit
/// mantissa rounds by at most 2⁻¹¹ relative, far below any filter's error.
pub const MSAA_TARGET: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The passes' shader modules, each beside its Rust file (with
/// [`crate::uniforms`]'s generated `uniforms`).
const PASS_MODULES: &[(&str, &str)] = &[
    ("harness", include_str!("harness.wgsl")),
    ("ortho", include_str!("passes/ortho.wgsl")),
    ("shade", include_str!("passes/shade.wgsl")),
    ("api", include_str!("passes/api.wgsl")),
    ("api_fragment", include_str!("passes/api_fragment.wgsl")),
    ("mesh_common", include_str!("passes/mesh_common.wgsl")),
    ("scene", include_str!("passes/mesh.wgsl")),
    ("reference", include_str!("passes/reference.wgsl")),
    ("display", include_str!("passes/display.wgsl")),
    ("tonemap", include_str!("passes/tonemap.wgsl")),
    ("composite", include_str!("passes/composite.wgsl")),
    ("accumulate", include_str!("passes/accumulate.wgsl")),
    ("ssaa", include_str!("passes/ssaa.wgsl")),
];

/// Every module a pass can import: the library's, `uniforms` and the
/// passes'.
pub fn modules() -> Vec<(&'static str, String)> {
    let mut m = shader::modules();
    m.push(("uniforms", crate::uniforms::wgsl()));
    m.push(("shade_uniforms", crate::uniforms::shade_wgsl()));
    m.extend(PASS_MODULES.iter().map(|(n, s)| (*n, s.to_string())));
    m
}

/// Shader `name` with all its imports, as one WGSL source.
pub fn compose(name: &str) -> Result<String, shader::ComposeError> {
    let m = modules();
    shader::compose_from(&m.iter().map(|(n, s)| (*n, s.as_str())).collect::<Vec<_>>(), name)
}

/// Composes and compiles shader `name`, turning validation errors into
/// [`GpuError::Shader`].
pub fn module(gpu: &Gpu, name: &str) -> Result<wgpu::ShaderModule, GpuError> {
    let src = compose(name).map_err(|e| GpuError::Shader { name: name.into(), msg: e.to_string() })?;
    let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    match pollster::block_on(scope.pop()) {
        Some(e) => Err(GpuError::Shader { name: name.into(), msg: e.to_string() }),
        None => Ok(module),
    }
}

/// A pipeline with one bind group (`layout`), `vs_main` and `fs_main` from
/// `module`, writing the HDR [`TARGET`] (or, at 4 `samples` per pixel,
/// [`MSAA_TARGET`]), with values for `fs_main`'s pipeline-overridable
/// `constants`, which the driver compiles in: branches on them cost nothing.
#[allow(clippy::too_many_arguments)]
pub fn hdr_pipeline(
    gpu: &Gpu,
    module: &wgpu::ShaderModule,
    layout: &wgpu::BindGroupLayout,
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    primitive: wgpu::PrimitiveState,
    depth_stencil: Option<wgpu::DepthStencilState>,
    constants: &[(&str, f64)],
    samples: u32,
) -> wgpu::RenderPipeline {
    let pipeline_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: None,
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers,
        },
        primitive,
        depth_stencil,
        multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            targets: &[Some(wgpu::ColorTargetState {
                format: if samples > 1 { MSAA_TARGET } else { TARGET },
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Binding 0: uniforms; 1: the bake's `texture_2d_array`; 2: its sampler;
/// 3: the compact layout's packed level 0 (`GpuBake::base`); 4: the bake's
/// unfiltered full-precision level 0 (`GpuBake::level0`, a 2D array: with
/// colour, its second layer the yarn's RGB). Bindings 1–3 are
/// `shade.wgsl`'s, the ones the exported library declares too.
pub fn stats_layout(gpu: &Gpu, stages: wgpu::ShaderStages) -> wgpu::BindGroupLayout {
    let frag = wgpu::ShaderStages::FRAGMENT;
    gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("stats"),
        entries: &[
            uniform_entry(0, stages),
            float_texture_entry(1, frag, true, wgpu::TextureViewDimension::D2Array),
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: frag,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
            float_texture_entry(4, frag, false, wgpu::TextureViewDimension::D2Array),
            wgpu::BindGroupLayoutEntry {
                binding: 3,
                visibility: frag,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Uint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
        ],
    })
}

/// A uniform-buffer binding.
pub fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A float texture binding, `filterable` or not.
pub fn float_texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    filterable: bool,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

/// Uploads `uniforms` and binds them with the bake's texture array and
/// `sampler`, as [`stats_layout`] describes.
pub fn bind_stats(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    uniforms: &[u8],
    bake: &GpuBake,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    bind_stats_with(gpu, layout, &uniform_buffer(gpu, uniforms), bake, sampler)
}

/// A uniform buffer holding `uniforms`, rewritable with `Queue::write_buffer`.
pub fn uniform_buffer(gpu: &Gpu, uniforms: &[u8]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("uniforms"),
        contents: uniforms,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    })
}

/// [`bind_stats`] over a uniform buffer the caller keeps.
pub fn bind_stats_with(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    ubuf: &wgpu::Buffer,
    bake: &GpuBake,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("stats"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&bake.view) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(sampler) },
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&bake.base) },
            wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&bake.level0) },
        ],
    })
}

/// A render pass that clears `target` to black and `depth`, if any, to 1,
/// optionally writing timestamps at its start and end.
pub fn begin_pass<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    depth: Option<&wgpu::TextureView>,
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    begin_pass_resolving(enc, target, None, depth, timestamps)
}

/// [`begin_pass`] into a multisampled `target`, averaged into `resolve`
/// (when given) as the pass ends, inside its timestamps.
pub fn begin_pass_resolving<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    resolve: Option<&wgpu::TextureView>,
    depth: Option<&wgpu::TextureView>,
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    begin_pass_with(enc, target, resolve, depth, timestamps, true)
}

/// [`begin_pass_resolving`] that clears only when `clear`, else keeps the
/// targets' contents (a frame drawn in bands under a scissor).
pub fn begin_pass_with<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    resolve: Option<&wgpu::TextureView>,
    depth: Option<&wgpu::TextureView>,
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    clear: bool,
) -> wgpu::RenderPass<'e> {
    let (colour_load, depth_load) = if clear {
        (wgpu::LoadOp::Clear(wgpu::Color::BLACK), wgpu::LoadOp::Clear(1.0))
    } else {
        (wgpu::LoadOp::Load, wgpu::LoadOp::Load)
    };
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("pass"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: resolve,
            ops: wgpu::Operations { load: colour_load, store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: depth.map(|view| wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations { load: depth_load, store: wgpu::StoreOp::Store }),
            stencil_ops: None,
        }),
        timestamp_writes: timestamps,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Trilinear filtering with repeat addressing: tiling maps, linear MIPs.
/// (Anisotropic filtering is the shader's, `footprint.wgsl`, so that the
/// `mip` reference can take the same lookups.)
pub fn trilinear_sampler(gpu: &Gpu) -> wgpu::Sampler {
    gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("stats sampler"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    })
}

pub fn colour_target(gpu: &Gpu, w: u32, h: u32) -> wgpu::Texture {
    colour_target_of(gpu, w, h, TARGET)
}

/// A [`colour_target`] of `format` ([`TARGET`] or [`MSAA_TARGET`], the
/// resolve target of a multisampled pass).
pub fn colour_target_of(gpu: &Gpu, w: u32, h: u32, format: wgpu::TextureFormat) -> wgpu::Texture {
    colour_target_with(gpu, w, h, format, wgpu::TextureUsages::empty())
}

/// A [`colour_target_of`] with `extra` usages as well (a compute pass's
/// storage target).
pub fn colour_target_with(
    gpu: &Gpu,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    extra: wgpu::TextureUsages,
) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("hdr target"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        // Sampled by the reference's accumulation pass.
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING
            | extra,
        view_formats: &[],
    })
}

/// A pipeline of one full-screen triangle (`vs_main` of `module`) and the
/// fragment entry `entry`, writing `format` without blending; `layout`
/// `None` derives it from the shader.
pub fn fullscreen_pipeline(
    gpu: &Gpu,
    module: &wgpu::ShaderModule,
    entry: &str,
    format: wgpu::TextureFormat,
    layout: Option<&wgpu::PipelineLayout>,
) -> wgpu::RenderPipeline {
    gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A [`TARGET`]-format texture holding `texels` (row-major, top row
/// first), for a pass to read.
pub fn texture_with(gpu: &Gpu, (w, h): (u32, u32), texels: &[[f32; 4]], label: &str) -> wgpu::Texture {
    use wgpu::util::DeviceExt;
    gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: TARGET,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(texels),
    )
}

/// Submits `enc` after appending a copy of `target` ([`TARGET`] or
/// [`MSAA_TARGET`] format), waits, and returns the linear image.
pub fn finish_and_read(gpu: &Gpu, enc: wgpu::CommandEncoder, target: &wgpu::Texture) -> Result<Image, GpuError> {
    let mut img = Image::new(target.width(), target.height());
    for (o, p) in img.data.iter_mut().zip(finish_and_read_texels(gpu, enc, target)?) {
        *o = Vec3::new(p[0], p[1], p[2]);
    }
    Ok(img)
}

/// [`finish_and_read`] with all four channels, row-major, top row first.
pub fn finish_and_read_texels(
    gpu: &Gpu,
    enc: wgpu::CommandEncoder,
    target: &wgpu::Texture,
) -> Result<Vec<[f32; 4]>, GpuError> {
    Ok(if target.format() == MSAA_TARGET {
        let bytes = finish_and_read_bytes(gpu, enc, target, 8)?;
        let texels: Vec<[half::f16; 4]> = bytemuck::pod_collect_to_vec(&bytes);
        texels.iter().map(|p| p.map(half::f16::to_f32)).collect()
    } else {
        bytemuck::pod_collect_to_vec(&finish_and_read_bytes(gpu, enc, target, 16)?)
    })
}

/// Submits `enc` after appending a copy of `target`, whose texels are
/// `texel` bytes, waits, and returns its rows unpadded, top row first.
pub fn finish_and_read_bytes(
    gpu: &Gpu,
    mut enc: wgpu::CommandEncoder,
    target: &wgpu::Texture,
    texel: u32,
) -> Result<Vec<u8>, GpuError> {
    let (w, h) = (target.width(), target.height());
    // Rows of the readback are padded to the copy alignment.
    let row = (texel * w).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (row * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: target,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    gpu.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    let fail = |e: &dyn std::fmt::Display| GpuError::Readback(e.to_string());
    gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| fail(&e))?;
    rx.recv().map_err(|e| fail(&e))?.map_err(|e| fail(&e))?;
    let data = readback.slice(..).get_mapped_range().map_err(|e| fail(&e))?;
    let mut out = Vec::with_capacity((texel * w * h) as usize);
    for y in 0..h as usize {
        out.extend_from_slice(&data[y * row as usize..y * row as usize + (texel * w) as usize]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    /// Every pass's shader, composed with its imports, parses and validates
    /// with naga.
    #[test]
    fn every_pass_module_validates() {
        for (name, _) in super::modules() {
            let src = super::compose(name).unwrap();
            let module =
                naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        }
    }
}
