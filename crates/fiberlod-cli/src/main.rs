//! `fiberlod`: bake tangent maps, render the plane-ortho scene with every
//! filter, and measure them against the exact reference.

mod bench;
mod commands;
mod eval;
mod output;
mod plot;
mod report;

use clap::{Args, Parser, Subcommand};
use fiberlod_core::bake::ClusterMode;
use fiberlod_core::bcsdf::Preset;
use fiberlod_core::tangent_map::Pattern;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fiberlod",
    version,
    about = "Far-field fiber BCSDF filtering with vMF tangent mixtures (Wei & Song 2025)",
    long_about = "fiberlod filters a fiber BCSDF (R, TT and D lobes) jointly with a tangent map, so that \
knitted and woven cloth shade correctly at every level of detail. It bakes tangent maps into linear \
MIP-mapped vMF cluster statistics, renders them with five filters, and scores every filter against an \
exact reference.\n\nStart with `fiberlod demo`."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a procedural tangent map (knit, plain, twill or satin) and a false-colour preview.
    Pattern(PatternArgs),
    /// Bake a tangent map into cluster, mean and moment pyramids (a .flbake file).
    Bake(BakeArgs),
    /// Validate a tangent map (.png/.exr) or bake file (.flbake) and print what it holds.
    Inspect(InspectArgs),
    /// Render the plane-ortho scene with one method; writes linear EXR and sRGB PNG.
    RenderOrtho(RenderArgs),
    /// Sweep pattern × configuration × LoD × method against the exact reference.
    Compare(CompareArgs),
    /// Run a default comparison on knit and plain weave, print the summary and write images.
    Demo(DemoArgs),
    /// Measure the per-cluster integral F(μ, κ) of vmf and vmf-paper against brute-force quadrature.
    CheckLobes(CheckLobesArgs),
    /// Ablation of vmf's parts: cluster placement, widening, covariance, sigma points and K.
    Ablate(AblateArgs),
    /// Score one linear EXR against another: MSE, relative MSE and mean ꟻLIP, optionally the ꟻLIP map.
    Diff(DiffArgs),
    /// Render a scene file (mesh, camera, lights, material, map) on the GPU; writes EXR and PNG.
    Render(SceneRenderArgs),
    /// GPU frame times of every method on a scene, their ratio to naive, and vmf's equal-error speedup.
    Bench(BenchArgs),
    /// The paper-style evaluation: every scene × lighting × level × method against its reference, with
    /// tables, images, figure sheets, plots and an HTML report. Resumable.
    #[command(long_about = EVAL_ABOUT)]
    Eval(EvalArgs),
}

const EVAL_ABOUT: &str = "The paper-style evaluation (EVALUATION.md): the scenes plane-ortho, plane-persp, dress and \
tablecloth × front and back lighting × level × the methods naive, toksvig, moments, vmf-paper and vmf, each cell \
rendered on the GPU and scored against its reference.

- plane-ortho: the light/view configurations F1–F4 (front) and B1–B4 (back) at exact LoDs (a pixel covers 2^L × 2^L \
texels), against the exact CPU reference.
- plane-persp, dress, tablecloth: one directional light from the camera's side (front) or from behind the cloth along \
the line of sight (back, forward scattering), at camera distances d × the scene file's (plane-persp multiplies its \
tiling by d instead, the same image on an unbounded plane), against a supersampled GPU reference (--spp, stratified \
over the pixel box) with its per-pixel standard error.

Writes into -o DIR: params.json, cells/<id>.json and images/<id>.{exr,png} (+ _flip.png ꟻLIP map) per cell, \
the references, results.json/.csv/.md, sheets/ (rows: level; columns: reference, methods, ꟻLIP maps; zoomed insets), \
plots/ (relative MSE against level, log scale, SVG and PNG) and index.html (sortable table, sheets, plots, and a \
slide/flip comparison of any cell with its reference).

A rerun into the same DIR with the same parameters skips every recorded cell; with other parameters it is refused \
unless --fresh is given. Seeds are fixed (--seed) and written into the outputs.";

