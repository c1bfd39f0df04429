//! The viewer's composite pass (`composite.wgsl` beside this file): what a
//! window shows, in 8-bit sRGB. Left of a divider, a method's radiance or
//! an overlay (ꟻLIP against the reference, the LoD, the clusters read, in
//! false colour); right of it, a second method or the progressive
//! reference's running mean. Inputs drawn smaller than the view (a viewer
//! draws at reduced resolution while the camera moves) are read at the
//! nearest texel. [`composite_pixel`] is the CPU twin; [`Compositor::blit`]
//! copies the result to a window's surface.
//!
//! The radiance is tonemapped as `fiberlod render`'s PNG is
//! (`fiberlod::image::tonemap`), so a view with no divider and no overlay
//! is that PNG, pixel for pixel up to `pow`'s last bits.

use crate::uniforms::{composite_constant, CompositeUniforms};
use crate::{pass, Gpu, GpuError};
use wgpu::util::DeviceExt;

/// Entries in each colour map.
pub const LUT_SIZE: usize = 256;

/// The format of the composited view: 8-bit values already sRGB-encoded.
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// What the left side of the view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Overlay {
    /// The method's radiance.
    None,
    /// A ꟻLIP error map in `.r`, in ꟻLIP's magma colour map.
    Flip,
    /// `MeshRenderer::diagnostics_texture`'s mean LoD, in turbo from 0 to
    /// the overlay's maximum.
    Lod,
    /// Its clusters read per pixel, in turbo from 0 to the maximum.
    Clusters,
}

impl Overlay {
    pub const ALL: [Overlay; 4] = [Overlay::None, Overlay::Flip, Overlay::Lod, Overlay::Clusters];

    /// The shader's id (`OVERLAY_*`).
    pub fn id(self) -> u32 {
        composite_constant(match self {
            Overlay::None => "OVERLAY_NONE",
            Overlay::Flip => "OVERLAY_FLIP",
            Overlay::Lod => "OVERLAY_LOD",
            Overlay::Clusters => "OVERLAY_CLUSTERS",
        })
    }

    /// The overlay is a drawing of its own (the LoD and the clusters are
    /// the method's shader run again; ꟻLIP is computed from the frames).
    pub fn draws(self) -> bool {
        matches!(self, Overlay::Lod | Overlay::Clusters)
    }

    pub fn name(self) -> &'static str {
        match self {
            Overlay::None => "none",
            Overlay::Flip => "flip",
            Overlay::Lod => "lod",
            Overlay::Clusters => "clusters",
        }
    }
}

impl std::str::FromStr for Overlay {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Overlay::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("unknown overlay '{s}' (expected none, flip, lod or clusters)"))
    }
}

