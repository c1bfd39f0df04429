//! The run: every group's reference, then every cell, rendered on the GPU
//! and scored, each recorded as it finishes.

use super::report;
use super::spec::{EvalArgs, EvalSpec, Group, SCENES};
use super::store::{prepare_folder, read_json, reference_seed, write_atomic, Layout, RefRecord};
use super::Row;
use crate::metrics;
use crate::output::progress;
use crate::video_study::{self, LightChoice, VideoReport, VideoSpec};
use fiberlod::bake::{Bake, BakeOptions};
use fiberlod::image::Image;
use fiberlod::ortho::{self, OrthoView};
use fiberlod::reference;
use fiberlod_scene::camera_path::CameraPath;
use fiberlod_scene::scene_file::{Camera, Light, SceneFile};
use fiberlod_scene::texture::load_map;
use fiberlod_wgpu::bake_texture::GpuBake;
use fiberlod_wgpu::passes::mesh::{Frame, Kernel, MeshRenderer, Shading};
use fiberlod_wgpu::passes::ortho::OrthoRenderer;
use fiberlod_wgpu::timing::{Clock, FrameTimes};
use fiberlod_wgpu::Gpu;
use glam::Vec3;
use std::path::PathBuf;

/// What no method can get below against a supersampled reference: its
/// noise, and the MIP footprint's difference from the pixel box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Floors {
    flip_noise: f32,
    footprint_rel_mse: f64,
    footprint_flip: f32,
}

impl Floors {
    fn of(
        spec: &EvalSpec,
        lay: &Layout,
        gid: &str,
        reference: &Image,
        exposure: f32,
        mip: &Image,
    ) -> Result<Floors, String> {
        let e = |e: fiberlod::Error| e.to_string();
        let se = Image::load_exr(&lay.image(&format!("{gid}_reference_stderr"), "exr")).map_err(e)?;
        let seed = reference_seed(spec.seed, &format!("{gid}_noise"));
        let footprint = metrics::flip(mip, reference, exposure, spec.ppd).map_err(e)?;
        Ok(Floors {
            flip_noise: metrics::noise_flip_floor(reference, &se, exposure, spec.ppd, seed).map_err(e)?,
            footprint_rel_mse: metrics::rel_mse(mip, reference).map_err(e)?,
            footprint_flip: footprint.mean_over(&metrics::covered(mip, reference)),
        })
    }
}

/// The scene files' lights replaced by one directional light (irradiance 1)
/// in the camera's frame (`d` from the eye to the target, `u` the camera's
/// up, `r` its right):
/// - front: `−d + 0.5u + 0.3r`, from the camera's side, above and to the right;
/// - back: `d − 0.3u`, behind the cloth as the camera sees it, slightly below
///   the line of sight, so light reaches the camera by forward scattering
///   (TT). Below rather than above keeps the plane's light under the plane.
pub fn eval_light(camera: &Camera, back: bool) -> Vec3 {
    let (eye, target, up) = camera.frame();
    let d = (target - eye).normalize();
    let r = d.cross(up).normalize();
    let u = r.cross(d);
    if back {
        (d - 0.3 * u).normalize()
    } else {
        (-d + 0.5 * u + 0.3 * r).normalize()
    }
}

/// The scene as one group sees it: the evaluation light, and the distance
/// factor `level` applied by [`fiberlod_scene::camera_path::at_distance`]
/// (the meshes move the camera `level` times farther from its target;
/// plane-persp multiplies the tiling by `level` instead, which on an
/// unbounded plane is the same image and keeps the 40-unit plane filling
/// the view).
pub fn variant(base: &SceneFile, g: &Group) -> SceneFile {
    let mut s = fiberlod_scene::camera_path::at_distance(base, g.level);
    let towards = eval_light(&base.camera, g.back);
    s.lights = vec![Light::Directional { towards: towards.to_array(), irradiance: 1.0 }];
    s
}

/// The supersampled reference of one frame: mean and per-pixel standard
/// error. The one place the reference kernel is chosen.
fn supersampled_reference(
    renderer: &MeshRenderer,
    gpu: &Gpu,
    frame: &Frame,
    spp: u32,
    seed: u64,
    kernel: Kernel,
    progress: impl FnMut(u32, u32),
) -> Result<(Image, Image), String> {
    renderer.supersample(gpu, frame, spp, seed, kernel, progress).map_err(|e| e.to_string())
}

