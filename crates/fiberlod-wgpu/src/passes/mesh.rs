//! Meshes under the scene file's camera and lights, shaded with any method.

use crate::bake_texture::{GpuBake, Layout};
use crate::passes::accumulate::Accumulation;
use crate::passes::ssaa::Resolve;
use crate::timing;
pub use crate::timing::FrameTimes;
use crate::uniforms::{FiberlodLight as GpuLight, SceneUniforms, MAX_LIGHTS};
use crate::{pass, Gpu, GpuError};
use bytemuck::Zeroable;
use fiberlod::filter::Method;
use fiberlod::image::Image;
use fiberlod_scene::mesh::{Mesh, Vertex};
use fiberlod_scene::scene_file::{Camera, Light, RenderSpec, SceneFile};
use wgpu::util::DeviceExt;

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The scene shader's id of `shading`, once the frame's bake can feed it:
/// the method's index, with [`SEPARATE_BIT`] for `separate`.
fn method_id(frame: &Frame, shading: impl Into<Shading>) -> Result<u32, GpuError> {
    let s = shading.into();
    for bake in frame.bakes() {
        bake.check_method(s.method, "scene")?;
    }
    Ok(s.method.index() as u32 | if s.separate { SEPARATE_BIT } else { 0 })
}

/// The bit of an internal shader id that asks for `separate` (the
/// pipeline's SEPARATE override); the rest is the method's index.
const SEPARATE_BIT: u32 = 1 << 16;

/// What the scene pass shades with: a [`Method`], or the `separate`
/// baseline (`fiberlod::filter::SEPARATE`, MATH.md §6.1), which runs as
/// vmf with every cluster's tint replaced by W_j times the footprint's mean
/// colour (`shade.wgsl`'s SEPARATE). On an uncoloured bake it is vmf.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shading {
    /// The method whose shader runs.
    pub method: Method,
    /// `separate` (with [`Method::Vmf`]).
    pub separate: bool,
}

impl Shading {
    /// `separate`.
    pub const SEPARATE: Shading = Shading { method: Method::Vmf, separate: true };

    /// A method's name ([`Method`]'s) or `separate`.
    pub fn by_name(name: &str) -> Result<Shading, String> {
        if name == fiberlod::filter::SEPARATE {
            return Ok(Shading::SEPARATE);
        }
        name.parse::<Method>().map(Shading::from).map_err(|e| format!("{e}, or {}", fiberlod::filter::SEPARATE))
    }

    /// Its name, as [`Shading::by_name`] reads it.
    pub fn name(self) -> &'static str {
        if self.separate {
            fiberlod::filter::SEPARATE
        } else {
            self.method.name()
        }
    }
}

impl std::str::FromStr for Shading {
    type Err = String;
    fn from_str(s: &str) -> Result<Shading, String> {
        Shading::by_name(s)
    }
}

impl std::fmt::Display for Shading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl From<Method> for Shading {
    fn from(method: Method) -> Shading {
        Shading { method, separate: false }
    }
}

/// What `shade.wgsl` compiles in besides the method and K, as its
/// pipeline-overridable constants: the footprint lookups (TAPS and ANISO):
/// `taps` fixed ones (1, or 4 quarters), or, with `aniso` above 1, up to
/// `aniso` along each pixel's major axis; whether it turns them by the
/// pixel's frame spread (FRAME, `render.frame_aware`); whether vmf compiles
/// in its swing nodes (SWING, `render.swing_nodes`); whether it writes its
/// fetch count instead of radiance (COUNT,
/// [`MeshRenderer::layers_per_pixel`]); whether it reads the compact
/// layout (COMPACT, [`GpuBake::layout`]); whether the bake carries yarn
/// colour (COLOUR, [`GpuBake::colour`]); and whether vmf runs as the
/// `separate` baseline (SEPARATE, [`Shading`]). The mesh pass and
/// `fiberlod export` both set them through [`Taps::overrides`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Taps {
    pub taps: u32,
    pub aniso: u32,
    pub frame: bool,
    pub swing: bool,
    pub count: bool,
    pub compact: bool,
    pub colour: bool,
    pub separate: bool,
}

impl Taps {
    fn of(r: &RenderSpec, count: bool, bake: &GpuBake, separate: bool) -> Taps {
        let compact = bake.layout == Layout::Compact;
        Taps {
            taps: r.taps,
            aniso: r.anisotropy as u32,
            frame: r.frame_aware,
            swing: r.swing_nodes,
            count,
            compact,
            colour: bake.colour,
            separate,
        }
    }

    /// `shade.wgsl`'s override values for method id `method`
    /// ([`Method::index`]) at `k` clusters with these settings.
    pub fn overrides(&self, method: u32, k: u32) -> [(&'static str, f64); 10] {
        let swing = if self.swing { fiberlod::filter::SWING_SIGMAS as f64 } else { 0.0 };
        [
            ("METHOD", method as f64),
            ("K", k as f64),
            ("TAPS", self.taps as f64),
            ("ANISO", self.aniso as f64),
            ("FRAME", self.frame as u32 as f64),
            ("SWING", swing),
            ("COUNT", self.count as u32 as f64),
            ("COMPACT", self.compact as u32 as f64),
            ("COLOUR", self.colour as u32 as f64),
            ("SEPARATE", self.separate as u32 as f64),
        ]
    }
}

/// The scene pass's override values (`passes/mesh.wgsl`): `shade.wgsl`'s
/// ([`Taps::overrides`]) and LIGHTS, the scene's light count, so that the
/// loops over lights have a compiled-in length: with one light the other
/// three slots' registers are not held (the exported library's call
/// shades one light as well).
pub fn scene_overrides(taps: &Taps, method: u32, k: u32, lights: u32) -> Vec<(&'static str, f64)> {
    let mut v = taps.overrides(method, k).to_vec();
    v.push(("LIGHTS", f64::from(lights)));
    v
}

/// A scene file's light as the shaders take it (MATH.md §2.7):
/// `pos_or_dir.w` 0 for a direction towards the light, 1 for a point
/// light's position, 2 for a spot's; the irradiance or intensity in
/// `radiance`; a spot's unit axis (from its position to its aim point) and
/// the cosines of its inner and outer half-angles.
pub fn gpu_light(l: &Light) -> GpuLight {
    use fiberlod::light::{LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT};
    let none = [0.0; 4];
    match *l {
        Light::Directional { towards: [x, y, z], irradiance } => {
            GpuLight { pos_or_dir: [x, y, z, LIGHT_DIRECTIONAL], radiance: [irradiance; 4], axis: none, cone: none }
        }
        Light::Point { position: [x, y, z], intensity } => {
            GpuLight { pos_or_dir: [x, y, z, LIGHT_POINT], radiance: [intensity; 4], axis: none, cone: none }
        }
        Light::Spot { position, towards, intensity, inner_deg, outer_deg } => {
            let axis = (glam::Vec3::from(towards) - glam::Vec3::from(position)).normalize();
            let [x, y, z] = position;
            GpuLight {
                pos_or_dir: [x, y, z, LIGHT_SPOT],
                radiance: [intensity; 4],
                axis: axis.extend(0.0).to_array(),
                cone: [inner_deg.to_radians().cos(), outer_deg.to_radians().cos(), 0.0, 0.0],
            }
        }
    }
}

/// What one image shows: a scene file's camera and lights over `mesh`,
/// shaded from `bake` (or each of `parts` from its own), at `size` pixels
/// (drawn at `render.ssaa` times that and resolved, except by the pixel
/// reference, which jitters instead).
#[derive(Clone, Copy)]
pub struct Frame<'a> {
    pub scene: &'a SceneFile,
    pub mesh: &'a Mesh,
    pub bake: &'a GpuBake,
    /// Runs of `mesh`'s indices each shaded from its own bake, in one
    /// pass (a glTF mesh's primitives with their materials); empty: the
    /// whole mesh from `bake`.
    pub parts: &'a [Part<'a>],
    pub size: (u32, u32),
}

/// A run of a mesh's indices and the bake it shades from ([`Frame::parts`]).
#[derive(Clone)]
pub struct Part<'a> {
    pub indices: std::ops::Range<u32>,
    pub bake: &'a GpuBake,
}

impl<'a> Frame<'a> {
    /// The whole of `mesh` shaded from `bake`.
    pub fn new(scene: &'a SceneFile, mesh: &'a Mesh, bake: &'a GpuBake, size: (u32, u32)) -> Frame<'a> {
        Frame { scene, mesh, bake, parts: &[], size }
    }

    /// The runs drawn, each with its bake.
    fn draws(&self) -> Vec<(std::ops::Range<u32>, &'a GpuBake)> {
        match self.parts {
            [] => vec![(0..self.mesh.indices.len() as u32, self.bake)],
            parts => parts.iter().map(|p| (p.indices.clone(), p.bake)).collect(),
        }
    }

    /// Every bake drawn from.
    fn bakes(&self) -> Vec<&'a GpuBake> {
        self.draws().into_iter().map(|(_, b)| b).collect()
    }
}

/// A pipeline's settings: shader id, K, [`Taps`], samples per pixel, lights.
type PipelineKey = (u32, u32, Taps, u32, u32);

/// Draws meshes with one fragment program: `scene` (a filter method) or
/// `reference` (one supersampling pass). Each method (or kernel), K and
/// number of footprint taps gets its own pipeline, made on first use, with
/// them compiled in as
/// pipeline-overridable constants: as an engine would, so that no method
/// pays for another's branches (a software rasterizer runs both sides of a
/// branch under a mask).
pub struct MeshRenderer {
    shader: &'static str,
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    pipelines: std::sync::Mutex<std::collections::HashMap<PipelineKey, wgpu::RenderPipeline>>,
    /// The references' accumulation pass, compiled on first use.
    accumulate: std::sync::OnceLock<wgpu::ComputePipeline>,
    /// `render.ssaa`'s resolve pass, compiled on first use.
    resolve: std::sync::OnceLock<wgpu::ComputePipeline>,
}

impl MeshRenderer {
    /// The filtered renderer.
    pub fn new(gpu: &Gpu) -> Result<MeshRenderer, GpuError> {
        Self::with_shader(gpu, "scene")
    }

    /// The supersampled reference's pass.
    pub fn reference(gpu: &Gpu) -> Result<MeshRenderer, GpuError> {
        Self::with_shader(gpu, "reference")
    }

