//! Bad input and broken surroundings, through the binary: each gets one
//! clear `error:` line naming the file, field or flag, or (a closed pipe)
//! a quiet exit — never a panic, a hang, a partial file or a NaN printed
//! as a result.

mod common;

use common::{fails, run_with_closed_stdout, run_with_timeout, stderr, succeeds, Tmp};
use std::process::{Command, Stdio};

/// A small bake to damage.
fn bake(tmp: &Tmp, name: &str) -> std::path::PathBuf {
    succeeds(tmp, &["pattern", "knit", "--resolution", "16", "--repeats", "2", "-o", "m.png"]);
    succeeds(tmp, &["bake", "m.png", "-k", "4", "-o", name]);
    tmp.path(name)
}

/// A closed pipe ends a printing command quietly, with status 0 as Unix
/// filters do (`fiberlod inspect x.flbake | head -1` used to panic, exit
/// 101); a full stdout is a one-line error.
#[test]
fn closed_pipes_and_full_disks_on_stdout() {
    let tmp = Tmp::new("pipe");
    let b = bake(&tmp, "b.flbake");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fiberlod"))
        .args(["inspect", b.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end before the command prints its first line.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success() && !err.contains("panicked"), "status {:?}: {err}", out.status);
    #[cfg(target_os = "linux")]
    {
        let full = std::fs::File::create("/dev/full").unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_fiberlod"))
            .args(["inspect", b.to_str().unwrap()])
            .stdout(full)
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.starts_with("error: cannot write to standard output") && !err.contains("panicked"), "{err}");
    }
}

/// A bake whose statistics are NaN but whose checksum is valid is refused
/// by `inspect`, naming the texel (it used to print NaN and exit 0).
#[test]
fn bakes_with_bad_statistics_are_refused() {
    let tmp = Tmp::new("badstats");
    let b = bake(&tmp, "b.flbake");
    let mut bytes = std::fs::read(&b).unwrap();
    // Level 0, texel 0, the tangent's weight (after the 44-byte header and 4 directions).
    let at = 44 + 12 * 4 + 12;
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let n = bytes.len() - 8;
    let sum = fiberlod::hash::fnv1a64(&bytes[..n]);
    bytes[n..].copy_from_slice(&sum.to_le_bytes());
    std::fs::write(tmp.path("nan.flbake"), bytes).unwrap();
    fails(&tmp, &["inspect", "nan.flbake"], &["nan.flbake", "level 0, texel (0, 0): tangent: non-finite value"]);
}

/// A symlink to a device is refused, not read until memory runs out.
#[cfg(unix)]
#[test]
fn devices_are_refused() {
    let tmp = Tmp::new("device");
    std::os::unix::fs::symlink("/dev/zero", tmp.path("zero.flbake")).unwrap();
    fails(&tmp, &["inspect", "zero.flbake"], &["zero.flbake", "character device"]);
    std::os::unix::fs::symlink("/dev/zero", tmp.path("zero.png")).unwrap();
    fails(&tmp, &["inspect", "zero.png"], &["zero.png", "character device"]);
}

/// Outputs are whole or absent: when the PNG beside an EXR cannot be
/// written, the EXR is not left behind either, and the same for a map and
/// its preview. A failed write names the path and does not say "decoding".
#[test]
fn failed_writes_leave_no_partial_outputs() {
    let tmp = Tmp::new("partial");
    std::fs::create_dir(tmp.path("x.png")).unwrap();
    let line = fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "-o", "x.exr"], &["x.png"]);
    assert!(!line.contains("decoding"), "{line}");
    assert!(!tmp.path("x.exr").exists(), "the EXR of a failed render is left behind");
    std::fs::create_dir(tmp.path("m.preview.png")).unwrap();
    fails(&tmp, &["pattern", "knit", "--resolution", "16", "--repeats", "2", "-o", "m.png"], &["m.preview.png"]);
    assert!(!tmp.path("m.png").exists(), "the map of a failed preview is left behind");
    // No temporary files either.
    let names: Vec<String> =
        std::fs::read_dir(&tmp.0).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
    // An EXR that cannot be written at all names it.
    std::fs::create_dir(tmp.path("d.exr")).unwrap();
    let line = fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "-o", "d.exr"], &["d.exr"]);
    assert!(!line.contains("decoding"), "{line}");
}