/// Mean standard error over the covered pixels' channels, and Σ se² / Σ ref².
fn stderr_stats(reference: &Image, se: &Image, mask: &[bool]) -> (f64, f64) {
    let (mut sum, mut n, mut se2, mut r2) = (0.0f64, 0usize, 0.0f64, 0.0f64);
    for ((r, s), &m) in reference.data.iter().zip(&se.data).zip(mask) {
        let s = s.as_dvec3();
        se2 += s.length_squared();
        r2 += r.as_dvec3().length_squared();
        if m {
            sum += s.x + s.y + s.z;
            n += 3;
        }
    }
    (if n > 0 { sum / n as f64 } else { 0.0 }, if r2 > 0.0 { se2 / r2 } else { 0.0 })
}

/// The GPU state of one scene: renderers and one bake per method.
struct SceneGpu {
    scene: SceneFile,
    /// The map's pattern: `builtin:knit` is `knit`, a file its stem.
    pattern: String,
    map: fiberlod::texture::TangentMap,
    /// One upload per distinct bake: the baselines, vmf and `separate`
    /// share vmf's.
    gpu_bakes: Vec<GpuBake>,
    /// Each compared column's bake, an index into `gpu_bakes`.
    bakes: Vec<(Shading, usize)>,
    ortho: Option<OrthoRenderer>,
    mesh: Option<(MeshRenderer, MeshRenderer)>,
}

/// Shipped scene `id` with the run's render settings.
fn eval_scene(id: &str, spec: &EvalSpec) -> Result<SceneFile, String> {
    let text = SCENES.iter().find(|s| s.0 == id).expect("validated scene").1;
    let mut scene = SceneFile::parse(text).map_err(|e| format!("scenes/{id}.toml: {e}"))?;
    scene.render.taps = spec.taps;
    scene.render.anisotropy = spec.anisotropy;
    if let Some(k) = spec.k {
        scene.texture.k = k;
    }
    scene.render.msaa = spec.msaa;
    scene.render.ssaa = spec.ssaa;
    scene.render.frame_aware = spec.frame_aware;
    scene.render.swing_nodes = spec.swing_nodes;
    Ok(scene)
}

fn scene_gpu(gpu: &Gpu, id: &str, methods: &[Shading], spec: &EvalSpec) -> Result<SceneGpu, String> {
    let seed = spec.seed;
    let scene = eval_scene(id, spec)?;
    // eval bakes every method itself, with the bake options it is defined on.
    let source = scene
        .texture
        .map
        .as_deref()
        .ok_or_else(|| format!("scenes/{id}.toml: eval needs texture.map, not a prebaked texture.bake"))?;
    let map = load_map(source).map_err(|e| format!("scenes/{id}.toml: texture.map: {e}"))?;
    let pattern = source.strip_prefix("builtin:").map(str::to_string).unwrap_or_else(|| {
        std::path::Path::new(source).file_stem().map_or(source.to_string(), |s| s.to_string_lossy().into_owned())
    });
    let mut options: Vec<BakeOptions> = Vec::new();
    let mut gpu_bakes = Vec::new();
    let mut bakes = Vec::new();
    for &m in methods {
        let o = m.method.bake_options(scene.texture.k, seed);
        let i = match options.iter().position(|b| *b == o) {
            Some(i) => i,
            None => {
                let b = Bake::new(&map, o).map_err(|e| format!("scenes/{id}.toml: texture: {e}"))?;
                gpu_bakes.push(GpuBake::new(gpu, &b).map_err(|e| e.to_string())?);
                options.push(o);
                options.len() - 1
            }
        };
        bakes.push((m, i));
    }
    let gpu_err = |e: fiberlod_wgpu::GpuError| e.to_string();
    let (ortho, mesh) = if id == "plane-ortho" {
        (Some(OrthoRenderer::new(gpu).map_err(gpu_err)?), None)
    } else {
        (None, Some((MeshRenderer::new(gpu).map_err(gpu_err)?, MeshRenderer::reference(gpu).map_err(gpu_err)?)))
    };
    Ok(SceneGpu { scene, pattern, map, gpu_bakes, bakes, ortho, mesh })
}

