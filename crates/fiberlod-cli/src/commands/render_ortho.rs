//! `fiberlod render-ortho`: the plane-ortho scene with one method, scored against the exact reference.

use super::common::OrMsg;
use super::common::{err_opt, parse_angles, parse_pair, parse_size, prepare_output, MapSource, K_FLAG};
use anyhow::{bail, Result};
use clap::Args;
use fiberlod::bake::{file as bakefile, Bake, BakeOptions};
use fiberlod::filter::{self, Method};
use fiberlod::fs::Batch;
use fiberlod::ortho::{self, OrthoView};
use fiberlod::{reference, Preset};
use fiberlod_eval::metrics;
use fiberlod_scene::texture::load_map;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub source: MapSource,
    /// Method: reference, naive, toksvig, moments, vmf-paper, vmf (or vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu, vmf:near, vmf:hex7).
    #[arg(short, long, default_value = "vmf")]
    pub method: String,
    /// A standard light/view configuration: F1–F4 (front) or B1–B4 (back).
    #[arg(long, default_value = "B1", conflicts_with_all = ["wi", "wo"])]
    pub config: String,
    /// Light direction as θ,φ in degrees (θ from the normal; > 90 lights from behind). Needs --wo.
    #[arg(long, value_parser = parse_angles, requires = "wo")]
    pub wi: Option<(f32, f32)>,
    /// View direction as θ,φ in degrees. Needs --wi, except with --environment, which is the light.
    #[arg(long, value_parser = parse_angles)]
    pub wo: Option<(f32, f32)>,
    /// Level of detail: each pixel covers 2^LOD × 2^LOD texels (fractional allowed).
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub lod: f32,
    /// Image size in pixels, WxH or N.
    #[arg(long, default_value = "256", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Tiling offset in level-0 texels, x,y.
    #[arg(long, default_value = "0,0", value_parser = parse_pair, allow_hyphen_values = true)]
    pub offset: (f32, f32),
    /// Clusters K when baking on the fly.
    #[arg(short, long = "k", default_value_t = 16, allow_negative_numbers = true)]
    pub k: usize,
    /// Use this bake instead of baking MAP on the fly (its clusters must suit the method).
    #[arg(long)]
    pub bake: Option<PathBuf>,
    /// Material preset: demo, silk, cotton, polyester, fleece, gabardine.
    #[arg(long, default_value = "demo")]
    pub material: Preset,
    /// Light the plane with an environment instead of --config's or --wi's light: builtin:sky, builtin:studio, or an
    /// equirectangular .exr/.hdr (z up, row 0 the zenith; docs/MATH.md §11). The view stays --config's or --wo's;
    /// the method shades the environment as --env-lights lights, scored against a Monte Carlo reference of --spp
    /// directions.
    #[arg(long, value_name = "ENV")]
    pub environment: Option<String>,
    /// With --environment: its radiance scale.
    #[arg(long, default_value_t = 1.0, requires = "environment")]
    pub env_intensity: f32,
    /// With --environment: its turn about the up axis, degrees within ±360.
    #[arg(long, default_value_t = 0.0, requires = "environment", allow_negative_numbers = true)]
    pub env_rotate: f32,
    /// With --environment: the directional lights it is cut into for the filtered methods (1..=256; docs/MATH.md
    /// §11.3).
    #[arg(long, default_value_t = 16, requires = "environment")]
    pub env_lights: usize,
    /// With --environment: how the filtered methods take TT, the lobe that looks through the cloth: lookup (one
    /// value of the map blurred about −wo, times the footprint's mean colour; docs/MATH.md §11.5) or lights (the cut's
    /// lights, like R and D; §11.4 shows what that loses).
    #[arg(long, default_value = "lookup", value_parser = ["lookup", "lights"], requires = "environment")]
    pub env_tt: String,
    /// With --environment: directions of the Monte Carlo reference (2..=65536).
    #[arg(long, default_value_t = 256, requires = "environment")]
    pub spp: u32,
    /// With --environment: the seed of the reference's directions; recorded in its output line.
    #[arg(long, default_value_t = 1, requires = "environment")]
    pub seed: u64,
    /// Output linear EXR; a tonemapped PNG is written beside it.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
}

