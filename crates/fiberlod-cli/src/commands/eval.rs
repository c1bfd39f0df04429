//! `fiberlod eval`: the paper-style evaluation, every scene × lighting ×
//! level × method against its reference (run by `fiberlod_eval::eval`).

use super::common::{parse_lods, parse_size, OrMsg};
use anyhow::Result;
use clap::Args;
use fiberlod_eval::eval::{self, report};
use std::path::PathBuf;

pub const EVAL_ABOUT: &str =
    "The paper-style evaluation (EVALUATION.md): the scenes plane-ortho, plane-persp, dress and \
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
    /// the mip reference at 2×2 shading points per pixel: 170 cells, a few minutes on two CPU cores with
    /// lavapipe. Options below override it.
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
    #[arg(short, long = "k", allow_negative_numbers = true)]
    pub k: Option<usize>,
    /// Geometry samples per pixel on the mesh scenes, 1 or 4 (render.msaa: 4× MSAA for every method and the
    /// mip reference, so silhouettes cover their share of the pixel as in the jittered pixel reference).
    #[arg(long, default_value_t = 4)]
    pub msaa: u32,
    /// Shading points per pixel along each axis on the perspective scenes, 1..=4, for every method (render.ssaa:
    /// each frame is drawn at N times its size and box-averaged, so a pixel spanning a fold is shaded at N²
    /// points, each with its own footprint; N² times the cost). The default is the real-time setting, one point;
    /// 4 is the quality comparison [default: 1].
    #[arg(long)]
    pub ssaa: Option<u32>,
    /// Shading points per pixel along each axis of the mip reference, 1..=4: the MIP kernel at N² points per
    /// pixel, each with its own frame, wi and wo, so that it holds the variation over the pixel that one
    /// frame-aware shading point estimates; its --spp samples are spread over them [default: 4; --quick: 2].
    #[arg(long)]
    pub mip_ssaa: Option<u32>,
    /// Frame-aware filtering on the mesh scenes, true or false (render.frame_aware: the shading frame's turn
    /// across each pixel folded into every method's statistics; docs/MATH.md §10).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub frame_aware: bool,
    /// vmf's seven lobe-conditioned nodes near the fibre azimuth's swing on the mesh scenes, true or false
    /// (render.swing_nodes; docs/MATH.md §5.6): better at grazing back light, about +65 % on vmf's lavapipe frame.
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    pub swing_nodes: bool,
    /// The temporal section (`fiberlod video` on the dress and plane-persp, front- and back-lit, dolly and
    /// orbit): frames per path, 0 for none [default: 32; --quick: 8].
    #[arg(long)]
    pub temporal_frames: Option<u32>,
    /// The temporal section's frame size WxH [default: 320x180; --quick: 96x54].
    #[arg(long, value_parser = parse_size)]
    pub temporal_size: Option<(u32, u32)>,
    /// The temporal section's reference samples per pixel [default: 256; --quick: 32].
    #[arg(long)]
    pub temporal_spp: Option<u32>,
    /// index.html embeds the images as data URIs while their files total at most this many MB, else links
    /// them (a report option: it does not enter params.json, and changing it recomputes nothing).
    #[arg(long, default_value_t = report::EMBED_MB)]
    pub embed_mb: f64,
    /// Discard the records in DIR (cells/, images/, sheets/, plots/, results, index.html) and start over.
    #[arg(long)]
    pub fresh: bool,
}

pub fn run(a: EvalArgs) -> Result<()> {
    eval::run(eval::EvalArgs {
        quick: a.quick,
        output: a.output,
        scenes: a.scenes,
        methods: a.methods,
        configs: a.configs,
        lods: a.lods,
        distances: a.distances,
        spp: a.spp,
        size: a.size,
        seed: a.seed,
        frames: a.frames,
        taps: a.taps,
        anisotropy: a.anisotropy,
        k: a.k,
        msaa: a.msaa,
        ssaa: a.ssaa,
        mip_ssaa: a.mip_ssaa,
        frame_aware: a.frame_aware,
        swing_nodes: a.swing_nodes,
        temporal_frames: a.temporal_frames,
        temporal_size: a.temporal_size,
        temporal_spp: a.temporal_spp,
        embed_mb: a.embed_mb,
        fresh: a.fresh,
    })
    .msg()
}