/// The `mip` reference's kernel as its record names it: `mip`, or `mip at
/// 4×4 points` when it is drawn at several shading points per pixel.
pub fn mip_kernel_name(mip_ssaa: u32) -> String {
    match mip_ssaa {
        1 => Kernel::Mip.name().into(),
        n => format!("{} at {n}×{n} points", Kernel::Mip.name()),
    }
}

fn clock_name(c: Clock) -> &'static str {
    match c {
        Clock::GpuTimestamps => "gpu-timestamps",
        Clock::FencedWallClock => "fenced-wall-clock",
    }
}

/// Runs (or resumes) the evaluation and writes its report.
pub fn run(a: EvalArgs) -> Result<(), String> {
    let spec = EvalSpec::from_args(&a)?;
    if !(a.embed_mb.is_finite() && a.embed_mb >= 0.0) {
        return Err(format!("--embed-mb {}: must be a size in megabytes ≥ 0", a.embed_mb));
    }
    let lay = Layout { dir: a.output.clone() };
    let _lock = prepare_folder(&spec, &lay, a.fresh)?;
    let methods = spec.method_list();
    let groups = spec.groups();
    let passes_per_cell = 16u64;
    let mip_units = (spec.mip_passes() * spec.mip_ssaa * spec.mip_ssaa) as u64;
    let ref_units = |g: &Group| if g.is_ortho() { passes_per_cell } else { spec.spp as u64 + mip_units };
    let todo_ref = |g: &Group| {
        read_json::<RefRecord>(&lay.ref_json(g)).is_none()
            || (!g.is_ortho() && read_json::<RefRecord>(&lay.ref_mip_json(g)).is_none())
    };
    let todo_cell = |g: &Group, m: Shading| read_json::<Row>(&lay.cell_json(&g.cell_id(m.name()))).is_none();
    let total_cells = groups.len() * methods.len();
    let todo: usize = groups.iter().map(|g| methods.iter().filter(|&&m| todo_cell(g, m)).count()).sum();
    let units: u64 = groups
        .iter()
        .map(|g| {
            let cells = methods.iter().filter(|&&m| todo_cell(g, m)).count() as u64;
            cells * passes_per_cell + if todo_ref(g) { ref_units(g) } else { 0 }
        })
        .sum();
    crate::outln!(
        "fiberlod eval{}: {} groups × {} methods = {total_cells} cells, {} already recorded, {todo} to compute → {}",
        if spec.quick { " --quick" } else { "" },
        groups.len(),
        methods.len(),
        total_cells - todo,
        lay.dir.display()
    );
    let t0 = std::time::Instant::now();
    let mut device = None;
    if units > 0 {
        let gpu = Gpu::new().map_err(|e| e.to_string())?;
        crate::outln!("GPU: {gpu}");
        device = Some(gpu.to_string());
        let bar = progress(units, "eval");
        for scene_id in &spec.scenes {
            let mine: Vec<&Group> = groups.iter().filter(|g| &g.scene == scene_id).collect();
            if !mine.iter().any(|g| todo_ref(g) || methods.iter().any(|&m| todo_cell(g, m))) {
                continue;
            }
            bar.set_message(format!("{scene_id}: bake"));
            let sg = scene_gpu(&gpu, scene_id, &methods, &spec)?;
            // plane-ortho's texel responses depend on the configuration only.
            let mut sat: Option<(String, reference::PeriodicSat)> = None;
            for g in mine {
                run_group(&spec, &lay, &gpu, &sg, g, &methods, &mut sat, &bar)?;
                // Without a terminal the bar is hidden: one line per group instead.
                if bar.is_hidden() {
                    let (done, len) = (bar.position(), bar.length().unwrap_or(units));
                    let eta = crate::output::eta_at_average_rate(bar.elapsed(), done, len);
                    eprintln!(
                        "{:>5.1}% {} (eta {})",
                        100.0 * done as f64 / len as f64,
                        g.id(),
                        crate::output::eta_text(eta)
                    );
                }
            }
        }
        bar.finish_and_clear();
    }
    let rows: Vec<Row> = groups
        .iter()
        .flat_map(|g| methods.iter().map(move |m| (g, *m)))
        .map(|(g, m)| {
            let p = lay.cell_json(&g.cell_id(m.name()));
            read_json::<Row>(&p).ok_or_else(|| format!("{}: missing or unreadable cell record", p.display()))
        })
        .collect::<Result<_, _>>()?;
    let refs: Vec<RefRecord> = groups
        .iter()
        .map(|g| {
            let p = lay.ref_json(g);
            read_json::<RefRecord>(&p).ok_or_else(|| format!("{}: missing or unreadable reference record", p.display()))
        })
        .collect::<Result<_, _>>()?;
    let device = device.or_else(|| rows.first().map(|r| r.device.clone())).unwrap_or_default();
    let all = report::devices(&rows);
    if all.len() > 1 {
        eprintln!(
            "warning: the recorded cells were measured on {} devices ({}); their frame times do not compare",
            all.len(),
            all.join("; ")
        );
    }
    let temporal = run_temporal(&spec, &lay)?;
    crate::outln!("computed in {:.1} s; writing the report", t0.elapsed().as_secs_f64());
    let summary = report::write(&spec, &lay, &groups, &rows, &refs, &temporal, &device, a.embed_mb)?;
    crate::outln!("{summary}");
    crate::outln!(
        "wrote results.json, results.csv, results.md, sheets/, plots/, index.html and per-cell images to {}",
        lay.dir.display()
    );
    let s = t0.elapsed().as_secs();
    crate::outln!("finished in {}m{:02}s", s / 60, s % 60);
    Ok(())
}

