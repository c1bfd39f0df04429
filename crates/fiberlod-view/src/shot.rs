//! Screenshots: the view as the window shows it (PNG, without the panel),
//! the left method's linear radiance (EXR), and a JSON sidecar holding the
//! scene as drawn (camera, lights, material, render settings, method,
//! size) and the view's settings. `fiberlod render OUT.json -o X.exr`
//! reads the sidecar as a scene file and draws the left side again; a
//! scene with `texture.map = "materials"` keeps it (its mesh's path made
//! absolute), so that render draws each primitive from its own material
//! again.
//! The three files are written whole or not at all.

use crate::viewer::{Side, Viewer};
use fiberlod::fs::Batch;
use fiberlod_wgpu::Gpu;
use std::path::{Path, PathBuf};

/// The sidecar's format version.
pub const SIDECAR_VERSION: u32 = 1;

/// The three files of a screenshot named `png` (its extension must be .png).
pub fn paths(png: &Path) -> Result<(PathBuf, PathBuf, PathBuf), String> {
    if png.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png")) {
        return Err(format!(
            "{}: a screenshot is named by its .png (an .exr and a .json are written beside it)",
            png.display()
        ));
    }
    Ok((png.to_path_buf(), png.with_extension("exr"), png.with_extension("json")))
}

/// The sidecar of the viewer's current view.
pub fn sidecar(v: &Viewer, size: (u32, u32), png: &Path) -> serde_json::Value {
    let scene = v.scene_at(size);
    let right = match v.settings.right {
        Side::None => serde_json::Value::Null,
        Side::Method(m) => m.name().into(),
        Side::Reference => "reference".into(),
    };
    let json = png.with_extension("json");
    serde_json::json!({
        "fiberlod_view": SIDECAR_VERSION,
        "scene": scene,
        "view": {
            "left": v.settings.left.name(),
            "right": right,
            "split": v.settings.split,
            "overlay": v.settings.overlay.name(),
            "exposure": v.exposure(),
            "reference_spp": v.reference_spp(),
            "window": [size.0, size.1],
            "png": "the window's view, without the panel, tonemapped at `exposure`",
            "exr": "the left method's linear radiance",
        },
        "reproduce": format!(
            "fiberlod render {} --exposure {} -o {}",
            json.display(),
            v.exposure(),
            png.with_extension("render.exr").display()
        ),
    })
}

/// Writes the screenshot of the last drawn view; the PNG's path names it.
pub fn write(gpu: &Gpu, v: &Viewer, png: &Path) -> Result<(), String> {
    let (png, exr, json) = paths(png)?;
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let (w, h, rgb) = v.read_view(gpu)?;
    let left = v.read_left(gpu)?;
    let side = sidecar(v, (w, h), &png);
    let e = |e: fiberlod::Error| e.to_string();
    let mut out = Batch::new();
    out.stage(&png, &fiberlod::image::encode_rgb8_png(&png, w, h, &rgb).map_err(e)?).map_err(e)?;
    out.stage(&exr, &left.encode_exr(&exr).map_err(e)?).map_err(e)?;
    let text = serde_json::to_string_pretty(&side).expect("a sidecar serialises") + "\n";
    out.stage(&json, text.as_bytes()).map_err(e)?;
    out.commit().map_err(e)?;
    Ok(())
}
