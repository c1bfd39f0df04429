//! One function per subcommand. Errors are returned as one-line messages
//! that name the file, field or texel at fault.

use crate::output::{self, create_dir, progress, write_file, Sheets};
use crate::{
    AblateArgs, BakeArgs, CheckLobesArgs, CompareArgs, DemoArgs, DiffArgs, InspectArgs, PatternArgs, RenderArgs,
    SceneRenderArgs, SweepArgs,
};
use fiberlod_core::bake::{file as bakefile, Bake, BakeOptions, ClusterMode};
use fiberlod_core::compare::{self, CompareSpec, Entry};
use fiberlod_core::filter::{self, Method};
use fiberlod_core::raster::Image;
use fiberlod_core::scene::{self, OrthoView};
use fiberlod_core::tangent_map::{generate, Pattern, PatternParams, TangentMap};
use fiberlod_core::{lobes, metrics, reference};
use std::path::{Path, PathBuf};

type Res = Result<(), String>;

fn err(e: fiberlod_core::Error) -> String {
    e.to_string()
}

/// Like [`err`], but a core parameter error is named by the command-line
/// option that sets it (`flags` maps core names to options), e.g.
/// `k: K = 0 …` becomes `-k: K = 0 …`.
fn err_opt(flags: &'static [(&'static str, &'static str)]) -> impl Fn(fiberlod_core::Error) -> String {
    move |e| match e {
        fiberlod_core::Error::Param { name, msg } => match flags.iter().find(|(n, _)| *n == name) {
            Some((_, flag)) => format!("{flag}: {msg}"),
            None => format!("{name}: {msg}"),
        },
        other => other.to_string(),
    }
}

const K_FLAG: &[(&str, &str)] = &[("k", "-k")];
const PATTERN_FLAGS: &[(&str, &str)] = &[
    ("resolution", "--resolution"),
    ("repeats", "--repeats"),
    ("yarn_width", "--yarn-width"),
    ("ply_twist_deg", "--twist"),
    ("dip_deg", "--dip"),
];
const SWEEP_FLAGS: &[(&str, &str)] = &[("config", "--configs"), ("size", "--size"), ("k", "-k")];

/// Length errors up to this come from quantisation alone (8-bit PNG gives
/// `| |t| − 1 | ≲ 0.014`, 16-bit ≲ 6e-5), so renormalising them is not
/// worth a warning.
const QUANTISATION_LENGTH_ERROR: f32 = 0.015;

/// Loads `builtin:<pattern>` or a .png/.exr file, warning about tangents
/// that were renormalised by more than quantisation explains.
pub fn load_map(source: &str) -> Result<TangentMap, String> {
    if let Some(name) = source.strip_prefix("builtin:") {
        let p: Pattern = name.parse().map_err(|e| format!("{source}: {e}"))?;
        return generate(p, &PatternParams::default_for(p)).map_err(err);
    }
    let path = Path::new(source);
    let (map, report) = TangentMap::load_with_report(path).map_err(err)?;
    if report.renormalised > 0 && report.max_length_error > QUANTISATION_LENGTH_ERROR {
        eprintln!(
            "warning: {source}: renormalised {} tangents (largest length error {:.4})",
            report.renormalised, report.max_length_error
        );
    }
    Ok(map)
}

/// Where a scene's statistics come from: its tangent map, baked for each
/// method, or its `.flbake` file, which every method shades as baked.
pub enum SceneTexture {
    Map(TangentMap),
    Bake(Box<Bake>),
}

impl SceneTexture {
    /// Loads `scene.texture`; errors name the scene file and the field.
    pub fn load(scene_path: &Path, scene: &fiberlod_gpu::scene_file::SceneFile) -> Result<SceneTexture, String> {
        let at = |field: &str, e: String| format!("{}: {field}: {e}", scene_path.display());
        match (&scene.texture.map, &scene.texture.bake) {
            (_, Some(b)) => {
                let path = scene.resolve(b);
                let bake = bakefile::load(&path).map_err(|e| at("texture.bake", e.to_string()))?;
                Ok(SceneTexture::Bake(Box::new(bake)))
            }
            (Some(m), None) => {
                let source = scene.resolve(m);
                let source = source.to_string_lossy();
                let map = load_map(&source).map_err(|e| at("texture.map", e))?;
                map.require_pow2_square(Path::new(source.as_ref())).map_err(|e| at("texture.map", e.to_string()))?;
                Ok(SceneTexture::Map(map))
            }
            (None, None) => Err(at("texture", "give texture.map or texture.bake".into())),
        }
    }

