//! `fiberlod bench`: what an engine needs to know of every method: its GPU
//! frame time and ratio to naive's in the same run, the texture layers its
//! shader fetches per pixel (counted by the shader), its texture memory,
//! and the least time those fetches take on named GPUs at their published
//! texel rates ([`TexelRate`]); and vmf under one light against eight
//! ([`light_variants`], MATH.md §2.7: one statistics read for all of a
//! pixel's lights). `--json` writes the same as JSON.
//!
//! How vmf compares with stochastic supersampling is `fiberlod video`'s
//! temporal table (per-frame error and flicker at 1–64 spp,
//! docs/EVALUATION.md "Temporal stability"), which replaced the
//! still-frame "equal-error speedup" this command used to print.

use fiberlod::filter::Method;
use fiberlod_scene::scene_file::{Light, RenderSpec, SceneFile};
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::{GpuBake, Layout, Storage};
use fiberlod_wgpu::passes::mesh::{Fetches, Frame, MeshRenderer};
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
    /// The bakes' texture storage.
    pub storage: Storage,
    /// The bakes' texture layout (vmf is also timed in the other one);
    /// `None`: each method's [`Layout::default_for`].
    pub layout: Option<Layout>,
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
    /// vmf with each render switch flipped, in the other layout, and
    /// under one and eight lights.
    pub variants: Vec<MethodRow>,
    /// vmf's frame under eight lights over its frame under one, in the
    /// same rounds.
    pub eight_lights_x_one: f64,
}

/// How many lights the many-light row times.
pub const MANY_LIGHTS: usize = 8;

/// `scene` under its first light alone, and under [`MANY_LIGHTS`]: its own
/// first eight, or as many as it has followed by directional lights
/// (irradiance ½) turned about +z from `(0.3, 0.3, 0.9)` in steps of 45°.
pub fn light_variants(scene: &SceneFile) -> (SceneFile, SceneFile) {
    let mut one = scene.clone();
    one.lights.truncate(1);
    let mut many = scene.clone();
    many.lights.truncate(MANY_LIGHTS);
    for i in many.lights.len()..MANY_LIGHTS {
        let a = i as f32 * std::f32::consts::FRAC_PI_4;
        let (s, c) = a.sin_cos();
        many.lights.push(Light::Directional { towards: [0.3 * c - 0.3 * s, 0.3 * s + 0.3 * c, 0.9], irradiance: 0.5 });
    }
    (one, many)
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

/// The most frames `bench` times per method (the median of 10,000 is as
/// steady as it gets; more only takes longer).
pub const MAX_FRAMES: usize = 10_000;

/// Times every method on the scene and prints the tables.
pub fn run(a: BenchArgs) -> Res {
    let scene = SceneFile::load(&a.scene)?;
    if !(1..=MAX_FRAMES).contains(&a.frames) {
        return Err(format!("--frames {}: time 1 to {MAX_FRAMES} frames per method", a.frames));
    }
    crate::output::check_json_folder(a.json.as_deref())?;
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
    let (one_light, many_lights) = light_variants(&scene);
    let on_off = |on: bool| if on { "on" } else { "off" };
    let mut jobs: Vec<_> =
        Method::ALL.iter().zip(&bakes).map(|(m, b)| (Frame::new(&scene, &mesh, b, a.size), *m)).collect();
    let mut variants: Vec<Option<String>> = vec![None; jobs.len()];
    jobs.extend(flipped.iter().map(|v| (Frame::new(v, &mesh, vmf_bake, a.size), Method::Vmf)));
    variants.extend(
        SWITCHES.iter().zip(&flipped).map(|(sw, v)| Some(format!("{} {}", sw.row, on_off((sw.get)(&v.render))))),
    );
    jobs.extend(vmf_other.iter().map(|b| (Frame::new(&scene, &mesh, b, a.size), Method::Vmf)));
    variants.extend(vmf_other.iter().map(|_| Some(format!("{other} layout"))));
    let lights_at = jobs.len();
    for (v, name) in [(&one_light, "1 light".to_string()), (&many_lights, format!("{MANY_LIGHTS} lights"))] {
        jobs.push((Frame::new(v, &mesh, vmf_bake, a.size), Method::Vmf));
        variants.push(Some(name));
    }
    let times = renderer.time_methods(&gpu, &jobs, a.frames).map_err(gpu_err)?;
    let texel_bytes = a.storage.texel_bytes();
    let mut rows = Vec::new();
    for (((frame, m), t), variant) in jobs.iter().zip(&times).zip(variants) {
        let Fetches { per_pixel, pixels } = renderer.layers_per_pixel(&gpu, frame, *m).map_err(gpu_err)?;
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
    if vmf_other.is_some() {
        let t = &times[Method::ALL.len() + SWITCHES.len()];
        crate::outln!(
            "vmf's {other} layout (--layout): {:.2} MiB against {:.2} MiB, its frame {:+.0} %",
            mib(rows[Method::ALL.len() + SWITCHES.len()].texture_bytes),
            mib(rows[Method::Vmf.index()].texture_bytes),
            100.0 * (t.median_ms / t_scene - 1.0)
        );
    }
    let (t1, t8) = (times[lights_at].median_ms, times[lights_at + 1].median_ms);
    let eight_lights_x_one = t8 / t1;
    crate::outln!(
        "lights (MATH.md §2.7): vmf under its first light {t1:.2} ms, under {MANY_LIGHTS} lights {t8:.2} ms: \
{eight_lights_x_one:.2}× one light's frame (one statistics read per footprint tap for all lights; the layers fetched \
per pixel: {:.1} and {:.1})",
        rows[lights_at].layers_per_pixel,
        rows[lights_at + 1].layers_per_pixel
    );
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
    let report = BenchReport {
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
        eight_lights_x_one,
    };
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

#[cfg(test)]
mod tests {
    use super::{light_variants, TexelRate, GPUS, MANY_LIGHTS};
    use fiberlod_scene::scene_file::{Light, SceneFile};

    /// The light variants: the first light alone, and eight lights (a
    /// scene's own first eight, else its own then distinct directional ones).
    #[test]
    fn the_light_variants_are_one_and_eight_lights() {
        let persp = SceneFile::parse(include_str!("../../../scenes/plane-persp.toml")).unwrap();
        let (one, many) = light_variants(&persp);
        assert_eq!((one.lights.len(), many.lights.len()), (1, MANY_LIGHTS));
        assert_eq!((&one.lights[0], &many.lights[0]), (&persp.lights[0], &persp.lights[0]));
        for (i, l) in many.lights.iter().enumerate().skip(1) {
            assert!(matches!(l, Light::Directional { .. }) && !many.lights[..i].contains(l), "light {i}: {l:?}");
        }
        let eight = SceneFile::parse(include_str!("../../../scenes/plane-lights.toml")).unwrap();
        let (one, many) = light_variants(&eight);
        assert_eq!((&one.lights[..], &many.lights[..]), (&eight.lights[..1], &eight.lights[..]));
        assert!(SceneFile::parse(&many.to_toml()).is_ok(), "the eight-light scene validates");
    }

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
}
