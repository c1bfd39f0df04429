//! `fiberlod export`: a bake and its shading library as an engine takes
//! them (docs/ENGINES.md):
//!
//! | file | what |
//! |---|---|
//! | `fiberlod.ktx2` | the statistics texture, a KTX 2.0 2D array with its mip chain ([`ktx2`]) |
//! | `fiberlod_base.ktx2` | the compact layout's packed level 0 (compact only) |
//! | `manifest.json` | layers, channels, uniforms, sampler, bindings, entry point ([`Export::manifest`]) |
//! | `shaders/fiberlod.{wgsl,glsl,hlsl,metal,spv}` | the library ([`shaders`]) |
//! | `README.md` | how an engine uses the folder |
//!
//! The texture bytes are the ones [`GpuBake`](crate::bake_texture::GpuBake)
//! uploads ([`stats_level_bytes`]), and the WGSL is the one the renderer
//! runs, so an engine that binds them as the manifest says renders what
//! `fiberlod render` renders (test `exported_wgsl_renders_what_render_renders`).

pub mod ktx2;
pub mod shaders;
pub mod web;

use crate::bake_texture::{packed_base, packed_coloured_base, stats_level_bytes, Layout, Storage};
use crate::passes::mesh::Taps;
use crate::uniforms::{BcsdfParams, FiberlodLight, FiberlodLights, FiberlodUniforms};
use fiberlod::bake::gpu_layout::LayerLayout;
use fiberlod::bake::Bake;
use fiberlod::bsdf::Params;
use fiberlod::filter::Method;
use fiberlod::shader::contract::GpuStruct;
use serde_json::json;
use std::path::{Path, PathBuf};

/// The manifest's format version.
pub const MANIFEST_VERSION: u32 = 1;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The options do not fit the bake.
    #[error("{0}")]
    Options(String),
    /// A shader could not be generated.
    #[error("the {language} library could not be generated: {msg}")]
    Shader {
        /// The language.
        language: &'static str,
        /// What went wrong.
        msg: String,
    },
    /// An output folder could not be written, or may not be replaced.
    #[error(transparent)]
    Folder(#[from] fiberlod::Error),
    /// A file could not be written or read.
    #[error("{}: {msg}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
}

/// What to export, besides the bake.
#[derive(Clone, Debug)]
pub struct ExportOptions {
    /// The method the non-WGSL libraries are compiled for (WGSL may
    /// override it).
    pub method: Method,
    /// The layout of the statistics texture.
    pub layout: Layout,
    /// How the statistics are stored.
    pub storage: Storage,
    /// The material, and its name for the manifest.
    pub material: Params,
    /// The material's name (a preset's, or a description).
    pub material_name: String,
    /// Frame-aware filtering (`render.frame_aware`).
    pub frame_aware: bool,
    /// vmf's swing nodes (`render.swing_nodes`).
    pub swing_nodes: bool,
    /// Footprint taps, 1 or 4 (`render.taps`).
    pub taps: u32,
    /// The most anisotropic pieces (`render.anisotropy`).
    pub anisotropy: u32,
    /// Where the bake came from, for the manifest.
    pub source: String,
}

impl ExportOptions {
    /// The library's override values for these options and a bake of `k`
    /// clusters, with yarn colour or without.
    pub fn overrides(&self, k: u32, colour: bool) -> shaders::Overrides {
        let settings = Taps {
            taps: self.taps,
            aniso: self.anisotropy,
            frame: self.frame_aware,
            swing: self.swing_nodes,
            count: false,
            compact: self.layout == Layout::Compact,
            colour,
            separate: false,
        };
        settings.overrides(self.method.index() as u32, k).to_vec()
    }
}

/// An export, made in memory: every file's path (relative to the folder)
/// and bytes.
pub struct Export {
    /// The files, in the order they are written.
    pub files: Vec<(String, Vec<u8>)>,
    /// The manifest (also in `files`).
    pub manifest: serde_json::Value,
}

