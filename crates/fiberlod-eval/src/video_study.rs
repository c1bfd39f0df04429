//! `fiberlod video`: a camera path rendered for every method, for a
//! per-frame supersampled reference and for stochastic supersampling at
//! several sample counts; scored frame by frame and for flicker
//! ([`crate::temporal`], docs/EVALUATION.md "Temporal stability"), and
//! written as videos, PNG frames, `temporal.json`, `temporal.md` and a
//! flicker-against-time plot.
//!
//! The reference uses the same sample pattern (seed) in every frame, so
//! that where the image stands still its noise does too; the stochastic
//! baselines draw fresh samples every frame, as a renderer that
//! supersamples stochastically does. The output folder is written whole or
//! not at all: everything goes to a staging folder beside it, renamed into
//! place at the end.

use crate::metrics::{covered, exposure_for, flip, noise_flip_floor};
use crate::output::progress;
use crate::plot::{Plot, Series, XTicks};
use crate::temporal::{NoiseFloor, NoiseFloorSum, Scores, Sequence};
use crate::video::{frame_name, grid, Encoder};
use fiberlod::filter::Method;
use fiberlod::image::Image;
use fiberlod_scene::camera_path::CameraPath;
use fiberlod_scene::scene_file::{Light, RenderSpec, SceneFile};
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::{GpuBake, Layout};
use fiberlod_wgpu::passes::mesh::{Frame, Kernel, MeshRenderer};
use fiberlod_wgpu::Gpu;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which light the video uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightChoice {
    /// The scene file's lights.
    Scene,
    /// The evaluation's front light ([`crate::eval::eval_light`]) of the
    /// scene's own camera, fixed in the world along the path.
    Front,
    /// The evaluation's back light, likewise.
    Back,
}

impl std::str::FromStr for LightChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "scene" => Ok(LightChoice::Scene),
            "front" => Ok(LightChoice::Front),
            "back" => Ok(LightChoice::Back),
            _ => Err(format!("unknown light '{s}' (expected scene, front or back)")),
        }
    }
}

/// What to render.
#[derive(Clone, Debug)]
pub struct VideoSpec {
    /// The scene file's path: named in the report, and the folder its
    /// map and mesh paths are relative to.
    pub scene_path: PathBuf,
    /// The scene, parsed (and changed as the caller wishes, e.g. its
    /// render settings).
    pub scene: SceneFile,
    pub path: CameraPath,
    pub frames: u32,
    pub size: (u32, u32),
    pub methods: Vec<Method>,
    /// The reference's samples per pixel.
    pub spp: u32,
    /// The stochastic baselines' samples per pixel.
    pub stochastic: Vec<u32>,
    pub light: LightChoice,
    pub fps: u32,
    pub seed: u64,
    pub ppd: f32,
    pub output: PathBuf,
    /// The command line, recorded in the report.
    pub command: String,
}

/// One sequence's row of the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SequenceReport {
    /// `reference`, a method id, or `ss<N>` for stochastic supersampling.
    pub name: String,
    /// `reference`, `method` or `stochastic`.
    pub kind: String,
    /// Samples per pixel (the reference and the stochastic baselines).
    pub spp: Option<u32>,
    /// Its video, relative to the output folder.
    pub video: String,
    /// `flicker` less the reference's flicker floor: an unbiased estimate
    /// of the flicker against a noise-free reference (the reference's noise
    /// adds the floor in expectation; it can come out below 0 by chance).
    pub flicker_above_floor: f64,
    #[serde(flatten)]
    pub scores: Scores,
}

/// `temporal.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VideoReport {
    pub command: String,
    pub scene: String,
    pub path: String,
    pub frames: u32,
    pub size: [u32; 2],
    pub light: LightChoice,
    /// The methods' geometry samples per pixel (`render.msaa`).
    pub msaa: u32,
    pub fps: u32,
    pub seed: u64,
    pub ppd: f32,
    /// The exposure of every PNG, video frame and ꟻLIP: the reference's
    /// first frame's ([`exposure_for`]).
    pub exposure: f32,
    pub adapter: String,
    pub encoder: String,
    pub reference_spp: u32,
    /// The reference's own floors: what an exact method would score.
    pub noise_floor: NoiseFloor,
    /// Mean over frames of the ꟻLIP an exact method would score against
    /// the reference ([`noise_flip_floor`]); ꟻLIP below it is not judged.
    pub flip_floor: f64,
    pub sequences: Vec<SequenceReport>,
    /// The side-by-side video, relative to the output folder.
    pub side_by_side: String,
    /// vmf's cost over naive's, measured in this run, each with the
    /// stochastic baseline of that cost ([`EqualCost`]).
    #[serde(default)]
    pub equal_cost: Vec<EqualCost>,
    /// Why a measure of [`VideoReport::equal_cost`] is missing.
    #[serde(default)]
    pub equal_cost_notes: Vec<String>,
}