    fn with_shader(gpu: &Gpu, shader: &'static str) -> Result<MeshRenderer, GpuError> {
        let module = pass::module(gpu, shader)?;
        let layout = pass::stats_layout(gpu, wgpu::ShaderStages::VERTEX_FRAGMENT);
        Ok(MeshRenderer {
            shader,
            module,
            layout,
            sampler: pass::trilinear_sampler(gpu),
            pipelines: Default::default(),
            accumulate: Default::default(),
            resolve: Default::default(),
        })
    }

    /// The pipeline of shader id `id` (a method's index, or a kernel) at `k`
    /// clusters, `taps` footprint taps, `samples` per pixel and (the scene
    /// pass) `lights` lights.
    fn pipeline(&self, gpu: &Gpu, id: u32, k: u32, taps: Taps, samples: u32, lights: u32) -> wgpu::RenderPipeline {
        let mut cache = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        cache
            .entry((id, k, taps, samples, lights))
            .or_insert_with(|| {
                let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32x3, 3 => Float32x3, 4 => Float32x3];
                let buffers = [Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })];
                let depth = wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                };
                // Cloth is seen from both sides; nothing is culled.
                let primitive = wgpu::PrimitiveState { cull_mode: None, ..Default::default() };
                let shade_constants = taps.overrides(id, k);
                let [_, _, t, a, _, _, _, compact, colour, _] = shade_constants;
                let reference_constants = [("KERNEL", id as f64), t, a, compact, colour];
                let scene_constants = scene_overrides(&taps, id, k, lights);
                let constants: &[(&str, f64)] =
                    if self.shader == "reference" { &reference_constants } else { &scene_constants };
                pass::hdr_pipeline(gpu, &self.module, &self.layout, &buffers, primitive, Some(depth), constants, samples)
            })
            .clone()
    }

    /// Renders `mesh` as `scene` describes, with `method` over `bake`, at
    /// `size` pixels; returns linear radiance.
    pub fn render(&self, gpu: &Gpu, frame: &Frame, method: impl Into<Shading>) -> Result<Image, GpuError> {
        self.draw(gpu, frame, method_id(frame, method)?)
    }

    /// [`MeshRenderer::render`] into a texture that stays on the device,
    /// timed as [`timing::time_once`] times it (GPU timestamps around the
    /// frame's passes where the device has them, else fenced): the frame
    /// and its milliseconds.
    pub fn render_texture(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        method: impl Into<Shading>,
    ) -> Result<(Drawn, f64), GpuError> {
        self.render_texture_with(gpu, frame, method, false)
    }

    /// What `method`'s shader does per pixel, drawn instead of radiance
    /// (`mesh.wgsl`'s COUNT): `(layers fetched, coverage, mean LoD over the
    /// footprint taps, clusters read)`, each pixel's values times its
    /// coverage (divide by `.y`). The clusters read are those with weight in
    /// a tap (vmf-paper, vmf), averaged over the taps; 0 for the other
    /// methods. Timed as [`MeshRenderer::render_texture`].
    pub fn diagnostics_texture(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        method: impl Into<Shading>,
    ) -> Result<(Drawn, f64), GpuError> {
        self.render_texture_with(gpu, frame, method, true)
    }

    /// The supersampled reference (MATH.md §7) over `kernel`: `spp`
    /// passes whose sample points are stratified on a ⌈√spp⌉² grid (one
    /// seeded random point per stratum, strata taken in a seeded order),
    /// accumulated on the GPU in `f32` by Welford's update
    /// ([`Accumulation`]). [`Kernel::Pixel`] jitters the whole pass
    /// within the pixel by that point; [`Kernel::Mip`] maps it through the
    /// trilinear kernel's inverse CDF, with a third seeded number for the
    /// level. Returns the mean and the per-pixel standard error of the mean,
    /// `√(var / n)` with the sample variance — conservative for stratified
    /// samples, whose true error is lower. `progress(done, spp)` is called
    /// after every pass.
    pub fn supersample(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        spp: u32,
        seed: u64,
        kernel: Kernel,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<(Image, Image), GpuError> {
        let mut p = self.progressive(gpu, frame, spp, seed, kernel)?;
        while p.passes() < spp {
            // Wait now and then, so progress means finished passes.
            let n = 16 - p.passes() % 16;
            p.step(gpu, self, n.min(spp - p.passes()))?;
            progress(p.passes(), spp);
        }
        p.read(gpu)
    }

    /// A supersampled reference that accumulates a few passes at a time
    /// ([`Progressive::step`]), as a viewer draws it while the camera
    /// rests: [`MeshRenderer::supersample`]'s sample pattern, whose strata
    /// are laid out for `planned` passes (more may follow; any count up to
    /// `planned` covers them evenly).
    pub fn progressive(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        planned: u32,
        seed: u64,
        kernel: Kernel,
    ) -> Result<Progressive, GpuError> {
        let m = (planned.max(1) as f64).sqrt().ceil().max(1.0) as u32;
        let mut rng = fiberlod::rng::SplitMix64::new(seed ^ 0xF1BE_5EED);
        // A seeded permutation of the strata, so any spp ≤ m² covers them evenly.
        let mut strata: Vec<u32> = (0..m * m).collect();
        for i in (1..strata.len()).rev() {
            strata.swap(i, (rng.next_f64() * (i + 1) as f64) as usize % (i + 1));
        }
        let prepared = self.prepare(gpu, frame, kernel as u32)?;
        let acc = Accumulation::new(gpu, once(&self.accumulate, || Accumulation::pipeline(gpu))?, prepared.frame());
        let (taps, aniso) = (frame.scene.render.taps, frame.scene.render.anisotropy);
        Ok(Progressive { prepared, acc, rng, strata, m, kernel, taps, aniso, passes: 0 })
    }

    /// The texture layers `method`'s shader fetches for `frame`, counted
    /// by the shader itself (`mesh.wgsl`'s COUNT): every trilinear `stat`
    /// fetch of every footprint tap and shading point (`render.ssaa`² of
    /// them per pixel), per pixel the mesh covers, an edge pixel counted by
    /// its coverage. vmf's count depends on the data: it fetches a
    /// cluster's second moments only where the cluster has weight in the
    /// footprint ([`layers_fetched`] is the CPU twin).
    pub fn layers_per_pixel(&self, gpu: &Gpu, frame: &Frame, method: impl Into<Shading>) -> Result<Fetches, GpuError> {
        let p = self.prepare_counting(gpu, frame, method_id(frame, method)?, true)?;
        let enc = self.encode(gpu, &p, None);
        let img = pass::finish_and_read(gpu, enc, p.frame())?;
        let (fetched, covered) =
            img.data.iter().fold((0.0f64, 0.0f64), |(f, c), v| (f + f64::from(v.x), c + f64::from(v.y)));
        let ssaa = f64::from(frame.scene.render.ssaa);
        let per_pixel = if covered > 0.0 { ssaa * ssaa * fetched / covered } else { 0.0 };
        Ok(Fetches { per_pixel, pixels: covered / (ssaa * ssaa) })
    }

    fn draw(&self, gpu: &Gpu, frame: &Frame, method: u32) -> Result<Image, GpuError> {
        let p = self.prepare(gpu, frame, method)?;
        let enc = self.encode(gpu, &p, None);
        pass::finish_and_read(gpu, enc, p.frame())
    }

    /// Median frame time of `method` over `frames` frames after one warm-up
    /// frame: GPU timestamps around the render pass where the device has
    /// them, else the fenced wall-clock time from submit to idle. Buffers
    /// and targets are made once, outside the timed region.
    pub fn time_frames(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        method: impl Into<Shading>,
        frames: usize,
    ) -> Result<FrameTimes, GpuError> {
        let mut t = self.time_interleaved(gpu, &[(*frame, method_id(frame, method)?)], frames)?;
        Ok(t.remove(0))
    }

    /// [`MeshRenderer::time_frames`] of one pass of a [`MeshRenderer::reference`].
    pub fn time_reference_pass(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        kernel: Kernel,
        frames: usize,
    ) -> Result<FrameTimes, GpuError> {
        let mut t = self.time_interleaved(gpu, &[(*frame, kernel as u32)], frames)?;
        Ok(t.remove(0))
    }

    /// [`MeshRenderer::time_frames`] of several methods (shader ids), one
    /// frame of each in turn, `frames` rounds after one warm-up round, so
    /// that a device whose speed drifts (a software one sharing its CPU)
    /// slows every method alike.
    pub fn time_methods(
        &self,
        gpu: &Gpu,
        jobs: &[(Frame, Method)],
        frames: usize,
    ) -> Result<Vec<FrameTimes>, GpuError> {
        let jobs = jobs.iter().map(|(f, m)| Ok((*f, method_id(f, *m)?))).collect::<Result<Vec<_>, GpuError>>()?;
        self.time_interleaved(gpu, &jobs, frames)
    }

    fn time_interleaved(&self, gpu: &Gpu, jobs: &[(Frame, u32)], frames: usize) -> Result<Vec<FrameTimes>, GpuError> {
        let prepared = jobs.iter().map(|(f, id)| self.prepare(gpu, f, *id)).collect::<Result<Vec<_>, _>>()?;
        timing::time_interleaved(gpu, prepared.len(), frames, |i, qs| self.encode(gpu, &prepared[i], qs))
    }

    /// The frame's commands: the draw, and `render.ssaa`'s resolve if any,
    /// with `timestamps` at the start of the one and the end of the other.
    fn encode(&self, gpu: &Gpu, p: &Prepared, timestamps: Option<&wgpu::QuerySet>) -> wgpu::CommandEncoder {
        self.encode_band(gpu, p, timestamps, None)
    }

    /// [`MeshRenderer::encode`] of the drawn frame's rows `band` only (a
    /// scissor; the first band clears, the others keep what is drawn, and
    /// the resolve follows the last band).
    fn encode_band(
        &self,
        gpu: &Gpu,
        p: &Prepared,
        timestamps: Option<&wgpu::QuerySet>,
        band: Option<std::ops::Range<u32>>,
    ) -> wgpu::CommandEncoder {
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("scene") });
        let (w, h) = (p.target.width(), p.target.height());
        let rows = band.clone().unwrap_or(0..h);
        let resolve_now = p.resolve.is_some() && rows.end >= h;
        let (draw_writes, resolve_writes) = match resolve_now {
            true => timing::split_writes(timestamps),
            false => (timing::pass_writes(timestamps), None),
        };
        {
            let (view, resolve) = match &p.msaa_view {
                Some(m) => (m, Some(&p.target_view)),
                None => (&p.target_view, None),
            };
            let clear = rows.start == 0;
            let mut rp = pass::begin_pass_with(&mut enc, view, resolve, Some(&p.depth_view), draw_writes, clear);
            if band.is_some() {
                rp.set_scissor_rect(0, rows.start, w, rows.end - rows.start);
            }
            rp.set_vertex_buffer(0, p.vbuf.slice(..));
            rp.set_index_buffer(p.ibuf.slice(..), wgpu::IndexFormat::Uint32);
            for d in &p.draws {
                rp.set_pipeline(&d.pipeline);
                rp.set_bind_group(0, &d.bind, &[]);
                rp.draw_indexed(d.indices.clone(), 0, 0..1);
            }
        }
        if let (Some(r), true) = (&p.resolve, resolve_now) {
            r.encode(&mut enc, resolve_writes);
        }
        enc
    }

    /// `method`'s frame drawn in bands of rows ([`Banded::step`]), so that
    /// a slow device is never held by one long submission: what a viewer
    /// draws while its input must stay live. The finished frame is
    /// [`MeshRenderer::render_texture`]'s.
    /// With `diagnostics`, [`MeshRenderer::diagnostics_texture`]'s frame.
    pub fn banded(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        method: impl Into<Shading>,
        diagnostics: bool,
    ) -> Result<Banded, GpuError> {
        Ok(Banded { prepared: self.prepare_counting(gpu, frame, method_id(frame, method)?, diagnostics)?, next: 0 })
    }

    /// [`MeshRenderer::render_texture`], or with `diagnostics`
    /// [`MeshRenderer::diagnostics_texture`].
    pub fn render_texture_with(
        &self,
        gpu: &Gpu,
        frame: &Frame,
        method: impl Into<Shading>,
        diagnostics: bool,
    ) -> Result<(Drawn, f64), GpuError> {
        let p = self.prepare_counting(gpu, frame, method_id(frame, method)?, diagnostics)?;
        let ms = timing::time_once(gpu, timing::Clock::of(gpu), |qs| self.encode(gpu, &p, qs))?;
        Ok((Drawn(p), ms))
    }

    fn prepare(&self, gpu: &Gpu, frame: &Frame, method: u32) -> Result<Prepared, GpuError> {
        self.prepare_counting(gpu, frame, method, false)
    }

    fn prepare_counting(&self, gpu: &Gpu, frame: &Frame, method: u32, count: bool) -> Result<Prepared, GpuError> {
        let Frame { scene, mesh, size, .. } = *frame;
        let dev = &gpu.device;
        // The pixel reference jitters whole passes, which averages coverage
        // and shading over the box already; every other pass takes the
        // scene's samples and shading points.
        let pixel_reference = self.shader == "reference" && method == Kernel::Pixel as u32;
        let (samples, ssaa) = if pixel_reference { (1, 1) } else { (scene.render.msaa, scene.render.ssaa) };
        RenderSpec::check_size(size, ssaa).map_err(GpuError::Frame)?;
        let (w, h) = (size.0 * ssaa, size.1 * ssaa);
        let mut lights = [GpuLight::zeroed(); MAX_LIGHTS];
        for (g, l) in lights.iter_mut().zip(&scene.lights) {
            *g = gpu_light(l);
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
            view_proj: scene.camera.view_proj_bounded(w as f32 / h as f32, Some(mesh.bounds())).to_cols_array_2d(),
            eye,
            params: (&scene.params()).into(),
            lights,
            n_lights: scene.lights.len() as u32,
            node_floor: 0.0,
            _pad1: 0,
            _pad2: 0,
            jitter: [0.0; 2],
            _pad3: [0.0; 2],
            xi: [0.0; 4],
        };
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
        if let Some((r, _)) = frame.draws().iter().find(|(r, _)| r.end > mesh.indices.len() as u32 || r.start > r.end) {
            return Err(GpuError::Frame(format!(
                "a part's indices {r:?} run past the mesh's {} indices",
                mesh.indices.len()
            )));
        }
        let separate = method & SEPARATE_BIT != 0 && self.shader == "scene";
        let mut draws = Vec::new();
        for (indices, bake) in frame.draws() {
            let node_floor = bake.storage.node_floor();
            let ubuf = pass::uniform_buffer(gpu, bytemuck::bytes_of(&SceneUniforms { node_floor, ..u }));
            let bind = pass::bind_stats_with(gpu, &self.layout, &ubuf, bake, &self.sampler);
            let taps = Taps::of(&scene.render, count, bake, separate);
            let pipeline = self.pipeline(gpu, method & !SEPARATE_BIT, bake.k, taps, samples, scene.lights.len() as u32);
            draws.push(Draw { pipeline, ubuf, bind, indices, node_floor });
        }
        let extent = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
        let format = if samples > 1 { pass::MSAA_TARGET } else { pass::TARGET };
        let target = pass::colour_target_of(gpu, w, h, format);
        let target_view = target.create_view(&Default::default());
        let msaa_view = (samples > 1).then(|| {
            dev.create_texture(&wgpu::TextureDescriptor {
                label: Some("msaa target"),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
        });
        let depth = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: extent,
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let resolve = match ssaa {
            1 => None,
            s => Some(Resolve::new(gpu, once(&self.resolve, || Resolve::pipeline(gpu))?, &target, s)),
        };
        Ok(Prepared { uniforms: u, draws, vbuf, ibuf, target, target_view, msaa_view, depth_view, resolve })
    }
}

/// The pipeline in `cell`, compiled by `make` on first use.
fn once(
    cell: &std::sync::OnceLock<wgpu::ComputePipeline>,
    make: impl FnOnce() -> Result<wgpu::ComputePipeline, GpuError>,
) -> Result<&wgpu::ComputePipeline, GpuError> {
    if cell.get().is_none() {
        let _ = cell.set(make()?);
    }
    Ok(cell.get().expect("set above"))
}

/// One draw of a frame: a run of indices with its bake's pipeline,
/// uniforms and bindings.
struct Draw {
    pipeline: wgpu::RenderPipeline,
    ubuf: wgpu::Buffer,
    bind: wgpu::BindGroup,
    indices: std::ops::Range<u32>,
    /// Its bake's storage's vmf node floor (the one uniform that differs).
    node_floor: f32,
}

/// Everything one frame binds, made once.
struct Prepared {
    /// The uniforms every draw shares (`node_floor` is each draw's own).
    uniforms: SceneUniforms,
    draws: Vec<Draw>,
    vbuf: wgpu::Buffer,
    ibuf: wgpu::Buffer,
    target: wgpu::Texture,
    target_view: wgpu::TextureView,
    /// The multisampled target that resolves into `target`, when
    /// `render.msaa` > 1.
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    /// `render.ssaa` > 1: the resolve of `target` into the frame.
    resolve: Option<Resolve>,
}

impl Prepared {
    /// The finished frame: `target`, or its resolve.
    fn frame(&self) -> &wgpu::Texture {
        self.resolve.as_ref().map_or(&self.target, Resolve::frame)
    }
}

/// A reference being accumulated pass by pass ([`MeshRenderer::progressive`]).
pub struct Progressive {
    prepared: Prepared,
    acc: Accumulation,
    rng: fiberlod::rng::SplitMix64,
    strata: Vec<u32>,
    m: u32,
    kernel: Kernel,
    taps: u32,
    aniso: u16,
    passes: u32,
}

impl Progressive {
    /// Renders and accumulates `n` more passes, then waits for the device.
    pub fn step(&mut self, gpu: &Gpu, renderer: &MeshRenderer, n: u32) -> Result<(), GpuError> {
        self.step_with(gpu, renderer, n, false).map(|_| ())
    }

    /// [`Progressive::step`], each pass timed as
    /// [`MeshRenderer::render_texture`] is: the milliseconds of the `n`
    /// passes' draws (not their accumulation), summed.
    pub fn step_timed(&mut self, gpu: &Gpu, renderer: &MeshRenderer, n: u32) -> Result<f64, GpuError> {
        self.step_with(gpu, renderer, n, true)
    }

    fn step_with(&mut self, gpu: &Gpu, renderer: &MeshRenderer, n: u32, timed: bool) -> Result<f64, GpuError> {
        let clock = timing::Clock::of(gpu);
        let mut ms = 0.0;
        let (w, h) = (self.prepared.frame().width() as f64, self.prepared.frame().height() as f64);
        let m = self.m;
        for _ in 0..n {
            let s = self.passes;
            let cell = self.strata[(s % (m * m)) as usize];
            let (sx, sy) = (
                ((cell % m) as f64 + self.rng.next_f64()) / m as f64,
                ((cell / m) as f64 + self.rng.next_f64()) / m as f64,
            );
            let p = &mut self.prepared;
            match self.kernel {
                // Pixel offsets to clip units (clip y points up).
                Kernel::Pixel => p.uniforms.jitter = [(2.0 * (sx - 0.5) / w) as f32, (-2.0 * (sy - 0.5) / h) as f32],
                // xi.w picks the footprint tap: in turn over the passes for a
                // fixed count, at random where each pixel takes its own.
                Kernel::Mip => {
                    // The tap's number is drawn before the level's, as always.
                    let t = if self.aniso > 1 {
                        self.rng.next_f64()
                    } else {
                        ((s % self.taps) as f64 + 0.5) / self.taps as f64
                    };
                    let z = self.rng.next_f64();
                    p.uniforms.xi = [sx as f32, sy as f32, z as f32, t as f32]
                }
            }
            for d in &p.draws {
                let u = SceneUniforms { node_floor: d.node_floor, ..p.uniforms };
                gpu.queue.write_buffer(&d.ubuf, 0, bytemuck::bytes_of(&u));
            }
            if timed {
                ms += timing::time_once(gpu, clock, |qs| renderer.encode(gpu, p, qs))?;
                let mut enc = gpu.device.create_command_encoder(&Default::default());
                self.acc.add(gpu, &mut enc, s + 1);
                gpu.queue.submit([enc.finish()]);
            } else {
                let mut enc = renderer.encode(gpu, p, None);
                self.acc.add(gpu, &mut enc, s + 1);
                gpu.queue.submit([enc.finish()]);
            }
            self.passes += 1;
        }
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Readback(e.to_string()))?;
        Ok(ms)
    }

    /// Passes accumulated so far (samples per pixel).
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// The running mean and squared deviations, `vec4<f32>` per pixel,
    /// row-major, for a pass that reads them in place.
    pub fn buffers(&self) -> (&wgpu::Buffer, &wgpu::Buffer) {
        self.acc.buffers()
    }

    /// The mean so far and its standard error ([`Accumulation::read`]).
    pub fn read(&self, gpu: &Gpu) -> Result<(Image, Image), GpuError> {
        self.acc.read(gpu, self.passes)
    }
}