/// What each layer's four channels hold, for the manifest.
fn channel_names(l: &LayerLayout, layer: u32) -> [String; 4] {
    let mean = |s: &str| ["x", "y", "z"].map(|a| format!("E[c t.{a}{s}]")).into_iter().chain([format!("E[c{s}]")]);
    let m2a = |s: &str| ["xx", "yy", "zz", "xy"].map(|a| format!("E[c t.{a}{s}]"));
    let v: Vec<String> = if layer == fiberlod::bake::gpu_layout::LAYER_MEAN {
        mean("").collect()
    } else if layer == fiberlod::bake::gpu_layout::LAYER_M2A {
        m2a("").to_vec()
    } else if layer == fiberlod::bake::gpu_layout::LAYER_M2B {
        vec!["E[c t.xz]".into(), "E[c t.yz]".into(), "0".into(), "0".into()]
    } else if layer < l.cluster(l.k) {
        let j = layer - l.cluster(0);
        mean(&format!(" 1_{j}")).collect()
    } else if l.colour && layer >= l.colour_mean() {
        let s = if layer == l.colour_mean() { String::new() } else { format!(" 1_{}", layer - l.colour_cluster(0)) };
        vec![format!("E[c r{s}]"), format!("E[c g{s}]"), format!("E[c b{s}]"), "0".into()]
    } else if layer < l.cluster_m2a(l.k) {
        m2a(&format!(" 1_{}", layer - l.cluster_m2a(0))).to_vec()
    } else {
        let p = 2 * (layer - l.cluster_m2b(0).0);
        let second = if p + 1 < l.k {
            [format!("E[c t.xz 1_{}]", p + 1), format!("E[c t.yz 1_{}]", p + 1)]
        } else {
            ["0".into(), "0".into()]
        };
        vec![format!("E[c t.xz 1_{p}]"), format!("E[c t.yz 1_{p}]"), second[0].clone(), second[1].clone()]
    };
    [v[0].clone(), v[1].clone(), v[2].clone(), v[3].clone()]
}

fn writer() -> String {
    format!("fiberlod {}", env!("CARGO_PKG_VERSION"))
}

impl Export {
    /// The export of `bake` with `opts`.
    pub fn new(bake: &Bake, opts: &ExportOptions) -> Result<Export, ExportError> {
        let layout = LayerLayout::of(bake);
        if opts.method == Method::Vmf && !bake.has_covariance() {
            return Err(ExportError::Options(
                "--method vmf needs a bake with per-cluster second moments (bake without --no-covariance)".into(),
            ));
        }
        opts.layout.check(bake).map_err(|e| ExportError::Options(format!("{e} (use --layout full)")))?;
        if !fiberlod_scene::scene_file::RenderSpec::TAPS.contains(&opts.taps) {
            return Err(ExportError::Options(format!("--taps {}: expected 1 or 4", opts.taps)));
        }
        let first = opts.layout.first_level();
        let format = match opts.storage {
            Storage::F16 => ktx2::TexelFormat::Rgba16Float,
            Storage::F32 => ktx2::TexelFormat::Rgba32Float,
        };
        let describe = |texture: &str| {
            let v = json!({
                "version": ktx2::LAYOUT_VERSION,
                "texture": texture,
                "layout": opts.layout.to_string(),
                "k": layout.k,
                "covariance": layout.covariance,
                "colour": layout.colour,
                "first_level": first,
            });
            let mut bytes = v.to_string().into_bytes();
            bytes.push(0);
            (ktx2::LAYOUT_KEY.to_string(), bytes)
        };
        let size = bake.size();
        let stats = ktx2::Texture {
            format,
            width: size >> first,
            height: size >> first,
            layers: layout.count(),
            levels: stats_level_bytes(bake, opts.storage, opts.layout),
            key_values: vec![describe("stats")],
        };
        let mut files = vec![("fiberlod.ktx2".to_string(), ktx2::write(&stats, &writer()))];
        let base = (opts.layout == Layout::Compact).then(|| {
            let (format, bytes) = if bake.has_colour() {
                (ktx2::TexelFormat::Rgba32Uint, bytemuck::cast_slice(&packed_coloured_base(bake)).to_vec())
            } else {
                (ktx2::TexelFormat::Rg32Uint, bytemuck::cast_slice(&packed_base(bake)).to_vec())
            };
            ktx2::Texture {
                format,
                width: size,
                height: size,
                layers: 1,
                levels: vec![bytes],
                key_values: vec![describe("base")],
            }
        });
        if let Some(b) = &base {
            files.push(("fiberlod_base.ktx2".into(), ktx2::write(b, &writer())));
        }
        let overrides = opts.overrides(layout.k, layout.colour);
        let sh = shaders::generate(&overrides)?;
        let uniforms = FiberlodUniforms {
            params: BcsdfParams::from(&opts.material),
            node_floor: opts.storage.node_floor(),
            _pad0: 0.0,
            _pad1: [0.0; 2],
        };
        let manifest = Self::manifest(bake, opts, &stats, base.as_ref(), &overrides, &uniforms);
        files.push(("manifest.json".into(), (serde_json::to_string_pretty(&manifest).unwrap() + "\n").into_bytes()));
        files.push(("shaders/fiberlod.wgsl".into(), sh.wgsl.into_bytes()));
        files.push(("shaders/fiberlod.glsl".into(), sh.glsl.into_bytes()));
        files.push(("shaders/fiberlod.hlsl".into(), sh.hlsl.into_bytes()));
        files.push(("shaders/fiberlod.metal".into(), sh.msl.into_bytes()));
        files.push(("shaders/fiberlod.spv".into(), sh.spv));
        files.push(("README.md".into(), Self::readme(opts, base.is_some()).into_bytes()));
        Ok(Export { files, manifest })
    }

