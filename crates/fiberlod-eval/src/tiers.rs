//! `fiberlod tiers`: the budget ladder (`fiberlod_wgpu::tier`) measured in
//! one run, each tier beside naive and moments, the cheapest methods an
//! engine could hand off to:
//!
//! - accuracy: `fiberlod demo`'s sweep (knit and plain, F1–F4 and B1–B4,
//!   LoD 0–7, the exact reference), each tier's relative MSE as a
//!   geometric mean over LoD 1–7 and the configurations, and its ratio to
//!   the `vmf` tier's;
//! - cost on the scene: texture memory, texture layers fetched per pixel
//!   (counted by the shader) and the frame time over naive's on this run's
//!   device;
//! - cost on real GPU compilers: the exported `fiberlod_fragment` and the
//!   mesh pass compiled by ACO on the RADV null devices of `bench --isa`.
//!
//! docs/DESIGN.md, "The budget ladder", says why the tiers are what they
//! are; what the figures mean is in "Cost on real GPU compilers".

use crate::sweep::{self, CompareSpec, Entry};
use fiberlod::filter::Method;
use fiberlod_scene::scene_file::SceneFile;
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::{GpuBake, Layout, Storage};
use fiberlod_wgpu::isa::{self, Compiler, IsaError, Stats, CHIPS};
use fiberlod_wgpu::passes::mesh::{Fetches, Frame, MeshRenderer, Taps};
use fiberlod_wgpu::tier::Tier;
use fiberlod_wgpu::Gpu;
use serde::Serialize;
use std::path::PathBuf;

/// What `fiberlod tiers` measures.
#[derive(Clone, Debug)]
pub struct TiersArgs {
    /// The scene for the memory, fetch and frame-time columns (its map,
    /// material, lights and render settings; each rung's K and layout).
    pub scene: PathBuf,
    /// Frame size of the timed frames.
    pub size: (u32, u32),
    /// Timed frames per rung (median), after one warm-up.
    pub frames: usize,
    /// Image size of the accuracy sweep (the demo's is 256).
    pub sweep_size: u32,
    /// Also write the results here.
    pub json: Option<PathBuf>,
}

/// One chip's figures of a rung's two shaders.
#[derive(Clone, Debug, Serialize)]
pub struct ChipCost {
    pub chip: String,
    /// `fiberlod_fragment` as exported.
    pub export: Stats,
    /// The renderer's mesh pass, compiled for the scene's light count.
    pub mesh: Stats,
    /// The exported shader's inverse throughput and instructions over
    /// naive's on the same chip.
    pub export_throughput_x_naive: f64,
    pub export_instructions_x_naive: f64,
}

/// One pattern's accuracy.
#[derive(Clone, Debug, Serialize)]
pub struct Accuracy {
    pub pattern: String,
    /// Geometric mean of the relative MSE over LoD 1–7 and every
    /// configuration.
    pub rel_mse: f64,
    /// `rel_mse` over the `vmf` tier's.
    pub x_vmf: f64,
    /// The largest mean ꟻLIP of any (configuration, LoD) cell.
    pub worst_flip: f64,
}

/// One rung: a tier or a baseline.
#[derive(Clone, Debug, Serialize)]
pub struct Rung {
    /// The tier's name, or the baseline method's.
    pub name: String,
    pub summary: String,
    pub method: String,
    pub k: usize,
    pub layout: String,
    /// The most layers one lookup reads at any level.
    pub max_layers_per_lookup: Option<u32>,
    /// Bytes of the layers its shader reads (the bake as uploaded).
    pub texture_bytes: u64,
    /// Layers fetched per covered pixel of the scene's frame.
    pub layers_per_pixel: f64,
    pub frame_ms: f64,
    pub frame_x_naive: f64,
    pub chips: Vec<ChipCost>,
    pub accuracy: Vec<Accuracy>,
}

/// Everything `fiberlod tiers --json` writes.
#[derive(Clone, Debug, Serialize)]
pub struct TiersReport {
    pub scene: String,
    pub size: (u32, u32),
    pub frames: usize,
    pub device: String,
    pub sweep_size: u32,
    pub seed: u64,
    pub rungs: Vec<Rung>,
    /// Why a column is missing (no RADV, say).
    pub notes: Vec<String>,
}

