//! `fiberlod view` in a real window: each run opens it under Xvfb (Debian
//! package `xvfb`) on the default adapter (lavapipe in CI), draws a few
//! frames, saves the view and exits. The view must be the image that
//! `fiberlod render` draws of the same view, and scripted input must change it.

mod common;

use common::{fails, stderr, Tmp};
use fiberlod::image::srgb_to_linear;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::Mutex;

/// One Xvfb at a time: `xvfb-run -a` picks a free display number, but two
/// starting at once can pick the same one.
static XVFB: Mutex<()> = Mutex::new(());

fn view(tmp: &Tmp, args: &[&str]) -> Output {
    let _one = XVFB.lock().unwrap_or_else(|e| e.into_inner());
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24", env!("CARGO_BIN_EXE_fiberlod"), "view"])
        .args(args)
        .current_dir(&tmp.0)
        .output()
        .unwrap_or_else(|e| panic!("xvfb-run: {e}: the viewer tests need Xvfb (apt-get install -y xvfb)"));
    assert!(out.status.success(), "view {args:?} failed:\n{}", stderr(&out));
    out
}

/// An 8-bit sRGB PNG as linear values.
fn linear_png(path: &Path) -> (u32, u32, Vec<f64>) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    let (w, h) = img.dimensions();
    (w, h, img.into_raw().into_iter().map(|b| f64::from(srgb_to_linear(f32::from(b) / 255.0))).collect())
}

fn rel_mse(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    num / den
}