/// The right side of a split view.
#[derive(Clone, Copy)]
pub enum Right<'a> {
    /// A second method's radiance ([`pass::TARGET`] or [`pass::MSAA_TARGET`]).
    Method(&'a wgpu::Texture),
    /// A progressive reference's running mean, `vec4<f32>` per view pixel.
    Reference(&'a wgpu::Buffer),
}

/// One composite's inputs.
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    /// The left side's radiance.
    pub left: &'a wgpu::Texture,
    /// The right side, or `None` for no split.
    pub right: Option<Right<'a>>,
    /// The divider's x in view pixels (ignored without `right`).
    pub split: f32,
    /// The overlay over the left side, its input texture and the value at
    /// the top of its colour map.
    pub overlay: Option<(Overlay, &'a wgpu::Texture, f32)>,
    /// The exposure of the tonemapping.
    pub exposure: f32,
}

/// The composite and blit pipelines, the colour maps and placeholders for
/// absent inputs.
pub struct Compositor {
    composite: wgpu::RenderPipeline,
    blits: std::sync::Mutex<std::collections::HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>>,
    module: wgpu::ShaderModule,
    lut: wgpu::Buffer,
    empty_texture: wgpu::Texture,
    empty_buffer: wgpu::Buffer,
}

impl Compositor {
    /// The pass, with `luts`: [`LUT_SIZE`] entries of the magma map, then
    /// as many of turbo (display values in `[0, 1]`, `.a` unused).
    pub fn new(gpu: &Gpu, luts: &[[f32; 4]]) -> Result<Compositor, GpuError> {
        if luts.len() != 2 * LUT_SIZE {
            return Err(GpuError::Frame(format!(
                "composite: {} colour-map entries, expected {}",
                luts.len(),
                2 * LUT_SIZE
            )));
        }
        let module = pass::module(gpu, "composite")?;
        let composite = pass::fullscreen_pipeline(gpu, &module, "fs_main", VIEW_FORMAT, None);
        let dev = &gpu.device;
        let lut = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("colour maps"),
            contents: bytemuck::cast_slice(luts),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let empty_texture = pass::colour_target(gpu, 1, 1);
        let empty_buffer = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("no reference"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        Ok(Compositor { composite, blits: Default::default(), module, lut, empty_texture, empty_buffer })
    }

    /// The uniforms of `inputs` over a `view`-sized target.
    pub fn uniforms(inputs: &Inputs, view: (u32, u32)) -> CompositeUniforms {
        let size = |t: &wgpu::Texture| [t.width(), t.height()];
        let (right_kind, right_size) = match inputs.right {
            Some(Right::Method(t)) => (composite_constant("RIGHT_METHOD"), size(t)),
            Some(Right::Reference(_)) => (composite_constant("RIGHT_REFERENCE"), [view.0, view.1]),
            None => (composite_constant("RIGHT_METHOD"), [1, 1]),
        };
        let (overlay, overlay_size, overlay_max) = match inputs.overlay {
            Some((o, t, max)) => (o.id(), size(t), max),
            None => (Overlay::None.id(), [1, 1], 1.0),
        };
        CompositeUniforms {
            exposure: inputs.exposure,
            // Beyond the last pixel, and its divider's 1-pixel half-width, when there is no split.
            split: if inputs.right.is_some() { inputs.split } else { view.0 as f32 + 2.0 },
            overlay,
            right_kind,
            view: [view.0, view.1],
            left_size: size(inputs.left),
            right_size,
            overlay_size,
            overlay_max,
            _pad0: 0.0,
            _pad1: [0.0; 2],
        }
    }

    /// Encodes the composite of `inputs` into `target` ([`VIEW_FORMAT`],
    /// the view's size). A reference on the right must hold one entry per
    /// view pixel.
    pub fn encode(&self, gpu: &Gpu, enc: &mut wgpu::CommandEncoder, target: &wgpu::Texture, inputs: &Inputs) {
        let u = Self::uniforms(inputs, (target.width(), target.height()));
        let ubuf = pass::uniform_buffer(gpu, bytemuck::bytes_of(&u));
        let view_of = |t: &wgpu::Texture| t.create_view(&Default::default());
        let left = view_of(inputs.left);
        let right = view_of(match inputs.right {
            Some(Right::Method(t)) => t,
            _ => &self.empty_texture,
        });
        let reference = match inputs.right {
            Some(Right::Reference(b)) => b,
            _ => &self.empty_buffer,
        };
        let overlay = view_of(inputs.overlay.map_or(&self.empty_texture, |(_, t, _)| t));
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("composite"),
            layout: &self.composite.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&left) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&right) },
                wgpu::BindGroupEntry { binding: 3, resource: reference.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&overlay) },
                wgpu::BindGroupEntry { binding: 5, resource: self.lut.as_entire_binding() },
            ],
        });
        let view = target.create_view(&Default::default());
        let mut rp = pass::begin_pass(enc, &view, None, None);
        rp.set_pipeline(&self.composite);
        rp.set_bind_group(0, &bind, &[]);
        rp.draw(0..3, 0..1);
    }

    /// Encodes a copy of `source` ([`VIEW_FORMAT`]) onto `target` (a
    /// window's surface texture, of `format` and the same size), value for
    /// value: `format` must not be an sRGB one, which would encode twice.
    pub fn blit(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        source: &wgpu::Texture,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) {
        let pipeline = {
            let mut cache = self.blits.lock().unwrap_or_else(|e| e.into_inner());
            cache
                .entry(format)
                .or_insert_with(|| pass::fullscreen_pipeline(gpu, &self.module, "blit", format, None))
                .clone()
        };
        let src = source.create_view(&Default::default());
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&src) }],
        });
        let mut rp = pass::begin_pass(enc, target, None, None);
        rp.set_pipeline(&pipeline);
        rp.set_bind_group(0, &bind, &[]);
        rp.draw(0..3, 0..1);
    }
}

/// One input of [`composite_pixel`] on the CPU: texels row-major, top row
/// first, and the size.
#[derive(Clone, Copy)]
pub struct CpuInput<'a> {
    pub texels: &'a [[f32; 4]],
    pub size: (u32, u32),
}

