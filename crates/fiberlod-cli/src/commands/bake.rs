//! `fiberlod bake`: a tangent map baked into cluster, mean and moment pyramids (a `.flbake` file).

use super::common::OrMsg;
use super::common::{err_opt, prepare_output_as, MapSource, K_FLAG};
use anyhow::Result;
use clap::Args;
use fiberlod::bake::{file as bakefile, Bake, BakeOptions, ClusterMode};
use fiberlod_scene::texture::load_map;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct BakeArgs {
    #[command(flatten)]
    pub source: MapSource,
    /// Number of clusters K (1..=64).
    #[arg(short, long = "k", default_value_t = 16, allow_negative_numbers = true)]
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

pub fn run(a: BakeArgs) -> Result<()> {
    prepare_output_as("-o", &a.output, &["flbake"])?;
    let map = load_map(&a.source.map).msg()?;
    let opts = BakeOptions { k: a.k, mode: a.clusters, covariance: !a.no_covariance, seed: a.seed };
    opts.validate().map_err(err_opt(K_FLAG))?;
    map.require_pow2_square(Path::new(&a.source.map))?;
    let t0 = std::time::Instant::now();
    let b = Bake::new(&map, opts)?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let (w, h) = (map.width(), map.height());
    // The bake holds level 0 itself: the map's memory can go before the file is written.
    drop(map);
    bakefile::save(&b, &a.output)?;
    fiberlod_eval::outln!(
        "baked {} ({w}×{h}, K = {}, {} clusters, covariance {}, yarn colour {}) in {ms:.1} ms → {}",
        a.source.map,
        b.k(),
        b.options.mode.name(),
        if b.has_covariance() { "yes" } else { "no" },
        if b.has_colour() { "yes" } else { "no" },
        a.output.display()
    );
    Ok(())
}