    /// The bake `method` shades: the map baked with the method's options at
    /// K = `k`, or the file's bake (borrowed, not copied).
    pub fn bake_for(&self, method: Method, k: usize) -> Result<std::borrow::Cow<'_, Bake>, String> {
        match self {
            SceneTexture::Bake(b) => Ok(std::borrow::Cow::Borrowed(b)),
            SceneTexture::Map(map) => {
                let e = Entry::method(method, k);
                Bake::new(map, BakeOptions { k: e.k, mode: e.clusters, covariance: e.covariance, seed: 1 })
                    .map(std::borrow::Cow::Owned)
                    .map_err(|e| format!("texture: {e}"))
            }
        }
    }
}

pub fn pattern(a: PatternArgs) -> Res {
    let mut p = PatternParams::default_for(a.pattern);
    p.resolution = a.resolution;
    p.seed = a.seed;
    if let Some(v) = a.repeats {
        p.repeats = v;
    }
    if let Some(v) = a.yarn_width {
        p.yarn_width = v;
    }
    if let Some(v) = a.twist {
        p.ply_twist_deg = v;
    }
    if let Some(v) = a.dip {
        p.dip_deg = v;
    }
    let map = generate(a.pattern, &p).map_err(err_opt(PATTERN_FLAGS))?;
    map.save(&a.output).map_err(err)?;
    let preview = a.preview.unwrap_or_else(|| sibling(&a.output, "preview.png"));
    map.save_preview(&preview).map_err(err)?;
    println!(
        "wrote {} ({}×{}, coverage {:.3}) and preview {}",
        a.output.display(),
        map.width(),
        map.height(),
        map.coverage_mean(),
        preview.display()
    );
    Ok(())
}

/// `dir/stem.<ext>` beside `path`.
fn sibling(path: &Path, ext: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{stem}.{ext}"))
}

pub fn bake(a: BakeArgs) -> Res {
    let map = load_map(&a.source.map)?;
    let opts = BakeOptions { k: a.k, mode: a.clusters, covariance: !a.no_covariance, seed: a.seed };
    opts.validate().map_err(err_opt(K_FLAG))?;
    map.require_pow2_square(Path::new(&a.source.map)).map_err(err)?;
    let t0 = std::time::Instant::now();
    let b = Bake::new(&map, opts).map_err(err)?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    bakefile::save(&b, &a.output).map_err(err)?;
    println!(
        "baked {} ({}×{}, K = {}, {} clusters, covariance {}) in {ms:.1} ms → {}",
        a.source.map,
        map.width(),
        map.height(),
        b.k(),
        b.options.mode.name(),
        if b.has_covariance() { "yes" } else { "no" },
        a.output.display()
    );
    Ok(())
}

/// `fiberlod diff`: the metrics of MATH.md §8 between two linear EXRs, the
/// exposure for ꟻLIP taken from the reference as everywhere else. ꟻLIP is
/// given over the whole image and over the lit pixels (what `eval` reports
/// for the mesh scenes, whose cloth covers only part of the frame).
pub fn diff(a: DiffArgs) -> Res {
    if !(a.ppd.is_finite() && a.ppd > 0.0) {
        return Err(format!("--ppd {}: must be a positive number of pixels per degree", a.ppd));
    }
    let test = Image::load_exr(&a.test).map_err(err)?;
    let refimg = Image::load_exr(&a.reference).map_err(err)?;
    if (test.width, test.height) != (refimg.width, refimg.height) {
        return Err(format!(
            "{} is {}×{} but the reference {} is {}×{}",
            a.test.display(),
            test.width,
            test.height,
            a.reference.display(),
            refimg.width,
            refimg.height
        ));
    }
    let mse = metrics::mse(&test, &refimg).map_err(err)?;
    let rel = metrics::rel_mse(&test, &refimg).map_err(err)?;
    let exposure = metrics::exposure_for(&refimg);
    let flip = metrics::flip(&test, &refimg, exposure, a.ppd).map_err(err)?;
    println!("test         {} ({}×{})", a.test.display(), test.width, test.height);
    println!("reference    {}", a.reference.display());
    println!("MSE          {mse:.4e}");
    println!("relative MSE {rel:.4e}  (MSE / mean(reference²))");
    println!("mean ꟻLIP    {:.4}  (LDR ꟻLIP at {} ppd, exposure {exposure:.3} from the reference)", flip.mean, a.ppd);
    let lit = metrics::covered(&test, &refimg);
    let share = lit.iter().filter(|&&k| k).count() as f64 / lit.len() as f64;
    println!(
        "  lit pixels {:.4}  (over the {:.1} % of pixels where either image has light)",
        flip.mean_over(&lit),
        100.0 * share
    );
    if let Some(map) = &a.map {
        flip.save_error_map_png(map).map_err(err)?;
        println!("wrote the ꟻLIP error map to {}", map.display());
    }
    Ok(())
}

