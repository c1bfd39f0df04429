//! `fiberlod bench`: every method's GPU frame time on a scene and its ratio
//! to naive, the layers its shader fetches per pixel, its texture memory
//! and texture-rate floor on named GPUs, and vmf under 1 and 8 lights (run
//! by `fiberlod_eval::bench`).
//! vmf against stochastic supersampling is `fiberlod video`'s temporal table.

use super::common::{parse_size, OrMsg};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene file (TOML), e.g. scenes/plane-persp.toml (with --isa: optional, for its K and render settings).
    #[arg(required_unless_present = "isa")]
    pub scene: Option<PathBuf>,
    /// Instead of timing frames: compile every method's mesh-pass and exported fragment shader with AMD's
    /// production compiler (ACO) on RADV null devices for gfx1100, navi21, navi10, vega10 and polaris10, and
    /// print instructions, registers, spills, scratch, waves per SIMD and ACO's latency and throughput
    /// estimates, with ratios to naive, and vmf's mesh pass for 1 and 8 lights (needs Mesa's RADV: apt-get
    /// install mesa-vulkan-drivers; no GPU).
    #[arg(long)]
    pub isa: bool,
    /// Frame size for the frame times, WxH.
    #[arg(long, default_value = "1920x1080", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Timed frames per method (after one warm-up frame); the median is reported.
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// Texture storage of the bakes: f16 (rgba16float) or f32 (rgba32float, needs FLOAT32_FILTERABLE).
    #[arg(long, default_value = "f16")]
    pub storage: fiberlod_wgpu::bake_texture::Storage,
    /// Texture layout of the bakes: compact (levels 0-1 read from level 0's tangents and cluster ids,
    /// docs/MATH.md §4.5) or full (every MIP level of every statistic); vmf is also timed in the other one
    /// [default: compact for vmf-paper and vmf, full for the baselines and for maps under 4×4].
    #[arg(long)]
    pub layout: Option<fiberlod_wgpu::bake_texture::Layout>,
    /// Also write every table as JSON to this file (one object per method under "methods").
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

pub fn run(a: BenchArgs) -> Result<()> {
    fiberlod_eval::output::printing_only(a.json.is_none());
    if let Some(path) = &a.json {
        super::common::require_extension("--json", path, &["json"])?;
    }
    if a.isa {
        return fiberlod_eval::isa::run(fiberlod_eval::isa::IsaArgs { scene: a.scene, json: a.json }).msg();
    }
    let scene = a.scene.expect("clap requires SCENE without --isa");
    fiberlod_eval::bench::run(fiberlod_eval::bench::BenchArgs {
        scene,
        size: a.size,
        frames: a.frames,
        storage: a.storage,
        layout: a.layout,
        json: a.json,
    })
    .msg()
}
