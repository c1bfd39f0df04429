//! `fiberlod bench`: what an engine needs to know of every method: its GPU
//! frame time and ratio to naive's in the same run, the texture layers its
//! shader fetches per pixel (counted by the shader), its texture memory,
//! and the least time those fetches take on named GPUs at their published
//! texel rates ([`TexelRate`]); then vmf's equal-error speedup over the
//! supersampled reference. `--json` writes the same as JSON.
//!
//! The equal-error estimate avoids comparing noisy images with a noisy
//! truth. The truth is two independent halves `T₁`, `T₂`, so its own error
//! is `mse(T₁, T₂)/4`; vmf's error is its MSE against `(T₁ + T₂)/2` less
//! that. A reference of n spp errs by `mse(A, B)/2` for two independent
//! n-spp images A and B, which needs no truth at all. Both are relative to
//! `mean(truth²)`, as `metrics::rel_mse` is.

use crate::metrics;
use crate::output::progress;
use fiberlod::filter::Method;
use fiberlod::image::Image;
use fiberlod_scene::scene_file::{RenderSpec, SceneFile};
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::{GpuBake, Layout, Storage};
use fiberlod_wgpu::passes::mesh::{Fetches, Frame, Kernel, MeshRenderer};
use fiberlod_wgpu::Gpu;
use serde::Serialize;
use std::path::PathBuf;

type Res = Result<(), String>;

fn gpu_err(e: fiberlod_wgpu::GpuError) -> String {
    e.to_string()
}

fn core_err(e: fiberlod::Error) -> String {
    e.to_string()
}

/// What `fiberlod bench` measures.
#[derive(Clone, Debug)]
pub struct BenchArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Frame size for the frame times.
    pub size: (u32, u32),
    /// Timed frames per method, after one warm-up frame.
    pub frames: usize,
    /// Image size of the equal-error comparison.
    pub eq_size: (u32, u32),
    /// Samples per pixel of the truth (two independent halves).
    pub truth_spp: u32,
    /// The reference kernel of the equal-error comparison (`None`: both).
    pub kernel: Option<Kernel>,
    /// The bakes' texture storage.
    pub storage: Storage,
    /// The bakes' texture layout (vmf is also timed in the other one);
    /// `None`: each method's [`Layout::default_for`].
    pub layout: Option<Layout>,
    /// Skip the equal-error comparison (frame times, fetches and memory only).
    pub times_only: bool,
    /// Also write the results as JSON here.
    pub json: Option<PathBuf>,
}

/// A GPU's published texture rate: texture units times boost clock, each
/// unit one bilinear tap of a 64-bit texel (`rgba16float`) per clock, half
/// that of a 128-bit one (`rgba32float`). The figures are the vendors'
/// (as TechPowerUp's GPU database lists them).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TexelRate {
    /// The GPU.
    pub name: &'static str,
    /// Texture mapping units.
    pub tmus: u32,
    /// Boost clock, MHz.
    pub boost_mhz: u32,
}

/// The GPUs `fiberlod bench` prints the texture-rate floor for.
pub const GPUS: [TexelRate; 4] = [
    TexelRate { name: "RTX 2070", tmus: 144, boost_mhz: 1620 },
    TexelRate { name: "RTX 4090", tmus: 512, boost_mhz: 2520 },
    TexelRate { name: "H100 SXM5", tmus: 528, boost_mhz: 1980 },
    TexelRate { name: "H100 PCIe", tmus: 456, boost_mhz: 1755 },
];