pub fn inspect(a: InspectArgs) -> Res {
    let ext = a.file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "flbake" => inspect_bake(&a.file),
        "png" | "exr" => inspect_map(&a.file),
        "" => Err(format!(
            "{}: the file has no extension (expected a tangent map .png/.exr or a bake .flbake)",
            a.file.display()
        )),
        _ => Err(format!(
            "{}: unknown file type '.{ext}' (expected a tangent map .png/.exr or a bake .flbake)",
            a.file.display()
        )),
    }
}

fn inspect_map(path: &Path) -> Res {
    let (map, report) = TangentMap::load_with_report(path).map_err(err)?;
    let n = map.texels().len() as f32;
    let covered: Vec<_> = map.texels().iter().filter(|t| t.c > 0.0).collect();
    let out_of_plane = covered.iter().filter(|t| t.t.z.abs() > 0.2).count() as f32 / covered.len().max(1) as f32;
    let mean_z = covered.iter().map(|t| t.t.z.abs()).sum::<f32>() / covered.len().max(1) as f32;
    println!("tangent map {}", path.display());
    println!("  size            {}×{}", map.width(), map.height());
    let pow2 = map.width() == map.height() && map.width().is_power_of_two();
    println!("  bakeable        {}", if pow2 { "yes (square power of two)" } else { "no: not a square power of two" });
    println!(
        "  coverage        mean {:.4}, {:.1}% of texels have fiber",
        map.coverage_mean(),
        100.0 * covered.len() as f32 / n
    );
    println!(
        "  tangents        mean |z| {mean_z:.3}, {:.1}% tilted more than 11.5° out of plane",
        100.0 * out_of_plane
    );
    println!(
        "  renormalised    {} tangents (largest length error {:.4})",
        report.renormalised, report.max_length_error
    );
    Ok(())
}

fn inspect_bake(path: &Path) -> Res {
    let b = bakefile::load(path).map_err(err)?;
    let top = b.levels.last().expect("validated pyramid");
    println!("bake {} (format version {})", path.display(), bakefile::VERSION);
    println!("  size            {}×{}, {} levels", b.levels[0].width, b.levels[0].height, b.levels.len());
    println!("  clusters        K = {}, {} (seed {})", b.k(), b.options.mode.name(), b.options.seed);
    println!("  covariance      {}", if b.has_covariance() { "yes" } else { "no" });
    println!("  coverage        mean {:.4}", top.mean[0][3]);
    println!("  cluster  direction (x, y, z)          occupancy   mean |r̄| (κ)");
    let total = top.mean[0][3].max(1e-30);
    for (j, d) in b.dirs.iter().enumerate() {
        let cl = top.clusters[j];
        let occ = cl[3] / total;
        let (rlen, kappa) = if cl[3] > 0.0 {
            let r = glam::Vec3::new(cl[0], cl[1], cl[2]).length() / cl[3];
            (r, fiberlod_core::vmf::kappa_from_r(r))
        } else {
            (0.0, 0.0)
        };
        println!(
            "  {j:>7}  ({:>6.3}, {:>6.3}, {:>6.3})   {:>8.2}%   {rlen:.4} ({kappa:.1})",
            d.x,
            d.y,
            d.z,
            100.0 * occ
        );
    }
    Ok(())
}

