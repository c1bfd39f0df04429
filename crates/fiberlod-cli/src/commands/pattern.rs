//! `fiberlod pattern`: a procedural tangent map and its false-colour preview.

use super::common::{err_opt, prepare_output, sibling, PATTERN_FLAGS};
use anyhow::Result;
use clap::Args;
use fiberlod::fs::Batch;
use fiberlod::texture::{generate, Pattern, PatternParams};
use std::path::PathBuf;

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

pub fn run(a: PatternArgs) -> Result<()> {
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
    let preview = a.preview.clone().unwrap_or_else(|| sibling(&a.output, "preview.png"));
    prepare_output(&a.output)?;
    prepare_output(&preview)?;
    let map = generate(a.pattern, &p).map_err(err_opt(PATTERN_FLAGS))?;
    // The map and its preview, both or neither.
    let mut out = Batch::new();
    out.stage(&a.output, &map.encode(&a.output)?)?;
    out.stage(&preview, &map.encode_preview(&preview)?)?;
    out.commit()?;
    fiberlod_eval::outln!(
        "wrote {} ({}×{}, coverage {:.3}) and preview {}",
        a.output.display(),
        map.width(),
        map.height(),
        map.coverage_mean(),
        preview.display()
    );
    Ok(())
}