/// vmf's cost over naive's, measured in the run, and the stochastic
/// supersampling of the unfiltered material at that cost: one sample
/// costs about one naive frame, so ⌈ratio⌉ samples per pixel cost what
/// vmf's one shading point does (docs/EVALUATION.md, "Temporal stability", at equal cost).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EqualCost {
    /// What measured the cost.
    pub measure: String,
    /// vmf's cost over naive's.
    pub ratio: f64,
    /// The stochastic baseline's samples per pixel: ⌈ratio⌉.
    pub spp: u32,
}

/// Timed frames of each method for [`EqualCost`]'s frame-time ratio.
pub const EQUAL_COST_FRAMES: usize = 5;

/// The chip whose ACO estimate gives [`EqualCost`]'s second ratio.
pub const EQUAL_COST_CHIP: &str = "navi21";

/// The largest stochastic baseline an equal cost adds.
pub const EQUAL_COST_MAX_SPP: u32 = 4096;

/// vmf's cost over naive's on the path's first frame: the frame-time
/// ratio on this run's device, and ACO's inverse-throughput ratio of the
/// two mesh passes as this run compiles them (on [`EQUAL_COST_CHIP`]'s RADV
/// null device, where Mesa has one); with a note for each that is missing.
fn measure_equal_cost(
    spec: &VideoSpec,
    scene: &SceneFile,
    gpu: &Gpu,
    renderer: &MeshRenderer,
    bakes: &[GpuBake],
) -> Result<(Vec<EqualCost>, Vec<String>), String> {
    let mut costs = Vec::new();
    let mut notes = Vec::new();
    let at = |m: Method| spec.methods.iter().position(|&x| x == m);
    let (Some(ni), Some(vi)) = (at(Method::Naive), at(Method::Vmf)) else {
        notes.push("no equal-cost comparison: it needs naive and vmf among --methods".into());
        return Ok((costs, notes));
    };
    let sc = spec.path.scene_at(scene, CameraPath::times(spec.frames)[0]);
    let mesh = sc.mesh().map_err(|e| format!("{}: mesh: {e}", spec.scene_path.display()))?;
    let frame = |bake| Frame::new(&sc, &mesh, bake, spec.size);
    let jobs = [(frame(&bakes[ni]), Method::Naive), (frame(&bakes[vi]), Method::Vmf)];
    let t = renderer.time_methods(gpu, &jobs, EQUAL_COST_FRAMES).map_err(|e| e.to_string())?;
    let clock = fiberlod_wgpu::timing::Clock::of(gpu);
    let mut push = |measure: String, ratio: f64| {
        if !(ratio.is_finite() && ratio > 0.0) {
            notes.push(format!("{measure}: no ratio ({ratio})"));
        } else if ratio > EQUAL_COST_MAX_SPP as f64 {
            notes.push(format!("{measure}: {ratio:.1}×, above the {EQUAL_COST_MAX_SPP} spp this run renders"));
        } else {
            costs.push(EqualCost { measure, ratio, spp: (ratio.ceil() as u32).max(1) });
        }
    };
    push(
        format!(
            "frame time on {} ({clock}, median of {EQUAL_COST_FRAMES} frames at {}×{}, the path's first frame)",
            gpu.info.name, spec.size.0, spec.size.1
        ),
        t[1].median_ms / t[0].median_ms,
    );
    let lights = sc.lights.len().max(1) as u32;
    let compact = bakes[vi].layout == Layout::Compact;
    match crate::isa::mesh_pass_ratio(EQUAL_COST_CHIP, bakes[vi].k, &sc.render, lights, compact) {
        Ok(r) => {
            push(format!("ACO's inverse throughput of the mesh passes on {EQUAL_COST_CHIP} (RADV null device)"), r)
        }
        Err(e) => notes.push(format!("no ACO ratio: {e}")),
    }
    Ok((costs, notes))
}

