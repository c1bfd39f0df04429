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