    /// The manifest: everything an engine needs to bind and call the
    /// library, and what every layer and channel holds.
    pub fn manifest(
        bake: &Bake,
        opts: &ExportOptions,
        stats: &ktx2::Texture,
        base: Option<&ktx2::Texture>,
        overrides: &shaders::Overrides,
        uniforms: &FiberlodUniforms,
    ) -> serde_json::Value {
        let l = LayerLayout::of(bake);
        let layers: Vec<_> = (0..l.count())
            .map(|i| {
                let what = l.describe().into_iter().find(|(a, b, _, _)| (*a..=*b).contains(&i)).map(|d| (d.2, d.3));
                let (statistic, read_by) = what.unwrap_or(("", ""));
                json!({ "layer": i, "statistic": statistic, "channels": channel_names(&l, i), "read_by": read_by })
            })
            .collect();
        let tex = |t: &ktx2::Texture, file: &str, first: usize| {
            json!({
                "file": file,
                "vk_format": t.format.vk_format(),
                "format": t.format.name(),
                "width": t.width,
                "height": t.height,
                "layers": t.layers,
                "levels": t.levels.len(),
                "first_bake_level": first,
                "bytes": t.levels.iter().map(|v| v.len()).sum::<usize>(),
            })
        };
        let floats: Vec<f32> = bytemuck::cast_slice::<FiberlodUniforms, f32>(std::slice::from_ref(uniforms)).to_vec();
        let p = &opts.material;
        json!({
            "format": "fiberlod-export",
            "version": MANIFEST_VERSION,
            "layout_version": ktx2::LAYOUT_VERSION,
            "generator": writer(),
            "source": opts.source,
            "map_size": bake.size(),
            "bake": {
                "k": l.k,
                "clusters": bake.options.mode.name(),
                "covariance": l.covariance,
                "colour": l.colour,
                "seed": bake.options.seed,
                "levels": bake.levels.len(),
            },
            "layout": opts.layout.to_string(),
            "storage": opts.storage.to_string(),
            "texture": tex(stats, "fiberlod.ktx2", opts.layout.first_level()),
            "base": base.map(|b| tex(b, "fiberlod_base.ktx2", 0)),
            "layers": layers,
            "material": {
                "name": opts.material_name,
                "beta_r_deg": p.beta_r.to_degrees(), "alpha_r_deg": p.alpha_r.to_degrees(),
                "beta_tt_deg": p.beta_tt.to_degrees(), "alpha_tt_deg": p.alpha_tt.to_degrees(),
                "gamma_tt_deg": p.gamma_tt.to_degrees(),
                "a_r": p.a_r.to_array(), "a_tt": p.a_tt.to_array(), "a_d": p.a_d.to_array(),
            },
            "uniforms": {
                "struct": FiberlodUniforms::NAME,
                "bytes": std::mem::size_of::<FiberlodUniforms>(),
                "members": FiberlodUniforms::members().iter().map(|m| json!({"name": m.name, "type": m.wgsl, "offset": m.offset})).collect::<Vec<_>>(),
                "params_members": BcsdfParams::members().iter().map(|m| json!({"name": m.name, "type": m.wgsl, "offset": m.offset})).collect::<Vec<_>>(),
                "f32": floats,
            },
            "sampler": {
                "min_filter": "linear", "mag_filter": "linear", "mipmap_filter": "linear",
                "address_mode_u": "repeat", "address_mode_v": "repeat",
                "max_anisotropy": 1, "lod_min_clamp": 0.0, "lod_max_clamp": stats.levels.len() as f32,
            },
            "bindings": [
                {"group": 0, "binding": 0, "name": "fiberlod", "kind": "uniform buffer", "type": FiberlodUniforms::NAME},
                {"group": 0, "binding": 1, "name": "stats", "kind": "texture_2d_array<f32>", "file": "fiberlod.ktx2"},
                {"group": 0, "binding": 2, "name": "samp", "kind": "filtering sampler"},
                {"group": 0, "binding": 3, "name": "base", "kind": "texture_2d<u32>",
                 "file": if base.is_some() { json!("fiberlod_base.ktx2") } else { json!(null) },
                 "note": if base.is_some() { "the compact layout's packed level 0 (rgba32uint with yarn colour in .zw)" } else { "not read in the full layout: bind any 1×1 rg32uint texture" }},
            ],
            "shader": {
                "entry_point": shaders::ENTRY,
                "signature": shaders::SIGNATURE,
                "lights_entry_point": shaders::ENTRY_LIGHTS,
                "lights_signature": shaders::SIGNATURE_LIGHTS,
                "max_lights": crate::uniforms::MAX_LIGHTS,
                "light_struct": FiberlodLight::NAME,
                "light_bytes": std::mem::size_of::<FiberlodLight>(),
                "method": opts.method.name(),
                "methods": Method::ALL.iter().map(|m| json!({"name": m.name(), "id": m.index()})).collect::<Vec<_>>(),
                "overrides": overrides.iter().map(|(n, v)| (n.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
                "fragment_entry_point": shaders::FRAGMENT_ENTRY,
                "fragment_varyings": ["0 uv: vec2", "1 t: vec3", "2 b: vec3", "3 n: vec3", "4 wi: vec3", "5 wo: vec3", "6 light_radiance: vec3"],
                "fragment_entry_point_lights": shaders::FRAGMENT_ENTRY_LIGHTS,
                "fragment_varyings_lights": ["0 uv: vec2", "1 t: vec3", "2 b: vec3", "3 n: vec3", "4 p: vec3", "5 wo: vec3"],
                "fragment_lights_binding": {"group": 0, "binding": 4, "kind": "uniform buffer", "type": FiberlodLights::NAME},
                "files": {
                    "wgsl": "shaders/fiberlod.wgsl", "glsl": "shaders/fiberlod.glsl", "hlsl": "shaders/fiberlod.hlsl",
                    "msl": "shaders/fiberlod.metal", "spirv": "shaders/fiberlod.spv",
                },
            },
        })
    }

    fn readme(opts: &ExportOptions, compact: bool) -> String {
        let base = if compact { "; load `fiberlod_base.ktx2` (`rg32uint`, one level) as a 2D texture" } else { "" };
        format!(
            "# fiberlod export ({method}, {layout} layout, {storage})\n\n\
             1. Load `fiberlod.ktx2` as a 2D array texture with every mip level (`manifest.json` → `texture`){base}.\n\
             2. Create the sampler `manifest.json` → `sampler` names: linear min/mag/mip, repeat, no anisotropy.\n\
             3. Fill a uniform buffer with the floats in `manifest.json` → `uniforms.f32` (the material; struct `FiberlodUniforms`).\n\
             4. Bind group 0: 0 the uniforms, 1 the texture, 2 the sampler, 3 the base texture (a 1×1 `rg32uint` one in the full layout).\n\
             5. Include `shaders/fiberlod.wgsl`, `.glsl` (after `#version 450`) or `.hlsl`; in Metal use `fiberlod.metal`; in Vulkan `fiberlod.spv` is a whole fragment shader (entry `fiberlod_fragment`, varyings in the manifest).\n\
             6. In your fragment shader, per light: `rgb = fiberlod_shade(uv, dpdxFine(uv), dpdyFine(uv), T, B, N, wi, wo, light_radiance)` (world space, unit wi and wo; fine derivatives, as the renderer takes them); or for up to {max_lights} directional, point and spot lights at once, reading the footprint once: `rgb = fiberlod_shade_lights(uv, dpdxFine(uv), dpdyFine(uv), T, B, N, wo, p, lights, count)` (p the world position; `lights` an array of {max_lights} `FiberlodLight`, by value; `manifest.json` → `shader.lights_signature`).\n\
             7. Call it in uniform control flow: it takes the screen derivatives of T, B, N.\n\
             8. The WGSL's overrides (METHOD 0 naive … 4 vmf, K, COMPACT, …) are set to this export's values; the other languages have them compiled in.\n\
             9. Each file's header comment names its bindings; `manifest.json` names every layer's channels.\n\
             10. Made by `{writer}`; re-export rather than edit.\n",
            method = opts.method.name(),
            layout = opts.layout,
            storage = opts.storage,
            writer = writer(),
            max_lights = crate::uniforms::MAX_LIGHTS,
        )
    }

    /// Writes the export into folder `dir`, whole or not at all: the files
    /// go to a sibling folder first, which then takes `dir`'s place, with
    /// `fiberlod-files.txt` listing them. A `dir` that exists must be
    /// empty or hold only the files of an earlier output, unchanged;
    /// anything else is refused untouched, naming one foreign file.
    pub fn write(&self, dir: &Path) -> Result<(), ExportError> {
        write_folder(&self.files, dir, "fiberlod export")
    }

    /// Writes the WebGPU page ([`web`]) into `dir` with this export in
    /// `dir/export/`, whole or not at all, as [`Export::write`] does.
    pub fn write_web(&self, dir: &Path) -> Result<(), ExportError> {
        let mut files = web::files()?;
        files.extend(self.files.iter().map(|(p, b)| (format!("export/{p}"), b.clone())));
        write_folder(&files, dir, "fiberlod export --web")
    }
}

/// Writes `files` into folder `dir`, whole or not at all, through a
/// [`StagedFolder`](fiberlod::fs::StagedFolder): an existing `dir` is
/// replaced only when every file in it is one that fiberlod wrote there
/// (listed unchanged in its `fiberlod-files.txt`); the current folder and
/// those above it are refused.
fn write_folder(files: &[(String, Vec<u8>)], dir: &Path, what: &str) -> Result<(), ExportError> {
    let staged = fiberlod::fs::StagedFolder::new(dir, what)?;
    for (rel, bytes) in files {
        staged.write(Path::new(rel), bytes)?;
    }
    Ok(staged.commit()?)
}

/// An exported statistics or base texture read back: its KTX2 contents
/// and the layout description its key/value data holds, refusing a file
/// of an unknown layout version.
pub fn read_texture(path: &Path) -> Result<(ktx2::Texture, serde_json::Value), ExportError> {
    let file = |msg: String| ExportError::File { path: path.into(), msg };
    let bytes = fiberlod::fs::read_regular(path, fiberlod::fs::MAX_INPUT)?;
    let t = ktx2::read(&bytes).map_err(file)?;
    let layout = ktx2::layout_of(&t).map_err(file)?;
    Ok((t, layout))
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::bake::BakeOptions;
    use fiberlod::texture::{TangentMap, Texel};

    fn options(layout: Layout) -> ExportOptions {
        ExportOptions {
            method: Method::Vmf,
            layout,
            storage: Storage::F16,
            material: Params::default(),
            material_name: "demo".into(),
            frame_aware: true,
            swing_nodes: false,
            taps: 1,
            anisotropy: 1,
            source: "test".into(),
        }
    }

    /// A coloured bake exports its colour layers (the last 1 + K, named by
    /// channel) with COLOUR = 1, and in the compact layout an `rgba32uint`
    /// level 0 whose `.zw` are the colour (what `GpuBake` uploads); an
    /// uncoloured one has COLOUR = 0, no colour layer and `rg32uint`.
    #[test]
    fn a_coloured_bake_exports_its_colour_layers() {
        let texel = Texel { t: glam::Vec3::X, c: 1.0 };
        let map = TangentMap::new(8, 8, vec![texel; 64]).unwrap();
        let coloured = map.clone().with_colour(vec![glam::Vec3::new(0.5, 0.25, 1.0); 64]).unwrap();
        let k = 3;
        for (m, colour) in [(&map, false), (&coloured, true)] {
            let bake = Bake::new(m, BakeOptions { k, ..BakeOptions::default() }).unwrap();
            let e = Export::new(&bake, &options(Layout::Full)).unwrap();
            let layers = e.manifest["layers"].as_array().unwrap();
            let base = LayerLayout { k: k as u32, covariance: true, colour: false }.count() as usize;
            assert_eq!(layers.len(), base + if colour { 1 + k } else { 0 });
            assert_eq!(e.manifest["bake"]["colour"], colour);
            assert_eq!(e.manifest["shader"]["overrides"]["COLOUR"], if colour { 1.0 } else { 0.0 });
            if colour {
                assert_eq!(layers[base]["channels"][0], "E[c r]");
                assert_eq!(layers[base + 1 + k - 1]["channels"][2], format!("E[c b 1_{}]", k - 1));
            }
            let c = Export::new(&bake, &options(Layout::Compact)).unwrap();
            assert_eq!(c.manifest["base"]["format"], if colour { "rgba32uint" } else { "rg32uint" });
            let file = &c.files.iter().find(|(n, _)| n == "fiberlod_base.ktx2").unwrap().1;
            let t = ktx2::read(file).unwrap();
            assert_eq!(t.format, if colour { ktx2::TexelFormat::Rgba32Uint } else { ktx2::TexelFormat::Rg32Uint });
            if colour {
                let texel: [u32; 4] = bytemuck::pod_read_unaligned(&t.levels[0][..16]);
                let rgb = fiberlod::bake::gpu_layout::unpack_colour([texel[2], texel[3]]);
                assert_eq!(rgb, [0.5, 0.25, 1.0]);
            }
        }
    }

    /// A 2² map has no level 2: the compact layout is refused with the
    /// layout check the GPU upload makes, and the flag that avoids it; the
    /// full layout exports it.
    #[test]
    fn a_map_too_small_for_the_compact_layout_is_refused() {
        let texel = Texel { t: glam::Vec3::X, c: 1.0 };
        let map = TangentMap::new(2, 2, vec![texel; 4]).unwrap();
        let bake = Bake::new(&map, BakeOptions { k: 1, ..BakeOptions::default() }).unwrap();
        let e = Export::new(&bake, &options(Layout::Compact)).err().expect("refused").to_string();
        assert!(e.contains("at least 4×4") && e.contains("2×2") && e.contains("--layout full"), "{e}");
        assert!(Export::new(&bake, &options(Layout::Full)).is_ok());
        let mut bad = options(Layout::Full);
        bad.taps = 3;
        assert!(Export::new(&bake, &bad).err().unwrap().to_string().contains("--taps 3"));
    }
}
