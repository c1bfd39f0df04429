//! `fiberlod bench --isa`: every method's shaders as real GPU compilers
//! see them, on RADV null devices (`fiberlod_wgpu::isa`): for each chip of
//! [`CHIPS`] and each method, the renderer's mesh-pass fragment shader and
//! the exported `fiberlod_fragment`, with their instructions, registers,
//! spills, scratch, waves per SIMD and ACO's latency and inverse-throughput
//! estimates, and each as a ratio to naive's on the same chip. `--json`
//! writes the same.
//!
//! How ACO weights loops and branches in its estimates is in
//! docs/DESIGN.md, "Cost on real GPU compilers".

use fiberlod::filter::Method;
use fiberlod_scene::scene_file::{RenderSpec, SceneFile};
use fiberlod_wgpu::isa::{self, Compiler, IsaError, Stats, CHIPS};
use fiberlod_wgpu::passes::mesh::Taps;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The architecture each chip of [`CHIPS`] belongs to.
pub fn architecture(chip: &str) -> &'static str {
    match chip {
        "gfx1100" => "RDNA3",
        "navi21" => "RDNA2",
        "navi10" => "RDNA1",
        "vega10" => "GCN5",
        "polaris10" => "GCN4",
        _ => "AMD",
    }
}

/// What `fiberlod bench --isa` compiles.
#[derive(Clone, Debug)]
pub struct IsaArgs {
    /// The scene whose K and render settings specialise the shaders; the
    /// defaults (K = 16, `RenderSpec::default()`) without one.
    pub scene: Option<PathBuf>,
    /// Also write the results as JSON here.
    pub json: Option<PathBuf>,
}

/// One compiled shader.
#[derive(Clone, Debug, Serialize)]
pub struct IsaRow {
    /// `mesh` (the renderer's pass) or `export` (`fiberlod_fragment`).
    pub shader: &'static str,
    /// The method.
    pub method: &'static str,
    /// The fragment stage's figures.
    pub stats: Stats,
    /// Instructions, latency and inverse throughput over naive's, same
    /// chip and shader.
    pub instructions_x_naive: f64,
    pub latency_x_naive: f64,
    pub inverse_throughput_x_naive: f64,
}

/// One chip's rows.
#[derive(Clone, Debug, Serialize)]
pub struct IsaChip {
    /// The `RADV_FORCE_FAMILY` name.
    pub chip: String,
    /// Its architecture.
    pub architecture: &'static str,
    /// The null device's name.
    pub device: String,
    /// The driver and its version.
    pub driver: String,
    pub rows: Vec<IsaRow>,
    /// vmf's mesh pass compiled for 1 and for [`crate::bench::MANY_LIGHTS`]
    /// lights (MATH.md §2.7); their `_x_naive` figures are over the
    /// one-light row's.
    pub lights: Vec<IsaRow>,
}

/// Everything `fiberlod bench --isa --json` writes.
#[derive(Clone, Debug, Serialize)]
pub struct IsaReport {
    /// The scene the settings came from, or "defaults".
    pub source: String,
    /// K.
    pub k: u32,
    /// The render settings compiled in.
    pub taps: u32,
    pub anisotropy: u32,
    pub frame_aware: bool,
    pub swing_nodes: bool,
    /// The scene's light count, compiled into the mesh pass (1 by default).
    pub lights: u32,
    pub chips: Vec<IsaChip>,
}

/// The shaders' settings: the scene's K and render settings, or the
/// defaults.
fn settings(scene: Option<&Path>) -> Result<(String, u32, RenderSpec, u32), String> {
    match scene {
        Some(p) => {
            let s = SceneFile::load(p)?;
            Ok((p.display().to_string(), s.texture.k as u32, s.render, s.lights.len() as u32))
        }
        None => Ok(("defaults".into(), 16, RenderSpec::default(), 1)),
    }
}

/// The render-setting overrides of method `m` as `fiberlod render` sets
/// them: vmf and vmf-paper read the compact layout (their default for maps
/// of 4×4 and more), the baselines the full one.
pub(crate) fn taps_for(m: Method, r: &RenderSpec) -> Taps {
    Taps {
        taps: r.taps,
        aniso: r.anisotropy as u32,
        frame: r.frame_aware,
        swing: r.swing_nodes,
        count: false,
        compact: matches!(m, Method::Vmf | Method::VmfPaper),
        colour: false,
        separate: false,
    }
}

/// `chip`'s null device; without RADV, the one line saying what to install.
fn open(chip: &str) -> Result<Compiler, String> {
    Compiler::new(chip).map_err(|e| match e {
        IsaError::NoRadv(why) => why,
        e => e.to_string(),
    })
}

/// vmf's mesh pass over naive's, ACO's inverse throughput on `chip`, each
/// compiled as `fiberlod render` specialises it: `k` clusters, `render`'s
/// settings, `lights` lights, vmf in the compact layout if `compact`
/// (naive always reads the full one).
pub fn mesh_pass_ratio(chip: &str, k: u32, render: &RenderSpec, lights: u32, compact: bool) -> Result<f64, String> {
    let c = open(chip)?;
    let cost = |m: Method, compact: bool| {
        let taps = Taps { compact, ..taps_for(m, render) };
        let pair = isa::mesh_pass(m.index() as u32, k, &taps, lights).map_err(|e| format!("mesh shader, {m}: {e}"))?;
        c.compile(&pair).map(|s| s.inverse_throughput).map_err(|e| format!("{chip}: mesh shader, {m}: {e}"))
    };
    let naive = cost(Method::Naive, false)?;
    let vmf = cost(Method::Vmf, compact)?;
    Ok(vmf / naive)
}