/// A rung's shading configuration.
#[derive(Clone, Copy)]
struct Config {
    name: &'static str,
    summary: &'static str,
    tier: Option<Tier>,
    method: Method,
    k: usize,
    layout: Layout,
}

fn configs() -> Vec<Config> {
    let mut v: Vec<Config> = Tier::ALL
        .iter()
        .map(|&t| Config {
            name: t.name(),
            summary: t.summary(),
            tier: Some(t),
            method: t.method(),
            k: t.k(),
            layout: t.layout(),
        })
        .collect();
    for (m, summary) in [
        (Method::Moments, "baseline: one lobe widened by the second moment (3 layers)"),
        (Method::Naive, "baseline: the mean tangent (1 layer)"),
    ] {
        v.push(Config { name: m.name(), summary, tier: None, method: m, k: 16, layout: Layout::Full });
    }
    v
}

fn geomean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x.max(1e-30).ln(), n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).exp()
    }
}

/// Runs the sweep and the scene, compiles the shaders.
pub fn measure(a: &TiersArgs) -> Result<TiersReport, String> {
    let configs = configs();
    let mut notes = Vec::new();
    // The scene first, so that a bad one is refused before any work.
    let scene = SceneFile::load(&a.scene)?;
    let texture = SceneTexture::load(&a.scene, &scene)?;
    let mesh = scene.mesh().map_err(|e| format!("{}: mesh: {e}", a.scene.display()))?;

    // Accuracy: the demo's sweep, one entry per distinct (method, K).
    let mut spec = CompareSpec { size: a.sweep_size, ..CompareSpec::default() };
    let entry_name = |c: &Config| format!("{} K={}", c.method, c.k);
    spec.entries.clear();
    for c in &configs {
        if !spec.entries.iter().any(|e| e.name == entry_name(c)) {
            spec.entries.push(Entry { name: entry_name(c), ..Entry::method(c.method, c.k) });
        }
    }
    let bar = crate::output::progress(sweep::cell_count(&spec) as u64, "accuracy");
    let n = spec.entries.len() as u64;
    let records = sweep::run(&spec, |_| {
        bar.inc(n);
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let accuracy = |c: &Config| -> Vec<(String, f64, f64)> {
        spec.patterns
            .iter()
            .map(|p| {
                let cells: Vec<_> = records
                    .iter()
                    .filter(|r| r.method == entry_name(c) && r.pattern == p.to_string() && r.level >= 1.0)
                    .collect();
                let worst_flip = cells.iter().map(|r| f64::from(r.flip)).fold(0.0, f64::max);
                (p.to_string(), geomean(cells.iter().map(|r| r.rel_mse)), worst_flip)
            })
            .collect()
    };
    let vmf_accuracy = accuracy(&configs[0]);

    // Cost on the scene.
    let gpu = Gpu::new().map_err(|e| e.to_string())?;
    let renderer = MeshRenderer::new(&gpu).map_err(|e| e.to_string())?;
    let mut bakes = Vec::new();
    for c in &configs {
        let mut t = scene.texture.clone();
        t.k = c.k;
        let b = texture.bake_for(c.method, &t)?;
        c.layout.check(&b).map_err(|e| format!("{}: {}: {e}", a.scene.display(), c.name))?;
        bakes.push(GpuBake::with_layout(&gpu, &b, Storage::F16, c.layout).map_err(|e| e.to_string())?);
    }
    let jobs: Vec<_> =
        configs.iter().zip(&bakes).map(|(c, b)| (Frame::new(&scene, &mesh, b, a.size), c.method)).collect();
    let bar = crate::output::progress(1, "frames");
    let times = renderer.time_methods(&gpu, &jobs, a.frames).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let naive_ms = times[configs.iter().position(|c| c.method == Method::Naive).expect("naive is a rung")].median_ms;

    // Cost on ACO.
    let lights = scene.lights.len().max(1) as u32;
    let mut chips: Vec<Vec<ChipCost>> = vec![Vec::new(); configs.len()];
    for chip in CHIPS {
        let c = match Compiler::new(chip) {
            Ok(c) => c,
            Err(IsaError::NoRadv(why)) => {
                notes.push(format!("no ACO figures: {why}"));
                break;
            }
            Err(e) => return Err(e.to_string()),
        };
        let compile = |cfg: &Config| -> Result<(Stats, Stats), String> {
            let taps =
                Taps { compact: cfg.layout == Layout::Compact, ..crate::isa::taps_for(cfg.method, &scene.render) };
            let m = cfg.method.index() as u32;
            let k = cfg.k as u32;
            let e = isa::exported(&taps.overrides(m, k).to_vec()).map_err(|e| format!("{}: export: {e}", cfg.name))?;
            let p = isa::mesh_pass(m, k, &taps, lights).map_err(|e| format!("{}: mesh pass: {e}", cfg.name))?;
            let e = c.compile(&e).map_err(|e| format!("{chip}: {}: export: {e}", cfg.name))?;
            let p = c.compile(&p).map_err(|e| format!("{chip}: {}: mesh pass: {e}", cfg.name))?;
            Ok((e, p))
        };
        let compiled = configs.iter().map(compile).collect::<Result<Vec<_>, String>>()?;
        let naive =
            compiled[configs.iter().position(|c| c.method == Method::Naive).expect("naive is a rung")].0.clone();
        for (i, (export, mesh)) in compiled.into_iter().enumerate() {
            chips[i].push(ChipCost {
                chip: chip.to_string(),
                export_throughput_x_naive: export.inverse_throughput / naive.inverse_throughput,
                export_instructions_x_naive: export.instructions / naive.instructions,
                export,
                mesh,
            });
        }
    }

    let mut rungs = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        let Fetches { per_pixel, .. } =
            renderer.layers_per_pixel(&gpu, &jobs[i].0, c.method).map_err(|e| e.to_string())?;
        let acc = accuracy(c)
            .into_iter()
            .zip(&vmf_accuracy)
            .map(|((pattern, rel_mse, worst_flip), (_, vmf, _))| Accuracy {
                pattern,
                rel_mse,
                x_vmf: rel_mse / vmf,
                worst_flip,
            })
            .collect();
        rungs.push(Rung {
            name: c.name.to_string(),
            summary: c.summary.to_string(),
            method: c.method.to_string(),
            k: c.k,
            layout: c.layout.to_string(),
            max_layers_per_lookup: c.tier.map(Tier::max_layers_per_lookup),
            texture_bytes: bakes[i].method_bytes(c.method),
            layers_per_pixel: per_pixel,
            frame_ms: times[i].median_ms,
            frame_x_naive: times[i].median_ms / naive_ms,
            chips: std::mem::take(&mut chips[i]),
            accuracy: acc,
        });
    }
    Ok(TiersReport {
        scene: a.scene.display().to_string(),
        size: a.size,
        frames: a.frames,
        device: gpu.to_string(),
        sweep_size: a.sweep_size,
        seed: spec.seed,
        rungs,
        notes,
    })
}

fn chip<'a>(r: &'a Rung, name: &str) -> Option<&'a ChipCost> {
    r.chips.iter().find(|c| c.chip == name)
}

