//! A bake on the GPU: every statistic of every MIP level in one
//! `texture_2d_array` with full mips, sampled trilinearly with repeat
//! addressing, so hardware filtering is the same linear filter as
//! `fiberlod::bake::Bake::sample`.
//!
//! The layers are [`LayerLayout`]'s (`fiberlod::bake::gpu_layout`), the
//! layout the shaders read through the contract's `layer_*` functions.
//!
//! Storage is `rgba16float` by default ([`Storage`]): it halves the
//! memory and bandwidth, filters on every device, and what it costs is
//! measured against `rgba32float` (which keeps the GPU's statistics
//! identical to the CPU's) by the test `f16_storage_cost_is_measured`
//! (`--nocapture` prints it, per method and LoD). Filtering `rgba32float`
//! needs the `FLOAT32_FILTERABLE` feature, which [`GpuBake::with_storage`]
//! checks by name.
//!
//! Yarn colour (MATH.md §4.4–4.5): a coloured bake's array has
//! [`LayerLayout`]'s colour layers after the tangent ones, in the same
//! storage; in the compact layout its level 0 is `rgba32uint`, `.zw` the
//! texel's linear colour as two f16 pairs (`gpu_layout::pack_colour`,
//! within 2⁻¹¹ relative of the CPU's f32 in either storage). An uncoloured
//! bake uploads exactly what it did before colour, and the shaders compile
//! its colour reads out (COLOUR = 0, [`GpuBake::colour`]).
//!
//! The supersampled references read level 0 of layer 0 with
//! `textureLoad`, which does not filter; they get their own `rgba32float`
//! copy of it ([`GpuBake::level0`]), so their tangents are not rounded.

use crate::{Gpu, GpuError};
use fiberlod::bake::gpu_layout::{self, LayerLayout};
use fiberlod::bake::Bake;
use fiberlod::filter::Method;

/// How the statistics are stored on the GPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Storage {
    #[default]
    F16,
    F32,
}

impl Storage {
    /// Bytes per texel of one layer: `rgba16float` 8, `rgba32float` 16.
    pub fn texel_bytes(self) -> u32 {
        match self {
            Storage::F16 => 8,
            Storage::F32 => 16,
        }
    }

    /// `vmf`'s node floor (`VmfOptions::node_floor`, MATH.md §5.4) for
    /// statistics stored this way: `f16` rounding of the second moments
    /// fakes tangent-plane variances of [`fiberlod::filter::NODE_VAR_FLOOR`]
    /// in a one-texel cluster; `f32` is exact enough for none.
    pub fn node_floor(self) -> f32 {
        match self {
            Storage::F16 => fiberlod::filter::NODE_VAR_FLOOR,
            Storage::F32 => 0.0,
        }
    }
}

impl std::str::FromStr for Storage {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f16" => Ok(Storage::F16),
            "f32" => Ok(Storage::F32),
            _ => Err(format!("unknown storage '{s}' (expected f16 or f32)")),
        }
    }
}

impl std::fmt::Display for Storage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Storage::F16 => "rgba16float",
            Storage::F32 => "rgba32float",
        })
    }
}

/// Which levels the statistics texture holds (MATH.md §4.4–4.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Layout {
    /// Every level of every layer.
    #[default]
    Full,
    /// The levels from [`fiberlod::bake::DENSE_FROM`] on; the finer ones
    /// are read from level 0's tangents, coverage and cluster ids
    /// ([`GpuBake::base`]), as `Bake::sample` derives them. Only the mesh
    /// renderer reads it.
    Compact,
}

impl Layout {
    /// The first bake level the statistics texture holds.
    pub fn first_level(self) -> usize {
        match self {
            Layout::Full => 0,
            Layout::Compact => fiberlod::bake::DENSE_FROM,
        }
    }

    /// Whether `b` can be laid out this way: the compact layout needs level
    /// [`fiberlod::bake::DENSE_FROM`], so a map of at least 4².
    pub fn check(self, b: &Bake) -> Result<(), String> {
        let first = self.first_level();
        if first >= b.levels.len() {
            return Err(format!(
                "the compact layout needs a map of at least {0}×{0} texels; this one is {1}×{1}",
                1 << first,
                b.size()
            ));
        }
        Ok(())
    }

    /// What `fiberlod render` and `bench` upload for `method` unless told:
    /// compact for the cluster methods (vmf-paper and vmf, a twelfth of
    /// their memory), full for the baselines (their one to three layers
    /// are small, and the compact layout's level-0 loads would cost them
    /// more than they read), and full for a map too small to have level
    /// [`fiberlod::bake::DENSE_FROM`].
    pub fn default_for(method: Method, b: &Bake) -> Layout {
        let clusters = matches!(method, Method::Vmf | Method::VmfPaper);
        if clusters && b.levels.len() > fiberlod::bake::DENSE_FROM {
            Layout::Compact
        } else {
            Layout::Full
        }
    }
}

