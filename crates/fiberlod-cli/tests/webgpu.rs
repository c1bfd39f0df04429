//! The standalone WebGPU page (`examples/webgpu/`, written by `fiberlod
//! export --web`) in headless Chromium (Debian package `chromium`, which
//! with `--enable-unsafe-webgpu` gives a SwiftShader adapter). A small HTTP
//! server here serves the folder and takes the page's reports: in test
//! mode the page draws a scene at the scene file's camera into an
//! `rgba32float` target and POSTs its pixels, which must be `fiberlod
//! render`'s image of the same view; the interactive page POSTs a PNG of
//! its canvas. No script or WebGPU validation error may be logged.

mod common;

use common::{say, Tmp};
use fiberlod::image::Image;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const SCENES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes");

/// The bodies POSTed so far, by path.
type Posts = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

/// Serves `root` on 127.0.0.1 (a free port) until the test ends; every
/// POST's body is kept by path.
struct Server {
    port: u16,
    posts: Posts,
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" => "text/javascript",
        "json" => "application/json",
        "wgsl" | "md" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

impl Server {
    fn start(root: PathBuf) -> Server {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let posts: Posts = Arc::default();
        let keep = posts.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().flatten() {
                let (root, keep) = (root.clone(), keep.clone());
                std::thread::spawn(move || {
                    let mut reader = BufReader::new(stream.try_clone().unwrap());
                    let mut line = String::new();
                    if reader.read_line(&mut line).is_err() {
                        return;
                    }
                    let mut parts = line.split_whitespace();
                    let (method, target) =
                        (parts.next().unwrap_or("").to_string(), parts.next().unwrap_or("/").to_string());
                    let mut length = 0usize;
                    loop {
                        let mut h = String::new();
                        if reader.read_line(&mut h).is_err() || h.trim().is_empty() {
                            break;
                        }
                        if let Some(v) = h.to_ascii_lowercase().strip_prefix("content-length:") {
                            length = v.trim().parse().unwrap_or(0);
                        }
                    }
                    let mut out = stream;
                    if method == "POST" {
                        let mut body = vec![0; length];
                        let _ = reader.read_exact(&mut body);
                        keep.lock().unwrap().push((target, body));
                        let _ = out.write_all(b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
                        return;
                    }
                    let rel = target.split('?').next().unwrap().trim_start_matches('/');
                    let path = root.join(if rel.is_empty() { "index.html" } else { rel });
                    match std::fs::read(&path) {
                        Ok(bytes) if !rel.contains("..") => {
                            let head = format!(
                                "HTTP/1.1 200 OK\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                                content_type(&path),
                                bytes.len()
                            );
                            let _ = out.write_all(head.as_bytes()).and_then(|_| out.write_all(&bytes));
                        }
                        _ => {
                            let _ = out
                                .write_all(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
                        }
                    }
                });
            }
        });
        Server { port, posts }
    }