/// The ladder as Markdown: one table of accuracy and cost, one of every
/// chip's registers, and the mobile tier's budget checked.
pub fn markdown(r: &TiersReport) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "The budget ladder: accuracy on `fiberlod demo`'s sweep ({0}², seed {1}; relative MSE, geometric mean over \
LoD 1–7 and F1–F4, B1–B4; × the vmf tier's), cost on {2} ({3}×{4}, median of {5} frames on {6}) and on ACO \
(the exported `fiberlod_fragment`, RADV null devices).\n\n",
        r.sweep_size, r.seed, r.scene, r.size.0, r.size.1, r.frames, r.device
    );
    s += "| rung | what | texture memory | layers per pixel (most per lookup) | frame × naive | navi21 VGPRs, waves | \
vega10 waves | spilled VGPRs (worst chip) | navi21 inv. throughput × naive | knit rel. MSE (× vmf) | plain rel. MSE (× vmf) \
| worst mean ꟻLIP |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for g in &r.rungs {
        let most = g.max_layers_per_lookup.map(|m| format!(" ({m})")).unwrap_or_default();
        let n21 = chip(g, "navi21");
        let v10 = chip(g, "vega10");
        let dash = || "–".to_string();
        let acc =
            |i: usize| g.accuracy.get(i).map(|a| format!("{:.2e} ({:.1}×)", a.rel_mse, a.x_vmf)).unwrap_or_else(dash);
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} MiB | {:.1}{} | {:.2}× | {} | {} | {} | {} | {} | {} | {:.4} |",
            g.name,
            g.summary,
            g.texture_bytes as f64 / f64::from(1u32 << 20),
            g.layers_per_pixel,
            most,
            g.frame_x_naive,
            n21.map(|c| format!("{}, {}", c.export.vgprs, c.export.waves_per_simd)).unwrap_or_else(dash),
            v10.map(|c| c.export.waves_per_simd.to_string()).unwrap_or_else(dash),
            if g.chips.is_empty() {
                dash()
            } else {
                g.chips.iter().map(|c| c.export.spilled_vgprs).fold(0.0, f64::max).to_string()
            },
            n21.map(|c| format!("{:.0}×", c.export_throughput_x_naive)).unwrap_or_else(dash),
            acc(0),
            acc(1),
            g.accuracy.iter().map(|a| a.worst_flip).fold(0.0, f64::max),
        );
    }
    if r.rungs.iter().any(|g| !g.chips.is_empty()) {
        s +=
            "\nVGPRs, spilled VGPRs and waves per SIMD on every chip, the exported shader / the mesh pass:\n\n| rung |";
        let chips: Vec<&str> = r.rungs[0].chips.iter().map(|c| c.chip.as_str()).collect();
        for c in &chips {
            let _ = write!(s, " {c} |");
        }
        s += "\n|---|";
        s += &"---|".repeat(chips.len());
        s += "\n";
        for g in &r.rungs {
            let _ = write!(s, "| {} |", g.name);
            for c in &g.chips {
                let _ = write!(
                    s,
                    " {}, {}, {} / {}, {}, {} |",
                    c.export.vgprs,
                    c.export.spilled_vgprs,
                    c.export.waves_per_simd,
                    c.mesh.vgprs,
                    c.mesh.spilled_vgprs,
                    c.mesh.waves_per_simd
                );
            }
            s += "\n";
        }
    }
    if let Some(m) = r.rungs.iter().find(|g| g.name == Tier::Mobile.name()) {
        let vgprs = m.chips.iter().map(|c| c.export.vgprs).fold(0.0, f64::max);
        let x = geomean(m.accuracy.iter().map(|a| a.x_vmf));
        let yes = |b: bool| if b { "met" } else { "**not met**" };
        let most = m.max_layers_per_lookup.unwrap_or(u32::MAX);
        let _ = writeln!(
            s,
            "\nThe mobile tier's budget: at most 12 layers per pixel: {} ({most} per lookup at most, {:.1} on the \
scene); at most 48 VGPRs: {} ({} on the worst chip); relative MSE at most 1.5× vmf's: {} ({x:.1}×, the geometric \
mean over the patterns).",
            yes(most <= 12),
            m.layers_per_pixel,
            if m.chips.is_empty() { "not compiled".to_string() } else { yes(vgprs <= 48.0).to_string() },
            vgprs,
            yes(x <= 1.5)
        );
    }
    for n in &r.notes {
        let _ = writeln!(s, "\n- {n}");
    }
    s
}

