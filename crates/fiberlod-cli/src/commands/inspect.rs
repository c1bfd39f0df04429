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
    let top = b.dense_level(b.levels.len() - 1);
    fiberlod_eval::outln!("bake {} (format version {})", path.display(), bakefile::VERSION);
    fiberlod_eval::outln!("  size            {}×{}, {} levels", b.levels[0].width, b.levels[0].height, b.levels.len());
    fiberlod_eval::outln!("  clusters        K = {}, {} (seed {})", b.k(), b.options.mode.name(), b.options.seed);
    fiberlod_eval::outln!("  covariance      {}", if b.has_covariance() { "yes" } else { "no" });
    fiberlod_eval::outln!("  coverage        mean {:.4}", top.mean[0][3]);
    print_layouts(&b);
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

fn mib(bytes: u64) -> String {
    format!("{:.2} MiB", bytes as f64 / f64::from(1u32 << 20))
}

/// The bake's compact storage and the GPU's texture layout, with their bytes.
fn print_layouts(b: &fiberlod::bake::Bake) {
    use fiberlod::bake::gpu_layout::LayerLayout;
    use fiberlod::bake::DENSE_FROM;
    use fiberlod::filter::Method;
    let last = b.levels.len() - 1;
    let dense = if last >= DENSE_FROM {
        format!("levels {DENSE_FROM}–{last}: every statistic")
    } else {
        "no level stores every statistic".into()
    };
    fiberlod_eval::outln!(
        "  stored          level 0: (t, c) as f32 and a cluster byte per texel; level 1: its mean; {dense} (MATH.md §4.5)"
    );
    fiberlod_eval::outln!(
        "  memory          {} in memory and on disk (the full pyramid: {})",
        mib(b.bytes()),
        mib(b.full_bytes())
    );
    let layout = LayerLayout::of(b);
    let texels: u64 = b.levels.iter().map(|l| u64::from(l.width * l.height)).sum();
    let bytes = |texel: u64| u64::from(layout.count()) * texels * texel;
    fiberlod_eval::outln!(
        "  GPU layout      one texture_2d_array, {} layers × {} mips ({}² … 1²): {} as rgba16float, {} as rgba32float",
        layout.count(),
        b.levels.len(),
        b.size(),
        mib(bytes(8)),
        mib(bytes(16))
    );
    for (first, last, what, who) in layout.describe() {
        let layers = if first == last { format!("layer {first}") } else { format!("layers {first}–{last}") };
        fiberlod_eval::outln!("    {layers:<14}{what:<44}{who}");
    }
    let per_method: Vec<String> =
        Method::ALL.iter().map(|&m| format!("{m} {}", mib(u64::from(layout.method_layers(m)) * texels * 8))).collect();
    fiberlod_eval::outln!("  GPU per method  {} (rgba16float, the layers each reads)", per_method.join(", "));
}