impl TexelRate {
    /// The entry of [`GPUS`] an adapter's name names, if any ("NVIDIA
    /// GeForce RTX 4090", "NVIDIA H100 PCIe"; an H100 without "PCIe" is
    /// taken for the SXM5). Variants with other rates ("RTX 2070 SUPER",
    /// "RTX 4090 D") are none of them.
    pub fn of_adapter(name: &str) -> Option<TexelRate> {
        let n = name.to_ascii_lowercase();
        let model = |m: &str| {
            n.find(m).is_some_and(|i| {
                let rest = n[i + m.len()..].trim_start();
                !(rest.starts_with("super") || rest.starts_with("ti") || rest.starts_with('d'))
            })
        };
        let key = |g: &TexelRate| match g.name {
            "H100 SXM5" => model("h100") && !n.contains("pcie"),
            "H100 PCIe" => model("h100") && n.contains("pcie"),
            other => model(&other.to_ascii_lowercase()),
        };
        GPUS.iter().copied().find(key)
    }

    /// Bilinear taps of 64-bit texels per second, in billions.
    pub fn gtexels_per_s(&self) -> f64 {
        f64::from(self.tmus) * f64::from(self.boost_mhz) / 1e3
    }

    /// The least time, in ms, of `fetches` trilinear fetches (two bilinear
    /// taps each, one per MIP level) of `texel_bytes`-byte texels: the
    /// texture units' rate alone, as if nothing else cost anything.
    pub fn floor_ms(&self, fetches: f64, texel_bytes: u32) -> f64 {
        let taps_per_clock = if texel_bytes > 8 { 0.5 } else { 1.0 };
        2.0 * fetches / (self.gtexels_per_s() * 1e9 * taps_per_clock) * 1e3
    }
}

/// One timed row of `fiberlod bench`.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    /// The method.
    pub method: String,
    /// The render switch flipped for this row (`None`: the scene's settings).
    pub variant: Option<String>,
    /// Median frame time, ms.
    pub frame_ms: f64,
    /// `frame_ms` over naive's, in the same run.
    pub ratio_to_naive: f64,
    /// Texture layers fetched per covered pixel, counted by the shader.
    pub layers_per_pixel: f64,
    /// Pixels the mesh covers.
    pub covered_pixels: f64,
    /// Bytes of the texture layers the method reads, with their MIP chains:
    /// what an engine drawing only this method uploads.
    pub texture_bytes: u64,
    /// Bytes of the statistics texture fiberlod's renderer binds for it (every layer of its bake).
    pub allocated_bytes: u64,
    /// The texture-rate floor of its fetches on each of [`GPUS`], ms.
    pub floor_ms: Vec<(String, f64)>,
}

/// One reference kernel's equal-error comparison.
#[derive(Clone, Debug, Serialize)]
pub struct EqualError {
    /// The reference kernel.
    pub kernel: String,
    /// The truth's own relative MSE.
    pub truth_rel_mse: f64,
    /// Each method's relative MSE against the truth, less the truth's own.
    pub rel_mse: Vec<(String, f64)>,
    /// Reference spp matching vmf's error (`None`: vmf's error is below the truth's).
    pub spp: Option<f64>,
    /// ms per reference pass.
    pub pass_ms: f64,
    /// vmf's frame at the comparison's size, ms.
    pub vmf_ms: f64,
    /// `spp × pass_ms / vmf_ms`.
    pub speedup: Option<f64>,
}

/// Everything `fiberlod bench --json` writes.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub scene: String,
    pub adapter: String,
    pub size: (u32, u32),
    pub storage: String,
    pub frames: usize,
    pub clock: String,
    pub gpus: Vec<TexelRate>,
    /// The entry of `gpus` this adapter is, if any.
    pub this_gpu: Option<String>,
    /// One row per method, in `Method::ALL`'s order.
    pub methods: Vec<MethodRow>,
    /// vmf with each render switch flipped.
    pub variants: Vec<MethodRow>,
    pub equal_error: Vec<EqualError>,
}

/// A render switch whose cost on vmf `fiberlod bench` times.
struct Switch {
    /// Reads it.
    get: fn(&RenderSpec) -> bool,
    /// Sets it.
    set: fn(&mut RenderSpec, bool),
    /// Its table row, after "vmf, ".
    row: &'static str,
    /// Its cost line's opening.
    line: &'static str,
    /// Its cost line's verb before the percentage.
    costs: &'static str,
}

