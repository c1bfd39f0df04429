//! `fiberlod render`: a scene file (mesh, camera, lights, material, map) rendered on the GPU.

use super::common::{parse_size, prepare_output, sibling, OrMsg};
use anyhow::{bail, Result};
use clap::Args;
use fiberlod::fs::Batch;
use fiberlod::Method;
use fiberlod_eval::metrics;
use fiberlod_eval::output::progress;
use fiberlod_scene::scene_file::{anisotropy_flag, one_of, RenderSpec, SceneFile, Texture};
use fiberlod_scene::texture::{SceneTexture, MATERIALS};
use fiberlod_wgpu::bake_texture::{GpuBake, Layout};
use fiberlod_wgpu::passes::mesh::{Frame, Kernel, MeshRenderer, Part, Shading};
use fiberlod_wgpu::Gpu;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct SceneRenderArgs {
    /// Scene file (TOML), e.g. scenes/dress.toml.
    pub scene: PathBuf,
    /// Method: reference (supersampled), naive, toksvig, moments, vmf-paper, vmf, or separate (vmf with the
    /// footprint's mean yarn colour, docs/MATH.md §6.1) [default: the scene's].
    #[arg(short, long)]
    pub method: Option<String>,
    /// Samples per pixel for the supersampled reference (stratified, jittered).
    #[arg(long, default_value_t = 1024)]
    pub spp: u32,
    /// Seed of the reference's jitter; recorded in its output line.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The reference's kernel: pixel (each pixel's box on screen, what a camera sees) or mip (the trilinear
    /// lookup's kernel at each pixel's footprint, what the filters estimate).
    #[arg(long, default_value = "pixel")]
    pub kernel: fiberlod_wgpu::passes::mesh::Kernel,
    /// Image size WxH [default: the scene's].
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Geometry samples per pixel, 1 or 4 (4× MSAA; the pixel reference jitters instead) [default: the scene's
    /// render.msaa].
    #[arg(long)]
    pub msaa: Option<u32>,
    /// Shading points per pixel along each axis, 1..=4 (the frame is drawn at N times its size and box-averaged;
    /// N² times the cost; the pixel reference jitters instead) [default: the scene's render.ssaa].
    #[arg(long)]
    pub ssaa: Option<u32>,
    /// Anisotropic filtering: up to N pieces along each pixel's footprint, 1..=16, each taking render.taps
    /// lookups (1: off; the mip reference takes the same lookups) [default: the scene's render.anisotropy].
    #[arg(long)]
    pub anisotropy: Option<u16>,
    /// Footprint taps per pixel, or per anisotropic piece: 1, or 4 (2×2 quarters, each filtered at its own
    /// finer LoD; four times the cost) [default: the scene's render.taps].
    #[arg(long)]
    pub taps: Option<u32>,
    /// Frame-aware filtering, true or false: the shading frame's turn across each pixel folded into the method's
    /// statistics (docs/MATH.md §10) [default: the scene's render.frame_aware, true unless it says otherwise].
    #[arg(long, action = clap::ArgAction::Set)]
    pub frame_aware: Option<bool>,
    /// vmf's seven lobe-conditioned nodes near the fibre azimuth's swing, true or false (docs/MATH.md §5.6): better
    /// at grazing back light, about +65 % on vmf's lavapipe frame [default: the scene's render.swing_nodes, false
    /// unless it says otherwise].
    #[arg(long, action = clap::ArgAction::Set)]
    pub swing_nodes: Option<bool>,
    /// Tangent map instead of the scene's texture.map (or texture.bake), relative to the working directory: a
    /// .png/.exr file with its yarn colour from <stem>.colour.png beside it, a .wif draft, builtin:NAME (knit,
    /// plain, twill, satin, shot-silk, tartan), or `materials`: each primitive of a glTF mesh with its own
    /// material's KHR_materials_anisotropy and base colour.
    #[arg(long, value_name = "MAP")]
    pub map: Option<String>,
    /// Map tiles across the mesh's UV range: its UVs are multiplied by N, a positive number [default: the scene's
    /// texture.tiles].
    #[arg(long, value_name = "N")]
    pub tiles: Option<f32>,
    /// Turn the map on the surface by DEG degrees, within ±360 (the wale or warp direction): the UVs are turned
    /// before the shading frames are built, so the fibres turn with the pattern; positive turns the map's +u from
    /// dP/du towards dP/dv [default: the scene's texture.rotation_deg, 0 unless it says otherwise].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub rotate: Option<f32>,
    /// Texture layout of the bake on the GPU: compact (levels 0-1 read from level 0's tangents and cluster ids, a
    /// twelfth of the memory; docs/MATH.md §4.5) or full (every MIP level of every statistic) [default: compact for
    /// vmf-paper and vmf, full for the baselines and for maps under 4×4].
    #[arg(long)]
    pub layout: Option<fiberlod_wgpu::bake_texture::Layout>,
    /// Texture storage of the bake on the GPU: f16 (rgba16float) or f32 (rgba32float, twice the memory, needs
    /// FLOAT32_FILTERABLE; vmf's node floor is then 0, docs/MATH.md §5.4).
    #[arg(long, default_value = "f16")]
    pub storage: fiberlod_wgpu::bake_texture::Storage,
    /// The PNG's exposure (linear scale before the sRGB encoding) [default: from the image, as docs/MATH.md §8
    /// says; a `fiberlod view` sidecar's `reproduce` line gives the view's].
    #[arg(long)]
    pub exposure: Option<f32>,
    /// Output linear EXR; a tonemapped PNG is written beside it.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
}

pub fn run(a: SceneRenderArgs) -> Result<()> {
    let mut scene = SceneFile::load(&a.scene).msg()?;
    if let Some(m) = a.msaa {
        scene.render.msaa = one_of("--msaa", m, &RenderSpec::MSAA).msg()?;
    }
    if let Some(n) = a.anisotropy {
        scene.render.anisotropy = anisotropy_flag(n).msg()?;
    }
    if let Some(t) = a.taps {
        scene.render.taps = one_of("--taps", t, &RenderSpec::TAPS).msg()?;
    }
    if let Some(s) = a.ssaa {
        scene.render.ssaa = one_of("--ssaa", s, &RenderSpec::SSAA).msg()?;
    }
    if let Some(f) = a.frame_aware {
        scene.render.frame_aware = f;
    }
    if let Some(s) = a.swing_nodes {
        scene.render.swing_nodes = s;
    }
    if let Some(m) = &a.map {
        let p = Path::new(m);
        let bare = p.extension().is_none() && p.components().count() == 1;
        scene.texture.map = Some(match () {
            _ if m == MATERIALS || m.starts_with("builtin:") || p.is_absolute() => m.clone(),
            _ if bare => format!("builtin:{m}"),
            _ => std::env::current_dir()?.join(p).to_string_lossy().into_owned(),
        });
        scene.texture.bake = None;
    }
    if let Some(t) = a.tiles {
        scene.texture.tiles = Texture::check_tiles("--tiles", t).msg()?;
    }
    if let Some(d) = a.rotate {
        scene.texture.rotation_deg = Texture::check_rotation("--rotate", d).msg()?;
    }
    let name = a.method.clone().unwrap_or_else(|| scene.render.method.clone());
    let shading = match name.as_str() {
        "reference" => None,
        m => Some(Shading::by_name(m).map_err(|e| format!("--method: {e}, or reference")).msg()?),
    };
    let method = shading.map(|s| s.method);
    if a.spp < 2 || a.spp > 1 << 16 {
        bail!("--spp {}: use 2..=65536 samples per pixel (the standard error needs two)", a.spp);
    }
    let (w, h) = a.size.unwrap_or((scene.render.size[0], scene.render.size[1]));
    // The pixel reference jitters over the box instead of drawing finer.
    let ssaa = if method.is_none() && a.kernel == Kernel::Pixel { 1 } else { scene.render.ssaa };
    RenderSpec::check_size((w, h), ssaa).map_err(|e| format!("--{e}")).msg()?;
    if a.output.extension().is_none_or(|e| !e.eq_ignore_ascii_case("exr")) {
        bail!("{}: the output must be an .exr file (a .png is written beside it)", a.output.display());
    }
    if let Some(e) = a.exposure {
        fiberlod::image::check_exposure(e).map_err(|err| format!("--exposure: {err}")).msg()?;
    }
    prepare_output(&a.output)?;
    // The reference reads only level 0 of a bake; any bake will do.
    let texture = SceneTexture::load(&a.scene, &scene).msg()?;
    let loaded = scene.mesh_loaded(1).map_err(|e| format!("{}: mesh: {e}", a.scene.display())).msg()?;
    let baked = texture
        .part_bakes(method.unwrap_or(Method::Vmf), &scene.texture, &loaded.parts)
        .map_err(|e| format!("{}: {e}", a.scene.display()))
        .msg()?;
    for w in loaded.skipped.iter().chain(&baked.skipped) {
        eprintln!("warning: {w}");
    }
    let mesh = loaded.mesh;
    let gpu = Gpu::new()?;
    fiberlod_eval::outln!("GPU: {gpu}");
    let gbakes = baked
        .bakes
        .iter()
        .map(|bake| {
            let layout = a.layout.unwrap_or_else(|| Layout::default_for(method.unwrap_or(Method::Vmf), bake));
            GpuBake::with_layout(&gpu, bake, a.storage, layout)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let parts: Vec<Part> =
        baked.parts.iter().map(|(indices, b)| Part { indices: indices.clone(), bake: &gbakes[*b] }).collect();
    if let SceneTexture::Materials(_) = &texture {
        fiberlod_eval::outln!(
            "{} primitive{} drawn, each with its material's map: {}",
            parts.len(),
            if parts.len() == 1 { "" } else { "s" },
            baked.labels.join(", ")
        );
    }
    let frame = Frame { parts: &parts, ..Frame::new(&scene, &mesh, &gbakes[0], (w, h)) };
    let t0 = std::time::Instant::now();
    let mut stderr = None;
    let img = match shading {
        Some(s) => MeshRenderer::new(&gpu).and_then(|r| r.render(&gpu, &frame, s))?,
        None => {
            let bar = progress(a.spp as u64, "samples");
            let r = MeshRenderer::reference(&gpu)?;
            let (mean, se) =
                r.supersample(&gpu, &frame, a.spp, a.seed, a.kernel, |done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
            let se_path = sibling(&a.output, "stderr.exr");
            stderr = Some((se_path, se));
            mean
        }
    };
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    // The PNG goes through the GPU's tonemapping pass (the twin of `Image::to_srgb8`).
    let png = a.output.with_extension("png");
    let exposure = a.exposure.unwrap_or_else(|| metrics::exposure_for(&img));
    let ldr = fiberlod_wgpu::passes::tonemap::Tonemapper::new(&gpu).and_then(|t| t.run(&gpu, &img, exposure))?;
    // The EXR, its PNG and the reference's standard error: all or none.
    let mut out = Batch::new();
    out.stage(&a.output, &img.encode_exr(&a.output)?)?;
    out.stage(&png, &fiberlod::image::encode_rgb8_png(&png, w, h, &ldr)?)?;
    if let Some((se_path, se)) = &stderr {
        out.stage(se_path, &se.encode_exr(se_path)?)?;
    }
    out.commit()?;
    if let Some((se_path, _)) = &stderr {
        fiberlod_eval::outln!(
            "reference: {} kernel, {} spp, seed {}; per-pixel standard error in {}",
            a.kernel,
            a.spp,
            a.seed,
            se_path.display()
        );
    }
    fiberlod_eval::outln!(
        "{name} on {} at {w}×{h}: wrote {} and {} ({ms:.0} ms including upload and readback)",
        a.scene.display(),
        a.output.display(),
        png.display()
    );
    Ok(())
}