impl std::str::FromStr for Layout {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "full" => Ok(Layout::Full),
            "compact" => Ok(Layout::Compact),
            _ => Err(format!("unknown layout '{s}' (expected full or compact)")),
        }
    }
}

impl std::fmt::Display for Layout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Layout::Full => "full",
            Layout::Compact => "compact",
        })
    }
}

pub struct GpuBake {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// Which levels `texture` holds.
    pub layout: Layout,
    /// [`Layout::Compact`]: level 0's `(t, c, id)`, `rg32uint` packed by
    /// `gpu_layout::pack_base`, or with colour `rgba32uint`, `.zw` packed
    /// by `gpu_layout::pack_colour` (1×1 and unused in the full layout).
    pub base: wgpu::TextureView,
    /// Level 0 of layer 0 `(c·t, c)` at full precision, for the references,
    /// and with colour the yarn's linear RGB as a second layer.
    pub level0: wgpu::TextureView,
    pub storage: Storage,
    pub k: u32,
    pub has_covariance: bool,
    /// Whether the bake carries yarn colour: its colour layers (and in the
    /// compact layout its level 0's colour) are uploaded, and the shaders
    /// read them (COLOUR = 1).
    pub colour: bool,
    pub size: u32,
    pub levels: u32,
}

/// A `width²` texture of one level and `layers` layers in `format`, holding
/// `bytes` (layer after layer).
fn upload(gpu: &Gpu, label: &str, width: u32, layers: u32, format: wgpu::TextureFormat, bytes: &[u8]) -> wgpu::Texture {
    let size = wgpu::Extent3d { width, height: width, depth_or_array_layers: layers };
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let texel = bytes.len() as u32 / (width * width * layers);
    gpu.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytes,
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(texel * width), rows_per_image: Some(width) },
        size,
    );
    texture
}

/// A `width²` 2D texture of one level in `format`, holding `bytes`.
fn texture_2d(gpu: &Gpu, label: &str, width: u32, format: wgpu::TextureFormat, bytes: &[u8]) -> wgpu::TextureView {
    upload(gpu, label, width, 1, format, bytes).create_view(&Default::default())
}

/// Level 0 for the references, an `rgba32float` 2D array (not filtered):
/// layer 0 `(c·t, c)`, and for a coloured bake layer 1 the linear yarn
/// colour `(rgb, 0)`, both at the CPU's f32.
fn level0(gpu: &Gpu, b: &Bake) -> wgpu::TextureView {
    let mut texels = b.level0_mean();
    texels.extend(b.base_colour.iter().map(|c| [c[0], c[1], c[2], 0.0]));
    let layers = if b.has_colour() { 2 } else { 1 };
    let texture =
        upload(gpu, "bake level 0", b.size(), layers, wgpu::TextureFormat::Rgba32Float, bytemuck::cast_slice(&texels));
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}

/// `values` as `storage`'s bytes: f32 as they are, or rounded to f16.
fn stored_bytes(values: &[[f32; 4]], storage: Storage) -> Vec<u8> {
    match storage {
        Storage::F32 => bytemuck::cast_slice(values).to_vec(),
        Storage::F16 => {
            let halves: Vec<half::f16> = values.iter().flatten().map(|&x| half::f16::from_f32(x)).collect();
            bytemuck::cast_slice(&halves).to_vec()
        }
    }
}

/// The bytes of every level the statistics texture holds in `layout`
/// (from [`Layout::first_level`]), each layer-major in `storage`: what
/// [`GpuBake::with_layout`] uploads and `fiberlod export` writes.
pub fn stats_level_bytes(b: &Bake, storage: Storage, layout: Layout) -> Vec<Vec<u8>> {
    let l = LayerLayout::of(b);
    (layout.first_level()..b.levels.len()).map(|li| stored_bytes(&l.level_texels(b, li), storage)).collect()
}

/// The compact layout's level 0, packed ([`gpu_layout::pack_base`]): what
/// [`GpuBake::base`] holds in that layout for an uncoloured bake.
pub fn packed_base(b: &Bake) -> Vec<[u32; 2]> {
    b.base
        .iter()
        .zip(&b.ids)
        .map(|(t, &id)| gpu_layout::pack_base(glam::Vec3::new(t[0], t[1], t[2]), t[3], id))
        .collect()
}