/// A frame being drawn band by band ([`MeshRenderer::banded`]).
pub struct Banded {
    prepared: Prepared,
    /// The next row of the drawn frame (`size × ssaa`) to draw.
    next: u32,
}

impl Banded {
    /// Draws the next `rows` rows of the frame (rows of its size; each is
    /// `render.ssaa` rows drawn), timed as [`MeshRenderer::render_texture`]
    /// is; its milliseconds.
    pub fn step(&mut self, gpu: &Gpu, renderer: &MeshRenderer, rows: u32) -> Result<f64, GpuError> {
        let h = self.prepared.target.height();
        let ssaa = h / self.rows().max(1);
        let band = self.next..(self.next + rows.max(1) * ssaa).min(h);
        let p = &self.prepared;
        let ms =
            timing::time_once(gpu, timing::Clock::of(gpu), |qs| renderer.encode_band(gpu, p, qs, Some(band.clone())))?;
        self.next = band.end;
        Ok(ms)
    }

    /// The frame's rows (its size, not the drawn size).
    pub fn rows(&self) -> u32 {
        self.prepared.frame().height()
    }

    /// Every row is drawn (and resolved).
    pub fn done(&self) -> bool {
        self.next >= self.prepared.target.height()
    }

    /// The finished frame.
    pub fn finish(self) -> Drawn {
        Drawn(self.prepared)
    }
}