struct Track {
    name: String,
    label: String,
    kind: &'static str,
    spp: Option<u32>,
    seq: Sequence,
}

/// Renders, scores and writes `spec` (module docs); returns the report.
pub fn run(spec: &VideoSpec) -> Result<VideoReport, String> {
    check_spec(spec)?;
    let mut scene = spec.scene.clone();
    match spec.light {
        LightChoice::Scene => {}
        LightChoice::Front | LightChoice::Back => {
            let towards = crate::eval::eval_light(&scene.camera, spec.light == LightChoice::Back);
            scene.lights = vec![Light::Directional { towards: towards.to_array(), irradiance: 1.0 }];
        }
    }
    RenderSpec::check_size(spec.size, scene.render.ssaa).map_err(|e| format!("--{e}"))?;
    let out = &spec.output;
    fiberlod::fs::check_replaceable(out).map_err(|e| e.to_string())?;
    let texture = SceneTexture::load(&spec.scene_path, &scene)?;
    let gpu = Gpu::new().map_err(|e| e.to_string())?;
    crate::outln!("GPU: {gpu}");
    // Each method's bake in its default GPU layout; the reference reads
    // level 0 only, from vmf's.
    let mut bakes = Vec::new();
    for &m in spec.methods.iter().chain(std::iter::once(&Method::Vmf)) {
        let bake = texture.bake_for(m, &scene.texture)?;
        let layout = Layout::default_for(m, &bake);
        bakes.push(GpuBake::with_layout(&gpu, &bake, Default::default(), layout).map_err(|e| e.to_string())?);
    }
    let ref_bake = bakes.last().expect("vmf's bake");
    let renderer = MeshRenderer::new(&gpu).map_err(|e| e.to_string())?;
    let reference = MeshRenderer::reference(&gpu).map_err(|e| e.to_string())?;
    let (equal_cost, equal_cost_notes) = measure_equal_cost(spec, &scene, &gpu, &renderer, &bakes)?;
    // The stochastic baselines: the listed ones, then those of equal cost.
    let mut stochastic = spec.stochastic.clone();
    for e in &equal_cost {
        if !stochastic.contains(&e.spp) {
            stochastic.push(e.spp);
        }
    }

    let staging = Staging(fiberlod::fs::StagedFolder::new(out, "fiberlod video").map_err(|e| e.to_string())?);
    let mut tracks = vec![Track {
        name: "reference".into(),
        label: format!("reference {} spp", spec.spp),
        kind: "reference",
        spp: Some(spec.spp),
        seq: Sequence::new(),
    }];
    for m in &spec.methods {
        tracks.push(Track {
            name: m.name().into(),
            label: m.name().into(),
            kind: "method",
            spp: None,
            seq: Sequence::new(),
        });
    }
    for &n in &stochastic {
        tracks.push(Track {
            name: format!("ss{n}"),
            label: format!("stochastic {n} spp"),
            kind: "stochastic",
            spp: Some(n),
            seq: Sequence::new(),
        });
    }
    for t in &tracks {
        staging.mkdir(&Path::new("frames").join(&t.name))?;
    }
    staging.mkdir(&Path::new("frames").join("side-by-side"))?;

    let (w, h) = spec.size;
    let renders = spec.frames as u64 * tracks.len() as u64;
    let bar = progress(renders, "renders");
    let mut floor = NoiseFloorSum::default();
    let mut flip_floor = 0.0f64;
    let mut exposure = 1.0f32;
    let g = |e: fiberlod_wgpu::GpuError| e.to_string();
    for (i, t) in CameraPath::times(spec.frames).into_iter().enumerate() {
        let sc = spec.path.scene_at(&scene, t);
        let mesh = sc.mesh().map_err(|e| format!("{}: mesh: {e}", spec.scene_path.display()))?;
        let frame = |bake| Frame::new(&sc, &mesh, bake, (w, h));
        let (r, se) =
            reference.supersample(&gpu, &frame(ref_bake), spec.spp, spec.seed, Kernel::Pixel, |_, _| {}).map_err(g)?;
        bar.inc(1);
        if i == 0 {
            exposure = exposure_for(&r);
        }
        floor.push(&r, &se).map_err(|e| e.to_string())?;
        flip_floor +=
            noise_flip_floor(&r, &se, exposure, spec.ppd, spec.seed ^ i as u64).map_err(|e| e.to_string())? as f64;
        let mut images: Vec<Image> = Vec::with_capacity(tracks.len());
        images.push(r.clone());
        for (m, bake) in spec.methods.iter().zip(&bakes) {
            images.push(renderer.render(&gpu, &frame(bake), *m).map_err(g)?);
            bar.inc(1);
        }
        for &n in &stochastic {
            let seed = stochastic_seed(spec.seed, i as u32, n);
            images.push(reference.supersample(&gpu, &frame(ref_bake), n, seed, Kernel::Pixel, |_, _| {}).map_err(g)?.0);
            bar.inc(1);
        }
        let mut ldr = Vec::with_capacity(tracks.len());
        for (track, img) in tracks.iter_mut().zip(&images) {
            let f = flip(img, &r, exposure, spec.ppd).map_err(|e| e.to_string())?.mean_over(&covered(img, &r));
            track.seq.push(img, &r, Some(f)).map_err(|e| e.to_string())?;
            let px = img.to_srgb8(exposure);
            staging.write_png(&Path::new("frames").join(&track.name).join(frame_name(i)), w, h, &px)?;
            ldr.push(px);
        }
        let tiles: Vec<(&str, &[u8])> =
            tracks.iter().zip(&ldr).map(|(t, p)| (t.label.as_str(), p.as_slice())).collect();
        let (gw, gh, px) = grid(&tiles, w, h, grid_columns(tiles.len()));
        staging.write_png(&Path::new("frames").join("side-by-side").join(frame_name(i)), gw, gh, &px)?;
    }
    bar.finish_and_clear();

    let encoder = Encoder::detect();
    let ext = encoder.extension();
    let video_name = |name: &str| format!("{name}.{ext}");
    let mut names: Vec<String> = tracks.iter().map(|t| t.name.clone()).collect();
    names.push("side-by-side".into());
    let bar = progress(names.len() as u64, "videos");
    for name in &names {
        let frames = staging.path().join("frames").join(name);
        encoder.encode(&frames, spec.frames as usize, spec.fps, &staging.path().join(video_name(name)))?;
        bar.inc(1);
    }
    bar.finish_and_clear();

    let noise_floor = floor.finish();
    let sequences: Vec<SequenceReport> = tracks
        .into_iter()
        .map(|t| {
            let scores = t.seq.finish();
            let above = if t.kind == "reference" { 0.0 } else { scores.flicker - noise_floor.flicker };
            SequenceReport {
                video: video_name(&t.name),
                name: t.name,
                kind: t.kind.into(),
                spp: t.spp,
                flicker_above_floor: above,
                scores,
            }
        })
        .collect();
    let report = VideoReport {
        command: spec.command.clone(),
        scene: spec.scene_path.display().to_string(),
        path: spec.path.name().into(),
        frames: spec.frames,
        size: [w, h],
        light: spec.light,
        msaa: scene.render.msaa,
        fps: spec.fps,
        seed: spec.seed,
        ppd: spec.ppd,
        exposure,
        adapter: gpu.to_string(),
        encoder: encoder.describe(),
        reference_spp: spec.spp,
        noise_floor,
        flip_floor: flip_floor / spec.frames as f64,
        sequences,
        side_by_side: video_name("side-by-side"),
        equal_cost,
        equal_cost_notes,
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    staging.write("temporal.json", json.as_bytes())?;
    staging.write("temporal.md", markdown(&report).as_bytes())?;
    let plot = flicker_plot(&report);
    staging.write("flicker.svg", plot.svg().as_bytes())?;
    let (pw, ph, px) = plot.png();
    staging.write_png(Path::new("flicker.png"), pw, ph, &px)?;
    staging.commit()?;
    Ok(report)
}

fn check_spec(spec: &VideoSpec) -> Result<(), String> {
    if !(2..=10_000).contains(&spec.frames) {
        return Err(format!("--frames {}: use 2..=10000 (flicker needs two frames)", spec.frames));
    }
    if !(2..=1 << 16).contains(&spec.spp) {
        return Err(format!("--spp {}: use 2..=65536 samples per pixel (the standard error needs two)", spec.spp));
    }
    if let Some(n) = spec.stochastic.iter().find(|&&n| !(1..=1 << 16).contains(&n)) {
        return Err(format!("--stochastic {n}: use 1..=65536 samples per pixel"));
    }
    if let Some((_, m)) = spec.methods.iter().enumerate().find(|(i, m)| spec.methods[..*i].contains(m)) {
        return Err(format!("--methods: '{m}' is listed twice"));
    }
    if let Some((_, n)) = spec.stochastic.iter().enumerate().find(|(i, n)| spec.stochastic[..*i].contains(n)) {
        return Err(format!("--stochastic: {n} is listed twice"));
    }
    if !(1..=240).contains(&spec.fps) {
        return Err(format!("--fps {}: use 1..=240", spec.fps));
    }
    if !crate::metrics::PPD_RANGE.contains(&spec.ppd) {
        return Err(format!("--ppd {}: use {:?}", spec.ppd, crate::metrics::PPD_RANGE));
    }
    Ok(())
}

/// The stochastic baseline's seed at frame `i` and `n` samples per pixel:
/// fresh for every frame and sample count, and never the reference's.
pub fn stochastic_seed(seed: u64, frame: u32, n: u32) -> u64 {
    let mut r = fiberlod::rng::SplitMix64::new(seed ^ 0x5EED_5EED ^ ((frame as u64) << 20) ^ ((n as u64) << 44));
    r.next_u64()
}

/// Columns of the side-by-side grid: 4 for up to 12 tiles, so that the
/// reference, the five methods and four stochastic baselines make 4, 4, 2.
fn grid_columns(tiles: usize) -> u32 {
    if tiles <= 4 {
        tiles as u32
    } else {
        4
    }
}

/// The output folder, staged beside its target
/// ([`fiberlod::fs::StagedFolder`]), with the PNG writer and the
/// `String` errors of this module.
struct Staging(fiberlod::fs::StagedFolder);

impl Staging {
    fn path(&self) -> &Path {
        self.0.path()
    }

    fn mkdir(&self, rel: &Path) -> Result<(), String> {
        self.0.mkdir(rel).map_err(|e| e.to_string())
    }

    fn write(&self, rel: &str, bytes: &[u8]) -> Result<(), String> {
        self.0.write(Path::new(rel), bytes).map_err(|e| e.to_string())
    }

    fn write_png(&self, rel: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), String> {
        let p = self.0.path().join(rel);
        let bytes = fiberlod::image::encode_rgb8_png(&p, w, h, rgb).map_err(|e| e.to_string())?;
        self.0.write(rel, &bytes).map_err(|e| e.to_string())
    }

    fn commit(self) -> Result<(), String> {
        self.0.commit().map_err(|e| e.to_string())
    }
}

/// `temporal.md`: the table, the reference's floors and vmf's ratios.
pub fn markdown(r: &VideoReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# Temporal stability: {} on the {} path\n", r.scene, r.path);
    let _ = writeln!(
        s,
        "`{}`\n\n{} frames at {}×{}, light: {}, the methods at {}× MSAA, reference {} spp (pixel kernel, seed {}, the same pattern every \
         frame), ꟻLIP at {} ppd and exposure {:.4} (the reference's first frame), on {}. Videos: {}.\n",
        r.command,
        r.frames,
        r.size[0],
        r.size[1],
        serde_json::to_value(r.light).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        r.msaa,
        r.reference_spp,
        r.seed,
        r.ppd,
        r.exposure,
        r.adapter,
        r.encoder
    );
    let _ = writeln!(
        s,
        "| sequence | mean rel. MSE | mean ꟻLIP | flicker | flicker above the reference's floor | of it inside the \
         silhouette |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for q in &r.sequences {
        let flip = q.scores.mean_flip.map(|f| format!("{f:.4}")).unwrap_or_else(|| "–".into());
        let (mse, flicker) = if q.kind == "reference" {
            ("0 (itself)".to_string(), "0 (itself)".to_string())
        } else {
            (format!("{:.3e}", q.scores.mean_rel_mse), format!("{:.3e}", q.scores.flicker))
        };
        let (above, inside) = if q.kind == "reference" {
            ("–".into(), "–".into())
        } else {
            (format!("{:.3e}", q.flicker_above_floor), format!("{:.3e}", q.scores.flicker_inside))
        };
        let name = match q.kind.as_str() {
            "reference" => format!("reference ({} spp)", r.reference_spp),
            "stochastic" => format!("stochastic {} spp", q.spp.unwrap_or(0)),
            _ => q.name.clone(),
        };
        let _ = writeln!(s, "| {name} | {mse} | {flip} | {flicker} | {above} | {inside} |");
    }
    let _ = writeln!(
        s,
        "\nThe reference's own floors, what an exact method would score: relative MSE {:.2e}, flicker {:.2e} \
         (for noise independent from frame to frame), ꟻLIP {:.4}.",
        r.noise_floor.rel_mse, r.noise_floor.flicker, r.flip_floor
    );
    let find = |name: &str| r.sequences.iter().find(|q| q.name == name);
    if let Some(v) = find("vmf") {
        let mut parts = Vec::new();
        for other in ["moments", "toksvig", "ss16"] {
            if let Some(o) = find(other).filter(|o| o.scores.flicker > 0.0) {
                let above = if o.flicker_above_floor > 0.0 && v.flicker_above_floor > 0.0 {
                    format!(", {:.2}× above the floor", v.flicker_above_floor / o.flicker_above_floor)
                } else {
                    String::new()
                };
                parts.push(format!("{:.2}× {}'s{above}", v.scores.flicker / o.scores.flicker, other));
            }
        }
        if !parts.is_empty() {
            let _ = writeln!(s, "\nvmf's flicker is {}.", parts.join("; "));
        }
    }
    s += &equal_cost_markdown(r);
    let _ = writeln!(
        s,
        "\nflicker = mean over steps of mean_px |ΔX − ΔR|² / mean_t mean_px |R|², the relative MSE of the \
         frame-to-frame change against the reference's (docs/EVALUATION.md, \"Temporal stability\")."
    );
    s
}

/// The equal-cost comparison of `temporal.md`: vmf at one shading point
/// against stochastic supersampling of the unfiltered material at vmf's
/// cost, for each measure of that cost.
fn equal_cost_markdown(r: &VideoReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let vmf = r.sequences.iter().find(|q| q.name == "vmf");
    if r.equal_cost.is_empty() && r.equal_cost_notes.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "\nAt equal cost: vmf at one shading point against stochastic supersampling of the unfiltered material \
         with as many samples per pixel as vmf costs naive frames (docs/EVALUATION.md, \"Temporal stability\"):\n"
    );
    if let Some(v) = vmf.filter(|_| !r.equal_cost.is_empty()) {
        let _ = writeln!(
            s,
            "| vmf's cost measured by | vmf / naive | stochastic at | its flicker | vmf's flicker | its mean rel. MSE | \
             vmf's | vmf lower on both |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for e in &r.equal_cost {
            let Some(o) = r.sequences.iter().find(|q| q.kind == "stochastic" && q.spp == Some(e.spp)) else {
                continue;
            };
            let wins = v.scores.flicker < o.scores.flicker && v.scores.mean_rel_mse < o.scores.mean_rel_mse;
            let _ = writeln!(
                s,
                "| {} | {:.1}× | {} spp | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {} |",
                e.measure,
                e.ratio,
                e.spp,
                o.scores.flicker,
                v.scores.flicker,
                o.scores.mean_rel_mse,
                v.scores.mean_rel_mse,
                if wins { "yes" } else { "**no**" }
            );
        }
    }
    for n in &r.equal_cost_notes {
        let _ = writeln!(s, "\n- {n}");
    }
    s
}

/// Each sequence's flicker per step against the frame index.
fn flicker_plot(r: &VideoReport) -> Plot {
    const COLOURS: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];
    let mut series = Vec::new();
    for (i, q) in r.sequences.iter().filter(|q| q.kind != "reference").enumerate() {
        series.push(Series {
            name: q.name.clone(),
            colour: COLOURS[i % COLOURS.len()],
            points: q.scores.flicker_per_step.iter().enumerate().map(|(t, &f)| (t as f64, f)).collect(),
            dashed: false,
        });
    }
    let floor = r.noise_floor.flicker;
    series.push(Series {
        name: "ref. floor".into(),
        colour: [0, 0, 0],
        points: (0..r.frames).map(|t| (t as f64, floor)).collect(),
        dashed: true,
    });
    Plot {
        title: format!(
            "flicker per frame step, {} {}",
            r.path,
            Path::new(&r.scene).file_stem().map(|s| s.to_string_lossy()).unwrap_or_default()
        ),
        x_label: "frame".into(),
        x_ticks: XTicks::Value,
        y_label: "flicker".into(),
        series,
    }
}
