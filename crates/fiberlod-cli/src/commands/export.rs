//! `fiberlod export`: a bake, its manifest and the shading library in five
//! languages, as a folder an engine loads (`fiberlod_wgpu::export`,
//! docs/ENGINES.md).

use super::common::{err_opt, OrMsg, K_FLAG};
use anyhow::{bail, Result};
use clap::Args;
use fiberlod::bake::{file as bakefile, Bake, BakeOptions, ClusterMode};
use fiberlod::bsdf::Preset;
use fiberlod::Method;
use fiberlod_scene::scene_file::{anisotropy_flag, one_of, RenderSpec, SceneFile};
use fiberlod_scene::texture::{load_map, SceneTexture};
use fiberlod_wgpu::bake_texture::{Layout, Storage};
use fiberlod_wgpu::export::{Export, ExportOptions};
use fiberlod_wgpu::tier::Tier;
use std::path::{Path, PathBuf};

pub const EXPORT_ABOUT: &str = "\
Export a bake for an engine: DIR/fiberlod.ktx2 (KTX 2.0, the 2D array with its mip chain, in the storage \
format the renderer uploads; fiberlod_base.ktx2 too in the compact layout), DIR/manifest.json (layers, \
channels, uniforms, sampler, bindings, entry point), DIR/shaders/fiberlod.{wgsl,glsl,hlsl,metal,spv} \
(fiberlod_shade for one light and fiberlod_shade_lights for up to 16 directional, point and spot lights \
from one read of the footprint, generated with naga from the WGSL the renderer runs) and DIR/README.md.