/// Frame-aware filtering (docs/MATH.md §10) and vmf's swing nodes (§5.6).
const SWITCHES: [Switch; 2] = [
    Switch {
        get: |r| r.frame_aware,
        set: |r, on| r.frame_aware = on,
        row: "frame-aware",
        line: "\nframe-aware filtering (render.frame_aware)",
        costs: "on vmf it costs",
    },
    Switch {
        get: |r| r.swing_nodes,
        set: |r, on| r.swing_nodes = on,
        row: "swing nodes",
        line: "vmf's seven swing nodes (render.swing_nodes)",
        costs: "they cost",
    },
];

fn mib(bytes: u64) -> f64 {
    bytes as f64 / f64::from(1u32 << 20)
}

/// Times every method on the scene and prints the tables.
pub fn run(a: BenchArgs) -> Res {
    let scene = SceneFile::load(&a.scene)?;
    if a.frames == 0 || a.truth_spp < 16 {
        return Err("--frames must be at least 1 and --truth-spp at least 16".into());
    }
    if let Some(dir) = a.json.as_ref().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(format!("--json: the folder {} does not exist", dir.display()));
        }
    }
    let texture = SceneTexture::load(&a.scene, &scene)?;
    let mesh = scene.mesh().map_err(|e| format!("{}: mesh: {e}", a.scene.display()))?;
    let gpu = Gpu::new().map_err(gpu_err)?;
    crate::outln!("GPU: {gpu}");
    let renderer = MeshRenderer::new(&gpu).map_err(gpu_err)?;
    let mut bakes = Vec::new();
    let mut layouts = Vec::new();
    let mut vmf_other = None;
    let other = |l: Layout| match l {
        Layout::Full => Layout::Compact,
        Layout::Compact => Layout::Full,
    };
    for m in Method::ALL {
        let b = texture.bake_for(m, &scene.texture)?;
        let layout = a.layout.unwrap_or(Layout::default_for(m, &b));
        bakes.push(GpuBake::with_layout(&gpu, &b, a.storage, layout).map_err(gpu_err)?);
        layouts.push(format!("{m} {layout}"));
        // vmf is also timed in the other layout, unless the map is under
        // 4×4 and has no compact one.
        if m == Method::Vmf && Layout::default_for(m, &b) == Layout::Compact {
            vmf_other = Some(GpuBake::with_layout(&gpu, &b, a.storage, other(layout)).map_err(gpu_err)?);
        }
    }
    let other = other(bakes[Method::Vmf.index()].layout);
    crate::outln!(
        "\n{} at {}×{}, {} storage, layouts {}, median of {} frames:\n",
        a.scene.display(),
        a.size.0,
        a.size.1,
        a.storage,
        layouts.join(", "),
        a.frames
    );
    // After the methods, vmf with each render switch flipped, so that the
    // switch's cost is measured in the same rounds.
    let flipped: Vec<SceneFile> = SWITCHES
        .iter()
        .map(|sw| {
            let mut v = scene.clone();
            (sw.set)(&mut v.render, !(sw.get)(&scene.render));
            v
        })
        .collect();
    let vmf_bake = &bakes[Method::Vmf.index()];
    let mut jobs: Vec<_> = Method::ALL
        .iter()
        .zip(&bakes)
        .map(|(m, b)| (Frame { scene: &scene, mesh: &mesh, bake: b, size: a.size }, *m))
        .collect();
    jobs.extend(flipped.iter().map(|v| (Frame { scene: v, mesh: &mesh, bake: vmf_bake, size: a.size }, Method::Vmf)));
    jobs.extend(vmf_other.iter().map(|b| (Frame { scene: &scene, mesh: &mesh, bake: b, size: a.size }, Method::Vmf)));
    let times = renderer.time_methods(&gpu, &jobs, a.frames).map_err(gpu_err)?;
    let texel_bytes = a.storage.texel_bytes();
    let on_off = |on: bool| if on { "on" } else { "off" };
    let mut rows = Vec::new();
    for (i, ((frame, m), t)) in jobs.iter().zip(&times).enumerate() {
        let Fetches { per_pixel, pixels } = renderer.layers_per_pixel(&gpu, frame, *m).map_err(gpu_err)?;
        let variant = (i >= Method::ALL.len()).then(|| match SWITCHES.get(i - Method::ALL.len()) {
            Some(sw) => format!("{} {}", sw.row, on_off((sw.get)(&flipped[i - Method::ALL.len()].render))),
            None => format!("{other} layout"),
        });
        rows.push(MethodRow {
            method: m.to_string(),
            variant,
            frame_ms: t.median_ms,
            ratio_to_naive: t.median_ms / times[0].median_ms,
            layers_per_pixel: per_pixel,
            covered_pixels: pixels,
            texture_bytes: frame.bake.method_bytes(*m),
            allocated_bytes: frame.bake.texture_bytes(),
            floor_ms: GPUS.iter().map(|g| (g.name.to_string(), g.floor_ms(per_pixel * pixels, texel_bytes))).collect(),
        });
    }
    crate::outln!(
        "| method | frame time | ratio to naive | layers fetched per pixel | texture memory (its layers) | bound \
(whole bake) |"
    );
    crate::outln!("|---|---|---|---|---|---|");
    for r in &rows {
        let name = r.variant.as_ref().map_or_else(|| r.method.clone(), |v| format!("{}, {v}", r.method));
        crate::outln!(
            "| {name} | {:.2} ms | {:.2}× | {:.1} | {:.2} MiB | {:.2} MiB |",
            r.frame_ms,
            r.ratio_to_naive,
            r.layers_per_pixel,
            mib(r.texture_bytes),
            mib(r.allocated_bytes)
        );
    }
    let t_scene = times[Method::Vmf.index()].median_ms;
    for (k, sw) in SWITCHES.iter().enumerate() {
        let t_flipped = times[Method::ALL.len() + k].median_ms;
        let on = (sw.get)(&scene.render);
        let (t_on, t_off) = if on { (t_scene, t_flipped) } else { (t_flipped, t_scene) };
        crate::outln!(
            "{}: {} in the rows above; {} {:+.0} %",
            sw.line,
            on_off(on),
            sw.costs,
            100.0 * (t_on / t_off - 1.0)
        );
    }
    if let Some(t) = times.get(Method::ALL.len() + SWITCHES.len()) {
        crate::outln!(
            "vmf's {other} layout (--layout): {:.2} MiB against {:.2} MiB, its frame {:+.0} %",
            mib(rows.last().map_or(0, |r| r.texture_bytes)),
            mib(rows[Method::Vmf.index()].texture_bytes),
            100.0 * (t.median_ms / t_scene - 1.0)
        );
    }
    crate::outln!("\nclock: {}; methods timed in turn, one frame each per round", times[0].clock);
    crate::outln!(
        "layers are counted by the shader (one trilinear fetch of one {} array layer each), over the pixels the mesh \
covers ({:.0} of {})",
        a.storage,
        rows[0].covered_pixels,
        a.size.0 * a.size.1
    );
    print_floors(&rows[..Method::ALL.len()], texel_bytes);
    let this_gpu = TexelRate::of_adapter(&gpu.info.name);
    match this_gpu {
        Some(g) => {
            let vmf = &rows[Method::Vmf.index()];
            let floor = g.floor_ms(vmf.layers_per_pixel * vmf.covered_pixels, texel_bytes);
            crate::outln!(
                "\nthis GPU is the {}: vmf takes {:.3} ms per frame, {:.1}× its texture-rate floor of {floor:.3} ms",
                g.name,
                vmf.frame_ms,
                vmf.frame_ms / floor
            );
        }
        None => crate::outln!(
            "\nthis GPU ({}) is not one of the named GPUs: vmf takes {:.3} ms per frame",
            gpu.info.name,
            rows[Method::Vmf.index()].frame_ms
        ),
    }
    let mut report = BenchReport {
        scene: a.scene.display().to_string(),
        adapter: gpu.to_string(),
        size: a.size,
        storage: a.storage.to_string(),
        frames: a.frames,
        clock: times[0].clock.to_string(),
        gpus: GPUS.to_vec(),
        this_gpu: this_gpu.map(|g| g.name.to_string()),
        variants: rows.split_off(Method::ALL.len()),
        methods: rows,
        equal_error: Vec::new(),
    };
    if !a.times_only {
        let reference = MeshRenderer::reference(&gpu).map_err(gpu_err)?;
        let kernels = match a.kernel {
            Some(k) => vec![k],
            None => Kernel::ALL.to_vec(),
        };
        let ctx = Ctx { gpu: &gpu, renderer: &renderer, reference: &reference, scene: &scene, mesh: &mesh, a: &a };
        for kernel in kernels {
            report.equal_error.push(ctx.equal_error(&bakes, kernel)?);
        }
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        fiberlod::fs::write_atomic(path, text.as_bytes()).map_err(core_err)?;
        crate::outln!("\nwrote {}", path.display());
    }
    Ok(())
}

