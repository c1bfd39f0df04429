//! Meshes under the scene file's camera and lights, shaded with any method.

use crate::bake_gpu::GpuBake;
use crate::harness::GpuParams;
use crate::mesh::{Mesh, Vertex};
use crate::scene_file::{Camera, Light, SceneFile};
use crate::{pass, Gpu, GpuError};
use bytemuck::{Pod, Zeroable};
use fiberlod_core::filter::Method;
use fiberlod_core::raster::Image;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuLight {
    pos_or_dir: [f32; 4],
    radiance: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct SceneUniforms {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    params: GpuParams,
    lights: [GpuLight; 4],
    n_lights: u32,
    method: u32,
    k: u32,
    _pad: u32,
}

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub struct MeshRenderer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl MeshRenderer {
    pub fn new(gpu: &Gpu) -> Result<MeshRenderer, GpuError> {
        let dev = &gpu.device;
        let module = pass::module(gpu, "scene")?;
        let layout = pass::stats_layout(gpu, wgpu::ShaderStages::VERTEX_FRAGMENT);
        let pipeline_layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32x3, 3 => Float32x3, 4 => Float32x3];
        let pipeline = dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            // Cloth is seen from both sides; nothing is culled.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: pass::TARGET,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(MeshRenderer { pipeline, layout, sampler: pass::trilinear_sampler(gpu) })
    }

    /// Renders `mesh` as `scene` describes, with `method` over `bake`, at
    /// `size` pixels; returns linear radiance.
    pub fn render(
        &self,
        gpu: &Gpu,
        scene: &SceneFile,
        mesh: &Mesh,
        bake: &GpuBake,
        method: Method,
        size: (u32, u32),
    ) -> Result<Image, GpuError> {
        if method == Method::Vmf && !bake.has_covariance {
            return Err(GpuError::Shader {
                name: "scene".into(),
                msg: "vmf on the GPU reads per-cluster second moments; bake with covariance".into(),
            });
        }
        let dev = &gpu.device;
        let (w, h) = size;
        let mut lights = [GpuLight::zeroed(); 4];
        for (g, l) in lights.iter_mut().zip(&scene.lights) {
            *g = match *l {
                Light::Directional { towards, irradiance } => {
                    GpuLight { pos_or_dir: [towards[0], towards[1], towards[2], 0.0], radiance: [irradiance; 4] }
                }
                Light::Point { position, intensity } => {
                    GpuLight { pos_or_dir: [position[0], position[1], position[2], 1.0], radiance: [intensity; 4] }
                }
            };
        }
        let (eye, target, _) = scene.camera.frame();
        let eye = match scene.camera {
            Camera::Perspective { .. } => [eye.x, eye.y, eye.z, 1.0],
            Camera::Orthographic { .. } => {
                let d = (eye - target).normalize();
                [d.x, d.y, d.z, 0.0]
            }
        };
        let u = SceneUniforms {
            view_proj: scene.camera.view_proj(w as f32 / h as f32).to_cols_array_2d(),
            eye,
            params: (&scene.params()).into(),
            lights,
            n_lights: scene.lights.len() as u32,
            method: Method::ALL.iter().position(|m| *m == method).expect("a method") as u32,
            k: bake.k,
            _pad: 0,
        };
        let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene uniforms"),
            contents: bytemuck::bytes_of(&u),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let vbuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&mesh.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let ibuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&bake.view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        });
        let target = pass::colour_target(gpu, w, h);
        let target_view = target.create_view(&Default::default());
        let depth = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("scene") });
        {
            let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            rp.set_pipeline(&self.pipeline);
            rp.set_bind_group(0, &bind, &[]);
            rp.set_vertex_buffer(0, vbuf.slice(..));
            rp.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
            rp.draw_indexed(0..mesh.indices.len() as u32, 0, 0..1);
        }
        pass::finish_and_read(gpu, enc, &target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ortho::OrthoRenderer;
    use fiberlod_core::bake::{Bake, BakeOptions};
    use fiberlod_core::compare::Entry;
    use fiberlod_core::metrics::rel_mse;
    use fiberlod_core::scene::{OrthoView, CONFIGS};
    use fiberlod_core::tangent_map::{generate, Pattern, PatternParams};

    /// A plane seen straight down by an orthographic camera is the
    /// plane-ortho scene: the mesh path (vertex transform, interpolated TBN,
    /// derivative LoD) must reproduce the full-screen renderer's image, up to
    /// the vertical flip between world +y and image rows.
    #[test]
    fn top_view_of_the_plane_is_the_ortho_scene() {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
        let (mr, or) = (MeshRenderer::new(&gpu).unwrap(), OrthoRenderer::new(&gpu).unwrap());
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let (px, lod) = (64u32, 2.0f32);
        let tiles = lod.exp2() * px as f32 / 64.0;
        let cfg = CONFIGS[5]; // B2: seen from straight above, lit from behind
        let wi = cfg.wi();
        let text = format!(
            "[mesh]\nkind = \"plane\"\nsize = 2.0\n[camera]\nkind = \"orthographic\"\neye = [0.0, 0.0, 3.0]\n\
             target = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nheight = 2.0\n[[light]]\nkind = \"directional\"\n\
             towards = [{}, {}, {}]\nirradiance = 1.0\n[texture]\nmap = \"builtin:knit\"\ntiles = {tiles}\n",
            wi.x, wi.y, wi.z
        );
        let scene = SceneFile::parse(&text).unwrap();
        let mesh = Mesh::plane(2.0, tiles);
        let p = scene.params();
        for m in Method::ALL {
            let e = Entry::method(m, 16);
            let bake =
                Bake::new(&map, BakeOptions { k: e.k, mode: e.clusters, covariance: e.covariance, seed: 1 }).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            let img = mr.render(&gpu, &scene, &mesh, &gb, m, (px, px)).unwrap();
            let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
            let want = or.render(&gpu, &gb, m, &p, &view, (wi, cfg.wo())).unwrap();
            let mut flipped = img.clone();
            for y in 0..px as usize {
                let (a, b) = (y * px as usize, (px as usize - 1 - y) * px as usize);
                flipped.data[a..a + px as usize].copy_from_slice(&img.data[b..b + px as usize]);
            }
            let e = rel_mse(&flipped, &want).unwrap();
            eprintln!("{m}: mesh top view vs plane-ortho, relative MSE {e:.2e}");
            assert!(e < 1e-6, "{m}: {e}");
        }
    }
}