/// Every command creates its output's folder before any work, and its
/// errors name the path the user gave.
#[test]
fn outputs_into_missing_folders() {
    let tmp = Tmp::new("folders");
    succeeds(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "-o", "a/b/c.exr"]);
    assert!(tmp.path("a/b/c.exr").is_file() && tmp.path("a/b/c.png").is_file());
    succeeds(&tmp, &["pattern", "plain", "--resolution", "32", "-o", "p/q/m.png"]);
    assert!(tmp.path("p/q/m.png").is_file() && tmp.path("p/q/m.preview.png").is_file());
    succeeds(&tmp, &["bake", "p/q/m.png", "-k", "2", "-o", "r/s/m.flbake"]);
    assert!(tmp.path("r/s/m.flbake").is_file());
    // A folder that cannot be made (a file stands in the way) fails at once, naming the -o path.
    std::fs::write(tmp.path("file"), b"x").unwrap();
    fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "-o", "file/x.exr"], &["file/x.exr"]);
}

/// Flags that used to print NaN as a result (exit 0) are refused, naming
/// the flag; a NaN pixel in an image to score is refused naming the pixel.
#[test]
fn flags_and_images_that_gave_nan() {
    let tmp = Tmp::new("nan");
    fails(
        &tmp,
        &["render-ortho", "builtin:knit", "--lod", "3", "--size", "8", "--offset", "1e30,0", "-o", "a.exr"],
        &["--offset", "1e6"],
    );
    succeeds(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "8", "-o", "a.exr"]);
    fails(&tmp, &["diff", "a.exr", "a.exr", "--ppd", "1e-30"], &["--ppd"]);
    fails(&tmp, &["check-lobes", "--angles", "0"], &["--angles"]);
    // An EXR with one NaN pixel.
    let mut img = image::Rgb32FImage::from_pixel(8, 8, image::Rgb([0.5, 0.5, 0.5]));
    img.put_pixel(3, 5, image::Rgb([f32::NAN, 0.0, 0.0]));
    image::DynamicImage::ImageRgb32F(img).save(tmp.path("nan.exr")).unwrap();
    fails(&tmp, &["diff", "nan.exr", "a.exr"], &["nan.exr", "pixel (3, 5) is NaN"]);
}

/// A GPU command that works prints no `error:` line, whatever the
/// environment: the Vulkan loader stack's complaint about a missing or
/// invalid `XDG_RUNTIME_DIR` is silenced (it used to print twice).
#[test]
fn successful_gpu_commands_print_no_error() {
    let tmp = Tmp::new("xdg");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/plane-persp.toml");
    for xdg in [None, Some("/nonexistent/runtime")] {
        let mut c = Command::new(env!("CARGO_BIN_EXE_fiberlod"));
        c.args(["render", scene, "--size", "16x9", "-o", "x.exr"]).current_dir(&tmp.0);
        match xdg {
            None => c.env_remove("XDG_RUNTIME_DIR"),
            Some(d) => c.env("XDG_RUNTIME_DIR", d),
        };
        let out = c.output().unwrap();
        let err = stderr(&out);
        assert!(out.status.success(), "{err}");
        assert!(!err.to_lowercase().contains("error"), "XDG_RUNTIME_DIR {xdg:?}: {err}");
    }
}

fn scene(name: &str) -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/").to_string() + name
}

fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// `fiberlod export` replaces a folder only when every file in it is one it
/// wrote there (issue 27, 1): a `manifest.json` beside a user's files no
/// longer makes it delete them, nor an `export/manifest.json` for `--web`;
/// `-o .` and `-o ..` are refused, and nested -o and --web. Each refusal
/// names a foreign file and leaves the folder untouched.
#[test]
fn export_never_deletes_files_it_did_not_write() {
    let tmp = Tmp::new("export-foreign");
    let app = tmp.path("app");
    std::fs::create_dir_all(app.join("src")).unwrap();
    for (f, text) in [("manifest.json", "{\"name\": \"my app\"}"), ("index.html", "<html>"), ("src/app.js", "main()")] {
        std::fs::write(app.join(f), text).unwrap();
    }
    fails(
        &tmp,
        &["export", "builtin:knit", "-o", "app"],
        &["app: holds index.html (and 2 more)", "fiberlod-files.txt"],
    );
    fails(&tmp, &["export", "builtin:knit", "--web", "app"], &["app: holds index.html"]);
    std::fs::create_dir_all(tmp.path("site/export")).unwrap();
    std::fs::write(tmp.path("site/export/manifest.json"), "{}").unwrap();
    std::fs::write(tmp.path("site/notes.md"), "mine").unwrap();
    fails(&tmp, &["export", "builtin:knit", "--web", "site"], &["site: holds export/manifest.json (and 1 more)"]);
    for dot in [".", ".."] {
        fails(
            &tmp,
            &["export", "builtin:knit", "-o", dot],
            &[&format!("{dot}: is the current folder or one above it")],
        );
    }
    fails(&tmp, &["export", "builtin:knit", "-o", "x/export", "--web", "x"], &["one folder lies inside the other"]);
    assert_eq!(std::fs::read_to_string(app.join("src/app.js")).unwrap(), "main()");
    assert_eq!(names(&app), ["index.html", "manifest.json", "src"]);
    assert_eq!(names(&tmp.path("site")), ["export", "notes.md"]);
    assert!(!tmp.path("x").exists());
    // An export's own folder is replaced; once a file in it is edited, no longer.
    succeeds(&tmp, &["export", "builtin:plain", "-k", "2", "--layout", "full", "-o", "out"]);
    succeeds(&tmp, &["export", "builtin:plain", "-k", "3", "--layout", "full", "-o", "out"]);
    std::fs::write(tmp.path("out/README.md"), "my notes").unwrap();
    fails(
        &tmp,
        &["export", "builtin:plain", "-k", "2", "--layout", "full", "-o", "out"],
        &["holds README.md, which was changed"],
    );
    assert_eq!(std::fs::read_to_string(tmp.path("out/README.md")).unwrap(), "my notes");
}

/// A target that exists and is not a regular file is written directly or
/// refused, never replaced by a file (issue 27, 2; as root this replaced
/// `/dev/full`): a named pipe nobody reads is refused at once by every
/// command that writes files, and stays a pipe; `-o /dev/null` works.
#[cfg(unix)]
#[test]
fn pipes_and_devices_are_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = Tmp::new("fifo-out");
    succeeds(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "8", "-o", "a.exr"]);
    let persp = scene("plane-persp.toml");
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("b.flbake", vec!["bake", "builtin:knit", "-k", "2", "-o", "b.flbake"]),
        ("p.png", vec!["pattern", "knit", "--resolution", "64", "-o", "p.png"]),
        ("r.exr", vec!["render-ortho", "builtin:knit", "--lod", "3", "--size", "8", "-o", "r.exr"]),
        ("g.exr", vec!["render", &persp, "--size", "16x9", "-o", "g.exr"]),
        ("m.png", vec!["diff", "a.exr", "a.exr", "--map", "m.png"]),
        ("l.json", vec!["check-lobes", "--samples", "1024", "--angles", "1", "--json", "l.json"]),
    ];
    for (target, args) in &cases {
        let p = tmp.path(target);
        common::mkfifo(&p);
        let out = run_with_timeout(&tmp, args, 60).unwrap_or_else(|| panic!("{args:?} hung on a pipe nobody reads"));
        common::assert_error(&out, args, &[target, "is a pipe that no process is reading"]);
        assert!(std::fs::symlink_metadata(&p).unwrap().file_type().is_fifo(), "{args:?} replaced the pipe");
    }
    // A pipe with a reader gets the bake, byte for byte as a file does.
    succeeds(&tmp, &["bake", "builtin:knit", "-k", "2", "-o", "file.flbake"]);
    let fifo = tmp.path("b.flbake");
    let reader = {
        let f = fifo.clone();
        std::thread::spawn(move || std::fs::read(f).unwrap())
    };
    // The reader opens the pipe as soon as its thread runs; a writer that
    // comes first finds no reader and is refused, so try until it is there.
    let mut tries = 0;
    loop {
        let out = tmp.run(&["bake", "builtin:knit", "-k", "2", "-o", "b.flbake"]);
        if out.status.success() {
            break;
        }
        assert!(stderr(&out).contains("no process is reading") && tries < 200, "{}", stderr(&out));
        tries += 1;
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert_eq!(reader.join().unwrap(), std::fs::read(tmp.path("file.flbake")).unwrap());
    // /dev/null takes any output and stays a device.
    succeeds(&tmp, &["bake", "builtin:knit", "-k", "2", "-o", "/dev/null"]);
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
}