The input is a tangent map (.png/.exr or builtin:NAME, baked here with -k, --clusters, --seed), a bake \
(.flbake, exported as baked) or a scene file (.toml, or a viewer screenshot's .json: its texture, K, \
material, method and render settings, so the export renders what `fiberlod render` renders). Flags override \
a scene's values.

With --web DIR it also writes the standalone WebGPU page (examples/webgpu: plain JavaScript, no build step) \
into DIR, the export into DIR/export and the demo scenes (plane-persp, dress) into DIR/scenes; serve it with \
`python3 -m http.server -d DIR` and open http://localhost:8000 in a browser with WebGPU.

Examples: fiberlod export builtin:knit -o knit-export
          fiberlod export scenes/dress.toml --web site && python3 -m http.server -d site";

#[derive(Args)]
pub struct ExportArgs {
    /// A tangent map (.png/.exr, builtin:knit|plain|twill|satin), a bake (.flbake) or a scene file (.toml/.json).
    #[arg(value_name = "MAP_OR_BAKE")]
    pub input: String,
    /// The folder to write (created; an earlier output of fiberlod there is replaced while every file in it is
    /// one fiberlod wrote, listed unchanged in its fiberlod-files.txt; any other non-empty folder is refused).
    #[arg(short, long, value_name = "DIR", required_unless_present = "web")]
    pub output: Option<PathBuf>,
    /// Also write the standalone WebGPU page into DIR, with this export in DIR/export and the demo scenes in
    /// DIR/scenes: `python3 -m http.server -d DIR` then serves it (open it in a browser with WebGPU).
    #[arg(long, value_name = "DIR")]
    pub web: Option<PathBuf>,
    /// A tier of the budget ladder: vmf (K = 16, compact), desktop (K = 16, full layout: fewer registers) or
    /// mobile (K = 4, full layout: at most 12 layers per pixel); sets the method, K and layout (`fiberlod tiers`
    /// measures each).
    #[arg(long, conflicts_with_all = ["method", "k", "layout"])]
    pub tier: Option<Tier>,
    /// Clusters K (1..=64) when baking a map [default: 16, or the scene's texture.k].
    #[arg(short, long = "k", allow_negative_numbers = true)]
    pub k: Option<usize>,
    /// Cluster directions when baking a map: adaptive or fixed [default: the method's].
    #[arg(long)]
    pub clusters: Option<ClusterMode>,
    /// Seed of the k-means initialisation when baking a map file [default: 1; a scene's map is baked as
    /// `fiberlod render` bakes it, with seed 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Material preset written into the uniforms [default: demo, or the scene's].
    #[arg(long)]
    pub material: Option<Preset>,
    /// The method compiled into the GLSL, HLSL, MSL and SPIR-V (the WGSL's default) [default: vmf, or the scene's].
    #[arg(short, long)]
    pub method: Option<Method>,
    /// Layout of the statistics: compact (levels from 2 plus a packed level 0, a twelfth of vmf's memory) or full
    /// [default: what `fiberlod render` uploads for the method].
    #[arg(long)]
    pub layout: Option<Layout>,
    /// Storage of the statistics: f16 (rgba16float) or f32 (rgba32float, needs float32-filterable).
    #[arg(long, default_value = "f16")]
    pub storage: Storage,
    /// Footprint taps, 1 or 4 [default: 1, or the scene's render.taps].
    #[arg(long)]
    pub taps: Option<u32>,
    /// The most anisotropic pieces, 1..=16 [default: 1, or the scene's].
    #[arg(long)]
    pub anisotropy: Option<u16>,
    /// Frame-aware filtering (true/false) [default: true, or the scene's].
    #[arg(long, action = clap::ArgAction::Set)]
    pub frame_aware: Option<bool>,
    /// vmf's swing nodes (true/false) [default: false, or the scene's].
    #[arg(long, action = clap::ArgAction::Set)]
    pub swing_nodes: Option<bool>,
}

fn extension(s: &str) -> String {
    Path::new(s).extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

pub fn run(mut a: ExportArgs) -> Result<()> {
    // A tier sets the method and layout, and the K of a map baked here; a
    // bake's own K is checked against it below.
    if let Some(t) = a.tier {
        a.method = Some(t.method());
        a.layout = Some(t.layout());
    }
    let k = a.k.or(a.tier.map(Tier::k));
    // The output folders are checked before any work: each may be replaced
    // only if every file in it is fiberlod's, and they must not nest.
    for dir in a.output.iter().chain(&a.web) {
        fiberlod::fs::check_replaceable(dir)?;
    }
    if let (Some(o), Some(w)) = (&a.output, &a.web) {
        let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        let (o, w) = (abs(o), abs(w));
        if o.starts_with(&w) || w.starts_with(&o) {
            bail!(
                "-o {} and --web {}: one folder lies inside the other; give two separate folders",
                o.display(),
                w.display()
            );
        }
    }
    let ext = extension(&a.input);
    let scene = match ext.as_str() {
        "toml" | "json" => Some(SceneFile::load(Path::new(&a.input)).msg()?),
        _ => None,
    };
    let render = scene.as_ref().map(|s| s.render.clone()).unwrap_or_default();
    let method = match (a.method, &scene) {
        (Some(m), _) => m,
        (None, Some(s)) if s.render.method == fiberlod::filter::SEPARATE => bail!(
            "{}: render.method: {} is not exported yet (the library would need SEPARATE = 1); pass --method vmf",
            a.input,
            fiberlod::filter::SEPARATE
        ),
        (None, Some(s)) => {
            s.render.method.parse::<Method>().map_err(|e| format!("{}: render.method: {e}", a.input)).msg()?
        }
        (None, None) => Method::Vmf,
    };
    let taps = one_of("--taps", a.taps.unwrap_or(render.taps), &RenderSpec::TAPS).msg()?;
    let anisotropy = match a.anisotropy {
        Some(n) => anisotropy_flag(n).msg()?,
        None => render.anisotropy,
    };
    let (material_name, material) = match (a.material, &scene) {
        (Some(p), _) => (p.name().to_string(), p.params()),
        (None, Some(s)) => (format!("{} (from {})", s.material.preset.name(), a.input), s.params()),
        (None, None) => (Preset::Demo.name().to_string(), Preset::Demo.params()),
    };
    let bake_map = |map: &fiberlod::TangentMap, source: &str, k: usize| -> Result<Bake> {
        map.require_pow2_square(Path::new(source))?;
        let mut opts: BakeOptions = method.bake_options(k, a.seed.unwrap_or(1));
        if let Some(c) = a.clusters {
            opts.mode = c;
        }
        opts.validate().map_err(err_opt(K_FLAG))?;
        Ok(Bake::new(map, opts)?)
    };
    let bake: Bake = match (&scene, ext.as_str()) {
        (Some(s), _) => {
            let mut texture = s.texture.clone();
            if let Some(k) = k {
                texture.k = k;
            }
            if let Some(c) = a.clusters {
                texture.clusters = Some(c);
            }
            if a.seed.is_some() {
                bail!("--seed applies when baking a map file; {} is a scene, whose map is baked as `fiberlod render` bakes it", a.input);
            }
            match SceneTexture::load(Path::new(&a.input), s).msg()? {
                // As `fiberlod render` bakes it: K, the method's options and
                // the scene's cluster mode (`SceneTexture::bake_for`).
                map @ (SceneTexture::Map(_) | SceneTexture::Materials(_)) => {
                    method.bake_options(texture.k, 1).validate().map_err(err_opt(K_FLAG))?;
                    map.bake_for(method, &texture).msg()?.into_owned()
                }
                SceneTexture::Bake(b) => {
                    if a.k.is_some() || a.clusters.is_some() {
                        bail!(
                            "-k and --clusters apply when baking a map; {} names a bake file, exported as baked",
                            a.input
                        );
                    }
                    *b
                }
            }
        }
        (None, "flbake") => {
            if a.k.is_some() || a.clusters.is_some() || a.seed.is_some() {
                bail!("-k, --clusters and --seed apply when baking a map; {} is a bake, exported as baked", a.input);
            }
            bakefile::load(Path::new(&a.input))?
        }
        (None, _) => {
            let map = load_map(&a.input).msg()?;
            bake_map(&map, &a.input, k.unwrap_or(16))?
        }
    };
    if let Some(t) = a.tier.filter(|t| bake.k() != t.k()) {
        bail!(
            "--tier {t} needs K = {}; {} holds a bake of K = {}: export it without --tier, or bake its map with -k {}",
            t.k(),
            a.input,
            bake.k(),
            t.k()
        );
    }
    let opts = ExportOptions {
        method,
        layout: a.layout.unwrap_or_else(|| Layout::default_for(method, &bake)),
        storage: a.storage,
        material,
        material_name,
        frame_aware: a.frame_aware.unwrap_or(render.frame_aware),
        swing_nodes: a.swing_nodes.unwrap_or(render.swing_nodes),
        taps,
        anisotropy: anisotropy as u32,
        source: a.input.clone(),
    };
    let export = Export::new(&bake, &opts)?;
    if let Some(dir) = &a.output {
        export.write(dir)?;
    }
    if let Some(dir) = &a.web {
        export.write_web(dir)?;
    }
    let wrote: Vec<String> = a.output.iter().chain(&a.web).map(|d| d.display().to_string()).collect();
    let bytes: usize = export.files.iter().map(|(_, b)| b.len()).sum();
    let tex = &export.manifest["texture"];
    fiberlod_eval::outln!(
        "exported {}{} (K = {}, {} layout, {}, {} layers × {} levels of {}², method {}) → {} ({} files, {:.1} MB)",
        a.input,
        a.tier.map(|t| format!(" at tier {t}")).unwrap_or_default(),
        bake.k(),
        opts.layout,
        opts.storage,
        tex["layers"],
        tex["levels"],
        tex["width"],
        method.name(),
        wrote.join(" and "),
        export.files.len(),
        bytes as f64 / 1e6
    );
    Ok(())
}