/// Measures, prints and writes the JSON.
pub fn run(a: TiersArgs) -> Result<(), String> {
    crate::output::check_json_folder(a.json.as_deref())?;
    if !(1..=crate::bench::MAX_FRAMES).contains(&a.frames) {
        return Err(format!("--frames {}: time 1 to {} frames per rung", a.frames, crate::bench::MAX_FRAMES));
    }
    if !(1..=4096).contains(&a.sweep_size) {
        return Err(format!("--sweep-size {}: the sweep's images are 1 to 4096 pixels wide", a.sweep_size));
    }
    let report = measure(&a)?;
    crate::output::write_stdout_block(&markdown(&report));
    if let Some(path) = &a.json {
        crate::output::write_json(path, &report)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_lists_every_tier_then_the_baselines_with_naive_last() {
        let c = configs();
        let names: Vec<&str> = c.iter().map(|c| c.name).collect();
        assert_eq!(names, ["vmf", "desktop", "mobile", "moments", "naive"]);
        assert!(c[..3].iter().all(|c| c.tier.is_some()) && c[3..].iter().all(|c| c.tier.is_none()));
    }

    #[test]
    fn geomean_of_powers_of_ten() {
        assert!((geomean([1e-2, 1e-4].into_iter()) - 1e-3).abs() < 1e-15);
        assert!(geomean(std::iter::empty()).is_nan());
    }
}