/// The texture-rate floor of every method's fetches on [`GPUS`], with vmf's
/// arithmetic spelled out.
fn print_floors(rows: &[MethodRow], texel_bytes: u32) {
    crate::outln!("\ntexture-rate floor (fetches × 2 bilinear taps per trilinear fetch / published texel rate):");
    let vmf = &rows[Method::Vmf.index()];
    let taps = 2.0 * vmf.layers_per_pixel * vmf.covered_pixels;
    crate::outln!(
        "  vmf: {:.1} layers per pixel × {:.0} pixels × 2 = {:.1} M bilinear taps{}",
        vmf.layers_per_pixel,
        vmf.covered_pixels,
        taps / 1e6,
        if texel_bytes > 8 { " of 128-bit texels (half rate)" } else { "" }
    );
    for g in &GPUS {
        crate::outln!(
            "  {}: {} TMUs × {} MHz = {:.1} GTexel/s → vmf ≥ {:.3} ms",
            g.name,
            g.tmus,
            g.boost_mhz,
            g.gtexels_per_s(),
            g.floor_ms(vmf.layers_per_pixel * vmf.covered_pixels, texel_bytes)
        );
    }
    crate::outln!("\n| method | {} |", GPUS.map(|g| g.name).join(" | "));
    crate::outln!("|---|{}", "---|".repeat(GPUS.len()));
    for r in rows {
        let cells: Vec<String> = r.floor_ms.iter().map(|(_, ms)| format!("{ms:.3} ms")).collect();
        crate::outln!("| {} | {} |", r.method, cells.join(" | "));
    }
}