/// Inputs are bounded regular files (issue 27, 3): a `.ktx2`, a scene, a
/// mesh or a glTF buffer that is a link to `/dev/zero` or a named pipe is
/// refused at once, naming it, instead of being read until memory runs out
/// or waiting for ever; an OBJ's `mtllib` is not read at all.
#[cfg(unix)]
#[test]
fn special_inputs_are_refused_not_read() {
    let tmp = Tmp::new("special-in");
    let link = |name: &str| std::os::unix::fs::symlink("/dev/zero", tmp.path(name)).unwrap();
    link("zero.ktx2");
    common::mkfifo(&tmp.path("pipe.ktx2"));
    common::mkfifo(&tmp.path("pipe.toml"));
    link("zero.toml");
    let persp = std::fs::read_to_string(scene("plane-persp.toml")).unwrap();
    let with_mesh = |mesh: &str| {
        let start = persp.find("[mesh]").unwrap();
        let end = start + persp[start..].find("\n[").unwrap();
        format!("{}[mesh]\nkind = \"file\"\npath = \"{mesh}\"\n{}", &persp[..start], &persp[end + 1..])
    };
    std::fs::write(tmp.path("fifo-mesh.toml"), with_mesh("m.obj")).unwrap();
    common::mkfifo(&tmp.path("m.obj"));
    std::fs::write(tmp.path("gltf-mesh.toml"), with_mesh("q.gltf")).unwrap();
    link("q.bin");
    std::fs::write(
        tmp.path("q.gltf"),
        r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1}}]}],"buffers":[{"byteLength":80,"uri":"q.bin"}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}]}"#,
    )
    .unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["inspect", "zero.ktx2"], vec!["zero.ktx2", "is a character device"]),
        (vec!["inspect", "pipe.ktx2"], vec!["pipe.ktx2", "is a pipe"]),
        (vec!["render", "pipe.toml", "-o", "x.exr"], vec!["pipe.toml", "is a pipe"]),
        (vec!["render", "zero.toml", "-o", "x.exr"], vec!["zero.toml", "is a character device"]),
        (vec!["render", "fifo-mesh.toml", "-o", "x.exr"], vec!["m.obj", "is a pipe"]),
        (vec!["render", "gltf-mesh.toml", "-o", "x.exr"], vec!["q.gltf: buffer 0", "q.bin: is a character device"]),
    ];
    for (args, needles) in &cases {
        let out = run_with_timeout(&tmp, args, 60).unwrap_or_else(|| panic!("{args:?} hung"));
        common::assert_error(&out, args, needles);
    }
    // An OBJ whose material library is a pipe renders: it is never opened.
    std::fs::remove_file(tmp.path("m.obj")).unwrap();
    std::fs::write(
        tmp.path("m.obj"),
        "mtllib lib.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    common::mkfifo(&tmp.path("lib.mtl"));
    let out = run_with_timeout(&tmp, &["render", "fifo-mesh.toml", "--size", "16x9", "-o", "x.exr"], 120)
        .expect("rendering an OBJ whose mtllib is a pipe hung");
    assert!(out.status.success(), "{}", stderr(&out));
}

/// An exported `.ktx2` whose header lies is refused by `inspect`, naming
/// the file and the field (issue 27, 4): a layer count of 2²⁹ and a level
/// at offset 0 were accepted, and a wrapped count aborted.
#[test]
fn inspect_refuses_lying_ktx2_headers() {
    let tmp = Tmp::new("ktx2-lies");
    succeeds(&tmp, &["export", "builtin:plain", "-k", "2", "--layout", "full", "-o", "e"]);
    let good = std::fs::read(tmp.path("e/fiberlod.ktx2")).unwrap();
    let patch = |name: &str, at: usize, v: &[u8]| {
        let mut b = good.clone();
        b[at..at + v.len()].copy_from_slice(v);
        std::fs::write(tmp.path(name), b).unwrap();
    };
    patch("layers.ktx2", 32, &(1u32 << 29).to_le_bytes());
    patch("wide.ktx2", 20, &536_870_920u32.to_le_bytes());
    patch("offset0.ktx2", 80, &0u64.to_le_bytes());
    fails(&tmp, &["inspect", "layers.ktx2"], &["layers.ktx2", "layerCount is 536870912"]);
    fails(&tmp, &["inspect", "wide.ktx2"], &["wide.ktx2", "each side must be 1 to 65536"]);
    fails(&tmp, &["inspect", "offset0.ktx2"], &["offset0.ktx2", "level 0", "overlaps"]);
}