/// One frame drawn into a texture on the device, not read back
/// ([`MeshRenderer::render_texture`]).
pub struct Drawn(Prepared);

impl Drawn {
    /// The frame: linear radiance in [`pass::TARGET`], or with
    /// [`MeshRenderer::diagnostics_texture`] the fetch count, coverage, LoD
    /// and clusters read per pixel.
    pub fn texture(&self) -> &wgpu::Texture {
        self.0.frame()
    }

    /// The frame read back: linear radiance.
    pub fn read(&self, gpu: &Gpu) -> Result<Image, GpuError> {
        pass::finish_and_read(gpu, gpu.device.create_command_encoder(&Default::default()), self.texture())
    }

    /// The frame read back with all four channels, row-major, top row first.
    pub fn read_texels(&self, gpu: &Gpu) -> Result<Vec<[f32; 4]>, GpuError> {
        pass::finish_and_read_texels(gpu, gpu.device.create_command_encoder(&Default::default()), self.texture())
    }
}

/// What [`MeshRenderer::layers_per_pixel`] counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fetches {
    /// Layers fetched per covered pixel (each a trilinear lookup of one
    /// array layer).
    pub per_pixel: f64,
    /// Pixels the mesh covers (edge pixels by their coverage).
    pub pixels: f64,
}

/// The CPU twin of `mesh.wgsl`'s fetch count for one footprint tap at
/// `lod`: the layers `method`'s shader reads for a lookup whose statistics
/// are `stats` (all channels) from a `k`-cluster bake in `layout`. naive
/// and toksvig read the mean, moments also its second moment (two layers);
/// vmf-paper reads every cluster's mean; vmf reads every cluster's mean
/// and, where the cluster has weight, its second moment's two layers. In
/// the compact layout a lookup below level 2 loads 16 packed level-0
/// texels instead, and reads level 2's layers as above only where it has
/// weight (between levels 1 and 2). With yarn colour (`stats.colour`) the
/// baselines also read the mean colour's layer, and vmf-paper and vmf each
/// weighted cluster's colour layer; `separate` (vmf with SEPARATE) reads
/// 2 more than vmf (the mean coverage's and the mean colour's layers) and
/// no cluster's colour. The compact layout's colour is in the level-0
/// texels already loaded, and not counted again.
pub fn layers_fetched(
    shading: impl Into<Shading>,
    k: u32,
    stats: &fiberlod::bake::Stats,
    layout: Layout,
    lod: f32,
) -> u32 {
    let Shading { method, separate } = shading.into();
    let weighted = stats.clusters.iter().filter(|c| c[3] > 0.0).count() as u32;
    let coloured = stats.colour.is_some();
    let dense = match method {
        Method::Vmf => k + 2 * weighted,
        m => fiberlod::bake::gpu_layout::LayerLayout { k, covariance: false, colour: false }.method_layers(m),
    } + match (coloured, method, separate) {
        (false, ..) => 0,
        (true, Method::Vmf, true) => 2,
        (true, Method::Vmf | Method::VmfPaper, _) => weighted,
        (true, ..) => 1,
    };
    let dense_from = fiberlod::bake::DENSE_FROM as f32;
    match layout {
        Layout::Compact if lod < dense_from => 16 + if lod > dense_from - 1.0 { dense } else { 0 },
        _ => dense,
    }
}

/// What the supersampled reference integrates the texel responses over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The pixel's box on the screen, each sample with its own surface
    /// point, wi and wo (MATH.md §7): what a camera sees. Every MIP-based
    /// method also carries the difference between its texture filter's
    /// kernel and this box.
    Pixel = 0,
    /// The trilinear lookup's kernel at the pixel centre's footprint, with
    /// the centre's wi and wo: the effective BCSDF that the filters
    /// estimate, so an error against it is the filter's alone
    /// (`fiberlod::footprint`), over the same taps as the scene's
    /// (`render.taps`, `render.anisotropy`).
    Mip = 1,
}

impl Kernel {
    pub const ALL: [Kernel; 2] = [Kernel::Pixel, Kernel::Mip];

    pub fn name(self) -> &'static str {
        match self {
            Kernel::Pixel => "pixel",
            Kernel::Mip => "mip",
        }
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown reference kernel '{s}' (expected pixel or mip)"))
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake_texture::{Layout, Storage};
    use fiberlod::bake::{Bake, BakeOptions};
    use fiberlod::metrics::rel_mse;
    use fiberlod::ortho::{OrthoView, CONFIGS};
    use fiberlod::texture::{generate, Pattern, PatternParams};

    /// The supersampled GPU reference against the exact CPU reference on the
    /// top view of the plane: relative MSE ≤ 1e-3 at 1024 spp (the issue's
    /// bound), and lower at every step of 16 → 64 → 256 → 1024 spp. The
    /// per-pixel standard error shrinks with it.
    #[test]
    fn supersampled_reference_converges_to_the_exact_one() {
        let gpu = crate::device::test_gpu();
        let rr = MeshRenderer::reference(&gpu).unwrap();
        // 2^2.5 texels per pixel: strata never line up with texel edges.
        let (scene, mesh, px, lod) = top_view_scene(2.5);
        // White yarn, and coloured (the reference's level 0 then carries
        // the yarn's RGB, `bsdf::response_coloured`).
        for map in [knit_map(false), knit_map(true)] {
            let bake = Bake::new(&map, BakeOptions { k: 4, ..BakeOptions::default() }).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
            let cfg = CONFIGS[5];
            let exact = fiberlod::reference::render(&map, &scene.params(), &view, cfg.wi(), cfg.wo());
            let frame = Frame::new(&scene, &mesh, &gb, (px, px));
            let mut last = (f64::INFINITY, f32::INFINITY);
            for spp in [16, 64, 256, 1024] {
                let (mean, se) = rr.supersample(&gpu, &frame, spp, 7, Kernel::Pixel, |_, _| {}).unwrap();
                let e = rel_mse(&flip_rows(&mean), &exact).unwrap();
                let se_mean = se.data.iter().map(|v| v.x).sum::<f32>() / se.data.len() as f32;
                eprintln!("colour {}, {spp} spp: relative MSE {e:.2e}, mean standard error {se_mean:.2e}", gb.colour);
                assert!(e < last.0 && se_mean < last.1, "{spp} spp: {e} (before {}), se {se_mean}", last.0);
                last = (e, se_mean);
            }
            assert!(last.0 <= 1e-3, "colour {}, 1024 spp: {}", gb.colour, last.0);
        }
    }

    /// The MIP-kernel reference against its exact CPU twin
    /// (`reference::render_mip`) on the top view with pixels of 2^2.5 texels, where pixels
    /// and texels do not line up: relative MSE ≤ 1e-3 at 1024 spp and
    /// falling with spp, as the pixel kernel's test asks. The filters are
    /// then judged against it: vmf's error there is its own, two orders
    /// below its error against the pixel kernel's exact reference (whose
    /// box the trilinear lookup does not weight like the pixel does).
    #[test]
    fn mip_kernel_reference_converges_to_the_exact_one() {
        let gpu = crate::device::test_gpu();
        let (rr, mr) = (MeshRenderer::reference(&gpu).unwrap(), MeshRenderer::new(&gpu).unwrap());
        let (scene, mesh, px, lod) = top_view_scene(2.5);
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let gb = GpuBake::new(&gpu, &bake).unwrap();
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        let cfg = CONFIGS[5];
        let p = scene.params();
        let exact_mip = fiberlod::reference::render_mip(&map, &p, &view, mesh_lod(&view, 64), cfg.wi(), cfg.wo());
        let exact_box = fiberlod::reference::render(&map, &p, &view, cfg.wi(), cfg.wo());
        let frame = Frame::new(&scene, &mesh, &gb, (px, px));
        let mut last = f64::INFINITY;
        for spp in [16, 64, 256, 1024] {
            let (mean, _) = rr.supersample(&gpu, &frame, spp, 7, Kernel::Mip, |_, _| {}).unwrap();
            let e = rel_mse(&flip_rows(&mean), &exact_mip).unwrap();
            eprintln!("mip kernel, {spp} spp: relative MSE {e:.2e}");
            assert!(e < last, "{spp} spp: {e} (before {last})");
            last = e;
        }
        assert!(last <= 1e-3, "1024 spp: {last}");
        let vmf = flip_rows(&mr.render(&gpu, &frame, Method::Vmf).unwrap());
        let (e_mip, e_box) = (rel_mse(&vmf, &exact_mip).unwrap(), rel_mse(&vmf, &exact_box).unwrap());
        eprintln!("vmf at LoD 2.5, B2: relative MSE {e_mip:.2e} against the MIP kernel, {e_box:.2e} against the box");
        assert!(e_mip * 100.0 < e_box, "{e_mip} vs {e_box}");
    }