pub fn render_ortho(a: RenderArgs) -> Res {
    if a.output.extension().is_none_or(|e| !e.eq_ignore_ascii_case("exr")) {
        return Err(format!("{}: the output must be an .exr file (a .png is written beside it)", a.output.display()));
    }
    let map = load_map(&a.source.map)?;
    map.require_pow2_square(Path::new(&a.source.map)).map_err(err)?;
    let (wi, wo, label) = match (a.wi, a.wo) {
        (Some(i), Some(o)) => (
            fiberlod_core::bcsdf::dir_from_deg(i.0, i.1),
            fiberlod_core::bcsdf::dir_from_deg(o.0, o.1),
            "explicit".into(),
        ),
        _ => {
            let c = scene::config(&a.config).map_err(err_opt(&[("config", "--config")]))?;
            (c.wi(), c.wo(), c.id.to_string())
        }
    };
    let view = OrthoView { width: a.size.0, height: a.size.1, lod: a.lod, offset: a.offset };
    let max_lod = map.width().trailing_zeros() as f32;
    if a.lod.is_nan() || a.lod < 0.0 || a.lod > max_lod {
        return Err(format!("--lod {}: outside this map's pyramid range 0..={max_lod}", a.lod));
    }
    let params = a.material.params();
    // The method, and the bake it samples, are checked before the (slower)
    // reference render.
    let filtered = if a.method == "reference" {
        None
    } else {
        let f = filter::by_name(&a.method, params).map_err(|e| format!("--method: {e}"))?;
        let bake = match &a.bake {
            Some(path) => {
                let b = bakefile::load(path).map_err(err)?;
                if b.levels[0].width != map.width() {
                    return Err(format!(
                        "{}: bake is {}² but the map is {}²",
                        path.display(),
                        b.levels[0].width,
                        map.width()
                    ));
                }
                b
            }
            None => {
                let entry = a.method.parse::<Method>().map(|m| Entry::method(m, a.k)).unwrap_or(Entry {
                    name: a.method.clone(),
                    filter: a.method.clone(),
                    k: a.k,
                    clusters: ClusterMode::Adaptive,
                    covariance: true,
                });
                Bake::new(&map, BakeOptions { k: entry.k, mode: entry.clusters, covariance: entry.covariance, seed: 1 })
                    .map_err(err_opt(K_FLAG))?
            }
        };
        Some((f, bake))
    };
    let refimg = reference::render(&map, &params, &view, wi, wo);
    let exposure = metrics::exposure_for(&refimg);
    let img = match filtered {
        None => refimg.clone(),
        Some((f, bake)) => scene::render(&bake, f.as_ref(), &view, wi, wo).map_err(err)?,
    };
    img.save_exr(&a.output).map_err(err)?;
    let png = a.output.with_extension("png");
    img.save_png(&png, exposure).map_err(err)?;
    let rel = metrics::rel_mse(&img, &refimg).map_err(err)?;
    let flip = metrics::flip(&img, &refimg, exposure, metrics::DEFAULT_PPD).map_err(err)?;
    println!(
        "{} at LoD {} ({label}): wrote {} and {}; against the exact reference: relative MSE {rel:.3e}, mean ꟻLIP {:.4}",
        a.method,
        a.lod,
        a.output.display(),
        png.display(),
        flip.mean
    );
    Ok(())
}

fn spec_from(s: &SweepArgs, entries: Vec<Entry>) -> CompareSpec {
    CompareSpec {
        patterns: s.patterns.clone(),
        configs: s.configs.clone(),
        lods: s.lods.clone(),
        entries,
        size: s.size,
        seed: s.seed,
        params: s.material.params(),
        ..CompareSpec::default()
    }
}

/// Runs a sweep with a progress bar, writes every output into `dir`, and
/// returns the Markdown summary.
fn run_sweep(spec: &CompareSpec, dir: &Path, images: bool, title: &str) -> Result<String, String> {
    let images_dir = dir.join("images");
    let fresh = !dir.exists();
    let result = sweep_into(spec, dir, &images_dir, images, title);
    if result.is_err() && fresh {
        // Do not leave behind the empty folders of a sweep that failed
        // (remove_dir only removes empty ones).
        let _ = std::fs::remove_dir(&images_dir);
        let _ = std::fs::remove_dir(dir);
    }
    result
}