/// The scenes of the temporal section, where the run has them.
pub const TEMPORAL_SCENES: [&str; 2] = ["dress", "plane-persp"];

/// The temporal section (docs/EVALUATION.md, "Temporal stability"): `fiberlod
/// video` of [`TEMPORAL_SCENES`] × front, back × dolly, orbit into
/// `temporal/<scene>_<light>_<path>/`, each skipped where its
/// `temporal.json` is already there (the folder's parameters are checked
/// as a whole by `params.json`). Returns each run's id and report.
fn run_temporal(spec: &EvalSpec, lay: &Layout) -> Result<Vec<(String, VideoReport)>, String> {
    let mut out = Vec::new();
    if spec.temporal_frames == 0 {
        return Ok(out);
    }
    for scene_id in TEMPORAL_SCENES.iter().filter(|s| spec.scenes.iter().any(|x| x == *s)) {
        for light in [LightChoice::Front, LightChoice::Back] {
            for path in CameraPath::ALL {
                let lname = if light == LightChoice::Back { "back" } else { "front" };
                let id = format!("{scene_id}_{lname}_{}", path.name());
                let dir = lay.dir.join("temporal").join(&id);
                let json = dir.join("temporal.json");
                if let Some(r) = read_json::<VideoReport>(&json) {
                    out.push((id, r));
                    continue;
                }
                crate::outln!(
                    "temporal: {id} ({} frames at {}×{})",
                    spec.temporal_frames,
                    spec.temporal_size[0],
                    spec.temporal_size[1]
                );
                let vs = VideoSpec {
                    scene_path: PathBuf::from(format!("scenes/{scene_id}.toml")),
                    scene: eval_scene(scene_id, spec)?,
                    path,
                    frames: spec.temporal_frames,
                    size: (spec.temporal_size[0], spec.temporal_size[1]),
                    methods: spec.methods_only(),
                    spp: spec.temporal_spp,
                    stochastic: STOCHASTIC_SPP.to_vec(),
                    light,
                    fps: 24,
                    seed: spec.seed,
                    ppd: spec.ppd,
                    output: dir,
                    command: format!("fiberlod eval (temporal section, {id})"),
                };
                out.push((id, video_study::run(&vs)?));
            }
        }
    }
    Ok(out)
}

/// The stochastic supersampling baselines' samples per pixel.
pub const STOCHASTIC_SPP: [u32; 4] = [1, 4, 16, 64];