/// Compiles every method's shaders on every chip.
pub fn measure(a: &IsaArgs) -> Result<IsaReport, String> {
    let (source, k, render, lights) = settings(a.scene.as_deref())?;
    let mut chips = Vec::new();
    for chip in CHIPS {
        let c = open(chip)?;
        let mut rows: Vec<IsaRow> = Vec::new();
        for shader in ["mesh", "export"] {
            let first = rows.len();
            for m in Method::ALL {
                let taps = taps_for(m, &render);
                let pair = match shader {
                    "mesh" => isa::mesh_pass(m.index() as u32, k, &taps, lights),
                    _ => isa::exported(&taps.overrides(m.index() as u32, k).to_vec()),
                }
                .map_err(|e| format!("{shader} shader, {m}: {e}"))?;
                let stats = c.compile(&pair).map_err(|e| format!("{chip}: {shader} shader, {m}: {e}"))?;
                let naive = rows.get(first).map(|r: &IsaRow| r.stats.clone()).unwrap_or_else(|| stats.clone());
                let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
                rows.push(IsaRow {
                    shader,
                    method: m.name(),
                    instructions_x_naive: ratio(stats.instructions, naive.instructions),
                    latency_x_naive: ratio(stats.latency, naive.latency),
                    inverse_throughput_x_naive: ratio(stats.inverse_throughput, naive.inverse_throughput),
                    stats,
                });
            }
        }
        let mut light_rows: Vec<IsaRow> = Vec::new();
        for (n, shader) in [(1, "mesh, 1 light"), (crate::bench::MANY_LIGHTS as u32, "mesh, 8 lights")] {
            let m = Method::Vmf;
            let pair = isa::mesh_pass(m.index() as u32, k, &taps_for(m, &render), n)
                .map_err(|e| format!("{shader} shader, {m}: {e}"))?;
            let stats = c.compile(&pair).map_err(|e| format!("{chip}: {shader} shader, {m}: {e}"))?;
            let one = light_rows.first().map(|r| r.stats.clone()).unwrap_or_else(|| stats.clone());
            let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
            light_rows.push(IsaRow {
                shader,
                method: m.name(),
                instructions_x_naive: ratio(stats.instructions, one.instructions),
                latency_x_naive: ratio(stats.latency, one.latency),
                inverse_throughput_x_naive: ratio(stats.inverse_throughput, one.inverse_throughput),
                stats,
            });
        }
        chips.push(IsaChip {
            chip: chip.into(),
            architecture: architecture(chip),
            device: c.name.clone(),
            driver: c.driver.clone(),
            rows,
            lights: light_rows,
        });
    }
    Ok(IsaReport {
        source,
        k,
        taps: render.taps,
        anisotropy: render.anisotropy as u32,
        frame_aware: render.frame_aware,
        swing_nodes: render.swing_nodes,
        lights,
        chips,
    })
}

/// The report as Markdown tables, one per chip.
pub fn markdown(r: &IsaReport) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "Fragment shaders on RADV null devices (ACO), K = {}, taps {}, anisotropy {}, frame-aware {}, swing nodes {}, \
{} light(s) in the mesh pass ({}); × naive: instructions, latency, inverse throughput over naive's on the same chip \
and shader.\n",
        r.k,
        r.taps,
        r.anisotropy,
        if r.frame_aware { "on" } else { "off" },
        if r.swing_nodes { "on" } else { "off" },
        r.lights,
        r.source
    );
    for c in &r.chips {
        let _ = writeln!(s, "\n{} ({}): {}, {}\n", c.chip, c.architecture, c.device, c.driver.trim());
        s += "| shader | method | instructions | VGPRs | SGPRs | spilled VGPRs | spilled SGPRs | scratch (B) | waves per SIMD | latency | inverse throughput | × naive (instr., latency, inv. tp) |\n";
        s += "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        for (i, row) in c.rows.iter().chain(&c.lights).enumerate() {
            if i == c.rows.len() {
                s += "\nvmf's mesh pass under 1 and 8 lights (MATH.md §2.7); × here: over the one-light row.\n\n";
                s += "| shader | method | instructions | VGPRs | SGPRs | spilled VGPRs | spilled SGPRs | scratch (B) | waves per SIMD | latency | inverse throughput | × 1 light (instr., latency, inv. tp) |\n";
                s += "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
            }
            let t = &row.stats;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2}×, {:.2}×, {:.2}× |",
                row.shader,
                row.method,
                t.instructions,
                t.vgprs,
                t.sgprs,
                t.spilled_vgprs,
                t.spilled_sgprs,
                t.scratch_bytes,
                t.waves_per_simd,
                t.latency,
                t.inverse_throughput,
                row.instructions_x_naive,
                row.latency_x_naive,
                row.inverse_throughput_x_naive
            );
        }
    }
    s
}

/// Compiles, prints the tables and writes the JSON.
pub fn run(a: IsaArgs) -> Result<(), String> {
    crate::output::check_json_folder(a.json.as_deref())?;
    let report = measure(&a)?;
    crate::output::write_stdout_block(&markdown(&report));
    if let Some(path) = &a.json {
        crate::output::write_json(path, &report)?;
    }
    Ok(())
}