#[derive(Args)]
pub struct EvalArgs {
    /// Reduced sweep for CI: 128x96 images, 128 spp, LoDs 0,2,4,6, configurations F1,F3,B1,B3, distances 1,2,4,
    /// 2×2 shading points per pixel: 170 cells, a few minutes on two CPU cores with lavapipe. Options below
    /// override it.
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/eval")]
    pub output: PathBuf,
    /// Scenes, comma-separated: plane-ortho, plane-persp, dress, tablecloth [default: all].
    #[arg(long, value_delimiter = ',')]
    pub scenes: Option<Vec<String>>,
    /// Methods, comma-separated: naive, toksvig, moments, vmf-paper, vmf [default: all].
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// plane-ortho configurations, comma-separated (F1–F4, B1–B4) [default: all; --quick: F1,F3,B1,B3].
    #[arg(long, value_delimiter = ',')]
    pub configs: Option<Vec<String>>,
    /// plane-ortho LoDs, comma-separated; ranges like 0-7 allowed [default: 0-7; --quick: 0,2,4,6].
    #[arg(long, value_parser = parse_lods)]
    pub lods: Option<std::vec::Vec<f32>>,
    /// Camera distance factors of the other scenes, comma-separated [default: 1,2,4,8; --quick: 1,2,4].
    #[arg(long, value_delimiter = ',')]
    pub distances: Option<Vec<f32>>,
    /// Samples per pixel of the supersampled reference [default: 1024; --quick: 128].
    #[arg(long)]
    pub spp: Option<u32>,
    /// Image size WxH (or N) for every scene [default: 320x240; --quick: 128x96].
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Seed of the bakes' k-means and of the references' jitter; recorded in the outputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Timed frames per cell after one warm-up; the median is reported (`fiberlod bench` times the scene files
    /// over more frames).
    #[arg(long, default_value_t = 3)]
    pub frames: usize,
    /// Footprint taps per pixel, or per anisotropic piece, on the perspective scenes, 1 or 4 (render.taps: 2×2
    /// quarters, each filtered at its own finer LoD, for every method and the mip reference; four times the
    /// cost).
    #[arg(long, default_value_t = 1)]
    pub taps: u32,
    /// Anisotropic filtering on the perspective scenes: up to N pieces along each pixel's footprint, as many as
    /// its length over its width, each taking --taps lookups (render.anisotropy), for every method and the mip
    /// reference; 1 turns it off [default: 16].
    #[arg(long)]
    pub anisotropy: Option<u16>,
    /// Clusters per texel K of every vMF bake, 1..=64 [default: each scene file's texture.k: 16, the silk
    /// tablecloth 32].
    #[arg(long)]
    pub k: Option<usize>,
    /// Geometry samples per pixel on the mesh scenes, 1 or 4 (render.msaa: 4× MSAA for every method and the
    /// mip reference, so silhouettes cover their share of the pixel as in the jittered pixel reference).
    #[arg(long, default_value_t = 4)]
    pub msaa: u32,
    /// Shading points per pixel along each axis on the perspective scenes, 1..=4 (render.ssaa: each frame is drawn
    /// at N times its size and box-averaged, so a pixel spanning a fold is shaded at N² points, each with its own
    /// footprint, for every method and the mip reference; N² times the cost) [default: 4; --quick: 2].
    #[arg(long)]
    pub ssaa: Option<u32>,
    /// index.html embeds the images as data URIs while their files total at most this many MB, else links
    /// them (a report option: it does not enter params.json, and changing it recomputes nothing).
    #[arg(long, default_value_t = report::EMBED_MB)]
    pub embed_mb: f64,
    /// Discard the records in DIR (cells/, images/, sheets/, plots/, results, index.html) and start over.
    #[arg(long)]
    pub fresh: bool,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Scene file (TOML), e.g. scenes/plane-persp.toml.
    pub scene: PathBuf,
    /// Frame size for the frame times, WxH.
    #[arg(long, default_value = "1920x1080", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Timed frames per method (after one warm-up frame); the median is reported.
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// Image size for the equal-error comparison (every reference sample is a full pass).
    #[arg(long, default_value = "480x270", value_parser = parse_size)]
    pub eq_size: (u32, u32),
    /// Samples per pixel of the reference that stands in for the truth (two independent halves, so that its own
    /// error is measured and taken off vmf's).
    #[arg(long, default_value_t = 1024)]
    pub truth_spp: u32,
    /// Reference kernel for the equal-error comparison: pixel (each pixel's box on screen) or mip (the trilinear
    /// lookup's kernel, which isolates the filter's error) [default: both].
    #[arg(long)]
    pub kernel: Option<fiberlod_gpu::render::Kernel>,
    /// Texture storage of the bakes: f16 (rgba16float) or f32 (rgba32float, needs FLOAT32_FILTERABLE).
    #[arg(long, default_value = "f16")]
    pub storage: fiberlod_gpu::bake_gpu::Storage,
}

#[derive(Args)]
pub struct SceneRenderArgs {
    /// Scene file (TOML), e.g. scenes/dress.toml.
    pub scene: PathBuf,
    /// Method: reference (supersampled), naive, toksvig, moments, vmf-paper or vmf [default: the scene's].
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
    pub kernel: fiberlod_gpu::render::Kernel,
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
    /// Output linear EXR; a tonemapped PNG is written beside it.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
}

/// Where a tangent map comes from.
#[derive(Args, Clone)]
pub struct MapSource {
    /// Tangent map: a .png/.exr file, or `builtin:knit|plain|twill|satin` for a default procedural map.
    #[arg(value_name = "MAP")]
    pub map: String,
}

#[derive(Args)]
pub struct PatternArgs {
    /// Which pattern: knit (stockinette), plain, twill or satin.
    pub pattern: Pattern,
    /// Output tangent map: .png (16-bit, t = 2·rgb − 1, coverage in alpha) or .exr (float).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Tile resolution in texels (a power of two ≥ 8).
    #[arg(long, default_value_t = 256)]
    pub resolution: u32,
    /// Pattern cells across the tile [default: 4 for knit, 8 for woven].
    #[arg(long)]
    pub repeats: Option<u32>,
    /// Yarn width as a fraction of the yarn pitch, in (0, 1]; the rest is gap (coverage 0).
    #[arg(long)]
    pub yarn_width: Option<f32>,
    /// Ply/fiber twist angle around the yarn axis, in degrees.
    #[arg(long)]
    pub twist: Option<f32>,
    /// Knit loop dip out of the plane, or woven crimp angle, in degrees.
    #[arg(long)]
    pub dip: Option<f32>,
    /// Seed of the pattern's small deterministic jitter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the false-colour preview PNG [default: OUTPUT with .preview.png].
    #[arg(long)]
    pub preview: Option<PathBuf>,
}

#[derive(Args)]
pub struct BakeArgs {
    #[command(flatten)]
    pub source: MapSource,
    /// Number of clusters K (1..=64).
    #[arg(short, default_value_t = 16, allow_negative_numbers = true)]
    pub k: usize,
    /// Cluster directions: fixed (spherical Fibonacci, as in the paper) or adaptive (seeded spherical k-means).
    #[arg(long, default_value = "adaptive")]
    pub clusters: ClusterMode,
    /// Do not store per-cluster second moments (halves the size; vmf then uses isotropic spreads).
    #[arg(long)]
    pub no_covariance: bool,
    /// Seed of the k-means initialisation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output bake file (.flbake).
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Args)]
pub struct DiffArgs {
    /// The image to score (linear EXR), e.g. a cell of `fiberlod eval`.
    pub test: PathBuf,
    /// The reference (linear EXR) of the same size.
    pub reference: PathBuf,
    /// Also write the ꟻLIP error map (magma PNG) here.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// ꟻLIP's viewing condition in pixels per degree.
    #[arg(long, default_value_t = fiberlod_core::metrics::DEFAULT_PPD)]
    pub ppd: f32,
}