pub fn run(a: RenderArgs) -> Result<()> {
    if a.output.extension().is_none_or(|e| !e.eq_ignore_ascii_case("exr")) {
        bail!("{}: the output must be an .exr file (a .png is written beside it)", a.output.display());
    }
    prepare_output(&a.output)?;
    let map = load_map(&a.source.map).msg()?;
    map.require_pow2_square(Path::new(&a.source.map))?;
    let (wi, wo, label) = match (a.wi, a.wo) {
        (Some(i), Some(o)) => {
            (fiberlod::bsdf::dir_from_deg(i.0, i.1), fiberlod::bsdf::dir_from_deg(o.0, o.1), "explicit".into())
        }
        (None, Some(o)) if a.environment.is_some() => {
            (glam::Vec3::Z, fiberlod::bsdf::dir_from_deg(o.0, o.1), format!("wo {},{}", o.0, o.1))
        }
        (None, Some(_)) => bail!("--wo needs --wi (the light's direction), or --environment"),
        _ => {
            let c = ortho::config(&a.config).map_err(err_opt(&[("config", "--config")]))?;
            (c.wi(), c.wo(), c.id.to_string())
        }
    };
    // Beyond a million texels an f32 offset has no fractional part left and
    // the box sums lose their digits; the tiling is periodic anyway.
    if [a.offset.0, a.offset.1].iter().any(|o| o.abs() > 1e6) {
        bail!("--offset {},{}: each offset must be within ±1e6 texels (the map tiles)", a.offset.0, a.offset.1);
    }
    let view = OrthoView { width: a.size.0, height: a.size.1, lod: a.lod, offset: a.offset };
    let max_lod = map.width().trailing_zeros() as f32;
    if a.lod.is_nan() || a.lod < 0.0 || a.lod > max_lod {
        bail!("--lod {}: outside this map's pyramid range 0..={max_lod}", a.lod);
    }
    let params = a.material.params();
    // The method, and the bake it samples, are checked before the (slower)
    // reference render.
    let filtered = if a.method == "reference" {
        None
    } else {
        let f = filter::by_name(&a.method, params).map_err(err_opt(&[("method", "--method")]))?;
        let bake = match &a.bake {
            Some(path) => {
                let b = bakefile::load(path)?;
                if b.levels[0].width != map.width() {
                    bail!("{}: bake is {}² but the map is {}²", path.display(), b.levels[0].width, map.width());
                }
                if b.has_colour() != map.colour().is_some() {
                    let (has, map_has) = if b.has_colour() { ("has", "has none") } else { ("has no", "has one") };
                    bail!("{}: the bake {has} yarn colour but the map {map_has}; bake the map again", path.display());
                }
                b
            }
            None => {
                let opts = a
                    .method
                    .parse::<Method>()
                    .map_or(BakeOptions { k: a.k, ..BakeOptions::default() }, |m| m.bake_options(a.k, 1));
                Bake::new(&map, opts).map_err(err_opt(K_FLAG))?
            }
        };
        Some((f, bake))
    };
    if let Some(source) = &a.environment {
        return run_environment(&a, source, &map, &params, &view, wo, &label, filtered);
    }
    let refimg = reference::render(&map, &params, &view, wi, wo);
    let exposure = metrics::exposure_for(&refimg);
    let img = match filtered {
        None => refimg.clone(),
        Some((f, bake)) => ortho::render(&bake, f.as_ref(), &view, wi, wo)?,
    };
    // The EXR and its PNG, both or neither.
    let png = a.output.with_extension("png");
    let mut out = Batch::new();
    out.stage(&a.output, &img.encode_exr(&a.output)?)?;
    out.stage(&png, &img.encode_png(&png, exposure)?)?;
    out.commit()?;
    let rel = metrics::rel_mse(&img, &refimg)?;
    let flip = metrics::flip(&img, &refimg, exposure, metrics::DEFAULT_PPD)?;
    fiberlod_eval::outln!(
        "{} at LoD {} ({label}): wrote {} and {}; against the exact reference: relative MSE {rel:.3e}, mean ꟻLIP {:.4}",
        a.method,
        a.lod,
        a.output.display(),
        png.display(),
        flip.mean
    );
    Ok(())
}