struct Ctx<'a> {
    gpu: &'a Gpu,
    renderer: &'a MeshRenderer,
    reference: &'a MeshRenderer,
    scene: &'a SceneFile,
    mesh: &'a fiberlod_scene::mesh::Mesh,
    a: &'a BenchArgs,
}

impl Ctx<'_> {
    fn frame<'b>(&'b self, bake: &'b GpuBake) -> Frame<'b> {
        Frame { scene: self.scene, mesh: self.mesh, bake, size: self.a.eq_size }
    }

    fn supersample(&self, bake: &GpuBake, spp: u32, seed: u64, kernel: Kernel, bar: bool) -> Result<Image, String> {
        let pb = bar.then(|| progress(spp as u64, "truth spp"));
        let (img, _) = self
            .reference
            .supersample(self.gpu, &self.frame(bake), spp, seed, kernel, |d, _| {
                if let Some(b) = &pb {
                    b.set_position(d as u64)
                }
            })
            .map_err(gpu_err)?;
        if let Some(b) = pb {
            b.finish_and_clear();
        }
        Ok(img)
    }

    /// Every method's error against one kernel's reference, and how many of
    /// that reference's samples per pixel match vmf's error.
    fn equal_error(&self, bakes: &[GpuBake], kernel: Kernel) -> Result<EqualError, String> {
        let a = self.a;
        let vmf_bake = bakes.last().expect("one bake per method");
        let half = a.truth_spp / 2;
        let t1 = self.supersample(vmf_bake, half, 1, kernel, true)?;
        let t2 = self.supersample(vmf_bake, half, 2, kernel, true)?;
        let truth = average(&t1, &t2);
        let norm = metrics::mean_square(&truth).max(f64::MIN_POSITIVE);
        let rel = |x: &Image, y: &Image| metrics::mse(x, y).map(|e| e / norm).map_err(core_err);
        let e_truth = rel(&t1, &t2)? / 4.0;
        crate::outln!(
            "\n{} kernel reference at {}×{}, {} spp (its own relative MSE {e_truth:.2e}; seeds: the truth's halves 1 \
and 2, an n-spp pair 100 + n and 200 + n):\n",
            kernel,
            a.eq_size.0,
            a.eq_size.1,
            a.truth_spp
        );
        crate::outln!("| method | relative MSE | less the reference's own |\n|---|---|---|");
        let mut e_vmf = 0.0;
        let mut rel_mse = Vec::new();
        for (m, b) in Method::ALL.iter().zip(bakes) {
            let img = self.renderer.render(self.gpu, &self.frame(b), *m).map_err(gpu_err)?;
            let e = rel(&img, &truth)?;
            crate::outln!("| {m} | {e:.2e} | {:.2e} |", e - e_truth);
            e_vmf = e - e_truth;
            rel_mse.push((m.to_string(), e_vmf));
        }
        let frame = self.frame(vmf_bake);
        let t_vmf = self.renderer.time_frames(self.gpu, &frame, Method::Vmf, a.frames).map_err(gpu_err)?.median_ms;
        let t_pass = self.reference.time_reference_pass(self.gpu, &frame, kernel, a.frames).map_err(gpu_err)?.median_ms;
        let mut out = EqualError {
            kernel: kernel.to_string(),
            truth_rel_mse: e_truth,
            rel_mse,
            spp: None,
            pass_ms: t_pass,
            vmf_ms: t_vmf,
            speedup: None,
        };
        if e_vmf < e_truth {
            crate::outln!(
                "equal-error speedup ({kernel}): unresolved — vmf's error ({e_vmf:.2e}) is below the truth's own \
({e_truth:.2e}); raise --truth-spp"
            );
            return Ok(out);
        }
        // The reference's error at n spp, from pairs of independent images.
        let mut curve = Vec::new();
        let mut n = 1;
        while n <= a.truth_spp / 8 {
            let x = self.supersample(vmf_bake, n, 100 + n as u64, kernel, false)?;
            let y = self.supersample(vmf_bake, n, 200 + n as u64, kernel, false)?;
            let e = rel(&x, &y)? / 2.0;
            crate::outln!("  reference {n:>5} spp: relative MSE {e:.2e}");
            curve.push((n as f64, e));
            if e <= e_vmf {
                break;
            }
            n *= 2;
        }
        curve.push((half as f64, 2.0 * e_truth));
        let (n_eq, how) = equal_error_spp(&curve, e_vmf);
        let speedup = n_eq * t_pass / t_vmf;
        crate::outln!(
            "equal-error speedup ({kernel}): {n_eq:.0} spp ({how}) × {t_pass:.2} ms per pass / {t_vmf:.2} ms for vmf \
= {speedup:.1}×"
        );
        out.spp = Some(n_eq);
        out.speedup = Some(speedup);
        Ok(out)
    }
}