#[derive(Args)]
pub struct InspectArgs {
    /// A tangent map (.png/.exr) or bake file (.flbake).
    pub file: PathBuf,
}

#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub source: MapSource,
    /// Method: reference, naive, toksvig, moments, vmf-paper, vmf (or vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu).
    #[arg(short, long, default_value = "vmf")]
    pub method: String,
    /// A standard light/view configuration: F1–F4 (front) or B1–B4 (back).
    #[arg(long, default_value = "B1", conflicts_with_all = ["wi", "wo"])]
    pub config: String,
    /// Light direction as θ,φ in degrees (θ from the normal; > 90 lights from behind). Needs --wo.
    #[arg(long, value_parser = parse_angles, requires = "wo")]
    pub wi: Option<(f32, f32)>,
    /// View direction as θ,φ in degrees. Needs --wi.
    #[arg(long, value_parser = parse_angles, requires = "wi")]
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
    #[arg(short, default_value_t = 16, allow_negative_numbers = true)]
    pub k: usize,
    /// Use this bake instead of baking MAP on the fly (its clusters must suit the method).
    #[arg(long)]
    pub bake: Option<PathBuf>,
    /// Material preset: demo, silk, cotton, polyester, fleece, gabardine.
    #[arg(long, default_value = "demo")]
    pub material: Preset,
    /// Output linear EXR; a tonemapped PNG is written beside it.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
}

#[derive(Args, Clone)]
pub struct SweepArgs {
    /// Patterns, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "knit,plain")]
    pub patterns: Vec<Pattern>,
    /// Configurations, comma-separated (F1–F4, B1–B4).
    #[arg(long, value_delimiter = ',', default_value = "F1,F2,F3,F4,B1,B2,B3,B4")]
    pub configs: Vec<String>,
    /// LoDs, comma-separated; ranges like 0-7 allowed.
    #[arg(long, default_value = "0-7", value_parser = parse_lods)]
    pub lods: std::vec::Vec<f32>,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Clusters K for vmf (adaptive) and vmf-paper (fixed).
    #[arg(short, default_value_t = 16, allow_negative_numbers = true)]
    pub k: usize,
    /// Seed for patterns and k-means; recorded in the outputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Material preset.
    #[arg(long, default_value = "demo")]
    pub material: Preset,
}