impl CpuInput<'_> {
    /// The texel under view pixel `p` of a `view`-sized view (the shader's `texel_of`).
    fn under(&self, p: (u32, u32), view: [u32; 2]) -> [f32; 4] {
        let at = |p: u32, size: u32, view: u32| {
            let s = (p as f32 + 0.5) * size as f32 / view as f32;
            (s as u32).min(size - 1)
        };
        let (x, y) = (at(p.0, self.size.0, view[0]), at(p.1, self.size.1, view[1]));
        self.texels[(y * self.size.0 + x) as usize]
    }
}

/// The CPU twin of `composite.wgsl`'s `colour_map`: the 8-bit RGBA of `v`
/// (in `[0, 1]`; NaN at the top) in colour map `map` (`LUT_MAGMA` or
/// `LUT_TURBO`) of `luts` ([`Compositor::new`]'s).
pub fn lut_entry(luts: &[[f32; 4]], map: u32, v: f32) -> [u8; 4] {
    let byte = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    let x = if v.is_nan() { 1.0 } else { v };
    let i = (x.clamp(0.0, 1.0) * (LUT_SIZE - 1) as f32 + 0.5) as usize;
    let c = luts[map as usize * LUT_SIZE + i];
    [byte(c[0]), byte(c[1]), byte(c[2]), 255]
}

/// The CPU twin of `composite.wgsl`'s `fs_main`: view pixel `p`'s 8-bit
/// RGBA under uniforms `u`, from the left, right and overlay inputs, the
/// reference's running mean (one entry per view pixel) and the colour maps.
pub fn composite_pixel(
    u: &CompositeUniforms,
    p: (u32, u32),
    left: CpuInput,
    right: CpuInput,
    reference: &[[f32; 4]],
    overlay: CpuInput,
    lut: &[[f32; 4]],
) -> [u8; 4] {
    let byte = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    let rgb = |v: [f32; 4]| {
        let t = fiberlod::image::tonemap(glam::Vec3::new(v[0], v[1], v[2]), u.exposure);
        [byte(t.x), byte(t.y), byte(t.z), 255]
    };
    let colour_map = |map: u32, v: f32| lut_entry(lut, map, v);
    let x = p.0 as f32 + 0.5;
    if (x - u.split).abs() < 1.0 {
        return [255; 4];
    }
    if x > u.split {
        if u.right_kind == composite_constant("RIGHT_REFERENCE") {
            return rgb(reference[(p.1 * u.view[0] + p.0) as usize]);
        }
        return rgb(right.under(p, u.view));
    }
    if u.overlay == Overlay::Flip.id() {
        return colour_map(composite_constant("LUT_MAGMA"), overlay.under(p, u.view)[0]);
    }
    if u.overlay == Overlay::Lod.id() || u.overlay == Overlay::Clusters.id() {
        let d = overlay.under(p, u.view);
        if d[1] <= 0.0 {
            return [0, 0, 0, 255];
        }
        let v = if u.overlay == Overlay::Lod.id() { d[2] } else { d[3] } / d[1];
        return colour_map(composite_constant("LUT_TURBO"), v / u.overlay_max);
    }
    rgb(left.under(p, u.view))
}