/// A coloured bake's compact level 0: [`packed_base`] in `.xy` and the
/// texel's linear colour ([`gpu_layout::pack_colour`]) in `.zw`, as
/// `rgba32uint` texels.
pub fn packed_coloured_base(b: &Bake) -> Vec<[u32; 4]> {
    packed_base(b)
        .into_iter()
        .zip(&b.base_colour)
        .map(|(p, rgb)| {
            let c = gpu_layout::pack_colour(*rgb);
            [p[0], p[1], c[0], c[1]]
        })
        .collect()
}

/// How many layers `b` takes on the GPU ([`LayerLayout::count`]).
pub fn layer_count(b: &Bake) -> u32 {
    LayerLayout::of(b).count()
}

impl GpuBake {
    /// The bytes of the textures the filters bind: every layer of every
    /// MIP level of the statistics, and in the compact layout level 0's
    /// tangents and cluster ids (the references' `level0` copy is not
    /// counted).
    pub fn texture_bytes(&self) -> u64 {
        self.layer_bytes() * u64::from(self.texture.depth_or_array_layers()) + self.base_bytes()
    }

    /// The bytes of the layers `method` reads ([`LayerLayout::method_layers`]),
    /// with their MIP chains, and the compact layout's level 0: what an
    /// engine drawing only `method` uploads.
    pub fn method_bytes(&self, method: Method) -> u64 {
        let layout = LayerLayout { k: self.k, covariance: self.has_covariance, colour: self.colour };
        self.layer_bytes() * u64::from(layout.method_layers(method)) + self.base_bytes()
    }

    /// One layer of the statistics with its MIP chain.
    fn layer_bytes(&self) -> u64 {
        let texel = u64::from(self.storage.texel_bytes());
        (self.layout.first_level() as u32..self.levels).map(|l| u64::from(self.size >> l).pow(2) * texel).sum()
    }

    /// The compact layout's level 0: 8 bytes per texel, 16 with colour.
    fn base_bytes(&self) -> u64 {
        match self.layout {
            Layout::Full => 0,
            Layout::Compact => u64::from(self.size).pow(2) * if self.colour { 16 } else { 8 },
        }
    }

    /// Refuses what `shader` cannot draw from this bake: vmf on the GPU reads
    /// per-cluster second moments. Every renderer entry point (render and
    /// timing alike) checks here.
    pub fn check_method(&self, method: Method, shader: &str) -> Result<(), GpuError> {
        if self.layout == Layout::Compact && shader != "scene" {
            return Err(GpuError::Shader {
                name: shader.into(),
                msg: "only the mesh renderer reads the compact layout; upload this bake with the full one".into(),
            });
        }
        if method == Method::Vmf && !self.has_covariance {
            return Err(GpuError::Shader {
                name: shader.into(),
                msg: "vmf on the GPU reads per-cluster second moments; bake with covariance".into(),
            });
        }
        Ok(())
    }

    /// The bake in the default [`Storage`].
    pub fn new(gpu: &Gpu, b: &Bake) -> Result<GpuBake, GpuError> {
        Self::with_storage(gpu, b, Storage::default())
    }

    pub fn with_storage(gpu: &Gpu, b: &Bake, storage: Storage) -> Result<GpuBake, GpuError> {
        Self::with_layout(gpu, b, storage, Layout::Full)
    }