fn sweep_into(spec: &CompareSpec, dir: &Path, images_dir: &Path, images: bool, title: &str) -> Result<String, String> {
    create_dir(dir)?;
    if images {
        create_dir(images_dir)?;
    }
    let cells = spec.patterns.len() * spec.configs.len() * spec.lods.len();
    let bar = progress(cells as u64, "cells");
    let mut sheets = Sheets::default();
    let rows = compare::run(spec, |cell| {
        sheets.add(cell, images.then_some(images_dir)).map_err(|m| fiberlod_core::Error::param("output", m))?;
        bar.set_message(format!("{} {}", cell.pattern, cell.config.id));
        bar.inc(1);
        Ok(())
    })
    .map_err(err_opt(SWEEP_FLAGS))?;
    bar.finish_and_clear();
    let columns = 1 + 2 * spec.entries.len() as u32;
    sheets.write(dir, columns)?;
    output::write_results(dir, spec, &rows, title)
}

pub fn compare(a: CompareArgs) -> Res {
    let entries = a.methods.iter().map(|&m| Entry::method(m, a.sweep.k)).collect();
    let spec = spec_from(&a.sweep, entries);
    let md = run_sweep(&spec, &a.output, a.images, "fiberlod compare: plane-ortho")?;
    println!("{md}");
    println!("wrote results.json, results.csv, summary.md, meta.json and sheets to {}", a.output.display());
    Ok(())
}

pub fn demo(a: DemoArgs) -> Res {
    let spec = CompareSpec { size: a.size, ..CompareSpec::default() };
    println!(
        "fiberlod demo: knit and plain weave, 8 light/view configurations × LoD 0–7 × 5 methods, {}² images",
        a.size
    );
    let md = run_sweep(&spec, &a.output, false, "fiberlod demo: plane-ortho")?;
    println!("{md}");
    println!("wrote results and sheet_<pattern>_<config>.png figure sheets to {}", a.output.display());
    Ok(())
}

pub fn ablate(a: AblateArgs) -> Res {
    let spec = spec_from(&a.sweep, compare::ablation_entries(a.sweep.k));
    let md = run_sweep(&spec, &a.output, false, "fiberlod ablate: the parts of vmf")?;
    println!("{md}");
    println!("wrote results to {}", a.output.display());
    Ok(())
}

