//! `fiberlod view`: the interactive viewer (`fiberlod_view`).

use super::common::parse_size;
use anyhow::{anyhow, bail, Result};
use clap::Args;
use fiberlod_view::input::{Path3, Script};
use fiberlod_view::viewer::Side;
use fiberlod_wgpu::passes::composite::Overlay;
use std::path::PathBuf;

pub const VIEW_ABOUT: &str = "Opens a window and draws the scene live: orbit (left drag, arrows/WASD), pan (right \
or middle drag), zoom (wheel, Q/E); a method selector (1-5), a split view against a second method or the \
progressive reference (S; drag the divider, Space swaps the sides), overlays (F: ꟻLIP against the reference, L: \
the LoD, C: the clusters read), a panel (Tab) with the material, the bake's K and cluster mode (rebaked in the \
background), the render settings, the light (drag on a sphere) and each pass's time, and screenshots (P: PNG of \
the view, EXR, and a JSON sidecar that `fiberlod render SIDECAR.json` draws again). Drop a scene, sidecar, map, \
bake or mesh file on the window to open it. While the camera moves, the view is drawn at reduced resolution to \
fit --budget-ms, and refined when it rests.\n\nScripted (tests, screenshots): --frames N draws N frames, \
--screenshot OUT.png saves the view (and OUT.window.png, the whole window), --script FILE injects input, \
--camera-path drives the camera; then it exits.\n\nExample: fiberlod view scenes/dress.toml --split reference\n\
Without a display: xvfb-run -a fiberlod view scenes/dress.toml --frames 3 --screenshot shot.png";

#[derive(Args)]
pub struct ViewArgs {
    /// What to open: a scene file (.toml), a screenshot's sidecar (.json), a tangent map (.png, .exr or
    /// builtin:knit|plain|twill|satin) or a bake (.flbake), both on the plane-persp scene, or a mesh (.obj, .gltf,
    /// .glb) with --map.
    pub source: String,
    /// The tangent map of a mesh [default: builtin:knit], or `materials`: each primitive of a glTF mesh with its
    /// own material's KHR_materials_anisotropy and base colour.
    #[arg(long)]
    pub map: Option<String>,
    /// Map tiles across the mesh's UV range: its UVs are multiplied by N, a positive number [default: the scene's
    /// texture.tiles; 1 for a mesh, its UVs as they are].
    #[arg(long, value_name = "N")]
    pub tiles: Option<f32>,
    /// Turn the map on the surface by DEG degrees, within ±360 (the wale or warp direction): the UVs are turned
    /// before the shading frames are built, so the fibres turn with the pattern [default: the scene's
    /// texture.rotation_deg, 0 unless it says otherwise].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub rotate: Option<f32>,
    /// The window's size WxH in pixels.
    #[arg(long, value_parser = parse_size, default_value = "640x360")]
    pub size: (u32, u32),
    /// The method on the left, or separate (vmf with the mean yarn colour) [default: the scene's].
    #[arg(short, long)]
    pub method: Option<fiberlod_wgpu::passes::mesh::Shading>,
    /// The split view's right side: a method, or reference (the progressive reference) [default: no split].
    #[arg(long)]
    pub split: Option<String>,
    /// Overlay on the left side: none, flip (ꟻLIP against the reference), lod or clusters.
    #[arg(long, default_value = "none")]
    pub overlay: Overlay,
    /// Hide the panel (Tab shows it).
    #[arg(long)]
    pub no_panel: bool,
    /// A moving frame's budget in milliseconds: the view is drawn smaller while the camera moves, to fit it.
    #[arg(long, default_value_t = 50.0)]
    pub budget_ms: f64,
    /// Scripted: draw N frames (the last one whole), then exit.
    #[arg(long)]
    pub frames: Option<u32>,
    /// Scripted: before exiting, save the view as this PNG (with its EXR and JSON sidecar, and OUT.window.png, the
    /// whole window as shown).
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Scripted: input events by frame (TOML [[event]] tables: drag, key, scroll, method, screenshot; see
    /// docs/VIEWER.md).
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Scripted: the camera at each frame: dolly, orbit (`fiberlod video`'s paths over --frames), or a TOML file of
    /// [[camera]] keys (frame, eye, target).
    #[arg(long)]
    pub camera_path: Option<String>,
    /// Scripted: write each frame's timings (draw divisor, frame time, input wait) as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

pub fn run(a: ViewArgs) -> Result<()> {
    let scripted = a.frames.is_some();
    for (given, flag) in [
        (a.screenshot.is_some(), "--screenshot"),
        (a.script.is_some(), "--script"),
        (a.camera_path.is_some(), "--camera-path"),
        (a.report.is_some(), "--report"),
    ] {
        if given && !scripted {
            bail!("{flag} is for scripted runs: give --frames N as well");
        }
    }
    if a.frames == Some(0) {
        bail!("--frames 0: draw at least one frame");
    }
    if !(a.budget_ms.is_finite() && a.budget_ms > 0.0) {
        bail!("--budget-ms {}: give a positive number of milliseconds", a.budget_ms);
    }
    if let Some(p) = &a.report {
        super::common::require_extension("--report", p, &["json"])?;
    }
    if let Some(p) = &a.screenshot {
        fiberlod_view::shot::paths(p).map_err(|e| anyhow!("--screenshot {e}"))?;
    }
    let script = match &a.script {
        Some(p) => Script::load(p).map_err(|e| anyhow!(e))?,
        None => Script::default(),
    };
    if let (Some(last), Some(n)) = (script.last_frame(), a.frames) {
        if last >= n {
            bail!("--script: an event at frame {last}, but --frames {n} draws frames 0..{n}");
        }
    }
    let camera_path = a.camera_path.as_deref().map(Path3::load).transpose().map_err(|e| anyhow!(e))?;
    let right = match a.split.as_deref() {
        None => Side::None,
        Some("reference") => Side::Reference,
        Some(m) => Side::Method(m.parse().map_err(|e| anyhow!("--split: {e}, or reference"))?),
    };
    fiberlod_view::run(fiberlod_view::Options {
        source: a.source,
        map: a.map,
        tiles: a.tiles,
        rotate: a.rotate,
        size: a.size,
        frames: a.frames,
        screenshot: a.screenshot,
        script,
        camera_path,
        method: a.method,
        right,
        overlay: a.overlay,
        panel: !a.no_panel,
        budget_ms: a.budget_ms,
        report: a.report,
    })
    .map_err(|e| anyhow!(e))
}