    /// A frame drawn in bands of rows (a scissor each, the first clearing)
    /// is the frame drawn whole, bit for bit, with and without MSAA and
    /// extra shading points: derivatives are taken in the same 2 × 2 quads
    /// whatever the scissor.
    #[test]
    fn a_frame_drawn_in_bands_is_the_whole_frame() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        let mut scene = SceneFile::load(&dir.join("plane-persp.toml")).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let bake = Bake::new(&map, Method::Vmf.bake_options(8, 1)).unwrap();
        let gb = GpuBake::with_layout(&gpu, &bake, Storage::F16, Layout::Compact).unwrap();
        let mesh = scene.mesh().unwrap();
        for (msaa, ssaa) in [(1, 1), (4, 1), (1, 2), (4, 2)] {
            scene.render.msaa = msaa;
            scene.render.ssaa = ssaa;
            let frame = Frame::new(&scene, &mesh, &gb, (96, 54));
            let whole = mr.render_texture(&gpu, &frame, Method::Vmf).unwrap().0.read_texels(&gpu).unwrap();
            let mut b = mr.banded(&gpu, &frame, Method::Vmf, false).unwrap();
            let mut steps = 0;
            while !b.done() {
                b.step(&gpu, &mr, 7).unwrap();
                steps += 1;
            }
            assert_eq!(steps, 54usize.div_ceil(7), "bands of 7 rows");
            let banded = b.finish().read_texels(&gpu).unwrap();
            assert!(whole.iter().any(|t| t[0] > 0.0), "the frame is not black");
            assert!(whole == banded, "msaa {msaa}, ssaa {ssaa}: the banded frame differs");
        }
    }

    /// vmf without per-cluster second moments is refused with the reason,
    /// by drawing and timing alike, on both renderers.
    #[test]
    fn vmf_needs_a_covariance_bake_everywhere() {
        let gpu = crate::device::test_gpu();
        let (mr, or) = (MeshRenderer::new(&gpu).unwrap(), crate::passes::ortho::OrthoRenderer::new(&gpu).unwrap());
        let (scene, mesh, px, lod) = top_view_scene(2.0);
        let map =
            generate(Pattern::Plain, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Plain) })
                .unwrap();
        let bake = Bake::new(&map, BakeOptions { k: 4, covariance: false, ..BakeOptions::default() }).unwrap();
        let gb = GpuBake::new(&gpu, &bake).unwrap();
        let frame = Frame::new(&scene, &mesh, &gb, (px, px));
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        let dirs = (CONFIGS[0].wi(), CONFIGS[0].wo());
        let p = scene.params();
        let errors = [
            mr.render(&gpu, &frame, Method::Vmf).err().map(|e| e.to_string()),
            mr.time_frames(&gpu, &frame, Method::Vmf, 1).err().map(|e| e.to_string()),
            mr.time_methods(&gpu, &[(frame, Method::Naive), (frame, Method::Vmf)], 1).err().map(|e| e.to_string()),
            or.render(&gpu, &gb, Method::Vmf, &p, &view, dirs).err().map(|e| e.to_string()),
            or.time_frames(&gpu, &gb, Method::Vmf, &p, &view, dirs, 1).err().map(|e| e.to_string()),
        ];
        for (i, e) in errors.iter().enumerate() {
            assert!(e.as_deref().is_some_and(|m| m.contains("second moments")), "call {i}: {e:?}");
        }
        assert!(mr.render(&gpu, &frame, Method::VmfPaper).is_ok());
    }

    /// Frame timing returns one positive, finite time per frame, by GPU
    /// timestamps when the device has them (lavapipe does).
    #[test]
    fn frame_times_are_measured() {
        let gpu = crate::device::test_gpu();
        let r = MeshRenderer::new(&gpu).unwrap();
        let (scene, mesh, px, _) = top_view_scene(2.0);
        let map =
            generate(Pattern::Plain, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Plain) })
                .unwrap();
        let gb = GpuBake::new(&gpu, &Bake::new(&map, BakeOptions { k: 4, ..BakeOptions::default() }).unwrap()).unwrap();
        let frame = Frame::new(&scene, &mesh, &gb, (px, px));
        let t = r.time_frames(&gpu, &frame, Method::Vmf, 3).unwrap();
        assert_eq!(t.samples_ms.len(), 3);
        assert!(t.samples_ms.iter().all(|&x| x.is_finite() && x > 0.0), "{t:?}");
        let has_ts = gpu.device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        assert_eq!(t.clock == crate::timing::Clock::GpuTimestamps, has_ts);
    }

    /// The shader's own fetch count (`layers_per_pixel`) against its CPU
    /// twin on the top view, in both layouts, at LoDs 0, 0.5, 1.5 and 2.5,
    /// where a footprint holds several of the 16 clusters: naive, toksvig,
    /// moments and vmf-paper read a fixed number of layers, exactly; vmf's
    /// count follows the clusters with weight in each footprint, within
    /// 0.5 %: f32 storage gives the CPU's statistics, but the sampler may
    /// round a tap's bilinear weight to 0 where the CPU's is a sliver
    /// (measured: equal).
    /// With yarn colour, at LoDs 0.5 and 2.5, the colour layers and
    /// `separate` too.
    #[test]
    fn the_shader_counts_the_layers_it_fetches() {
        for layout in [Layout::Full, Layout::Compact] {
            // The mesh path's LoDs 0, 0.5, 1.5 and 2.5 (`top_view_scene`'s tiling less 0.79).
            for tiling in [0.5, 1.3, 2.3, 3.3] {
                counts_match(layout, tiling, false);
            }
            for tiling in [1.3, 3.3] {
                counts_match(layout, tiling, true);
            }
        }
    }

    /// A 64² knit, with a random linear RGB per texel if `coloured`.
    fn knit_map(coloured: bool) -> fiberlod::texture::TangentMap {
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        if !coloured {
            return map;
        }
        let mut rng = fiberlod::rng::SplitMix64::new(17);
        let rgb = (0..64 * 64).map(|_| glam::Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())).collect();
        map.with_colour(rgb).unwrap()
    }

    /// Every method's shading, and with colour `separate`'s.
    fn shadings(coloured: bool) -> Vec<Shading> {
        let mut v: Vec<Shading> = Method::ALL.iter().map(|&m| m.into()).collect();
        if coloured {
            v.push(Shading::SEPARATE);
        }
        v
    }

    fn counts_match(layout: Layout, tiling: f32, coloured: bool) {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map = knit_map(coloured);
        let (scene, mesh, px, lod) = top_view_scene(tiling);
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        let l = mesh_lod(&view, 64);
        for sh in shadings(coloured) {
            let m = sh.method;
            let bake = Bake::new(&map, m.bake_options(16, 1)).unwrap();
            let gb = GpuBake::with_layout(&gpu, &bake, Storage::F32, layout).unwrap();
            let frame = Frame::new(&scene, &mesh, &gb, (px, px));
            let got = mr.layers_per_pixel(&gpu, &frame, sh).unwrap();
            assert_eq!(got.pixels, f64::from(px * px), "the plane fills the view");
            let got = got.per_pixel;
            let diagnostics = mr.diagnostics_texture(&gpu, &frame, sh).unwrap().0.read_texels(&gpu).unwrap();
            let mut st = fiberlod::bake::Stats::default();
            let (mut want, mut clusters_got, mut clusters_want) = (0.0, 0.0, 0.0);
            for y in 0..px {
                for x in 0..px {
                    let (u, v) = view.uv(x, y, 64);
                    bake.sample(u, v, l, fiberlod::bake::Channels::ALL, &mut st);
                    want += f64::from(layers_fetched(sh, 16, &st, layout, l));
                    // The overlays' LoD and clusters read (the image's rows run down, world y up).
                    let d = diagnostics[((px - 1 - y) * px + x) as usize];
                    assert!((d[2] - l).abs() < 1e-3, "{m}: LoD {} at ({x}, {y}), CPU {l}", d[2]);
                    clusters_got += f64::from(d[3]);
                    if matches!(m, Method::Vmf | Method::VmfPaper) {
                        clusters_want += st.clusters.iter().filter(|c| c[3] > 0.0).count() as f64;
                    }
                }
            }
            want /= f64::from(px * px);
            let n = f64::from(px * px);
            let (clusters_got, clusters_want) = (clusters_got / n, clusters_want / n);
            let m = sh.name();
            eprintln!("{layout} layout, {m}: {clusters_got:.3} clusters read per pixel, {clusters_want:.3} by the CPU");
            assert!((clusters_got - clusters_want).abs() <= 5e-3 * clusters_want.max(1.0), "{m}");
            eprintln!("{layout} layout, LoD {l}, {m}: {got:.3} layers per pixel counted by the shader, {want:.3} by its CPU twin");
            if sh.method == Method::Vmf || (coloured && sh.method == Method::VmfPaper) {
                assert!((got - want).abs() <= 5e-3 * want && want >= 16.0, "{m}: {got} vs {want}");
            } else {
                assert_eq!(got, want, "{m}");
            }
        }
    }

    /// A plane seen straight down by an orthographic camera is the
    /// plane-ortho scene: the mesh path (vertex transform, interpolated TBN,
    /// derivative LoD) must reproduce the CPU filters on the same pixel grid
    /// at the CPU twin's LoD of the pixel's footprint, up to the vertical
    /// flip between world +y and image rows. f32 storage, so the only
    /// difference is the shaders' arithmetic: relative MSE ≤ 1e-6.
    #[test]
    fn top_view_of_the_plane_matches_the_cpu_filters() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let (scene, mesh, px, lod) = top_view_scene(2.0);
        let cfg = CONFIGS[5];
        let wi = cfg.wi();
        let p = scene.params();
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        for m in Method::ALL {
            let bake = Bake::new(&map, m.bake_options(16, 1)).unwrap();
            let gb = GpuBake::with_storage(&gpu, &bake, Storage::F32).unwrap();
            let frame = Frame::new(&scene, &mesh, &gb, (px, px));
            let img = mr.render(&gpu, &frame, m).unwrap();
            let want =
                fiberlod::ortho::render_at_lod(&bake, &*m.filter(p), &view, mesh_lod(&view, 64), wi, cfg.wo()).unwrap();
            let e = rel_mse(&flip_rows(&img), &want).unwrap();
            eprintln!("{m}: mesh top view vs the CPU filter, relative MSE {e:.2e}");
            assert!(e < 1e-6, "{m}: {e}");
        }
    }

    /// The compact layout (MATH.md §4.5: levels 0 and 1 gathered from level
    /// 0's texels, level 2 on from the texture) draws what the CPU filters
    /// give, as the full layout does: every method, at LoDs within and
    /// between levels 0, 1 and 2 and above, relative MSE ≤ 1e-6 with f32
    /// storage. And it takes at most a tenth of the full layout's memory.
    #[test]
    fn the_compact_layout_matches_the_cpu_filters() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let cfg = CONFIGS[5];
        // The mesh path's LoDs here: 0, 0.5, 1.0, 1.5, 2.0, 2.5 and 3.5.
        for tiling in [0.3, 1.3, 1.8, 2.3, 2.8, 3.3, 4.3] {
            let (scene, mesh, px, tiling) = top_view_scene(tiling);
            let view = OrthoView { width: px, height: px, lod: tiling, offset: (0.0, 0.0) };
            let lod = mesh_lod(&view, 64);
            for m in Method::ALL {
                let bake = Bake::new(&map, m.bake_options(16, 1)).unwrap();
                let want =
                    fiberlod::ortho::render_at_lod(&bake, &*m.filter(scene.params()), &view, lod, cfg.wi(), cfg.wo())
                        .unwrap();
                let gb = GpuBake::with_layout(&gpu, &bake, Storage::F32, Layout::Compact).unwrap();
                let frame = Frame::new(&scene, &mesh, &gb, (px, px));
                let e = rel_mse(&flip_rows(&mr.render(&gpu, &frame, m).unwrap()), &want).unwrap();
                eprintln!("LoD {lod}, {m}: compact layout vs the CPU filter, relative MSE {e:.2e}");
                assert!(e < 1e-6, "LoD {lod}, {m}: {e}");
            }
        }
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let (full, compact) = (
            GpuBake::new(&gpu, &bake).unwrap(),
            GpuBake::with_layout(&gpu, &bake, Storage::F16, Layout::Compact).unwrap(),
        );
        assert!(
            compact.texture_bytes() * 10 < full.texture_bytes(),
            "{} vs {}",
            compact.texture_bytes(),
            full.texture_bytes()
        );
    }

    /// Yarn colour in the mesh path (MATH.md §4.4–4.5): a coloured knit
    /// (a random linear RGB per texel) seen from the top, every method and
    /// `separate`, at LoDs within and between levels 0, 1 and 2 and above,
    /// in the full and the compact layouts (f32 statistics): each matches
    /// the CPU filter (`Bake::sample`'s colour statistics) to relative MSE
    /// ≤ 1e-6, as uncoloured, and the two layouts give the same image to
    /// ≤ 1e-6 (the compact layout's level-0 colour is f16, 2⁻¹¹ relative;
    /// measured: printed).
    #[test]
    fn coloured_full_and_compact_layouts_match_the_cpu_and_each_other() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map = knit_map(true);
        let cfg = CONFIGS[5];
        // The mesh path's LoDs here: 0, 1.0, 1.5, 2.5 and 3.5.
        for tiling in [0.3, 1.8, 2.3, 3.3, 4.3] {
            let (scene, mesh, px, tiling) = top_view_scene(tiling);
            let view = OrthoView { width: px, height: px, lod: tiling, offset: (0.0, 0.0) };
            let lod = mesh_lod(&view, 64);
            for sh in shadings(true) {
                let bake = Bake::new(&map, sh.method.bake_options(16, 1)).unwrap();
                let f = fiberlod::filter::by_name(sh.name(), scene.params()).unwrap();
                let want = fiberlod::ortho::render_at_lod(&bake, &*f, &view, lod, cfg.wi(), cfg.wo()).unwrap();
                let mut images = Vec::new();
                for layout in [Layout::Full, Layout::Compact] {
                    let gb = GpuBake::with_layout(&gpu, &bake, Storage::F32, layout).unwrap();
                    assert!(gb.colour);
                    let frame = Frame::new(&scene, &mesh, &gb, (px, px));
                    let img = flip_rows(&mr.render(&gpu, &frame, sh).unwrap());
                    let e = rel_mse(&img, &want).unwrap();
                    eprintln!(
                        "LoD {lod}, {}, {layout} layout: coloured vs the CPU filter, relative MSE {e:.2e}",
                        sh.name()
                    );
                    assert!(e < 1e-6, "LoD {lod}, {}, {layout}: {e}", sh.name());
                    images.push(img);
                }
                let e = rel_mse(&images[1], &images[0]).unwrap();
                eprintln!("LoD {lod}, {}: coloured compact vs full, relative MSE {e:.2e}", sh.name());
                assert!(e < 1e-6, "LoD {lod}, {}: compact vs full {e}", sh.name());
            }
        }
    }

    /// An uncoloured bake shades as it did before colour: it uploads no
    /// colour layer (43 layers at K = 16 with covariance, and an `rg32uint`
    /// level 0), its shaders compile the colour reads out (COLOUR = 0,
    /// `white()`), and its image equals that of the same map with white
    /// yarn (rgb = 1 everywhere, COLOUR = 1, whose tints equal c and W_j
    /// exactly) up to the order of the lobes' products: worst relative
    /// difference ≤ 1e-5 per pixel, every method, both layouts.
    #[test]
    fn an_uncoloured_bake_renders_as_white_yarn() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let plain = knit_map(false);
        let white = plain.clone().with_colour(vec![glam::Vec3::ONE; 64 * 64]).unwrap();
        let (scene, mesh, px, _) = top_view_scene(1.8);
        for m in Method::ALL {
            let opts = m.bake_options(16, 1);
            let (a, b) = (Bake::new(&plain, opts).unwrap(), Bake::new(&white, opts).unwrap());
            for layout in [Layout::Full, Layout::Compact] {
                let ga = GpuBake::with_layout(&gpu, &a, Storage::F32, layout).unwrap();
                let gb = GpuBake::with_layout(&gpu, &b, Storage::F32, layout).unwrap();
                assert!(!ga.colour && gb.colour);
                let base = fiberlod::bake::gpu_layout::LayerLayout::of(&a).count();
                assert_eq!(ga.texture.depth_or_array_layers(), base);
                assert_eq!(gb.texture.depth_or_array_layers(), base + 17);
                let render = |g: &GpuBake| mr.render(&gpu, &Frame::new(&scene, &mesh, g, (px, px)), m).unwrap();
                let (ia, ib) = (render(&ga), render(&gb));
                let e = worst_relative_difference(&ia, &ib, 1e-6);
                eprintln!("{m}, {layout} layout: uncoloured vs white yarn, worst relative difference {e:.2e}");
                assert!(e <= 1e-5, "{m} {layout}: {e}");
            }
        }
    }

    /// With `render.taps = 4` each pixel is the mean of four lookups, one per
    /// quarter of the pixel, one LoD finer (`footprint::tap`): the mesh
    /// path must match the CPU filter doing the same, to 1e-6 as above.
    #[test]
    fn four_footprint_taps_match_the_cpu_taps() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let (one_tap, mesh, px, lod) = top_view_scene(2.5);
        let mut four = one_tap.clone();
        four.render.taps = 4;
        let cfg = CONFIGS[5];
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let gb = GpuBake::with_storage(&gpu, &bake, Storage::F32).unwrap();
        let render = |scene: &SceneFile| {
            let frame = Frame::new(scene, &mesh, &gb, (px, px));
            flip_rows(&mr.render(&gpu, &frame, Method::Vmf).unwrap())
        };
        let (img, img1) = (render(&four), render(&one_tap));
        let filter = Method::Vmf.filter(four.params());
        let d = view.pixel_size() as f32 / 64.0;
        let (dx, dy) = (glam::Vec2::new(d, 0.0), glam::Vec2::new(0.0, d));
        let lod0 = mesh_lod(&view, 64);
        let want = Image::from_fn(px, px, |x, y| {
            let (u, v) = view.uv(x, y, 64);
            let mut st = fiberlod::bake::Stats::default();
            let mut sum = glam::Vec3::ZERO;
            for s in 0..4 {
                let (uv, l) = fiberlod::footprint::tap(glam::Vec2::new(u, v), dx, dy, lod0, s, 4);
                bake.sample(uv.x, uv.y, l, filter.channels(), &mut st);
                sum += filter.eval(&st, cfg.wi(), cfg.wo());
            }
            sum / 4.0
        });
        let (e, e1) = (rel_mse(&img, &want).unwrap(), rel_mse(&img1, &want).unwrap());
        eprintln!("vmf, 4 taps: mesh vs the CPU taps, relative MSE {e:.2e} (one tap against them: {e1:.2e})");
        assert!(e < 1e-6, "{e}");
        assert!(e1 > 1e-4, "one tap should differ from four: {e1}");
    }

    /// `render.anisotropy = 8` on a top view whose texture is stretched 5×
    /// along v, so every pixel's footprint is 5 times as long as it is wide:
    /// each pixel is the mean of `footprint::aniso_tap`'s five lookups, or
    /// with `render.taps = 4` of its twenty (2 × 2 per piece). The mesh path
    /// matches the CPU filter doing the same, to 1e-6 as above; and the
    /// `mip` reference over the same lookups, at 1024 spp, matches the
    /// exact mean of their trilinear lookups of the texel responses to
    /// 3e-4: its noise is about 4e-5 there, and one lookup instead of five
    /// differs from them by 2.6e-3.
    #[test]
    fn anisotropic_lookups_match_the_cpu_ones() {
        let gpu = crate::device::test_gpu();
        let (mr, rr) = (MeshRenderer::new(&gpu).unwrap(), MeshRenderer::reference(&gpu).unwrap());
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        const STRETCH: f32 = 5.0;
        let (one_tap, mut mesh, px, lod) = top_view_scene(1.5);
        for v in &mut mesh.vertices {
            v.uv[1] *= STRETCH;
        }
        let cfg = CONFIGS[5];
        let view = OrthoView { width: px, height: px, lod, offset: (0.0, 0.0) };
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let gb = GpuBake::with_storage(&gpu, &bake, Storage::F32).unwrap();
        let d = view.pixel_size() as f32 / 64.0;
        let (dx, dy) = (glam::Vec2::new(d, 0.0), glam::Vec2::new(0.0, d * STRETCH));
        let n = fiberlod::footprint::aniso_taps(dx, dy, 8);
        assert_eq!(n, STRETCH as u32);
        let render = |scene: &SceneFile| {
            let frame = Frame::new(scene, &mesh, &gb, (px, px));
            flip_rows(&mr.render(&gpu, &frame, Method::Vmf).unwrap())
        };
        let img1 = render(&one_tap);
        for m in [1, 2] {
            let mut aniso = one_tap.clone();
            aniso.render.anisotropy = 8;
            aniso.render.taps = m * m;
            let count = n * m * m;
            // Pixel (x, y)'s lookups, before the row flip.
            let lookups = |x: u32, y: u32| {
                let s = view.pixel_size() as f32 / 64.0;
                let uv = glam::Vec2::new((x as f32 + 0.5) * s, (y as f32 + 0.5) * s * STRETCH);
                (0..count).map(move |t| fiberlod::footprint::aniso_tap(uv, dx, dy, 64, t, n, m))
            };
            let filter = Method::Vmf.filter(aniso.params());
            let want = Image::from_fn(px, px, |x, y| {
                let mut st = fiberlod::bake::Stats::default();
                let sum: glam::Vec3 = lookups(x, y)
                    .map(|(uv, l)| {
                        bake.sample(uv.x, uv.y, l, filter.channels(), &mut st);
                        filter.eval(&st, cfg.wi(), cfg.wo())
                    })
                    .sum();
                sum / count as f32
            });
            let img = render(&aniso);
            let (e, e1) = (rel_mse(&img, &want).unwrap(), rel_mse(&img1, &want).unwrap());
            eprintln!(
                "vmf, anisotropy 8, taps {}: mesh vs the CPU lookups, relative MSE {e:.2e} (one lookup against them: {e1:.2e})",
                m * m
            );
            assert!(e < 1e-6, "taps {}: {e}", m * m);
            assert!(e1 > 1e-4, "one lookup should differ from {count}: {e1}");

            let p = aniso.params();
            let pyramid = fiberlod::footprint::MipPyramid::new(
                64,
                fiberlod::reference::texel_responses(&map, &p, cfg.wi(), cfg.wo()),
            );
            let exact = Image::from_fn(px, px, |x, y| {
                (lookups(x, y).map(|(uv, l)| pyramid.sample(uv, l)).sum::<glam::DVec3>() / count as f64).as_vec3()
            });
            let frame = Frame::new(&aniso, &mesh, &gb, (px, px));
            let (mean, _) = rr.supersample(&gpu, &frame, 1024, 7, Kernel::Mip, |_, _| {}).unwrap();
            let e = rel_mse(&flip_rows(&mean), &exact).unwrap();
            eprintln!("mip kernel over the {count} lookups, 1024 spp: relative MSE {e:.2e}");
            assert!(e <= 3e-4, "taps {}: {e}", m * m);
        }
    }

    /// `render.msaa = 4`: a plane narrower than the view, shaded alike
    /// everywhere (one tangent), resolves to its value times the share of
    /// the standard 4× sample positions (Vulkan's and D3D's) each pixel's
    /// square puts on the plane: the CPU twin of the rasteriser's coverage.
    /// The bound, 2e-3 of the value, is f16 rounding (2⁻¹¹ relative) with
    /// room; one sample per pixel gives all or nothing.
    #[test]
    fn msaa_resolves_the_covered_share_of_each_pixel() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let (mut scene, _, px, _) = top_view_scene(2.0);
        // The view spans [-1, 1]²; the plane's edges cut pixels at 0.2 of their width.
        let half = 0.65;
        let mesh = Mesh::plane(2.0 * half, 1.0);
        let map =
            fiberlod::texture::TangentMap::new(4, 4, vec![fiberlod::texture::Texel { t: glam::Vec3::X, c: 1.0 }; 16])
                .unwrap();
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let gb = GpuBake::new(&gpu, &bake).unwrap();
        let mut render = |msaa: u32| {
            scene.render.msaa = msaa;
            mr.render(&gpu, &Frame::new(&scene, &mesh, &gb, (px, px)), Method::Naive).unwrap()
        };
        let (one, four) = (render(1), render(4));
        let value = one.data[(px / 2 * px + px / 2) as usize];
        assert!(value.min_element() > 0.0, "{value}");
        const SAMPLES: [(f32, f32); 4] = [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)];
        let pixel = 2.0 / px as f32;
        let (mut fractional, mut worst) = (0, 0.0f32);
        for y in 0..px {
            for x in 0..px {
                let inside = |(sx, sy): (f32, f32)| {
                    let (wx, wy) = (-1.0 + (x as f32 + sx) * pixel, 1.0 - (y as f32 + sy) * pixel);
                    wx.abs() < half && wy.abs() < half
                };
                let cover = SAMPLES.into_iter().filter(|&s| inside(s)).count() as f32 / 4.0;
                let i = (y * px + x) as usize;
                worst = worst.max(((four.data[i] - value * cover).abs() / value).max_element());
                fractional += usize::from(cover > 0.0 && cover < 1.0);
                let o = one.data[i];
                assert!(o == glam::Vec3::ZERO || ((o - value).abs() / value).max_element() < 1e-5, "({x}, {y}): {o}");
            }
        }
        eprintln!("4× MSAA against the covered share: worst relative error {worst:.1e} ({fractional} edge pixels)");
        assert!(fractional >= 4 * 40, "{fractional} edge pixels");
        assert!(worst < 2e-3, "{worst}");
    }

    /// `render.ssaa = 2`: a frame is the 2 × 2 box average of the same view
    /// drawn at twice the size, with 4× MSAA, across a plane's edges; the
    /// `mip` reference alike (the mean of resolves is the resolve of means);
    /// the pixel reference ignores it, since its jitter covers the box.
    /// The GPU and CPU resolves sum the same f16 values in the same order,
    /// so 1e-6 relative is f32 rounding, and 1e-5 for the accumulated mip
    /// reference, whose mean is updated 64 times.
    #[test]
    fn ssaa_is_the_box_average_of_the_finer_frame() {
        let gpu = crate::device::test_gpu();
        let (mr, rr) = (MeshRenderer::new(&gpu).unwrap(), MeshRenderer::reference(&gpu).unwrap());
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let (mut fine, _, px, _) = top_view_scene(2.0);
        fine.render.msaa = 4;
        let mesh = Mesh::plane(1.3, 4.0);
        let mut coarse = fine.clone();
        coarse.render.ssaa = 2;
        let gb = GpuBake::new(&gpu, &Bake::new(&map, BakeOptions::default()).unwrap()).unwrap();
        let frame = |scene, size| Frame::new(scene, &mesh, &gb, size);
        let (small, big) = ((px / 2, px / 2), (px, px));
        let close = |a: &Image, b: &Image, tol: f32, what: &str| {
            assert_eq!((a.width, a.height), (b.width, b.height), "{what}");
            let worst = worst_relative_difference(a, b, 1e-3);
            eprintln!("{what}: worst relative difference {worst:.1e}");
            assert!(worst <= tol, "{what}: {worst}");
        };
        let want = mr.render(&gpu, &frame(&fine, big), Method::Vmf).unwrap().downsample(2).unwrap();
        let got = mr.render(&gpu, &frame(&coarse, small), Method::Vmf).unwrap();
        assert!(got.data.iter().any(|v| v.min_element() > 0.0) && got.data.contains(&glam::Vec3::ZERO));
        close(&got, &want, 1e-6, "ssaa 2 against the finer frame's resolve");
        let mip = |scene, size| rr.supersample(&gpu, &frame(scene, size), 64, 3, Kernel::Mip, |_, _| {}).unwrap().0;
        close(&mip(&coarse, small), &mip(&fine, big).downsample(2).unwrap(), 1e-5, "mip reference");
        let pixel = |scene| rr.supersample(&gpu, &frame(scene, small), 16, 3, Kernel::Pixel, |_, _| {}).unwrap().0;
        assert_eq!(pixel(&coarse), pixel(&fine), "the pixel reference jitters; ssaa must not change it");
        let mut huge = coarse.clone();
        huge.render.ssaa = 4;
        let e = mr.render(&gpu, &frame(&huge, (4096, 8)), Method::Vmf).unwrap_err().to_string();
        assert!(e.contains("4096x8 × ssaa 4"), "{e}");
    }

    /// Frame-aware filtering on a flat plane: the frame does not turn, its
    /// derivatives are exactly 0, and every method's image is unchanged to
    /// f32 rounding (1e-6 relative; the identity maps are applied).
    #[test]
    fn frame_aware_filtering_is_a_no_op_on_a_plane() {
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let (mut on, mesh, px, _) = top_view_scene(2.0);
        on.render.frame_aware = true;
        let mut off = on.clone();
        off.render.frame_aware = false;
        let gb = GpuBake::new(&gpu, &Bake::new(&map, BakeOptions::default()).unwrap()).unwrap();
        for m in Method::ALL {
            let draw = |scene| mr.render(&gpu, &Frame::new(scene, &mesh, &gb, (px, px)), m).unwrap();
            let (a, b) = (draw(&on), draw(&off));
            let worst = worst_relative_difference(&a, &b, 1e-4);
            assert!(worst <= 1e-6, "{m}: frame-aware changed a flat plane by {worst:e}");
        }
    }

    /// A cylinder of radius 0.15 wound with fibres (a constant tangent map:
    /// every fibre runs around it), seen side-on and orthographically so
    /// that the 24² view lies inside its outline (no silhouette): the only
    /// spread within a pixel is the frame's turn, 0.10–0.17 rad per pixel.
    /// The reference is the `mip` kernel drawn at 4 × 4 shading points per
    /// pixel, which holds the frames' variation. Frame-aware filtering must
    /// at least halve each widening method's error, and bring moments and
    /// vmf within 2e-4 of it (they carry the turned second moments; the
    /// reference's own noise is ~1e-6 here, from 16 passes over a
    /// constant map). Naive shades the normalised mean, which a symmetric
    /// turn leaves in place, so it is not held to it.
    #[test]
    fn frame_aware_filtering_follows_the_turning_frame() {
        let gpu = crate::device::test_gpu();
        let (mr, rr) = (MeshRenderer::new(&gpu).unwrap(), MeshRenderer::reference(&gpu).unwrap());
        let texel = fiberlod::texture::Texel { t: glam::Vec3::X, c: 1.0 };
        let map = fiberlod::TangentMap::new(64, 64, vec![texel; 64 * 64]).unwrap();
        let r = 0.15;
        let mesh = Mesh::grid(128, 8, 4.0, 4.0, |s, t| {
            let a = std::f32::consts::PI * s;
            glam::Vec3::new(r * a.cos(), r * a.sin(), t - 0.5)
        });
        let text = "[mesh]\nkind = \"plane\"\nsize = 1.0\n[camera]\nkind = \"orthographic\"\n\
                    eye = [0.0, 3.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 1.0]\nheight = 0.24\n\
                    [[light]]\nkind = \"directional\"\ntowards = [0.5, 0.8, 0.33]\nirradiance = 1.0\n\
                    [texture]\nmap = \"builtin:knit\"\ntiles = 4.0\n";
        let mut on = SceneFile::parse(text).unwrap();
        on.render.frame_aware = true;
        let mut off = on.clone();
        off.render.frame_aware = false;
        let mut fine = on.clone();
        fine.render.ssaa = 4;
        let gb = GpuBake::new(&gpu, &Bake::new(&map, BakeOptions::default()).unwrap()).unwrap();
        let size = (24, 24);
        let frame = |scene| Frame::new(scene, &mesh, &gb, size);
        let reference = rr.supersample(&gpu, &frame(&fine), 16, 3, Kernel::Mip, |_, _| {}).unwrap().0;
        assert!(reference.data.iter().all(|v| v.min_element() > 0.0), "the view lies inside the cylinder");
        for m in [Method::Toksvig, Method::Moments, Method::VmfPaper, Method::Vmf] {
            let e = |scene| rel_mse(&mr.render(&gpu, &frame(scene), m).unwrap(), &reference).unwrap();
            let (e_off, e_on) = (e(&off), e(&on));
            eprintln!("{m}: frame-aware off {e_off:.3e}, on {e_on:.3e}");
            assert!(e_on <= 0.5 * e_off, "{m}: frame-aware {e_on:e} against {e_off:e} without");
            if matches!(m, Method::Moments | Method::Vmf) {
                assert!(e_on <= 2e-4, "{m}: {e_on:e}");
            }
        }
    }

    /// The largest per-channel difference of `a` from `b` over `b`'s value,
    /// values below `floor` counting as `floor`.
    fn worst_relative_difference(a: &Image, b: &Image, floor: f32) -> f32 {
        a.data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| ((*x - *y).abs() / y.abs().max(glam::Vec3::splat(floor))).max_element())
            .fold(0.0f32, f32::max)
    }

    /// The LoD the mesh path derives for `view`'s square pixels on a
    /// `size`² map (the CPU twin of the shader's rule).
    fn mesh_lod(view: &OrthoView, size: u32) -> f32 {
        let s = view.pixel_size() as f32;
        fiberlod::footprint::lod_from_derivatives(glam::Vec2::new(s, 0.0), glam::Vec2::new(0.0, s), size)
    }

    /// Image rows reversed: world +y points up the image, texture v down.
    fn flip_rows(img: &Image) -> Image {
        let (w, h) = (img.width as usize, img.height as usize);
        let mut out = img.clone();
        for y in 0..h {
            out.data[y * w..(y + 1) * w].copy_from_slice(&img.data[(h - 1 - y) * w..(h - y) * w]);
        }
        out
    }

    /// A 2×2 plane filling a 64² orthographic top view, lit from behind as
    /// B2, tiled so that one pixel covers 2^lod texels of a 64² map.
    /// A frame of several parts, each shaded from its own bake, is the sum
    /// of the frames of each part's triangles alone with its bake, pixel
    /// for pixel (one sample per pixel: each pixel's centre lies in exactly
    /// one triangle, the other frames are black there), for every shading
    /// and for the supersampled reference; the bakes differ in K, colour
    /// and layout, so each part has its own pipeline. A part past the
    /// mesh's indices is refused.
    #[test]
    fn parts_shade_each_from_its_own_bake() {
        let gpu = crate::device::test_gpu();
        let (mr, rr) = (MeshRenderer::new(&gpu).unwrap(), MeshRenderer::reference(&gpu).unwrap());
        let (scene, mesh, px, _) = top_view_scene(1.3);
        let twill =
            generate(Pattern::Twill, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Twill) })
                .unwrap();
        let a = Bake::new(&knit_map(true), BakeOptions { k: 8, ..BakeOptions::default() }).unwrap();
        let b = Bake::new(&twill, BakeOptions { k: 16, ..BakeOptions::default() }).unwrap();
        let ga = GpuBake::with_layout(&gpu, &a, Storage::F16, Layout::Compact).unwrap();
        let gb = GpuBake::with_layout(&gpu, &b, Storage::F32, Layout::Full).unwrap();
        // The plane's first triangle (of its two), and the rest.
        assert_eq!(mesh.indices.len(), 6);
        let split = 3;
        let n = mesh.indices.len() as u32;
        let only = |r: std::ops::Range<u32>| Mesh {
            vertices: mesh.vertices.clone(),
            indices: mesh.indices[r.start as usize..r.end as usize].to_vec(),
        };
        let (mesh_a, mesh_b) = (only(0..split), only(split..n));
        let parts = [Part { indices: 0..split, bake: &ga }, Part { indices: split..n, bake: &gb }];
        let both = Frame { parts: &parts, ..Frame::new(&scene, &mesh, &ga, (px, px)) };
        let sum =
            |x: &Image, y: &Image| -> Vec<glam::Vec3> { x.data.iter().zip(&y.data).map(|(p, q)| *p + *q).collect() };
        for sh in shadings(true) {
            let whole = mr.render(&gpu, &both, sh).unwrap();
            let alone_a = mr.render(&gpu, &Frame::new(&scene, &mesh_a, &ga, (px, px)), sh).unwrap();
            let alone_b = mr.render(&gpu, &Frame::new(&scene, &mesh_b, &gb, (px, px)), sh).unwrap();
            assert!(alone_a.data.iter().any(|v| v.max_element() > 0.0), "{}: part a draws", sh.name());
            assert!(alone_b.data.iter().any(|v| v.max_element() > 0.0), "{}: part b draws", sh.name());
            assert_eq!(whole.data, sum(&alone_a, &alone_b), "{}", sh.name());
        }
        let reference = |f: &Frame| rr.supersample(&gpu, f, 4, 3, Kernel::Mip, |_, _| {}).unwrap().0;
        let whole = reference(&both);
        let (ra, rb) = (
            reference(&Frame::new(&scene, &mesh_a, &ga, (px, px))),
            reference(&Frame::new(&scene, &mesh_b, &gb, (px, px))),
        );
        assert_eq!(whole.data, sum(&ra, &rb), "the reference");
        let past = [Part { indices: 0..n + 3, bake: &ga }];
        let e = mr.render(&gpu, &Frame { parts: &past, ..both }, Method::Vmf).unwrap_err().to_string();
        assert!(e.contains("run past the mesh's"), "{e}");
    }

    /// N lights in one pass are the sum of the N one-light frames (MATH.md
    /// §2.7: the filters are linear in each light's irradiance), for every
    /// shading, under a back directional light, two point lights and a
    /// spot whose cone edge crosses the plane, eight lights in all; and the
    /// shader fetches the same layers per pixel under eight lights as under
    /// one (each tap's statistics are read once for all lights). Tolerance:
    /// per pixel, 1e-5 of the frame's brightest value: the sums differ only
    /// in f32 rounding order (8 terms of up to ~1e-7 relative error each,
    /// inside the cluster loop against across frames; measured 0 for the
    /// baselines, whose light loop sums in the frames' order, and 3.8e-7
    /// for vmf-paper, vmf and separate on lavapipe).
    #[test]
    fn n_lights_are_the_sum_of_n_one_light_frames() {
        use fiberlod_scene::scene_file::Light;
        let gpu = crate::device::test_gpu();
        let mr = MeshRenderer::new(&gpu).unwrap();
        let (mut scene, mesh, px, _) = top_view_scene(1.3);
        let spot = |x: f32, y: f32, inner_deg: f32, outer_deg: f32| Light::Spot {
            position: [x, y, 1.5],
            towards: [0.0, 0.0, 0.0],
            intensity: 3.0,
            inner_deg,
            outer_deg,
        };
        let lights = vec![
            scene.lights[0].clone(),
            Light::Directional { towards: [0.3, -0.2, 0.9], irradiance: 0.7 },
            Light::Directional { towards: [-0.5, 0.4, -0.7], irradiance: 1.3 },
            Light::Point { position: [0.6, 0.4, 0.8], intensity: 0.9 },
            Light::Point { position: [-0.9, -0.3, 1.4], intensity: 2.0 },
            spot(0.8, -0.8, 10.0, 25.0),
            spot(-0.4, 0.9, 0.0, 40.0),
            Light::Directional { towards: [0.0, 0.9, 0.3], irradiance: 0.4 },
        ];
        let map = knit_map(true);
        let mut worst = 0.0f32;
        for sh in shadings(true) {
            let bake = Bake::new(&map, sh.method.bake_options(8, 1)).unwrap();
            let gb = GpuBake::new(&gpu, &bake).unwrap();
            scene.lights = lights.clone();
            let frame = Frame::new(&scene, &mesh, &gb, (px, px));
            let all = mr.render(&gpu, &frame, sh).unwrap();
            let fetched_all = mr.layers_per_pixel(&gpu, &frame, sh).unwrap().per_pixel;
            let mut sum = Image::new(px, px);
            for (i, l) in lights.iter().enumerate() {
                scene.lights = vec![l.clone()];
                let frame = Frame::new(&scene, &mesh, &gb, (px, px));
                let one = mr.render(&gpu, &frame, sh).unwrap();
                let lit = one.data.iter().filter(|v| v.max_element() > 1e-4).count();
                if matches!(l, Light::Spot { inner_deg, .. } if *inner_deg > 0.0) {
                    assert!(
                        lit > 0 && lit < one.data.len(),
                        "{sh}: spot {i} lights {lit} pixels, not part of the plane"
                    );
                } else {
                    assert!(lit > one.data.len() / 4, "{sh}: light {i} lights only {lit} pixels");
                }
                if i == 0 {
                    let fetched_one = mr.layers_per_pixel(&gpu, &frame, sh).unwrap().per_pixel;
                    assert_eq!(fetched_all, fetched_one, "{sh}: layers fetched under 8 lights and under 1");
                }
                for (s, o) in sum.data.iter_mut().zip(&one.data) {
                    *s += *o;
                }
            }
            let top = all.data.iter().fold(0.0f32, |m, v| m.max(v.max_element()));
            let diff = all.data.iter().zip(&sum.data).fold(0.0f32, |m, (a, b)| m.max((*a - *b).abs().max_element()));
            eprintln!(
                "{sh}: 8 lights against the sum of 8 frames: max difference {:.2e} of the brightest value",
                diff / top
            );
            assert!(diff <= 1e-5 * top, "{sh}: max difference {diff} (brightest {top})");
            worst = worst.max(diff / top);
        }
        eprintln!("worst: {worst:.2e}");
    }

    fn top_view_scene(lod: f32) -> (SceneFile, Mesh, u32, f32) {
        let px = 64u32;
        let tiles = lod.exp2() * px as f32 / 64.0;
        let wi = CONFIGS[5].wi();
        let text = format!(
            "[mesh]\nkind = \"plane\"\nsize = 2.0\n[camera]\nkind = \"orthographic\"\neye = [0.0, 0.0, 3.0]\n\
             target = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nheight = 2.0\n[[light]]\nkind = \"directional\"\n\
             towards = [{}, {}, {}]\nirradiance = 1.0\n[texture]\nmap = \"builtin:knit\"\ntiles = {tiles}\n",
            wi.x, wi.y, wi.z
        );
        (SceneFile::parse(&text).unwrap(), Mesh::plane(2.0, tiles), px, lod)
    }
}