fn sidecar(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Renders a screenshot's sidecar with `fiberlod render` and returns the
/// relative MSE of the screenshot's PNG against the render's PNG.
fn against_render(tmp: &Tmp, shot: &str) -> f64 {
    let json = format!("{shot}.json");
    let exr = format!("{shot}.render.exr");
    let exposure = sidecar(&tmp.path(&json))["view"]["exposure"].as_f64().unwrap().to_string();
    let out = tmp.run(&["render", &json, "--exposure", &exposure, "-o", &exr]);
    assert!(out.status.success(), "render {json}: {}", stderr(&out));
    let (w, h, a) = linear_png(&tmp.path(&format!("{shot}.png")));
    let (w2, h2, b) = linear_png(&tmp.path(&format!("{shot}.render.png")));
    assert_eq!((w, h), (w2, h2), "{shot}: the render has the view's size");
    rel_mse(&a, &b)
}

fn not_blank(v: &[f64]) -> bool {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / v.len() as f64;
    mean > 0.02 && var.sqrt() > 0.02
}

/// The window's view of plane-persp, drawn by the viewer, is `fiberlod
/// render`'s image of the view its sidecar records (relative MSE ≤ 1e-3;
/// both tonemap with the same formula, so they differ only where `pow`'s
/// last bits round a byte the other way); a scripted drag and a method
/// change move the image, and the moved view reproduces as well; the
/// screenshot of the whole window holds the panel.
#[test]
fn the_window_shows_what_render_draws_and_input_moves_it() {
    let tmp = Tmp::new("view");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/plane-persp.toml");
    view(&tmp, &[scene, "--size", "320x180", "--frames", "2", "--screenshot", "still.png"]);
    let (_, _, still) = linear_png(&tmp.path("still.png"));
    assert!(not_blank(&still), "the view is blank");
    let e = against_render(&tmp, "still");
    eprintln!("still view against fiberlod render: relative MSE {e:.2e}");
    assert!(e <= 1e-3, "relative MSE {e}");
    // The whole window: the view with the panel drawn over part of it.
    let (_, _, window) = linear_png(&tmp.path("still.window.png"));
    let e = rel_mse(&window, &still);
    assert!(e > 1e-3, "the window's own content should hold the panel (relative MSE {e} against the view)");

    std::fs::write(
        tmp.path("input.toml"),
        "[[event]]\nframe = 1\ndrag = { from = [160, 90], to = [220, 70] }\n[[event]]\nframe = 2\nmethod = \"naive\"\n",
    )
    .unwrap();
    view(&tmp, &[scene, "--size", "320x180", "--frames", "4", "--script", "input.toml", "--screenshot", "moved.png"]);
    let (_, _, moved) = linear_png(&tmp.path("moved.png"));
    let e = rel_mse(&moved, &still);
    eprintln!("after a drag and a method change: relative MSE {e:.2e} against the still view");
    assert!(e > 1e-2, "scripted input did not change the image (relative MSE {e})");
    let (a, b) = (sidecar(&tmp.path("still.json")), sidecar(&tmp.path("moved.json")));
    assert_ne!(a["scene"]["camera"]["eye"], b["scene"]["camera"]["eye"], "the drag moved the camera");
    assert_eq!(b["scene"]["render"]["method"], "naive");
    let e = against_render(&tmp, "moved");
    assert!(e <= 1e-3, "the moved view against its render: relative MSE {e}");
}

/// The split view against the progressive reference shows a divider and
/// accumulates passes; a camera path places the camera; the LoD overlay
/// is in colour where the image is grey.
#[test]
fn split_view_overlays_and_camera_paths() {
    let tmp = Tmp::new("view-split");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/plane-persp.toml");
    view(&tmp, &[scene, "--size", "200x120", "--frames", "6", "--split", "reference", "--screenshot", "split.png"]);
    let img = image::open(tmp.path("split.png")).unwrap().to_rgb8();
    // The divider is the white column at half the width.
    assert!((0..120).all(|y| img.get_pixel(100, y).0 == [255, 255, 255]), "no divider at x = 100");
    let s = sidecar(&tmp.path("split.json"));
    assert_eq!(s["view"]["right"], "reference");
    assert!(s["view"]["reference_spp"].as_u64().unwrap() >= 1, "{s}");

    view(&tmp, &[scene, "--size", "200x120", "--frames", "2", "--overlay", "lod", "--screenshot", "lod.png"]);
    let lod = image::open(tmp.path("lod.png")).unwrap().to_rgb8();
    let coloured = lod.pixels().filter(|p| p.0.iter().max().unwrap() - p.0.iter().min().unwrap() > 40).count();
    assert!(coloured > 200 * 120 / 4, "the LoD overlay is not in false colour ({coloured} coloured pixels)");

    view(&tmp, &[scene, "--size", "200x120", "--frames", "8", "--camera-path", "dolly", "--screenshot", "dolly.png"]);
    let d = sidecar(&tmp.path("dolly.json"));
    let eye = d["scene"]["camera"]["eye"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
    let dist = (eye[0] * eye[0] + (eye[1] - 6.0).powi(2) + eye[2] * eye[2]).sqrt();
    // The dolly's last frame, 7 of 8, is on its way back in: farther than the scene's 12.1.
    assert!(dist > 13.0, "the dolly did not move the camera out: distance {dist}");
}

/// `view MESH --map M --tiles N --rotate DEG` tiles and turns the mesh's
/// map: the view changes, its sidecar records both, and `fiberlod render`
/// of the sidecar draws the same image.
#[test]
fn a_mesh_with_a_tiled_turned_map() {
    let tmp = Tmp::new("view-tiles");
    std::fs::write(
        tmp.path("cloth.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .unwrap();
    let base = ["cloth.obj", "--map", "builtin:twill", "--size", "160x90", "--frames", "1", "--no-panel"];
    view(&tmp, &[&base[..], &["--screenshot", "plain.png"]].concat());
    view(&tmp, &[&base[..], &["--tiles", "6", "--rotate", "45", "--screenshot", "turned.png"]].concat());
    let s = sidecar(&tmp.path("turned.json"));
    assert_eq!(s["scene"]["texture"]["tiles"], 6.0, "{s}");
    assert_eq!(s["scene"]["texture"]["rotation_deg"], 45.0, "{s}");
    let (_, _, plain) = linear_png(&tmp.path("plain.png"));
    let (_, _, turned) = linear_png(&tmp.path("turned.png"));
    let e = rel_mse(&turned, &plain);
    assert!(e > 1e-3, "--tiles and --rotate did not change the view (relative MSE {e})");
    let e = against_render(&tmp, "turned");
    assert!(e <= 1e-3, "the tiled, turned view against its render: relative MSE {e}");
}

/// Writes `garment.gltf` and its `garment.bin` in `tmp`: a mesh 'Garment'
/// of one primitive per `(x0, x1, material)`, the quad x0..x1 × −1..1 in
/// the z = 0 plane with its UVs 0..1 across it, and `materials` (JSON).
fn garment(tmp: &Tmp, materials: &str, quads: &[(f32, f32, usize)]) {
    let (mut bin, mut views, mut accessors, mut prims) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    for &(x0, x1, material) in quads {
        let a = accessors.len();
        for (bytes, acc) in [
            (
                f(&[x0, -1.0, 0.0, x1, -1.0, 0.0, x1, 1.0, 0.0, x0, 1.0, 0.0]),
                format!(r#""componentType":5126,"count":4,"type":"VEC3","min":[{x0},-1,0],"max":[{x1},1,0]"#),
            ),
            (f(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]), r#""componentType":5126,"count":4,"type":"VEC2""#.into()),
            (
                [0u32, 1, 2, 0, 2, 3].iter().flat_map(|x| x.to_le_bytes()).collect(),
                r#""componentType":5125,"count":6,"type":"SCALAR""#.into(),
            ),
        ] {
            views.push(format!(r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#, bin.len(), bytes.len()));
            accessors.push(format!(r#"{{"bufferView":{},{acc}}}"#, views.len() - 1));
            bin.extend_from_slice(&bytes);
        }
        prims.push(format!(
            r#"{{"attributes":{{"POSITION":{a},"TEXCOORD_0":{}}},"indices":{},"material":{material}}}"#,
            a + 1,
            a + 2
        ));
    }
    std::fs::write(tmp.path("garment.bin"), &bin).unwrap();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_materials_anisotropy"],"materials":{materials},
"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"name":"Garment","primitives":[{}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"uri":"garment.bin","byteLength":{}}}]}}"#,
        prims.join(","),
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    std::fs::write(tmp.path("garment.gltf"), json).unwrap();
}

/// The mean of linear RGB `img` (`w` pixels wide) over third `t` of its
/// width, clear of the thirds' edges by an eighth of a third.
fn third(img: &[f64], w: usize, t: usize) -> [f64; 3] {
    let (h, cw) = (img.len() / 3 / w, w / 3);
    let mut sum = [0.0; 3];
    for y in 0..h {
        for x in cw * t + cw / 8..cw * (t + 1) - cw / 8 {
            for (c, s) in sum.iter_mut().enumerate() {
                *s += img[3 * (y * w + x) + c];
            }
        }
    }
    sum.map(|s| s / (h * (cw - cw / 4)) as f64)
}

/// `fiberlod view` of a glTF garment with `texture.map = "materials"` (a
/// scene file), and of the glTF itself with `--map materials`: its
/// first quad's material ('Buttons') has no KHR_materials_anisotropy, so
/// that quad is skipped and named in a `warning:` line; a red 'Denim' and
/// a green 'Silk' (directions 90° apart) are each drawn on their own quad
/// in their own colour; the sidecar keeps `materials`, and `fiberlod
/// render` of it draws the view's image (relative MSE ≤ 1e-3), with the
/// framed perspective camera of a mesh opened on its own too.
#[test]
fn a_gltf_with_materials_draws_each_primitive_in_its_own() {
    let tmp = Tmp::new("view-materials");
    let materials = r#"[{"name":"Buttons","pbrMetallicRoughness":{"baseColorFactor":[0.9,0.9,0.9,1]}},
{"name":"Denim","pbrMetallicRoughness":{"baseColorFactor":[0.8,0.05,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8}}},
{"name":"Silk","pbrMetallicRoughness":{"baseColorFactor":[0.05,0.8,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8,"anisotropyRotation":1.5707964}}}]"#;
    garment(&tmp, materials, &[(-3.0, -1.0, 0), (-1.0, 1.0, 1), (1.0, 3.0, 2)]);
    // The three quads side by side across the view, each a third of it.
    let scene = "[mesh]\nkind = \"file\"\npath = \"garment.gltf\"\n[camera]\nkind = \"orthographic\"\n\
eye = [0.0, -1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nheight = 2.0\n[[light]]\n\
kind = \"directional\"\ntowards = [0.3, 0.5, -0.8]\nirradiance = 1.0\n[material]\npreset = \"demo\"\n\
[texture]\nmap = \"materials\"\ntiles = 8\nk = 8\n[render]\nmethod = \"vmf\"\nsize = [192, 64]\n";
    std::fs::write(tmp.path("garment.toml"), scene).unwrap();
    let warning = "warning: skipped mesh 0 'Garment' primitive 0: its material 0 'Buttons' has no \
KHR_materials_anisotropy, so no fibre direction";
    let drawn = "2 materials drawn, each on its own primitives: material 1 'Denim', material 2 'Silk'";
    let runs: [&[&str]; 2] = [&["garment.toml", "--size", "192x64"], &["garment.gltf", "--map", "materials"]];
    for (run, shot) in runs.into_iter().zip(["scene", "mesh"]) {
        let png = format!("{shot}.png");
        let out = view(&tmp, &[run, &["--frames", "2", "--no-panel", "--screenshot", &png]].concat());
        let warnings: Vec<String> =
            stderr(&out).lines().filter(|l| l.starts_with("warning: ")).map(String::from).collect();
        assert_eq!(warnings, [warning], "{shot}: {}", stderr(&out));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(drawn), "{shot}: {text}");
        let s = sidecar(&tmp.path(&format!("{shot}.json")));
        assert_eq!(s["scene"]["texture"]["map"], "materials", "{s}");
        let e = against_render(&tmp, shot);
        eprintln!("{shot}: the view against fiberlod render: relative MSE {e:.2e}");
        assert!(e <= 1e-3, "{shot}: relative MSE {e}");
    }
    let (w, _, img) = linear_png(&tmp.path("scene.png"));
    let [buttons, denim, silk] = [0, 1, 2].map(|t| third(&img, w as usize, t));
    eprintln!("buttons {buttons:?}, denim {denim:?}, silk {silk:?}");
    assert!(buttons.iter().all(|&c| c < 1e-3), "the skipped primitive is not drawn: {buttons:?}");
    assert!(denim[0] > 1.5 * silk[0] && silk[1] > 1.5 * denim[1], "denim {denim:?}, silk {silk:?}");
    assert!(denim[0] > 1.5 * denim[1] && silk[1] > 1.5 * silk[0], "denim {denim:?}, silk {silk:?}");
    // A mesh that is not glTF has no materials to read: refused before a window opens.
    std::fs::write(tmp.path("quad.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n").unwrap();
    fails(&tmp, &["view", "quad.obj", "--map", "materials", "--frames", "1"], &["--map materials", "quad.obj"]);
}

/// Bad arguments are refused before a window opens, by name.
#[test]
fn bad_view_arguments_are_refused() {
    let tmp = Tmp::new("view-bad");
    fails(&tmp, &["view", "cloth.xyz", "--frames", "1"], &["cloth.xyz", ".flbake"]);
    fails(&tmp, &["view", "builtin:knit", "--screenshot", "a.png"], &["--screenshot", "--frames"]);
    fails(&tmp, &["view", "builtin:knit", "--frames", "2", "--screenshot", "a.jpg"], &["a.jpg", ".png"]);
    std::fs::write(tmp.path("late.toml"), "[[event]]\nframe = 5\nkey = \"R\"\n").unwrap();
    fails(&tmp, &["view", "builtin:knit", "--frames", "2", "--script", "late.toml"], &["frame 5", "--frames 2"]);
    std::fs::write(tmp.path("bad.toml"), "[[event]]\nframe = 1\nkey = \"Z\"\n").unwrap();
    fails(&tmp, &["view", "builtin:knit", "--frames", "2", "--script", "bad.toml"], &["bad.toml", "event[0]", "'Z'"]);
    fails(&tmp, &["view", "builtin:knit", "--split", "best"], &["--split", "best"]);
    fails(&tmp, &["view", "builtin:knit", "--tiles", "0"], &["--tiles = 0", "positive"]);
    fails(&tmp, &["view", "builtin:knit", "--rotate", "-1000"], &["--rotate = -1000", "±360"]);
}