    /// The body POSTed to `path`, waiting up to `limit`.
    fn wait_for(&self, path: &str, limit: Duration, browser: &mut Child) -> Vec<u8> {
        let t0 = Instant::now();
        loop {
            if let Some((_, body)) = self.posts.lock().unwrap().iter().find(|(p, _)| p == path) {
                return body.clone();
            }
            if let Ok(Some(status)) = browser.try_wait() {
                panic!("chromium exited ({status}) before the page reported to {path}");
            }
            assert!(t0.elapsed() < limit, "the page did not report to {path} within {limit:?}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// Headless Chromium with WebGPU on `url`; its log (console lines
/// included) goes to `log`.
fn browser(profile: &Path, log: &Path, url: &str) -> Child {
    Command::new(common::chromium("the WebGPU page test"))
        .args(["--headless", "--no-sandbox", "--disable-dev-shm-usage", "--no-first-run", "--enable-unsafe-webgpu"])
        .args(["--enable-logging=stderr", "--v=0", "--window-size=1300,900"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::from(std::fs::File::create(log).unwrap()))
        .spawn()
        .expect("start chromium")
}

fn stop(mut child: Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// Console lines Chromium logged to `log` that are errors.
fn console_errors(log: &Path) -> Vec<String> {
    common::console_errors(&std::fs::read_to_string(log).unwrap_or_default())
}

fn base64_decode(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let v: Vec<u32> = chunk.iter().map(|&c| u32::from(value(c))).collect();
        let n = v.iter().enumerate().fold(0u32, |acc, (i, x)| acc | (x << (18 - 6 * i)));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

/// The page's test-mode image of `scene` with `method` at `size` against
/// `fiberlod render`'s, and no error logged. The two run the same WGSL on
/// different devices (SwiftShader, lavapipe). vmf is held to the issue's
/// relative MSE 1e-3 (measured 1.7e-5 on plane-persp, 6.2e-4 on the
/// dress, 1.4e-5 on plane-lights' eight lights in one
/// `fiberlod_shade_lights` call). The baselines' single sharp lobe per pixel magnifies the two
/// devices' differences (their footprints' LoD differs by a mean of
/// 0.006): measured 2.0e-3 (toksvig) to 2.6e-3 (moments, naive) on
/// plane-persp in either layout, so moments is held to 5e-3 (docs/DESIGN.md
/// "Export and the WebGPU page").
/// A coloured export (the shot-silk scene) is drawn with its colour: the
/// exported shader's COLOUR override and the compact level 0's rgba32uint.
/// The page draws the plane in 64 × 64 quads (`web::PLANE_QUADS`): as two
/// triangles, SwiftShader's UVs are off by a mean of 11 texels.
#[test]
fn the_webgpu_page_draws_what_render_draws() {
    let tmp = Tmp::new("webgpu");
    let site = tmp.path("site");
    let out = tmp.run(&["export", &format!("{SCENES}/plane-persp.toml"), "--web", site.to_str().unwrap()]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    for f in [
        "index.html",
        "fiberlod.js",
        "ktx2.js",
        "orbit.js",
        "page.wgsl",
        "display.wgsl",
        "export/manifest.json",
        "scenes/dress.bin",
        "scenes/plane-lights.json",
    ] {
        assert!(site.join(f).is_file(), "{f} is missing from the page folder");
    }
    // A coloured export too: the shot-silk scene's bake (the dress's mesh,
    // camera and lights, the silk material), drawn as the page's dress.
    let silk = tmp.path("site-silk");
    let out = tmp.run(&["export", &format!("{SCENES}/shot-silk.toml"), "--web", silk.to_str().unwrap()]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let (server, silk_server) = (Server::start(site.clone()), Server::start(silk));
    // (page scene, the scene file `fiberlod render` draws, method, size, bound, server)
    let cases = [
        ("plane-persp", "plane-persp", "vmf", (320, 180), 1e-3, &server),
        ("dress", "dress", "vmf", (200, 200), 1e-3, &server),
        // Eight lights (directional, point, spot) through one
        // `fiberlod_shade_lights` call per pixel.
        ("plane-lights", "plane-lights", "vmf", (320, 180), 1e-3, &server),
        ("plane-persp", "plane-persp", "moments", (320, 180), 5e-3, &server),
        // Silk's 1° R lobe magnifies the devices' LoD differences as the
        // baselines' sharp lobes do: measured 1.2e-3.
        ("dress", "shot-silk", "vmf", (200, 200), 2.5e-3, &silk_server),
    ];
    for (scene, file, method, (w, h), bound, server) in cases {
        let exr = tmp.path(&format!("{file}-{method}.exr"));
        let size = format!("{w}x{h}");
        // The page's bake is the export's: the compact layout, whatever the method.
        let r = tmp.run(&[
            "render",
            &format!("{SCENES}/{file}.toml"),
            "--method",
            method,
            "--layout",
            "compact",
            "--size",
            &size,
            "-o",
            exr.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", common::stderr(&r));
        let reference = Image::load_exr(&exr).unwrap();
        let report = format!("/result-{file}-{method}");
        let url = format!(
            "http://127.0.0.1:{}/index.html?test={scene}&method={method}&size={size}&report={report}",
            server.port
        );
        let log = tmp.path(&format!("chromium-{file}-{method}.log"));
        let mut child = browser(&tmp.path(&format!("profile-{file}-{method}")), &log, &url);
        let body = server.wait_for(&report, Duration::from_secs(180), &mut child);
        stop(child);
        let v: serde_json::Value = serde_json::from_slice(&body).expect("the page's report is JSON");
        assert_eq!(v["status"], "ok", "{scene} {method}: {}", v);
        assert_eq!(v["errors"].as_array().map(Vec::len), Some(0), "{scene} {method}: the page logged {}", v["errors"]);
        assert!(console_errors(&log).is_empty(), "{scene} {method}: {:?}", console_errors(&log));
        let floats: Vec<f32> = bytemuck::cast_slice(&base64_decode(v["rgba"].as_str().unwrap())).to_vec();
        assert_eq!(floats.len(), (w * h * 4) as usize);
        let mut page = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let p = &floats[((y * w + x) * 4) as usize..];
                page.set(x, y, glam::Vec3::new(p[0], p[1], p[2]));
            }
        }
        let e = fiberlod::metrics::rel_mse(&page, &reference).unwrap();
        say(&format!(
            "WebGPU page ({}) {file} {method} {size}: relative MSE {e:.3e} against fiberlod render",
            v["adapter"]
        ));
        assert!(e <= bound, "{file} {method}: relative MSE {e:e} against fiberlod render (bound {bound:e})");
        let lit = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| page.get(x, y).max_element() > 1e-3)
            .count();
        assert!(lit > (w * h / 10) as usize, "{scene}: the page's image is mostly black ({lit} lit pixels)");
    }
}

/// The interactive page draws the dress in a split view and shows it: a
/// PNG of its canvas (copied from an offscreen target, as headless Chromium
/// does not present WebGPU canvases) with both halves lit and the divider.
/// `FIBERLOD_WEBGPU_SHOT=PATH` keeps the PNG (README's picture).
#[test]
fn the_interactive_page_shows_the_split_view() {
    let tmp = Tmp::new("webgpu-shot");
    let site = tmp.path("site");
    let out = tmp.run(&["export", "builtin:knit", "--web", site.to_str().unwrap()]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let server = Server::start(site);
    let url =
        format!("http://127.0.0.1:{}/index.html?scene=dress&left=vmf&right=naive&present=copy&shot=/shot", server.port);
    let log = tmp.path("chromium.log");
    let mut child = browser(&tmp.path("profile"), &log, &url);
    let png = server.wait_for("/shot", Duration::from_secs(240), &mut child);
    stop(child);
    assert!(console_errors(&log).is_empty(), "{:?}", console_errors(&log));
    let img = image::load_from_memory(&png).expect("the page's PNG").into_rgb8();
    assert_eq!(img.dimensions(), (1280, 720));
    let lum = |x: u32, y: u32| img.get_pixel(x, y).0.iter().map(|&c| u32::from(c)).sum::<u32>();
    let half = |x0: u32, x1: u32| {
        (x0..x1).flat_map(|x| (0..720).map(move |y| (x, y))).filter(|&(x, y)| lum(x, y) > 30).count()
    };
    assert!(half(0, 630) > 20_000 && half(650, 1280) > 20_000, "both halves show the dress");
    assert!((0..720).filter(|&y| lum(640, y) == 765).count() > 700, "the divider is drawn at the middle");
    if let Some(path) = std::env::var_os("FIBERLOD_WEBGPU_SHOT") {
        std::fs::write(&path, &png).unwrap();
        say(&format!("wrote {}", Path::new(&path).display()));
    }
}