/// The turbo colour map (Mikhailov 2019) at `x` in `[0, 1]`, from its
/// published polynomial fit: display values in `[0, 1]`.
pub fn turbo(x: f32) -> [f32; 3] {
    let x = f64::from(x.clamp(0.0, 1.0));
    let poly = |c: [f64; 6]| {
        let v = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))));
        v.clamp(0.0, 1.0) as f32
    };
    [
        poly([0.135_721_38, 4.615_392_6, -42.660_322_6, 132.131_082_9, -152.942_393_9, 59.286_379_5]),
        poly([0.091_402_61, 2.194_188_39, 4.842_966_58, -14.185_033_33, 4.277_298_55, 2.829_566_04]),
        poly([0.106_673_3, 12.641_946_08, -60.582_048_36, 110.362_767_71, -89.903_109_13, 27.348_249_81]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture_with(gpu: &Gpu, size: (u32, u32), texels: &[[f32; 4]]) -> wgpu::Texture {
        pass::texture_with(gpu, size, texels, "input")
    }

    /// The GPU composite against [`composite_pixel`] on random inputs at
    /// sizes below, at and above the view's, for every overlay and both
    /// kinds of right side, with and without a divider. Both tonemap in f32
    /// with `pow`, which may differ in its last bits, so a byte may differ
    /// by one count, in at most 1 % of the channels (as the tonemapping
    /// test); the colour maps and the divider must match exactly.
    #[test]
    fn gpu_composite_matches_the_cpu() {
        let gpu = crate::device::test_gpu();
        let mut rng = fiberlod::rng::SplitMix64::new(5);
        let mut next = move || rng.next_f32();
        let luts: Vec<[f32; 4]> = (0..2 * LUT_SIZE).map(|_| [next(), next(), next(), 1.0]).collect();
        let c = Compositor::new(&gpu, &luts).unwrap();
        let view = (67u32, 41u32);
        let mut random = |size: (u32, u32), diagnostics: bool| -> Vec<[f32; 4]> {
            (0..size.0 * size.1)
                .map(|i| match (diagnostics, i % 9) {
                    (true, 0) => [3.0, 0.0, 0.0, 0.0],
                    (true, _) => {
                        let cov = 0.25 + 0.75 * next();
                        [20.0 * cov, cov, 6.0 * next() * cov, 16.0 * next() * cov]
                    }
                    (false, 0) => [f32::NAN, -1.0, 0.0, 1.0],
                    (false, _) => [next() * 2.0, next() * next(), next() * 4.0, 1.0],
                })
                .collect()
        };
        let mut off = 0usize;
        let mut channels = 0usize;
        for (case, overlay) in Overlay::ALL.into_iter().enumerate() {
            for reference_side in [false, true] {
                for split in [None, Some(30.5f32)] {
                    let sizes = [(33, 21), view, (80, 50)];
                    let (ls, rs, os) = (sizes[case % 3], sizes[(case + 1) % 3], sizes[(case + 2) % 3]);
                    let (l, r) = (random(ls, false), random(rs, false));
                    let o = random(os, overlay != Overlay::Flip);
                    let reference = random(view, false);
                    let (lt, rt, ot) =
                        (texture_with(&gpu, ls, &l), texture_with(&gpu, rs, &r), texture_with(&gpu, os, &o));
                    let rbuf = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("reference"),
                        contents: bytemuck::cast_slice(&reference),
                        usage: wgpu::BufferUsages::STORAGE,
                    });
                    let right =
                        split.map(|_| if reference_side { Right::Reference(&rbuf) } else { Right::Method(&rt) });
                    let max = if overlay == Overlay::Lod { 6.0 } else { 16.0 };
                    let inputs = Inputs {
                        left: &lt,
                        right,
                        split: split.unwrap_or(0.0),
                        overlay: (overlay != Overlay::None).then_some((overlay, &ot, max)),
                        exposure: 0.7,
                    };
                    let target =
                        pass::colour_target_with(&gpu, view.0, view.1, VIEW_FORMAT, wgpu::TextureUsages::empty());
                    let mut enc = gpu.device.create_command_encoder(&Default::default());
                    c.encode(&gpu, &mut enc, &target, &inputs);
                    let got = pass::finish_and_read_bytes(&gpu, enc, &target, 4).unwrap();
                    let u = Compositor::uniforms(&inputs, view);
                    for y in 0..view.1 {
                        for x in 0..view.0 {
                            let want = composite_pixel(
                                &u,
                                (x, y),
                                CpuInput { texels: &l, size: ls },
                                CpuInput { texels: &r, size: rs },
                                &reference,
                                CpuInput { texels: &o, size: os },
                                &luts,
                            );
                            let i = ((y * view.0 + x) * 4) as usize;
                            let g = &got[i..i + 4];
                            let tonemapped = split.is_some_and(|s| x as f32 + 0.5 > s) || overlay == Overlay::None;
                            for ch in 0..4 {
                                let d = g[ch].abs_diff(want[ch]);
                                let at =
                                    format!("{overlay:?}, reference {reference_side}, split {split:?}, ({x}, {y})");
                                assert!(d <= u8::from(tonemapped), "{at}, channel {ch}: GPU {g:?}, CPU {want:?}");
                                off += (d > 0) as usize;
                                channels += 1;
                            }
                        }
                    }
                }
            }
        }
        eprintln!("composite: {off} of {channels} channels differ by one count");
        assert!(off * 100 <= channels, "{off} channels differ");
    }

    /// The turbo fit starts dark, turns blue, passes green and ends red.
    #[test]
    fn turbo_runs_blue_to_red() {
        assert!(turbo(0.0).iter().all(|&c| c < 0.3), "{:?}", turbo(0.0));
        let (a, m, b) = (turbo(0.15), turbo(0.5), turbo(1.0));
        assert!(a[2] > a[0] && a[2] > a[1], "{a:?}");
        assert!(m[1] > m[0] && m[1] > m[2], "{m:?}");
        assert!(b[0] > b[1] && b[0] > b[2], "{b:?}");
    }
}