pub fn check_lobes(a: CheckLobesArgs) -> Res {
    for m in &a.methods {
        filter::by_name(m, Default::default()).map_err(|e| format!("--methods: {e}"))?;
    }
    if a.samples < 1024 {
        return Err(format!("--samples {}: use at least 1024 for a meaningful brute force", a.samples));
    }
    let spec = lobes::LobeSpec {
        samples: a.samples,
        angles: a.angles.max(1),
        seed: a.seed,
        methods: a.methods,
        ..Default::default()
    };
    let total = spec.kappas.len() * spec.betas_deg.len() * spec.angles;
    let bar = progress(total as u64, "cases");
    let cases = lobes::run(&spec, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    println!(
        "Relative error of F(μ, κ) = ∫ vMF ρ against {}-point quasi-Monte Carlo; κ ∈ {:?}, β_R ∈ {:?}° (β_TT = 1.5 β_R), \
{} angle triples each (a quarter grazing), seed {}.\n",
        spec.samples, spec.kappas, spec.betas_deg, spec.angles, spec.seed
    );
    println!("{}", lobes::report(&spec, &cases));
    if let Some(path) = a.json {
        let json = serde_json::to_string_pretty(&serde_json::json!({ "spec": spec, "cases": cases }))
            .map_err(|e| e.to_string())?;
        write_file(&path, json)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// `value` of the option `flag` if it is one of `allowed`, else the error
/// that names both ("--taps 3: use 1 or 4", "--ssaa 5: use 1, 2, 3 or 4").
pub(crate) fn one_of(flag: &str, value: u32, allowed: &[u32]) -> Result<u32, String> {
    if allowed.contains(&value) {
        return Ok(value);
    }
    let names: Vec<String> = allowed.iter().map(u32::to_string).collect();
    let list = match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    };
    Err(format!("{flag} {value}: use {list}"))
}

/// `--anisotropy n` if `render.anisotropy` allows it, else the error.
pub(crate) fn anisotropy_flag(n: u16) -> Result<u16, String> {
    use fiberlod_gpu::scene_file::RenderSpec;
    if RenderSpec::ANISOTROPY.contains(&n) {
        Ok(n)
    } else {
        Err(format!("--anisotropy {n}: use {:?} (lookups along the footprint)", RenderSpec::ANISOTROPY))
    }
}

pub fn render(a: SceneRenderArgs) -> Res {
    use fiberlod_gpu::render::{Frame, MeshRenderer};
    use fiberlod_gpu::{bake_gpu::GpuBake, scene_file::RenderSpec, scene_file::SceneFile, Gpu};
    let mut scene = SceneFile::load(&a.scene)?;
    if let Some(m) = a.msaa {
        scene.render.msaa = one_of("--msaa", m, &RenderSpec::MSAA)?;
    }
    if let Some(n) = a.anisotropy {
        scene.render.anisotropy = anisotropy_flag(n)?;
    }
    if let Some(t) = a.taps {
        scene.render.taps = one_of("--taps", t, &RenderSpec::TAPS)?;
    }
    if let Some(s) = a.ssaa {
        scene.render.ssaa = one_of("--ssaa", s, &RenderSpec::SSAA)?;
    }
    let name = a.method.clone().unwrap_or_else(|| scene.render.method.clone());
    let method = match name.as_str() {
        "reference" => None,
        m => Some(m.parse::<Method>().map_err(|e| format!("--method: {e}, or reference"))?),
    };
    if a.spp == 0 || a.spp > 1 << 16 {
        return Err(format!("--spp {}: use 1..=65536 samples per pixel", a.spp));
    }
    let (w, h) = a.size.unwrap_or((scene.render.size[0], scene.render.size[1]));
    // The pixel reference jitters over the box instead of drawing finer.
    let ssaa = if method.is_none() && a.kernel == fiberlod_gpu::render::Kernel::Pixel { 1 } else { scene.render.ssaa };
    RenderSpec::check_size((w, h), ssaa).map_err(|e| format!("--{e}"))?;
    if a.output.extension().is_none_or(|e| !e.eq_ignore_ascii_case("exr")) {
        return Err(format!("{}: the output must be an .exr file (a .png is written beside it)", a.output.display()));
    }
    // The reference reads only level 0 of a bake; any bake will do.
    let texture = SceneTexture::load(&a.scene, &scene)?;
    let bake = texture.bake_for(method.unwrap_or(Method::Vmf), scene.texture.k)?;
    let mesh = scene.mesh().map_err(|e| format!("{}: mesh: {e}", a.scene.display()))?;
    let gpu = Gpu::new().map_err(|e| e.to_string())?;
    println!("GPU: {gpu}");
    let gbake = GpuBake::new(&gpu, &bake).map_err(|e| e.to_string())?;
    let frame = Frame { scene: &scene, mesh: &mesh, bake: &gbake, size: (w, h) };
    let t0 = std::time::Instant::now();
    let img = match method {
        Some(m) => MeshRenderer::new(&gpu).and_then(|r| r.render(&gpu, &frame, m)).map_err(|e| e.to_string())?,
        None => {
            let bar = progress(a.spp as u64, "samples");
            let r = MeshRenderer::reference(&gpu).map_err(|e| e.to_string())?;
            let (mean, se) = r
                .supersample(&gpu, &frame, a.spp, a.seed, a.kernel, |done, _| bar.set_position(done as u64))
                .map_err(|e| e.to_string())?;
            bar.finish_and_clear();
            let se_path = sibling(&a.output, "stderr.exr");
            se.save_exr(&se_path).map_err(err)?;
            println!(
                "reference: {} kernel, {} spp, seed {}; per-pixel standard error in {}",
                a.kernel,
                a.spp,
                a.seed,
                se_path.display()
            );
            mean
        }
    };
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    img.save_exr(&a.output).map_err(err)?;
    // The PNG goes through the GPU's tonemapping pass (the twin of `Image::to_srgb8`).
    let png = a.output.with_extension("png");
    let exposure = metrics::exposure_for(&img);
    let ldr = fiberlod_gpu::tonemap::Tonemapper::new(&gpu)
        .and_then(|t| t.run(&gpu, &img, exposure))
        .map_err(|e| e.to_string())?;
    fiberlod_core::raster::save_rgb8_png(&png, w, h, &ldr).map_err(err)?;
    println!(
        "{name} on {} at {w}×{h}: wrote {} and {} ({ms:.0} ms including upload and readback)",
        a.scene.display(),
        a.output.display(),
        png.display()
    );
    Ok(())
}