#[allow(clippy::too_many_arguments)]
fn run_group(
    spec: &EvalSpec,
    lay: &Layout,
    gpu: &Gpu,
    sg: &SceneGpu,
    g: &Group,
    methods: &[Shading],
    sat: &mut Option<(String, reference::PeriodicSat)>,
    bar: &indicatif::ProgressBar,
) -> Result<(), String> {
    let gid = g.id();
    let (w, h) = (spec.size[0], spec.size[1]);
    let e = |e: fiberlod::Error| e.to_string();
    let gpu_err = |e: fiberlod_wgpu::GpuError| e.to_string();
    bar.set_message(gid.clone());
    let params = sg.scene.params();
    let (wi, wo) = if g.is_ortho() {
        let c = ortho::config(&g.config).map_err(e)?;
        (c.wi(), c.wo())
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    };
    let view = OrthoView { width: w, height: h, lod: g.level, offset: (0.0, 0.0) };
    let var = (!g.is_ortho()).then(|| variant(&sg.scene, g));
    let mesh = match &var {
        Some(v) => Some(v.mesh().map_err(|e| format!("scenes/{}.toml: mesh: {e}", g.scene))?),
        None => None,
    };
    fn frame_of<'a>(
        var: &'a Option<SceneFile>,
        mesh: &'a Option<fiberlod_scene::mesh::Mesh>,
        bake: &'a GpuBake,
        size: (u32, u32),
    ) -> Option<Frame<'a>> {
        Some(Frame::new(var.as_ref()?, mesh.as_ref()?, bake, size))
    }
    let frame = |bake| frame_of(&var, &mesh, bake, (w, h));
    let ref_stem = format!("{gid}_reference");
    // The reference: computed once and recorded, or read back.
    let (refimg, rec) = match read_json::<RefRecord>(&lay.ref_json(g)) {
        Some(rec) => (Image::load_exr(&lay.image(&ref_stem, "exr")).map_err(e)?, rec),
        None => {
            let t0 = std::time::Instant::now();
            let (img, se, kind, spp, seed) = if g.is_ortho() {
                if sat.as_ref().is_none_or(|(c, _)| *c != g.config) {
                    *sat = Some((g.config.clone(), reference::responses_sat(&sg.map, &params, wi, wo)));
                }
                let img = reference::render_from(&sat.as_ref().expect("set above").1, &view);
                bar.inc(16);
                let se = Image::new(w, h);
                (img, se, "exact", 0, 0)
            } else {
                let (_, rr) = sg.mesh.as_ref().expect("mesh scene");
                let f = frame(&sg.gpu_bakes[0]).expect("mesh scene");
                let seed = reference_seed(spec.seed, &gid);
                let (img, se) = supersampled_reference(rr, gpu, &f, spec.spp, seed, Kernel::Pixel, |_, _| bar.inc(1))?;
                (img, se, "supersampled", spec.spp, seed)
            };
            let exposure = metrics::exposure_for(&img);
            let mask = metrics::covered(&img, &img);
            let (stderr_mean, noise_rel_mse) = stderr_stats(&img, &se, &mask);
            img.save_exr(&lay.image(&ref_stem, "exr")).map_err(e)?;
            img.save_png(&lay.image(&ref_stem, "png"), exposure).map_err(e)?;
            if kind == "supersampled" {
                se.save_exr(&lay.image(&format!("{ref_stem}_stderr"), "exr")).map_err(e)?;
            }
            let rec = RefRecord {
                id: ref_stem.clone(),
                kind: kind.into(),
                spp,
                seed,
                kernel: if kind == "exact" { "exact box".into() } else { Kernel::Pixel.name().into() },
                exposure,
                stderr_mean,
                noise_rel_mse,
                coverage: mask.iter().filter(|&&m| m).count() as f64 / mask.len().max(1) as f64,
                seconds: t0.elapsed().as_secs_f64(),
            };
            write_atomic(&lay.ref_json(g), &serde_json::to_string_pretty(&rec).map_err(|e| e.to_string())?)?;
            (img, rec)
        }
    };
    // The mesh scenes' MIP-kernel reference, recorded the same way.
    let mip_stem = format!("{gid}_reference_mip");
    let mip = match (&sg.mesh, read_json::<RefRecord>(&lay.ref_mip_json(g))) {
        (None, _) => None,
        (Some(_), Some(_)) => Some(Image::load_exr(&lay.image(&mip_stem, "exr")).map_err(e)?),
        (Some((_, rr)), None) => {
            let t0 = std::time::Instant::now();
            // Drawn at mip_ssaa² shading points per pixel, each pass.
            let fine = var.clone().map(|mut v| {
                v.render.ssaa = spec.mip_ssaa;
                v
            });
            let f = frame_of(&fine, &mesh, &sg.gpu_bakes[0], (w, h)).expect("mesh scene");
            let seed = reference_seed(spec.seed, &mip_stem);
            let (passes, points) = (spec.mip_passes(), spec.mip_ssaa * spec.mip_ssaa);
            let (img, se) =
                supersampled_reference(rr, gpu, &f, passes, seed, Kernel::Mip, |_, _| bar.inc(points as u64))?;
            let mask = metrics::covered(&img, &img);
            let (stderr_mean, noise_rel_mse) = stderr_stats(&img, &se, &mask);
            img.save_exr(&lay.image(&mip_stem, "exr")).map_err(e)?;
            img.save_png(&lay.image(&mip_stem, "png"), rec.exposure).map_err(e)?;
            se.save_exr(&lay.image(&format!("{mip_stem}_stderr"), "exr")).map_err(e)?;
            let r = RefRecord {
                id: mip_stem.clone(),
                kind: "supersampled".into(),
                spp: passes * points,
                seed,
                kernel: mip_kernel_name(spec.mip_ssaa),
                exposure: rec.exposure,
                stderr_mean,
                noise_rel_mse,
                coverage: mask.iter().filter(|&&m| m).count() as f64 / mask.len().max(1) as f64,
                seconds: t0.elapsed().as_secs_f64(),
            };
            write_atomic(&lay.ref_mip_json(g), &serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?)?;
            Some(img)
        }
    };
    let todo = |m: &Shading| read_json::<Row>(&lay.cell_json(&g.cell_id(m.name()))).is_none();
    let floors = match &mip {
        Some(mip) if methods.iter().any(todo) => Some(Floors::of(spec, lay, &gid, &refimg, rec.exposure, mip)?),
        _ => None,
    };
    for &m in methods.iter().filter(|m| todo(m)) {
        let cid = g.cell_id(m.name());
        let bake = &sg.gpu_bakes[sg.bakes.iter().find(|(b, _)| *b == m).expect("one bake per method").1];
        let (img, times): (Image, FrameTimes) = match (&sg.ortho, &sg.mesh) {
            (Some(or), _) => (
                or.render(gpu, bake, m, &params, &view, (wi, wo)).map_err(gpu_err)?,
                or.time_frames(gpu, bake, m, &params, &view, (wi, wo), spec.frames).map_err(gpu_err)?,
            ),
            (None, Some((mr, _))) => {
                let f = frame(bake).expect("mesh scene");
                (mr.render(gpu, &f, m).map_err(gpu_err)?, mr.time_frames(gpu, &f, m, spec.frames).map_err(gpu_err)?)
            }
            (None, None) => unreachable!("every scene has a renderer"),
        };
        let flip = metrics::flip(&img, &refimg, rec.exposure, spec.ppd).map_err(e)?;

        img.save_exr(&lay.image(&cid, "exr")).map_err(e)?;
        img.save_png(&lay.image(&cid, "png"), rec.exposure).map_err(e)?;
        flip.save_error_map_png(&lay.image(&format!("{cid}_flip"), "png")).map_err(e)?;
        let row = Row {
            id: cid.clone(),
            scene: g.scene.clone(),
            pattern: sg.pattern.clone(),
            lighting: g.lighting().into(),
            config: g.config.clone(),
            level_kind: if g.is_ortho() { "lod" } else { "distance" }.into(),
            level: g.level,
            method: m.name().into(),
            mse: metrics::mse(&img, &refimg).map_err(e)?,
            rel_mse: metrics::rel_mse(&img, &refimg).map_err(e)?,
            // Over the cloth on the mesh scenes; the plane fills the frame.
            flip: if g.is_ortho() { flip.mean } else { flip.mean_over(&metrics::covered(&img, &refimg)) },
            frame_ms: times.median_ms,
            device: gpu.to_string(),
            clock: clock_name(times.clock).into(),
            width: w,
            height: h,
            reference: rec.kind.clone(),
            ref_spp: rec.spp,
            ref_stderr: rec.stderr_mean,
            ref_noise_rel_mse: rec.noise_rel_mse,
            rel_mse_mip: match &mip {
                Some(r) => Some(metrics::rel_mse(&img, r).map_err(e)?),
                None => None,
            },
            ref_flip_floor: floors.map(|f| f.flip_noise),
            footprint_rel_mse: floors.map(|f| f.footprint_rel_mse),
            footprint_flip: floors.map(|f| f.footprint_flip),
            colour_correlation: None,
        };
        write_atomic(&lay.cell_json(&cid), &serde_json::to_string_pretty(&row).map_err(|e| e.to_string())?)?;
        bar.inc(16);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::store::spec_diff;
    use super::*;

    /// Lights: front on the camera's side of the surface it sees, back
    /// behind it, on every shipped scene; for the plane, back is below it.
    #[test]
    fn eval_lights_sit_in_front_of_and_behind_the_cloth() {
        for (id, text) in SCENES {
            let s = SceneFile::parse(text).unwrap();
            let (eye, target, _) = s.camera.frame();
            let to_eye = (eye - target).normalize();
            let (f, b) = (eval_light(&s.camera, false), eval_light(&s.camera, true));
            assert!((f.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
            assert!(f.dot(to_eye) > 0.5, "{id}: front {f}");
            assert!(b.dot(to_eye) < -0.8, "{id}: back {b}");
            if id.starts_with("plane") {
                assert!(b.z < 0.0 && f.z > 0.0, "{id}: {f} {b}");
            }
        }
    }

    /// Distance moves the mesh camera along its line of sight; plane-persp
    /// scales its tiling; both replace the scene's lights with one.
    #[test]
    fn variants_apply_distance_and_light() {
        let g = |scene: &str, level| Group { scene: scene.into(), config: "back".into(), back: true, level };
        let dress = SceneFile::parse(SCENES[2].1).unwrap();
        let v = variant(&dress, &g("dress", 4.0));
        let ((e0, t0, _), (e1, t1, _)) = (dress.camera.frame(), v.camera.frame());
        assert_eq!(t0, t1);
        assert!(((e1 - t1).length() / (e0 - t0).length() - 4.0).abs() < 1e-5);
        assert_eq!(v.lights.len(), 1);
        let persp = SceneFile::parse(SCENES[1].1).unwrap();
        let v = variant(&persp, &g("plane-persp", 2.0));
        assert_eq!(v.texture.tiles, 2.0 * persp.texture.tiles);
        assert_eq!(v.camera, persp.camera);
    }

    #[test]
    fn spec_diff_names_the_changed_fields() {
        let a = serde_json::json!({"spp": 64, "size": [96, 72], "seed": 1});
        let b = serde_json::json!({"spp": 32, "size": [96, 72], "seed": 1});
        assert_eq!(spec_diff(&a, &b), vec!["spp: 64 → 32".to_string()]);
        assert!(spec_diff(&a, &a).is_empty());
    }

    #[test]
    fn group_ids_and_seeds_are_distinct() {
        let g1 = Group { scene: "plane-ortho".into(), config: "F1".into(), back: false, level: 3.0 };
        let g2 = Group { scene: "dress".into(), config: "back".into(), back: true, level: 2.0 };
        assert_eq!(g1.id(), "plane-ortho_F1_lod3");
        assert_eq!(g2.cell_id("vmf"), "dress_back_d2_vmf");
        assert_eq!(g2.x(), 1.0);
        assert_ne!(reference_seed(1, &g1.id()), reference_seed(1, &g2.id()));
        assert_eq!(reference_seed(1, &g1.id()), reference_seed(1, &g1.id()));
    }

    #[test]
    fn stderr_stats_over_the_covered_pixels() {
        let mut r = Image::new(2, 1);
        r.data[0] = Vec3::splat(2.0);
        let mut se = Image::new(2, 1);
        se.data[0] = Vec3::splat(0.2);
        let mask = metrics::covered(&r, &r);
        assert_eq!(mask, vec![true, false]);
        let (m, noise) = stderr_stats(&r, &se, &mask);
        assert!((m - 0.2).abs() < 1e-6 && (noise - 0.01).abs() < 1e-6, "{m} {noise}");
    }
}
