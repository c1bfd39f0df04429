//! `fiberlod inspect`: what a tangent map or a bake file holds.

use anyhow::{anyhow, Result};
use clap::Args;
use fiberlod::bake::file as bakefile;
use fiberlod::TangentMap;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct InspectArgs {
    /// A tangent map (.png/.exr) or bake file (.flbake).
    pub file: PathBuf,
}

pub fn run(a: InspectArgs) -> Result<()> {
    let ext = a.file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "flbake" => inspect_bake(&a.file),
        "png" | "exr" => inspect_map(&a.file),
        "" => Err(anyhow!(
            "{}: the file has no extension (expected a tangent map .png/.exr or a bake .flbake)",
            a.file.display()
        )),
        _ => Err(anyhow!(
            "{}: unknown file type '.{ext}' (expected a tangent map .png/.exr or a bake .flbake)",
            a.file.display()
        )),
    }
}

fn inspect_map(path: &Path) -> Result<()> {
    let (map, report) = TangentMap::load_with_report(path)?;
    let n = map.texels().len() as f32;
    let covered: Vec<_> = map.texels().iter().filter(|t| t.c > 0.0).collect();
    let out_of_plane = covered.iter().filter(|t| t.t.z.abs() > 0.2).count() as f32 / covered.len().max(1) as f32;
    let mean_z = covered.iter().map(|t| t.t.z.abs()).sum::<f32>() / covered.len().max(1) as f32;
    fiberlod_eval::outln!("tangent map {}", path.display());
    fiberlod_eval::outln!("  size            {}×{}", map.width(), map.height());
    let pow2 = map.width() == map.height() && map.width().is_power_of_two();
    fiberlod_eval::outln!(
        "  bakeable        {}",
        if pow2 { "yes (square power of two)" } else { "no: not a square power of two" }
    );
    fiberlod_eval::outln!(
        "  coverage        mean {:.4}, {:.1}% of texels have fiber",
        map.coverage_mean(),
        100.0 * covered.len() as f32 / n
    );
    fiberlod_eval::outln!(
        "  tangents        mean |z| {mean_z:.3}, {:.1}% tilted more than 11.5° out of plane",
        100.0 * out_of_plane
    );
    fiberlod_eval::outln!(
        "  renormalised    {} tangents (largest length error {:.4})",
        report.renormalised,
        report.max_length_error
    );
    Ok(())
}

fn inspect_bake(path: &Path) -> Result<()> {
    let b = bakefile::load(path)?;
    let top = b.levels.last().expect("validated pyramid");
    fiberlod_eval::outln!("bake {} (format version {})", path.display(), bakefile::VERSION);
    fiberlod_eval::outln!("  size            {}×{}, {} levels", b.levels[0].width, b.levels[0].height, b.levels.len());
    fiberlod_eval::outln!("  clusters        K = {}, {} (seed {})", b.k(), b.options.mode.name(), b.options.seed);
    fiberlod_eval::outln!("  covariance      {}", if b.has_covariance() { "yes" } else { "no" });
    fiberlod_eval::outln!("  coverage        mean {:.4}", top.mean[0][3]);
    fiberlod_eval::outln!("  cluster  direction (x, y, z)          occupancy   mean |r̄| (κ)");
    let total = top.mean[0][3].max(1e-30);
    for (j, d) in b.dirs.iter().enumerate() {
        let cl = top.clusters[j];
        let occ = cl[3] / total;
        let (rlen, kappa) = if cl[3] > 0.0 {
            let r = glam::Vec3::new(cl[0], cl[1], cl[2]).length() / cl[3];
            (r, fiberlod::vmf::kappa_from_r(r))
        } else {
            (0.0, 0.0)
        };
        fiberlod_eval::outln!(
            "  {j:>7}  ({:>6.3}, {:>6.3}, {:>6.3})   {:>8.2}%   {rlen:.4} ({kappa:.1})",
            d.x,
            d.y,
            d.z,
            100.0 * occ
        );
    }
    Ok(())
}