#[derive(Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// Methods, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "naive,toksvig,moments,vmf-paper,vmf")]
    pub methods: Vec<fiberlod_core::filter::Method>,
    /// Also write every cell's EXR, PNG and ꟻLIP error map (large).
    #[arg(long)]
    pub images: bool,
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/compare")]
    pub output: PathBuf,
}

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/demo")]
    pub output: PathBuf,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
}

#[derive(Args)]
pub struct CheckLobesArgs {
    /// Quasi-Monte Carlo samples per brute-force integral.
    #[arg(long, default_value_t = 1 << 17)]
    pub samples: usize,
    /// Random (μ, wi, wo) triples per (κ, β) pair; a quarter are grazing.
    #[arg(long, default_value_t = 48)]
    pub angles: usize,
    /// Seed of the angle sweep.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Filters to check, comma-separated (vmf-paper, vmf, or a variant: vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu).
    #[arg(long, value_delimiter = ',', default_value = "vmf-paper,vmf")]
    pub methods: Vec<String>,
    /// Also write every case as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Args)]
pub struct AblateArgs {
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/ablate")]
    pub output: PathBuf,
}

fn parse_pair(s: &str) -> Result<(f32, f32), String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("expected two numbers 'a,b', got '{s}'"))?;
    let num = |x: &str| x.trim().parse::<f32>().map_err(|_| format!("'{x}' is not a number"));
    let (a, b) = (num(a)?, num(b)?);
    if !a.is_finite() || !b.is_finite() {
        return Err(format!("'{s}' is not finite"));
    }
    Ok((a, b))
}

fn parse_angles(s: &str) -> Result<(f32, f32), String> {
    let (t, p) = parse_pair(s)?;
    if !(0.0..=180.0).contains(&t) {
        return Err(format!("θ = {t}° is outside 0..=180"));
    }
    Ok((t, p))
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).unwrap_or((s, s));
    let num = |x: &str| match x.trim().parse::<u32>() {
        Ok(v) if (1..=16384).contains(&v) => Ok(v),
        _ => Err(format!("'{x}' is not a size in 1..=16384")),
    };
    Ok((num(w)?, num(h)?))
}

fn parse_lods(s: &str) -> Result<Vec<f32>, String> {
    let mut out = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        if let Some((a, b)) = part.split_once('-').filter(|(a, _)| !a.is_empty()) {
            let (a, b) = (
                a.parse::<u32>().map_err(|_| format!("bad LoD range '{part}'"))?,
                b.parse::<u32>().map_err(|_| format!("bad LoD range '{part}'"))?,
            );
            if a > b {
                return Err(format!("empty LoD range '{part}'"));
            }
            out.extend((a..=b).map(|l| l as f32));
        } else {
            let l = part.parse::<f32>().map_err(|_| format!("'{part}' is not a LoD"))?;
            if l.is_nan() || l < 0.0 {
                return Err(format!("LoD {l} is below 0"));
            }
            out.push(l);
        }
    }
    Ok(out)
}

/// A clap usage error as one line: the message, its indented list items
/// (joined with commas) and tips (after semicolons), without the usage
/// synopsis and the "For more information" footer.
fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut out = String::new();
    let mut in_list = false;
    for line in text.lines() {
        let l = line.trim();
        if l.is_empty() {
            in_list = false;
            continue;
        }
        if l.starts_with("Usage:") || l.starts_with("For more information") {
            break;
        }
        if out.is_empty() {
            out.push_str(l);
        } else if out.ends_with(':') {
            out.push(' ');
            out.push_str(l);
            in_list = true;
        } else if in_list {
            out.push_str(", ");
            out.push_str(l);
        } else {
            out.push_str("; ");
            out.push_str(l);
        }
    }
    if out.starts_with("error: ") {
        out
    } else {
        format!("error: {out}")
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            // --help, --version and a bare `fiberlod` print their text as clap does.
            if !e.use_stderr() || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                e.exit();
            }
            eprintln!("{}", one_line(&e));
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    let result = match cli.command {
        Command::Pattern(a) => commands::pattern(a),
        Command::Bake(a) => commands::bake(a),
        Command::Inspect(a) => commands::inspect(a),
        Command::RenderOrtho(a) => commands::render_ortho(a),
        Command::Compare(a) => commands::compare(a),
        Command::Demo(a) => commands::demo(a),
        Command::CheckLobes(a) => commands::check_lobes(a),
        Command::Ablate(a) => commands::ablate(a),
        Command::Diff(a) => commands::diff(a),
        Command::Render(a) => commands::render(a),
        Command::Bench(a) => bench::run(a),
        Command::Eval(a) => eval::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