fn average(x: &Image, y: &Image) -> Image {
    let mut out = x.clone();
    for (o, v) in out.data.iter_mut().zip(&y.data) {
        *o = 0.5 * (*o + *v);
    }
    out
}

/// The spp at which a reference's error curve `(spp, relative MSE)`
/// (ascending spp) falls to `target`: log-log interpolation between the
/// points around it, or extrapolation along the last two points' slope
/// when the curve never gets there. Says which it did.
pub fn equal_error_spp(curve: &[(f64, f64)], target: f64) -> (f64, &'static str) {
    let ln = |(n, e): (f64, f64)| (n.ln(), e.max(f64::MIN_POSITIVE).ln());
    if let Some(&(n0, e0)) = curve.first() {
        if e0 <= target {
            return (n0, "at most");
        }
    }
    for w in curve.windows(2) {
        if w[1].1 <= target {
            let ((x0, y0), (x1, y1)) = (ln(w[0]), ln(w[1]));
            let t = if y1 == y0 { 0.0 } else { (target.ln() - y0) / (y1 - y0) };
            return ((x0 + t * (x1 - x0)).exp(), "interpolated");
        }
    }
    match curve {
        [.., p0, p1] => {
            let ((x0, y0), (x1, y1)) = (ln(*p0), ln(*p1));
            // Monte Carlo error never falls slower than 1/n once stratification's gain is spent.
            let slope = ((y1 - y0) / (x1 - x0)).min(-1.0);
            ((x1 + (target.ln() - y1) / slope).exp(), "extrapolated")
        }
        _ => (f64::NAN, "no data"),
    }
}