/// `--environment`: the Monte Carlo reference, and the method under the
/// environment's light cut scored against it, with the reference's noise
/// floor and the cut's own error (the exact reference under the cut).
#[allow(clippy::too_many_arguments)]
fn run_environment(
    a: &RenderArgs,
    source: &str,
    map: &fiberlod::TangentMap,
    params: &fiberlod::Params,
    view: &OrthoView,
    wo: glam::Vec3,
    label: &str,
    filtered: Option<(Box<dyn fiberlod::Filter>, Bake)>,
) -> Result<()> {
    use fiberlod::environment::{self as env, Environment};
    if !(2..=1 << 16).contains(&a.spp) {
        bail!("--spp {}: use 2..=65536 directions (the standard error needs two)", a.spp);
    }
    let environment = Environment::from_source(source)
        .and_then(|e| e.scaled(a.env_intensity))
        .and_then(|e| e.rotated(a.env_rotate))
        .map_err(|e| anyhow::anyhow!("--environment: {e}"))?;
    let cut = env::cut(&environment, a.env_lights).map_err(|e| anyhow::anyhow!("--env-lights: {e}"))?;
    let lights: Vec<(glam::Vec3, glam::Vec3)> = cut.iter().map(|l| (l.direction, l.irradiance)).collect();
    let bar = fiberlod_eval::output::progress(u64::from(a.spp), "directions");
    let directions = env::reference::Directions { count: a.spp, seed: a.seed };
    let mc = env::reference::render(map, params, view, wo, &environment, directions, |done, _| {
        bar.set_position(u64::from(done))
    })?;
    bar.finish_and_clear();
    // The exact reference under the cut: what the cut alone costs.
    let mut cut_exact = fiberlod::Image::new(view.width, view.height);
    for (wi, e) in &lights {
        let one = reference::render(map, params, view, *wi, wo);
        cut_exact.data.iter_mut().zip(&one.data).for_each(|(c, v)| *c += *v * *e);
    }
    let lookup = a.env_tt == "lookup";
    let img = match &filtered {
        None => mc.mean.clone(),
        Some((_, bake)) if lookup => {
            // TT from the lookup: the lights shade R and D only.
            let no_tt = fiberlod::Params { a_tt: glam::Vec3::ZERO, ..*params };
            let f = filter::by_name(&a.method, no_tt).map_err(err_opt(&[("method", "--method")]))?;
            let shading = env::shade::EnvShading::new(&environment, &cut, wo, params.a_tt);
            env::shade::render_ortho(bake, f.as_ref(), view, view.lod, &shading, wo)?
        }
        Some((f, bake)) => ortho::render_lights_at_lod(bake, f.as_ref(), view, view.lod, &lights, wo)?,
    };
    let exposure = metrics::exposure_for(&mc.mean);
    let png = a.output.with_extension("png");
    let se_path = super::common::sibling(&a.output, "stderr.exr");
    let mut out = Batch::new();
    out.stage(&a.output, &img.encode_exr(&a.output)?)?;
    out.stage(&png, &img.encode_png(&png, exposure)?)?;
    if filtered.is_none() {
        out.stage(&se_path, &mc.stderr.encode_exr(&se_path)?)?;
    }
    out.commit()?;
    let floor = mc.noise_floor();
    let name = environment.name();
    if filtered.is_none() {
        fiberlod_eval::outln!(
            "Monte Carlo reference under {name} at LoD {} (view {label}): {} directions, seed {}; wrote {}, {} and \
its per-pixel standard error {}; noise floor (relative MSE an exact image would score) {floor:.2e}",
            a.lod,
            mc.samples,
            mc.seed,
            a.output.display(),
            png.display(),
            se_path.display()
        );
        return Ok(());
    }
    let rel = metrics::rel_mse(&img, &mc.mean)?;
    let cut_rel = metrics::rel_mse(&cut_exact, &mc.mean)?;
    fiberlod_eval::outln!(
        "{} under {name} as {} lights{} at LoD {} (view {label}): wrote {} and {}; against the Monte Carlo reference \
({} directions, seed {}, noise floor {floor:.2e}): relative MSE {rel:.3e}; the exact reference under the same \
lights: {cut_rel:.3e}",
        a.method,
        lights.len(),
        if lookup { " for R and D, TT from the blurred map at -wo" } else { "" },
        a.lod,
        a.output.display(),
        png.display(),
        mc.samples,
        mc.seed
    );
    Ok(())
}