/// A closed standard output stops the printing, not the work (issue 27,
/// 5): the result files are written and the exit is 0 (they were lost,
/// exit 0; `video` panicked, exit 101). A folder a killed `video` left is
/// removed by the next run for the same output.
#[test]
fn closed_stdout_keeps_the_results() {
    let tmp = Tmp::new("closed-stdout");
    let persp = scene("plane-persp.toml");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", &persp, "--size", "16x9", "-o", "r.exr"], "r.exr"),
        (vec!["render-ortho", "builtin:knit", "--lod", "3", "--size", "8", "-o", "o.exr"], "o.exr"),
        (vec!["bench", &persp, "--size", "16x9", "--frames", "1", "--json", "b.json"], "b.json"),
        (vec!["check-lobes", "--samples", "1024", "--angles", "1", "--json", "l.json"], "l.json"),
        (vec!["diff", "o.exr", "o.exr", "--map", "d.png"], "d.png"),
        (
            vec![
                "eval",
                "--scenes",
                "plane-ortho",
                "--methods",
                "naive,vmf",
                "--configs",
                "B1",
                "--lods",
                "3",
                "--distances",
                "1",
                "--size",
                "16x12",
                "--frames",
                "1",
                "--temporal-frames",
                "0",
                "-o",
                "ev",
            ],
            "ev/results.json",
        ),
    ];
    for (args, file) in &cases {
        let out = run_with_closed_stdout(&tmp, args);
        let err = stderr(&out);
        assert!(out.status.success() && !err.contains("panicked"), "{args:?}: {:?} {err}", out.status);
        assert!(tmp.path(file).is_file(), "{args:?} did not write {file}");
    }
    // A killed run's staging folder is cleared by the next `video -o v`.
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    std::fs::create_dir_all(tmp.path(&format!(".v.partial-{dead}/frames"))).unwrap();
    let args = [
        "video",
        &persp,
        "--frames",
        "2",
        "--size",
        "16x9",
        "--spp",
        "4",
        "--stochastic",
        "1",
        "--methods",
        "vmf",
        "-o",
        "v",
    ];
    let out = run_with_closed_stdout(&tmp, &args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(tmp.path("v/temporal.json").is_file() && tmp.path("v/fiberlod-files.txt").is_file());
    assert!(!names(&tmp.0).iter().any(|n| n.contains("partial")), "{:?}", names(&tmp.0));
}

/// Counts and ranges are checked before they are used (issue 27, 7): they
/// panicked or aborted allocating; a bake that does not fit the process's
/// address-space limit is refused saying what it needs and what limits it
/// (it aborted).
#[test]
fn counts_are_checked_before_use() {
    let tmp = Tmp::new("counts");
    let persp = scene("plane-persp.toml");
    fails(&tmp, &["bench", &persp, "--frames", "18446744073709551615"], &["--frames", "1 to 10000"]);
    fails(&tmp, &["compare", "--lods", "0-4000000000"], &["--lods", "runs past LoD 16"]);
    fails(&tmp, &["eval", "--lods", "0-4000000000"], &["--lods", "runs past LoD 16"]);
    fails(&tmp, &["check-lobes", "--samples", "18446744073709551615"], &["--samples", "at most 16777216"]);
    succeeds(&tmp, &["pattern", "knit", "--resolution", "1024", "-o", "big.png"]);
    #[cfg(target_os = "linux")]
    {
        let bin = env!("CARGO_BIN_EXE_fiberlod");
        // 150 MiB of address space, two worker threads: the decoded map
        // fits, its bake (about 94 MiB resident, 140 MiB of address space,
        // measured at 170 MiB) does not, and aborted.
        let out = Command::new("sh")
            .args(["-c", &format!("ulimit -v 153600 && exec {bin} bake big.png -k 16 -o big.flbake")])
            .env("RAYON_NUM_THREADS", "2")
            .current_dir(&tmp.0)
            .output()
            .unwrap();
        common::assert_error(&out, &["bake", "big.png"], &["needs about 94 MiB", "address-space limit (ulimit -v)"]);
        assert!(!tmp.path("big.flbake").exists());
    }
}

