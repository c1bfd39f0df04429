//! Bad input and broken surroundings, through the binary: each gets one
//! clear `error:` line naming the file, field or flag, or (a closed pipe)
//! a quiet exit — never a panic, a hang, a partial file or a NaN printed
//! as a result.

mod common;

use common::{fails, stderr, succeeds, Tmp};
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
