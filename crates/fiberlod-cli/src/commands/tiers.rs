//! `fiberlod tiers`: the budget ladder's accuracy and cost in one table
//! (`fiberlod_eval::tiers`).

use super::common::{parse_size, OrMsg};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

pub const TIERS_ABOUT: &str = "\
The budget ladder: the named shader configurations an engine picks per platform (vmf, desktop, mobile; \
`fiberlod export --tier NAME` writes one), beside naive and moments, in one table: accuracy on `fiberlod demo`'s \
sweep (relative MSE against the exact reference, × the vmf tier's, and the worst mean ꟻLIP), and cost: texture \
memory, layers fetched per pixel (counted by the shader) and frame time over naive's on the scene, and the \
registers, spills, waves per SIMD and ACO's throughput estimate of the exported shader on five AMD chips (RADV \
null devices: apt-get install mesa-vulkan-drivers; no GPU needed).

Example: fiberlod tiers --json tiers.json";

#[derive(Args)]
pub struct TiersArgs {
    /// The scene of the memory, fetch and frame-time columns (its map, material, lights and render settings).
    #[arg(default_value = "scenes/plane-persp.toml")]
    pub scene: PathBuf,
    /// Frame size of the timed frames, WxH.
    #[arg(long, default_value = "480x270", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Timed frames per rung (after one warm-up frame); the median is reported.
    #[arg(long, default_value_t = 3)]
    pub frames: usize,
    /// Image size of the accuracy sweep, in pixels (the demo's is 256).
    #[arg(long, default_value_t = 256)]
    pub sweep_size: u32,
    /// Also write every figure as JSON to this file.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

pub fn run(a: TiersArgs) -> Result<()> {
    fiberlod_eval::output::printing_only(a.json.is_none());
    if let Some(path) = &a.json {
        super::common::require_extension("--json", path, &["json"])?;
    }
    fiberlod_eval::tiers::run(fiberlod_eval::tiers::TiersArgs {
        scene: a.scene,
        size: a.size,
        frames: a.frames,
        sweep_size: a.sweep_size,
        json: a.json,
    })
    .msg()
}
