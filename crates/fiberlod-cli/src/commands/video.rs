//! `fiberlod video`: a camera path rendered for every method, a per-frame
//! reference and stochastic supersampling; videos, frames and the temporal
//! table (`fiberlod_eval::video_study`).

use super::common::parse_size;
use anyhow::Result;
use clap::Args;
use fiberlod::Method;
use fiberlod_eval::video_study::{self, LightChoice, VideoSpec};
use fiberlod_scene::camera_path::CameraPath;
use fiberlod_scene::scene_file::{one_of, RenderSpec, SceneFile};
use std::path::PathBuf;

pub const VIDEO_ABOUT: &str = "Renders a camera path (dolly: out to 8× the scene's distance and back; orbit: \
a full turn around the target) for every method, for a per-frame supersampled reference (the same sample pattern \
in every frame) and for stochastic supersampling with fresh samples every frame, then writes into the output \
folder: one video per sequence and a side-by-side video (H.264 MP4 through ffmpeg where it is installed, else \
animated PNG), every frame as PNG (frames/<sequence>/), temporal.json and temporal.md (per sequence the mean \
per-frame relative MSE and ꟻLIP against the reference, and the flicker: the relative MSE of the frame-to-frame \
change against the reference's, docs/EVALUATION.md) and flicker.svg/.png (flicker against time). The folder is \
written whole or not at all.\n\nAt equal cost: before the path, the run measures vmf's cost over naive's (frame time \
on this device, and ACO's throughput estimate of the two mesh passes on navi21 where Mesa's RADV is installed) and \
adds stochastic supersampling at that many samples per pixel; temporal.md ends with vmf against it.\n\nExample: fiberlod video scenes/dress.toml --path dolly --light back -o dress-dolly (the dress: 5 min on lavapipe)";

#[derive(Args)]
pub struct VideoArgs {
    /// Scene file (TOML), e.g. scenes/dress.toml.
    pub scene: PathBuf,
    /// Camera path: dolly (out to 8× the scene's distance and back, geometrically) or orbit (one turn around the
    /// target).
    #[arg(long, default_value = "dolly")]
    pub path: CameraPath,
    /// Frames along the path; it loops, so the last frame steps back to the first.
    #[arg(long, default_value_t = 32)]
    pub frames: u32,
    /// Frame size WxH.
    #[arg(long, value_parser = parse_size, default_value = "320x180")]
    pub size: (u32, u32),
    /// Methods, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "naive,toksvig,moments,vmf-paper,vmf")]
    pub methods: Vec<Method>,
    /// Samples per pixel of the per-frame reference.
    #[arg(long, default_value_t = 256)]
    pub spp: u32,
    /// Stochastic supersampling baselines: samples per pixel, comma-separated, fresh samples every frame
    /// (`none` for none).
    #[arg(long, value_parser = parse_spp_list, default_value = "1,4,16,64")]
    pub stochastic: SppList,
    /// Light: scene (the scene file's lights), front or back (the evaluation's directional light of the scene's
    /// camera, docs/EVALUATION.md; fixed in the world along the path).
    #[arg(long, default_value = "scene")]
    pub light: LightChoice,
    /// Geometry samples per pixel of the methods, 1 or 4 (4× MSAA, against the silhouette's aliasing, as eval
    /// uses; the reference and the stochastic baselines jitter over the pixel instead).
    #[arg(long, default_value_t = 4)]
    pub msaa: u32,
    /// Frames per second of the videos.
    #[arg(long, default_value_t = 24)]
    pub fps: u32,
    /// Seed of the reference's and the stochastic baselines' samples; recorded in temporal.json.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// ꟻLIP's pixels per degree of visual angle.
    #[arg(long, default_value_t = fiberlod_eval::metrics::DEFAULT_PPD)]
    pub ppd: f32,
    /// Output folder (replaced if it holds an earlier video's output).
    #[arg(short, long, default_value = "video")]
    pub output: PathBuf,
}

pub fn run(a: VideoArgs) -> Result<()> {
    let mut scene = SceneFile::load(&a.scene).map_err(anyhow::Error::msg)?;
    scene.render.msaa = one_of("--msaa", a.msaa, &RenderSpec::MSAA).map_err(anyhow::Error::msg)?;
    let spec = VideoSpec {
        scene_path: a.scene,
        scene,
        path: a.path,
        frames: a.frames,
        size: a.size,
        methods: a.methods,
        spp: a.spp,
        stochastic: a.stochastic.0,
        light: a.light,
        fps: a.fps,
        seed: a.seed,
        ppd: a.ppd,
        output: a.output.clone(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let report = video_study::run(&spec).map_err(anyhow::Error::msg)?;
    fiberlod_eval::output::write_stdout_block(&video_study::markdown(&report));
    fiberlod_eval::outln!(
        "wrote {} (videos: {}, side by side: {})",
        a.output.display(),
        report.encoder,
        report.side_by_side
    );
    Ok(())
}

/// `--stochastic`'s samples-per-pixel list.
#[derive(Clone, Debug)]
pub struct SppList(Vec<u32>);

fn parse_spp_list(s: &str) -> Result<SppList, String> {
    if s.is_empty() || s == "none" {
        return Ok(SppList(Vec::new()));
    }
    s.split(',')
        .map(|v| v.trim().parse::<u32>().map_err(|_| format!("'{v}' is not a sample count (or use none)")))
        .collect::<Result<_, _>>()
        .map(SppList)
}
