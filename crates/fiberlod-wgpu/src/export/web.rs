//! `fiberlod export --web DIR`: the standalone WebGPU page
//! (`examples/webgpu/`, plain JavaScript modules, no build step) with the
//! export beside it in `DIR/export/` and the demo scenes' meshes, cameras
//! and lights in `DIR/scenes/`, so that `python3 -m http.server -d DIR`
//! serves a working demo.
//!
//! The page's files are compiled into fiberlod ([`PAGE`]); the scenes are
//! the repository's `scenes/plane-persp.toml`, `scenes/dress.toml` and
//! `scenes/plane-lights.toml` (eight lights)
//! ([`SCENES`]), their meshes made by `fiberlod_scene` as `render` makes
//! them. Each scene is `NAME.json` (camera, lights, counts) and `NAME.bin`
//! (14 `f32` per vertex: position, uv, tangent, bitangent, normal; then
//! `u32` indices), little-endian.

use super::ExportError;
use fiberlod_scene::mesh::Mesh;
use fiberlod_scene::scene_file::{Camera, MeshSpec, SceneFile};
use serde_json::json;

/// The page's files: path in the folder, text.
pub const PAGE: &[(&str, &str)] = &[
    ("index.html", include_str!("../../../../examples/webgpu/index.html")),
    ("fiberlod.js", include_str!("../../../../examples/webgpu/fiberlod.js")),
    ("ktx2.js", include_str!("../../../../examples/webgpu/ktx2.js")),
    ("orbit.js", include_str!("../../../../examples/webgpu/orbit.js")),
    ("page.wgsl", include_str!("../../../../examples/webgpu/page.wgsl")),
    ("display.wgsl", include_str!("../../../../examples/webgpu/display.wgsl")),
];

/// The demo scenes the page draws: name, scene file text.
pub const SCENES: &[(&str, &str)] = &[
    ("plane-persp", include_str!("../../../../scenes/plane-persp.toml")),
    ("dress", include_str!("../../../../scenes/dress.toml")),
    ("plane-lights", include_str!("../../../../scenes/plane-lights.toml")),
];

/// Quads per side of the page's plane. `render` draws the plane as two
/// triangles; SwiftShader (headless Chromium's WebGPU) interpolates UVs
/// across triangles that large, part behind the camera, with errors of
/// 0.005–0.2 in UV (a mean of 11 texels of the 256² map at 160 tiles on
/// plane-persp, where lavapipe is within 1e-5 of the exact ray–plane UV;
/// docs/DESIGN.md "Export and the WebGPU page"). The same plane in 64 × 64 quads has
/// the same UVs, exactly, and small triangles.
pub const PLANE_QUADS: u32 = 64;

/// Scene `name`'s two files: `scenes/NAME.json` and `scenes/NAME.bin`.
pub fn scene_files(name: &str, scene: &SceneFile) -> Result<Vec<(String, Vec<u8>)>, ExportError> {
    let mesh = match scene.mesh {
        MeshSpec::Plane { size } => {
            let mut m = Mesh::plane_quads(size, scene.texture.tiles, PLANE_QUADS);
            m.rotate_map(scene.texture.rotation_deg);
            m
        }
        _ => scene.mesh().map_err(|e| ExportError::Options(format!("scene {name}: mesh: {e}")))?,
    };
    let mut bin: Vec<u8> = Vec::with_capacity(mesh.vertices.len() * 56 + mesh.indices.len() * 4);
    for v in &mesh.vertices {
        for x in v.position.iter().chain(&v.uv).chain(&v.tangent).chain(&v.bitangent).chain(&v.normal) {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in &mesh.indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let Camera::Perspective { eye, target, up, fov_deg } = scene.camera else {
        return Err(ExportError::Options(format!("scene {name}: the page draws perspective cameras only")));
    };
    let lights: Vec<_> = scene
        .lights
        .iter()
        .map(|l| {
            let g = crate::passes::mesh::gpu_light(l);
            json!({"pos_or_dir": g.pos_or_dir, "radiance": &g.radiance[..3], "axis": g.axis, "cone": g.cone})
        })
        .collect();
    let meta = json!({
        "name": name,
        "mesh": format!("scenes/{name}.bin"),
        "vertices": mesh.vertices.len(),
        "indices": mesh.indices.len(),
        "floats_per_vertex": 14,
        "camera": {"eye": eye, "target": target, "up": up, "fov_deg": fov_deg},
        "lights": lights,
        "size": scene.render.size,
        "method": scene.render.method,
    });
    Ok(vec![
        (format!("scenes/{name}.json"), (serde_json::to_string_pretty(&meta).unwrap() + "\n").into_bytes()),
        (format!("scenes/{name}.bin"), bin),
    ])
}

/// Every file of the page and its scenes, export aside.
pub fn files() -> Result<Vec<(String, Vec<u8>)>, ExportError> {
    let mut out: Vec<(String, Vec<u8>)> = PAGE.iter().map(|(p, s)| (p.to_string(), s.as_bytes().to_vec())).collect();
    let mut names = Vec::new();
    for (name, text) in SCENES {
        let scene = SceneFile::parse(text).map_err(|e| ExportError::Options(format!("scene {name}: {e}")))?;
        out.extend(scene_files(name, &scene)?);
        names.push(*name);
    }
    out.push(("scenes/index.json".into(), (json!({ "scenes": names }).to_string() + "\n").into_bytes()));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The page's WGSL, appended to the exported library as the page does,
    /// validates; each scene's binary holds its counts.
    #[test]
    fn the_page_shader_and_scenes_are_whole() {
        let lib = super::super::shaders::wgsl(&vec![("METHOD", 4.0), ("K", 16.0)]).unwrap();
        let page = PAGE.iter().find(|(p, _)| *p == "page.wgsl").unwrap().1;
        let src = format!("{lib}\n{page}");
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap();
        let files = files().unwrap();
        for (name, _) in SCENES {
            let meta: serde_json::Value =
                serde_json::from_slice(&files.iter().find(|(p, _)| *p == format!("scenes/{name}.json")).unwrap().1)
                    .unwrap();
            let bin = &files.iter().find(|(p, _)| *p == format!("scenes/{name}.bin")).unwrap().1;
            let (v, i) = (meta["vertices"].as_u64().unwrap() as usize, meta["indices"].as_u64().unwrap() as usize);
            assert_eq!(bin.len(), v * 56 + i * 4, "{name}");
            assert!(v >= 4 && i >= 6);
        }
    }
}