/// A camera that would draw a blank image is refused or drawn (issue 27,
/// 8): a target 2.5 µm from the eye gave a far plane at 0.25 mm and a
/// blank EXR with exit 0. Now a target that close is refused (f32 cannot
/// give the view's direction from it), and one 1 mm away, whose default far
/// plane (0.1) fell short of the plane 6 away, draws the same view as the
/// scene's own target.
#[test]
fn a_target_next_to_the_eye_still_draws_the_scene() {
    let tmp = Tmp::new("near-target");
    let text = std::fs::read_to_string(scene("plane-persp.toml")).unwrap();
    let mut s = fiberlod_scene::scene_file::SceneFile::parse(&text).unwrap();
    let (eye, target, _) = s.camera.frame();
    let mut at = |d: f32, name: &str| {
        if let fiberlod_scene::scene_file::Camera::Perspective { target: t, .. } = &mut s.camera {
            *t = (eye + (target - eye).normalize() * d).to_array();
        }
        std::fs::write(tmp.path(name), s.to_toml()).unwrap();
    };
    at(2.5e-6, "touching.toml");
    at(1e-3, "near.toml");
    fails(&tmp, &["render", "touching.toml", "-o", "t.exr"], &["touching.toml", "at least 6.0e-5 apart"]);
    std::fs::copy(scene("plane-persp.toml"), tmp.path("orig.toml")).unwrap();
    succeeds(&tmp, &["render", "near.toml", "--size", "32x18", "-o", "near.exr"]);
    succeeds(&tmp, &["render", "orig.toml", "--size", "32x18", "-o", "orig.exr"]);
    let img = |p: &str| image::open(tmp.path(p)).unwrap().into_rgb32f();
    let (near, orig) = (img("near.exr"), img("orig.exr"));
    let lit = near.pixels().filter(|p| p.0.iter().any(|&c| c > 0.0)).count();
    assert!(lit > 32 * 18 / 2, "only {lit} pixels are lit");
    // The same view: the image matches the one with the scene's own target.
    let diff: f32 = near.pixels().zip(orig.pixels()).map(|(a, b)| (a.0[0] - b.0[0]).abs()).sum::<f32>() / (32.0 * 18.0);
    assert!(diff < 1e-3, "mean difference {diff}");
}

/// One spelling everywhere (issue 27, 9): a pattern is `knit` or
/// `builtin:knit` in every command; every `--size` takes `N` and `NxN`
/// (the sweeps say why theirs must be square); an output whose extension
/// does not match what is written is refused.
#[test]
fn one_spelling_for_patterns_sizes_and_outputs() {
    let tmp = Tmp::new("spellings");
    succeeds(&tmp, &["pattern", "builtin:knit", "--resolution", "32", "-o", "a.png"]);
    succeeds(&tmp, &["pattern", "knit", "--resolution", "32", "-o", "b.png"]);
    assert_eq!(std::fs::read(tmp.path("a.png")).unwrap(), std::fs::read(tmp.path("b.png")).unwrap());
    succeeds(&tmp, &["bake", "knit", "-k", "2", "-o", "k.flbake"]);
    succeeds(&tmp, &["bake", "builtin:knit", "-k", "2", "-o", "l.flbake"]);
    assert_eq!(std::fs::read(tmp.path("k.flbake")).unwrap(), std::fs::read(tmp.path("l.flbake")).unwrap());
    assert!(common::stdout(&succeeds(&tmp, &["inspect", "builtin:plain"])).contains("256×256"));
    let sweep = ["--lods", "3", "--configs", "F1", "--methods", "naive"];
    let mut args = vec!["compare", "--patterns", "builtin:knit,plain", "--size", "8x8", "-o", "c"];
    args.extend(sweep);
    succeeds(&tmp, &args);
    fails(&tmp, &["compare", "--size", "128x96"], &["--size", "128x96", "square"]);
    fails(&tmp, &["bake", "builtin:knit", "-o", "x.png"], &["-o x.png", "name it *.flbake"]);
    fails(&tmp, &["render-ortho", "builtin:knit", "-o", "x.png"], &["x.png", ".exr"]);
    fails(&tmp, &["diff", "a.exr", "a.exr", "--map", "m.exr"], &["--map m.exr", "*.png"]);
    fails(&tmp, &["check-lobes", "--json", "l.csv"], &["--json l.csv", "*.json"]);
    for f in ["x.png", "m.exr", "l.csv"] {
        assert!(!tmp.path(f).exists(), "{f} was written");
    }
}
