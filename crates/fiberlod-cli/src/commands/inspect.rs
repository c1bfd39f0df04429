//! `fiberlod inspect`: what a tangent map, a bake file or an exported
//! texture holds.

use super::common::OrMsg;
use anyhow::{anyhow, Result};
use clap::Args;
use fiberlod::bake::file as bakefile;
use fiberlod::TangentMap;
use fiberlod_scene::texture::load_map;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct InspectArgs {
    /// A tangent map (.png/.exr, or builtin:knit|plain|twill|satin), bake file (.flbake) or exported texture
    /// (.ktx2, from `fiberlod export`).
    pub file: PathBuf,
}

pub fn run(a: InspectArgs) -> Result<()> {
    fiberlod_eval::output::printing_only(true);
    let ext = a.file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "flbake" => inspect_bake(&a.file),
        "png" | "exr" => inspect_map(&a.file),
        "ktx2" => inspect_ktx2(&a.file),
        // A built-in pattern, `builtin:knit` or `knit`, as every map argument takes it.
        "" if a.file.to_str().is_some_and(|s| s.parse::<fiberlod::texture::Pattern>().is_ok()) => {
            inspect_map(&a.file)
        }
        "" => Err(anyhow!(
            "{}: the file has no extension (expected a tangent map .png/.exr, a bake .flbake or an exported texture .ktx2)",
            a.file.display()
        )),
        _ => Err(anyhow!(
            "{}: unknown file type '.{ext}' (expected a tangent map .png/.exr, a bake .flbake or an exported texture .ktx2)",
            a.file.display()
        )),
    }
}

fn inspect_map(path: &Path) -> Result<()> {
    let (map, report) = match path.extension() {
        None => (load_map(&path.to_string_lossy()).msg()?, Default::default()),
        Some(_) => TangentMap::load_with_report(path)?,
    };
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
    if let Some(c) = top.mean_colour.first() {
        let mean = c.map(|v| v / top.mean[0][3].max(1e-30));
        fiberlod_eval::outln!(
            "  yarn colour     yes: mean and per-cluster c·rgb (MATH.md §4.6); mean linear rgb ({:.3}, {:.3}, {:.3})",
            mean[0],
            mean[1],
            mean[2]
        );
    } else {
        fiberlod_eval::outln!("  yarn colour     no (white yarn)");
    }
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
        let colour = match top.colour.get(j) {
            Some(c) if cl[3] > 0.0 => format!("   rgb ({:.3}, {:.3}, {:.3})", c[0] / cl[3], c[1] / cl[3], c[2] / cl[3]),
            _ => String::new(),
        };
        fiberlod_eval::outln!(
            "  {j:>7}  ({:>6.3}, {:>6.3}, {:>6.3})   {:>8.2}%   {rlen:.4} ({kappa:.1}){colour}",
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

/// An exported texture: its format, size, mip chain and layout key, and per
/// layer the range of each channel over every level and the texels that are
/// not finite, with each layer's channels when `manifest.json` lies beside
/// the file.
fn inspect_ktx2(path: &Path) -> Result<()> {
    let (t, layout) = fiberlod_wgpu::export::read_texture(path)?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    fiberlod_eval::outln!("KTX2 texture {}", path.display());
    fiberlod_eval::outln!("  format          {} (vkFormat {})", t.format.name(), t.format.vk_format());
    let (n, last) = (t.levels.len(), t.levels.len().saturating_sub(1));
    let chain = if n > 1 {
        format!(" ({}×{} … {}×{})", t.width, t.height, (t.width >> last).max(1), (t.height >> last).max(1))
    } else {
        String::new()
    };
    fiberlod_eval::outln!(
        "  size            {}×{}, {} layer{}, {n} level{}{chain}",
        t.width,
        t.height,
        t.layers,
        if t.layers == 1 { "" } else { "s" },
        if n == 1 { "" } else { "s" },
    );
    fiberlod_eval::outln!("  file            {bytes} bytes ({})", mib(bytes));
    fiberlod_eval::outln!("  fiberlod.layout {layout}");
    // The manifest names each layer's channels.
    let manifest = path.with_file_name("manifest.json");
    let names: Vec<String> = fiberlod::fs::read_text(&manifest, fiberlod::fs::MAX_TEXT)
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .and_then(|m| m.get("layers").and_then(|l| l.as_array()).cloned())
        .map(|layers| {
            let channels = |l: &serde_json::Value| -> Option<String> {
                let c: Vec<&str> = l.get("channels")?.as_array()?.iter().filter_map(|c| c.as_str()).collect();
                Some(c.join(", "))
            };
            layers.iter().map(|l| channels(l).unwrap_or_default()).collect()
        })
        .unwrap_or_default();
    if !t.format.is_float() {
        fiberlod_eval::outln!(
            "  texels          level 0 packed per texel: an octahedral tangent, coverage and cluster id (MATH.md §4.5)"
        );
        return Ok(());
    }
    let channels = 4usize;
    let layers = t.layers as usize;
    // Per layer and channel: (min, max) over the finite values, and the first non-finite texel.
    let mut range = vec![[(f32::INFINITY, f32::NEG_INFINITY); 4]; layers];
    let mut bad = vec![(0usize, None::<(usize, u32, u32)>); layers];
    for level in 0..t.levels.len() {
        let values = t.float_level(level).ok_or_else(|| anyhow!("{}: level {level} is not whole", path.display()))?;
        let (w, h) = ((t.width >> level).max(1) as usize, (t.height >> level).max(1) as usize);
        for (i, texel) in values.chunks_exact(channels).enumerate() {
            let layer = i / (w * h);
            let (x, y) = ((i % w) as u32, ((i / w) % h) as u32);
            for (c, &v) in texel.iter().enumerate() {
                if v.is_finite() {
                    let r = &mut range[layer][c];
                    *r = (r.0.min(v), r.1.max(v));
                } else {
                    bad[layer].0 += 1;
                    bad[layer].1.get_or_insert((level, x, y));
                }
            }
        }
    }
    let total_bad: usize = bad.iter().map(|b| b.0).sum();
    fiberlod_eval::outln!(
        "  non-finite      {}",
        match total_bad {
            0 => "none".to_string(),
            1 => "1 channel value (its layer below)".to_string(),
            n => format!("{n} channel values (per layer below)"),
        }
    );
    let named = if names.is_empty() { "" } else { "channels (manifest.json)" };
    fiberlod_eval::outln!("  layer  channel ranges over every level (x, y, z, w)                       {named}");
    for (layer, r) in range.iter().enumerate() {
        let cells: Vec<String> =
            r.iter().map(|&(lo, hi)| if lo <= hi { format!("[{lo:.3}, {hi:.3}]") } else { "—".into() }).collect();
        let name = names.get(layer).map_or("", String::as_str);
        let mut line = format!("  {layer:>5}  {:<68} {name}", cells.join(" "));
        if let (n, Some((level, x, y))) = bad[layer] {
            line += &format!("  ({n} non-finite; first at level {level}, texel ({x}, {y}))");
        }
        fiberlod_eval::outln!("{}", line.trim_end());
    }
    Ok(())
}