#[cfg(test)]
mod tests {
    use super::{equal_error_spp, TexelRate, GPUS};

    /// The arithmetic: 40 trilinear rgba16float fetches per pixel
    /// at 1920 × 1080 are 166 M bilinear taps, at least 0.71 ms on an RTX
    /// 2070 (233 GTexel/s); 10 fetches 0.18 ms; rgba32float taps at half
    /// rate take twice as long.
    #[test]
    fn texture_rate_floors_are_the_published_rates() {
        let rtx2070 = GPUS[0];
        assert!((rtx2070.gtexels_per_s() - 233.28).abs() < 1e-9);
        let px = 1920.0 * 1080.0;
        assert!((rtx2070.floor_ms(40.0 * px, 8) - 0.711).abs() < 1e-3, "{}", rtx2070.floor_ms(40.0 * px, 8));
        assert!((rtx2070.floor_ms(10.0 * px, 8) - 0.178).abs() < 1e-3);
        assert_eq!(rtx2070.floor_ms(px, 16), 2.0 * rtx2070.floor_ms(px, 8));
        let of = |n: &str| TexelRate::of_adapter(n).map(|g| g.name);
        assert_eq!(of("NVIDIA GeForce RTX 2070"), Some("RTX 2070"));
        assert_eq!(of("NVIDIA GeForce RTX 2070 SUPER"), None);
        assert_eq!(of("NVIDIA GeForce RTX 4090 D"), None);
        assert_eq!(of("NVIDIA H100 80GB HBM3"), Some("H100 SXM5"));
        assert_eq!(of("NVIDIA H100 PCIe"), Some("H100 PCIe"));
        assert_eq!(of("llvmpipe (LLVM 15.0.6, 256 bits)"), None);
        let rtx4090 = GPUS[1];
        assert!((rtx4090.gtexels_per_s() - 1290.24).abs() < 1e-9);
    }

    #[test]
    fn equal_error_spp_interpolates_and_extrapolates_in_log_log() {
        let curve = [(1.0, 1e-1), (4.0, 2.5e-2), (16.0, 6.25e-3)];
        let (n, how) = equal_error_spp(&curve, 5e-2);
        assert_eq!(how, "interpolated");
        assert!((n - 2.0).abs() < 1e-9, "{n}");
        let (n, how) = equal_error_spp(&curve, 1e-4);
        assert_eq!(how, "extrapolated");
        assert!((n - 1000.0).abs() < 1e-6, "{n}");
        assert_eq!(equal_error_spp(&curve, 0.5), (1.0, "at most"));
        // A curve flatter than 1/n is extrapolated at 1/n.
        let (n, _) = equal_error_spp(&[(1.0, 1e-1), (2.0, 0.08)], 0.008);
        assert!((n - 20.0).abs() < 1e-6, "{n}");
    }
}