    /// The bake in `storage`, its statistics laid out as `layout` says. A
    /// map smaller than 4², which has no level [`fiberlod::bake::DENSE_FROM`],
    /// is refused in the compact layout.
    pub fn with_layout(gpu: &Gpu, b: &Bake, storage: Storage, layout: Layout) -> Result<GpuBake, GpuError> {
        let first = layout.first_level();
        layout.check(b).map_err(|msg| GpuError::Device { adapter: gpu.info.name.clone(), msg })?;
        if storage == Storage::F32 && !gpu.device.features().contains(wgpu::Features::FLOAT32_FILTERABLE) {
            return Err(GpuError::Device {
                adapter: gpu.info.name.clone(),
                msg: "the device cannot filter rgba32float textures (feature FLOAT32_FILTERABLE)".into(),
            });
        }
        let size = b.size();
        let depth = layer_count(b);
        let max_layers = gpu.device.limits().max_texture_array_layers;
        if depth > max_layers {
            return Err(GpuError::Device {
                adapter: gpu.info.name.clone(),
                msg: format!("a K = {} bake needs {depth} texture layers; the device allows {max_layers}", b.k()),
            });
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bake"),
            size: wgpu::Extent3d { width: size >> first, height: size >> first, depth_or_array_layers: depth },
            mip_level_count: (b.levels.len() - first) as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: match storage {
                Storage::F16 => wgpu::TextureFormat::Rgba16Float,
                Storage::F32 => wgpu::TextureFormat::Rgba32Float,
            },
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let texel = storage.texel_bytes();
        for ((li, l), bytes) in b.levels.iter().enumerate().skip(first).zip(stats_level_bytes(b, storage, layout)) {
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: (li - first) as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                &bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(texel * l.width),
                    rows_per_image: Some(l.height),
                },
                wgpu::Extent3d { width: l.width, height: l.height, depth_or_array_layers: depth },
            );
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let base = match layout {
            Layout::Compact if b.has_colour() => {
                let packed = packed_coloured_base(b);
                texture_2d(gpu, "bake base", size, wgpu::TextureFormat::Rgba32Uint, bytemuck::cast_slice(&packed))
            }
            Layout::Compact => {
                texture_2d(gpu, "bake base", size, wgpu::TextureFormat::Rg32Uint, bytemuck::cast_slice(&packed_base(b)))
            }
            Layout::Full => texture_2d(gpu, "bake base", 1, wgpu::TextureFormat::Rg32Uint, &[0; 8]),
        };
        Ok(GpuBake {
            texture,
            view,
            layout,
            base,
            level0: level0(gpu, b),
            storage,
            k: b.k() as u32,
            has_covariance: b.has_covariance(),
            colour: b.has_colour(),
            size,
            levels: b.levels.len() as u32,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::bake::BakeOptions;
    use fiberlod::filter::Method;
    use fiberlod::ortho::{OrthoView, CONFIGS};
    use fiberlod::texture::{generate, Pattern, PatternParams};
    use fiberlod::{metrics, reference};

    /// A 256² knit at K = 16 takes 43 rgba16float layers of 256² with 9
    /// levels (87 381 texels each): 30.06 MB, 27.96 MB of them vmf's 40.
    #[test]
    fn texture_bytes_count_every_layer_and_level() {
        let gpu = crate::device::test_gpu();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 256, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let b = Bake::new(&map, BakeOptions::default()).unwrap();
        let g = GpuBake::new(&gpu, &b).unwrap();
        assert_eq!(g.texture_bytes(), 43 * 87_381 * 8);
        assert_eq!(g.method_bytes(Method::Vmf), 40 * 87_381 * 8);
        assert_eq!(g.method_bytes(Method::Naive), 87_381 * 8);
        assert_eq!(GpuBake::with_storage(&gpu, &b, Storage::F32).unwrap().texture_bytes(), 43 * 87_381 * 16);
    }

    /// What f16 storage costs: the GPU's plane-ortho images of vmf from
    /// the same bake stored as rgba16float and as rgba32float, against the
    /// exact reference, geometric mean over the 8 configurations. f16
    /// rounds every statistic to 11 significant bits (and small clusters'
    /// second moments at coarse levels to subnormals), and its node floor
    /// (`Storage::node_floor`, 2.5e-4 rad² against f32's 0) gives up the
    /// nodes' spread in the tightest clusters. So it may add at most 1e-6 at
    /// LoD 0, where vmf is otherwise exact, and at most 20 % of vmf's own
    /// error at coarser LoDs (measured: +10 % at LoD 2 and +8 % at LoD 4;
    /// at LoD 6 f16 is the lower).
    #[test]
    fn f16_storage_cost_is_measured() {
        let gpu = crate::device::test_gpu();
        let r = crate::passes::ortho::OrthoRenderer::new(&gpu).unwrap();
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let b = Bake::new(&map, BakeOptions::default()).unwrap();
        let (g16, g32) = (
            GpuBake::with_storage(&gpu, &b, Storage::F16).unwrap(),
            GpuBake::with_storage(&gpu, &b, Storage::F32).unwrap(),
        );
        let p = Default::default();
        for lod in [0.0, 2.0, 4.0, 6.0] {
            let (mut e32, mut e16) = (0.0f64, 0.0f64);
            for cfg in CONFIGS {
                let view = OrthoView { width: 32, height: 32, lod, offset: (0.0, 0.0) };
                let exact = reference::render(&map, &p, &view, cfg.wi(), cfg.wo());
                let err = |g: &GpuBake| {
                    let img = r.render(&gpu, g, Method::Vmf, &p, &view, (cfg.wi(), cfg.wo())).unwrap();
                    metrics::rel_mse(&img, &exact).unwrap().max(1e-30).ln() / 8.0
                };
                e32 += err(&g32);
                e16 += err(&g16);
            }
            let (e32, e16) = (e32.exp(), e16.exp());
            eprintln!("LoD {lod}: vmf geometric-mean relative MSE, rgba32float {e32:.2e}, rgba16float {e16:.2e}");
            if lod == 0.0 {
                assert!(e16 <= 1e-6, "LoD 0: {e16}");
            } else {
                assert!(e16 <= 1.2 * e32, "LoD {lod}: {e16} vs {e32}");
            }
        }
    }
}
